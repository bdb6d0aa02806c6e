// The randomised campaigns' draw: every person starts beyond the robot's
// protective separation distance S_p(0) at their speed, kept beyond d_cr,
// from its start pose. Draws only (no runs): thousands per cell are cheap.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "campaign.hpp"

namespace {

using namespace sidestep::sim;

Scenario load(const std::string& name) {
  std::string err;
  auto s = load_scenario(name, err);
  EXPECT_TRUE(s.has_value()) << err;
  return s ? *s : Scenario{};
}

// Every shipped configuration-1 and 3 cell, one and several people: every
// person at t = 0 is beyond d_cr + S_p(0) at their speed (S_p recomputed
// here from ISO/TS 15066's formula with the cell's terms). In the
// same draws without the rule, some people started within it (the rule
// acts), and a draw that needed no redraw is the same as before (the seeds
// keep their meaning).
TEST(CampaignDraw, EveryPersonStartsBeyondTheProtectiveSeparationDistance) {
  for (const char* name : {"config1-xy", "config1-y", "config1-z", "config2", "config3"}) {
    const Scenario base = load(name);
    ASSERT_FALSE(base.humans.empty());
    const StartRule rule = start_rule(base);
    ASSERT_GT(rule.robot.size(), 0);
    // The cell's T_r (estimate latency 0, one period, the shaper's lag) and
    // T_s (the longest of the stop ramp, the stopping time and the shaper's
    // full stop) are at least the period and the ramp: S_p(0) grows by at
    // least that per m/s, and at rest it is Z_d + Z_r + C.
    const auto& sv = base.cell.supervisor;
    EXPECT_GE(rule.s_p_per_speed_s, 1.0 / base.rate_hz + std::max(sv.stopping_time_s, base.cell.stop.ramp_s) - 1e-12);
    EXPECT_NEAR(rule.s_p_rest_m, sv.robot_uncertainty_m + sv.intrusion_m, 1e-12);
    long long redraws = 0;
    int runs_redrawn = 0;
    double worst = 1e9;
    for (const int people : {1, 3}) {
      CampaignLimits lim;
      lim.people_min = 1;
      lim.people_max = people;
      for (int run = 0; run < 3000; ++run) {
        int again = 0;
        const Scenario s = randomise(base, 11, run, lim, &rule, &again);
        redraws += again;
        if (again > 0) ++runs_redrawn;
        for (const auto& h : s.humans) {
          const double c = start_clearance_m(rule.robot, h);
          const double v = start_speed_mps(h);
          const double need = base.params.d_cr_m + sv.robot_uncertainty_m + sv.intrusion_m + v * rule.s_p_per_speed_s;
          worst = std::min(worst, c - need);
          ASSERT_GT(c, need) << name << " run " << run << " people " << people << " speed " << v;
        }
        if (again == 0 && people == 1) {
          // Without a redraw, the person is the one the seed always gave.
          const Scenario first = randomise(base, 11, run, lim, &rule, nullptr);
          ASSERT_EQ(first.humans.size(), 1u);
          ASSERT_EQ(first.humans[0].keyframes.size(), s.humans[0].keyframes.size());
          EXPECT_EQ(first.humans[0].keyframes[0].pose.x_m, s.humans[0].keyframes[0].pose.x_m);
        }
      }
    }
    std::printf(
        "%s: 6000 draws (1 and 1-3 people), %lld people redrawn in %d runs, smallest margin over d_cr + S_p(0) %.3f m "
        "(S_p(0) = %.3f m + %.3f s x v)\n",
        name, redraws, runs_redrawn, worst, rule.s_p_rest_m, rule.s_p_per_speed_s);
    EXPECT_GT(worst, 0.0);
  }
}

// The rule is what keeps them out: the same draws without it (no robot,
// nothing to redraw for) put a person within S_p(0) of the real robot's
// start pose in the runs the rule redrew.
TEST(CampaignDraw, WithoutTheRuleTheRedrawnRunsStartTooClose) {
  const Scenario base = load("config1-y");
  const StartRule rule = start_rule(base);
  const StartRule none_rule;  // no robot
  int found = 0;
  for (const int people : {1, 3}) {
    CampaignLimits lim;
    lim.people_max = people;
    for (int run = 0; run < 3000; ++run) {
      int again = 0;
      (void)randomise(base, 11, run, lim, &rule, &again);
      if (again == 0) continue;
      int none = 0;
      const Scenario blind = randomise(base, 11, run, lim, &none_rule, &none);
      EXPECT_EQ(none, 0);
      double worst = 1e9;
      for (const auto& h : blind.humans) worst = std::min(worst, rule.margin_m(h));
      if (found < 5) {
        std::printf("config1-y seed 11 run %d (%d people): without the rule a person starts %.3f m inside S_p(0)\n",
                    run, static_cast<int>(blind.humans.size()), -worst);
      }
      EXPECT_LE(worst, 0.0);
      ++found;
    }
  }
  EXPECT_GT(found, 0) << "no redraw in 6000 draws: this test no longer shows the rule";
}

// The path-bound reference (Summary::path_bound_time_s): with nobody near
// the path it finishes at the nominal time (to one period); with a person
// standing on the path's middle for the whole run it never passes them;
// with one who stands there and then leaves, it waits for them and no
// longer. The task-bound reference waits only at the path's end here.
TEST(PathBound, ItWaitsExactlyWhileAPersonCoversThePathAhead) {
  Scenario base = load("config1-xy");
  ASSERT_FALSE(base.path.empty());
  const double dt = 1.0 / base.rate_hz;
  auto with_person = [&](std::vector<std::pair<double, double>> where_x, double y = 0.02) {
    Scenario s = base;
    s.humans.resize(1);
    HumanScript& h = s.humans[0];
    const HumanKeyframe k0 = h.keyframes.front();
    h.keyframes.clear();
    for (const auto& [t, x] : where_x) {
      HumanKeyframe k = k0;
      k.t_s = t;
      k.pose.x_m = x;
      k.pose.y_m = y;  // 0.02: the path's middle, (0.59, 0.02, 0.25)
      k.pose.left = k.pose.right = sidestep::ArmAngles<double>{0.1, 0.0, 0.3};
      h.keyframes.push_back(k);
    }
    s.duration_s = 12;
    RunOptions opt;
    opt.keep_trace = false;
    return run(s, opt).summary;
  };
  const Summary far = with_person({{0.0, 5.0}});
  EXPECT_NEAR(far.path_bound_time_s, far.nominal_time_s, dt + 1e-9);
  const Summary stays = with_person({{0.0, 0.59}});
  EXPECT_EQ(stays.path_bound_time_s, -1.0) << "the torso covers the path's middle for the whole run";
  // Standing on the middle until t = 4 s, then gone at once (to 5 m by
  // 4.1 s): the reference reaches them at about half the nominal time and
  // waits until 4 s.
  const Summary leaves = with_person({{0.0, 0.59}, {4.0, 0.59}, {4.1, 5.0}});
  ASSERT_GT(leaves.path_bound_time_s, 0.0);
  EXPECT_GT(leaves.path_bound_time_s, 4.0 + 0.3) << "the rest of the path after the person left";
  EXPECT_LT(leaves.path_bound_time_s, 4.1 + leaves.nominal_time_s) << "no waiting once they are gone";
  std::printf("path bound: far %.2f s (nominal %.2f), standing until 4 s: %.2f s\n", far.path_bound_time_s,
              far.nominal_time_s, leaves.path_bound_time_s);

  // The task-bound reference (Summary::task_bound_time_s) passes through a
  // person on the CA segment (config1-xy's only one), and waits only for
  // one at the path's end: (0.80, 0.30, 0.25).
  ASSERT_TRUE(base.path.front().avoidance_enabled);
  EXPECT_NEAR(far.task_bound_time_s, far.nominal_time_s, dt + 1e-9);
  // A person a quarter along the path, 0.5 m from its end, for the whole run.
  const Summary quarter = with_person({{0.0, 0.485}}, -0.12);
  EXPECT_EQ(quarter.path_bound_time_s, -1.0) << "the path passes through them";
  EXPECT_NEAR(quarter.task_bound_time_s, quarter.nominal_time_s, dt + 1e-9) << "avoidance may go round them";
  EXPECT_LE(leaves.task_bound_time_s, leaves.path_bound_time_s) << "it never waits where the path bound does not";
  const Summary at_end = with_person({{0.0, 0.80}, {4.0, 0.80}, {4.1, 5.0}}, 0.30);
  EXPECT_GT(at_end.path_bound_time_s, at_end.task_bound_time_s + 0.5) << "the path bound waits where the reach begins";
  EXPECT_GT(at_end.task_bound_time_s, 4.0) << "the end is covered until 4 s";
  EXPECT_LT(at_end.task_bound_time_s, 4.1 + dt + 1e-9) << "and no longer";
  const Summary end_always = with_person({{0.0, 0.80}}, 0.30);
  EXPECT_EQ(end_always.task_bound_time_s, -1.0) << "the end covered for the whole run";
}

}  // namespace
