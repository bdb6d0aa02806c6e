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

}  // namespace
