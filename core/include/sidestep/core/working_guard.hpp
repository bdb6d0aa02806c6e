// sidestep core: the working guard (docs/control-law.md, "The working
// segment"). On a CA-off (working) segment the law runs with attraction
// only, and the tool must stay on the path. The guard switches avoidance
// on, and holds the goal, while a person is within its distance of the
// robot: d_cr_effective (the law's critical distance with the estimate's
// error and age) plus a margin plus the distance the person closes in the
// reaction time (growth_s x closing speed), so that repulsion has time to
// act before the person reaches d_cr_effective. It switches off above that
// distance plus a hysteresis. The same distance judges the path ahead of
// the goal (the cell's path_ahead check): the goal does not lead the tool
// to where the guard would engage.
#pragma once

#include <algorithm>
#include <limits>

#include "sidestep/core/cell_common.hpp"

namespace sidestep {

template <typename S>
struct WorkingGuardConfig {
  bool enabled = true;  ///< false: no guard (the working segment ignores people; the supervisor still gates)
  /// Beyond d_cr_effective (m): with nobody closing the guard engages at
  /// d_cr_effective + margin_m. The band a hand starting from rest crosses
  /// before the closing term sees it (docs/control-law.md).
  S margin_m = S(0.02);
  /// The reaction time (s): it engages below d_cr_effective + margin_m +
  /// growth_s x closing speed (a hand at 2 m/s: 0.6 m more).
  S growth_s = S(0.3);
  S hysteresis_m = S(0.1);  ///< it switches off above the engaging distance + this
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const WorkingGuardConfig<S>& c) noexcept {
  using namespace config_detail;
  if (!finite_nonneg(c.margin_m)) return {CellField::working_guard, c.margin_m, "must be >= 0"};
  if (!finite_nonneg(c.growth_s)) return {CellField::working_guard_growth, c.growth_s, "must be >= 0"};
  if (!finite_nonneg(c.hysteresis_m)) return {CellField::guard_hysteresis, c.hysteresis_m, "must be >= 0"};
  return {};
}

template <typename S>
class WorkingGuard {
 public:
  WorkingGuard() = default;
  explicit WorkingGuard(const WorkingGuardConfig<S>& cfg) noexcept : cfg_(cfg) {}

  /// One cycle, on the previous cycle's d_min, closing speed and
  /// d_cr_effective (m, m/s, m), and `approach_gap_m`: over every obstacle,
  /// not only the closest, its distance from the robot less growth_s x its
  /// speed (the cell's approach_gap). Engaged when either falls within its
  /// distance. Returns the engaging distance of the closest pair this
  /// cycle (0: the guard is off).
  S update(S last_d_min_m, S last_closing_mps, S last_d_cr_eff_m,
           S approach_gap_m = std::numeric_limits<S>::infinity()) noexcept {
    if (!cfg_.enabled) return S(0);
    const S base = std::max(last_d_cr_eff_m, S(0)) + cfg_.margin_m;
    const S guard = base + cfg_.growth_s * std::max(last_closing_mps, S(0));
    // NaN compares false: a gap that cannot be taken engages.
    if (!engaged_ && (last_d_min_m < guard || !(approach_gap_m >= base))) engaged_ = true;
    if (engaged_ && last_d_min_m > guard + cfg_.hysteresis_m && approach_gap_m > base + cfg_.hysteresis_m) {
      engaged_ = false;
    }
    return guard;
  }
  [[nodiscard]] S growth_s() const noexcept { return cfg_.growth_s; }
  /// A person is within the guard: avoidance on, goal held.
  [[nodiscard]] bool engaged() const noexcept { return engaged_; }

 private:
  WorkingGuardConfig<S> cfg_{};
  bool engaged_ = false;
};

}  // namespace sidestep
