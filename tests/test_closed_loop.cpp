// Closed loop: a straight nominal path runs through a static forearm-sized
// capsule. The commands are integrated as a position-controlled robot would
// (q += q_dot dt) at 25 Hz (DirectServo) and 1 kHz. The TCP must go around
// the obstacle with d_min > d_cr at every step and reach the goal.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sidestep/core/sidestep.hpp"

namespace {

using V = Eigen::Vector3d;

struct LoopResult {
  double min_d = 1e9;
  double final_error = 1e9;
  double max_speed_ratio = 0;
  double time_s = 0;
  double min_eef_speed_near = 1e9;
  bool all_ok = true;
};

struct Scene {
  V offset;  ///< obstacle centre relative to the path midpoint
  V axis;    ///< obstacle axis direction
  bool avoid = true;
};

/// Brings the TCP onto `target` with the law itself (no obstacle), as an
/// integrator would jog the robot to the start of the path.
template <typename S>
sidestep::VecN<S, 7> settle(const sidestep::RobotModel<S, 7>& model, sidestep::VecN<S, 7> q,
                            const sidestep::Vec3<S>& target) {
  sidestep::ControllerModel<S, 7> cm;
  EXPECT_TRUE((sidestep::ControllerModel<S, 7>::make(model, sidestep::AvoidanceParams<S>{}, cm).ok()));
  sidestep::ControllerState<S> st;
  sidestep::ControllerData<S, 7> data;
  sidestep::ObstacleSet<S> none;
  sidestep::StepInput<S, 7> in;
  sidestep::StepOutput<S, 7> out;
  in.dt_ns = 1'000'000;
  in.q_rad = q;
  in.goal_m = target;
  for (int k = 0; k < 5000; ++k) {
    in.t_ns = k * in.dt_ns;
    EXPECT_EQ(sidestep::control_step(cm, st, data, in, none, out), sidestep::StepStatus::ok);
    in.q_rad += out.qd_cmd * S(0.001);
  }
  return in.q_rad;
}

template <typename S>
LoopResult run(double rate_hz, const Scene& scene, const sidestep::AvoidanceParams<S>& params) {
  using VS = sidestep::Vec3<S>;
  using QS = sidestep::VecN<S, 7>;
  const auto model =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric,
                             sidestep::Frame<S>::translation({S(0), S(0), S(0.10)}));
  // A 0.9 m line along +y in front of the robot; the obstacle, a forearm
  // reaching in from the far side of the table, lies across it 0.4 m from the
  // start, so the end is outside its influence band.
  const VS start(S(0.55), S(-0.4), S(0.45)), end(S(0.55), S(0.5), S(0.45));
  QS q0;
  q0 << S(-0.6), S(0.6), S(0.0), S(-1.3), S(0.0), S(1.2), S(0.0);  // tool roughly down
  const QS q = settle(model, q0, start);
  sidestep::KinematicsData<S, 7> kin;
  sidestep::forward_kinematics(model.chain, q, kin);
  EXPECT_LT(double((kin.tcp.p - start).norm()), 1e-4);
  sidestep::Path<S, 4> path;
  EXPECT_EQ(path.push({start, end, S(0.26), scene.avoid}), sidestep::PathStatus::ok);
  sidestep::GoalPoint<S> goal;
  sidestep::ObstacleSet<S> obstacles;
  const V centre = V(0.55, 0.0, 0.45) + scene.offset;
  EXPECT_TRUE(
      obstacles.push({(centre - 0.05 * scene.axis).cast<S>(), (centre + 0.3 * scene.axis).cast<S>(), S(0.066)}));

  sidestep::ControllerModel<S, 7> cm;
  if (!sidestep::ControllerModel<S, 7>::make(model, params, cm).ok()) {
    LoopResult bad;
    bad.all_ok = false;
    return bad;
  }
  sidestep::ControllerState<S> state;
  sidestep::ControllerData<S, 7> data;
  sidestep::StepInput<S, 7> in;
  sidestep::StepOutput<S, 7> out;
  const S dt = S(1.0 / rate_hz);
  in.dt_ns = std::llround(1e9 / rate_hz);
  in.q_rad = q;
  LoopResult r;
  const int steps = static_cast<int>(10.0 * rate_hz);
  for (int k = 0; k < steps; ++k) {
    in.t_ns = k * in.dt_ns;
    in.goal_m = sidestep::goal_position(path, goal);
    in.avoidance_enabled = scene.avoid;
    if (sidestep::control_step(cm, state, data, in, obstacles, out) != sidestep::StepStatus::ok) {
      r.all_ok = false;
      break;
    }
    r.min_d = std::min(r.min_d, double(out.d_min_m));
    for (int i = 0; i < 7; ++i) {
      r.max_speed_ratio = std::max(r.max_speed_ratio, double(std::abs(out.qd_cmd[i]) / model.qd_max_radps[i]));
    }
    in.q_rad += out.qd_cmd * dt;
    in.qd_radps = out.qd_cmd;
    sidestep::advance_goal(path, dt, false, goal);
  }
  sidestep::forward_kinematics(model.chain, in.q_rad, kin);
  r.final_error = double((kin.tcp.p - end).norm());
  return r;
}

const Scene kScenes[] = {
    {V(0, 0, -0.12), V(1, 0, 0)},                  // across, below the path
    {V(0, 0, -0.10), V(1, 0, 0.3).normalized()},   // inclined up
    {V(0, 0, -0.12), V(1, 0.3, 0).normalized()},   // skewed in the plane
    {V(0, 0, -0.08), V(1, 0, -0.2).normalized()},  // inclined down
};

template <typename S>
void goes_around_every_scene(double rate) {
  const sidestep::AvoidanceParams<S> params;
  for (const Scene& scene : kScenes) {
    const LoopResult r = run<S>(rate, scene, params);
    std::printf("  %-6s %5.0f Hz: min d %.4f m (d_cr %.3f), final error %.4f m, max |qd|/limit %.3f\n",
                sizeof(S) == 4 ? "float" : "double", rate, r.min_d, double(params.d_cr_m), r.final_error,
                r.max_speed_ratio);
    ASSERT_TRUE(r.all_ok);
    EXPECT_GT(r.min_d, double(params.d_cr_m));
    EXPECT_LT(r.final_error, 0.005);
    EXPECT_LE(r.max_speed_ratio, 1.0);
  }
}

class ClosedLoop : public ::testing::TestWithParam<double> {};

TEST_P(ClosedLoop, GoesAroundAForearmAcrossThePathAndReachesTheGoal) { goes_around_every_scene<double>(GetParam()); }

#ifndef SIDESTEP_CORE_NO_FLOAT
TEST_P(ClosedLoop, GoesAroundInFloatToo) { goes_around_every_scene<float>(GetParam()); }
#endif

TEST_P(ClosedLoop, WithoutAvoidanceTheSamePathCollides) {
  // The scenario is a real test of the law: the nominal path alone hits the arm.
  const LoopResult r = run<double>(GetParam(), Scene{V(0, 0, -0.12), V(1, 0, 0), false}, {});
  ASSERT_TRUE(r.all_ok);
  EXPECT_LT(r.min_d, 0.0);
}

TEST_P(ClosedLoop, WithZeroRepulsionGainsTheLawFailsTheCriterion) {
  sidestep::AvoidanceParams<double> p;
  p.k1_mps = 0;
  p.k2 = 0;
  const LoopResult r = run<double>(GetParam(), Scene{V(0, 0, -0.12), V(1, 0, 0)}, p);
  ASSERT_TRUE(r.all_ok);
  // beta alone detaches the TCP from the goal near d_cr: the robot parks in
  // front of the arm and never arrives. Either way the criteria fail.
  const bool passes = r.min_d > p.d_cr_m && r.final_error < 0.005;
  EXPECT_FALSE(passes) << "min d " << r.min_d << ", final error " << r.final_error;
  EXPECT_GT(r.final_error, 0.05);
}

INSTANTIATE_TEST_SUITE_P(Rates, ClosedLoop, ::testing::Values(25.0, 1000.0),
                         [](const ::testing::TestParamInfo<double>& p) { return p.param < 100 ? "25Hz" : "1kHz"; });

}  // namespace
