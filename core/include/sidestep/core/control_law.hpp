// sidestep core: the collision-avoidance control law of Safeea, Neto and
// Bearee, "On-line collision avoidance for collaborative robot manipulators
// by adjusting off-line generated paths" (section "Collision Avoidance
// Strategy", algorithms "Modified repulsion vector" and "Integral term of the
// attraction vector").
//
// One call of control_step() is one controller cycle:
//   FK -> robot capsules -> minimum distance to the obstacles (closest pair,
//   direction s) -> v_rel -> d0, v_rep1, c, v_rep2, gamma -> v_cp.rep
//   -> e, psi_p, psi_i, beta -> v_e.att -> DLS(J_cp), DLS(J_e) -> q_dot
//   -> joint position limits -> uniform joint-speed scaling.
// Units: m, s, rad; every vector in the robot base (world) frame.
#pragma once

#include <Eigen/Cholesky>

#include "sidestep/core/geometry.hpp"
#include "sidestep/core/kinematics.hpp"
#include "sidestep/core/robot_model.hpp"

namespace sidestep {

/// Every gain of the law, with its unit and default. The defaults are the
/// values tuned for the iiwa cell of the paper (docs/control-law.md).
template <typename S>
struct AvoidanceParams {
  // Repulsion (eq. v_rep1, d0, v_rep2, c)
  S d_cr_m = S(0.03);     ///< critical distance: the robot must not come closer
  S d1_m = S(0.12);       ///< minimum width of the influence band beyond d_cr
  S c_v_s = S(0.30);      ///< growth of d0 with approach speed: d0 = d1 - c_v v_rel
  S k1_mps = S(0.05);     ///< distance repulsion gain
  S k2 = S(1.0);          ///< relative-velocity damping gain (dimensionless)
  S l1_m = S(0.10);       ///< full damping below this d_min
  S l2_m = S(0.47);       ///< no damping above this d_min
  S v_rep_max_mps = S(0.8);  ///< saturation of the repulsion speed (also below d_cr)
  /// Time constant of a first-order low-pass on v_rel (0: none). Not in the
  /// paper: v_rel contains the robot's own velocity, which the law itself
  /// sets, so unfiltered it closes a one-step loop (d0, beta and v_rep2 flip
  /// every cycle). The filter state lives in ControllerState.
  S v_rel_filter_tau_s = S(0.1);
  // Reshaping (algorithm "Modified repulsion vector"): tau = v_max / (5 a_max)
  S v_max_mps = S(0.5);    ///< max EEF curvilinear speed during avoidance
  S a_max_mps2 = S(1.0);   ///< max EEF curvilinear acceleration during avoidance
  // Attraction (eq. v_e.att, psi_p, psi_i, beta)
  S k_p_per_s = S(4.0);    ///< proportional gain K_p
  S k_i_per_s2 = S(4.0);   ///< quasi-integral gain K_i
  S v_att_max_mps = S(0.5);  ///< cap on |v_e.att| (not in the paper; keeps the return to the path gentle)
  bool keep_orientation = false;  ///< 6-D attraction: also hold the goal orientation
  S k_o_per_s = S(2.0);    ///< orientation gain when keep_orientation
  // Damped least squares
  S lambda_m = S(0.05);    ///< damping constant lambda of DLS (Buss 2004)
  // Joint limits
  S joint_speed_fraction = S(1.0);   ///< command at most this fraction of qd_max
  S q_limit_margin_rad = S(0.035);   ///< stay this far inside the position limits
  S q_limit_band_rad = S(0.2);       ///< speed towards a limit fades to 0 over this band

  [[nodiscard]] S tau_s() const noexcept { return v_max_mps / (S(5) * a_max_mps2); }
};

enum class StepStatus : unsigned char {
  ok = 0,
  invalid_parameters,  ///< diag.index names the parameter (ParamId)
  invalid_model,       ///< limits or capsules of the robot model are unusable
  non_finite_input,    ///< q, qd, goal or time not finite; diag.index = element
  bad_time,            ///< dt <= 0, or t earlier than the last switch time
  bad_obstacle,        ///< obstacle diag.index is non-finite or out of range
  non_finite_result,   ///< numerical failure; the command was replaced by zero
};

/// Which parameter failed validation.
enum class ParamId : int {
  none = -1, d_cr, d1, c_v, k1, k2, l1_l2, v_rep_max, v_max, a_max, k_p, k_i,
  v_att_max, k_o, lambda, joint_speed_fraction, q_limit_margin, q_limit_band, v_rel_filter,
};

/// What failed, where, and the offending value: enough to act on without a log.
template <typename S>
struct Diagnostic {
  StepStatus status = StepStatus::ok;
  int index = -1;
  S value = S(0);
};

template <typename S>
[[nodiscard]] Diagnostic<S> validate(const AvoidanceParams<S>& p) noexcept {
  auto bad = [](ParamId id, S v) noexcept {
    return Diagnostic<S>{StepStatus::invalid_parameters, static_cast<int>(id), v};
  };
  auto nonneg = [](S v) noexcept { return std::isfinite(v) && v >= S(0); };
  auto pos = [](S v) noexcept { return std::isfinite(v) && v > S(0); };
  if (!nonneg(p.d_cr_m)) return bad(ParamId::d_cr, p.d_cr_m);
  if (!pos(p.d1_m)) return bad(ParamId::d1, p.d1_m);
  if (!nonneg(p.c_v_s)) return bad(ParamId::c_v, p.c_v_s);
  if (!nonneg(p.k1_mps)) return bad(ParamId::k1, p.k1_mps);
  if (!nonneg(p.k2)) return bad(ParamId::k2, p.k2);
  if (!nonneg(p.l1_m) || !pos(p.l2_m) || !(p.l2_m > p.l1_m)) return bad(ParamId::l1_l2, p.l1_m);
  if (!pos(p.v_rep_max_mps)) return bad(ParamId::v_rep_max, p.v_rep_max_mps);
  if (!pos(p.v_max_mps)) return bad(ParamId::v_max, p.v_max_mps);
  if (!pos(p.a_max_mps2)) return bad(ParamId::a_max, p.a_max_mps2);
  if (!nonneg(p.k_p_per_s)) return bad(ParamId::k_p, p.k_p_per_s);
  if (!nonneg(p.k_i_per_s2)) return bad(ParamId::k_i, p.k_i_per_s2);
  if (!pos(p.v_att_max_mps)) return bad(ParamId::v_att_max, p.v_att_max_mps);
  if (!nonneg(p.k_o_per_s)) return bad(ParamId::k_o, p.k_o_per_s);
  if (!pos(p.lambda_m)) return bad(ParamId::lambda, p.lambda_m);
  if (!pos(p.joint_speed_fraction) || p.joint_speed_fraction > S(1)) {
    return bad(ParamId::joint_speed_fraction, p.joint_speed_fraction);
  }
  if (!nonneg(p.q_limit_margin_rad)) return bad(ParamId::q_limit_margin, p.q_limit_margin_rad);
  if (!pos(p.q_limit_band_rad)) return bad(ParamId::q_limit_band, p.q_limit_band_rad);
  if (!nonneg(p.v_rel_filter_tau_s)) return bad(ParamId::v_rel_filter, p.v_rel_filter_tau_s);
  return {};
}

// --- The paper's equations, one function each ----------------------------------
namespace law {

/// d0 = d1 - c_v v_rel if v_rel < 0 (approaching), else d1.
template <typename S>
[[nodiscard]] S d0(S d1, S c_v, S v_rel) noexcept {
  return v_rel < S(0) ? d1 - c_v * v_rel : d1;
}

/// v_rep1 = k1 (d0 / (d_min - d_cr) - 1) inside the band d_min - d_cr < d0,
/// 0 outside. At and below d_cr the denominator reaches zero and changes
/// sign, so the value saturates at v_max (also whenever it exceeds it).
template <typename S>
[[nodiscard]] S v_rep1(S k1, S d0, S d_min, S d_cr, S v_max) noexcept {
  const S gap = d_min - d_cr;
  if (gap >= d0) return S(0);
  if (!(gap > S(0))) return v_max;
  // k1 (d0/gap - 1) > v_max  <=>  gap < k1 d0 / (v_max + k1): test before dividing.
  if (gap * (v_max + k1) <= k1 * d0) return v_max;
  return k1 * (d0 / gap - S(1));
}

/// c = 1 below l1, (1 + cos(pi (d_min - l1)/(l2 - l1)))/2 between, 0 above l2.
template <typename S>
[[nodiscard]] S c(S d_min, S l1, S l2) noexcept {
  if (d_min <= l1) return S(1);
  if (d_min >= l2) return S(0);
  constexpr S kPi = S(3.14159265358979323846);
  return (S(1) + std::cos(kPi * (d_min - l1) / (l2 - l1))) / S(2);
}

/// v_rep2 = -c k2 v_rel if v_rel < 0, else 0.
template <typename S>
[[nodiscard]] S v_rep2(S c, S k2, S v_rel) noexcept {
  return v_rel < S(0) ? -c * k2 * v_rel : S(0);
}

/// gamma = 1 - exp(-t/tau), t = time since the last controller switch.
template <typename S>
[[nodiscard]] S gamma(S t_since_switch, S tau) noexcept {
  if (!(t_since_switch > S(0))) return S(0);
  return S(1) - std::exp(-t_since_switch / tau);
}

/// beta = 2 / (1 + exp(-((d_min - d_cr)/d0)^2)) - 1, in [0, 1).
/// Below d_cr the paper's formula would rise again (the square is even);
/// it is held at 0 there, so the EEF stays detached from the goal.
/// With no obstacle (d_min = +inf) beta = 1.
template <typename S>
[[nodiscard]] S beta(S d_min, S d_cr, S d0) noexcept {
  const S gap = d_min - d_cr;
  if (!(gap > S(0))) return S(0);
  if (!std::isfinite(gap)) return S(1);
  const S x = gap / d0;
  return S(2) / (S(1) + std::exp(-x * x)) - S(1);
}

/// Damped least squares: x = J^T (J J^T + lambda^2 I)^-1 v. |x| <= |v| / (2 lambda).
template <typename S, int R, int N>
void dls(const Eigen::Matrix<S, R, N>& J, const Eigen::Matrix<S, R, 1>& v, S lambda,
         VecN<S, N>& x) noexcept {
  Eigen::Matrix<S, R, R> A;
  A.noalias() = J * J.transpose();
  A.diagonal().array() += lambda * lambda;
  const Eigen::Matrix<S, R, 1> y = A.llt().solve(v);
  x.noalias() = J.transpose() * y;
}

}  // namespace law

/// What the controller remembers between cycles (the paper's t0 and psi_i).
template <typename S>
struct ControllerState {
  bool initialized = false;
  bool avoidance_enabled = false;  ///< mode of the last cycle
  S t_switch_s = S(0);             ///< t0: time of the last controller switch
  Vec3<S> psi_i = Vec3<S>::Zero();  ///< quasi-integral term (m/s)
  S t_last_s = S(0);
  bool v_rel_valid = false;  ///< v_rel_filtered holds a value
  S v_rel_filtered_mps = S(0);

  /// Forget the integral and force a restart of gamma at the next cycle.
  void reset() noexcept { *this = ControllerState{}; }
};

template <typename S, int N>
struct StepInput {
  S t_s = S(0);       ///< time now (s), from the caller's clock
  S dt_s = S(0);      ///< cycle period (s) used for the integral and the limits, > 0
  VecN<S, N> q_rad = VecN<S, N>::Zero();      ///< measured joint positions
  VecN<S, N> qd_radps = VecN<S, N>::Zero();   ///< measured (or last commanded) joint speeds
  Vec3<S> goal_m = Vec3<S>::Zero();           ///< goal point p_g on the nominal path
  Mat3<S> goal_R = Mat3<S>::Identity();       ///< goal orientation (keep_orientation only)
  /// Collision avoidance active (CA segment). Toggling it is a controller
  /// switch and restarts gamma. Off: pure attraction, no repulsion, beta = 1.
  bool avoidance_enabled = true;
};

template <typename S, int N>
struct StepOutput {
  VecN<S, N> qd_cmd = VecN<S, N>::Zero();  ///< joint speed command (rad/s); zero on error
  Diagnostic<S> diag{};
  // The law's intermediate values, for traces and tests.
  S d_min_m = std::numeric_limits<S>::infinity();  ///< +inf: no obstacle
  int robot_capsule = -1;
  int obstacle_capsule = -1;
  Vec3<S> p_robot = Vec3<S>::Zero();     ///< closest point on the robot's surface (CP)
  Vec3<S> p_obstacle = Vec3<S>::Zero();  ///< closest point on the obstacle's surface
  Vec3<S> s = Vec3<S>::UnitZ();          ///< unit repulsion direction
  S v_rel_mps = S(0);          ///< filtered (see v_rel_filter_tau_s); this drives d0 and v_rep2
  S v_rel_raw_mps = S(0);      ///< (J_cp q_dot - v_human) . s before the filter
  S d0_m = S(0);
  S c = S(0);
  S v_rep1_mps = S(0);
  S v_rep2_mps = S(0);
  S gamma = S(0);
  S v_rep_mod_mps = S(0);   ///< gamma * min(v_rep1 + v_rep2, v_rep_max)
  S beta = S(1);
  bool in_safety_zone = false;  ///< d_min - d_cr < d0: the integral is frozen
  Vec3<S> ee_m = Vec3<S>::Zero();     ///< TCP position
  Vec3<S> error_m = Vec3<S>::Zero();  ///< e = p_e - p_g
  Vec6<S> v_att = Vec6<S>::Zero();    ///< attraction twist (angular part zero unless keep_orientation)
  Vec3<S> v_cp_rep = Vec3<S>::Zero();
  S speed_scale = S(1);       ///< uniform factor applied for the joint speed limits
  int position_limited = 0;   ///< joints whose speed the position limits reduced
};

/// One controller cycle. Returns the status (also in out.diag). On any error
/// the command is zero (hold) and the state is left unchanged.
template <typename S, int N, int Cap>
[[nodiscard]] StepStatus control_step(const RobotModel<S, N>& model, const AvoidanceParams<S>& p,
                                      ControllerState<S>& state, const StepInput<S, N>& in,
                                      const CapsuleSet<S, Cap>& obstacles,
                                      StepOutput<S, N>& out) noexcept {
  out = StepOutput<S, N>{};
  auto fail = [&](StepStatus st, int index, S value) noexcept {
    out.qd_cmd.setZero();
    out.diag = Diagnostic<S>{st, index, value};
    return st;
  };

  // --- Inputs ---------------------------------------------------------------
  if (const Diagnostic<S> d = validate(p); d.status != StepStatus::ok) {
    return fail(d.status, d.index, d.value);
  }
  if (model.n_capsules < 1 || model.n_capsules > kMaxRobotCapsules) {
    return fail(StepStatus::invalid_model, -1, S(model.n_capsules));
  }
  for (int i = 0; i < N; ++i) {
    if (!(model.qd_max_radps[i] > S(0)) || !std::isfinite(model.qd_max_radps[i]) ||
        !(model.q_max_rad[i] > model.q_min_rad[i])) {
      return fail(StepStatus::invalid_model, i, model.qd_max_radps[i]);
    }
  }
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(in.q_rad[i])) return fail(StepStatus::non_finite_input, i, in.q_rad[i]);
    if (!std::isfinite(in.qd_radps[i])) {
      return fail(StepStatus::non_finite_input, N + i, in.qd_radps[i]);
    }
  }
  if (!all_finite(in.goal_m) || !all_finite(in.goal_R)) {
    return fail(StepStatus::non_finite_input, 2 * N, S(0));
  }
  if (!std::isfinite(in.t_s) || !std::isfinite(in.dt_s)) {
    return fail(StepStatus::non_finite_input, 2 * N + 1, in.t_s);
  }
  if (!(in.dt_s > S(0))) return fail(StepStatus::bad_time, 0, in.dt_s);
  if (state.initialized && in.t_s < state.t_last_s) return fail(StepStatus::bad_time, 1, in.t_s);

  // --- Kinematics and distance --------------------------------------------------
  KinematicsData<S, N> kin;
  forward_kinematics(model.chain, in.q_rad, kin);
  RobotCapsuleSet<S> robot;
  place_robot_capsules(model, kin, robot);
  SetDistance<S, kMaxRobotCapsules> md;
  const DistanceStatus ds = min_distance(robot, obstacles, md);
  if (ds != DistanceStatus::ok) {
    if (md.bad_index >= 0) return fail(StepStatus::bad_obstacle, md.bad_index, S(0));
    return fail(StepStatus::non_finite_input, 2 * N + 2, S(0));
  }

  // --- Controller switch (algorithm "Modified repulsion vector") ---------------
  ControllerState<S> next = state;
  if (!next.initialized || next.avoidance_enabled != in.avoidance_enabled) {
    next.t_switch_s = in.t_s;
    next.avoidance_enabled = in.avoidance_enabled;
    next.initialized = true;
  }
  next.t_last_s = in.t_s;

  // --- Repulsion ---------------------------------------------------------------
  Mat3N<S, N> J_cp = Mat3N<S, N>::Zero();
  VecN<S, N> qd_rep = VecN<S, N>::Zero();
  const bool have_pair = md.robot_index >= 0;
  if (have_pair) {
    const CapsuleDistance<S>& r = md.closest;
    const int link = model.capsules[md.robot_index].link;
    out.d_min_m = r.distance;
    out.robot_capsule = md.robot_index;
    out.obstacle_capsule = md.obstacle_index;
    out.s = r.direction;
    out.p_robot = r.surface1(robot[md.robot_index].radius);
    out.p_obstacle = r.surface2(obstacles[md.obstacle_index].radius);
    point_jacobian(kin, link, out.p_robot, J_cp);
    Vec3<S> v_robot;
    v_robot.noalias() = J_cp * in.qd_radps;
    const Vec3<S> v_human = obstacles.point_velocity(md.obstacle_index, r.t);
    out.v_rel_raw_mps = (v_robot - v_human).dot(out.s);
    if (!next.v_rel_valid || !(p.v_rel_filter_tau_s > S(0))) {
      next.v_rel_filtered_mps = out.v_rel_raw_mps;
    } else {
      const S alpha = in.dt_s / (p.v_rel_filter_tau_s + in.dt_s);
      next.v_rel_filtered_mps += alpha * (out.v_rel_raw_mps - next.v_rel_filtered_mps);
    }
    next.v_rel_valid = true;
    out.v_rel_mps = next.v_rel_filtered_mps;
  } else {
    next.v_rel_valid = false;
  }
  out.d0_m = law::d0(p.d1_m, p.c_v_s, out.v_rel_mps);
  out.in_safety_zone = have_pair && (out.d_min_m - p.d_cr_m < out.d0_m);
  if (in.avoidance_enabled && have_pair) {
    out.v_rep1_mps = law::v_rep1(p.k1_mps, out.d0_m, out.d_min_m, p.d_cr_m, p.v_rep_max_mps);
    out.c = law::c(out.d_min_m, p.l1_m, p.l2_m);
    out.v_rep2_mps = law::v_rep2(out.c, p.k2, out.v_rel_mps);
    out.gamma = law::gamma(in.t_s - next.t_switch_s, p.tau_s());
    const S v_rep = std::min(out.v_rep1_mps + out.v_rep2_mps, p.v_rep_max_mps);
    out.v_rep_mod_mps = out.gamma * v_rep;
    out.v_cp_rep = out.v_rep_mod_mps * out.s;
    law::dls(J_cp, out.v_cp_rep, p.lambda_m, qd_rep);
    out.beta = law::beta(out.d_min_m, p.d_cr_m, out.d0_m);
  } else {
    out.beta = S(1);
  }

  // --- Attraction (algorithm "Integral term of the attraction vector") --------
  out.ee_m = kin.tcp.p;
  out.error_m = out.ee_m - in.goal_m;
  const bool freeze = in.avoidance_enabled && out.in_safety_zone;
  if (!freeze) next.psi_i -= p.k_i_per_s2 * in.dt_s * out.error_m;
  Vec3<S> v_lin = out.beta * (-p.k_p_per_s * out.error_m + next.psi_i);
  const S v_lin_norm = v_lin.norm();
  if (v_lin_norm > p.v_att_max_mps) v_lin *= p.v_att_max_mps / v_lin_norm;
  out.v_att.template head<3>() = v_lin;
  VecN<S, N> qd_att;
  if (p.keep_orientation) {
    const Mat3<S> R_err = in.goal_R * kin.tcp.R.transpose();
    const Eigen::AngleAxis<S> aa(R_err);
    out.v_att.template tail<3>() = out.beta * p.k_o_per_s * aa.angle() * aa.axis();
    Mat6N<S, N> J_e;
    eef_jacobian(kin, J_e);
    law::dls(J_e, Vec6<S>(out.v_att), p.lambda_m, qd_att);
  } else {
    Mat3N<S, N> J_e;
    eef_position_jacobian(kin, J_e);
    law::dls(J_e, v_lin, p.lambda_m, qd_att);
  }

  // --- q_dot = q_dot_att + q_dot_rep, then the joint limits --------------------
  // 1. Uniform scaling: the joint furthest over its speed limit sets one
  //    factor for all joints, so the direction of q_dot is kept.
  VecN<S, N> qd = qd_att + qd_rep;
  S ratio = S(0);
  for (int i = 0; i < N; ++i) {
    ratio = std::max(ratio, std::abs(qd[i]) / (p.joint_speed_fraction * model.qd_max_radps[i]));
  }
  if (ratio > S(1)) {
    out.speed_scale = S(1) / ratio;
    qd *= out.speed_scale;
    // The division can leave the limiting joint one rounding step above its
    // limit; clip that last ulp so the bound holds exactly.
    for (int i = 0; i < N; ++i) {
      const S v_lim = p.joint_speed_fraction * model.qd_max_radps[i];
      qd[i] = std::max(-v_lim, std::min(v_lim, qd[i]));
    }
  }
  // 2. Position limits, per joint: the speed towards a limit fades to zero
  //    over q_limit_band before the soft limit (limit - margin) and never
  //    crosses it within one period. Motion away from a limit is free. Only
  //    here can the direction change: a joint at its limit cannot follow.
  for (int i = 0; i < N; ++i) {
    const S v_lim = p.joint_speed_fraction * model.qd_max_radps[i];
    const S room = qd[i] > S(0) ? model.q_max_rad[i] - p.q_limit_margin_rad - in.q_rad[i]
                                : in.q_rad[i] - (model.q_min_rad[i] + p.q_limit_margin_rad);
    const S room_pos = room > S(0) ? room : S(0);
    const S allowed = std::min(v_lim * clamp01(room_pos / p.q_limit_band_rad), room_pos / in.dt_s);
    if (std::abs(qd[i]) > allowed) {
      qd[i] = qd[i] > S(0) ? allowed : -allowed;
      ++out.position_limited;
    }
  }
  if (!all_finite(qd) || !std::isfinite(ratio)) {
    return fail(StepStatus::non_finite_result, -1, S(0));
  }
  out.qd_cmd = qd;
  state = next;
  return StepStatus::ok;
}

}  // namespace sidestep
