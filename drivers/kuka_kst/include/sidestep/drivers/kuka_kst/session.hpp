// The KST DirectServo client: the robot seam (hal::RobotLink<7>) over the
// KUKA Sunrise Toolbox server's text protocol, TCP 30001, for 25-100 Hz
// joint-position streaming. An explicit state machine driven by poll(),
// like sick_tim's session, over any hal::ByteStream that can reopen itself
// (a TcpClient with its target set), every deadline on the clock it is
// given.
//
//   disconnected --start()--> configuring: connect; [TFtrans_...] -> done;
//   startDirectServoJoints -> done; wait start_wait_ns (the server's done
//   comes before it resets its target: a target sent at once is lost);
//   getJointsPositions -> 7 values --> servoing: send() writes one target
//   per cycle (jpJP_ by default: the reply is the measured position).
//
// Safety reactions, latched: replies missing for more than
// max_missing_replies cycles (link lost or stalled), the connection closed,
// `nak`, a reply that does not parse, a measured position that jumps or is
// not finite, and a non-finite command all stop streaming at once: no
// further target leaves (the server holds the last one), the client sends
// stopDirectServoJoints, state stopping -> stopped (or failed when the
// server cannot be told). It never reconnects by itself: start() again is
// the operator's decision. Nothing allocates after construction (the
// connect resolves the host: use a numeric address in a cell).
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/joint_limits.hpp"
#include "sidestep/drivers/kuka_kst/wire.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/periodic_loop.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::drivers::kuka_kst {

struct SessionConfig {
  JointLimits<kJoints> limits{};  ///< required: the robot's limits (a board fills them)
  TargetCommand command = TargetCommand::jpJP;
  bool set_tool = false;         ///< send TFtrans_ before starting the servo
  std::array<double, 7> tool{};  ///< x, y, z (mm), a, b, c (rad) [, a 7th value for servers that want one]
  int tool_values = 6;           ///< how many of `tool` to send (KST versions differ)
  std::int64_t connect_timeout_ns = 3'000'000'000;
  std::int64_t reply_timeout_ns = 3'000'000'000;  ///< for each start-up and stop reply
  std::int64_t start_wait_ns = 500'000'000;       ///< after startDirectServoJoints' done
  std::int64_t period_ns = 40'000'000;            ///< the nominal cycle (25 Hz); steps are limited for the actual one
  int max_missing_replies = 3;                    ///< replies outstanding at a send beyond this: link lost
  double jump_factor = 1.5;  ///< measured motion beyond jump_factor x qd_max x elapsed + slack: a jump
  double jump_slack_rad = 0.005;
};

enum class State : std::uint8_t {
  disconnected,  ///< not started (or closed after stop)
  configuring,   ///< connected, start-up commands in flight
  servoing,      ///< targets stream
  stopping,      ///< stopDirectServoJoints sent, waiting for its done
  stopped,       ///< the server acknowledged the stop (or end was sent)
  failed,        ///< the server could not be told to stop (connection gone, no answer)
};

[[nodiscard]] const char* to_string(State s) noexcept;

enum class StopReason : std::uint8_t {
  none,
  requested,  ///< stop() by the caller
  connect_failed,
  startup_failed,     ///< a start-up reply was missing, `nak` or wrong
  link_lost,          ///< replies missing for more than max_missing_replies cycles
  connection_closed,  ///< the server closed the connection
  nak,                ///< the server answered `nak` while servoing
  bad_reply,          ///< a reply that does not parse, or the wrong kind
  measured_jump,      ///< the measured position jumped
  measured_not_finite,
  not_finite_command,  ///< send() got NaN or infinity: the last target is held
  bad_config,          ///< the limits are not valid: never starts
};

[[nodiscard]] const char* to_string(StopReason r) noexcept;

enum class Event : std::uint8_t {
  none,
  configured,  ///< servoing begins: targets may be sent
  measured,    ///< a new measured position arrived
  reply,       ///< a done (or a stop's done) arrived
  stopped,     ///< a stop latched, or the stop sequence ended: see stop_reason(), session_state()
};

struct SessionStats {
  std::uint64_t lines_sent = 0, targets_sent = 0;
  std::uint64_t replies = 0, done = 0, nak = 0, measurements = 0;
  std::uint64_t bad_replies = 0;
  std::uint64_t missing_at_send = 0;  ///< sends that found a reply still outstanding
  std::uint64_t late_replies = 0;     ///< replies taken after their cycle had passed
  std::uint64_t position_clamped = 0, step_clamped = 0;
  std::int64_t last_round_trip_ns = 0, max_round_trip_ns = 0;  ///< target sent to its reply
};

class Session final : public hal::RobotLink<kJoints> {
 public:
  Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept;

  /// Connects and begins the start-up sequence (from disconnected, stopped
  /// or failed). False if the configuration is invalid or it is running.
  [[nodiscard]] bool start() noexcept override;
  /// Waits up to `timeout_ns` for reply bytes and handles them; drives the
  /// start-up and stop sequences. Returns at the first event.
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;
  /// Ends a servo session cleanly: stopDirectServoJoints, then (on its done
  /// or the reply timeout) `end` and close.
  void stop() noexcept override;
  /// The host clocks KST: the hal's PeriodicLoop on the session's clock
  /// (absolute deadlines start + k x period_ns; an overrun skips the whole
  /// periods it passed, never a burst), its waits spent handling the
  /// replies and the start-up and stop sequences. A timeout shorter than
  /// the time to the next deadline handles replies that long and returns
  /// `timeout`. `stopped` once the session is not running. On a clock that
  /// cannot wait it handles what has arrived and returns at once.
  [[nodiscard]] hal::CycleStatus wait_cycle(std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] hal::LinkStop link_stop() const noexcept override;
  [[nodiscard]] const char* last_error() const noexcept override { return to_string(stop_); }
  [[nodiscard]] hal::CycleClock cycle_clock() const noexcept override { return hal::CycleClock::host; }
  [[nodiscard]] std::int64_t period_ns() const noexcept override { return cfg_.period_ns; }
  /// The cycle loop's counters (cycles, overruns, skipped periods).
  [[nodiscard]] const hal::LoopStats& loop_stats() const noexcept { return loop_.stats(); }
  /// The current command epoch (entries into servoing since construction).
  [[nodiscard]] std::uint64_t command_epoch() const noexcept { return epoch_; }

  hal::RobotLinkStatus read_state(hal::RobotState<kJoints>& out) noexcept override;
  /// Writes one target line (limited, checked). Non-finite: refused, the
  /// stop latched, the last target held. A command of an earlier epoch:
  /// `stale_target`, nothing leaves (the server holds the last target: at
  /// an entry into servoing, the measured position).
  hal::RobotLinkStatus send(const hal::JointCommand<kJoints>& cmd) noexcept override;
  hal::RobotLinkState state() const noexcept override;
  const hal::RobotLinkStats& stats() const noexcept override { return link_stats_; }

  [[nodiscard]] State session_state() const noexcept { return state_; }
  [[nodiscard]] StopReason stop_reason() const noexcept { return stop_; }
  [[nodiscard]] const SessionStats& session_stats() const noexcept { return stats_; }
  [[nodiscard]] WireError last_wire_error() const noexcept { return last_wire_; }
  [[nodiscard]] const std::array<double, kJoints>& last_target() const noexcept { return last_target_; }

 private:
  enum class Step : std::uint8_t { tool, start_servo, start_wait, initial_position, done };
  [[nodiscard]] Event fail(StopReason r) noexcept;
  [[nodiscard]] Event handle_line(std::string_view line) noexcept;
  [[nodiscard]] Event next_step() noexcept;
  [[nodiscard]] bool write_line(std::size_t n) noexcept;
  [[nodiscard]] Event take_measurement(const Reply& r, std::int64_t now) noexcept;
  void begin_stop() noexcept;

  SessionConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  State state_ = State::disconnected;
  StopReason stop_ = StopReason::none;
  Step step_ = Step::done;
  bool step_sent_ = false, end_after_stop_ = false;
  std::int64_t deadline_ns_ = 0;
  int outstanding_ = 0;                     ///< target replies not yet taken
  std::array<std::int64_t, 16> sent_at_{};  ///< send times of the outstanding replies (ring)
  int sent_head_ = 0;
  bool have_measured_ = false;
  std::int64_t measured_ns_ = 0, last_send_ns_ = 0;
  std::array<double, kJoints> measured_{}, qd_est_{}, last_target_{};
  std::uint64_t state_sequence_ = 0, read_sequence_ = 0;
  std::uint64_t epoch_ = 0;  ///< entries into servoing
  /// The loop's waits: the session handles its replies until the deadline.
  struct ReplyWait final : hal::DeadlineWait {
    explicit ReplyWait(Session& s) noexcept : session(s) {}
    void wait_until(std::int64_t deadline_ns) noexcept override;
    Session& session;
  };
  [[nodiscard]] bool running() const noexcept {
    return state_ == State::configuring || state_ == State::servoing || state_ == State::stopping;
  }
  ReplyWait reply_wait_{*this};
  hal::PeriodicLoop loop_;  ///< wait_cycle's grid, anchored at the first wait after start()
  WireError last_wire_ = WireError::ok;
  SessionStats stats_{};
  hal::RobotLinkStats link_stats_{};
  std::array<char, kMaxLine> tx_{};
  std::array<char, 2 * kMaxLine> rx_{};
  std::size_t rx_len_ = 0;
};

}  // namespace sidestep::drivers::kuka_kst
