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

/// The robot's side of the simulation: the simulated iiwa (in process, or
/// inside the KST or FRI emulator) and the real driver in front of it. The
/// simulation talks to the robot only through link(), the product's seam
/// (hal::RobotLink); the world only makes the robot's time pass.
class RobotWorld {
 public:
  virtual ~RobotWorld() = default;
  /// Brings the emulator and the link up to commanding (lockstep on the
  /// simulation's clock); "" or the reason it failed.
  [[nodiscard]] virtual std::string start() = 0;
  /// Re-enters commanding after a stop or a drop (the operator's decision,
  /// the robot's own start-up in lockstep); "" or the reason it failed. The
  /// robot's time goes on meanwhile: the next advance() continues from it.
  [[nodiscard]] virtual std::string restart() = 0;
  /// The robot leaves command mode by itself (FRI: the controller drops the
  /// session, as on a quality fall; the simulated iiwa: it stops). False
  /// where the emulator cannot (KST).
  [[nodiscard]] virtual bool drop_commanding() = 0;
  /// The seam: the driver the simulation commands.
  [[nodiscard]] virtual hal::RobotLink<7>& link() = 0;
  /// The robot's own time passes to t_ns (t = 0 at start()): it takes the
  /// command, moves, and its next measurement reaches the link.
  virtual void advance(std::int64_t t_ns, double dt_s) = 0;
  /// The robot's true joint positions and speeds over the last advance.
  [[nodiscard]] virtual VecN<double, 7> q_true() const = 0;
  [[nodiscard]] virtual VecN<double, 7> qd_true() const = 0;
  [[nodiscard]] virtual LinkReport report() const = 0;
};

/// The robot for `kind` at `q0`, for a cycle of `dt_s`.
/// `fri_crc32`: FRI 2.7's framing (a CRC-32 after each message) instead of 1.x's bare messages.
[[nodiscard]] std::unique_ptr<RobotWorld> make_robot_world(RobotLinkKind kind, const RobotModel<double, 7>& model,
                                                           const VecN<double, 7>& q0, double dt_s,
                                                           bool fri_crc32 = false);

}  // namespace sidestep::sim
