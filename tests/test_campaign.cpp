// The randomised campaigns' draw: no person starts within d_cr of the
// robot's start pose. Draws only (no runs): thousands per cell are cheap.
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
// person at t = 0 is beyond d_cr of the robot. In the same draws without the
// rule, some people started within it (the rule acts), and a draw that
// needed no redraw is the same as before (the seeds keep their meaning).
TEST(CampaignDraw, NoPersonStartsWithinTheCriticalDistance) {
  for (const char* name : {"config1-xy", "config1-y", "config1-z", "config3"}) {
    const Scenario base = load(name);
    ASSERT_FALSE(base.humans.empty());
    const auto robot = robot_start_capsules(base);
    ASSERT_GT(robot.size(), 0);
    long long redraws = 0;
    int runs_redrawn = 0;
    double worst = 1e9;
    for (const int people : {1, 3}) {
      CampaignLimits lim;
      lim.people_min = 1;
      lim.people_max = people;
      for (int run = 0; run < 3000; ++run) {
        int again = 0;
        const Scenario s = randomise(base, 11, run, lim, &robot, &again);
        redraws += again;
        if (again > 0) ++runs_redrawn;
        for (const auto& h : s.humans) {
          const double c = start_clearance_m(robot, h);
          worst = std::min(worst, c);
          ASSERT_GT(c, base.params.d_cr_m) << name << " run " << run << " people " << people;
        }
        if (again == 0 && people == 1) {
          // Without a redraw, the person is the one the seed always gave.
          const Scenario first = randomise(base, 11, run, lim, &robot, nullptr);
          ASSERT_EQ(first.humans.size(), 1u);
          ASSERT_EQ(first.humans[0].keyframes.size(), s.humans[0].keyframes.size());
          EXPECT_EQ(first.humans[0].keyframes[0].pose.x_m, s.humans[0].keyframes[0].pose.x_m);
        }
      }
    }
    std::printf("%s: 6000 draws (1 and 1-3 people), %lld people redrawn in %d runs, closest start %.3f m (d_cr %.3f)\n",
                name, redraws, runs_redrawn, worst, base.params.d_cr_m);
  }
}

// The rule is what keeps them out: the same draws against no robot (nothing
// to redraw for) put a person within d_cr of the real robot's start pose in
// the runs the rule redrew.
TEST(CampaignDraw, WithoutTheRuleTheRedrawnRunsStartTooClose) {
  const Scenario base = load("config1-y");
  const auto robot = robot_start_capsules(base);
  const sidestep::RobotCapsuleSet<double> nothing;
  int found = 0;
  for (const int people : {1, 3}) {
    CampaignLimits lim;
    lim.people_max = people;
    for (int run = 0; run < 3000; ++run) {
      int again = 0;
      (void)randomise(base, 11, run, lim, &robot, &again);
      if (again == 0) continue;
      int none = 0;
      const Scenario blind = randomise(base, 11, run, lim, &nothing, &none);
      EXPECT_EQ(none, 0);
      double closest = 1e9;
      for (const auto& h : blind.humans) closest = std::min(closest, start_clearance_m(robot, h));
      std::printf("config1-y seed 11 run %d (%d people): without the rule a person starts %.3f m from the robot\n", run,
                  static_cast<int>(blind.humans.size()), closest);
      EXPECT_LE(closest, base.params.d_cr_m);
      ++found;
    }
  }
  EXPECT_GT(found, 0) << "no redraw in 6000 draws: this test no longer shows the rule";
}

}  // namespace
