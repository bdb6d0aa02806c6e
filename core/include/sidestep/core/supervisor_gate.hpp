// sidestep core: the supervisor's gate on the law's command (the cell's
// last line; core/supervisor.hpp computes ISO/TS 15066's S_p). Every cycle
// it checks the command against every pair the law took (all_pairs) and
// the closest pair in any case:
//   - with avoidance (the sidestep strategy) it keeps S_p beyond d_cr and
//     removes from the command only what closes a pair faster than S_p
//     allows: inside d_cr + S_p(0) no closing at all, inside d_cr + S_p the
//     closing component slowed by the verdict's scale. Each pair is a
//     half-space of the joint velocities (its closing speed at most its
//     allowance); the command is projected
//     onto their intersection, the nearest point in joint space (Hildreth's
//     dual coordinate ascent, a fixed number of sweeps), then scaled down
//     until every allowance holds. What does not close a pair within S_p,
//     the repulsion and every retreat, goes on;
//   - the stop strategy (the industrial baseline) is the supervisor alone:
//     a protective stop inside S_p(0), latched until S_p at the speed it
//     would resume to is clear by resume_margin_m.
// A remembered person's capsules grow at the person policy's speed: that
// is their approach speed. With the shaper on, the command follows with a
// lag, so the robot's speed now and what its acceleration adds before it
// turns round count as well.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "sidestep/core/cell_common.hpp"
#include "sidestep/core/control_law.hpp"
#include "sidestep/core/fixtures.hpp"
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
  /// With avoidance, S_p is kept beyond this (m; the cell: d_cr): the
  /// separation the gate judges is d_min - critical_m, so that a robot
  /// never drives into a person, even a still one (whose S_p is only the
  /// robot's own terms), closer than d_cr. The stop baseline judges d_min.
  S critical_m = S(0);
};

/// What the gate reads of this cycle.
template <typename S, int N>
struct GateInput {
  std::int64_t dt_ns = 0;
  S override_ratio = S(1);  ///< the stop ramp's override (the command's share, and of T_s)
  StepStatus status = StepStatus::ok;
  const StepOutput<S, N>* law = nullptr;
  const ControllerData<S, N>* data = nullptr;  ///< the law's workspace: J_cp and every pair with its pair_J
  const ShaperState<S, N>* shaper = nullptr;   ///< null: the command is not shaped (or not yet)
  const PersonPolicy<S>* people = nullptr;
  /// Other limits on the command, projected onto together with the
  /// people's (the fixtures', core/fixtures.hpp); with avoidance only.
  const HalfSpace<S, N>* extra = nullptr;
  int n_extra = 0;
};

/// The most half-spaces the gate projects onto: every pair the law took and
/// its closest pair.
inline constexpr int kMaxGatePairs = kMaxRepulsionPairs + 1;
/// The people's half-spaces and the other limits (GateInput::extra).
inline constexpr int kMaxGateLimits = kMaxGatePairs + kMaxFixtureLimits;
/// Hildreth's sweeps over the pairs (core/fixtures.hpp's
/// project_half_spaces). The scaling after them makes the result safe
/// whatever they reached; more sweeps only keep more of the command where
/// several pairs bind at once.
inline constexpr int kGateSweeps = kHalfSpaceSweeps;
/// A closing speed this far above its allowance (m/s) is the sweeps'
/// rounding, not motion.
template <typename S>
inline constexpr S kGateTolerance_mps = kHalfSpaceTolerance_mps<S>;

template <typename S, int N>
class SupervisorGate {
 public:
  SupervisorGate() = default;
  explicit SupervisorGate(const SupervisorGateSetup<S>& setup) noexcept : setup_(setup) {}

  /// One cycle. `qd` holds the law's command (rad/s, before the override):
  /// with avoidance it leaves as the gated command; in the stop baseline it
  /// is not changed and the returned scale is the command's share. The
  /// binding pair's verdict goes to `out`. Returns the share of the command
  /// kept (1: the gate did not act; with avoidance |gated| / |command|).
  /// The stop baseline's protective stop is latched in stopped().
  S gate(const GateInput<S, N>& x, VecN<S, N>& qd, SupervisorOutput<S>& out) noexcept {
    out = SupervisorOutput<S>{};
    out.verdict = SupervisorVerdict::ok;
    out.speed_scale = S(1);
    out.input_valid = true;
    const StepOutput<S, N>& law = *x.law;
    n_half_ = 0;
    people_bound_ = false;
    if (!setup_.enabled || x.status != StepStatus::ok || law.robot_capsule < 0) {
      stopped_ = stopped_ && setup_.enabled && law.robot_capsule >= 0;
      if (!setup_.avoid || x.status != StepStatus::ok || x.n_extra == 0) return S(1);
      add_extra(x);  // nobody to judge; the other limits still hold
      return !qd.allFinite() ? hold(qd) : project_half_spaces(half_.data(), n_half_, qd);
    }
    Verdicts v;
    check(x, law.d_min_m, law.s, x.data->J_cp, law.human_speed_towards_mps, law.obstacle_capsule, v, out);
    const ControllerData<S, N>& d = *x.data;
    for (int k = 0; k < d.n_pairs; ++k) {
      const RepulsionPair<S>& e = d.pairs[k];
      if (e.robot_capsule == law.robot_capsule && e.obstacle == law.obstacle_capsule) continue;
      check(x, e.d_m, e.s, d.pair_J[k], e.human_speed_towards_mps, e.obstacle, v, out);
    }
    if (setup_.avoid) {
      const bool hold_all = v.hold || !qd.allFinite();
      people_bound_ = hold_all;
      for (int i = 0; i < n_half_ && !people_bound_; ++i) {
        people_bound_ = half_[i].a.dot(qd) > half_[i].b + kGateTolerance_mps<S>;
      }
      add_extra(x);
      return hold_all ? hold(qd) : project_half_spaces(half_.data(), n_half_, qd);
    }
    // The stop baseline: the supervisor alone, latched, ramped.
    if (v.stop) stopped_ = true;
    if (stopped_ && v.resume) stopped_ = false;
    people_bound_ = v.scale < S(1) || stopped_;
    return v.scale;
  }

  /// Whether the last cycle's command was changed for a person's sake: with
  /// avoidance, it closed a pair faster than its half-space allows (or the
  /// gate held); in the stop baseline, the scale was below 1 or the stop
  /// latched. The other limits (GateInput::extra: the fixtures') do not count.
  [[nodiscard]] bool people_bound() const noexcept { return people_bound_; }

  /// The stop baseline's latched protective stop.
  [[nodiscard]] bool stopped() const noexcept { return stopped_; }

  /// S_p(0) as the gate computes it for a fresh person approaching at
  /// human_speed_mps from a robot at rest, at the full stopping time, for a
  /// control period dt_ns (m); NaN for a non-finite input. With avoidance
  /// it is kept beyond critical_m.
  [[nodiscard]] S protective_separation_at_rest(S human_speed_mps, std::int64_t dt_ns) const noexcept {
    SupervisorOutput<S> out;
    supervise(setup_.terms, input(S(0), human_speed_mps, S(0), S(1), dt_ns), out);
    return out.input_valid ? out.terms.s_p_rest_m : std::numeric_limits<S>::quiet_NaN();
  }

 private:
  struct Verdicts {
    S scale = S(1);
    bool stop = false;
    bool resume = true;
    bool first = true;
    bool hold = false;  ///< a pair the supervisor could not judge (or a non-finite command): no motion at all
  };

  /// S_p's input for one pair: T_r is the estimate's latency plus one
  /// period, Z_d the estimate's error bound.
  SupervisorInput<S> input(S separation, S human_speed, S towards, S stop_fraction, std::int64_t dt_ns) const noexcept {
    SupervisorInput<S> si;
    si.separation_m = separation;
    si.human_speed_mps = human_speed;
    si.robot_speed_towards_mps = towards;
    si.stop_fraction = stop_fraction;
    si.reaction_time_s = seconds<S>(setup_.estimate.latency_ns + dt_ns);
    si.human_uncertainty_m = setup_.estimate.error_m;
    return si;
  }

  static S hold(VecN<S, N>& qd) noexcept {
    qd.setZero();
    return S(0);
  }

  void add_extra(const GateInput<S, N>& x) noexcept {
    for (int i = 0; i < x.n_extra && n_half_ < kMaxGateLimits; ++i) half_[n_half_++] = x.extra[i];
  }

  /// One pair: separation, direction s (obstacle to robot), the point's
  /// Jacobian, the person's measured speed towards it and the obstacle.
  void check(const GateInput<S, N>& x, S separation, const Vec3<S>& s, const Mat3N<S, N>& J, S human_speed,
             int obstacle, Verdicts& v, SupervisorOutput<S>& out) noexcept {
    const StepOutput<S, N>& law = *x.law;
    const Vec3<S> v_cp = J * (law.qd_cmd * x.override_ratio);
    const S commanded_towards = -v_cp.dot(s);
    S towards = commanded_towards;
    if (x.shaper != nullptr) {
      const S now = -(J * x.shaper->qd_radps).dot(s);
      const S accel = -(J * x.shaper->qdd_radps2).dot(s);
      towards = std::max(towards, now + std::max(S(0), accel) * setup_.shaper_lag_s);
    }
    // With avoidance S_p is kept beyond d_cr (critical_m).
    const S beyond = setup_.avoid ? separation - setup_.critical_m : separation;
    const bool remembered = x.people != nullptr && x.people->remembered(obstacle);
    const SupervisorInput<S> si =
        input(beyond, remembered ? std::max(human_speed, setup_.person_speed_mps) : human_speed, towards,
              x.override_ratio, x.dt_ns);
    SupervisorOutput<S> sv;
    supervise(setup_.terms, si, sv);
    S k = S(1);
    if (setup_.avoid) {
      k = allow(sv, beyond, J, s, x.override_ratio, commanded_towards);
      v.hold = v.hold || !sv.input_valid;
    } else {
      if (sv.verdict == SupervisorVerdict::protective_stop) v.stop = true;
      if (sv.verdict == SupervisorVerdict::slow) k = sv.speed_scale;
      // The stop baseline resumes only where S_p at the speed it resumes to
      // (the law's command, the whole stopping time) is clear by
      // resume_margin_m: a stopped robot has a small S_p.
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

  /// With avoidance: the pair's half-space, and the share of its closing
  /// speed that it keeps (reported).
  ///   - inside S_p(0) (protective_stop): no closing at all;
  ///   - inside S_p (slow): the closing speed times the verdict's scale;
  ///     if the command does not close the pair (the shaped motion's lag
  ///     made the verdict), the command may not start to;
  ///   - beyond S_p (ok): what S_p allows, (d - S_p(0)) / (T_r + T_s / 2)
  ///     (the command and the shaped motion close slower: it binds only
  ///     where another pair's projection would make this one close).
  /// A retreat is inside every half-space.
  S allow(const SupervisorOutput<S>& sv, S separation, const Mat3N<S, N>& J, const Vec3<S>& s, S override_ratio,
          S commanded) noexcept {
    if (!sv.input_valid || n_half_ >= kMaxGatePairs || !(override_ratio > S(0))) return S(1);
    HalfSpace<S, N>& h = half_[n_half_];
    h.a = -(J.transpose() * s) * override_ratio;
    h.c.setZero();  // the nearest point in joint space
    S k = S(1);
    if (sv.verdict == SupervisorVerdict::protective_stop) {
      h.b = S(0);
      k = commanded > S(0) ? S(0) : S(1);
    } else if (sv.verdict == SupervisorVerdict::slow) {
      h.b = commanded > S(0) ? sv.speed_scale * commanded : S(0);
      k = commanded > S(0) ? sv.speed_scale : S(1);
    } else {
      const SupervisorTerms<S>& t = sv.terms;
      const S per_speed = t.t_r_s + t.t_s_s / S(2);
      if (!(per_speed > S(0))) return S(1);
      h.b = std::max(S(0), (separation - t.s_p_rest_m) / per_speed);
    }
    ++n_half_;
    return k;
  }

  SupervisorGateSetup<S> setup_{};
  std::array<HalfSpace<S, N>, kMaxGateLimits> half_{};
  int n_half_ = 0;
  bool stopped_ = false;
  bool people_bound_ = false;
};

}  // namespace sidestep
