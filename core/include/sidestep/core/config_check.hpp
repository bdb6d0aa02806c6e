// sidestep core: the one shape of a configuration check.
//
// Every configuration in core has a free function
//
//   [[nodiscard]] ConfigCheck<Field, S> validate(const XConfig<S>&) noexcept
//
// that returns the first field out of its range (Field::none: valid), the
// offending value and the rule it broke, as a static text that the board
// loader prints after the board key ("must be > 0"). The part that uses the
// configuration calls validate() when it is made and never checks again;
// the board loader calls the same validate() instead of repeating the
// checks. The shapes that use it: the law's parameters (ConfigCheck<ParamId>)
// and robot model (ConfigCheck<ModelField>, control_law.hpp), every part of
// the cell (ConfigCheck<CellField>, cell_common.hpp), the body estimators
// (BodyConfigCheck, TrackerConfigCheck). ControllerModel::make and
// CellController::make report them in their Diagnostic, the step's status.
#pragma once

#include <cmath>
#include <cstdint>

namespace sidestep {

template <typename Field, typename S>
struct ConfigCheck {
  Field field = Field::none;
  S value = S(0);         ///< the offending value (a time in ns as S)
  const char* rule = "";  ///< what the field must be, for a message
  int element = -1;       ///< which one of a field that is a group (-1: the field itself)
  [[nodiscard]] constexpr bool ok() const noexcept { return field == Field::none; }
};

namespace config_detail {
template <typename S>
[[nodiscard]] constexpr bool finite_nonneg(S v) noexcept {
  return std::isfinite(v) && v >= S(0);
}
template <typename S>
[[nodiscard]] constexpr bool finite_pos(S v) noexcept {
  return std::isfinite(v) && v > S(0);
}
/// A duration in ns within (0, max_ns].
[[nodiscard]] constexpr bool positive_ns_at_most(std::int64_t v, std::int64_t max_ns) noexcept {
  return v > 0 && v <= max_ns;
}
}  // namespace config_detail

}  // namespace sidestep
