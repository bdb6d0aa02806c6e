// sidestep core: the working guard. On a CA-off (working) segment the law
// runs with attraction only; the guard switches avoidance on, and holds the
// goal, while a person is within its distance, which grows with the closing
// speed as the law's d0 does, so that repulsion has time to act. It
// switches off again above the distance plus a hysteresis.
#pragma once

#include "sidestep/core/cell_common.hpp"

namespace sidestep {

template <typename S>
struct WorkingGuardConfig {
  /// Below this d_min (m) avoidance switches on and the goal waits. 0: off.
  S distance_m = S(0.25);
  /// It engages below distance_m + growth_s x closing speed (a hand at
  /// 2 m/s: 0.85 m).
  S growth_s = S(0.3);
  S hysteresis_m = S(0.1);  ///< it switches off above the engaging distance + this
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const WorkingGuardConfig<S>& c) noexcept {
  using namespace config_detail;
  if (!finite_nonneg(c.distance_m)) return {CellField::working_guard, c.distance_m, "must be >= 0"};
  if (!finite_nonneg(c.growth_s)) return {CellField::working_guard_growth, c.growth_s, "must be >= 0"};
  if (!finite_nonneg(c.hysteresis_m)) return {CellField::guard_hysteresis, c.hysteresis_m, "must be >= 0"};
  return {};
}

template <typename S>
class WorkingGuard {
 public:
  WorkingGuard() = default;
  explicit WorkingGuard(const WorkingGuardConfig<S>& cfg) noexcept : cfg_(cfg) {}

  /// One cycle, on the previous cycle's d_min and closing speed (m, m/s).
  /// Returns the engaging distance this cycle (0: the guard is off).
  S update(S last_d_min_m, S last_closing_mps) noexcept {
    if (!(cfg_.distance_m > S(0))) return S(0);
    const S guard = cfg_.distance_m + cfg_.growth_s * last_closing_mps;
    if (!engaged_ && last_d_min_m < guard) engaged_ = true;
    if (engaged_ && last_d_min_m > guard + cfg_.hysteresis_m) engaged_ = false;
    return guard;
  }
  /// A person is within the guard: avoidance on, goal held.
  [[nodiscard]] bool engaged() const noexcept { return engaged_; }

 private:
  WorkingGuardConfig<S> cfg_{};
  bool engaged_ = false;
};

}  // namespace sidestep
