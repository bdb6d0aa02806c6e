// The all-pairs repulsion (core/control_law.hpp, detail::list_pairs and
// blend_pairs) and the command shaper (core/shaping.hpp): the paper's law
// as the one-pair case, continuity where the closest pair swaps and where a
// pair enters the band, two opposed hands, the supervisor on every pair,
// and the shaper's bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "sidestep/core/sidestep.hpp"

namespace {

using Q = sidestep::VecN<double, 7>;
using V = Eigen::Vector3d;
using sidestep::RepulsionMode;

constexpr std::int64_t kS = 1'000'000'000;
const Q kRest = Q::Zero();  // the measured speeds that start a shaper

/// One step of the law with a given obstacle set, from a state initialised
/// 10 s earlier (gamma = 1), no v_rel filter, the TCP on its goal (no
/// attraction): the joint speeds are the repulsion's.
struct Scene {
  sidestep::RobotModel<double, 7> model =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::AvoidanceParams<double> params{};
  sidestep::StepInput<double, 7> in{};
  V tcp;
  Scene() {
    params.v_rel_filter_tau_s = 0;
    in.q_rad << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
    in.dt_ns = 1'000'000;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(model.chain, in.q_rad, kin);
    tcp = kin.tcp.p;
    in.goal_m = tcp;
  }
  /// The TCP's position Jacobian at the scene's pose.
  sidestep::Mat3N<double, 7> tcp_jacobian() const {
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(model.chain, in.q_rad, kin);
    sidestep::Mat3N<double, 7> J;
    sidestep::eef_position_jacobian(kin, J);
    return J;
  }
  /// Two steps, at rest and then with `obstacles`; the step's pairs in
  /// `data` when given.
  sidestep::StepOutput<double, 7> run(const sidestep::ObstacleSet<double>& obstacles, RepulsionMode mode,
                                      sidestep::ControllerData<double, 7>* pairs = nullptr) {
    params.repulsion = mode;
    sidestep::ControllerModel<double, 7> cm;
    const bool made = sidestep::ControllerModel<double, 7>::make(model, params, cm).ok();
    EXPECT_TRUE(made);
    sidestep::ControllerState<double> st;
    sidestep::ControllerData<double, 7> local;
    sidestep::ControllerData<double, 7>& data = pairs != nullptr ? *pairs : local;
    sidestep::StepOutput<double, 7> out;
    sidestep::StepInput<double, 7> first = in;
    first.t_ns = 0;
    const sidestep::ObstacleSet<double> none;
    EXPECT_EQ(sidestep::control_step(cm, st, data, first, none, out), sidestep::StepStatus::ok);
    sidestep::StepInput<double, 7> now = in;
    now.t_ns = 10 * kS;
    EXPECT_EQ(sidestep::control_step(cm, st, data, now, obstacles, out), sidestep::StepStatus::ok);
    return out;
  }
  /// How far along +y from the TCP a hand (a 0.05 m sphere) stands
  /// `beyond` d_cr (m): the distance is measured once at 0.21 m.
  double hand_offset_at(double beyond);
};

sidestep::ObstacleSet<double> spheres(std::initializer_list<std::pair<V, double>> list) {
  sidestep::ObstacleSet<double> o;
  for (const auto& [c, r] : list) EXPECT_TRUE(o.push({c, c, r}));
  return o;
}

double Scene::hand_offset_at(double beyond) {
  const double probe = 0.21;
  const double d_probe = run(spheres({{tcp + V(0, probe, 0), 0.05}}), RepulsionMode::all_pairs).d_min_m;
  return probe - (d_probe - (params.d_cr_m + beyond));
}

TEST(AllPairs, OnePairIsThePapersLaw) {
  // A robot of one capsule and one obstacle: one pair, weight 1, and the
  // weighted least squares is the paper's DLS (the push-through identity).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int repelled = 0;
  for (int k = 0; k < 500; ++k) {
    Scene sc;
    sc.model.n_capsules = 1;
    sc.model.capsules[0] = sc.model.capsules[2];  // the wrist and tool
    for (int j = 0; j < 7; ++j) sc.in.q_rad[j] = 0.8 * u(rng);
    for (int j = 0; j < 7; ++j) sc.in.qd_radps[j] = 0.3 * u(rng);
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(sc.model.chain, sc.in.q_rad, kin);
    sc.in.goal_m = kin.tcp.p + 0.02 * V(u(rng), u(rng), u(rng));
    const V c = kin.tcp.p + 0.35 * V(u(rng), u(rng), u(rng));
    sidestep::ObstacleSet<double> o;
    ASSERT_TRUE(o.push({c, c + 0.2 * V(u(rng), u(rng), u(rng)), 0.05}, V(u(rng), u(rng), u(rng)), V::Zero()));
    const auto paper = sc.run(o, RepulsionMode::closest_pair);
    const auto all = sc.run(o, RepulsionMode::all_pairs);
    ASSERT_LE(all.n_pairs, 1);
    EXPECT_NEAR((paper.qd_cmd - all.qd_cmd).norm(), 0.0, 1e-12 * (1 + paper.qd_cmd.norm())) << "scene " << k;
    EXPECT_EQ(paper.d_min_m, all.d_min_m);
    EXPECT_EQ(paper.beta, all.beta);
    if (paper.v_rep_mod_mps > 0) ++repelled;
  }
  EXPECT_GT(repelled, 100) << "the scenes must exercise the repulsion";
}

/// Two spheres beside the wrist; `x` moves the second one so that the closest
/// pair swaps at some x0. Returns the joint speeds.
struct Swap {
  Scene sc;
  V a, b_dir;
  Swap() {
    a = sc.tcp + V(0, 0.20, 0);             // beside the TCP, +y
    b_dir = V(0, -0.6, -0.8).normalized();  // the other one, below and to -y
  }
  sidestep::ObstacleSet<double> at(double x) const { return spheres({{a, 0.04}, {sc.tcp + (0.17 + x) * b_dir, 0.04}}); }
};

TEST(AllPairs, TheCommandIsContinuousWhereTheClosestPairSwaps) {
  Swap sw;
  // Find the swap by bisection on the closest pair's obstacle index.
  double lo = -0.05, hi = 0.08;
  auto which = [&](double x) { return sw.sc.run(sw.at(x), RepulsionMode::closest_pair).obstacle_capsule; };
  ASSERT_NE(which(lo), which(hi));
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (which(mid) == which(lo) ? lo : hi) = mid;
  }
  const double x0 = 0.5 * (lo + hi), h = 1e-7;
  auto jump = [&](RepulsionMode m) {
    return (sw.sc.run(sw.at(x0 + h), m).qd_cmd - sw.sc.run(sw.at(x0 - h), m).qd_cmd).norm();
  };
  const double jump_paper = jump(RepulsionMode::closest_pair);
  const double jump_all = jump(RepulsionMode::all_pairs);
  const auto out = sw.sc.run(sw.at(x0), RepulsionMode::all_pairs);
  ASSERT_GT(out.pairs_repelling, 1) << "both pairs repel at the swap";
  EXPECT_GT(jump_paper, 0.01) << "the paper's law steps where the closest pair swaps";
  EXPECT_LT(jump_all, 1e-4) << "the all-pairs law does not";
  // And the all-pairs jump shrinks with the step: continuous.
  const double jump_all_small = (sw.sc.run(sw.at(x0 + h / 100), RepulsionMode::all_pairs).qd_cmd -
                                 sw.sc.run(sw.at(x0 - h / 100), RepulsionMode::all_pairs).qd_cmd)
                                    .norm();
  EXPECT_LT(jump_all_small, 0.05 * jump_all + 1e-13);
}

TEST(AllPairs, APairEnteringTheBandDoesNotStepTheCommand) {
  Scene sc;
  const V a = sc.tcp + V(0, 0.20, 0);
  const V dir = V(0, -0.6, -0.8).normalized();
  // The band edge of the second sphere: d - d_cr = d1 for a static scene
  // (v_rel = 0, d0 = d1). Its distance to the wrist capsule is found by
  // bisection on its v_rep1.
  auto set = [&](double x) { return spheres({{a, 0.04}, {sc.tcp + x * dir, 0.04}}); };
  const int alone = sc.run(spheres({{a, 0.04}}), RepulsionMode::all_pairs).pairs_repelling;
  ASSERT_GT(alone, 0);
  auto second_repels = [&](double x) { return sc.run(set(x), RepulsionMode::all_pairs).pairs_repelling > alone; };
  double lo = 0.1, hi = 0.6;
  ASSERT_TRUE(second_repels(lo));
  ASSERT_FALSE(second_repels(hi));
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (second_repels(mid) ? lo : hi) = mid;
  }
  const double x0 = 0.5 * (lo + hi);
  for (const double h : {1e-5, 1e-7}) {
    const double jump =
        (sc.run(set(x0 + h), RepulsionMode::all_pairs).qd_cmd - sc.run(set(x0 - h), RepulsionMode::all_pairs).qd_cmd)
            .norm();
    EXPECT_LT(jump, 50 * h) << "h = " << h;
  }
}

TEST(AllPairs, OpposedHandsHoldTheRobotBetweenThemInsteadOfPushingItIntoOne) {
  Scene sc;
  const sidestep::Mat3N<double, 7> J = sc.tcp_jacobian();
  // Two hands at the TCP's sides (+y and -y), the +y one 1 cm closer.
  const auto hands = spheres({{sc.tcp + V(0, 0.205, 0), 0.05}, {sc.tcp + V(0, -0.215, 0), 0.05}});
  const V v_paper = J * sc.run(hands, RepulsionMode::closest_pair).qd_cmd;
  const V v_all = J * sc.run(hands, RepulsionMode::all_pairs).qd_cmd;
  // The paper's law pushes away from the closer hand at full strength,
  // towards the other. The blend (the closer hand's weight 1, the other's
  // (m2/m1)^3) moves the TCP towards the middle too, and the other way
  // when the other hand is the closer one: the middle is where it settles,
  // not in either hand.
  EXPECT_LT(v_paper.y(), -0.05);
  EXPECT_LT(v_all.y(), 0.0);
  const auto mirrored = spheres({{sc.tcp + V(0, 0.215, 0), 0.05}, {sc.tcp + V(0, -0.205, 0), 0.05}});
  EXPECT_GT((J * sc.run(mirrored, RepulsionMode::all_pairs).qd_cmd).y(), 0.0);
  // Symmetric hands: no sideways motion at all.
  const auto even = spheres({{sc.tcp + V(0, 0.21, 0), 0.05}, {sc.tcp + V(0, -0.21, 0), 0.05}});
  EXPECT_NEAR((J * sc.run(even, RepulsionMode::all_pairs).qd_cmd).y(), 0.0, 1e-9);
}

TEST(AllPairs, AHandClosingFastOutweighsAStillOneAtTheSameCap) {
  Scene sc;
  const sidestep::Mat3N<double, 7> J = sc.tcp_jacobian();
  // Two hands at the TCP's sides, both 2 mm beyond d_cr: the distance
  // repulsion is at its cap for both (it saturates within k1 d0 / (v_max +
  // k1) = 5.7 mm of d_cr).
  const double y = sc.hand_offset_at(0.002);
  auto hands = [&](double speed_of_the_plus_y_hand) {
    sidestep::ObstacleSet<double> o;
    const V plus = sc.tcp + V(0, y, 0);
    const V minus = sc.tcp - V(0, y, 0);
    const V v(0, -speed_of_the_plus_y_hand, 0);  // towards the TCP
    EXPECT_TRUE(o.push({plus, plus, 0.05}, v, v));
    EXPECT_TRUE(o.push({minus, minus, 0.05}));
    return o;
  };
  const sidestep::StepOutput<double, 7> still = sc.run(hands(0.0), RepulsionMode::all_pairs);
  EXPECT_NEAR(still.d_min_m, sc.params.d_cr_m + 0.002, 1e-6);
  EXPECT_NEAR((J * still.qd_cmd).y(), 0.0, 1e-6);  // the pushes cancel
  // The +y hand closes at 0.5 m/s: its damping (c k2 |v_rel| = 0.5 m/s)
  // adds to a repulsion already at the cap. Weighed by the repulsion they
  // ask for before the cap (1.5 against 1.0 m/s), the blend moves the TCP
  // away from it; weighed by the capped repulsion (1.0 each) it would
  // stand still while the hand comes (-0.10 m/s there, -0.54 m/s here).
  const V v_fast = J * sc.run(hands(0.5), RepulsionMode::all_pairs).qd_cmd;
  EXPECT_LT(v_fast.y(), -0.2);
}

TEST(AllPairs, TheMostUrgentPairRetreatsAtLeastAsFastAsThePersonComes) {
  Scene sc;
  const sidestep::Mat3N<double, 7> J = sc.tcp_jacobian();
  // A hand at +y, 2 mm beyond d_cr, closes at 0.3 m/s; three still hands
  // on the -y side (straight and 30 degrees to either side, level), 5 mm
  // beyond d_cr: all at the cap. The closing hand's pair is the most
  // urgent (1.3 against 1.0 m/s), but the three weigh 3 x 0.46 against its
  // 1, and the blend alone moves the TCP towards it (+0.09 m/s). The floor
  // makes its point retreat at the hand's speed.
  const double y = sc.hand_offset_at(0.002);
  sidestep::ObstacleSet<double> o;
  const V plus = sc.tcp + V(0, y, 0);
  const V v(0, -0.3, 0);
  EXPECT_TRUE(o.push({plus, plus, 0.05}, v, v));
  for (const double deg : {0.0, 30.0, -30.0}) {
    const double a = deg * M_PI / 180;
    const V c = sc.tcp + (y + 0.003) * V(std::sin(a), -std::cos(a), 0);
    EXPECT_TRUE(o.push({c, c, 0.05}));
  }
  auto data = std::make_unique<sidestep::ControllerData<double, 7>>();
  const sidestep::StepOutput<double, 7> out = sc.run(o, RepulsionMode::all_pairs, data.get());
  int top = -1;
  for (int k = 0; k < data->n_pairs; ++k) {
    EXPECT_GT(data->pairs[k].d_m, sc.params.d_cr_m + 0.0019);  // nobody inside d_cr
    if (top < 0 || data->pairs[k].urgency_mps > data->pairs[top].urgency_mps) top = k;
  }
  ASSERT_GE(top, 0);
  const sidestep::RepulsionPair<double>& e = data->pairs[top];
  EXPECT_EQ(e.obstacle, 0);  // the closing hand
  EXPECT_NEAR(e.human_speed_towards_mps, 0.3, 1e-9);
  EXPECT_GE((data->pair_J[top] * out.qd_cmd).dot(e.s), 0.3 - 1e-9);
  EXPECT_LT((J * out.qd_cmd).y(), -0.29);  // the TCP, near that point, goes too
}

// --- The pair list: capacity, order, the set distance, the filters ----------

/// `n` spheres of radius 0.03 m scattered within 0.35 m of the robot's
/// three capsules (all within reach of a robot at rest), in a set larger
/// than the shipped ObstacleSet.
using BigSet = sidestep::CapsuleSet<double, 256>;
BigSet scattered(const Scene& sc, int n, std::uint64_t seed) {
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(sc.model.chain, sc.in.q_rad, kin);
  sidestep::RobotCapsuleSet<double> robot;
  sidestep::place_robot_capsules(sc.model, kin, robot);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), unit(0, 1);
  BigSet o;
  for (int k = 0; k < n; ++k) {
    const sidestep::Capsule<double>& link = robot[k % robot.size()];
    const V on_axis = link.a + unit(rng) * (link.b - link.a);
    const V c = on_axis + (link.radius + 0.04 + 0.3 * unit(rng)) * V(u(rng), u(rng), u(rng)).normalized();
    EXPECT_TRUE(o.push({c, c, 0.03}));
  }
  return o;
}

/// Clutter: `n` capsules r_min to 3.5 m from the base's axis at 0.8 m
/// height (from r_min = 0.6 m some within reach, from 1.8 m none), appended
/// to `o`.
void add_clutter(BigSet& o, int n, double r_min, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), unit(0, 1);
  for (int k = 0; k < n; ++k) {
    const V a = V(0, 0, 0.8) + (r_min + (3.5 - r_min) * unit(rng)) * V(u(rng), u(rng), 0.3 * u(rng)).normalized();
    EXPECT_TRUE(o.push({a, a + 0.3 * V(u(rng), u(rng), u(rng)), 0.05}));
  }
}

/// The law's pair list and set distance for `o` against the reference:
/// every pair's distance, those within `reach`, the closest 64 in
/// (obstacle, robot capsule) order, the dropped count, each kept pair's
/// Jacobian, and min_distance bit for bit.
void expect_the_reference_list(const Scene& sc, double reach, const BigSet& o,
                               const sidestep::ControllerData<double, 7>& data,
                               const sidestep::StepOutput<double, 7>& out) {
  struct Pair {
    double d;
    int i, j;
  };
  std::vector<Pair> within;
  for (int j = 0; j < o.size(); ++j) {
    for (int i = 0; i < data.robot.size(); ++i) {
      sidestep::CapsuleDistance<double> r;
      ASSERT_EQ(sidestep::capsule_distance(data.robot[i], o[j], r), sidestep::DistanceStatus::ok);
      if (r.distance < reach) within.push_back({r.distance, i, j});
    }
  }
  std::vector<Pair> closest = within;
  std::sort(closest.begin(), closest.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
  if (closest.size() > std::size_t(sidestep::kMaxRepulsionPairs)) closest.resize(sidestep::kMaxRepulsionPairs);
  std::sort(closest.begin(), closest.end(),
            [](const Pair& a, const Pair& b) { return a.j < b.j || (a.j == b.j && a.i < b.i); });
  ASSERT_EQ(out.n_pairs, static_cast<int>(closest.size()));
  EXPECT_EQ(out.pairs_dropped, static_cast<int>(within.size() - closest.size()));
  for (int k = 0; k < out.n_pairs; ++k) {
    const sidestep::RepulsionPair<double>& e = data.pairs[k];
    EXPECT_EQ(e.obstacle, closest[k].j) << "pair " << k;
    EXPECT_EQ(e.robot_capsule, closest[k].i) << "pair " << k;
    EXPECT_EQ(e.d_m, closest[k].d) << "pair " << k;
    sidestep::Mat3N<double, 7> J;
    sidestep::point_jacobian(data.kin, sc.model.capsules[e.robot_capsule].link, e.p_robot, J);
    EXPECT_EQ(data.pair_J[k], J) << "the kept Jacobian is the pair's";
  }
  // The set distance the list computed is min_distance's, bit for bit.
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> md;
  ASSERT_EQ(sidestep::min_distance(data.robot, o, md), sidestep::DistanceStatus::ok);
  EXPECT_EQ(data.distance.robot_index, md.robot_index);
  EXPECT_EQ(data.distance.obstacle_index, md.obstacle_index);
  EXPECT_EQ(data.distance.closest.distance, md.closest.distance);
  for (int i = 0; i < data.robot.size(); ++i) {
    EXPECT_EQ(data.distance.robot_min[i], md.robot_min[i]);
    EXPECT_EQ(data.distance.robot_min_obstacle[i], md.robot_min_obstacle[i]);
  }
}

/// The all-pairs model of a Scene.
sidestep::ControllerModel<double, 7> all_pairs_model(Scene& sc) {
  sc.params.repulsion = RepulsionMode::all_pairs;
  sidestep::ControllerModel<double, 7> cm;
  const bool made = sidestep::ControllerModel<double, 7>::make(sc.model, sc.params, cm).ok();
  EXPECT_TRUE(made);
  return cm;
}

/// At rest with static obstacles every pair's reach is max(l2, d_cr + d1).
double reach_at_rest(const sidestep::ControllerModel<double, 7>& cm) {
  return std::max(cm.params().l2_m, cm.params().d_cr_m + cm.params().d1_m);
}

TEST(AllPairs, BeyondItsCapacityTheListKeepsTheClosestPairsInObstacleOrder) {
  Scene sc;
  const sidestep::ControllerModel<double, 7> cm = all_pairs_model(sc);
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const BigSet o = scattered(sc, 120, seed);
    sidestep::ControllerState<double> st;
    sidestep::ControllerData<double, 7> data;
    sidestep::StepOutput<double, 7> out;
    ASSERT_EQ(sidestep::control_step(cm, st, data, sc.in, o, out), sidestep::StepStatus::ok);
    ASSERT_GT(out.pairs_dropped, 20) << "the scene must overflow the list";
    expect_the_reference_list(sc, reach_at_rest(cm), o, data, out);
  }
}

TEST(AllPairs, InALargeSetFarObstaclesAreSkippedWholeAndNothingIsMissed) {
  // Sets larger than the cell's first test each obstacle against the whole
  // robot's box. Near obstacles among far clutter, and far clutter alone
  // (no pair within reach: the set distance comes from beyond every reach).
  Scene sc;
  const sidestep::ControllerModel<double, 7> cm = all_pairs_model(sc);
  for (const int near : {0, 10, 40}) {
    for (const std::uint64_t seed : {4u, 5u, 6u}) {
      SCOPED_TRACE(::testing::Message() << near << " near, seed " << seed);
      BigSet o = near > 0 ? scattered(sc, near, seed) : BigSet{};
      add_clutter(o, 150, near > 0 ? 0.6 : 1.8, seed);
      sidestep::ControllerState<double> st;
      sidestep::ControllerData<double, 7> data;
      sidestep::StepOutput<double, 7> out;
      ASSERT_EQ(sidestep::control_step(cm, st, data, sc.in, o, out), sidestep::StepStatus::ok);
      if (near == 0) {
        EXPECT_EQ(out.n_pairs, 0);
      }
      expect_the_reference_list(sc, reach_at_rest(cm), o, data, out);
    }
  }
}

TEST(AllPairs, EveryPairKeepsItsVrelFilterWhateverTheObstaclesIndex) {
  // One obstacle approaching the wrist, at index 100 of a large set (the
  // others far away): its pair's v_rel is low-passed from one cycle to the
  // next like the closest pair's.
  Scene sc;
  sc.params.repulsion = RepulsionMode::all_pairs;
  sc.params.v_rel_filter_tau_s = 0.05;
  sidestep::ControllerModel<double, 7> cm;
  const bool made = sidestep::ControllerModel<double, 7>::make(sc.model, sc.params, cm).ok();
  ASSERT_TRUE(made);
  auto set = [&](double speed) {
    BigSet o;
    for (int k = 0; k < 100; ++k) EXPECT_TRUE(o.push({V(5.0 + k, 5, 0), V(5.0 + k, 5, 0), 0.05}));
    const V c = sc.tcp + V(0, 0.25, 0);
    EXPECT_TRUE(o.push({c, c, 0.04}, V(0, -speed, 0), V(0, -speed, 0)));
    return o;
  };
  sidestep::ControllerState<double> st;
  sidestep::ControllerData<double, 7> data;
  sidestep::StepOutput<double, 7> out;
  auto pair_of = [&](int j, int i) -> const sidestep::RepulsionPair<double>* {
    for (int k = 0; k < data.n_pairs; ++k) {
      if (data.pairs[k].obstacle == j && data.pairs[k].robot_capsule == i) return &data.pairs[k];
    }
    return nullptr;
  };
  sidestep::StepInput<double, 7> in = sc.in;
  ASSERT_EQ(sidestep::control_step(cm, st, data, in, set(0.2), out), sidestep::StepStatus::ok);
  const int i = out.robot_capsule;
  ASSERT_EQ(out.obstacle_capsule, 100);
  const sidestep::RepulsionPair<double>* first = pair_of(100, i);
  ASSERT_NE(first, nullptr);
  const double v1 = first->v_rel_mps;
  EXPECT_EQ(v1, first->v_rel_raw_mps) << "no filter on a pair's first cycle";
  in.t_ns += in.dt_ns;
  ASSERT_EQ(sidestep::control_step(cm, st, data, in, set(0.6), out), sidestep::StepStatus::ok);
  const sidestep::RepulsionPair<double>* second = pair_of(100, i);
  ASSERT_NE(second, nullptr);
  const double dt = 1e-9 * static_cast<double>(in.dt_ns);
  const double alpha = dt / (sc.params.v_rel_filter_tau_s + dt);
  EXPECT_LT(second->v_rel_raw_mps, v1 - 0.3) << "the person walks faster";
  EXPECT_NEAR(second->v_rel_mps, v1 + alpha * (second->v_rel_raw_mps - v1), 1e-15);
}

// --- The supervisor checks every pair ----------------------------------------

TEST(AllPairs, TheSupervisorChecksEveryPairNotOnlyTheClosest) {
  auto run = [](RepulsionMode mode) {
    sidestep::RobotModel<double, 7> robot =
        sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
    sidestep::AvoidanceParams<double> params{};
    params.repulsion = mode;
    sidestep::CellConfig<double> cfg{};
    sidestep::CellInput<double, 7> in{};
    in.q_rad << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
    in.dt_ns = 10'000'000;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(robot.chain, in.q_rad, kin);
    const V tcp = kin.tcp.p;
    sidestep::Path<double, 16> path;
    EXPECT_EQ(path.push({tcp, tcp + V(0, 0.3, 0), 0.1, true}), sidestep::PathStatus::ok);
    sidestep::CellController<double, 7> cell;
    const bool made = cell.make(robot, params, cfg, path).ok();
    EXPECT_TRUE(made);
    // A: closest, standing still. B: farther, and walking at the robot at
    // 2 m/s: inside its S_p(0) = 2 m/s x (T_r + T_s).
    sidestep::ObstacleSet<double> people;
    EXPECT_TRUE(people.push({tcp + V(0, 0, 0.35), tcp + V(0, 0, 0.35), 0.05}));
    const V b = tcp + V(0, -0.40, 0);
    EXPECT_TRUE(people.push({b, b, 0.05}, V(0, 2.0, 0), V(0, 2.0, 0)));
    in.report = sidestep::SensorReport::people;
    sidestep::CellOutput<double, 7> out;
    EXPECT_EQ(cell.step(in, people, out), sidestep::StepStatus::ok);
    EXPECT_EQ(out.law.obstacle_capsule, 0) << "A is the closest pair";
    return out.supervisor.verdict;
  };
  EXPECT_EQ(run(RepulsionMode::closest_pair), sidestep::SupervisorVerdict::ok) << "the closest pair alone is clear";
  EXPECT_EQ(run(RepulsionMode::all_pairs), sidestep::SupervisorVerdict::protective_stop) << "B is not";
}

// --- The shaper ----------------------------------------------------------------

sidestep::MotionBounds<double, 7> iiwa_bounds() {
  const auto m = sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::MotionBounds<double, 7> b;
  b.qd_max_radps = m.qd_max_radps;
  b.qdd_max_radps2 = m.qdd_max_radps2;
  b.qddd_max_radps3 = m.qddd_max_radps3;
  return b;
}

TEST(Shaping, TheIiwaBoundsAreTheDocumentedOnes) {
  const auto b = iiwa_bounds();
  // A1: 98 deg/s reached in 0.1 s, that acceleration in 0.01 s.
  EXPECT_NEAR(b.qdd_max_radps2[0], 98 * M_PI / 180 / 0.1, 1e-12);
  EXPECT_NEAR(b.qddd_max_radps3[6], 180 * M_PI / 180 / 0.1 / 0.01, 1e-9);
  EXPECT_NEAR(b.lag_s(), 0.02, 1e-15);
  EXPECT_NEAR(b.full_stop_s(), 0.1, 1e-15);
}

TEST(Shaping, RandomTargetsNeverExceedTheBounds) {
  const auto b = iiwa_bounds();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  std::bernoulli_distribution jump(0.05);
  for (const double dt : {0.001, 0.005, 0.04}) {
    sidestep::ShaperState<double, 7> st;
    Q target = Q::Zero();
    Q prev = Q::Zero(), prev_a = Q::Zero();
    int limited = 0;
    for (int k = 0; k < 20000; ++k) {
      if (jump(rng)) {
        for (int j = 0; j < 7; ++j) target[j] = 1.2 * b.qd_max_radps[j] * u(rng);  // beyond the limit too
      }
      const auto r = sidestep::shape_command(b, dt, target, kRest, st);
      limited += r.limited;
      const Q a = (st.qd_radps - prev) / dt;
      for (int j = 0; j < 7; ++j) {
        ASSERT_LE(std::abs(st.qd_radps[j]), b.qd_max_radps[j]) << dt << " " << k;
        ASSERT_LE(std::abs(a[j]), b.qdd_max_radps2[j] * (1 + 1e-9)) << dt << " " << k << " joint " << j;
        ASSERT_LE(std::abs(a[j] - prev_a[j]), b.qddd_max_radps3[j] * dt * (1 + 1e-9)) << dt << " " << k;
      }
      prev = st.qd_radps;
      prev_a = a;
    }
    EXPECT_GT(limited, 1000) << "the bounds must have acted";
  }
}

TEST(Shaping, AStepIsReachedExactlyWithoutOvershootInTheBoundsTime) {
  const auto b = iiwa_bounds();
  const double dt = 0.001;
  sidestep::ShaperState<double, 7> st;
  Q target = Q::Zero();
  target[0] = 1.0;  // rad/s on A1
  int k = 0;
  for (; k < 1000 && !(st.qd_radps == target); ++k) {
    (void)sidestep::shape_command(b, dt, target, kRest, st);
    ASSERT_LE(st.qd_radps[0], 1.0) << "never past the target";
    ASSERT_GE(st.qd_radps[0], 0.0);
  }
  ASSERT_TRUE(st.qd_radps == target) << "reached exactly";
  // Continuous time: v / a + a / j (ramp up and down of the acceleration).
  const double t = 1.0 / b.qdd_max_radps2[0] + b.qdd_max_radps2[0] / b.qddd_max_radps3[0];
  EXPECT_NEAR(k * dt, t, 0.01);
  // And a stop from there ends at zero, not near it.
  for (k = 0; k < 1000 && !st.qd_radps.isZero(0); ++k) {
    (void)sidestep::shape_command(b, dt, kRest, kRest, st);
    ASSERT_GE(st.qd_radps[0], 0.0) << "never reversed";
  }
  EXPECT_TRUE(st.qd_radps.isZero(0));
  EXPECT_NEAR(k * dt, t, 0.01);
}

TEST(Shaping, ACommandWithinTheBoundsPassesBitForBit) {
  const auto b = iiwa_bounds();
  sidestep::ShaperState<double, 7> st;
  for (int k = 0; k < 2000; ++k) {
    Q target;
    for (int j = 0; j < 7; ++j) target[j] = 0.3 * std::sin(0.002 * k + j);  // 0.6 rad/s^2 at most
    const auto r = sidestep::shape_command(b, 0.001, target, target, st);   // starts at the target's speed
    ASSERT_FALSE(r.limited) << k;
    ASSERT_TRUE(st.qd_radps == target) << k;
  }
}

TEST(Shaping, WhileTheAccelerationBindsTheCommandMovesStraightTowardsTheTarget) {
  auto b = iiwa_bounds();
  b.qddd_max_radps3.setZero();  // the acceleration bound alone
  sidestep::ShaperState<double, 7> st;
  Q target;
  target << 1.0, -0.5, 0.2, 0.8, -1.0, 1.5, 0.3;
  (void)sidestep::shape_command(b, 0.001, kRest, kRest, st);
  for (int k = 0; k < 50; ++k) {
    const Q before = st.qd_radps;
    ASSERT_TRUE(sidestep::shape_command(b, 0.001, target, kRest, st).limited);
    const Q step = st.qd_radps - before, want = target - before;
    EXPECT_NEAR(step.normalized().dot(want.normalized()), 1.0, 1e-12) << k;
  }
}

}  // namespace
