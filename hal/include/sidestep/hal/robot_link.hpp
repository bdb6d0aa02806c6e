// sidestep hal: the robot seam. One interface between a board's control
// loop and whatever moves the joints (libfranka's robot-control interface
// is the model), with a lifecycle:
//
//   start() -> wait_cycle() -> read_state() -> send() -> wait_cycle() ... -> stop()
//
// - Who clocks the cycle is the link's to say (cycle_clock()): the robot
//   (FRI: wait_cycle() returns when the controller's monitoring datagram
//   arrives, and the answer is due within its send period) or the host
//   (KST, the simulated iiwa: wait_cycle() sleeps to the link's next period
//   on its clock, handling the replies meanwhile). period_ns() is the
//   robot's own command period, the one to integrate speeds over.
// - Re-entering command mode never resumes a stale target. Every entry into
//   commanding (the first, and after a drop, a stop or a quality fall)
//   starts a new command epoch (RobotState::command_epoch); a command
//   computed from a state of another epoch is refused (`stale_target`,
//   counted) and the link holds the measured position, so the next motion
//   starts from where the robot is (JointTargetIntegrator, joint_target.hpp,
//   re-seeds on a new epoch).
// - A stop is a value: link_stop() (the seam's LinkStop) and last_error()
//   (the driver's own words, a static string).
// Implementations: the simulated iiwa (boards/sim/sim_robot.hpp), the KUKA
// DirectServo session (drivers/kuka_kst) and the FRI client
// (drivers/kuka_fri); one conformance suite tests all of them
// (tests/test_robot_link_conformance.cpp).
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
  not_ready,     ///< the link is not in a state for this call
  stale,         ///< no new measurement since the last read
  rejected,      ///< the command was refused before it left (non-finite, out of limits)
  io_error,      ///< the transport failed
  stale_target,  ///< the command's epoch is not the link's: computed before the last entry into commanding
};

[[nodiscard]] const char* to_string(RobotLinkStatus s) noexcept;

/// Who clocks the control cycle.
enum class CycleClock : std::uint8_t {
  host,   ///< the board's loop, at the link's period (KST, the simulation)
  robot,  ///< the robot controller's datagrams (FRI)
};

/// What one wait_cycle() found.
enum class CycleStatus : std::uint8_t {
  cycle,    ///< a new cycle: read the state, send the command
  timeout,  ///< nothing clocked the cycle within the timeout (robot-clocked: the controller is silent)
  stopped,  ///< the link is not running (never started, stopped, or a stop latched): see link_stop()
};

/// Why a link stopped commanding, in the seam's terms (each driver's own
/// reason is last_error()).
enum class LinkStop : std::uint8_t {
  none,             ///< running, or never started
  requested,        ///< stop() by the board
  connect_failed,   ///< the link could not be set up
  link_lost,        ///< the robot went silent
  session_dropped,  ///< the robot left command mode (its own stop, a quality fall)
  robot_refused,    ///< the robot answered with a refusal (nak, a bad reply)
  measured_fault,   ///< the measured state jumped or was not finite
  command_fault,    ///< the board sent NaN or infinity
  bad_config,       ///< the link's configuration is invalid: it never commands
};

[[nodiscard]] const char* to_string(LinkStop s) noexcept;
[[nodiscard]] const char* to_string(CycleClock c) noexcept;
[[nodiscard]] const char* to_string(CycleStatus c) noexcept;

/// The measured state of an N-joint robot.
template <int N>
struct RobotState {
  std::int64_t t_ns = 0;              ///< when it was measured (board clock)
  std::uint64_t sequence = 0;         ///< increases with every new measurement
  std::array<double, N> q_rad{};      ///< measured joint positions
  std::array<double, N> qd_radps{};   ///< measured (or estimated) joint speeds
  std::array<double, N> q_cmd_rad{};  ///< the last command the robot took (its echo)
  /// Entries into commanding so far (0: never commanded). A command must
  /// carry the epoch of the state it was computed from.
  std::uint64_t command_epoch = 0;
};

/// A joint command: a position target for the next cycle and the speed
/// the board intends (a feed-forward for links that take one).
template <int N>
struct JointCommand {
  std::int64_t t_ns = 0;
  std::array<double, N> q_rad{};
  std::array<double, N> qd_radps{};
  std::uint64_t epoch = 0;  ///< RobotState::command_epoch of the state it was computed from
};

/// Counters every link keeps (no log lines in the loop).
struct RobotLinkStats {
  std::uint64_t commands_sent = 0;
  std::uint64_t commands_rejected = 0;  ///< refused before they left
  std::uint64_t states_read = 0;
  std::uint64_t stale_reads = 0;
  std::uint64_t faults = 0;
  std::uint64_t stale_targets = 0;  ///< refused: computed in an earlier command epoch
  std::uint64_t epochs = 0;         ///< entries into commanding
};

template <int N>
class RobotLink {
 public:
  virtual ~RobotLink() = default;
  /// Begins bringing the link up (connect, start-up, waiting for the
  /// robot's command mode); wait_cycle() drives it on. False if it cannot
  /// begin (bad configuration, already running): see last_error().
  [[nodiscard]] virtual bool start() noexcept = 0;
  /// Waits for the next cycle, at most `timeout_ns` on the link's clock
  /// (robot-clocked: the controller's datagram; host-clocked: the link's
  /// next period). On a clock that cannot wait it returns at once.
  [[nodiscard]] virtual CycleStatus wait_cycle(std::int64_t timeout_ns) noexcept = 0;
  /// Ends commanding: no further target leaves; the link tells the robot
  /// where its protocol allows. link_stop() becomes `requested` unless a
  /// stop had latched before.
  virtual void stop() noexcept = 0;
  /// Why the link stopped commanding, in the seam's terms (`none` while it runs).
  [[nodiscard]] virtual LinkStop link_stop() const noexcept = 0;
  /// The driver's own reason for the last stop or failure ("none" if none).
  [[nodiscard]] virtual const char* last_error() const noexcept = 0;
  [[nodiscard]] virtual CycleClock cycle_clock() const noexcept = 0;
  /// The robot's command period (ns): the time one command covers. 0 while
  /// unknown (FRI: before the first monitoring message).
  [[nodiscard]] virtual std::int64_t period_ns() const noexcept = 0;
  /// The newest measured state into `out`; `stale` if nothing new arrived
  /// since the last read (out still holds the newest known).
  [[nodiscard]] virtual RobotLinkStatus read_state(RobotState<N>& out) noexcept = 0;
  /// Sends one command. Implementations refuse (and count) non-finite
  /// values and targets outside the robot's limits, and a command of
  /// another epoch (`stale_target`: the robot holds); they never send them.
  [[nodiscard]] virtual RobotLinkStatus send(const JointCommand<N>& cmd) noexcept = 0;
  [[nodiscard]] virtual RobotLinkState state() const noexcept = 0;
  [[nodiscard]] virtual const RobotLinkStats& stats() const noexcept = 0;
};

}  // namespace sidestep::hal
