// The supervisor's gate with avoidance (core/supervisor_gate.hpp) on random
// scenes of up to eight pairs: the gated command closes no pair inside
// S_p(0) and none inside S_p faster than S_p allows, computed here from
// ISO/TS 15066's formula, not by the gate; it never grows the command; a
// command that already keeps every allowance passes untouched, bit for bit;
// and where the gate acts it keeps what does not close (the hold it
// replaces kept nothing).
#include <gtest/gtest.h>

#include <random>

#include "sidestep/core/sidestep.hpp"

namespace {

template <typename S>
struct Scene {
  sidestep::RobotModel<S, 7> robot =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::ControllerData<S, 7> data{};
  sidestep::StepOutput<S, 7> law{};
  sidestep::SupervisorGateSetup<S> setup{};
  S override_ratio = S(1);
  std::int64_t dt_ns = 10'000'000;
  std::array<sidestep::Mat3N<S, 7>, 8> J{};  ///< each pair's point Jacobian, [0] the law's closest pair
  int n = 0;                                 ///< pairs: [0] the closest, the rest in data.pairs
  std::array<sidestep::RepulsionPair<S>, 8> pair{};

  explicit Scene(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
    sidestep::VecN<S, 7> q;
    for (int j = 0; j < 7; ++j) q[j] = S(2.0 * u(rng));
    sidestep::forward_kinematics(robot.chain, q, data.kin);
    setup.estimate.error_m = S(0.02);
    setup.estimate.latency_ns = 20'000'000;
    override_ratio = unit(rng) < 0.7 ? S(1) : S(0.2 + 0.8 * unit(rng));
    n = 1 + static_cast<int>(unit(rng) * 8) % 8;
    for (int k = 0; k < n; ++k) {
      sidestep::RepulsionPair<S>& e = pair[k];
      e.robot_capsule = static_cast<int>(unit(rng) * 3) % 3;
      e.obstacle = k;
      const int link = robot.capsules[e.robot_capsule].link;
      e.p_robot = data.kin.frame[link].p + sidestep::Vec3<S>(S(0.1 * u(rng)), S(0.1 * u(rng)), S(0.1 * u(rng)));
      e.s = sidestep::Vec3<S>(S(u(rng)), S(u(rng)), S(u(rng))).normalized();
      e.d_m = S(0.6 * unit(rng) * unit(rng));  // more of them close
      e.human_speed_towards_mps = S(2.5 * unit(rng) - 0.5);
      sidestep::point_jacobian(data.kin, link, e.p_robot, J[k]);
    }
    law.robot_capsule = pair[0].robot_capsule;
    law.obstacle_capsule = pair[0].obstacle;
    law.d_min_m = pair[0].d_m;
    law.s = pair[0].s;
    law.human_speed_towards_mps = pair[0].human_speed_towards_mps;
    data.J_cp = J[0];
    data.n_pairs = n - 1;
    for (int k = 1; k < n; ++k) {
      data.pairs[k - 1] = pair[k];
      data.pair_J[k - 1] = J[k];
    }
    for (int j = 0; j < 7; ++j) law.qd_cmd[j] = S(u(rng));
  }

  /// Pair k's closing speed under the command qd at the override (m/s).
  S closing(int k, const sidestep::VecN<S, 7>& qd) const { return -(J[k] * (qd * override_ratio)).dot(pair[k].s); }

  /// ISO/TS 15066's S_p(0) and the robot speed towards the person that
  /// S_p allows at pair k, from the standard's formula.
  void allowance(int k, S& s_p_rest, S& allowed) const {
    const sidestep::SupervisorConfig<S>& c = setup.terms;
    const S t_r = S(1e-9) * static_cast<S>(setup.estimate.latency_ns + dt_ns) + c.extra_reaction_time_s;
    const S t_s = c.stopping_time_s * override_ratio;
    const S v_h = std::max(pair[k].human_speed_towards_mps, S(0));
    s_p_rest = v_h * (t_r + t_s) + c.intrusion_m + setup.estimate.error_m + c.robot_uncertainty_m;
    allowed = (pair[k].d_m - s_p_rest) / (t_r + t_s / S(2));
  }

  /// The gate's share; `people_bound`: what the gate says of the command
  /// (changed for a person's sake); `extra`: other limits (a fixture's).
  S gate(sidestep::VecN<S, 7>& qd, bool* people_bound = nullptr, const sidestep::HalfSpace<S, 7>* extra = nullptr,
         int n_extra = 0) const {
    sidestep::SupervisorGate<S, 7> g(setup);
    sidestep::GateInput<S, 7> x;
    x.dt_ns = dt_ns;
    x.override_ratio = override_ratio;
    x.law = &law;
    x.data = &data;
    x.extra = extra;
    x.n_extra = n_extra;
    sidestep::SupervisorOutput<S> out;
    const S share = g.gate(x, qd, out);
    if (people_bound != nullptr) *people_bound = g.people_bound();
    return share;
  }
};

template <typename S>
void check_random_scenes(double tol_mps) {
  std::mt19937_64 rng(20261224);
  int acted = 0, kept = 0, untouched = 0;
  for (int scene = 0; scene < 20000; ++scene) {
    const Scene<S> sc(rng);
    bool inside = true;
    for (int k = 0; k < sc.n; ++k) {
      S rest, allowed;
      sc.allowance(k, rest, allowed);
      const S c = sc.closing(k, sc.law.qd_cmd);
      inside = inside && (sc.pair[k].d_m < rest ? c <= S(-1e-9) : c <= allowed - S(1e-9));
    }
    sidestep::VecN<S, 7> qd = sc.law.qd_cmd;
    bool people_bound = false;
    const S share = sc.gate(qd, &people_bound);
    ASSERT_TRUE(qd.allFinite()) << "scene " << scene;
    // Only the people's half-spaces here: the gate says it acted exactly where it changed the command.
    EXPECT_EQ(people_bound, !(qd == sc.law.qd_cmd)) << "scene " << scene;
    ASSERT_GE(share, S(0));
    ASSERT_LE(share, S(1));
    EXPECT_LE(qd.norm(), sc.law.qd_cmd.norm() * S(1 + 1e-6)) << "scene " << scene;
    for (int k = 0; k < sc.n; ++k) {
      S rest, allowed;
      sc.allowance(k, rest, allowed);
      const S c = sc.closing(k, qd);
      if (sc.pair[k].d_m < rest) {
        EXPECT_LE(c, S(tol_mps)) << "scene " << scene << " pair " << k << ": closes inside S_p(0)";
      } else {
        EXPECT_LE(c, std::max(allowed, S(0)) + S(tol_mps)) << "scene " << scene << " pair " << k << ": faster than S_p";
      }
    }
    if (inside) {
      ++untouched;
      EXPECT_TRUE(qd == sc.law.qd_cmd) << "scene " << scene << ": nothing to remove";
    } else if (share < S(1)) {
      ++acted;
      if (qd.norm() > S(0.05) * sc.law.qd_cmd.norm()) ++kept;
    }
  }
  EXPECT_GT(untouched, 1000);
  EXPECT_GT(acted, 5000);
  EXPECT_GT(kept, acted / 2) << "the gate keeps what does not close";
}

TEST(SupervisorGate, TheGatedCommandKeepsEveryAllowanceDouble) { check_random_scenes<double>(1e-6); }
TEST(SupervisorGate, TheGatedCommandKeepsEveryAllowanceFloat) { check_random_scenes<float>(2e-5); }

// A fixture's limit (GateInput::extra) that changes a command every person's
// allowance keeps is not the gate acting for a person (CellOutput::
// supervisor_acted, the simulation's steps_supervisor_acted); a command
// that also closes on a person within S_p is.
TEST(SupervisorGate, AFixturesLimitAloneIsNotThePeoplesGate) {
  std::mt19937_64 rng(11);
  int fixture_only = 0, both = 0;
  for (int scene = 0; scene < 20000 && (fixture_only < 200 || both < 200); ++scene) {
    const Scene<double> sc(rng);
    sidestep::VecN<double, 7> qd = sc.law.qd_cmd;
    bool people_bound = true;
    (void)sc.gate(qd, &people_bound);
    // A fixture that refuses half of the command's own direction.
    sidestep::HalfSpace<double, 7> fixture;
    fixture.a = sc.law.qd_cmd.normalized();
    fixture.b = 0.5 * sc.law.qd_cmd.norm();
    sidestep::VecN<double, 7> with_fixture = sc.law.qd_cmd;
    bool bound_with_fixture = true;
    (void)sc.gate(with_fixture, &bound_with_fixture, &fixture, 1);
    EXPECT_EQ(bound_with_fixture, people_bound) << "scene " << scene << ": the fixture does not change the verdict";
    EXPECT_LE(fixture.a.dot(with_fixture), fixture.b + 1e-9) << "scene " << scene << ": the fixture's limit holds";
    if (!people_bound) {
      ++fixture_only;
      EXPECT_FALSE(with_fixture == sc.law.qd_cmd) << "scene " << scene << ": the fixture changed the command";
    } else {
      ++both;
    }
  }
  EXPECT_GE(fixture_only, 200);
  EXPECT_GE(both, 200);
}

// A retreat from every pair inside S_p is never touched, whatever the pairs.
TEST(SupervisorGate, ARetreatGoesOnWhole) {
  std::mt19937_64 rng(7);
  int retreats = 0;
  for (int scene = 0; scene < 20000 && retreats < 500; ++scene) {
    Scene<double> sc(rng);
    bool away = true;
    for (int k = 0; k < sc.n; ++k) away = away && sc.closing(k, sc.law.qd_cmd) <= 0.0;
    if (!away) continue;
    ++retreats;
    sidestep::VecN<double, 7> qd = sc.law.qd_cmd;
    EXPECT_EQ(sc.gate(qd), 1.0);
    EXPECT_TRUE(qd == sc.law.qd_cmd);
  }
  EXPECT_EQ(retreats, 500);
}

// With avoidance the gate keeps S_p beyond d_cr: a still person (S_p(0) is
// only Z_d + Z_r, 25 mm here) whom the robot approaches at 2 to 8 cm/s,
// 45 mm away, is within d_cr + S_p(0): the approach is removed. Judged on
// d_min alone (critical_m 0) it is allowed (S_p at 8 cm/s: 35 mm).
TEST(SupervisorGate, ItKeepsSpBeyondTheCriticalDistance) {
  std::mt19937_64 rng(3);
  int found = 0;
  for (int scene = 0; found < 200 && scene < 100000; ++scene) {
    Scene<double> sc(rng);
    sc.n = 1;
    sc.data.n_pairs = 0;
    sc.pair[0].d_m = 0.045;
    sc.pair[0].human_speed_towards_mps = 0.0;
    sc.law.d_min_m = 0.045;
    sc.law.human_speed_towards_mps = 0.0;
    const double c0 = sc.closing(0, sc.law.qd_cmd);
    if (c0 < 0.02 || c0 > 0.08) continue;  // approaching at 2 to 8 cm/s
    ++found;
    sidestep::VecN<double, 7> qd = sc.law.qd_cmd;
    sc.setup.critical_m = 0.0;
    EXPECT_EQ(sc.gate(qd), 1.0) << "45 mm is beyond S_p";
    qd = sc.law.qd_cmd;
    sc.setup.critical_m = 0.03;
    EXPECT_LT(sc.gate(qd), 1.0);
    EXPECT_LE(sc.closing(0, qd), 1e-6) << "within d_cr + S_p(0): no approach";
  }
  EXPECT_EQ(found, 200);
}

}  // namespace
