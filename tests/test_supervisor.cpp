// The supervisor (core/supervisor.hpp): ISO/TS 15066's protective
// separation distance S_p = S_h + S_r + S_s + C + Z_d + Z_r and its
// verdict. Expected values are computed here from the standard's formula
// with the test's own numbers, in long double.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "sidestep/core/supervisor.hpp"

namespace {

using sidestep::SupervisorVerdict;
using Config = sidestep::SupervisorConfig<double>;
using Input = sidestep::SupervisorInput<double>;
using Output = sidestep::SupervisorOutput<double>;

long double iso_sp(long double v_h, long double v_r, long double t_r, long double t_s, long double c, long double z_d,
                   long double z_r) {
  return v_h * (t_r + t_s) + v_r * t_r + v_r * t_s / 2 + c + z_d + z_r;
}

Config config() {
  Config c;
  c.extra_reaction_time_s = 0.03;
  c.stopping_time_s = 0.25;
  c.intrusion_m = 0.01;
  c.robot_uncertainty_m = 0.005;
  return c;
}

TEST(Supervisor, TermsAreTheStandardsFormula) {
  const Config c = config();
  Input in;
  in.human_speed_mps = 1.2;
  in.robot_speed_towards_mps = 0.4;
  in.stop_fraction = 0.8;
  in.reaction_time_s = 0.05;
  in.human_uncertainty_m = 0.02;
  in.separation_m = 10;
  Output out;
  sidestep::supervise(c, in, out);
  const long double t_r = 0.05L + 0.03L, t_s = 0.25L * 0.8L;
  const auto& t = out.terms;
  EXPECT_DOUBLE_EQ(t.t_r_s, double(t_r));
  EXPECT_DOUBLE_EQ(t.t_s_s, double(t_s));
  EXPECT_DOUBLE_EQ(t.s_h_m, double(1.2L * (t_r + t_s)));
  EXPECT_DOUBLE_EQ(t.s_r_m, double(0.4L * t_r));
  EXPECT_DOUBLE_EQ(t.s_s_m, double(0.4L * t_s / 2));
  EXPECT_DOUBLE_EQ(t.s_p_m, double(iso_sp(1.2L, 0.4L, t_r, t_s, 0.01L, 0.02L, 0.005L)));
  EXPECT_DOUBLE_EQ(t.s_p_rest_m, double(iso_sp(1.2L, 0, t_r, t_s, 0.01L, 0.02L, 0.005L)));
  EXPECT_EQ(out.verdict, SupervisorVerdict::ok);
  EXPECT_EQ(out.speed_scale, 1.0);
}

TEST(Supervisor, VerdictsAndTheSlowScaleOverRandomScenes) {
  const Config c = config();
  std::mt19937_64 rng(15066);
  std::uniform_real_distribution<double> u(0, 1);
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < 100000; ++i) {
    Input in;
    in.human_speed_mps = u(rng) * 3 - 0.5;  // some move away
    in.robot_speed_towards_mps = u(rng) * 1.5 - 0.3;
    in.stop_fraction = u(rng);
    in.reaction_time_s = u(rng) * 0.2;
    in.human_uncertainty_m = u(rng) * 0.1;
    in.separation_m = u(rng) * 1.5;
    if (i % 100 == 0) in.robot_speed_towards_mps = 0;  // degenerate: at rest
    Output out;
    sidestep::supervise(c, in, out);
    ASSERT_TRUE(out.input_valid);
    const long double v_h = std::max(in.human_speed_mps, 0.0);
    const long double v_r = std::max(in.robot_speed_towards_mps, 0.0);
    const long double t_r = in.reaction_time_s + 0.03L, t_s = 0.25L * in.stop_fraction;
    const long double sp = iso_sp(v_h, v_r, t_r, t_s, 0.01L, in.human_uncertainty_m, 0.005L);
    const long double sp0 = iso_sp(v_h, 0, t_r, t_s, 0.01L, in.human_uncertainty_m, 0.005L);
    const long double d = in.separation_m;
    ++counts[int(out.verdict)];
    switch (out.verdict) {
      case SupervisorVerdict::ok:
        ASSERT_GE(d, sp - 1e-12L) << i;
        ASSERT_EQ(out.speed_scale, 1.0);
        break;
      case SupervisorVerdict::slow: {
        ASSERT_LT(d, sp + 1e-12L) << i;
        ASSERT_GE(d, sp0 - 1e-12L) << i;
        ASSERT_GT(out.speed_scale, -1e-15);
        ASSERT_LE(out.speed_scale, 1.0);
        // The scale is the largest that satisfies S_p(k v_r) <= d.
        const long double at_k = iso_sp(v_h, v_r * out.speed_scale, t_r, t_s, 0.01L, in.human_uncertainty_m, 0.005L);
        ASSERT_NEAR(double(at_k), double(d), 1e-12) << i;
        break;
      }
      case SupervisorVerdict::protective_stop:
        ASSERT_LT(d, sp0 + 1e-12L) << i;
        ASSERT_EQ(out.speed_scale, 0.0);
        break;
    }
  }
  // The random set reaches every verdict often.
  for (const int n : counts) EXPECT_GT(n, 5000);
}

TEST(Supervisor, UnknownInputsStop) {
  const Config c = config();
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (int field = 0; field < 6; ++field) {
    for (const double b : bad) {
      Input in;
      in.separation_m = 1;
      double* f[] = {&in.separation_m,  &in.human_speed_mps, &in.robot_speed_towards_mps,
                     &in.stop_fraction, &in.reaction_time_s, &in.human_uncertainty_m};
      *f[field] = b;
      Output out;
      sidestep::supervise(c, in, out);
      EXPECT_FALSE(out.input_valid) << field;
      EXPECT_EQ(out.verdict, SupervisorVerdict::protective_stop) << field;
      EXPECT_EQ(out.speed_scale, 0.0);
    }
  }
}

TEST(Supervisor, Iso13855SpeedsWhenTheSpeedIsNotMonitored) {
  Config c = config();
  c.iso13855_human_speed = true;
  Input in;
  in.human_speed_mps = 0.1;  // measured, but not trusted in this mode
  Output out;
  in.separation_m = 0.5;
  sidestep::supervise(c, in, out);
  EXPECT_EQ(out.terms.v_h_mps, 2.0);  // within 0.5 m: the hand speed
  in.separation_m = 0.51;
  sidestep::supervise(c, in, out);
  EXPECT_EQ(out.terms.v_h_mps, 1.6);  // beyond: walking
  in.human_speed_mps = 2.5;           // measured faster than ISO 13855's speeds: the measurement counts
  sidestep::supervise(c, in, out);
  EXPECT_EQ(out.terms.v_h_mps, 2.5);
}

}  // namespace
