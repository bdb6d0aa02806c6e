// sidestep core: the restart rule of a cell that moves a real robot. A
// robot moves only on fresh inputs and someone's word:
//   - it starts latched (`awaiting_inputs`) and holds until every input is
//     fresh (the person sources report something other than no_data, the
//     outside asks for no stop) with no stop called for; starting the cell
//     program is the operator's word for the first start;
//   - every stop latches: the person policy's, the supervisor's, a refused
//     step, and the outside's (CellInput::stop_request: a lost robot link, a
//     signal, the end of a timed run). The stop ramp takes the robot to
//     rest and it holds, even when the cause clears;
//   - acknowledge() (the operator's word) restarts it, only when nothing
//     calls for a stop and the inputs are fresh; the ramp then brings the
//     speed back over its time, from wherever the robot stands (the law
//     works from the measured position, and the robot seam re-enters
//     commanding from it: hal/robot_link.hpp).
// Disabled (CellConfig::latch_stops false: the simulation's figures, the
// paper's experiments), every stop lifts when its cause does, as before.
#pragma once

#include "sidestep/core/cell_common.hpp"

namespace sidestep {

/// What an acknowledgement did.
enum class RestartAck : unsigned char {
  restarted,        ///< the latch cleared: the ramp brings the speed back
  nothing_latched,  ///< there was nothing to acknowledge
  cause_present,    ///< refused: a stop is still called for (latched() says the first one)
  inputs_stale,     ///< refused: the inputs were not fresh in the last cycle
};

[[nodiscard]] constexpr const char* to_string(RestartAck a) noexcept {
  switch (a) {
    case RestartAck::restarted:
      return "restarted";
    case RestartAck::nothing_latched:
      return "nothing_latched";
    case RestartAck::cause_present:
      return "cause_present";
    case RestartAck::inputs_stale:
      return "inputs_stale";
  }
  return "?";
}

class RestartLatch {
 public:
  RestartLatch() = default;
  explicit RestartLatch(bool enabled) noexcept
      : enabled_(enabled), latched_(enabled ? StopReason::awaiting_inputs : StopReason::none) {}

  /// One cycle: `cause` is the stop this cycle calls for by itself (none if
  /// none), `fresh` whether every input was fresh. Returns the stop to ramp
  /// on: the latched one while latched, otherwise `cause`.
  [[nodiscard]] StopReason update(StopReason cause, bool fresh) noexcept {
    cause_ = cause;
    fresh_ = fresh;
    if (!enabled_) return cause;
    if (latched_ == StopReason::awaiting_inputs && cause == StopReason::none && fresh) latched_ = StopReason::none;
    if (latched_ == StopReason::none && cause != StopReason::none) latched_ = cause;
    return latched_ != StopReason::none ? latched_ : cause;
  }

  /// The operator's word, judged on the last cycle's cause and inputs.
  [[nodiscard]] RestartAck acknowledge() noexcept {
    if (!enabled_ || latched_ == StopReason::none) return RestartAck::nothing_latched;
    if (cause_ != StopReason::none) return RestartAck::cause_present;
    if (!fresh_) return RestartAck::inputs_stale;
    latched_ = StopReason::none;
    return RestartAck::restarted;
  }

  /// A stop that happened outside the cell's command (the robot's own
  /// controller stopped it: a dropped link). It latches, enabled or not.
  void force(StopReason why) noexcept {
    if (latched_ == StopReason::none || latched_ == StopReason::awaiting_inputs) latched_ = why;
    enabled_ = true;
  }

  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  /// The stop that latched first (none: running).
  [[nodiscard]] StopReason latched() const noexcept { return latched_; }

 private:
  bool enabled_ = false;
  StopReason latched_ = StopReason::none;
  StopReason cause_ = StopReason::none;
  bool fresh_ = false;
};

}  // namespace sidestep
