// The FRI client: the robot seam (hal::RobotLink<7>) over FRI's UDP
// exchange. FRI is clocked by the robot: poll() waits for a monitoring
// datagram, and every receiveMultiplier-th one is answered with a command
// whose reflectedSequenceCounter echoes its sequenceCounter. In
// COMMANDING_ACTIVE the answer waits for the board: it reads the state,
// computes, and send() answers with the new target (limited), so the
// receive-to-send time is the board's cycle; answer_now() answers with the
// last target instead, and an answer still pending when the next message
// arrives goes out then, late and counted. In COMMANDING_WAIT the answer
// carries the robot's own interpolator position (what KUKA's client does)
// and in the monitoring states the header alone; both leave at once.
//
// Safety reactions, latched until reset(): the link lost (no monitoring
// message for lost_after_ns), the session falling below COMMANDING_ACTIVE
// after it was active, a measured position that jumps, and a non-finite
// command all stop the client answering: the controller's own FRI watchdog
// then stops the robot. The reason is a value (stop_reason()). Nothing
// allocates after construction.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/joint_limits.hpp"
#include "sidestep/drivers/kuka_fri/codec.hpp"
#include "sidestep/hal/datagram.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::drivers::kuka_fri {

struct ClientConfig {
  Framing framing = Framing::bare;           ///< crc32 for FRI 2.7
  JointLimits<kJoints> limits{};             ///< required: the robot's limits (a board fills them)
  std::int64_t lost_after_ns = 100'000'000;  ///< no monitoring message this long (once one came): link lost
  /// A measured joint moving more than jump_factor x qd_max x elapsed +
  /// jump_slack_rad between two messages is a jump (a fault).
  double jump_factor = 1.5;
  double jump_slack_rad = 0.002;
};

enum class StopReason : std::uint8_t {
  none,
  link_lost,           ///< no monitoring message for lost_after_ns
  session_dropped,     ///< the session left COMMANDING_ACTIVE
  measured_jump,       ///< the measured position jumped
  not_finite_command,  ///< send() was given NaN or infinity
  bad_config,          ///< the limits are not valid: nothing is ever commanded
  requested,           ///< stop() by the board
};

[[nodiscard]] const char* to_string(StopReason r) noexcept;

enum class Event : std::uint8_t {
  none,        ///< nothing arrived before the timeout
  monitoring,  ///< a new monitoring message (answered if it was its turn)
  dropped,     ///< a datagram was refused (decode error, old or duplicate sequence)
  stopped,     ///< a safety reaction latched now: see stop_reason()
};

struct ClientStats {
  std::uint64_t monitoring = 0;  ///< decoded and taken
  std::uint64_t answered = 0;    ///< command messages sent
  std::uint64_t commanded = 0;   ///< of those, with joint positions
  std::uint64_t decode_errors = 0;
  std::uint64_t bad_crc = 0;        ///< of the decode errors (2.7)
  std::uint64_t out_of_order = 0;   ///< a sequence counter not newer than the last: dropped
  std::uint64_t sequence_gaps = 0;  ///< monitoring messages missed (by their counters)
  std::uint64_t send_errors = 0;
  std::uint64_t late_answers = 0;  ///< answers the board left pending until the next message
  std::uint64_t position_clamped = 0, step_clamped = 0;
  std::int64_t last_turnaround_ns = 0;  ///< receive to send of the last answer
  std::int64_t max_turnaround_ns = 0;
};

class Client final : public hal::RobotLink<kJoints> {
 public:
  Client(const ClientConfig& cfg, hal::Datagram& link, const hal::Clock& clock) noexcept;

  /// Waits up to `timeout_ns` for one datagram and handles it (answering
  /// at once when it is its turn).
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;

  /// The seam's lifecycle. start(): the client may command (a latched stop
  /// is cleared, as reset()); the robot clocks every cycle, so
  /// wait_cycle() waits for the next monitoring message (on a clock that
  /// cannot wait it takes what is there). stop(): latches `requested`, no
  /// answer leaves, and the controller's own FRI watchdog ends the session.
  [[nodiscard]] bool start() noexcept override;
  [[nodiscard]] hal::CycleStatus wait_cycle(std::int64_t timeout_ns) noexcept override;
  void stop() noexcept override;
  [[nodiscard]] hal::LinkStop link_stop() const noexcept override;
  [[nodiscard]] const char* last_error() const noexcept override { return to_string(stop_); }
  [[nodiscard]] hal::CycleClock cycle_clock() const noexcept override { return hal::CycleClock::robot; }
  /// send period x receive multiplier of the last monitoring message.
  [[nodiscard]] std::int64_t period_ns() const noexcept override;
  /// The current command epoch (entries into COMMANDING_ACTIVE since start).
  [[nodiscard]] std::uint64_t command_epoch() const noexcept { return epoch_; }

  hal::RobotLinkStatus read_state(hal::RobotState<kJoints>& out) noexcept override;
  /// Sets the target, and answers the pending message with it. A non-finite value latches
  /// `not_finite_command`. Before start() or COMMANDING_ACTIVE: `not_ready`,
  /// and not kept (the first commanded answer starts from the robot's own
  /// position). A command of an earlier epoch: `stale_target`, and the
  /// pending message is answered with the robot's own position (it holds).
  hal::RobotLinkStatus send(const hal::JointCommand<kJoints>& cmd) noexcept override;
  hal::RobotLinkState state() const noexcept override;
  const hal::RobotLinkStats& stats() const noexcept override { return link_stats_; }

  [[nodiscard]] StopReason stop_reason() const noexcept { return stop_; }
  /// Whether a COMMANDING_ACTIVE message waits for its answer.
  [[nodiscard]] bool answer_pending() const noexcept { return answer_pending_; }
  /// Answers the pending message with the last target (a board with nothing new).
  void answer_now() noexcept;
  /// Clears a latched stop; the client answers again (the robot's FRI
  /// session must be restarted on the controller to move again).
  void reset() noexcept;

  [[nodiscard]] const Monitoring& last_monitoring() const noexcept { return last_; }
  [[nodiscard]] bool has_monitoring() const noexcept { return have_last_; }
  [[nodiscard]] SessionState session_state() const noexcept { return last_.session_state; }
  [[nodiscard]] Quality quality() const noexcept { return last_.quality; }
  [[nodiscard]] const ClientStats& client_stats() const noexcept { return stats_; }
  [[nodiscard]] CodecError last_decode_error() const noexcept { return last_error_; }
  /// The last joint positions sent (rad).
  [[nodiscard]] const std::array<double, kJoints>& last_commanded() const noexcept { return commanded_; }

 private:
  [[nodiscard]] Event latch(StopReason r) noexcept;
  [[nodiscard]] Event handle(std::span<const std::uint8_t> datagram, std::int64_t t_ns) noexcept;
  void answer(std::int64_t t_recv_ns) noexcept;

  ClientConfig cfg_;
  hal::Datagram& link_;
  const hal::Clock& clock_;
  StopReason stop_ = StopReason::none;
  Monitoring last_{}, work_{};
  bool have_last_ = false, was_active_ = false;
  bool running_ = false;     ///< start() called, stop() not since
  std::uint64_t epoch_ = 0;  ///< entries into COMMANDING_ACTIVE
  std::int64_t last_rx_ns_ = 0;
  std::uint32_t answer_count_ = 0;  ///< messages since the last answer
  std::uint32_t own_sequence_ = 0;  ///< the client's command counter (first command: 0)
  bool have_target_ = false, have_commanded_ = false;
  bool answer_pending_ = false;
  std::int64_t pending_rx_ns_ = 0;
  std::array<double, kJoints> target_{}, commanded_{};
  std::uint64_t state_sequence_ = 0, read_sequence_ = 0;
  std::array<double, kJoints> qd_est_{};
  CodecError last_error_ = CodecError::ok;
  ClientStats stats_{};
  hal::RobotLinkStats link_stats_{};
  std::array<std::uint8_t, kMaxDatagram> rx_{}, tx_{};
};

}  // namespace sidestep::drivers::kuka_fri
