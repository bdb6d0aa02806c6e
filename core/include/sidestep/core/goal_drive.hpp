// sidestep core: how the cell drives the goal point along the path
// (docs/control-law.md, "The goal point"). Each cycle it decides whether
// the goal waits and how fast it may move (a GoalDrive for advance_goal,
// core/path.hpp):
//   - with avoidance it waits while the person is in the safety zone on a
//     CA segment (the paper's automotive algorithm, hold_in_safety_zone),
//     on a guarded working segment, on a working segment while a person is
//     within the guard's distance of the path ahead (the cell's
//     path_ahead check), after a refused step, and on a working segment
//     until the TCP is on it (within working_entry_m);
//   - the stop baseline's goal waits while the override is below 1;
//   - it moves no faster than the override and the supervisor let the
//     robot. It does run ahead of a robot held back by a person on a CA
//     segment: that is what leads the robot around them.
#pragma once

#include "sidestep/core/cell_common.hpp"
#include "sidestep/core/path.hpp"

namespace sidestep {

template <typename S>
struct GoalDriveConfig {
  /// The automotive algorithm: on a CA segment the goal waits while the
  /// person is in the safety zone. Off: the goal keeps moving.
  bool hold_in_safety_zone = false;
  /// The goal's speed changes by at most this (m/s^2) and it brakes to stop
  /// at the path's end. 0: at once, the paper's goal.
  S accel_mps2 = S(1.0);
  /// It enters and moves along a CA-off segment only with the TCP within
  /// this of it (m), waiting at the boundary or where it is. 0: no wait.
  S working_entry_m = S(0.002);
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const GoalDriveConfig<S>& c) noexcept {
  using namespace config_detail;
  if (!finite_nonneg(c.accel_mps2)) return {CellField::goal, c.accel_mps2, "must be >= 0 (0: the paper's goal point)"};
  if (!finite_nonneg(c.working_entry_m)) return {CellField::goal_entry, c.working_entry_m, "must be >= 0 (0: no wait)"};
  return {};
}

/// The cycle as the goal drive sees it.
template <typename S>
struct GoalSituation {
  bool avoid = true;            ///< the avoid strategy (false: the stop baseline)
  bool ca = true;               ///< avoidance is on this cycle (a CA segment, or a guarded working one)
  bool ca_segment = true;       ///< the goal's segment has avoidance enabled
  bool in_safety_zone = false;  ///< the law's verdict this cycle
  /// A person is within the working guard's distance of the path ahead of
  /// the goal (the cell judges it only on a working segment).
  bool path_ahead_blocked = false;
  bool step_ok = true;        ///< the law accepted its input
  S lag_m = S(0);             ///< |TCP - goal|
  S override_ratio = S(1);    ///< the stop ramp's override
  S supervisor_scale = S(1);  ///< the supervisor's scale
};

/// The goal's drive for this cycle; `held` says whether it waits.
template <typename S>
[[nodiscard]] GoalDrive<S> drive_goal(const GoalDriveConfig<S>& cfg, const GoalSituation<S>& x, bool& held) noexcept {
  const bool off_target = cfg.working_entry_m > S(0) && x.lag_m > cfg.working_entry_m;
  const bool waits_for_tcp = off_target && !x.ca_segment;
  if (x.avoid) {
    held = (cfg.hold_in_safety_zone && x.ca && x.in_safety_zone) ||  // automotive algorithm
           (x.ca && !x.ca_segment) ||                                // guarded working segment
           (x.path_ahead_blocked && !x.ca_segment) ||                // somebody where the tool goes next
           waits_for_tcp || !x.step_ok;
  } else {
    held = x.override_ratio < S(1) || waits_for_tcp;
  }
  GoalDrive<S> drive;
  drive.rate = (x.avoid && held) || waits_for_tcp ? S(0) : S(1);
  drive.scale = x.override_ratio * x.supervisor_scale;
  drive.accel_mps2 = cfg.accel_mps2;
  drive.stop_before_working = off_target;
  return drive;
}

}  // namespace sidestep
