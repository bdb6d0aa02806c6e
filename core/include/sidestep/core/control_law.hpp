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

#include <algorithm>
#include <cstdint>
#include <limits>

#include "sidestep/core/geometry.hpp"
#include "sidestep/core/config_check.hpp"
#include "sidestep/core/kinematics.hpp"
#include "sidestep/core/params.hpp"
#include "sidestep/core/robot_model.hpp"

namespace sidestep {

enum class StepStatus : unsigned char {
  ok = 0,
  invalid_parameters,   ///< diag.param names the parameter
  invalid_model,        ///< diag.model names what of the robot model is unusable
  model_not_validated,  ///< the ControllerModel was not made by ControllerModel::make
  non_finite_input,     ///< diag.input and diag.element name the element
  bad_time,             ///< dt <= 0, or t earlier than the last cycle (diag.time_ns)
  bad_obstacle,         ///< obstacle capsule diag.obstacle is non-finite or out of range
  bad_robot_capsule,    ///< robot capsule diag.robot_capsule came out non-finite or out of range
  non_finite_result,    ///< numerical failure; the command was replaced by zero
};

/// Which input of a step failed.
enum class InputField : unsigned char {
  none,
  q,
  qd,
  goal_position,
  goal_orientation,
  period,
  time,
  estimate_error,  ///< StepInput::estimate_error_m: not finite, or < 0
  latency,         ///< StepInput::latency_ns: < 0
  goal_velocity,   ///< StepInput::goal_velocity_mps: not finite
};

/// Which part of the robot model failed validation.
enum class ModelField : unsigned char {
  none,
  n_capsules,        ///< no capsule, or more than kMaxRobotCapsules
  q_limits,          ///< q_max <= q_min or not finite (element = joint)
  qd_max,            ///< speed limit not finite and > 0 (element = joint)
  qdd_max,           ///< acceleration or jerk bound not finite and >= 0 (element = joint)
  capsule_link,      ///< capsule on a link outside 0..N (element = capsule)
  capsule_geometry,  ///< capsule endpoint or radius not finite / out of range (element = capsule)
};

/// What failed, where, and the offending value: enough to act on without a
/// log. Only the fields that belong to the status are set; the others keep
/// their "none" values.
template <typename S>
struct Diagnostic {
  StepStatus status = StepStatus::ok;
  ParamId param = ParamId::none;        ///< invalid_parameters
  ModelField model = ModelField::none;  ///< invalid_model
  InputField input = InputField::none;  ///< non_finite_input, bad_time
  int element = -1;                     ///< joint, vector element or model capsule index
  int robot_capsule = -1;               ///< bad_robot_capsule
  int obstacle = -1;                    ///< bad_obstacle
  std::int64_t time_ns = 0;             ///< bad_time: the offending time or period
  S value = S(0);                       ///< the offending value, where there is one
  [[nodiscard]] bool ok() const noexcept { return status == StepStatus::ok; }
};

/// The parameters' check (core/config_check.hpp): the first parameter out
/// of its range (params.hpp), its value and the range as a rule.
template <typename S>
[[nodiscard]] ConfigCheck<ParamId, S> validate(const AvoidanceParams<S>& p) noexcept {
  const ParamId bad = first_invalid_param(p);
  if (bad == ParamId::none) return {};
  const char* rule =
      bad == ParamId::l1_m ? "must be >= 0 and below l2_m" : range_rule(kParams[static_cast<int>(bad)].range);
  return {bad, p[bad], rule};
}

/// The robot model's check: capsules, limits (element: the joint or the
/// capsule).
template <typename S, int N>
[[nodiscard]] ConfigCheck<ModelField, S> validate(const RobotModel<S, N>& m) noexcept {
  using F = ModelField;
  if (m.n_capsules < 1 || m.n_capsules > kMaxRobotCapsules) {
    return {F::n_capsules, S(m.n_capsules), "must be in [1, kMaxRobotCapsules]"};
  }
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(m.q_min_rad[i]) || !std::isfinite(m.q_max_rad[i]) || !(m.q_max_rad[i] > m.q_min_rad[i])) {
      return {F::q_limits, m.q_max_rad[i], "q_max must be above q_min, both finite", i};
    }
    if (!(m.qd_max_radps[i] > S(0)) || !std::isfinite(m.qd_max_radps[i])) {
      return {F::qd_max, m.qd_max_radps[i], "must be > 0", i};
    }
    for (const S v : {m.qdd_max_radps2[i], m.qddd_max_radps3[i]}) {
      if (!(v >= S(0)) || !std::isfinite(v)) return {F::qdd_max, v, "must be >= 0", i};
    }
  }
  for (int k = 0; k < m.n_capsules; ++k) {
    const LinkCapsule<S>& c = m.capsules[k];
    if (c.link < 0 || c.link > N) return {F::capsule_link, S(c.link), "must be a link in [0, N]", k};
    if (!finite_and_within(c.a_local, kMaxCoordinate_m<S>) || !finite_and_within(c.b_local, kMaxCoordinate_m<S>) ||
        !std::isfinite(c.radius_m) || !(c.radius_m >= S(0)) || c.radius_m > kMaxCoordinate_m<S>) {
      return {F::capsule_geometry, c.radius_m, "must be finite and within kMaxCoordinate_m", k};
    }
  }
  return {};
}

/// The constant description of a controller: the robot and the gains,
/// checked once when it is made (Pinocchio's Model). control_step reads it
/// and never re-checks it; a default-constructed model is refused.
template <typename S, int N>
class ControllerModel {
  static_assert(N > 0, "a robot needs at least one joint");

 public:
  ControllerModel() = default;

  /// Checks robot and params; on success `out` holds them and is valid.
  /// On failure `out` is left invalid and the Diagnostic says why.
  [[nodiscard]] static Diagnostic<S> make(const RobotModel<S, N>& robot, const AvoidanceParams<S>& params,
                                          ControllerModel& out) noexcept {
    out = ControllerModel{};
    if (const ConfigCheck<ParamId, S> c = validate(params); !c.ok()) {
      Diagnostic<S> d;
      d.status = StepStatus::invalid_parameters;
      d.param = c.field;
      d.value = c.value;
      return d;
    }
    if (const ConfigCheck<ModelField, S> c = validate(robot); !c.ok()) {
      Diagnostic<S> d;
      d.status = StepStatus::invalid_model;
      d.model = c.field;
      d.element = c.element;
      d.value = c.value;
      return d;
    }
    out.robot_ = robot;
    out.params_ = params;
    out.tau_s_ = params.tau_s();
    out.valid_ = true;
    return {};
  }

  [[nodiscard]] bool valid() const noexcept { return valid_; }
  [[nodiscard]] const RobotModel<S, N>& robot() const noexcept { return robot_; }
  [[nodiscard]] const AvoidanceParams<S>& params() const noexcept { return params_; }
  [[nodiscard]] S tau_s() const noexcept { return tau_s_; }

 private:
  RobotModel<S, N> robot_{};
  AvoidanceParams<S> params_{};
  S tau_s_ = S(0);
  bool valid_ = false;
};

/// Most pairs the all-pairs repulsion takes in one cycle. Beyond it the
/// farthest pairs are left out (and counted: StepOutput::pairs_dropped); the
/// closest pair is always kept. 3 robot capsules x 20 obstacle capsules (4
/// people) fit.
inline constexpr int kMaxRepulsionPairs = 64;

/// One robot capsule - obstacle capsule pair within reach of the all-pairs
/// repulsion (docs/control-law.md, "Repulsion from every pair").
template <typename S>
struct RepulsionPair {
  int robot_capsule = -1;
  int obstacle = -1;
  S d_m = S(0);                          ///< signed surface distance
  Vec3<S> s = Vec3<S>::UnitZ();          ///< unit direction, obstacle towards robot
  Vec3<S> p_robot = Vec3<S>::Zero();     ///< closest point on the robot's surface
  Vec3<S> p_obstacle = Vec3<S>::Zero();  ///< closest point on the obstacle's surface
  S v_rel_raw_mps = S(0);                ///< (J q_dot - v_human) . s
  S v_rel_mps = S(0);                    ///< filtered per pair (v_rel_filter_tau_s)
  S human_speed_towards_mps = S(0);      ///< the obstacle's speed at its closest point along s
  S closing_mps = S(0);                  ///< max(0, -min(v_rel, v_rel_raw))
  S d_cr_eff_m = S(0);                   ///< this pair's d_cr_effective
  S d0_m = S(0);
  S c = S(0);
  S v_rep1_mps = S(0);
  S v_rep2_mps = S(0);
  S gamma_threat = S(0);  ///< law::gamma_threat of this pair
  S gamma = S(0);         ///< effective gamma of this pair (its own threat term)
  S v_rep_mps = S(0);     ///< m_k = gamma min(v_rep1 + v_rep2, v_rep_max)
  S urgency_mps = S(0);   ///< u_k = gamma (v_rep1 + v_rep2): the repulsion asked for, before the cap
  S weight = S(0);        ///< (u_k / max_l u_l)^3 (0 when no pair repels)
  S beta = S(1);          ///< this pair's attraction factor
};

namespace detail {
/// A pair within reach, as the all-pairs list found it (its distance, the
/// v_rel filter of last cycle's same pair), before its terms.
template <typename S>
struct PairCandidate {
  CapsuleDistance<S> r{};
  int robot_capsule = -1;
  int obstacle = -1;
  bool have_prev = false;
  S prev_v_rel_mps = S(0);
};
}  // namespace detail

/// The workspace of one step (Pinocchio's Data), owned by the caller and
/// built once. After a step it holds what the step computed at the
/// measured q, for boards and supervisors to read instead of recomputing.
template <typename S, int N>
struct ControllerData {
  bool kinematics_valid = false;                 ///< kin, robot and J_e_pos hold the last step's q
  bool distance_valid = false;                   ///< distance holds the last step's set distance
  KinematicsData<S, N> kin{};                    ///< every frame and the TCP (robot base frame)
  RobotCapsuleSet<S> robot{};                    ///< the robot's capsules in the world
  SetDistance<S, kMaxRobotCapsules> distance{};  ///< robot capsules x obstacles
  Mat3N<S, N> J_cp = Mat3N<S, N>::Zero();        ///< point Jacobian at the closest robot point (zero: no pair)
  Mat3N<S, N> J_e_pos = Mat3N<S, N>::Zero();     ///< TCP positional Jacobian
  Mat6N<S, N> J_e = Mat6N<S, N>::Zero();         ///< TCP geometric Jacobian (keep_orientation only)
  /// The pairs the all-pairs repulsion took (repulsion = all_pairs; n_pairs
  /// = 0 otherwise), for the supervisor to check each of them.
  std::array<RepulsionPair<S>, kMaxRepulsionPairs> pairs{};
  /// pairs[k]'s point Jacobian at p_robot, as the law took it: the blend and
  /// the supervisor read it.
  std::array<Mat3N<S, N>, kMaxRepulsionPairs> pair_J{};
  int n_pairs = 0;
  /// The pair list's workspace (detail::list_pairs): held here so that a
  /// step does not initialise it.
  std::array<detail::PairCandidate<S>, kMaxRepulsionPairs> pair_candidates{};
};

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

/// The margin rule for gamma. gamma ramps the repulsion in over ~3 tau
/// after a controller switch, for a continuous command. When the closing
/// speed would carry the person to d_cr before that ramp completes, the
/// ramp must not delay the repulsion:
///   theta = clamp(horizon * closing / (d_min - d_cr), 0, 1)  (1 at or below d_cr),
///   gamma_eff = gamma + (1 - gamma) theta,
/// horizon = 3 tau, closing = max(0, -v_rel). With nobody approaching
/// (closing = 0) gamma_eff = gamma: the paper's continuity is kept wherever
/// the margin allows it.
template <typename S>
[[nodiscard]] S gamma_threat(S gap, S closing_mps, S horizon_s) noexcept {
  if (!(closing_mps > S(0))) return S(0);
  if (!(gap > S(0))) return S(1);
  const S x = horizon_s * closing_mps;
  return x >= gap ? S(1) : x / gap;
}

/// Damped least squares: x = J^T (J J^T + lambda^2 I)^-1 v. |x| <= |v| / (2 lambda).
template <typename S, int R, int N>
void dls(const Eigen::Matrix<S, R, N>& J, const Eigen::Matrix<S, R, 1>& v, S lambda, VecN<S, N>& x) noexcept {
  Eigen::Matrix<S, R, R> A;
  A.noalias() = J * J.transpose();
  A.diagonal().array() += lambda * lambda;
  const Eigen::Matrix<S, R, 1> y = A.llt().solve(v);
  x.noalias() = J.transpose() * y;
}

}  // namespace law

/// What the controller remembers between cycles (the paper's t0 and psi_i).
/// Times are integer nanoseconds of the caller's clock: a float second
/// count would lose millisecond resolution within hours of a shift.
template <typename S>
struct ControllerState {
  bool initialized = false;
  bool avoidance_enabled = false;   ///< mode of the last cycle
  std::int64_t t_switch_ns = 0;     ///< t0: time of the last controller switch
  Vec3<S> psi_i = Vec3<S>::Zero();  ///< quasi-integral term (m/s)
  std::int64_t t_last_ns = 0;
  bool v_rel_valid = false;  ///< v_rel_filtered holds a value
  S v_rel_filtered_mps = S(0);
  /// All-pairs repulsion: last cycle's pairs (those within reach), each
  /// with its filtered v_rel.
  struct PairMemory {
    int robot_capsule = -1;
    int obstacle = -1;
    S v_rel_mps = S(0);
  };
  std::array<PairMemory, kMaxRepulsionPairs> pair_memory{};
  int n_pair_memory = 0;

  /// Forget the integral and force a restart of gamma at the next cycle.
  void reset() noexcept { *this = ControllerState{}; }
};

template <typename S, int N>
struct StepInput {
  std::int64_t t_ns = 0;                     ///< time now (ns), from the caller's clock; >= 0 and never decreasing
  std::int64_t dt_ns = 0;                    ///< cycle period (ns) used for the integral and the limits, > 0
  VecN<S, N> q_rad = VecN<S, N>::Zero();     ///< measured joint positions
  VecN<S, N> qd_radps = VecN<S, N>::Zero();  ///< measured (or last commanded) joint speeds
  Vec3<S> goal_m = Vec3<S>::Zero();          ///< goal point p_g on the nominal path
  Mat3<S> goal_R = Mat3<S>::Identity();      ///< goal orientation (keep_orientation only)
  /// The goal point's velocity (m/s, base frame; goal_velocity()), fed
  /// forward with gain k_ff so that the integral need not carry it. Zero:
  /// the paper's law.
  Vec3<S> goal_velocity_mps = Vec3<S>::Zero();
  /// The caller did not carry out the last command in full (a stop ramp,
  /// the supervisor's scaling): the error that builds up meanwhile is not
  /// the law's to integrate, and is not stored to be released at the restart.
  bool freeze_integral = false;
  /// Collision avoidance active (CA segment). Toggling it is a controller
  /// switch and restarts gamma. Off: pure attraction, no repulsion, beta = 1.
  bool avoidance_enabled = true;
  /// d_cr_effective = d_cr + estimate_error_m + closing speed x (latency_ns
  /// + dt_ns): the bound of the human estimate's position error (0 for
  /// ground truth) and the distance the person closes while the estimate
  /// is old (sensor to command) and while this cycle's command is in force.
  S estimate_error_m = S(0);
  std::int64_t latency_ns = 0;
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
  S v_rel_mps = S(0);                    ///< filtered (see v_rel_filter_tau_s); this drives d0 and v_rep2
  S v_rel_raw_mps = S(0);                ///< (J_cp q_dot - v_human) . s before the filter
  S d0_m = S(0);
  S c = S(0);
  S v_rep1_mps = S(0);
  S v_rep2_mps = S(0);
  S gamma = S(0);                    ///< the effective gamma: gamma + (1 - gamma) gamma_threat
  S gamma_threat = S(0);             ///< see law::gamma_threat
  S closing_mps = S(0);              ///< max(0, -v_rel), the larger of the raw and filtered closing speeds
  S human_speed_towards_mps = S(0);  ///< the person's velocity at the closest point along s (> 0: approaching)
  S d_cr_eff_m = S(0);               ///< d_cr_effective, the critical distance this cycle used
  S v_rep_mod_mps = S(0);            ///< gamma * min(v_rep1 + v_rep2, v_rep_max)
  S beta = S(1);
  bool integral_held = false;         ///< the integral did not change: the safety zone, |e| >= i_band or the cap
  bool in_safety_zone = false;        ///< d_min - d_cr < d0: the integral is frozen
  Vec3<S> ee_m = Vec3<S>::Zero();     ///< TCP position
  Vec3<S> error_m = Vec3<S>::Zero();  ///< e = p_e - p_g
  Vec6<S> v_att = Vec6<S>::Zero();    ///< attraction twist (angular part zero unless keep_orientation)
  Vec3<S> v_cp_rep = Vec3<S>::Zero();
  S speed_scale = S(1);      ///< uniform factor applied for the joint speed limits
  int position_limited = 0;  ///< joints whose speed the position limits reduced
  int n_pairs = 0;           ///< all_pairs: the pairs within reach (ControllerData::pairs)
  int pairs_repelling = 0;   ///< all_pairs: of these, the pairs with a non-zero repulsion
  int pairs_dropped = 0;     ///< all_pairs: pairs within reach left out (more than kMaxRepulsionPairs)
};

namespace detail {

/// What every pair's terms share in one cycle.
template <typename S>
struct PairContext {
  const AvoidanceParams<S>& p;
  S dt_s;
  S exposure_s;  ///< the estimate's latency + one period (d_cr_effective)
  S estimate_error_m;
  S gamma_time;  ///< law::gamma at the time since the last switch
  S threat_horizon_s;
};

/// The law's terms of one pair (capsule distance r, robot capsule on
/// `link` of radius r_robot, obstacle j): J at the robot's closest surface
/// point, v_rel (filtered from prev_v_rel when have_prev), d_cr_effective,
/// d0, v_rep1, c, v_rep2, the effective gamma, m = gamma min(v_rep1 +
/// v_rep2, v_rep_max) and beta.
template <typename S, int N, int Cap>
void pair_terms(const PairContext<S>& x, const KinematicsData<S, N>& kin, int link, S r_robot,
                const CapsuleSet<S, Cap>& obstacles, int j, const CapsuleDistance<S>& r, const VecN<S, N>& qd,
                bool have_prev, S prev_v_rel, Mat3N<S, N>& J, RepulsionPair<S>& e) noexcept {
  const AvoidanceParams<S>& p = x.p;
  e.obstacle = j;
  e.d_m = r.distance;
  e.s = r.direction;
  e.p_robot = r.surface1(r_robot);
  e.p_obstacle = r.surface2(obstacles[j].radius);
  point_jacobian(kin, link, e.p_robot, J);
  Vec3<S> v_robot;
  v_robot.noalias() = J * qd;
  const Vec3<S> v_human = obstacles.point_velocity(j, r.t);
  e.v_rel_raw_mps = (v_robot - v_human).dot(e.s);
  e.human_speed_towards_mps = v_human.dot(e.s);
  if (!have_prev || !(p.v_rel_filter_tau_s > S(0))) {
    e.v_rel_mps = e.v_rel_raw_mps;
  } else {
    const S alpha = x.dt_s / (p.v_rel_filter_tau_s + x.dt_s);
    e.v_rel_mps = prev_v_rel + alpha * (e.v_rel_raw_mps - prev_v_rel);
  }
  e.closing_mps = std::max(S(0), -std::min(e.v_rel_mps, e.v_rel_raw_mps));
  e.d_cr_eff_m = p.d_cr_m + x.estimate_error_m + e.closing_mps * x.exposure_s;
  e.d0_m = law::d0(p.d1_m, p.c_v_s, e.v_rel_mps);
  e.v_rep1_mps = law::v_rep1(p.k1_mps, e.d0_m, e.d_m, e.d_cr_eff_m, p.v_rep_max_mps);
  e.c = law::c(e.d_m, p.l1_m, p.l2_m);
  // The damping's closing speed is at least the person's own approach
  // (k2_human of it): v_rel alone falls as the robot retreats, and a robot
  // moving away then retreats at only c k2 / (1 + c k2) of the person's speed.
  e.v_rep2_mps = law::v_rep2(e.c, p.k2, std::min(e.v_rel_mps, -p.k2_human * e.human_speed_towards_mps));
  e.gamma_threat = law::gamma_threat(e.d_m - e.d_cr_eff_m, e.closing_mps, x.threat_horizon_s);
  e.gamma = x.gamma_time + (S(1) - x.gamma_time) * e.gamma_threat;
  e.v_rep_mps = e.gamma * std::min(e.v_rep1_mps + e.v_rep2_mps, p.v_rep_max_mps);
  e.urgency_mps = e.gamma * (e.v_rep1_mps + e.v_rep2_mps);
  e.beta = law::beta(e.d_m, e.d_cr_eff_m, e.d0_m);
}

/// A bound of the speed of every point of a robot capsule on `link`: the
/// larger of its axis ends' speeds plus |omega| x radius (the velocity of a
/// rigid link is affine along the axis).
template <typename S, int N>
[[nodiscard]] S capsule_speed_bound(const KinematicsData<S, N>& kin, int link, const Capsule<S>& c,
                                    const VecN<S, N>& qd) noexcept {
  Vec3<S> va = Vec3<S>::Zero();
  Vec3<S> vb = Vec3<S>::Zero();
  Vec3<S> w = Vec3<S>::Zero();
  const int last = link < N ? link : N;
  for (int i = 1; i <= last; ++i) {
    const Frame<S>& f = kin.frame[i];
    const Vec3<S> z = f.R.col(2);
    va += qd[i - 1] * z.cross(c.a - f.p);
    vb += qd[i - 1] * z.cross(c.b - f.p);
    w += qd[i - 1] * z;
  }
  return std::max(va.norm(), vb.norm()) + w.norm() * c.radius;
}

/// The whole robot against one obstacle, for the pair list over a large
/// set: the box of all robot capsules and the largest of their pairs'
/// terms (point speed bound, last cycle's closing speed, minimum so far).
/// An obstacle whose box is farther from it than the largest bound any of
/// its pairs could have is skipped whole: exact, since each pair's boxes
/// are at least as far apart. For a few people, all near the robot, it
/// costs more than it saves (docs/performance.md), so the cell's sets do
/// without it.
template <typename S>
struct WholeRobot {
  Aabb<S> box{Vec3<S>::Zero(), Vec3<S>::Zero()};
  S speed_max = S(0);
  S closing_max = S(0);
  S min_max = std::numeric_limits<S>::infinity();  ///< the largest robot capsule minimum so far

  void make(int n, const Aabb<S>* boxes, const S* speed, const S* closing) noexcept {
    if (n > 0) box = boxes[0];
    for (int i = 0; i < n; ++i) {
      box.lo = box.lo.cwiseMin(boxes[i].lo);
      box.hi = box.hi.cwiseMax(boxes[i].hi);
      speed_max = std::max(speed_max, speed[i]);
      closing_max = std::max(closing_max, closing[i]);
    }
  }
  /// A robot capsule's minimum went down.
  void lowered(int n, const S* robot_min) noexcept {
    min_max = robot_min[0];
    for (int i = 1; i < n; ++i) min_max = std::max(min_max, robot_min[i]);
  }
  /// Whether an obstacle box is beyond every pair's bound (reach_max: the largest closing speed's reach).
  /// farther_than written out: calling it costs 2 % more at 1000 obstacles (docs/performance.md).
  [[nodiscard]] bool beyond(const Aabb<S>& b, S reach_max) const noexcept {
    const S bound = std::max(reach_max, min_max);
    const Vec3<S> gap = (b.lo - box.hi).cwiseMax(box.lo - b.hi).cwiseMax(Vec3<S>::Zero());
    return gap.squaredNorm() > bound * bound;
  }
};

/// Every robot capsule x obstacle pair that can repel this cycle, into
/// data.pairs (the closest kMaxRepulsionPairs), with each pair's v_rel
/// filter carried in the state; and the set distance into data.distance,
/// as min_distance gives it (the sets were validated). A pair can repel
/// only within its reach:
///   reach = max(l2, d_cr + e + d1 + (c_v + exposure) v_c),
/// with v_c a bound of its closing speed (the two capsules' point speed
/// bounds, or the pair's filtered closing speed if larger): beyond it
/// v_rep1 = v_rep2 = 0, since d - d_cr_eff >= d0 and d >= l2. Each
/// distance is computed once, and only where the capsules' boxes are within
/// the larger of the reach and the robot capsule's minimum so far.
template <typename S, int N, int Cap>
void list_pairs(const PairContext<S>& x, const RobotModel<S, N>& model, const KinematicsData<S, N>& kin,
                ControllerData<S, N>& data, const ControllerState<S>& state, ControllerState<S>& next,
                const VecN<S, N>& qd, const CapsuleSet<S, Cap>& obstacles, StepOutput<S, N>& out) noexcept {
  using Memory = typename ControllerState<S>::PairMemory;
  const AvoidanceParams<S>& p = x.p;
  const RobotCapsuleSet<S>& robot = data.robot;
  SetDistance<S, kMaxRobotCapsules>& md = data.distance;
  std::array<S, kMaxRobotCapsules> robot_speed{};
  std::array<S, kMaxRobotCapsules> prev_closing{};  // the largest filtered closing speed of its pairs last cycle
  std::array<Aabb<S>, kMaxRobotCapsules> robot_box{};
  for (int i = 0; i < robot.size(); ++i) {
    robot_speed[i] = capsule_speed_bound(kin, model.capsules[i].link, robot[i], qd);
    robot_box[i] = aabb(robot[i]);
  }
  for (int k = 0; k < state.n_pair_memory; ++k) {
    const Memory& m = state.pair_memory[k];
    if (m.robot_capsule >= 0 && m.robot_capsule < robot.size()) {
      prev_closing[m.robot_capsule] = std::max(prev_closing[m.robot_capsule], -m.v_rel_mps);
    }
  }
  const S reach_at_rest = p.d_cr_m + x.estimate_error_m + p.d1_m;
  auto reach = [&](S v_c) noexcept { return std::max(p.l2_m, reach_at_rest + (p.c_v_s + x.exposure_s) * v_c); };
  // The pairs within reach: the closest kMaxRepulsionPairs (a max-heap by
  // distance once full).
  auto before = [](const auto& a, const auto& b) noexcept {
    return a.obstacle < b.obstacle || (a.obstacle == b.obstacle && a.robot_capsule < b.robot_capsule);
  };
  std::array<detail::PairCandidate<S>, kMaxRepulsionPairs>& cand = data.pair_candidates;
  struct Entry {
    S d;
    int slot;
  };
  auto farther = [](const Entry& a, const Entry& b) noexcept { return a.d < b.d || (a.d == b.d && a.slot < b.slot); };
  std::array<Entry, kMaxRepulsionPairs> heap;  // a max-heap by distance
  int n_cand = 0;
  S best_all = std::numeric_limits<S>::infinity();
  CapsuleDistance<S> r;
  // Sets larger than the cell's (clutter, a point cloud's capsules) first
  // test each obstacle against the whole robot (WholeRobot).
  constexpr bool kWhole = Cap > kMaxObstacles;
  WholeRobot<S> whole;
  if constexpr (kWhole) whole.make(robot.size(), robot_box.data(), robot_speed.data(), prev_closing.data());
  for (int j = 0; j < obstacles.size(); ++j) {
    // sqrt(max(a, b)) = max(sqrt(a), sqrt(b)): one root, the same value.
    const S obstacle_speed = std::sqrt(std::max(obstacles.vel_a(j).squaredNorm(), obstacles.vel_b(j).squaredNorm()));
    const Aabb<S> box = aabb(obstacles[j]);
    if constexpr (kWhole) {
      if (whole.beyond(box, reach(std::max(whole.speed_max + obstacle_speed, whole.closing_max)))) continue;
    }
    for (int i = 0; i < robot.size(); ++i) {
      S& robot_min = md.robot_min[i];
      // The boxes' gap is a lower bound of the distance (farther_than, inline).
      const Vec3<S> gap = (box.lo - robot_box[i].hi).cwiseMax(robot_box[i].lo - box.hi).cwiseMax(Vec3<S>::Zero());
      // The pair's reach at the largest filtered closing speed of this robot
      // capsule's pairs last cycle: at least its reach with its own.
      const S v_pair = robot_speed[i] + obstacle_speed;
      const S reach_bound = reach(std::max(v_pair, prev_closing[i]));
      const S bound = std::max(reach_bound, robot_min);
      if (bound < S(0) ? gap.squaredNorm() > S(0) : gap.squaredNorm() > bound * bound) continue;
      capsule_distance_valid(robot[i], obstacles[j], r);
      if (r.distance < robot_min) {
        robot_min = r.distance;
        md.robot_min_obstacle[i] = j;
        if constexpr (kWhole) whole.lowered(robot.size(), md.robot_min.data());
      }
      if (r.distance < best_all) {  // ties: the first pair in (obstacle, robot) order, as min_distance
        best_all = r.distance;
        md.robot_index = i;
        md.obstacle_index = j;
        md.closest = r;
      }
      if (!(r.distance < reach_bound)) continue;  // then beyond its own reach too: no need to look it up
      // Last cycle's pairs are in (obstacle, robot capsule) order.
      const Memory* const mem_end = state.pair_memory.data() + state.n_pair_memory;
      const Memory* prev = std::lower_bound(state.pair_memory.data(), mem_end, Memory{i, j, S(0)}, before);
      if (prev != mem_end && (prev->robot_capsule != i || prev->obstacle != j)) prev = mem_end;
      const bool have_prev = prev != mem_end;
      const S prev_v = have_prev ? prev->v_rel_mps : S(0);
      if (!(r.distance < reach(std::max(v_pair, -prev_v)))) continue;
      if (n_cand < kMaxRepulsionPairs) {
        cand[n_cand] = {r, i, j, have_prev, prev_v};
        heap[n_cand] = {r.distance, n_cand};
        if (++n_cand == kMaxRepulsionPairs) std::make_heap(heap.begin(), heap.end(), farther);
        continue;
      }
      // Full: the farthest candidate gives way to a closer one.
      ++out.pairs_dropped;
      if (!(r.distance < heap.front().d)) continue;
      std::pop_heap(heap.begin(), heap.end(), farther);
      cand[heap.back().slot] = {r, i, j, have_prev, prev_v};
      heap.back().d = r.distance;
      std::push_heap(heap.begin(), heap.end(), farther);
    }
  }
  // The pairs' terms, in (obstacle, robot capsule) order.
  std::array<int, kMaxRepulsionPairs> order;
  for (int k = 0; k < n_cand; ++k) order[k] = k;
  if (out.pairs_dropped > 0) {
    std::sort(order.begin(), order.begin() + n_cand, [&](int a, int b) noexcept { return before(cand[a], cand[b]); });
  }
  for (int k = 0; k < n_cand; ++k) {
    const detail::PairCandidate<S>& c = cand[order[k]];
    RepulsionPair<S>& e = data.pairs[k];
    pair_terms(x, kin, model.capsules[c.robot_capsule].link, robot[c.robot_capsule].radius, obstacles, c.obstacle, c.r,
               qd, c.have_prev, c.prev_v_rel_mps, data.pair_J[k], e);
    e.robot_capsule = c.robot_capsule;
    next.pair_memory[k] = {c.robot_capsule, c.obstacle, e.v_rel_mps};
  }
  data.n_pairs = n_cand;
  next.n_pair_memory = n_cand;
  out.n_pairs = data.n_pairs;
}

/// The retreat floor: the blend of several pairs is a compromise, and the
/// most urgent pair `top` (the largest u_k; the first of equals) may get less
/// than the person closes on it, or even be moved towards. When that pair
/// is at the cap (u_k > m_k: below it, its cubed weight already sets it
/// apart), its point then retreats along s_k at least at the person's speed
/// towards it (up to its m_k), by the least joint change that does it
/// (along J_k^T s_k). Where the blend gives it that already, nothing
/// changes.
template <typename S, int N>
void retreat_floor(const ControllerData<S, N>& data, int top, VecN<S, N>& qd_rep) noexcept {
  const RepulsionPair<S>& e = data.pairs[top];
  if (!(e.urgency_mps > e.v_rep_mps)) return;  // below the cap its weight already tells
  const S floor = std::min(e.v_rep_mps, e.human_speed_towards_mps);
  if (!(floor > S(0))) return;
  const VecN<S, N> a = data.pair_J[top].transpose() * e.s;
  const S aa = a.squaredNorm();
  const S short_by = floor - a.dot(qd_rep);
  if (short_by > S(0) && aa > S(1e-12)) qd_rep += (short_by / aa) * a;
}

/// The all-pairs repulsion: the joint speeds that best give every pair k
/// its repulsion m_k s_k at its closest point, each weighted by w_k = (u_k /
/// max u)^3, u_k = gamma (v_rep1 + v_rep2) its repulsion before the cap
/// (damped least squares with weights):
///   q_dot_rep = (sum_k w_k J_k^T J_k + lambda^2 I)^-1 sum_k w_k J_k^T m_k s_k.
/// Where no pair reaches the cap, u_k = m_k. One pair (w = 1) is the
/// paper's J^T (J J^T + lambda^2 I)^-1 v. Returns the number of pairs with
/// m_k > 0.
template <typename S, int N>
int blend_pairs(S lambda, const RobotModel<S, N>& model, ControllerData<S, N>& data, VecN<S, N>& qd_rep) noexcept {
  qd_rep.setZero();
  S u_max = S(0);
  int top = -1;  // the first of the largest
  for (int k = 0; k < data.n_pairs; ++k) {
    if (data.pairs[k].urgency_mps > u_max) {
      u_max = data.pairs[k].urgency_mps;
      top = k;
    }
  }
  if (top < 0) return 0;
  Eigen::Matrix<S, N, N> A = Eigen::Matrix<S, N, N>::Zero();
  A.diagonal().setConstant(lambda * lambda);
  VecN<S, N> b = VecN<S, N>::Zero();
  int repelling = 0;
  for (int k = 0; k < data.n_pairs; ++k) {
    RepulsionPair<S>& e = data.pairs[k];
    // Cubed: the most urgent pairs dominate the blend, and a pair at a
    // tenth of the largest repulsion weighs a thousandth (docs/control-law.md).
    // Before the cap: of two pairs at the cap, the one closed faster weighs more.
    const S u = e.urgency_mps / u_max;
    e.weight = u * u * u;
    if (!(e.weight > S(0))) continue;
    ++repelling;
    const Mat3N<S, N>& J = data.pair_J[k];
    // w J^T J, the lower triangle (the Cholesky factorisation reads no
    // other), over the joints that move the pair's point (J's columns
    // beyond its link are zero).
    const int moving = std::min(model.capsules[e.robot_capsule].link, N);
    for (int c = 0; c < moving; ++c) {
      for (int r = c; r < moving; ++r) {
        A(r, c) += e.weight * ((J(0, r) * J(0, c) + J(1, r) * J(1, c)) + J(2, r) * J(2, c));
      }
    }
    b.noalias() += (e.weight * e.v_rep_mps) * (J.transpose() * e.s);
  }
  qd_rep = A.llt().solve(b);
  if (repelling > 1) retreat_floor(data, top, qd_rep);  // one pair: the paper's law
  return repelling;
}

}  // namespace detail

namespace detail {

/// A step's input faults, before anything is computed: the model made by
/// ControllerModel::make, finite joint values and goal, a positive period,
/// a time that never goes back, valid estimate bounds.
template <typename S, int N>
[[nodiscard]] Diagnostic<S> check_step_input(const ControllerModel<S, N>& cm, const ControllerState<S>& state,
                                             const StepInput<S, N>& in) noexcept {
  auto input_fault = [](StepStatus st, InputField f, int element, S value) noexcept {
    Diagnostic<S> d;
    d.status = st;
    d.input = f;
    d.element = element;
    d.value = value;
    return d;
  };
  auto time_fault = [](InputField f, std::int64_t ns) noexcept {
    Diagnostic<S> d;
    d.status = StepStatus::bad_time;
    d.input = f;
    d.time_ns = ns;
    return d;
  };
  if (!cm.valid()) {
    Diagnostic<S> d;
    d.status = StepStatus::model_not_validated;
    return d;
  }
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(in.q_rad[i])) return input_fault(StepStatus::non_finite_input, InputField::q, i, in.q_rad[i]);
    if (!std::isfinite(in.qd_radps[i])) {
      return input_fault(StepStatus::non_finite_input, InputField::qd, i, in.qd_radps[i]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(in.goal_m[i])) {
      return input_fault(StepStatus::non_finite_input, InputField::goal_position, i, in.goal_m[i]);
    }
    if (!std::isfinite(in.goal_velocity_mps[i])) {
      return input_fault(StepStatus::non_finite_input, InputField::goal_velocity, i, in.goal_velocity_mps[i]);
    }
  }
  for (int i = 0; i < 9; ++i) {
    if (!std::isfinite(in.goal_R.data()[i])) {
      return input_fault(StepStatus::non_finite_input, InputField::goal_orientation, i, in.goal_R.data()[i]);
    }
  }
  if (in.dt_ns <= 0) {
    return time_fault(InputField::period, in.dt_ns);
  }
  // A negative time is refused too: with 0 <= t_switch <= t, the duration
  // t - t_switch can never overflow.
  if (in.t_ns < 0 || (state.initialized && in.t_ns < state.t_last_ns)) {
    return time_fault(InputField::time, in.t_ns);
  }
  if (!std::isfinite(in.estimate_error_m) || in.estimate_error_m < S(0)) {
    return input_fault(StepStatus::non_finite_input, InputField::estimate_error, -1, in.estimate_error_m);
  }
  if (in.latency_ns < 0) {
    return time_fault(InputField::latency, in.latency_ns);
  }
  return {};
}

/// The state after the controller switch (algorithm "Modified repulsion
/// vector"): toggling avoidance restarts gamma's time.
template <typename S, int N>
[[nodiscard]] ControllerState<S> switched(const ControllerState<S>& state, const StepInput<S, N>& in) noexcept {
  ControllerState<S> next = state;
  if (!next.initialized || next.avoidance_enabled != in.avoidance_enabled) {
    next.t_switch_ns = in.t_ns;
    next.avoidance_enabled = in.avoidance_enabled;
    next.initialized = true;
  }
  next.t_last_ns = in.t_ns;
  return next;
}

/// Copies the closest pair's terms into the step's output (no pair: the
/// critical distance and d0 at rest), and whether any pair is in its
/// safety zone.
template <typename S, int N, int RC>
void report_closest(const RepulsionPair<S>& closest, const SetDistance<S, RC>& md, bool have_pair,
                    const AvoidanceParams<S>& p, S estimate_error_m, const ControllerData<S, N>& data,
                    StepOutput<S, N>& out) noexcept {
  if (have_pair) {
    out.d_min_m = closest.d_m;
    out.robot_capsule = md.robot_index;
    out.obstacle_capsule = md.obstacle_index;
    out.s = closest.s;
    out.p_robot = closest.p_robot;
    out.p_obstacle = closest.p_obstacle;
    out.v_rel_raw_mps = closest.v_rel_raw_mps;
    out.v_rel_mps = closest.v_rel_mps;
    out.human_speed_towards_mps = closest.human_speed_towards_mps;
    out.closing_mps = closest.closing_mps;
    out.d_cr_eff_m = closest.d_cr_eff_m;
    out.d0_m = closest.d0_m;
  } else {
    out.d_cr_eff_m = p.d_cr_m + estimate_error_m;
    out.d0_m = law::d0(p.d1_m, p.c_v_s, S(0));
  }
  out.in_safety_zone = have_pair && (out.d_min_m - out.d_cr_eff_m < out.d0_m);
  for (int k = 0; k < data.n_pairs; ++k) {  // all_pairs: the safety zone of any pair
    const RepulsionPair<S>& e = data.pairs[k];
    out.in_safety_zone = out.in_safety_zone || e.d_m - e.d_cr_eff_m < e.d0_m;
  }
}

}  // namespace detail

namespace law {

/// The attraction (algorithm "Integral term of the attraction vector"):
/// v = beta (k_ff v_g - K_p e + psi_i), capped at v_att_max. The goal's own
/// velocity is fed forward (k_ff = 0: the paper's law). The integral psi_i
/// is frozen in the safety zone (the paper, `freeze`), grows only while the
/// error is within i_band, and not while the attraction is capped
/// (anti-windup: an error the robot was held back from, or a step, is not
/// stored to be released past the goal later). Returns v; `held` says the
/// integral did not change.
template <typename S>
[[nodiscard]] Vec3<S> attraction(const AvoidanceParams<S>& p, const Vec3<S>& error_m, const Vec3<S>& goal_velocity_mps,
                                 S beta, bool freeze, S dt_s, Vec3<S>& psi_i, bool& held) noexcept {
  held = true;
  const Vec3<S> v_ff = p.k_ff * goal_velocity_mps;
  S k_p = p.k_p_per_s;
  const S e = error_m.norm();
  if (p.approach_a_mps2 > S(0)) {
    const S fast = e > S(0) ? std::min(std::sqrt(S(2) * p.approach_a_mps2 / e), p.k_near_per_s) : p.k_near_per_s;
    k_p = std::max(k_p, fast);
  }
  if (!freeze && e < p.i_band_m) {
    const Vec3<S> psi_try = psi_i - p.k_i_per_s2 * dt_s * error_m;
    const bool capped = (beta * (v_ff - k_p * error_m + psi_try)).norm() > p.v_att_max_mps;
    if (!capped || psi_try.norm() < psi_i.norm()) {
      // Bounded so that it can never hold the TCP outside its own band: an
      // integral frozen at |psi| = K_p e would keep the error at e for good.
      const S psi_max = S(0.5) * p.k_p_per_s * p.i_band_m;
      const S n = psi_try.norm();
      psi_i = n > psi_max ? Vec3<S>(psi_try * (psi_max / n)) : psi_try;
      held = false;
    }
  }
  Vec3<S> v_lin = beta * (v_ff - k_p * error_m + psi_i);
  const S v_lin_norm = v_lin.norm();
  if (v_lin_norm > p.v_att_max_mps) v_lin *= p.v_att_max_mps / v_lin_norm;
  return v_lin;
}

/// The speed (rad/s, >= 0) joint i may have at q towards its upper
/// (`towards_max`) or lower position limit: its speed limit, fading to zero
/// over q_limit_band before the soft limit (limit - margin), and never
/// enough to cross it within one period.
template <typename S, int N>
[[nodiscard]] S allowed_speed(const RobotModel<S, N>& model, const AvoidanceParams<S>& p, const VecN<S, N>& q_rad,
                              S dt_s, int i, bool towards_max) noexcept {
  const S v_lim = p.joint_speed_fraction * model.qd_max_radps[i];
  const S room = towards_max ? model.q_max_rad[i] - p.q_limit_margin_rad - q_rad[i]
                             : q_rad[i] - (model.q_min_rad[i] + p.q_limit_margin_rad);
  const S room_pos = room > S(0) ? room : S(0);
  return std::min(v_lim * clamp01(room_pos / p.q_limit_band_rad), room_pos / dt_s);
}

/// The joint limits on q_dot = q_dot_att + q_dot_rep. Returns the ratio of
/// the fastest joint to its limit (to check that it is finite);
/// speed_scale and position_limited report what acted.
template <typename S, int N>
S joint_limits(const RobotModel<S, N>& model, const AvoidanceParams<S>& p, const VecN<S, N>& q_rad, S dt_s,
               VecN<S, N>& qd, S& speed_scale, int& position_limited) noexcept {
  // 1. Uniform scaling: the joint furthest over its speed limit sets one
  //    factor for all joints, so the direction of q_dot is kept.
  S ratio = S(0);
  for (int i = 0; i < N; ++i) {
    ratio = std::max(ratio, std::abs(qd[i]) / (p.joint_speed_fraction * model.qd_max_radps[i]));
  }
  if (ratio > S(1)) {
    speed_scale = S(1) / ratio;
    qd *= speed_scale;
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
    const S allowed = allowed_speed(model, p, q_rad, dt_s, i, qd[i] > S(0));
    if (std::abs(qd[i]) > allowed) {
      qd[i] = qd[i] > S(0) ? allowed : -allowed;
      ++position_limited;
    }
  }
  return ratio;
}

/// Scales q_dot by one factor t in [0, 1] (its direction kept) into what
/// joint_limits allows at q: every joint within its speed limit and its
/// allowed speed towards a position limit (allowed_speed). For a command
/// changed after the law, such as the supervisor's gate, whose projection
/// can move one joint faster while it removes another pair's closing
/// component; scaling towards zero keeps every half-space a <= b with
/// b >= 0 the gate projected onto. Returns t (1: it was within).
template <typename S, int N>
S scale_into_joint_limits(const RobotModel<S, N>& model, const AvoidanceParams<S>& p, const VecN<S, N>& q_rad, S dt_s,
                          VecN<S, N>& qd) noexcept {
  S t = S(1);
  VecN<S, N> allowed;
  for (int i = 0; i < N; ++i) {
    allowed[i] = allowed_speed(model, p, q_rad, dt_s, i, qd[i] > S(0));
    if (std::abs(qd[i]) > allowed[i]) t = std::min(t, allowed[i] / std::abs(qd[i]));
  }
  if (!(t < S(1))) return S(1);
  qd *= t;
  // The division can leave the limiting joint one rounding step above.
  for (int i = 0; i < N; ++i) qd[i] = std::max(-allowed[i], std::min(allowed[i], qd[i]));
  return t;
}

}  // namespace law

/// One controller cycle. Returns the status (also in out.diag). On any error
/// the command is zero (hold) and the state is left unchanged. The model
/// was checked when it was made; only the inputs are checked here.
/// `data` is the caller's workspace; after the call it holds the
/// kinematics, capsules and distances at in.q (see its valid flags).
template <typename S, int N, int Cap>
[[nodiscard]] StepStatus control_step(const ControllerModel<S, N>& cm, ControllerState<S>& state,
                                      ControllerData<S, N>& data, const StepInput<S, N>& in,
                                      const CapsuleSet<S, Cap>& obstacles, StepOutput<S, N>& out) noexcept {
  out = StepOutput<S, N>{};
  data.kinematics_valid = false;
  data.distance_valid = false;
  auto fail = [&](Diagnostic<S> d) noexcept {
    out.qd_cmd.setZero();
    out.diag = d;
    return d.status;
  };

  if (const Diagnostic<S> d = detail::check_step_input(cm, state, in); !d.ok()) return fail(d);
  const RobotModel<S, N>& model = cm.robot();
  const AvoidanceParams<S>& p = cm.params();
  const S dt_s = seconds<S>(in.dt_ns);

  // --- Kinematics and distance --------------------------------------------------
  KinematicsData<S, N>& kin = data.kin;
  forward_kinematics(model.chain, in.q_rad, kin);
  place_robot_capsules(model, kin, data.robot);
  eef_position_jacobian(kin, data.J_e_pos);
  data.kinematics_valid = true;
  SetDistance<S, kMaxRobotCapsules>& md = data.distance;
  const bool all_pairs = p.repulsion == RepulsionMode::all_pairs;
  // all_pairs: the pair list computes the set distance with its pairs.
  const DistanceStatus ds =
      all_pairs ? validate_sets(data.robot, obstacles, md) : min_distance(data.robot, obstacles, md);
  if (ds != DistanceStatus::ok) {
    Diagnostic<S> d;
    d.status = md.bad_obstacle >= 0 ? StepStatus::bad_obstacle : StepStatus::bad_robot_capsule;
    d.obstacle = md.bad_obstacle;
    d.robot_capsule = md.bad_robot_capsule;
    return fail(d);
  }

  // --- Controller switch (algorithm "Modified repulsion vector") ---------------
  ControllerState<S> next = detail::switched(state, in);

  // --- Repulsion ---------------------------------------------------------------
  Mat3N<S, N>& J_cp = data.J_cp;
  J_cp.setZero();
  VecN<S, N> qd_rep = VecN<S, N>::Zero();
  data.n_pairs = 0;
  const detail::PairContext<S> ctx{p,
                                   dt_s,
                                   seconds<S>(in.latency_ns + in.dt_ns),
                                   in.estimate_error_m,
                                   law::gamma(seconds<S>(in.t_ns - next.t_switch_ns), cm.tau_s()),
                                   S(3) * cm.tau_s()};
  if (all_pairs) detail::list_pairs(ctx, model, kin, data, state, next, in.qd_radps, obstacles, out);
  data.distance_valid = true;
  const bool have_pair = md.robot_index >= 0;
  RepulsionPair<S> closest;
  if (have_pair) {
    const int link = model.capsules[md.robot_index].link;
    detail::pair_terms(ctx, kin, link, data.robot[md.robot_index].radius, obstacles, md.obstacle_index, md.closest,
                       in.qd_radps, next.v_rel_valid, next.v_rel_filtered_mps, J_cp, closest);
    closest.robot_capsule = md.robot_index;
    next.v_rel_filtered_mps = closest.v_rel_mps;
    next.v_rel_valid = true;
  } else {
    next.v_rel_valid = false;
  }
  for (int k = 0; k < data.n_pairs; ++k) {  // all_pairs: the closest pair's entry has its per-pair filter
    const RepulsionPair<S>& e = data.pairs[k];
    if (e.robot_capsule == md.robot_index && e.obstacle == md.obstacle_index) closest = e;
  }
  detail::report_closest(closest, md, have_pair, p, in.estimate_error_m, data, out);
  if (in.avoidance_enabled && have_pair) {
    out.c = closest.c;
    out.v_rep1_mps = closest.v_rep1_mps;
    out.v_rep2_mps = closest.v_rep2_mps;
    out.gamma_threat = closest.gamma_threat;
    out.gamma = closest.gamma;
    out.v_rep_mod_mps = closest.v_rep_mps;
    out.v_cp_rep = out.v_rep_mod_mps * out.s;
    out.beta = closest.beta;
    if (!all_pairs) {
      law::dls(J_cp, out.v_cp_rep, p.lambda_m, qd_rep);
    } else {
      // The smallest beta of all pairs: the attraction fades near any of them.
      for (int k = 0; k < data.n_pairs; ++k) out.beta = std::min(out.beta, data.pairs[k].beta);
      out.pairs_repelling = detail::blend_pairs(p.lambda_m, model, data, qd_rep);
    }
  } else {
    out.beta = S(1);
  }

  // --- Attraction (algorithm "Integral term of the attraction vector") --------
  out.ee_m = kin.tcp.p;
  out.error_m = out.ee_m - in.goal_m;
  const bool freeze = (in.avoidance_enabled && out.in_safety_zone) || in.freeze_integral;
  const Vec3<S> v_lin =
      law::attraction(p, out.error_m, in.goal_velocity_mps, out.beta, freeze, dt_s, next.psi_i, out.integral_held);
  out.v_att.template head<3>() = v_lin;
  VecN<S, N> qd_att;
  if (p.keep_orientation) {
    const Mat3<S> R_err = in.goal_R * kin.tcp.R.transpose();
    const Eigen::AngleAxis<S> aa(R_err);
    out.v_att.template tail<3>() = out.beta * p.k_o_per_s * aa.angle() * aa.axis();
    eef_jacobian(kin, data.J_e);
    law::dls(data.J_e, Vec6<S>(out.v_att), p.lambda_m, qd_att);
  } else {
    law::dls(data.J_e_pos, v_lin, p.lambda_m, qd_att);
  }

  // --- q_dot = q_dot_att + q_dot_rep, then the joint limits --------------------
  VecN<S, N> qd = qd_att + qd_rep;
  const S ratio = law::joint_limits(model, p, in.q_rad, dt_s, qd, out.speed_scale, out.position_limited);
  if (!all_finite(qd) || !std::isfinite(ratio)) {
    Diagnostic<S> d;
    d.status = StepStatus::non_finite_result;
    return fail(d);
  }
  out.qd_cmd = qd;
  state = next;
  return StepStatus::ok;
}

}  // namespace sidestep
