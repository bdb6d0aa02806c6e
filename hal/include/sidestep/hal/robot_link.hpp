// sidestep hal: the robot seam. One small interface between a board's
// control loop and whatever moves the joints (libfranka's robot-control
// interface is the model): read the measured state, send a command, report
// the link's state. Implementations: the simulated iiwa of boards/sim; the
// KUKA DirectServo (KST) and FRI clients of drivers/ come next.
//
// Units: rad, rad/s; times are integer nanoseconds of the board's clock.
// Plain arrays, so that drivers implement it without including the core.
#pragma once

#include <array>
#include <cstdint>

namespace sidestep::hal {

enum class RobotLinkState : std::uint8_t {
  disconnected,  ///< no link to the robot
  connecting,    ///< link being set up (login, mode switch)
  ready,         ///< state is read; commands are not (yet) accepted
  commanding,    ///< state is read and commands are accepted
  faulted,       ///< the robot or the link refused; see last_error()
};

enum class RobotLinkStatus : std::uint8_t {
  ok,
  not_ready,  ///< the link is not in a state for this call
  stale,      ///< no new measurement since the last read
  rejected,   ///< the command was refused before it left (non-finite, out of limits)
  io_error,   ///< the transport failed
};

/// The measured state of an N-joint robot.
template <int N>
struct RobotState {
  std::int64_t t_ns = 0;              ///< when it was measured (board clock)
  std::uint64_t sequence = 0;         ///< increases with every new measurement
  std::array<double, N> q_rad{};      ///< measured joint positions
  std::array<double, N> qd_radps{};   ///< measured (or estimated) joint speeds
  std::array<double, N> q_cmd_rad{};  ///< the last command the robot took (its echo)
};

/// A joint command: a position target for the next cycle and the speed
/// the board intends (a feed-forward for links that take one).
template <int N>
struct JointCommand {
  std::int64_t t_ns = 0;
  std::array<double, N> q_rad{};
  std::array<double, N> qd_radps{};
};

/// Counters every link keeps (no log lines in the loop).
struct RobotLinkStats {
  std::uint64_t commands_sent = 0;
  std::uint64_t commands_rejected = 0;  ///< refused before they left
  std::uint64_t states_read = 0;
  std::uint64_t stale_reads = 0;
  std::uint64_t faults = 0;
};

template <int N>
class RobotLink {
 public:
  virtual ~RobotLink() = default;
  /// The newest measured state into `out`; `stale` if nothing new arrived
  /// since the last read (out still holds the newest known).
  [[nodiscard]] virtual RobotLinkStatus read_state(RobotState<N>& out) noexcept = 0;
  /// Sends one command. Implementations refuse (and count) non-finite
  /// values and targets outside the robot's limits; they never send them.
  [[nodiscard]] virtual RobotLinkStatus send(const JointCommand<N>& cmd) noexcept = 0;
  [[nodiscard]] virtual RobotLinkState state() const noexcept = 0;
  [[nodiscard]] virtual const RobotLinkStats& stats() const noexcept = 0;
};

}  // namespace sidestep::hal
