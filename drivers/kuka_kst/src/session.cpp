#include "sidestep/drivers/kuka_kst/session.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace sidestep::drivers::kuka_kst {

namespace {
constexpr std::string_view kStartServo = "startDirectServoJoints";
constexpr std::string_view kGetJoints = "getJointsPositions";
constexpr std::string_view kStopServo = "stopDirectServoJoints";
constexpr std::string_view kEnd = "end";
constexpr std::string_view kTool = "TFtrans";
constexpr std::int64_t kWriteTimeoutNs = 5'000'000;  // a 25-100 Hz line never waits longer for the socket
}  // namespace

const char* to_string(State s) noexcept {
  switch (s) {
    case State::disconnected:
      return "disconnected";
    case State::configuring:
      return "configuring";
    case State::servoing:
      return "servoing";
    case State::stopping:
      return "stopping";
    case State::stopped:
      return "stopped";
    case State::failed:
      return "failed";
  }
  return "?";
}

const char* to_string(StopReason r) noexcept {
  switch (r) {
    case StopReason::none:
      return "none";
    case StopReason::requested:
      return "stop requested";
    case StopReason::connect_failed:
      return "cannot connect";
    case StopReason::startup_failed:
      return "start-up refused or unanswered";
    case StopReason::link_lost:
      return "link lost: replies missing";
    case StopReason::connection_closed:
      return "the server closed the connection";
    case StopReason::nak:
      return "the server answered nak";
    case StopReason::bad_reply:
      return "a reply that does not parse";
    case StopReason::measured_jump:
      return "the measured joint position jumped";
    case StopReason::measured_not_finite:
      return "the measured joint position is not finite";
    case StopReason::not_finite_command:
      return "a command held NaN or infinity";
    case StopReason::bad_config:
      return "invalid joint limits";
  }
  return "?";
}

Session::Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept
    : cfg_(cfg),
      link_(link),
      clock_(clock),
      loop_(clock, hal::LoopConfig{cfg.period_ns > 0 ? cfg.period_ns : 1, cfg.period_ns > 0 ? cfg.period_ns : 1},
            reply_wait_) {
  cfg_.tool_values = std::clamp(cfg_.tool_values, 0, 7);
  cfg_.max_missing_replies = std::clamp(cfg_.max_missing_replies, 0, 14);  // the send-time ring holds 16
}

bool Session::start() noexcept {
  if (!cfg_.limits.valid()) {
    stop_ = StopReason::bad_config;
    return false;
  }
  if (state_ == State::configuring || state_ == State::servoing || state_ == State::stopping) return false;
  link_.close();
  stop_ = StopReason::none;
  outstanding_ = 0;
  rx_len_ = 0;
  have_measured_ = false;
  end_after_stop_ = false;
  const hal::IoResult r = link_.reopen(cfg_.connect_timeout_ns);
  if (!r.ok()) {
    stop_ = StopReason::connect_failed;
    ++link_stats_.faults;
    state_ = State::disconnected;
    return false;
  }
  state_ = State::configuring;
  (void)loop_.start(clock_.now_ns());  // the cycle grid: the first cycle one period from now
  step_ = cfg_.set_tool ? Step::tool : Step::start_servo;
  step_sent_ = false;
  return true;
}

bool Session::write_line(std::size_t n) noexcept {
  const hal::IoResult r = link_.write_all(
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(tx_.data()), n), kWriteTimeoutNs);
  if (!r.ok()) return false;
  ++stats_.lines_sent;
  return true;
}

Event Session::fail(StopReason r) noexcept {
  if (stop_ != StopReason::none && stop_ != StopReason::requested) return Event::none;
  stop_ = r;
  ++link_stats_.faults;
  const bool servo_may_run = state_ == State::servoing || (state_ == State::configuring && step_ > Step::start_servo) ||
                             (state_ == State::configuring && step_ == Step::start_servo && step_sent_);
  const bool can_talk = r != StopReason::connection_closed && link_.is_open();
  if (servo_may_run && can_talk) {
    begin_stop();
  } else {
    link_.close();
    state_ = servo_may_run ? State::failed : State::stopped;
  }
  return Event::stopped;
}

void Session::begin_stop() noexcept {
  std::size_t n = 0;
  state_ = State::stopping;
  deadline_ns_ = clock_.now_ns() + cfg_.reply_timeout_ns;
  if (format_word(kStopServo, tx_, n) != WireError::ok || !write_line(n)) {
    link_.close();
    state_ = State::failed;
  }
}

void Session::stop() noexcept {
  switch (state_) {
    case State::servoing:
      stop_ = StopReason::requested;
      end_after_stop_ = true;
      begin_stop();
      break;
    case State::stopped: {
      std::size_t n = 0;
      if (link_.is_open() && format_word(kEnd, tx_, n) == WireError::ok) (void)write_line(n);
      link_.close();
      state_ = State::disconnected;
      break;
    }
    case State::configuring:
      (void)fail(StopReason::requested);
      break;
    default:
      break;
  }
}

Event Session::next_step() noexcept {
  std::size_t n = 0;
  WireError e = WireError::ok;
  switch (step_) {
    case Step::tool:
      e = format_line(kTool, std::span<const double>(cfg_.tool.data(), static_cast<std::size_t>(cfg_.tool_values)), tx_,
                      n);
      break;
    case Step::start_servo:
      e = format_word(kStartServo, tx_, n);
      break;
    case Step::initial_position:
      e = format_word(kGetJoints, tx_, n);
      break;
    case Step::start_wait:
    case Step::done:
      return Event::none;
  }
  if (e != WireError::ok) {
    last_wire_ = e;
    return fail(StopReason::startup_failed);
  }
  if (!write_line(n)) return fail(StopReason::connection_closed);
  step_sent_ = true;
  deadline_ns_ = clock_.now_ns() + cfg_.reply_timeout_ns;
  return Event::none;
}

Event Session::take_measurement(const Reply& r, std::int64_t now) noexcept {
  std::array<double, kJoints> q{};
  for (std::size_t i = 0; i < kJoints; ++i) {
    q[i] = r.value[i];
    if (!std::isfinite(q[i])) return fail(StopReason::measured_not_finite);
  }
  if (have_measured_) {
    const double dt = static_cast<double>(now - measured_ns_) * 1e-9;
    for (std::size_t i = 0; i < kJoints; ++i) {
      const double dq = q[i] - measured_[i];
      if (std::fabs(dq) > cfg_.jump_factor * cfg_.limits.qd_max_radps[i] * dt + cfg_.jump_slack_rad) {
        return fail(StopReason::measured_jump);
      }
      qd_est_[i] = dt > 0 ? dq / dt : 0.0;
    }
  }
  measured_ = q;
  measured_ns_ = now;
  have_measured_ = true;
  ++state_sequence_;
  ++stats_.measurements;
  return Event::measured;
}

Event Session::handle_line(std::string_view line) noexcept {
  const std::int64_t now = clock_.now_ns();
  Reply r;
  const WireError e = parse_reply(line, 0, r);
  if (e == WireError::empty) return Event::none;  // tolerated, as the server tolerates ours
  ++stats_.replies;
  if (e != WireError::ok) {
    ++stats_.bad_replies;
    last_wire_ = e;
    if (state_ == State::stopping) return Event::none;
    if (state_ == State::servoing && outstanding_ > 0) --outstanding_;  // it answered a target
    return fail(state_ == State::configuring ? StopReason::startup_failed : StopReason::bad_reply);
  }
  if (r.kind == ReplyKind::done) ++stats_.done;
  if (r.kind == ReplyKind::nak) ++stats_.nak;

  switch (state_) {
    case State::configuring: {
      const bool want_values = step_ == Step::initial_position;
      const bool ok =
          step_sent_ && (want_values ? r.kind == ReplyKind::values && r.count == kJoints : r.kind == ReplyKind::done);
      if (!ok) return fail(StopReason::startup_failed);
      if (step_ == Step::tool) {
        step_ = Step::start_servo;
        step_sent_ = false;
        return Event::reply;
      }
      if (step_ == Step::start_servo) {
        step_ = Step::start_wait;
        deadline_ns_ = now + cfg_.start_wait_ns;
        return Event::reply;
      }
      const Event m = take_measurement(r, now);
      if (m != Event::measured) return m;
      last_target_ = measured_;
      last_send_ns_ = now;
      step_ = Step::done;
      state_ = State::servoing;
      ++epoch_;  // an entry into commanding: targets of before are stale
      ++link_stats_.epochs;
      return Event::configured;
    }
    case State::servoing: {
      if (r.kind == ReplyKind::nak) {
        if (outstanding_ > 0) --outstanding_;  // it answered a target
        return fail(StopReason::nak);
      }
      const bool want_values = cfg_.command == TargetCommand::jpJP;
      const bool ok = outstanding_ > 0 &&
                      (want_values ? r.kind == ReplyKind::values && r.count == kJoints : r.kind == ReplyKind::done);
      if (!ok) {
        ++stats_.bad_replies;
        if (outstanding_ > 0) --outstanding_;
        return fail(StopReason::bad_reply);
      }
      const int oldest =
          (sent_head_ - outstanding_ + static_cast<int>(sent_at_.size())) % static_cast<int>(sent_at_.size());
      stats_.last_round_trip_ns = now - sent_at_[static_cast<std::size_t>(oldest)];
      stats_.max_round_trip_ns = std::max(stats_.max_round_trip_ns, stats_.last_round_trip_ns);
      if (outstanding_ > 1) ++stats_.late_replies;
      --outstanding_;
      return want_values ? take_measurement(r, now) : Event::reply;
    }
    case State::stopping:
      if (outstanding_ > 0) {  // a target's reply still on its way
        --outstanding_;
        ++stats_.late_replies;
        return Event::none;
      }
      if (r.kind != ReplyKind::done) return Event::none;
      state_ = State::stopped;
      if (end_after_stop_) stop();
      return Event::stopped;
    default:
      return Event::none;
  }
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  if (state_ == State::configuring && !step_sent_ && step_ != Step::start_wait) {
    if (const Event e = next_step(); e != Event::none) return e;
  }
  if (state_ != State::configuring && state_ != State::servoing && state_ != State::stopping) return Event::none;
  for (;;) {
    // Whole lines already here first.
    const auto* nl = static_cast<const char*>(std::memchr(rx_.data(), '\n', rx_len_));
    if (nl != nullptr) {
      const std::size_t n = static_cast<std::size_t>(nl - rx_.data());
      const Event e = handle_line(std::string_view(rx_.data(), n));
      std::memmove(rx_.data(), rx_.data() + n + 1, rx_len_ - n - 1);
      rx_len_ -= n + 1;
      if (e != Event::none) return e;
      continue;
    }
    if (rx_len_ == rx_.size()) {  // a line longer than the buffer: not the KST server
      rx_len_ = 0;
      last_wire_ = WireError::too_long;
      ++stats_.bad_replies;
      return fail(state_ == State::configuring ? StopReason::startup_failed : StopReason::bad_reply);
    }
    const std::int64_t now = clock_.now_ns();
    if (state_ == State::configuring && step_ == Step::start_wait && now >= deadline_ns_) {
      step_ = Step::initial_position;
      step_sent_ = false;
      if (const Event e = next_step(); e != Event::none) return e;
      continue;
    }
    if ((state_ == State::configuring && step_ != Step::start_wait) || state_ == State::stopping) {
      if (now >= deadline_ns_) {
        if (state_ == State::stopping) {
          link_.close();
          state_ = State::failed;
          return Event::stopped;
        }
        return fail(StopReason::startup_failed);
      }
    }
    if (state_ == State::servoing && outstanding_ > 0) {
      const int oldest =
          (sent_head_ - outstanding_ + static_cast<int>(sent_at_.size())) % static_cast<int>(sent_at_.size());
      if (now - sent_at_[static_cast<std::size_t>(oldest)] > (cfg_.max_missing_replies + 1) * cfg_.period_ns) {
        return fail(StopReason::link_lost);
      }
    }
    const hal::IoResult r = link_.read_some(
        std::span<std::uint8_t>(reinterpret_cast<std::uint8_t*>(rx_.data()) + rx_len_, rx_.size() - rx_len_),
        timeout_ns);
    if (r.ok()) {
      rx_len_ += r.bytes;
      timeout_ns = 0;  // handle what came, then return
      continue;
    }
    if (r.status == hal::IoStatus::timeout) return Event::none;
    // Closed or failed.
    if (state_ == State::stopping) {
      link_.close();
      state_ = end_after_stop_ ? State::stopped : State::failed;
      return Event::stopped;
    }
    return fail(StopReason::connection_closed);
  }
}

hal::RobotLinkStatus Session::send(const hal::JointCommand<kJoints>& cmd) noexcept {
  for (const double v : cmd.q_rad) {
    if (!std::isfinite(v)) {
      ++link_stats_.commands_rejected;
      (void)fail(StopReason::not_finite_command);
      return hal::RobotLinkStatus::rejected;
    }
  }
  if (state_ != State::servoing) return hal::RobotLinkStatus::not_ready;
  if (cmd.epoch != epoch_) {
    ++link_stats_.stale_targets;
    return hal::RobotLinkStatus::stale_target;
  }
  const bool replies = cfg_.command != TargetCommand::jf;
  if (replies && outstanding_ > cfg_.max_missing_replies) {
    (void)fail(StopReason::link_lost);
    return hal::RobotLinkStatus::io_error;
  }
  if (replies && outstanding_ > 0) ++stats_.missing_at_send;
  const std::int64_t now = clock_.now_ns();
  const std::int64_t elapsed = std::clamp<std::int64_t>(now - last_send_ns_, 0, 2 * cfg_.period_ns);
  std::array<double, kJoints> q = cmd.q_rad;
  const LimitOutcome o = limit_target(cfg_.limits, last_target_, static_cast<double>(elapsed) * 1e-9, q);
  stats_.position_clamped += o.position_clamped;
  stats_.step_clamped += o.step_clamped;
  std::size_t n = 0;
  const WireError e = format_line(command_word(cfg_.command), q, tx_, n);
  if (e != WireError::ok) {  // cannot happen for limited, finite values; refused all the same
    last_wire_ = e;
    ++link_stats_.commands_rejected;
    return hal::RobotLinkStatus::rejected;
  }
  if (!write_line(n)) {
    (void)fail(StopReason::connection_closed);
    return hal::RobotLinkStatus::io_error;
  }
  last_target_ = q;
  last_send_ns_ = now;
  ++stats_.targets_sent;
  ++link_stats_.commands_sent;
  if (replies) {
    sent_at_[static_cast<std::size_t>(sent_head_)] = now;
    sent_head_ = (sent_head_ + 1) % static_cast<int>(sent_at_.size());
    ++outstanding_;
  }
  return hal::RobotLinkStatus::ok;
}

hal::RobotLinkStatus Session::read_state(hal::RobotState<kJoints>& out) noexcept {
  ++link_stats_.states_read;
  if (!have_measured_) return hal::RobotLinkStatus::not_ready;
  out.t_ns = measured_ns_;
  out.sequence = state_sequence_;
  out.q_rad = measured_;
  out.qd_radps = qd_est_;
  out.q_cmd_rad = last_target_;
  out.command_epoch = epoch_;
  if (state_sequence_ == read_sequence_) {
    ++link_stats_.stale_reads;
    return hal::RobotLinkStatus::stale;
  }
  read_sequence_ = state_sequence_;
  return hal::RobotLinkStatus::ok;
}

void Session::ReplyWait::wait_until(std::int64_t deadline_ns) noexcept {
  for (std::int64_t now = session.clock_.now_ns(); now < deadline_ns && session.running();
       now = session.clock_.now_ns()) {
    (void)session.poll(deadline_ns - now);
  }
}

hal::CycleStatus Session::wait_cycle(std::int64_t timeout_ns) noexcept {
  if (!running()) return hal::CycleStatus::stopped;
  if (!clock_.can_wait()) {
    for (int i = 0; i < 64 && running() && poll(0) != Event::none; ++i) {
    }
    return running() ? hal::CycleStatus::cycle : hal::CycleStatus::stopped;
  }
  const std::int64_t now = clock_.now_ns();
  if (!loop_.started()) (void)loop_.start(now);
  if (timeout_ns < loop_.next_deadline_ns() - now) {
    reply_wait_.wait_until(now + std::max<std::int64_t>(0, timeout_ns));
    return running() ? hal::CycleStatus::timeout : hal::CycleStatus::stopped;
  }
  (void)loop_.wait();  // on time, or an overrun that skipped whole periods: a cycle either way
  return running() ? hal::CycleStatus::cycle : hal::CycleStatus::stopped;
}

hal::LinkStop Session::link_stop() const noexcept {
  switch (stop_) {
    case StopReason::none:
      return hal::LinkStop::none;
    case StopReason::requested:
      return hal::LinkStop::requested;
    case StopReason::connect_failed:
      return hal::LinkStop::connect_failed;
    case StopReason::link_lost:
    case StopReason::connection_closed:
      return hal::LinkStop::link_lost;
    case StopReason::startup_failed:
    case StopReason::nak:
    case StopReason::bad_reply:
      return hal::LinkStop::robot_refused;
    case StopReason::measured_jump:
    case StopReason::measured_not_finite:
      return hal::LinkStop::measured_fault;
    case StopReason::not_finite_command:
      return hal::LinkStop::command_fault;
    case StopReason::bad_config:
      return hal::LinkStop::bad_config;
  }
  return hal::LinkStop::none;
}

hal::RobotLinkState Session::state() const noexcept {
  if (stop_ != StopReason::none && stop_ != StopReason::requested) return hal::RobotLinkState::faulted;
  switch (state_) {
    case State::configuring:
      return hal::RobotLinkState::connecting;
    case State::servoing:
      return hal::RobotLinkState::commanding;
    case State::stopping:
    case State::stopped:
      return hal::RobotLinkState::ready;
    default:
      return hal::RobotLinkState::disconnected;
  }
}

}  // namespace sidestep::drivers::kuka_kst
