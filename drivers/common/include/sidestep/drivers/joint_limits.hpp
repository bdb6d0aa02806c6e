// What every robot-link driver does to a joint target before it leaves:
// keep it inside the position limits minus a margin, and keep its step from
// the last target sent within the joint speed limits for the actual send
// period. A target with a non-finite value is not limited but refused: the
// caller holds the last target and reports it. Units: rad, rad/s, s.
//
// The limits are data (a board fills them from its robot model, e.g. the
// core's RobotModel<double, 7>::iiwa()); the drivers do not include the core.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace sidestep::drivers {

template <std::size_t N>
struct JointLimits {
  std::array<double, N> q_min_rad{};
  std::array<double, N> q_max_rad{};
  std::array<double, N> qd_max_radps{};
  double margin_rad = 0.0175;  ///< kept from each position limit (1 deg)

  /// Finite, min + 2 margin < max, speeds > 0, margin >= 0.
  [[nodiscard]] bool valid() const noexcept {
    if (!std::isfinite(margin_rad) || margin_rad < 0) return false;
    for (std::size_t i = 0; i < N; ++i) {
      const auto k = i;
      if (!std::isfinite(q_min_rad[k]) || !std::isfinite(q_max_rad[k]) || !std::isfinite(qd_max_radps[k])) return false;
      if (q_min_rad[k] + 2 * margin_rad >= q_max_rad[k] || qd_max_radps[k] <= 0) return false;
    }
    return true;
  }
};

/// What limit_target did.
struct LimitOutcome {
  bool not_finite = false;  ///< refused: `target` untouched, send nothing new
  bool position_clamped = false;
  bool step_clamped = false;
};

/// Limits `target` in place against the limits and against `last` (the
/// last target sent) for a send period of `period_s`.
template <std::size_t N>
[[nodiscard]] LimitOutcome limit_target(const JointLimits<N>& lim, const std::array<double, N>& last, double period_s,
                                        std::array<double, N>& target) noexcept {
  LimitOutcome o;
  for (std::size_t i = 0; i < N; ++i) {
    if (!std::isfinite(target[i])) {
      o.not_finite = true;
      return o;
    }
  }
  for (std::size_t i = 0; i < N; ++i) {
    const auto k = i;
    const double lo = lim.q_min_rad[k] + lim.margin_rad, hi = lim.q_max_rad[k] - lim.margin_rad;
    double q = target[k];
    if (q < lo || q > hi) {
      q = std::clamp(q, lo, hi);
      o.position_clamped = true;
    }
    const double step = lim.qd_max_radps[k] * period_s;
    if (q > last[k] + step || q < last[k] - step) {
      q = std::clamp(q, last[k] - step, last[k] + step);
      o.step_clamped = true;
    }
    target[k] = q;
  }
  return o;
}

}  // namespace sidestep::drivers
