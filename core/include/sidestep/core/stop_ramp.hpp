// sidestep core: the stop ramp. Every stop of the cell (the person policy,
// the supervisor's latched stop, a refused step) is one speed override that
// falls linearly to 0 over ramp_s and rises back to 1 over ramp_s when the
// stop lifts: the robot is never stepped to rest or back to speed.
#pragma once

#include <algorithm>

#include "sidestep/core/cell_common.hpp"

namespace sidestep {

template <typename S>
struct StopRampConfig {
  S ramp_s = S(0.2);  ///< from full speed to rest, and back (s)
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const StopRampConfig<S>& c) noexcept {
  if (!config_detail::finite_pos(c.ramp_s)) return {CellField::stop_ramp, c.ramp_s, "must be > 0"};
  return {};
}

template <typename S>
class StopRamp {
 public:
  StopRamp() = default;
  explicit StopRamp(const StopRampConfig<S>& cfg) noexcept : cfg_(cfg) {}

  /// One cycle of dt_s: down to 0 while `stopping`, else towards `limit`
  /// (a reduced speed, in (0, 1]; down or up at the ramp's rate). Returns
  /// the override.
  S update(bool stopping, S dt_s, S limit = S(1)) noexcept {
    const S step = dt_s / cfg_.ramp_s;
    const S target = stopping ? S(0) : limit;
    override_ = override_ > target ? std::max(target, override_ - step) : std::min(target, override_ + step);
    return override_;
  }
  /// A scale that may fall at once but rises no faster than the ramp.
  [[nodiscard]] S limit_rise(S previous, S wanted, S dt_s) const noexcept {
    return std::min(wanted, previous + dt_s / cfg_.ramp_s);
  }
  [[nodiscard]] S override_ratio() const noexcept { return override_; }
  /// At rest: the override is 0 (a cell that starts latched).
  void hold() noexcept { override_ = S(0); }

 private:
  StopRampConfig<S> cfg_{};
  S override_ = S(1);
};

}  // namespace sidestep
