// libFuzzer target: the supervisor's gate with avoidance
// (core/supervisor_gate.hpp). Fuzzed pairs (separation, direction, the
// person's speed, the robot point), the law's command, the override, d_cr
// and S_p's terms (possibly NaN, inf, huge); the robot's pose from a grid.
// Invariants:
//   - the gated command is finite, the share kept in [0, 1], and the
//     command never grows;
//   - with every input finite: no pair inside d_cr + S_p(0) (the standard's
//     formula, computed here) is closed, none beyond it faster than S_p
//     allows, and a command that already keeps every allowance passes
//     untouched;
//   - a non-finite separation, speed or command: the command is exactly
//     zero (hold).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz_input.hpp"
#include "sidestep/core/sidestep.hpp"

namespace {

using S = double;
using Q = sidestep::VecN<S, 7>;

void check(bool ok, const char* what, double v = 0) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s (%.17g)\n", what, v);
    std::abort();
  }
}

constexpr int kPairs = 8;

struct Scene {
  sidestep::ControllerData<S, 7> data{};
  sidestep::StepOutput<S, 7> law{};
  sidestep::SupervisorGateSetup<S> setup{};
  std::array<sidestep::RepulsionPair<S>, kPairs> pair{};
  std::array<sidestep::Mat3N<S, 7>, kPairs> J{};
  int n = 0;
  S override_ratio = S(1);
  std::int64_t dt_ns = 0;
  bool finite = true;
};

/// The separation the gate keeps S_p beyond: d_cr.
S c_crit(const Scene& sc) { return sc.setup.critical_m; }

/// S_p(0) and the robot speed towards the person S_p allows at pair k,
/// beyond d_cr.
void allowance(const Scene& sc, int k, S& rest, S& allowed) {
  const sidestep::SupervisorConfig<S>& c = sc.setup.terms;
  const S t_r = S(1e-9) * static_cast<S>(sc.setup.estimate.latency_ns + sc.dt_ns) + c.extra_reaction_time_s;
  const S t_s = c.stopping_time_s * std::min(std::max(sc.override_ratio, S(0)), S(1));
  const S v_h = std::max(sc.pair[k].human_speed_towards_mps, S(0));
  rest = v_h * (t_r + t_s) + c.intrusion_m + std::max(sc.setup.estimate.error_m, S(0)) + c.robot_uncertainty_m;
  allowed = (sc.pair[k].d_m - c_crit(sc) - rest) / (t_r + t_s / S(2));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sidestep::fuzz::Input in(data, size);
  const int mode = in.byte();
  static const auto robot =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  Scene sc;
  Q q;
  for (int j = 0; j < 7; ++j) q[j] = 0.05 * static_cast<std::int8_t>(in.byte());  // finite: the law's input
  sidestep::forward_kinematics(robot.chain, q, sc.data.kin);
  // S_p's terms: the defaults, or fuzzed (kept >= 0 and finite, as validate()
  // requires of a board) when asked.
  const int tweak = in.byte();
  auto term = [&](S& t) {
    const S v = std::abs(in.number(1 + mode % 2));
    if (std::isfinite(v)) t = v;
  };
  if (tweak & 1) term(sc.setup.terms.stopping_time_s);
  if (tweak & 2) term(sc.setup.terms.extra_reaction_time_s);
  if (tweak & 4) term(sc.setup.terms.robot_uncertainty_m);
  if (tweak & 8) term(sc.setup.estimate.error_m);
  sc.setup.estimate.latency_ns = (tweak & 16) ? std::int64_t(in.byte()) * 1'000'000 : 0;
  sc.dt_ns = std::int64_t(1 + in.byte()) * 1'000'000;
  sc.override_ratio = (tweak & 32) ? S(in.byte()) / S(255) : S(1);
  sc.setup.critical_m = (tweak & 64) ? S(in.byte()) / S(1000) : S(0.03);  // d_cr: 0 to 0.255 m
  sc.n = 1 + in.byte() % kPairs;
  for (int k = 0; k < sc.n; ++k) {
    sidestep::RepulsionPair<S>& e = sc.pair[k];
    e.robot_capsule = in.byte() % robot.n_capsules;
    e.obstacle = k;
    const int link = robot.capsules[e.robot_capsule].link;
    e.p_robot = sc.data.kin.frame[link].p + sidestep::Vec3<S>(0.01 * static_cast<std::int8_t>(in.byte()),
                                                              0.01 * static_cast<std::int8_t>(in.byte()),
                                                              0.01 * static_cast<std::int8_t>(in.byte()));
    e.s = sidestep::Vec3<S>(in.number(mode), in.number(mode), in.number(mode));
    const S norm = e.s.norm();
    e.s = std::isfinite(norm) && norm > S(1e-6) ? sidestep::Vec3<S>(e.s / norm) : sidestep::Vec3<S>::UnitZ();
    e.d_m = in.number(mode);
    e.human_speed_towards_mps = in.number(mode);
    sc.finite = sc.finite && std::isfinite(e.d_m) && std::isfinite(e.human_speed_towards_mps);
    sidestep::point_jacobian(sc.data.kin, link, e.p_robot, sc.J[k]);
  }
  sc.law.robot_capsule = sc.pair[0].robot_capsule;
  sc.law.obstacle_capsule = 0;
  sc.law.d_min_m = sc.pair[0].d_m;
  sc.law.s = sc.pair[0].s;
  sc.law.human_speed_towards_mps = sc.pair[0].human_speed_towards_mps;
  sc.data.J_cp = sc.J[0];
  sc.data.n_pairs = sc.n - 1;
  for (int k = 1; k < sc.n; ++k) {
    sc.data.pairs[k - 1] = sc.pair[k];
    sc.data.pair_J[k - 1] = sc.J[k];
  }
  for (int j = 0; j < 7; ++j) sc.law.qd_cmd[j] = in.number(mode);
  const bool command_finite = sc.law.qd_cmd.allFinite();

  sidestep::SupervisorGate<S, 7> gate(sc.setup);
  sidestep::GateInput<S, 7> x;
  x.dt_ns = sc.dt_ns;
  x.override_ratio = sc.override_ratio;
  x.law = &sc.law;
  x.data = &sc.data;
  sidestep::SupervisorOutput<S> out;
  Q qd = sc.law.qd_cmd;
  const S share = gate.gate(x, qd, out);
  check(qd.allFinite(), "gated command finite");
  check(share >= S(0) && share <= S(1), "share in [0, 1]", share);
  if (!command_finite || !sc.finite) {
    check(qd.isZero(0), "a non-finite pair or command holds");
    return 0;
  }
  const S n0 = sc.law.qd_cmd.norm();
  if (!std::isfinite(n0)) return 0;  // beyond any joint speed limit: only finite
  // (stableNorm: a tiny command's squares are subnormal.)
  const S n0s = sc.law.qd_cmd.stableNorm();
  check(qd.stableNorm() <= n0s * S(1 + 1e-9) + S(1e-300), "the command never grows", qd.stableNorm() - n0s);
  // The closing speeds, at the scale of the command and the Jacobian.
  bool inside = true;
  for (int k = 0; k < sc.n; ++k) {
    S rest, allowed;
    allowance(sc, k, rest, allowed);
    const S a_scale = (sc.J[k].transpose() * sc.pair[k].s).norm() * sc.override_ratio;
    const S tol = S(1e-6) + S(1e-9) * a_scale * n0;
    const S c0 = -(sc.J[k] * (sc.law.qd_cmd * sc.override_ratio)).dot(sc.pair[k].s);
    const S c = -(sc.J[k] * (qd * sc.override_ratio)).dot(sc.pair[k].s);
    if (!(sc.override_ratio > S(0))) continue;  // no motion at all: nothing to remove
    if (!std::isfinite(rest) || !std::isfinite(allowed)) {
      inside = false;  // huge terms: the checks below would not be exact
      continue;
    }
    if (sc.pair[k].d_m - c_crit(sc) < rest) {
      check(c <= tol, "no pair inside S_p(0) is closed", c);
      inside = inside && c0 <= -tol;
    } else {
      check(c <= std::max(allowed, S(0)) + tol, "no pair closed faster than S_p allows", c - allowed);
      inside = inside && c0 <= allowed - tol;
    }
  }
  if (inside) check(qd == sc.law.qd_cmd, "a command that keeps every allowance passes untouched");
  return 0;
}
