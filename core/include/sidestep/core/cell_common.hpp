// sidestep core: what the parts of the cell (core/cell.hpp) share: the
// fields a cell configuration can fail on, and the reasons it stops.
#pragma once

#include <cstdint>

#include "sidestep/core/config_check.hpp"

namespace sidestep {

/// The cell configuration's fields, for ConfigCheck (each part's
/// validate() names its own).
enum class CellField : unsigned char {
  none,
  working_guard,            ///< WorkingGuardConfig::margin_m
  working_guard_growth,     ///< WorkingGuardConfig::growth_s
  guard_hysteresis,         ///< WorkingGuardConfig::hysteresis_m
  stop_ramp,                ///< StopRampConfig::ramp_s
  person_speed,             ///< PersonPolicyConfig::speed_mps
  person_timeout,           ///< PersonPolicyConfig::timeout_ns
  sensor_timeout,           ///< PersonPolicyConfig::sensor_timeout_ns
  estimate_error,           ///< EstimateBounds::error_m
  estimate_latency,         ///< EstimateBounds::latency_ns
  supervisor,               ///< a term of SupervisorConfig
  path,                     ///< the path is empty
  goal,                     ///< GoalDriveConfig::accel_mps2
  goal_entry,               ///< GoalDriveConfig::working_entry_m
  safety_io_age,            ///< SafetyIoConfig::max_age_ns
  safety_io_reduced_speed,  ///< SafetyIoConfig::reduced_speed_ratio
  fixture,                  ///< CellConfig::fixtures (element: which fixture; -1 the set's approach_s)
};

template <typename S>
using CellCheck = ConfigCheck<CellField, S>;

enum class StopReason : unsigned char {
  none,
  person_lost,         ///< a person was seen and is unknown for longer than person_timeout
  no_sensor_data,      ///< the sensor delivered nothing fresh for longer than sensor_timeout
  step_error,          ///< the law refused its input (the command is zero: hold)
  protective_stop,     ///< the supervisor: d_min below the protective separation distance S_p(0)
  too_many_obstacles,  ///< more bodies or capsules, fresh and remembered, than the cell holds
  // The cell program's (CellInput::stop_request, RestartLatch):
  awaiting_inputs,  ///< latched start: no fresh person data and robot state yet
  requested,        ///< the outside asked: a signal, the end of a timed run, the operator
  robot_link,       ///< the robot link was lost or refused the command
  // The safety controller's (core/safety_io.hpp):
  emergency_stop,  ///< its emergency-stop input is 0
  safety_stop,     ///< its protective-stop input is 0
  safety_link,     ///< its process data are missing, stale, or its gateway is lost or not Operational
  // The person estimate's (CellInput::sensor_stale_ns):
  sensor_lost,  ///< a sensor of the estimate stale longer than person_timeout (its segment a reach sphere meanwhile)
};

/// How many StopReasons there are (for per-reason counters).
inline constexpr int kStopReasonCount = 13;

[[nodiscard]] constexpr const char* to_string(StopReason r) noexcept {
  switch (r) {
    case StopReason::none:
      return "none";
    case StopReason::person_lost:
      return "person_lost";
    case StopReason::no_sensor_data:
      return "no_sensor_data";
    case StopReason::step_error:
      return "step_error";
    case StopReason::protective_stop:
      return "protective_stop";
    case StopReason::too_many_obstacles:
      return "too_many_obstacles";
    case StopReason::awaiting_inputs:
      return "awaiting_inputs";
    case StopReason::requested:
      return "requested";
    case StopReason::robot_link:
      return "robot_link";
    case StopReason::emergency_stop:
      return "emergency_stop";
    case StopReason::safety_stop:
      return "safety_stop";
    case StopReason::safety_link:
      return "safety_link";
    case StopReason::sensor_lost:
      return "sensor_lost";
  }
  return "?";
}
static_assert(static_cast<int>(StopReason::sensor_lost) + 1 == kStopReasonCount);

/// The human estimate's bounds, for d_cr_effective (StepInput) and the
/// supervisor's Z_d and T_r: its position error bound (0: ground truth; the
/// laser tracker and the IMU chain document theirs in docs/control-law.md)
/// and its age when the command is computed (sensor to command). The law
/// adds one control period itself.
template <typename S>
struct EstimateBounds {
  S error_m = S(0);
  std::int64_t latency_ns = 0;
};

template <typename S>
[[nodiscard]] CellCheck<S> validate(const EstimateBounds<S>& c) noexcept {
  if (!config_detail::finite_nonneg(c.error_m) || c.error_m > S(1)) {
    return {CellField::estimate_error, c.error_m, "must be in [0, 1] m"};
  }
  if (c.latency_ns < 0 || c.latency_ns > 1'000'000'000) {
    return {CellField::estimate_latency, S(c.latency_ns), "must be in [0, 1] s"};
  }
  return {};
}

}  // namespace sidestep
