// The control law one equation at a time, at its branches and boundaries,
// then the assembled step: its error values, the reshaping, the freeze of the
// integral and the joint limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "sidestep/core/sidestep.hpp"

namespace {

namespace law = sidestep::law;
using P = sidestep::AvoidanceParams<double>;
using Q = sidestep::VecN<double, 7>;
using V = Eigen::Vector3d;

/// Seconds to the step's integer nanoseconds.
std::int64_t ns(double s) { return std::llround(s * 1e9); }

template <typename F>
void expect_continuous_at(F f, double x0, double tol, const char* what) {
  // The jump across x0 shrinks with the step: a continuous function.
  for (double h : {1e-4, 1e-6, 1e-8}) {
    EXPECT_NEAR(f(x0 - h), f(x0 + h), tol * h / 1e-4 + 1e-12) << what << " at h=" << h;
  }
}

TEST(LawEquations, D0GrowsOnlyWhenApproaching) {
  EXPECT_DOUBLE_EQ(law::d0(0.25, 0.25, 0.5), 0.25);
  EXPECT_DOUBLE_EQ(law::d0(0.25, 0.25, 0.0), 0.25);
  EXPECT_DOUBLE_EQ(law::d0(0.25, 0.25, -1.0), 0.5);
  expect_continuous_at([](double v) { return law::d0(0.25, 0.25, v); }, 0.0, 1e-3, "d0");
}

TEST(LawEquations, VRep1IsContinuousAtD0AndZeroBeyond) {
  const double k1 = 0.15, d0 = 0.25, dcr = 0.03, vmax = 0.8;
  auto f = [&](double d) { return law::v_rep1(k1, d0, d, dcr, vmax); };
  expect_continuous_at(f, dcr + d0, 1e-3, "v_rep1");
  EXPECT_EQ(f(dcr + d0), 0.0);
  EXPECT_EQ(f(2.0), 0.0);
  // Inside the band it is the paper's formula.
  const double d = dcr + 0.1;
  EXPECT_NEAR(f(d), k1 * (d0 / 0.1 - 1), 1e-15);
  // Monotone: closer means more repulsion.
  double prev = 0;
  for (double x = dcr + d0; x > dcr - 0.05; x -= 1e-4) {
    EXPECT_GE(f(x), prev);
    prev = f(x);
  }
}

TEST(LawEquations, VRep1SaturatesAtAndBelowCriticalDistance) {
  const double k1 = 0.15, d0 = 0.25, dcr = 0.03, vmax = 0.8;
  EXPECT_EQ(law::v_rep1(k1, d0, dcr, dcr, vmax), vmax);
  EXPECT_EQ(law::v_rep1(k1, d0, dcr - 0.01, dcr, vmax), vmax);    // denominator negative
  EXPECT_EQ(law::v_rep1(k1, d0, -0.5, dcr, vmax), vmax);          // deep penetration
  EXPECT_EQ(law::v_rep1(k1, d0, dcr + 1e-300, dcr, vmax), vmax);  // denominator ~ 0
  // The saturation point is where the formula reaches vmax: continuous there.
  const double knee = dcr + k1 * d0 / (vmax + k1);
  expect_continuous_at([&](double d) { return law::v_rep1(k1, d0, d, dcr, vmax); }, knee, 1.0, "v_rep1 knee");
  for (double d = -1; d < 1; d += 1e-3) EXPECT_TRUE(std::isfinite(law::v_rep1(k1, d0, d, dcr, vmax)));
}

TEST(LawEquations, CIsContinuousAtL1AndL2) {
  const double l1 = 0.1, l2 = 0.4;
  auto f = [&](double d) { return law::c(d, l1, l2); };
  expect_continuous_at(f, l1, 1e-3, "c at l1");
  expect_continuous_at(f, l2, 1e-3, "c at l2");
  EXPECT_EQ(f(0.0), 1.0);
  EXPECT_EQ(f(-0.1), 1.0);
  EXPECT_EQ(f(1.0), 0.0);
  EXPECT_NEAR(f(0.25), 0.5, 1e-15);
}

TEST(LawEquations, VRep2DampsApproachOnly) {
  EXPECT_EQ(law::v_rep2(1.0, 2.0, 0.3), 0.0);
  EXPECT_EQ(law::v_rep2(1.0, 2.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(law::v_rep2(0.5, 2.0, -0.3), 0.3);
}

TEST(LawEquations, GammaRisesMonotonicallyFromZero) {
  const double tau = 0.1;
  EXPECT_EQ(law::gamma(0.0, tau), 0.0);
  EXPECT_EQ(law::gamma(-1.0, tau), 0.0);
  double prev = 0;
  for (double t = 1e-4; t < 2; t += 1e-3) {
    const double g = law::gamma(t, tau);
    EXPECT_GT(g, prev);
    EXPECT_LT(g, 1.0 + 1e-15);
    prev = g;
  }
  EXPECT_NEAR(law::gamma(tau, tau), 1 - std::exp(-1.0), 1e-15);
  EXPECT_DOUBLE_EQ(P{}.tau_s(), 0.5 / (5 * 1.0));
}

TEST(LawEquations, BetaStaysInUnitIntervalAndDetachesNearTheHuman) {
  const double dcr = 0.03, d0 = 0.25;
  for (double d = -1; d < dcr + 5 * d0; d += 1e-3) {
    const double b = law::beta(d, dcr, d0);
    EXPECT_GE(b, 0.0);
    EXPECT_LT(b, 1.0) << d;
  }
  // Far away it reaches 1 in floating point; it never exceeds it.
  EXPECT_LE(law::beta(100.0, dcr, d0), 1.0);
  EXPECT_EQ(law::beta(std::numeric_limits<double>::infinity(), dcr, d0), 1.0);
  EXPECT_EQ(law::beta(dcr, dcr, d0), 0.0);
  EXPECT_EQ(law::beta(dcr - 0.01, dcr, d0), 0.0);  // held at 0 below d_cr
  EXPECT_NEAR(law::beta(dcr + d0, dcr, d0), 2 / (1 + std::exp(-1.0)) - 1, 1e-15);
  expect_continuous_at([&](double d) { return law::beta(d, dcr, d0); }, dcr, 1e-3, "beta at d_cr");
}

TEST(LawEquations, TheApproachProfileSettlesAtItsDecelerationAndIsThePapersGainWhenOff) {
  // The attraction's speed at an error e (beta 1, no feed-forward, the
  // integral frozen): min(v_att_max, max(K_p e, min(sqrt(2 a e), k_near e))),
  // along -e. Off (a = 0) it is the paper's K_p e.
  P p{};
  p.k_p_per_s = 4.0;
  p.v_att_max_mps = 0.5;
  p.k_near_per_s = 10.0;
  const V dir = V(1, -2, 0.5).normalized();
  auto speed = [&](double a, double e) {
    P q = p;
    q.approach_a_mps2 = a;
    V psi = V::Zero();
    bool held = false;
    const V v = law::attraction<double>(q, V(e * dir), V::Zero(), 1.0, true, 1e-3, psi, held);
    EXPECT_LT((v + v.norm() * dir).norm(), 1e-12 * (1 + v.norm()));  // along -e
    return v.norm();
  };
  for (double e = 1e-6; e < 0.5; e *= 1.1) {
    const long double el = e;
    const long double want = std::min(0.5L, std::max(4.0L * el, std::min(std::sqrt(2.0L * 2.0L * el), 10.0L * el)));
    EXPECT_NEAR(speed(2.0, e), static_cast<double>(want), 1e-15) << e;
    EXPECT_NEAR(speed(0.0, e), std::min(0.5L, 4.0L * el), 1e-15) << e;
  }
  // Continuous where it changes branch: the linear part meets the root at
  // 2a / k_near^2, the root meets the cap at v^2 / 2a.
  expect_continuous_at([&](double e) { return speed(2.0, e); }, 2 * 2.0 / 100, 2e-3, "linear to root");
  expect_continuous_at([&](double e) { return speed(2.0, e); }, 0.25 / 4.0, 1e-3, "root to cap");
  // Settling from 0.1 m to within 5 mm (a point that moves at the commanded
  // speed, 1 ms steps), against the closed forms: the paper's gain takes
  // ln(20) / K_p = 0.749 s; the profile 0.075 s at the cap, 0.05 s on the
  // root (2 (sqrt(0.0625) - sqrt(0.04)) / sqrt(2a)) and ln(8) / k_near =
  // 0.208 s on the linear part, 0.333 s.
  auto settle = [&](double a) {
    double e = 0.1, t = 0;
    while (e > 0.005 && t < 5) {
      e -= speed(a, e) * 1e-3;
      t += 1e-3;
    }
    return t;
  };
  EXPECT_NEAR(settle(0.0), std::log(20.0) / 4.0, 0.002);
  EXPECT_NEAR(settle(2.0), 0.075 + 0.05 + std::log(8.0) / 10.0, 0.002);
}

TEST(LawEquations, DlsIsBoundedNearSingularity) {
  const double lambda = 0.05;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 1000; ++trial) {
    // Rank-1 (singular) and nearly singular Jacobians.
    Eigen::Matrix<double, 3, 7> J;
    const V a(n(rng), n(rng), n(rng));
    Eigen::Matrix<double, 1, 7> b;
    for (int i = 0; i < 7; ++i) b[i] = n(rng);
    J = a * b;
    if (trial % 2) J += 1e-9 * Eigen::Matrix<double, 3, 7>::Random();
    if (trial % 5 == 0) J.setZero();
    const V v(n(rng), n(rng), n(rng));
    Q x;
    law::dls(J, v, lambda, x);
    ASSERT_TRUE(sidestep::all_finite(x));
    ASSERT_LE(x.norm(), v.norm() / (2 * lambda) + 1e-12);
  }
  // Well-conditioned: DLS approaches the exact pseudo-inverse solution.
  Eigen::Matrix<double, 3, 7> J = Eigen::Matrix<double, 3, 7>::Zero();
  J(0, 0) = J(1, 1) = J(2, 2) = 1.0;
  Q x;
  law::dls(J, V(0.1, 0.2, 0.3), 1e-6, x);
  EXPECT_NEAR(x[0], 0.1, 1e-10);
  EXPECT_NEAR(x[2], 0.3, 1e-10);
  EXPECT_NEAR(x.tail<4>().norm(), 0.0, 1e-15);
}

// --- The assembled step ----------------------------------------------------

struct Cell {
  sidestep::RobotModel<double, 7> model =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  P params{};
  sidestep::ControllerState<double> state{};
  sidestep::ControllerModel<double, 7> cm{};
  sidestep::ControllerData<double, 7> data{};
  sidestep::ObstacleSet<double> obstacles{};
  sidestep::StepInput<double, 7> in{};
  sidestep::StepOutput<double, 7> out{};
  Cell() {
    in.q_rad << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
    in.dt_ns = 1'000'000;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(model.chain, in.q_rad, kin);
    in.goal_m = kin.tcp.p + V(0, 0.05, 0);
    ee = kin.tcp.p;
  }
  /// Makes the model from `model` and `params` (as edited by the test), then
  /// steps. A model that fails validation reports like a step would.
  sidestep::StepStatus step() {
    const auto d = sidestep::ControllerModel<double, 7>::make(model, params, cm);
    if (!d.ok()) {
      out.diag = d;
      return d.status;
    }
    return sidestep::control_step(cm, state, data, in, obstacles, out);
  }
  V ee;
};

TEST(ControlStep, FreeSpaceMovesTheTcpTowardsTheGoal) {
  Cell cell;
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_EQ(cell.out.robot_capsule, -1);
  EXPECT_EQ(cell.out.beta, 1.0);
  EXPECT_EQ(cell.out.v_cp_rep.norm(), 0.0);
  // TCP velocity J q_dot points at the goal.
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(cell.model.chain, cell.in.q_rad, kin);
  sidestep::Mat3N<double, 7> J;
  sidestep::eef_position_jacobian(kin, J);
  const V v = J * cell.out.qd_cmd;
  EXPECT_GT(v.normalized().dot(V(0, 1, 0)), 0.999);
}

TEST(ControlStep, RepulsionPushesAwayAlongSAndRisesWithGamma) {
  Cell cell;
  // Equal radii: every robot axis lies in the plane y = 0 at this pose, and the
  // TCP (on R3's axis) is at the obstacle's height, so d_min is known exactly.
  for (int k = 0; k < 3; ++k) cell.model.capsules[k].radius_m = 0.1;
  cell.in.goal_m = cell.ee;  // no attraction error
  // A forearm-sized capsule 8 cm beside the TCP capsule, across y.
  ASSERT_TRUE(
      cell.obstacles.push({cell.ee + V(-0.5, 0.1 + 0.066 + 0.08, 0), cell.ee + V(0.5, 0.1 + 0.066 + 0.08, 0), 0.066}));
  double prev_gamma = -1;
  for (int k = 0; k < 50; ++k) {
    cell.in.t_ns = ns(k * 0.01);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    EXPECT_GT(cell.out.gamma, prev_gamma);
    prev_gamma = cell.out.gamma;
  }
  EXPECT_NEAR(cell.out.d_min_m, 0.08, 1e-9);
  EXPECT_TRUE(cell.out.s.isApprox(V(0, -1, 0), 1e-9));
  EXPECT_TRUE(cell.out.in_safety_zone);
  EXPECT_GT(cell.out.v_rep1_mps, 0.0);
  // The closest point of the robot moves away from the obstacle.
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(cell.model.chain, cell.in.q_rad, kin);
  sidestep::Mat3N<double, 7> J;
  sidestep::point_jacobian(kin, cell.model.capsules[cell.out.robot_capsule].link, cell.out.p_robot, J);
  EXPECT_LT((J * cell.out.qd_cmd).y(), 0.0);
}

TEST(ControlStep, ControllerSwitchRestartsGamma) {
  Cell cell;
  ASSERT_TRUE(cell.obstacles.push({cell.ee + V(-0.5, 0.3, 0), cell.ee + V(0.5, 0.3, 0), 0.066}));
  for (int k = 0; k < 100; ++k) {
    cell.in.t_ns = ns(k * 0.01);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  }
  EXPECT_GT(cell.out.gamma, 0.99);
  cell.in.avoidance_enabled = false;
  cell.in.t_ns += ns(0.01);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_EQ(cell.out.v_rep_mod_mps, 0.0);
  cell.in.avoidance_enabled = true;
  cell.in.t_ns += ns(0.01);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_EQ(cell.out.gamma, 0.0);  // restarted: repulsion rises again from zero
  cell.in.t_ns += ns(0.01);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_NEAR(cell.out.gamma, 1 - std::exp(-0.01 / cell.params.tau_s()), 1e-12);
}

TEST(Law, GammaThreatIsTheShareOfTheRampTheMarginCannotWaitFor) {
  const double h = 0.3;                             // horizon: 3 tau
  EXPECT_EQ(law::gamma_threat(0.1, 0.0, h), 0.0);   // nobody closing: the paper's gamma
  EXPECT_EQ(law::gamma_threat(0.1, -1.0, h), 0.0);  // (closing is >= 0 by definition)
  EXPECT_EQ(law::gamma_threat(0.0, 0.5, h), 1.0);   // at d_cr
  EXPECT_EQ(law::gamma_threat(-0.01, 0.5, h), 1.0);
  EXPECT_NEAR(law::gamma_threat(0.6, 1.0, h), 0.5, 1e-15);  // would reach d_cr in 0.6 s: half
  EXPECT_EQ(law::gamma_threat(0.1, 2.0, h), 1.0);           // 2 m/s, 10 cm: no ramp at all
  double prev = 1.0;
  for (double gap = 0.01; gap < 1.0; gap += 0.01) {  // continuous and falling with the gap
    const double t = law::gamma_threat(gap, 1.0, h);
    EXPECT_LE(t, prev);
    EXPECT_LE(prev - t, 0.5);
    prev = t;
  }
}

// A hand that closes fast right after a controller switch gets the full
// repulsion at once; the same scene standing still ramps in with the
// paper's gamma (the test above).
TEST(ControlStep, FastClosingHandBypassesTheRampAfterASwitch) {
  Cell cell;
  cell.in.goal_m = cell.ee;
  const V hand = cell.ee + V(0, 0.35, 0);
  const V towards(0, -2.0, 0);  // 2 m/s at the robot (ISO 13855 hand speed)
  ASSERT_TRUE(cell.obstacles.push({hand - V(0.5, 0, 0), hand + V(0.5, 0, 0), 0.066}, towards, towards));
  cell.in.t_ns = ns(1.0);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);                   // first cycle: a switch, the ramp's gamma is 0
  EXPECT_NEAR(cell.out.closing_mps, towards.dot(cell.out.s), 1e-12);  // the robot is at rest
  EXPECT_GT(cell.out.closing_mps, 1.8);
  const double gap = cell.out.d_min_m - cell.out.d_cr_eff_m;
  ASSERT_GT(gap, 0.0);
  EXPECT_LT(gap, 3 * cell.params.tau_s() * 2.0);  // the ramp would finish after the hand arrived
  EXPECT_EQ(cell.out.gamma_threat, 1.0);
  EXPECT_EQ(cell.out.gamma, 1.0);
  EXPECT_GT(cell.out.v_rep_mod_mps, 0.0);
  EXPECT_EQ(cell.out.v_rep_mod_mps, std::min(cell.out.v_rep1_mps + cell.out.v_rep2_mps, cell.params.v_rep_max_mps));
  // The same hand at rest: the paper's gamma, 0 at the switch.
  Cell still;
  still.in.goal_m = still.ee;
  ASSERT_TRUE(still.obstacles.push({hand - V(0.5, 0, 0), hand + V(0.5, 0, 0), 0.066}));
  still.in.t_ns = ns(1.0);
  ASSERT_EQ(still.step(), sidestep::StepStatus::ok);
  EXPECT_EQ(still.out.gamma_threat, 0.0);
  EXPECT_EQ(still.out.gamma, 0.0);
}

// d_cr_effective = d_cr + the estimate's error bound + closing speed x
// (latency + period), and the law keeps that distance: the band, v_rep1 and
// beta all see it.
TEST(ControlStep, EffectiveCriticalDistanceAddsErrorAndLatency) {
  Cell cell;
  const V hand = cell.ee + V(0, 0.3, 0);
  const V towards(0, -1.0, 0);
  ASSERT_TRUE(cell.obstacles.push({hand - V(0.5, 0, 0), hand + V(0.5, 0, 0), 0.066}, towards, towards));
  cell.in.t_ns = ns(1.0);
  cell.in.dt_ns = 40'000'000;
  cell.in.estimate_error_m = 0.05;
  cell.in.latency_ns = 60'000'000;
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  const double closing = towards.dot(cell.out.s);  // the robot is at rest
  EXPECT_GT(closing, 0.9);
  EXPECT_NEAR(cell.out.closing_mps, closing, 1e-12);
  EXPECT_NEAR(cell.out.d_cr_eff_m, cell.params.d_cr_m + 0.05 + closing * (0.06 + 0.04), 1e-12);
  EXPECT_EQ(cell.out.v_rep1_mps, law::v_rep1(cell.params.k1_mps, cell.out.d0_m, cell.out.d_min_m, cell.out.d_cr_eff_m,
                                             cell.params.v_rep_max_mps));
  EXPECT_EQ(cell.out.beta, law::beta(cell.out.d_min_m, cell.out.d_cr_eff_m, cell.out.d0_m));
  // Bad bounds are refused with the field named, and the command is zero.
  cell.state.reset();
  cell.in.estimate_error_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(cell.step(), sidestep::StepStatus::non_finite_input);
  EXPECT_EQ(cell.out.diag.input, sidestep::InputField::estimate_error);
  EXPECT_TRUE(cell.out.qd_cmd.isZero());
  cell.in.estimate_error_m = 0.0;
  cell.in.latency_ns = -1;
  EXPECT_EQ(cell.step(), sidestep::StepStatus::bad_time);
  EXPECT_EQ(cell.out.diag.input, sidestep::InputField::latency);
}

TEST(ControlStep, IntegralFreezesInsideTheSafetyZoneAndAccumulatesOutside) {
  Cell cell;
  cell.params.i_band_m = 0.05;  // the 2 cm error is inside the integral's band
  cell.in.goal_m = cell.ee + V(0, 0.02, 0);
  cell.in.t_ns = ns(0);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  const V psi_free = cell.state.psi_i;
  EXPECT_GT(psi_free.y(), 0.0);  // -K_i * e * dt with e = -0.02 y
  // Put an obstacle inside d0.
  ASSERT_TRUE(cell.obstacles.push({cell.ee + V(-0.5, 0.0, 0.25), cell.ee + V(0.5, 0.0, 0.25), 0.066}));
  for (int k = 1; k < 20; ++k) {
    cell.in.t_ns = ns(k * 0.001);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    ASSERT_TRUE(cell.out.in_safety_zone);
    ASSERT_EQ(cell.state.psi_i, psi_free);
  }
  cell.obstacles.clear();
  cell.in.t_ns = ns(0.02);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_GT(cell.state.psi_i.y(), psi_free.y());
}

TEST(ControlStep, IntegralStoresNeitherALargeErrorNorACappedOne) {
  // Outside the band (2 cm > i_band 1 cm) the integral does not move.
  Cell cell;
  cell.in.goal_m = cell.ee + V(0, 0.02, 0);
  for (int k = 0; k < 20; ++k) {
    cell.in.t_ns = ns(k * 0.001);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    ASSERT_TRUE(cell.out.integral_held);
    ASSERT_TRUE(cell.state.psi_i.isZero());
  }
  // Inside the band but with the attraction capped (K_p e = 0.08 m/s > 0.05):
  // the error the cap holds back is not stored either.
  cell.params.i_band_m = 1.0;
  cell.params.v_att_max_mps = 0.05;
  for (int k = 20; k < 40; ++k) {
    cell.in.t_ns = ns(k * 0.001);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    ASSERT_TRUE(cell.out.integral_held);
    ASSERT_TRUE(cell.state.psi_i.isZero());
  }
  // Uncapped, it integrates: -K_i e dt per cycle.
  cell.params.v_att_max_mps = 0.5;
  cell.in.t_ns = ns(0.04);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_FALSE(cell.out.integral_held);
  EXPECT_NEAR(cell.state.psi_i.y(), -cell.params.k_i_per_s2 * 0.001 * cell.out.error_m.y(), 1e-15);
  EXPECT_GT(cell.state.psi_i.y(), 0.0);
}

TEST(ControlStep, TheGoalVelocityIsFedForward) {
  // The TCP on the goal, the goal moving at 0.1 m/s along y: with k_ff = 1
  // the TCP is commanded the goal's velocity (DLS damps it by < 1 %); with
  // k_ff = 0 (the paper) nothing moves it until an error builds up.
  Cell cell;
  cell.in.goal_m = cell.ee;
  cell.in.goal_velocity_mps = V(0, 0.1, 0);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  sidestep::Mat3N<double, 7> J;
  sidestep::eef_position_jacobian(cell.data.kin, J);
  const V v = J * cell.out.qd_cmd;
  EXPECT_NEAR(v.y(), 0.1, 1e-3);
  EXPECT_NEAR(v.x(), 0.0, 1e-3);
  EXPECT_NEAR(v.z(), 0.0, 1e-3);
  cell.params.k_ff = 0;
  cell.state = {};
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_LT(cell.out.qd_cmd.norm(), 1e-12);
  // A goal velocity that is not finite is an input error, and no motion.
  cell.in.goal_velocity_mps = V(0, std::numeric_limits<double>::infinity(), 0);
  EXPECT_EQ(cell.step(), sidestep::StepStatus::non_finite_input);
  EXPECT_EQ(cell.out.diag.input, sidestep::InputField::goal_velocity);
  EXPECT_EQ(cell.out.diag.element, 1);
  EXPECT_TRUE(cell.out.qd_cmd.isZero());
}

TEST(ControlStep, SpeedLimitScalingKeepsTheDirection) {
  Cell cell;
  cell.params.v_att_max_mps = 100;  // let attraction ask for far too much
  cell.params.k_p_per_s = 1000;
  cell.in.goal_m = cell.ee + V(0.3, -0.2, 0.1);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  const Q scaled = cell.out.qd_cmd;
  EXPECT_LT(cell.out.speed_scale, 1.0);
  double worst = 0;
  for (int i = 0; i < 7; ++i) worst = std::max(worst, std::abs(scaled[i]) / cell.model.qd_max_radps[i]);
  EXPECT_LE(worst, 1.0);
  EXPECT_NEAR(worst, 1.0, 1e-12);  // the limiting joint runs at its limit
  // Unscaled direction, from the same law with a tiny gain.
  sidestep::ControllerState<double> fresh;
  cell.params.k_p_per_s = 1e-3;
  cell.params.k_i_per_s2 = 0;
  cell.params.approach_a_mps2 = 0;  // the gain alone
  cell.state = fresh;
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  EXPECT_EQ(cell.out.speed_scale, 1.0);
  EXPECT_NEAR(scaled.normalized().dot(cell.out.qd_cmd.normalized()), 1.0, 1e-9);
}

TEST(ControlStep, JointPositionLimitsStopMotionIntoTheLimit) {
  Cell cell;
  cell.in.q_rad[3] = cell.model.q_min_rad[3] + 0.01;  // beyond the soft margin
  cell.params.k_p_per_s = 50;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < 200; ++k) {
    cell.in.goal_m = cell.ee + V(u(rng), u(rng), u(rng));
    cell.state = {};
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    ASSERT_GE(cell.out.qd_cmd[3], 0.0) << "joint 4 must not move further into its limit";
  }
}

// A command changed after the law (the supervisor's gate, whose projection
// can move one joint faster while it removes another pair's closing
// component; found by fuzz/cell_people) is scaled back into the law's
// limits by one factor: direction kept, every joint within its speed and
// position limits, and a half-space a q_dot <= b (b >= 0) that held still
// holds. Within them it is left alone, to the bit.
TEST(ControlStep, AGatedCommandIsScaledBackIntoTheJointLimits) {
  Cell cell;
  const auto& m = cell.model;
  const double dt = 0.001;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  int scaled = 0;
  for (int k = 0; k < 500; ++k) {
    Q q = cell.in.q_rad;
    if (k % 5 == 0) q[k % 7] = m.q_max_rad[k % 7] - 0.01;  // within the soft margin of a limit
    Q qd;
    for (int i = 0; i < 7; ++i) qd[i] = 1.3 * u(rng) * m.qd_max_radps[i];
    Q a;
    for (int i = 0; i < 7; ++i) a[i] = u(rng);
    const double b = std::max(a.dot(qd), 0.0) + 0.1 * std::abs(u(rng));  // it holds before
    const Q before = qd;
    const double t = law::scale_into_joint_limits(m, cell.params, q, dt, qd);
    ASSERT_GE(t, 0.0);
    ASSERT_LE(t, 1.0);
    bool within = true;
    for (int i = 0; i < 7; ++i) {
      const double allowed = law::allowed_speed(m, cell.params, q, dt, i, before[i] > 0);
      within = within && std::abs(before[i]) <= allowed;
      ASSERT_LE(std::abs(qd[i]), allowed) << "joint " << i << ", case " << k;
    }
    if (within) {
      ASSERT_EQ(t, 1.0);
      ASSERT_EQ(qd, before);
      continue;
    }
    ++scaled;
    ASSERT_LT(t, 1.0);
    ASSERT_LE(a.dot(qd), b + 1e-12) << "the half-space still holds";
    if (t > 0) {
      ASSERT_NEAR(qd.normalized().dot(before.normalized()), 1.0, 1e-12) << "the direction is kept";
    }
  }
  EXPECT_GT(scaled, 300) << "most of the draws are beyond a limit";
  // A joint at its soft limit, commanded into it: the whole command holds.
  Q q = cell.in.q_rad;
  q[1] = m.q_max_rad[1] - cell.params.q_limit_margin_rad;
  Q qd = Q::Constant(0.1);
  EXPECT_EQ(law::scale_into_joint_limits(m, cell.params, q, dt, qd), 0.0);
  EXPECT_TRUE(qd.isZero(0));
}

TEST(ControlStep, BadInputHoldsWithAClearError) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {
    Cell cell;
    cell.in.q_rad[2] = nan;
    EXPECT_EQ(cell.step(), sidestep::StepStatus::non_finite_input);
    EXPECT_EQ(cell.out.diag.input, sidestep::InputField::q);
    EXPECT_EQ(cell.out.diag.element, 2);
    EXPECT_TRUE(std::isnan(cell.out.diag.value));
    EXPECT_EQ(cell.out.qd_cmd, Q::Zero());
  }
  {
    Cell cell;
    cell.in.qd_radps[5] = std::numeric_limits<double>::infinity();
    EXPECT_EQ(cell.step(), sidestep::StepStatus::non_finite_input);
    EXPECT_EQ(cell.out.diag.input, sidestep::InputField::qd);
    EXPECT_EQ(cell.out.diag.element, 5);
  }
  {
    Cell cell;
    cell.in.goal_m.y() = nan;
    EXPECT_EQ(cell.step(), sidestep::StepStatus::non_finite_input);
    EXPECT_EQ(cell.out.diag.input, sidestep::InputField::goal_position);
    EXPECT_EQ(cell.out.diag.element, 1);
  }
  {
    Cell cell;
    cell.in.dt_ns = 0;
    EXPECT_EQ(cell.step(), sidestep::StepStatus::bad_time);
    EXPECT_EQ(cell.out.diag.input, sidestep::InputField::period);
  }
  {
    Cell cell;
    ASSERT_TRUE(cell.obstacles.push({V(1, 1, 1), V(1, 1, 1), 0.1}));
    ASSERT_TRUE(cell.obstacles.push({V(nan, 1, 1), V(1, 1, 1), 0.1}));
    EXPECT_EQ(cell.step(), sidestep::StepStatus::bad_obstacle);
    EXPECT_EQ(cell.out.diag.obstacle, 1);
    EXPECT_EQ(cell.out.diag.robot_capsule, -1);
    EXPECT_EQ(cell.out.qd_cmd, Q::Zero());
    EXPECT_FALSE(cell.state.initialized) << "an error leaves the state unchanged";
  }
  {
    Cell cell;
    cell.params.lambda_m = 0;
    EXPECT_EQ(cell.step(), sidestep::StepStatus::invalid_parameters);
    EXPECT_EQ(cell.out.diag.param, sidestep::ParamId::lambda_m);
    EXPECT_EQ(cell.out.diag.value, 0.0);
  }
  {
    Cell cell;
    cell.params.l2_m = cell.params.l1_m;
    EXPECT_EQ(cell.step(), sidestep::StepStatus::invalid_parameters);
    EXPECT_EQ(cell.out.diag.param, sidestep::ParamId::l1_m);
  }
  {
    Cell cell;
    cell.in.t_ns = ns(1.0);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    cell.in.t_ns = ns(0.5);  // the clock went backwards
    EXPECT_EQ(cell.step(), sidestep::StepStatus::bad_time);
    EXPECT_EQ(cell.out.diag.input, sidestep::InputField::time);
    EXPECT_EQ(cell.out.diag.time_ns, ns(0.5));
  }
}

TEST(ControlStep, PenetrationSaturatesAndStaysFinite) {
  Cell cell;
  // Obstacle through the TCP capsule, approaching fast.
  ASSERT_TRUE(
      cell.obstacles.push({cell.ee + V(-0.5, 0.02, 0), cell.ee + V(0.5, 0.02, 0), 0.066}, V(0, -2, 0), V(0, -2, 0)));
  for (int k = 0; k < 200; ++k) {
    cell.in.t_ns = ns(k * 0.004);
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
    ASSERT_LT(cell.out.d_min_m, 0.0);
    ASSERT_TRUE(sidestep::all_finite(cell.out.qd_cmd));
    ASSERT_LE(cell.out.v_rep_mod_mps, cell.params.v_rep_max_mps);
    ASSERT_EQ(cell.out.beta, 0.0);
  }
  EXPECT_LT(cell.out.v_rel_mps, 0.0);
}

TEST(ControlStep, OrientationKeepingHoldsTheToolOrientation) {
  Cell cell;
  cell.params.keep_orientation = true;
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(cell.model.chain, cell.in.q_rad, kin);
  cell.in.goal_R = Eigen::AngleAxisd(0.2, V::UnitZ()).toRotationMatrix() * kin.tcp.R;
  cell.in.goal_m = kin.tcp.p;
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  sidestep::Mat6N<double, 7> J;
  sidestep::eef_jacobian(kin, J);
  const sidestep::Vec6<double> tw = J * cell.out.qd_cmd;
  EXPECT_GT(tw.tail<3>().normalized().z(), 0.99);  // turns about +z towards the goal
  // Position held: the TCP barely translates while it turns (DLS couples a little).
  EXPECT_LT(tw.head<3>().norm(), 0.02 * tw.tail<3>().norm());
}

TEST(ControlStep, IsBitwiseDeterministic) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int trial = 0; trial < 100; ++trial) {
    Cell a, b;
    const V off(u(rng), u(rng), u(rng));
    for (Cell* c : {&a, &b}) {
      ASSERT_TRUE(c->obstacles.push({c->ee + off, c->ee + off + V(0.3, 0.1, 0), 0.05}, V(0.1, 0, 0), V(0, 0.2, 0)));
      c->in.qd_radps.setConstant(0.1);
    }
    ASSERT_EQ(a.step(), b.step());
    // Bit for bit (the claim), hence memcmp and not a value comparison.
    // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
    ASSERT_EQ(0, std::memcmp(a.out.qd_cmd.data(), b.out.qd_cmd.data(), sizeof(double) * 7));
  }
}

TEST(ControlStep, FloatBuildsAndAgreesWithDouble) {
  Cell cell;
  ASSERT_TRUE(cell.obstacles.push({cell.ee + V(-0.5, 0.25, 0), cell.ee + V(0.5, 0.25, 0), 0.066}));
  cell.in.t_ns = ns(0.5);
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  const auto mf = sidestep::make_iiwa<float>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::ControllerModel<float, 7> cmf;
  ASSERT_TRUE((sidestep::ControllerModel<float, 7>::make(mf, sidestep::AvoidanceParams<float>{}, cmf).ok()));
  sidestep::ControllerState<float> sf;
  sidestep::ControllerData<float, 7> df;
  sidestep::ObstacleSet<float> of;
  const auto& o = cell.obstacles[0];
  ASSERT_TRUE(of.push({o.a.cast<float>(), o.b.cast<float>(), float(o.radius)}));
  sidestep::StepInput<float, 7> inf;
  inf.q_rad = cell.in.q_rad.cast<float>();
  inf.dt_ns = 1'000'000;
  inf.t_ns = ns(0.5);
  inf.goal_m = cell.in.goal_m.cast<float>();
  sidestep::StepOutput<float, 7> outf;
  ASSERT_EQ(sidestep::control_step(cmf, sf, df, inf, of, outf), sidestep::StepStatus::ok);
  EXPECT_LT((outf.qd_cmd.cast<double>() - cell.out.qd_cmd).norm(), 1e-3);
}

}  // namespace

namespace {

TEST(ControlStep, RelativeVelocityIsLowPassFiltered) {
  // A human point approaching at 1 m/s appears at t = 0; the filtered v_rel
  // follows a first-order response with the configured time constant, and
  // tau = 0 passes the raw value through.
  for (double tau : {0.0, 0.1}) {
    Cell cell;
    cell.params.v_rel_filter_tau_s = tau;
    cell.in.goal_m = cell.ee;
    ASSERT_TRUE(cell.obstacles.push({cell.ee + V(-0.5, 0.6, 0), cell.ee + V(0.5, 0.6, 0), 0.05}));
    ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);  // no motion yet: v_rel = 0 seeds the filter
    EXPECT_EQ(cell.out.v_rel_mps, cell.out.v_rel_raw_mps);
    cell.obstacles.clear();
    ASSERT_TRUE(
        cell.obstacles.push({cell.ee + V(-0.5, 0.6, 0), cell.ee + V(0.5, 0.6, 0), 0.05}, V(0, -1, 0), V(0, -1, 0)));
    cell.in.qd_radps.setZero();
    double prev = 0;
    for (int k = 1; k <= 100; ++k) {
      cell.in.t_ns = k * cell.in.dt_ns;
      ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
      cell.in.qd_radps.setZero();  // robot still: the raw v_rel is -v_human . s = s_y
      ASSERT_NEAR(cell.out.v_rel_raw_mps, cell.out.s.y(), 1e-12);
      ASSERT_LT(cell.out.v_rel_raw_mps, -0.99);
      if (tau == 0) {
        ASSERT_EQ(cell.out.v_rel_mps, cell.out.v_rel_raw_mps);
      } else {
        ASSERT_LT(cell.out.v_rel_mps, prev);  // moves monotonically towards the raw value
        ASSERT_GT(cell.out.v_rel_mps, cell.out.v_rel_raw_mps);
        prev = cell.out.v_rel_mps;
      }
    }
    if (tau > 0) {
      // After 0.1 s = tau (100 steps of 1 ms): 1 - (1 - a)^100 with a = dt/(tau + dt).
      const double a = 0.001 / 0.101;
      EXPECT_NEAR(cell.out.v_rel_mps, cell.out.v_rel_raw_mps * (1 - std::pow(1 - a, 100)), 1e-9);
    }
  }
}

TEST(ControlStep, TheDampingPushesARetreatingRobotAtThePersonsOwnSpeed) {
  // A person's forearm closes at 0.8 m/s across y. The robot follows its
  // own command (the measured q_dot is the last one), so it moves away and
  // v_rel = u - h falls below the person's speed h. With k2_human = 1 v_rep2
  // damps at least h; with 0 (the paper) only the relative speed h - u.
  for (const double k2_human : {1.0, 0.0}) {
    Cell cell;
    cell.params.k2_human = k2_human;
    cell.params.v_rel_filter_tau_s = 0;  // v_rel is this cycle's: u - h exactly
    cell.in.goal_m = cell.ee;
    const V v_h(0, -0.8, 0);
    int retreating = 0;
    for (int k = 0; k < 40; ++k) {
      cell.obstacles.clear();
      const V at = cell.ee + V(0, 0.35 - 0.8 * k * 0.001, 0);
      ASSERT_TRUE(cell.obstacles.push({at + V(-0.5, 0, 0), at + V(0.5, 0, 0), 0.05}, v_h, v_h));
      cell.in.t_ns = k * cell.in.dt_ns;
      ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
      const sidestep::StepOutput<double, 7>& o = cell.out;
      ASSERT_NEAR(o.human_speed_towards_mps, 0.8 * -o.s.y(), 1e-12);
      const double relative = -o.v_rel_mps;  // h - u
      const double expected = o.c * cell.params.k2 * std::max({relative, k2_human * o.human_speed_towards_mps, 0.0});
      ASSERT_DOUBLE_EQ(o.v_rep2_mps, expected) << "k2_human " << k2_human << " cycle " << k;
      if (relative < o.human_speed_towards_mps - 1e-3 && o.c > 0) {  // the robot moves away
        ++retreating;
        if (k2_human > 0) {
          EXPECT_GT(o.v_rep2_mps, o.c * cell.params.k2 * relative) << "the floor binds while it retreats";
        }
      }
      cell.in.qd_radps = o.qd_cmd;  // the robot does what it was told
    }
    EXPECT_GT(retreating, 20) << "the scene must make the robot retreat";
  }
}

}  // namespace

namespace {

// --- The model is checked once, when it is made ------------------------------

TEST(ControllerModel, ADefaultModelIsRefusedByTheStep) {
  Cell cell;
  sidestep::ControllerModel<double, 7> unmade;
  EXPECT_FALSE(unmade.valid());
  EXPECT_EQ(sidestep::control_step(unmade, cell.state, cell.data, cell.in, cell.obstacles, cell.out),
            sidestep::StepStatus::model_not_validated);
  EXPECT_EQ(cell.out.qd_cmd, Q::Zero());
  EXPECT_FALSE(cell.state.initialized);
}

TEST(ControllerModel, EveryModelFaultIsNamed) {
  using sidestep::ModelField;
  struct Case {
    const char* what;
    void (*edit)(sidestep::RobotModel<double, 7>&);
    ModelField field;
    int element;
  };
  const Case cases[] = {
      {"no capsule", [](auto& m) { m.n_capsules = 0; }, ModelField::n_capsules, -1},
      {"too many", [](auto& m) { m.n_capsules = sidestep::kMaxRobotCapsules + 1; }, ModelField::n_capsules, -1},
      {"limits crossed", [](auto& m) { m.q_max_rad[4] = m.q_min_rad[4]; }, ModelField::q_limits, 4},
      {"limit NaN", [](auto& m) { m.q_min_rad[1] = std::nan(""); }, ModelField::q_limits, 1},
      {"speed 0", [](auto& m) { m.qd_max_radps[6] = 0; }, ModelField::qd_max, 6},
      {"speed inf", [](auto& m) { m.qd_max_radps[0] = INFINITY; }, ModelField::qd_max, 0},
      {"accel NaN", [](auto& m) { m.qdd_max_radps2[3] = std::nan(""); }, ModelField::qdd_max, 3},
      {"jerk < 0", [](auto& m) { m.qddd_max_radps3[5] = -1; }, ModelField::qdd_max, 5},
      {"accel inf", [](auto& m) { m.qdd_max_radps2[0] = INFINITY; }, ModelField::qdd_max, 0},
      {"link 8", [](auto& m) { m.capsules[1].link = 8; }, ModelField::capsule_link, 1},
      {"link -1", [](auto& m) { m.capsules[0].link = -1; }, ModelField::capsule_link, 0},
      {"radius < 0", [](auto& m) { m.capsules[2].radius_m = -0.01; }, ModelField::capsule_geometry, 2},
      {"endpoint NaN", [](auto& m) { m.capsules[2].b_local.x() = std::nan(""); }, ModelField::capsule_geometry, 2},
  };
  for (const Case& c : cases) {
    auto robot = sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
    c.edit(robot);
    sidestep::ControllerModel<double, 7> cm;
    const auto d = sidestep::ControllerModel<double, 7>::make(robot, P{}, cm);
    EXPECT_EQ(d.status, sidestep::StepStatus::invalid_model) << c.what;
    EXPECT_EQ(d.model, c.field) << c.what;
    EXPECT_EQ(d.element, c.element) << c.what;
    EXPECT_FALSE(cm.valid()) << c.what;
  }
  // And the unedited model is accepted.
  sidestep::ControllerModel<double, 7> cm;
  EXPECT_TRUE(
      (sidestep::ControllerModel<double, 7>::make(
           sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_14_r820, sidestep::IiwaFlange::none), P{}, cm)
           .ok()));
  EXPECT_TRUE(cm.valid());
}

TEST(Params, TheTableNamesEveryFieldAndItsDefault) {
  const P p{};
  ASSERT_EQ(sidestep::kParamCount, 24);
  for (int i = 0; i < sidestep::kParamCount; ++i) {
    const auto& info = sidestep::kParams[i];
    const auto id = static_cast<sidestep::ParamId>(i);
    EXPECT_EQ(sidestep::find_param(info.name), id) << info.name;
    EXPECT_EQ(p[id], info.default_value) << info.name;
    EXPECT_FALSE(info.unit.empty()) << info.name;
    EXPECT_TRUE(sidestep::in_range(info.range, info.default_value)) << info.name;
  }
  EXPECT_EQ(sidestep::find_param("no_such_gain"), sidestep::ParamId::none);
  // Access by id reaches the named member.
  P q{};
  q[sidestep::find_param("k1_mps")] = 0.25;
  EXPECT_EQ(q.k1_mps, 0.25);
  // Each range is enforced, one parameter at a time.
  for (int i = 0; i < sidestep::kParamCount; ++i) {
    const auto id = static_cast<sidestep::ParamId>(i);
    P bad{};
    bad[id] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(sidestep::first_invalid_param(bad), id) << sidestep::kParams[i].name;
    bad[id] = -1.0;
    EXPECT_EQ(sidestep::first_invalid_param(bad), id) << sidestep::kParams[i].name;
  }
  P frac{};
  frac.joint_speed_fraction = 1.5;
  EXPECT_EQ(sidestep::first_invalid_param(frac), sidestep::ParamId::joint_speed_fraction);
}

TEST(ControllerData, HoldsWhatTheStepComputed) {
  Cell cell;
  ASSERT_TRUE(cell.obstacles.push({cell.ee + V(-0.5, 0.3, 0), cell.ee + V(0.5, 0.3, 0), 0.066}));
  ASSERT_EQ(cell.step(), sidestep::StepStatus::ok);
  ASSERT_TRUE(cell.data.kinematics_valid);
  ASSERT_TRUE(cell.data.distance_valid);
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(cell.model.chain, cell.in.q_rad, kin);
  EXPECT_EQ(cell.data.kin.tcp.p, kin.tcp.p);
  EXPECT_EQ(cell.data.kin.tcp.R, kin.tcp.R);
  sidestep::RobotCapsuleSet<double> caps;
  sidestep::place_robot_capsules(cell.model, kin, caps);
  ASSERT_EQ(cell.data.robot.size(), caps.size());
  for (int i = 0; i < caps.size(); ++i) EXPECT_EQ(cell.data.robot[i].a, caps[i].a);
  EXPECT_EQ(cell.data.distance.closest.distance, cell.out.d_min_m);
  EXPECT_EQ(cell.data.distance.robot_index, cell.out.robot_capsule);
  sidestep::Mat3N<double, 7> J;
  sidestep::point_jacobian(kin, cell.model.capsules[cell.out.robot_capsule].link, cell.out.p_robot, J);
  EXPECT_EQ(cell.data.J_cp, J);
  sidestep::eef_position_jacobian(kin, J);
  EXPECT_EQ(cell.data.J_e_pos, J);
  // An error before the kinematics clears the flags: nothing stale is read.
  cell.in.q_rad[0] = std::nan("");
  EXPECT_NE(cell.step(), sidestep::StepStatus::ok);
  EXPECT_FALSE(cell.data.kinematics_valid);
  EXPECT_FALSE(cell.data.distance_valid);
}

TEST(ControlStep, TenHoursIntoAShiftFloatStepsAsAtTheStart) {
  // Time is integer nanoseconds: the law sees only differences, so a float
  // controller 10 h into a shift computes bit for bit what it computed at
  // t = 0. (A float second count has a resolution of 4 ms at 10 h.)
  const auto robot = sidestep::make_iiwa<float>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::ControllerModel<float, 7> cm;
  ASSERT_TRUE((sidestep::ControllerModel<float, 7>::make(robot, sidestep::AvoidanceParams<float>{}, cm).ok()));
  auto run = [&](std::int64_t t0_ns, std::vector<float>& trace) {
    sidestep::ControllerState<float> st;
    sidestep::ControllerData<float, 7> data;
    sidestep::StepInput<float, 7> in;
    sidestep::StepOutput<float, 7> out;
    sidestep::ObstacleSet<float> obstacles;
    in.q_rad << 0.0f, 0.6f, 0.0f, -1.2f, 0.0f, 1.0f, 0.0f;
    in.dt_ns = 1'000'000;
    sidestep::KinematicsData<float, 7> kin;
    sidestep::forward_kinematics(robot.chain, in.q_rad, kin);
    in.goal_m = kin.tcp.p + sidestep::Vec3<float>(0.0f, 0.05f, 0.0f);
    const sidestep::Vec3<float> o = kin.tcp.p + sidestep::Vec3<float>(0.0f, 0.3f, 0.0f);
    EXPECT_TRUE(obstacles.push(
        {o - sidestep::Vec3<float>(0.5f, 0.0f, 0.0f), o + sidestep::Vec3<float>(0.5f, 0.0f, 0.0f), 0.066f}));
    for (int k = 0; k < 300; ++k) {
      in.t_ns = t0_ns + k * in.dt_ns;
      in.avoidance_enabled = (k / 100) % 2 == 0;  // two controller switches
      ASSERT_EQ(sidestep::control_step(cm, st, data, in, obstacles, out), sidestep::StepStatus::ok);
      trace.push_back(out.gamma);
      for (int i = 0; i < 7; ++i) trace.push_back(out.qd_cmd[i]);
      in.q_rad += out.qd_cmd * 0.001f;
    }
  };
  std::vector<float> at_start, late;
  run(0, at_start);
  run(36'000 * std::int64_t{1'000'000'000}, late);
  ASSERT_EQ(at_start.size(), late.size());
  EXPECT_EQ(0, std::memcmp(at_start.data(), late.data(), at_start.size() * sizeof(float)));
  EXPECT_GT(*std::max_element(at_start.begin(), at_start.end()), 0.0f);
}

}  // namespace
