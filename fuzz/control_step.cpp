// libFuzzer target: the control step. Arbitrary joint states, times, goals,
// gains, obstacle capsules and estimate bounds (possibly NaN, inf, huge).
// The supervisor runs on each step's closest pair with fuzzed speeds; the
// repulsion is the paper's closest pair or all pairs (up to 24 obstacle
// capsules, several people); the shaper shapes each command.
// Invariants:
//   - status ok: every command is finite and within its joint speed limit,
//     d_cr_effective is not below d_cr, the effective gamma is in [0, 1],
//     a frozen integral does not move and the integral stays within
//     0.5 K_p i_band (the goal's velocity and the freeze are fuzzed too);
//   - all pairs: at most kMaxRepulsionPairs, every weight in [0, 1], every
//     pair's repulsion finite and >= 0, the pairs in (obstacle, robot
//     capsule) order, and the set distance the pair list computed exactly
//     min_distance's;
//   - the shaper: every shaped command finite, within the speed limit, its
//     acceleration and jerk within the model's bounds;
//   - the supervisor: scale in [0, 1], ok only at or beyond S_p, a stop
//     has scale 0, and a non-finite input stops;
//   - any other status: the command is exactly zero (hold) and the state is
//     unchanged.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <cstdlib>

#include "fuzz_input.hpp"
#include "sidestep/core/sidestep.hpp"

namespace {

void check(bool ok, const char* what, double v = 0) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s (%.17g)\n", what, v);
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using S = double;
  sidestep::fuzz::Input in(data, size);
  const int mode = in.byte();
  const bool big = in.byte() & 1;
  static const auto model7 =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric);
  static const auto model14 =
      sidestep::make_iiwa<S>(sidestep::IiwaVariant::lbr_iiwa_14_r820, sidestep::IiwaFlange::none);
  const auto& model = big ? model14 : model7;

  sidestep::AvoidanceParams<S> p;
  const int tweak = in.byte();
  // Perturb a few gains (possibly into invalid values) when asked.
  if (tweak & 1) p.d_cr_m = in.number(mode);
  if (tweak & 2) p.d1_m = in.number(mode);
  if (tweak & 4) p.k1_mps = in.number(mode);
  if (tweak & 8) p.lambda_m = in.number(mode);
  if (tweak & 16) p.k_p_per_s = in.number(mode);
  if (tweak & 32) p.v_rep_max_mps = in.number(mode);
  p.keep_orientation = tweak & 64;
  p.k2_human = (in.last_byte() & 1) ? S(1) : S(0);  // the damping's floor at the person's speed, on or off
  p.repulsion = (tweak & 128) ? sidestep::RepulsionMode::closest_pair : sidestep::RepulsionMode::all_pairs;

  // The model is checked once; an invalid one must be refused by make and
  // then by every step.
  sidestep::ControllerModel<S, 7> cm;
  const auto made = sidestep::ControllerModel<S, 7>::make(model, p, cm);
  check(made.ok() == cm.valid(), "make reports what it made");
  check(made.ok() || made.status == sidestep::StepStatus::invalid_parameters, "only the gains were perturbed");
  sidestep::ControllerState<S> state;
  sidestep::ControllerData<S, 7> work;
  sidestep::ObstacleSet<S> obstacles;
  const int n_obstacles = in.byte() % 25;
  for (int k = 0; k < n_obstacles; ++k) {
    sidestep::Capsule<S> c;
    for (int i = 0; i < 3; ++i) c.a[i] = in.number(mode);
    for (int i = 0; i < 3; ++i) c.b[i] = in.number(mode);
    c.radius = in.number(mode);
    sidestep::Vec3<S> va, vb;
    for (int i = 0; i < 3; ++i) va[i] = in.number(mode);
    for (int i = 0; i < 3; ++i) vb[i] = in.number(mode);
    (void)obstacles.push(c, va, vb);
  }
  sidestep::StepInput<S, 7> step;
  sidestep::StepOutput<S, 7> out;
  const int cycles = 1 + in.byte() % 4;
  // Arbitrary numbers of seconds to integer nanoseconds, any sign, clamped
  // to +-1e18 ns (32 years) so that the harness itself cannot overflow.
  auto to_ns = [](S sec) -> std::int64_t {
    if (!(sec == sec)) return 0;
    const S x = sec * S(1e9);
    if (x > S(1e18)) return std::int64_t{1'000'000'000'000'000'000};
    if (x < S(-1e18)) return -std::int64_t{1'000'000'000'000'000'000};
    return static_cast<std::int64_t>(x);
  };
  std::int64_t t = 0;
  sidestep::MotionBounds<S, 7> limits;
  limits.qd_max_radps = model.qd_max_radps;
  limits.qdd_max_radps2 = model.qdd_max_radps2;
  limits.qddd_max_radps3 = model.qddd_max_radps3;
  sidestep::ShaperState<S, 7> shaper;
  sidestep::VecN<S, 7> shaped_prev = sidestep::VecN<S, 7>::Zero(), accel_prev = sidestep::VecN<S, 7>::Zero();
  const S shape_dt = (in.byte() & 1) ? S(0.001) : S(0.04);
  int shaped = 0;  // commands the shaper has shaped
  for (int n = 0; n < cycles; ++n) {
    for (int i = 0; i < 7; ++i) step.q_rad[i] = in.number(mode) * 2.0;
    for (int i = 0; i < 7; ++i) step.qd_radps[i] = in.number(mode);
    for (int i = 0; i < 3; ++i) step.goal_m[i] = in.number(mode);
    // The goal's velocity (fed forward) and a frozen integral (the cell
    // after a stop): any values.
    const int goal_bits = in.byte();
    for (int i = 0; i < 3; ++i) step.goal_velocity_mps[i] = (goal_bits & 1) ? in.number(mode) : S(0);
    step.freeze_integral = (goal_bits & 2) != 0;
    step.dt_ns = (in.byte() & 1) ? to_ns(in.number(mode)) : 40'000'000;
    t = (in.byte() & 1) ? to_ns(in.number(mode)) : t + 40'000'000;
    step.t_ns = t;
    step.avoidance_enabled = in.byte() & 1;
    // d_cr_effective's inputs: the estimate's error bound and latency (any
    // value; negative, NaN and inf must be refused by name).
    const int bounds = in.byte();
    step.estimate_error_m = (bounds & 1) ? in.number(mode) : S(0);
    step.latency_ns = (bounds & 2) ? to_ns(in.number(mode)) : 0;
    const sidestep::ControllerState<S> before = state;
    const auto st = sidestep::control_step(cm, state, work, step, obstacles, out);
    if (st == sidestep::StepStatus::ok) {
      for (int i = 0; i < 7; ++i) {
        check(std::isfinite(out.qd_cmd[i]), "finite command", out.qd_cmd[i]);
        check(std::abs(out.qd_cmd[i]) <= model.qd_max_radps[i], "within speed limit", out.qd_cmd[i]);
      }
      check(step.estimate_error_m >= 0 && step.latency_ns >= 0, "bad bounds are refused");
      check(!(out.d_cr_eff_m < cm.params().d_cr_m), "d_cr_effective never below d_cr", out.d_cr_eff_m);
      check(out.gamma >= 0 && out.gamma <= 1, "effective gamma in [0, 1]", out.gamma);
      check(out.n_pairs >= 0 && out.n_pairs <= sidestep::kMaxRepulsionPairs, "pairs within capacity", out.n_pairs);
      for (int k = 0; k < work.n_pairs; ++k) {
        const auto& e = work.pairs[k];
        check(e.weight >= 0 && e.weight <= 1, "pair weight in [0, 1]", e.weight);
        check(std::isfinite(e.v_rep_mps) && e.v_rep_mps >= 0, "pair repulsion finite", e.v_rep_mps);
        const auto& f = work.pairs[k > 0 ? k - 1 : 0];
        check(k == 0 || f.obstacle < e.obstacle || (f.obstacle == e.obstacle && f.robot_capsule < e.robot_capsule),
              "pairs in (obstacle, robot capsule) order", k);
        check(!(e.d_m < work.distance.robot_min[e.robot_capsule]), "no pair closer than its capsule's minimum", e.d_m);
      }
      // The set distance (the all-pairs list computes it) is min_distance's.
      sidestep::SetDistance<S, sidestep::kMaxRobotCapsules> md;
      check(sidestep::min_distance(work.robot, obstacles, md) == sidestep::DistanceStatus::ok, "the sets are valid");
      check(md.robot_index == work.distance.robot_index && md.obstacle_index == work.distance.obstacle_index &&
                md.closest.distance == work.distance.closest.distance,
            "the set distance is min_distance's", work.distance.closest.distance);
      for (int i = 0; i < work.robot.size(); ++i) {
        check(md.robot_min[i] == work.distance.robot_min[i] &&
                  md.robot_min_obstacle[i] == work.distance.robot_min_obstacle[i],
              "each capsule's minimum is min_distance's", i);
      }
      // The shaper on this command (the measured speeds start it).
      (void)sidestep::shape_command(limits, shape_dt, out.qd_cmd, step.qd_radps, shaper);
      ++shaped;
      for (int i = 0; i < 7; ++i) {
        const S v = shaper.qd_radps[i];
        const S a = (v - shaped_prev[i]) / shape_dt;
        check(std::isfinite(v) && std::abs(v) <= model.qd_max_radps[i], "shaped within speed limit", v);
        // From the second command on (the first starts from the measured
        // speeds, which the fuzzer sets anywhere).
        check(shaped == 1 || std::abs(a) <= model.qdd_max_radps2[i] * S(1 + 1e-9) + S(1e-9),
              "shaped acceleration bounded", a);
        check(shaped <= 2 || std::abs(a - accel_prev[i]) <= model.qddd_max_radps3[i] * shape_dt * S(1 + 1e-9) + S(1e-9),
              "shaped jerk bounded", a - accel_prev[i]);
        accel_prev[i] = a;
      }
      shaped_prev = shaper.qd_radps;
      // The integral: unchanged when frozen, and never beyond half K_p x
      // i_band (where it could hold the TCP outside its own band).
      check(!step.freeze_integral || state.psi_i == before.psi_i, "a frozen integral does not move");
      const S psi_max = S(0.5) * cm.params().k_p_per_s * cm.params().i_band_m;
      check(state.psi_i.norm() <= psi_max * S(1.0001) || state.psi_i == before.psi_i, "integral bounded",
            state.psi_i.norm());
      // The supervisor on this step's pair, with fuzzed speeds and times.
      sidestep::SupervisorInput<S> si;
      si.separation_m = out.d_min_m;
      si.human_speed_mps = out.human_speed_towards_mps;
      si.robot_speed_towards_mps = in.number(mode);
      si.stop_fraction = in.number(mode);
      si.reaction_time_s = in.number(mode);
      si.human_uncertainty_m = step.estimate_error_m;
      sidestep::SupervisorOutput<S> so;
      sidestep::supervise(sidestep::SupervisorConfig<S>{}, si, so);
      check(so.speed_scale >= 0 && so.speed_scale <= 1, "supervisor scale in [0, 1]", so.speed_scale);
      check(so.input_valid || so.verdict == sidestep::SupervisorVerdict::protective_stop, "unknown input stops");
      check(so.verdict != sidestep::SupervisorVerdict::ok || (so.speed_scale == 1 && si.separation_m >= so.terms.s_p_m),
            "ok only beyond S_p", so.terms.s_p_m);
      check(so.verdict != sidestep::SupervisorVerdict::protective_stop || so.speed_scale == 0, "a stop stops");
    } else {
      check(out.qd_cmd.isZero(0), "hold on error");
      check(made.ok() || st == sidestep::StepStatus::model_not_validated, "an unmade model is refused");
      check(out.diag.status == st, "diagnostic matches status");
      check(std::memcmp(&before, &state, sizeof state) == 0 ||
                (before.initialized == state.initialized && before.psi_i == state.psi_i &&
                 before.t_switch_ns == state.t_switch_ns),
            "state unchanged on error");
    }
  }
  return 0;
}
