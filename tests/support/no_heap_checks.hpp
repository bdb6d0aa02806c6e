// The no-heap checks (tests/test_no_heap.cpp runs them in double,
// test_no_heap_float.cpp in float: two translation units, so that the
// build compiles the two halves of the core at once). Each check arms two
// independent traps around the code it runs:
//  - Eigen's EIGEN_RUNTIME_NO_MALLOC check; the core is compiled in the
//    including translation unit (SIDESTEP_NO_EXTERN_TEMPLATES) so the check
//    sees all of it;
//  - sidestep::hal's allocation counter: every global operator new and every
//    malloc/calloc/realloc (sanitizer allocator hooks under ASan).
#pragma once

#if !defined(EIGEN_RUNTIME_NO_MALLOC) || !defined(SIDESTEP_NO_EXTERN_TEMPLATES)
#error "define EIGEN_RUNTIME_NO_MALLOC and SIDESTEP_NO_EXTERN_TEMPLATES before including this header"
#endif

#include <gtest/gtest.h>

#include <memory>

#include <cstdlib>

#include "sidestep/core/sidestep.hpp"
#include "sidestep/hal/alloc_counter.hpp"

namespace sidestep::test {

template <typename S>
void full_step_allocates_nothing() {
  const auto model =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  sidestep::AvoidanceParams<S> params;
  sidestep::ControllerState<S> state;
  sidestep::ControllerData<S, 7> data;
  sidestep::ObstacleSet<S> obstacles;
  sidestep::HumanSkeleton<S> pose, vel;
  pose.torso_bottom = {S(0.9), S(0), S(0.8)};
  pose.head_top = {S(0.9), S(0), S(1.6)};
  pose.shoulder = {sidestep::Vec3<S>(S(0.9), S(0.2), S(1.4)), sidestep::Vec3<S>(S(0.9), S(-0.2), S(1.4))};
  pose.elbow = {sidestep::Vec3<S>(S(0.7), S(0.2), S(1.2)), sidestep::Vec3<S>(S(0.6), S(-0.2), S(1.3))};
  pose.hand = {sidestep::Vec3<S>(S(0.5), S(0.2), S(1.1)), sidestep::Vec3<S>(S(0.45), S(-0.1), S(1.0))};
  vel.hand[1] = {S(-1), S(0), S(0)};
  ASSERT_TRUE(sidestep::human_capsules(pose, vel, sidestep::HumanDimensions<S>{}, obstacles));
  sidestep::StepInput<S, 7> in;
  in.q_rad << S(0), S(0.6), S(0), S(-1.2), S(0), S(1.0), S(0);
  in.qd_radps.setConstant(S(0.1));
  in.dt_ns = 1'000'000;
  in.goal_m = {S(0.5), S(0.1), S(0.6)};
  sidestep::StepOutput<S, 7> out;
  int k = 0;
  for (int variant = 0; variant < 3; ++variant) {
    // All pairs (the default), with the orientation kept, and the paper's
    // closest pair.
    params.keep_orientation = variant == 1;
    params.repulsion = variant == 2 ? sidestep::RepulsionMode::closest_pair : sidestep::RepulsionMode::all_pairs;
    sidestep::ControllerModel<S, 7> cm;
    ASSERT_TRUE((sidestep::ControllerModel<S, 7>::make(model, params, cm).ok()));
    sidestep::hal::alloc_count_start();
    Eigen::internal::set_is_malloc_allowed(false);
    sidestep::StepStatus st = sidestep::StepStatus::ok;
    for (int n = 0; n < 100 && st == sidestep::StepStatus::ok; ++n, ++k) {
      in.t_ns = k * in.dt_ns;
      st = sidestep::control_step(cm, state, data, in, obstacles, out);
    }
    Eigen::internal::set_is_malloc_allowed(true);
    const auto allocations = sidestep::hal::alloc_count_stop();
    ASSERT_EQ(st, sidestep::StepStatus::ok);
    EXPECT_LT(out.d_min_m, S(0.5)) << "the human is close: the repulsion branch ran";
    if (variant < 2) {
      EXPECT_GT(out.n_pairs, 1) << "several pairs in reach";
    }
    EXPECT_EQ(allocations, 0);
  }
}

/// The whole cell cycle: person policy (fresh, remembered, lost), goal,
/// stops and the law.
template <typename S>
void cell_step_allocates_nothing() {
  const auto robot =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  sidestep::Path<S, 16> path;
  ASSERT_EQ(path.push({{S(0.5), S(-0.2), S(0.5)}, {S(0.5), S(0.2), S(0.5)}, S(0.2), true}), sidestep::PathStatus::ok);
  sidestep::CellConfig<S> cfg;
  cfg.person.timeout_ns = 100'000'000;
  auto cell = std::make_unique<sidestep::CellController<S, 7, 16>>();
  ASSERT_TRUE(cell->make(robot, sidestep::AvoidanceParams<S>{}, cfg, path).ok());
  sidestep::ObstacleSet<S> person, crowd, part;
  ASSERT_TRUE(person.push({{S(0.6), S(0), S(0.4)}, {S(0.6), S(0), S(0.9)}, S(0.1)}));
  // Several people, five capsules each, tagged 1 to 6: all seen, then only
  // the even ones (the odd ones remembered), then nine bodies (too many).
  for (int b = 1; b <= 6; ++b) {
    for (int c = 0; c < 5; ++c) {
      const sidestep::Capsule<S> cap{
          {S(0.8 + 0.1 * c), S(0.2 * b - 0.7), S(0.4)}, {S(0.8 + 0.1 * c), S(0.2 * b - 0.7), S(0.9)}, S(0.05)};
      ASSERT_TRUE(crowd.push(cap, sidestep::Vec3<S>::Zero(), sidestep::Vec3<S>::Zero(), b));
      if (b % 2 == 0) {
        ASSERT_TRUE(part.push(cap, sidestep::Vec3<S>::Zero(), sidestep::Vec3<S>::Zero(), b));
      }
    }
  }
  sidestep::ObstacleSet<S> too_many = part;
  for (int b = 10; b < 16; ++b) {
    ASSERT_TRUE(too_many.push({{S(1.5), S(0), S(0.4)}, {S(1.5), S(0), S(0.9)}, S(0.05)}, sidestep::Vec3<S>::Zero(),
                              sidestep::Vec3<S>::Zero(), b));
  }
  sidestep::CellInput<S, 7> in;
  in.q_rad << S(0), S(0.6), S(0), S(-1.2), S(0), S(1.0), S(0);
  in.dt_ns = 1'000'000;
  sidestep::CellOutput<S, 7> out;
  sidestep::hal::alloc_count_start();
  Eigen::internal::set_is_malloc_allowed(false);
  int remembered = 0, lost = 0, several = 0, overflow = 0;
  for (int k = 0; k < 600; ++k) {
    in.t_ns = k * in.dt_ns;
    in.report = k < 50 || k >= 300 ? sidestep::SensorReport::people : sidestep::SensorReport::empty;
    const sidestep::ObstacleSet<S>& seen = k < 300 ? person : k < 350 ? crowd : k < 550 ? part : too_many;
    (void)cell->step(in, seen, out);
    remembered += out.people.person_remembered;
    lost += out.stop_reason == sidestep::StopReason::person_lost;
    several += out.people.bodies_fresh == 3 && out.people.bodies_remembered == 3;
    overflow += out.people.stop == sidestep::StopReason::too_many_obstacles;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  const auto allocations = sidestep::hal::alloc_count_stop();
  EXPECT_GT(remembered, 0);
  EXPECT_GT(lost, 0);
  EXPECT_GT(several, 0) << "three seen, three remembered";
  EXPECT_GT(overflow, 0);
  EXPECT_EQ(allocations, 0);
}

/// The batch distance: pushing, clearing, every distance and the set
/// minimum over a full 1024-obstacle set, dense enough near the arm that the
/// packet kernel and the scalar lane path both run.
template <typename S>
void batch_allocates_nothing() {
  const auto model =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  sidestep::KinematicsData<S, 7> kin;
  sidestep::VecN<S, 7> q;
  q << S(0), S(0.6), S(0), S(-1.2), S(0), S(1.0), S(0);
  sidestep::forward_kinematics(model.chain, q, kin);
  sidestep::RobotCapsuleSet<S> robot;
  sidestep::place_robot_capsules(model, kin, robot);
  auto batch = std::make_unique<sidestep::ObstacleBatch<S>>();
  auto d = std::make_unique<typename sidestep::ObstacleBatch<S>::Distances>();
  sidestep::SetDistance<S, sidestep::kMaxRobotCapsules> out;
  int rounds_ok = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  sidestep::hal::alloc_count_start();
  for (int round = 0; round < 3; ++round) {
    batch->clear();
    bool stored = true;
    for (int j = 0; stored; ++j) {
      // A spiral of short capsules around the arm, 0.1 to 2 m out.
      const S ang = S(0.37) * S(j), rad = S(0.1) + S(0.0019) * S(j);
      const sidestep::Vec3<S> a(rad * std::cos(ang), rad * std::sin(ang), S(0.2) + S(0.001) * S(j));
      const sidestep::Vec3<S> b = a + sidestep::Vec3<S>(S(0.05), S(0), S(0.02) * S(round));
      if (batch->push({a, b, S(0.03)}, stored) != sidestep::DistanceStatus::ok) break;
    }
    bool ok = batch->size() == sidestep::kMaxBatchObstacles;
    for (int i = 0; i < robot.size(); ++i)
      ok = ok && sidestep::batch_distances(robot[i], *batch, *d) == sidestep::DistanceStatus::ok;
    ok = ok && sidestep::min_distance(robot, *batch, out) == sidestep::DistanceStatus::ok && out.robot_index >= 0;
    rounds_ok += ok ? 1 : 0;
  }
  const auto allocations = sidestep::hal::alloc_count_stop();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(rounds_ok, 3);
  EXPECT_EQ(allocations, 0);
}

/// A body estimator through 50 cycles: `feed` gives it the cycle's
/// samples (the orientation q at t) and calibrates; every cycle estimates.
/// The right forearm goes stale at cycle 30, and `feed` may stop more.
template <typename S, typename Estimator, typename Feed>
void estimator_allocates_nothing(Feed feed) {
  auto est = std::make_unique<Estimator>();
  sidestep::BodyEstimate<S> e;
  sidestep::CapsuleSet<S, sidestep::kMaxObstacles> set;
  const std::int64_t ms = 1'000'000;
  int valid = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  sidestep::hal::alloc_count_start();
  for (int k = 0; k < 50; ++k) {
    const std::int64_t t = k * 10 * ms;
    const sidestep::Quat<S> q(
        Eigen::AngleAxis<S>(S(0.01) * S(k), sidestep::Vec3<S>(S(0.3), S(0.5), S(0.8)).normalized()));
    feed(*est, k, q, t);
    est->estimate(t + 2 * ms, e);
    set.clear();
    valid += sidestep::append_body_estimate(e, 1, set) ? 1 : 0;
  }
  const auto allocations = sidestep::hal::alloc_count_stop();
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(valid, 50);
  EXPECT_FALSE(e.base_fresh);
  EXPECT_EQ(e.state[int(sidestep::HumanPart::right_forearm)], sidestep::SegmentState::conservative);
  EXPECT_EQ(allocations, 0);
}

inline bool stale_forearm(int k, int i) { return k >= 30 && i == int(sidestep::ImuSite::right_forearm); }

/// The IMU estimate: the laser's base goes stale at cycle 30 too.
template <typename S>
void body_estimate_allocates_nothing() {
  estimator_allocates_nothing<S, sidestep::BodyEstimator<S>>(
      [](sidestep::BodyEstimator<S>& est, int k, const sidestep::Quat<S>& q, std::int64_t t) {
        for (int i = 0; i < sidestep::kBodyImus; ++i) {
          if (!stale_forearm(k, i)) (void)est.imu(sidestep::ImuSite(i), q, t);
        }
        if (k < 30)
          (void)est.base(sidestep::Vec2<S>(S(1), S(0.01) * S(k)), sidestep::Vec2<S>(S(0.5), S(0)), S(0.05), t);
        if (k == 2) (void)est.calibrate(S(0.3), t);
      });
}

/// The tracker's estimate: the chest goes stale at cycle 40.
template <typename S>
void tracker_estimate_allocates_nothing() {
  estimator_allocates_nothing<S, sidestep::TrackerBodyEstimator<S>>(
      [](sidestep::TrackerBodyEstimator<S>& est, int k, const sidestep::Quat<S>& q, std::int64_t t) {
        const sidestep::Vec3<S> p(S(1), S(0.01) * S(k), S(0.2));
        for (int i = 0; i < sidestep::kBodyImus; ++i) {
          if (!stale_forearm(k, i) && !(k >= 40 && i == int(sidestep::ImuSite::chest))) {
            (void)est.pose(sidestep::ImuSite(i), p, q, t);
          }
        }
        if (k == 0) (void)est.calibrate(S(0.3), t);
      });
}

}  // namespace sidestep::test
