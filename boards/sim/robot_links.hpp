// boards/sim: the simulated iiwa behind a robot link. `direct` is the
// in-process integrator (sim_robot.hpp). `kst` and `fri` put the simulated
// robot inside the device emulator and run the real drivers against it
// over loopback sockets, in lockstep on the simulation's ManualClock: the
// KST server emulator (its 1 ms servo loop with the server's smoothing)
// behind the DirectServo session, TCP; or the FRI controller emulator (a
// limit-checking integrator) behind the FRI client, UDP. Commands and
// measured positions cross the real bytes both ways.
#pragma once

#include <memory>
#include <string>

#include "sidestep/core/robot_model.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::sim {

enum class RobotLinkKind { direct, kst, fri };

[[nodiscard]] const char* to_string(RobotLinkKind k) noexcept;

/// What the link counted over a run.
struct LinkReport {
  std::uint64_t commands_sent = 0, commands_rejected = 0;
  std::uint64_t replies_late =
      0;  ///< KST: replies after their cycle; FRI: answers counted late or missed by the controller
  double round_trip_max_ms = 0;  ///< KST: target to reply; FRI: receive to send
  std::string stop_reason = "none";
  std::uint64_t robot_refused = 0;  ///< targets the emulated robot refused (FRI: step or limit)
};

class SimRobot {
 public:
  virtual ~SimRobot() = default;
  /// Brings the link up (connect, start-up); "" or the reason it failed.
  [[nodiscard]] virtual std::string start() = 0;
  /// The state as the link delivers it at the start of the cycle at t_ns.
  virtual hal::RobotLinkStatus read_state(std::int64_t t_ns, hal::RobotState<7>& out) = 0;
  virtual hal::RobotLinkStatus send(const hal::JointCommand<7>& cmd) = 0;
  /// The robot's own time passes to t_ns.
  virtual void advance(std::int64_t t_ns, double dt_s) = 0;
  /// The robot's true joint positions and speeds over the last advance.
  [[nodiscard]] virtual VecN<double, 7> q_true() const = 0;
  [[nodiscard]] virtual VecN<double, 7> qd_true() const = 0;
  [[nodiscard]] virtual LinkReport report() const = 0;
  /// True when the link integrates from its last target (a real link:
  /// the measurement lags); false when the measurement is the state.
  [[nodiscard]] virtual bool integrate_from_target() const = 0;
};

/// The robot for `kind` at `q0`, for a cycle of `dt_s`.
[[nodiscard]] std::unique_ptr<SimRobot> make_sim_robot(RobotLinkKind kind, const RobotModel<double, 7>& model,
                                                       const VecN<double, 7>& q0, double dt_s);

}  // namespace sidestep::sim
