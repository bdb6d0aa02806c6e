// sidestep core: the gains and limits of the control law, listed once.
//
// SIDESTEP_AVOIDANCE_PARAMS is the one list of the law's scalar parameters:
// name (with its unit as suffix), default, unit, admissible range and what
// it does. Everything else is generated from it: the AvoidanceParams
// members and their defaults, the ParamId enum, the table kParams (name,
// unit, default, range) that loaders and documentation read, access by id,
// lookup by name and validation. Adding a parameter is one line here.
// Defaults are the values tuned for the iiwa cell of the paper
// (docs/control-law.md).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>

namespace sidestep {

/// Admissible ranges: nonneg [0, inf), positive (0, inf), fraction (0, 1].
/// Every value must also be finite.
enum class ParamRange : std::uint8_t { nonneg, positive, fraction };

// X(name, default, unit, range, description)
#define SIDESTEP_AVOIDANCE_PARAMS(X)                                                            \
  /* Repulsion (eq. v_rep1, d0, v_rep2, c) */                                                   \
  X(d_cr_m, 0.03, "m", nonneg, "critical distance: the robot must not come closer")             \
  X(d1_m, 0.12, "m", positive, "minimum width of the influence band beyond d_cr")               \
  X(c_v_s, 0.30, "s", nonneg, "growth of d0 with approach speed: d0 = d1 - c_v v_rel")          \
  X(k1_mps, 0.05, "m/s", nonneg, "distance repulsion gain")                                     \
  X(k2, 1.0, "1", nonneg, "relative-velocity damping gain")                                     \
  X(k2_human, 0.0, "1", nonneg, "v_rep2 damps at least this x the person's speed (0: paper)")   \
  X(l1_m, 0.10, "m", nonneg, "full damping below this d_min (l1 < l2)")                         \
  X(l2_m, 0.47, "m", positive, "no damping above this d_min")                                   \
  X(v_rep_max_mps, 1.0, "m/s", positive, "saturation of the repulsion speed (also below d_cr)") \
  X(v_rel_filter_tau_s, 0.1, "s", nonneg, "time constant of the low-pass on v_rel (0: none)")   \
  /* Reshaping (algorithm "Modified repulsion vector"): tau = v_max / (5 a_max) */              \
  X(v_max_mps, 0.5, "m/s", positive, "max EEF curvilinear speed during avoidance")              \
  X(a_max_mps2, 1.0, "m/s^2", positive, "max EEF curvilinear acceleration during avoidance")    \
  /* Attraction (eq. v_e.att, psi_p, psi_i, beta) */                                            \
  X(k_p_per_s, 4.0, "1/s", nonneg, "proportional gain K_p")                                     \
  X(k_i_per_s2, 4.0, "1/s^2", nonneg, "quasi-integral gain K_i")                                \
  X(v_att_max_mps, 0.5, "m/s", positive, "cap on |v_e.att| (not in the paper)")                 \
  X(k_ff, 1.0, "1", nonneg, "feed-forward of the goal's velocity (0: the paper's law)")         \
  X(i_band_m, 0.01, "m", positive, "the integral grows only while |e| < i_band (paper: 1e9)")   \
  X(approach_a_mps2, 2.0, "m/s^2", nonneg, "approach's deceleration (0: K_p e, the paper)")     \
  X(k_near_per_s, 10.0, "1/s", nonneg, "the approach's gain at the goal")                       \
  X(k_o_per_s, 2.0, "1/s", nonneg, "orientation gain when keep_orientation")                    \
  /* Damped least squares */                                                                    \
  X(lambda_m, 0.05, "m", positive, "damping constant lambda of DLS (Buss 2004)")                \
  /* Joint limits */                                                                            \
  X(joint_speed_fraction, 1.0, "1", fraction, "command at most this fraction of qd_max")        \
  X(q_limit_margin_rad, 0.035, "rad", nonneg, "stay this far inside the position limits")       \
  X(q_limit_band_rad, 0.2, "rad", positive, "speed towards a limit fades to 0 over this band")

/// Which robot-obstacle pairs the repulsion takes (AvoidanceParams::repulsion).
enum class RepulsionMode : std::uint8_t {
  closest_pair,  ///< the paper: the single closest pair
  all_pairs,     ///< every pair whose repulsion is not zero, weighted by its strength
};

/// One parameter of the law, by name. `none` is no parameter (a diagnostic
/// about something else).
enum class ParamId : std::uint8_t {
#define SIDESTEP_PARAM_ID(name, def, unit, range, doc) name,
  SIDESTEP_AVOIDANCE_PARAMS(SIDESTEP_PARAM_ID)
#undef SIDESTEP_PARAM_ID
      none,
};
inline constexpr int kParamCount = static_cast<int>(ParamId::none);

struct ParamInfo {
  std::string_view name;  ///< the field name, as in configuration files
  double default_value;
  std::string_view unit;
  ParamRange range;
  std::string_view description;
};

inline constexpr std::array<ParamInfo, kParamCount> kParams{{
#define SIDESTEP_PARAM_INFO(name, def, unit, range, doc) {#name, def, unit, ParamRange::range, doc},
    SIDESTEP_AVOIDANCE_PARAMS(SIDESTEP_PARAM_INFO)
#undef SIDESTEP_PARAM_INFO
}};

/// The parameter named `name`, or ParamId::none.
[[nodiscard]] constexpr ParamId find_param(std::string_view name) noexcept {
  for (int i = 0; i < kParamCount; ++i) {
    if (kParams[i].name == name) return static_cast<ParamId>(i);
  }
  return ParamId::none;
}

/// Every gain of the law. Scalars are generated from SIDESTEP_AVOIDANCE_PARAMS.
template <typename S>
struct AvoidanceParams {
#define SIDESTEP_PARAM_MEMBER(name, def, unit, range, doc) S name = S(def);
  SIDESTEP_AVOIDANCE_PARAMS(SIDESTEP_PARAM_MEMBER)
#undef SIDESTEP_PARAM_MEMBER
  bool keep_orientation = false;  ///< 6-D attraction: also hold the goal orientation
  /// Which obstacle pairs repel (docs/control-law.md, "Repulsion from every
  /// pair"): the paper's single closest pair, or every pair in its band,
  /// blended by a weighted damped least squares.
  RepulsionMode repulsion = RepulsionMode::all_pairs;

  /// Time constant of the reshaping gamma: tau = v_max / (5 a_max).
  [[nodiscard]] S tau_s() const noexcept { return v_max_mps / (S(5) * a_max_mps2); }

  /// The scalar parameter `id` (id must not be ParamId::none).
  [[nodiscard]] S& operator[](ParamId id) noexcept {
    switch (id) {
#define SIDESTEP_PARAM_CASE(name, def, unit, range, doc) \
  case ParamId::name:                                    \
    return name;
      SIDESTEP_AVOIDANCE_PARAMS(SIDESTEP_PARAM_CASE)
#undef SIDESTEP_PARAM_CASE
      case ParamId::none:
        break;
    }
    return d_cr_m;  // unreachable for a valid id
  }
  [[nodiscard]] S operator[](ParamId id) const noexcept { return const_cast<AvoidanceParams&>(*this)[id]; }
};

/// True if v lies in the range (and is finite).
template <typename S>
[[nodiscard]] constexpr bool in_range(ParamRange r, S v) noexcept {
  if (!std::isfinite(v)) return false;
  switch (r) {
    case ParamRange::nonneg:
      return v >= S(0);
    case ParamRange::positive:
      return v > S(0);
    case ParamRange::fraction:
      return v > S(0) && v <= S(1);
  }
  return false;
}

/// A range as the rule of a ConfigCheck (core/config_check.hpp).
[[nodiscard]] constexpr const char* range_rule(ParamRange r) noexcept {
  switch (r) {
    case ParamRange::nonneg:
      return "must be >= 0";
    case ParamRange::positive:
      return "must be > 0";
    case ParamRange::fraction:
      return "must be in (0, 1]";
  }
  return "?";
}

/// The first parameter out of its range, or ParamId::none if all are
/// admissible. Also rejects l1 >= l2 (reported as l1_m).
template <typename S>
[[nodiscard]] ParamId first_invalid_param(const AvoidanceParams<S>& p) noexcept {
  for (int i = 0; i < kParamCount; ++i) {
    const ParamId id = static_cast<ParamId>(i);
    if (!in_range(kParams[i].range, p[id])) return id;
  }
  if (!(p.l2_m > p.l1_m)) return ParamId::l1_m;
  return ParamId::none;
}

}  // namespace sidestep
