// sidestep core: the supervisor's gate on the law's command (the cell's
// last line; core/supervisor.hpp computes ISO/TS 15066's S_p). Every cycle
// it checks the command against every pair the law took (all_pairs) and
// the closest pair in any case:
//   - with avoidance (the sidestep strategy) it holds any motion towards a
//     person inside S_p(0) (scale 0 for a command that closes the pair) and
//     slows one inside S_p; a robot that retreats goes on;
//   - the stop strategy (the industrial baseline) is the supervisor alone:
//     a protective stop inside S_p(0), latched until S_p at the speed it
//     would resume to is clear by resume_margin_m.
// A remembered person's capsules grow at the person policy's speed: that
// is their approach speed. With the shaper on, the command follows with a
// lag, so the robot's speed now and what its acceleration adds before it
// turns round count as well.
#pragma once

#include <algorithm>
#include <cstdint>

#include "sidestep/core/cell_common.hpp"
#include "sidestep/core/control_law.hpp"
#include "sidestep/core/person_policy.hpp"
#include "sidestep/core/shaping.hpp"
#include "sidestep/core/supervisor.hpp"

namespace sidestep {

/// SupervisorConfig's terms by CellCheck::element (CellField::supervisor),
/// as the board names them.
inline constexpr const char* kSupervisorTerms[] = {"extra_reaction_time_s", "stopping_time_s",       "intrusion_m",
                                                   "robot_uncertainty_m",   "human_speed_floor_mps", "resume_margin_m"};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const SupervisorConfig<S>& c) noexcept {
  const S terms[] = {c.extra_reaction_time_s, c.stopping_time_s,       c.intrusion_m,
                     c.robot_uncertainty_m,   c.human_speed_floor_mps, c.resume_margin_m};
  for (int i = 0; i < 6; ++i) {
    if (!config_detail::finite_nonneg(terms[i])) return {CellField::supervisor, terms[i], "must be >= 0", i};
  }
  return {};
}

/// The gate's setup, made by the cell from its configuration.
template <typename S>
struct SupervisorGateSetup {
  bool enabled = true;
  bool avoid = true;            ///< the avoid strategy (false: the stop baseline, latched)
  SupervisorConfig<S> terms{};  ///< S_p's constants, with the cell's stopping and reaction times
  S shaper_lag_s = S(0);        ///< the shaper's lag (0: no shaper)
  S person_speed_mps = S(1.6);  ///< a remembered person's approach speed
  EstimateBounds<S> estimate{};
};

/// What the gate reads of this cycle.
template <typename S, int N>
struct GateInput {
  std::int64_t dt_ns = 0;
  S override_ratio = S(1);  ///< the stop ramp's override (the command's share, and of T_s)
  StepStatus status = StepStatus::ok;
  const StepOutput<S, N>* law = nullptr;
  const ControllerData<S, N>* data = nullptr;
  const RobotModel<S, N>* robot = nullptr;
  const ShaperState<S, N>* shaper = nullptr;  ///< null: the command is not shaped (or not yet)
  const PersonPolicy<S>* people = nullptr;
};

template <typename S, int N>
class SupervisorGate {
 public:
  SupervisorGate() = default;
  explicit SupervisorGate(const SupervisorGateSetup<S>& setup) noexcept : setup_(setup) {}

  /// One cycle: the binding pair's verdict in `out`; returns the scale of
  /// the command (1: it did not act). The stop baseline's protective stop
  /// is latched in stopped().
  S gate(const GateInput<S, N>& x, SupervisorOutput<S>& out) noexcept {
    out = SupervisorOutput<S>{};
    out.verdict = SupervisorVerdict::ok;
    out.speed_scale = S(1);
    out.input_valid = true;
    const StepOutput<S, N>& law = *x.law;
    if (!setup_.enabled || x.status != StepStatus::ok || law.robot_capsule < 0) {
      stopped_ = stopped_ && setup_.enabled && law.robot_capsule >= 0;
      return S(1);
    }
    Verdicts v;
    check(x, law.d_min_m, law.s, x.data->J_cp, law.human_speed_towards_mps, law.obstacle_capsule, v, out);
    const ControllerData<S, N>& d = *x.data;
    Mat3N<S, N> J;
    for (int k = 0; k < d.n_pairs; ++k) {
      const RepulsionPair<S>& e = d.pairs[k];
      if (e.robot_capsule == law.robot_capsule && e.obstacle == law.obstacle_capsule) continue;
      point_jacobian(d.kin, x.robot->capsules[e.robot_capsule].link, e.p_robot, J);
      check(x, e.d_m, e.s, J, e.human_speed_towards_mps, e.obstacle, v, out);
    }
    if (setup_.avoid) return v.scale;
    // The stop baseline: the supervisor alone, latched, ramped.
    if (v.stop) stopped_ = true;
    if (stopped_ && v.resume) stopped_ = false;
    return v.scale;
  }

  /// The stop baseline's latched protective stop.
  [[nodiscard]] bool stopped() const noexcept { return stopped_; }

 private:
  struct Verdicts {
    S scale = S(1);
    bool stop = false;
    bool resume = true;
    bool first = true;
  };

  /// One pair: separation, direction s (robot to person), the point's
  /// Jacobian, the person's measured speed towards it and the obstacle.
  void check(const GateInput<S, N>& x, S separation, const Vec3<S>& s, const Mat3N<S, N>& J, S human_speed,
             int obstacle, Verdicts& v, SupervisorOutput<S>& out) const noexcept {
    const StepOutput<S, N>& law = *x.law;
    const Vec3<S> v_cp = J * (law.qd_cmd * x.override_ratio);
    const S commanded_towards = -v_cp.dot(s);
    S towards = commanded_towards;
    if (x.shaper != nullptr) {
      const S now = -(J * x.shaper->qd_radps).dot(s);
      const S accel = -(J * x.shaper->qdd_radps2).dot(s);
      towards = std::max(towards, now + std::max(S(0), accel) * setup_.shaper_lag_s);
    }
    SupervisorInput<S> si;
    si.separation_m = separation;
    const bool remembered = x.people != nullptr && x.people->remembered(obstacle);
    si.human_speed_mps = remembered ? std::max(human_speed, setup_.person_speed_mps) : human_speed;
    si.robot_speed_towards_mps = towards;
    si.stop_fraction = x.override_ratio;
    si.reaction_time_s = seconds<S>(setup_.estimate.latency_ns + x.dt_ns);
    si.human_uncertainty_m = setup_.estimate.error_m;
    SupervisorOutput<S> sv;
    supervise(setup_.terms, si, sv);
    S k = S(1);
    if (setup_.avoid) {
      // With avoidance the robot may always move away: a protective stop
      // holds every motion towards the person (the robot terms of S_p),
      // and a robot that retreats goes on (stopping it would only let the
      // person close the gap: the campaigns in docs/scenarios.md).
      if (sv.verdict == SupervisorVerdict::protective_stop) k = commanded_towards > S(0) ? S(0) : S(1);
    } else if (sv.verdict == SupervisorVerdict::protective_stop) {
      v.stop = true;
    }
    if (sv.verdict == SupervisorVerdict::slow) k = sv.speed_scale;
    // The stop baseline resumes only where S_p at the speed it resumes to
    // (the law's command, the whole stopping time) is clear by
    // resume_margin_m: a stopped robot has a small S_p.
    if (!setup_.avoid) {
      SupervisorInput<S> at = si;
      at.robot_speed_towards_mps = -(J * law.qd_cmd).dot(s);
      at.stop_fraction = S(1);
      SupervisorOutput<S> at_speed;
      supervise(setup_.terms, at, at_speed);
      v.resume = v.resume && at_speed.input_valid && separation >= at_speed.terms.s_p_m + setup_.terms.resume_margin_m;
    }
    // The pair that binds is reported.
    if (v.first || k < v.scale ||
        (sv.verdict == SupervisorVerdict::protective_stop && out.verdict != SupervisorVerdict::protective_stop)) {
      out = sv;
    }
    v.first = false;
    v.scale = std::min(v.scale, k);
  }

  SupervisorGateSetup<S> setup_{};
  bool stopped_ = false;
};

}  // namespace sidestep
