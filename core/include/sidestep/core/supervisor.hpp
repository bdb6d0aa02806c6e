// sidestep core: the last line. Speed and separation monitoring after
// ISO/TS 15066 (5.5.4): the protective separation distance
//
//   S_p = S_h + S_r + S_s + C + Z_d + Z_r
//
//   S_h = v_h (T_r + T_s)   the person's travel while the system reacts and
//                           the robot stops
//   S_r = v_r T_r           the robot's travel towards the person while the
//                           system reacts
//   S_s = v_r T_s / 2       the robot's travel towards the person while it
//                           stops (constant deceleration)
//   C                       intrusion distance (ISO 13855)
//   Z_d, Z_r                position uncertainty of the person (the
//                           sensors) and of the robot
//
// with v_h the person's speed towards the robot, v_r the robot's speed
// towards the person (both at the closest pair, >= 0), T_r the reaction
// time and T_s the stopping time at the robot's current speed. The
// separation is the capsule distance d_min (surface to surface).
//
// The verdict, each cycle, after the law:
//   d_min >= S_p(v_r)            ok
//   S_p(0) <= d_min < S_p(v_r)   slow: scale the command by the largest
//                                k in (0, 1) with S_p(k v_r) <= d_min
//   d_min < S_p(0)               protective_stop: even a robot at rest
//                                (towards the person) is too close for
//                                the person's approach speed
// Pure functions: no state, no allocation, noexcept. Units m, s, m/s.
#pragma once

#include <algorithm>
#include <cmath>

namespace sidestep {

enum class SupervisorVerdict : unsigned char { ok, slow, protective_stop };

/// The cell's constants of S_p. Defaults are the simulated cell's; a real
/// cell sets them from its robot's measured stopping data and its sensors.
template <typename S>
struct SupervisorConfig {
  /// T_r beyond what the cell knows itself: the cell adds the estimate's
  /// latency and one control period. Robot-side lag goes here (KST
  /// DirectServo: a 40 ms minimum trajectory time; FRI: one FRI cycle).
  S extra_reaction_time_s = S(0);
  /// T_s at full commanded speed. The cell's stop is a linear speed ramp
  /// (CellConfig::stop_ramp_s) and the cell uses the longer of the two; a
  /// robot that stops more slowly than the ramp says so here (its measured
  /// stopping time at the cell's speeds).
  S stopping_time_s = S(0.2);
  S intrusion_m = S(0);              ///< C: 0 with the capsule body model (the limbs are capsules)
  S robot_uncertainty_m = S(0.005);  ///< Z_r: capsule fit and tracking error of the robot
  S human_speed_floor_mps = S(0);    ///< v_h is at least this (0: the measured speed); never capped
  S resume_margin_m = S(0.05);       ///< a protective stop lifts when d_min >= S_p(v_r) + this
  /// ISO 13855's approach speeds instead of the measured one as the floor:
  /// v_h >= 2.0 m/s where the separation is <= 0.5 m, 1.6 m/s beyond (for
  /// a cell that does not monitor the person's speed; the stop baseline).
  bool iso13855_human_speed = false;
};

template <typename S>
struct SupervisorInput {
  S separation_m = S(0);             ///< d_min, surface to surface
  S human_speed_mps = S(0);          ///< the person's speed towards the robot (measured; < 0: moving away)
  S robot_speed_towards_mps = S(0);  ///< the commanded robot speed towards the person at the closest point
  S stop_fraction = S(1);            ///< the share of T_s still needed (the cell's override ratio)
  S reaction_time_s = S(0);          ///< T_r known to the cell: estimate latency + one period
  S human_uncertainty_m = S(0);      ///< Z_d: the estimate's error bound
};

/// Every term, so that a log shows why.
template <typename S>
struct SupervisorTerms {
  S v_h_mps = S(0), v_r_mps = S(0);
  S t_r_s = S(0), t_s_s = S(0);
  S s_h_m = S(0), s_r_m = S(0), s_s_m = S(0), c_m = S(0), z_d_m = S(0), z_r_m = S(0);
  S s_p_m = S(0);       ///< at the commanded speed
  S s_p_rest_m = S(0);  ///< S_p(0): the robot not moving towards the person
};

template <typename S>
struct SupervisorOutput {
  SupervisorVerdict verdict = SupervisorVerdict::protective_stop;
  S speed_scale = S(0);  ///< 1 ok, (0, 1) slow, 0 protective stop
  SupervisorTerms<S> terms{};
  bool input_valid = false;  ///< false: a non-finite input; the verdict is protective_stop
};

/// The protective separation distance for a robot speed v_r towards the
/// person, from the other terms.
template <typename S>
[[nodiscard]] S protective_separation(const SupervisorTerms<S>& t, S v_r) noexcept {
  return t.v_h_mps * (t.t_r_s + t.t_s_s) + v_r * t.t_r_s + v_r * t.t_s_s / S(2) + t.c_m + t.z_d_m + t.z_r_m;
}

template <typename S>
void supervise(const SupervisorConfig<S>& cfg, const SupervisorInput<S>& in, SupervisorOutput<S>& out) noexcept {
  out = SupervisorOutput<S>{};
  const S values[] = {in.separation_m,  in.human_speed_mps, in.robot_speed_towards_mps,
                      in.stop_fraction, in.reaction_time_s, in.human_uncertainty_m};
  for (const S v : values) {
    if (!std::isfinite(v)) return;  // unknown: stop
  }
  out.input_valid = true;
  SupervisorTerms<S>& t = out.terms;
  S floor = cfg.human_speed_floor_mps;
  if (cfg.iso13855_human_speed) floor = std::max(floor, in.separation_m <= S(0.5) ? S(2.0) : S(1.6));
  t.v_h_mps = std::max(std::max(in.human_speed_mps, floor), S(0));
  t.v_r_mps = std::max(in.robot_speed_towards_mps, S(0));
  t.t_r_s = std::max(in.reaction_time_s, S(0)) + cfg.extra_reaction_time_s;
  t.t_s_s = cfg.stopping_time_s * std::min(std::max(in.stop_fraction, S(0)), S(1));
  t.c_m = cfg.intrusion_m;
  t.z_d_m = std::max(in.human_uncertainty_m, S(0));
  t.z_r_m = cfg.robot_uncertainty_m;
  t.s_h_m = t.v_h_mps * (t.t_r_s + t.t_s_s);
  t.s_r_m = t.v_r_mps * t.t_r_s;
  t.s_s_m = t.v_r_mps * t.t_s_s / S(2);
  t.s_p_m = t.s_h_m + t.s_r_m + t.s_s_m + t.c_m + t.z_d_m + t.z_r_m;
  t.s_p_rest_m = protective_separation(t, S(0));
  const S d = in.separation_m;
  if (d >= t.s_p_m) {
    out.verdict = SupervisorVerdict::ok;
    out.speed_scale = S(1);
  } else if (d >= t.s_p_rest_m && t.v_r_mps > S(0)) {
    // S_p is linear in v_r: S_p(k v_r) = S_p(0) + k v_r (T_r + T_s / 2).
    out.verdict = SupervisorVerdict::slow;
    const S per_speed = t.t_r_s + t.t_s_s / S(2);
    const S k = per_speed > S(0) ? (d - t.s_p_rest_m) / (t.v_r_mps * per_speed) : S(1);
    out.speed_scale = std::min(std::max(k, S(0)), S(1));
  } else {
    out.verdict = SupervisorVerdict::protective_stop;
    out.speed_scale = S(0);
  }
}

}  // namespace sidestep
