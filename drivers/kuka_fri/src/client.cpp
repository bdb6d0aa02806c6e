#include "sidestep/drivers/kuka_fri/client.hpp"

#include <cmath>

#include "sidestep/drivers/counter_gap.hpp"

namespace sidestep::drivers::kuka_fri {

namespace {

/// The robot's own position: the interpolator's, else the measured one.
const std::array<double, kJoints>* own_position(const Monitoring& m) noexcept {
  if (m.ipo_q_rad.present) return &m.ipo_q_rad.v;
  if (m.measured_q_rad.present) return &m.measured_q_rad.v;
  return nullptr;
}

}  // namespace

const char* to_string(StopReason r) noexcept {
  switch (r) {
    case StopReason::none:
      return "none";
    case StopReason::link_lost:
      return "link lost: no monitoring message";
    case StopReason::session_dropped:
      return "the FRI session left COMMANDING_ACTIVE";
    case StopReason::measured_jump:
      return "the measured joint position jumped";
    case StopReason::not_finite_command:
      return "a command held NaN or infinity";
    case StopReason::bad_config:
      return "invalid joint limits";
    case StopReason::requested:
      return "stop requested";
  }
  return "?";
}

Client::Client(const ClientConfig& cfg, hal::Datagram& link, const hal::Clock& clock) noexcept
    : cfg_(cfg), link_(link), clock_(clock) {
  if (!cfg_.limits.valid()) stop_ = StopReason::bad_config;
}

Event Client::latch(StopReason r) noexcept {
  if (stop_ != StopReason::none) return Event::none;
  stop_ = r;
  ++link_stats_.faults;
  answer_pending_ = false;  // nothing more leaves
  return Event::stopped;
}

void Client::reset() noexcept {
  if (stop_ == StopReason::bad_config) return;
  stop_ = StopReason::none;
  was_active_ = false;
  have_target_ = have_commanded_ = false;
  answer_pending_ = false;
  have_last_ = false;
}

bool Client::start() noexcept {
  if (stop_ == StopReason::bad_config) return false;
  if (stop_ != StopReason::none) reset();
  running_ = true;
  return true;
}

void Client::stop() noexcept {
  (void)latch(StopReason::requested);
  running_ = false;
}

hal::CycleStatus Client::wait_cycle(std::int64_t timeout_ns) noexcept {
  if (!running_ || stop_ != StopReason::none) return hal::CycleStatus::stopped;
  const std::int64_t deadline = clock_.now_ns() + timeout_ns;
  for (;;) {
    const std::int64_t left = deadline - clock_.now_ns();
    const Event e = poll(left > 0 ? left : 0);
    if (e == Event::monitoring) return hal::CycleStatus::cycle;
    if (e == Event::stopped) return hal::CycleStatus::stopped;
    // A refused datagram is not a cycle: wait on for the next, until the deadline.
    if (!clock_.can_wait() || clock_.now_ns() >= deadline) {
      return stop_ != StopReason::none ? hal::CycleStatus::stopped : hal::CycleStatus::timeout;
    }
  }
}

hal::LinkStop Client::link_stop() const noexcept {
  switch (stop_) {
    case StopReason::none:
      return hal::LinkStop::none;
    case StopReason::link_lost:
      return hal::LinkStop::link_lost;
    case StopReason::session_dropped:
      return hal::LinkStop::session_dropped;
    case StopReason::measured_jump:
      return hal::LinkStop::measured_fault;
    case StopReason::not_finite_command:
      return hal::LinkStop::command_fault;
    case StopReason::bad_config:
      return hal::LinkStop::bad_config;
    case StopReason::requested:
      return hal::LinkStop::requested;
  }
  return hal::LinkStop::none;
}

std::int64_t Client::period_ns() const noexcept {
  if (!have_last_ || last_.send_period_ms == 0) return 0;
  const std::int64_t multiplier = last_.receive_multiplier != 0 ? last_.receive_multiplier : 1;
  return static_cast<std::int64_t>(last_.send_period_ms) * multiplier * 1'000'000;
}

Event Client::poll(std::int64_t timeout_ns) noexcept {
  std::int64_t t = 0;
  const hal::IoResult r = link_.receive(rx_, timeout_ns, t);
  if (r.ok()) return handle(std::span<const std::uint8_t>(rx_.data(), r.bytes), t);
  if (r.status != hal::IoStatus::timeout) ++stats_.send_errors;  // ICMP from an earlier answer
  if (have_last_ && clock_.now_ns() - last_rx_ns_ > cfg_.lost_after_ns) {
    if (was_active_) return latch(StopReason::link_lost);
    have_last_ = false;  // not moving: the robot is simply gone
  }
  return Event::none;
}

Event Client::handle(std::span<const std::uint8_t> datagram, std::int64_t t_ns) noexcept {
  const CodecError e = decode_monitoring(datagram, cfg_.framing, work_);
  if (e != CodecError::ok) {
    ++stats_.decode_errors;
    if (e == CodecError::bad_crc) ++stats_.bad_crc;
    last_error_ = e;
    return Event::dropped;
  }
  Event ev = Event::monitoring;
  if (have_last_) {
    const std::int64_t d = sequence_step(work_.sequence, last_.sequence);
    if (d <= 0) {
      ++stats_.out_of_order;
      return Event::dropped;
    }
    stats_.sequence_gaps += static_cast<std::uint64_t>(d - 1);
    const std::uint32_t period_ms = work_.send_period_ms != 0 ? work_.send_period_ms : 1;
    const double elapsed_s = static_cast<double>(d) * period_ms * 1e-3;
    if (work_.measured_q_rad.present && last_.measured_q_rad.present) {
      for (std::size_t i = 0; i < kJoints; ++i) {
        const double dq = work_.measured_q_rad.v[i] - last_.measured_q_rad.v[i];
        qd_est_[i] = dq / elapsed_s;
        if (std::fabs(dq) > cfg_.jump_factor * cfg_.limits.qd_max_radps[i] * elapsed_s + cfg_.jump_slack_rad) {
          const Event s = latch(StopReason::measured_jump);
          if (s == Event::stopped) ev = s;
        }
      }
    }
  }
  last_ = work_;
  have_last_ = true;
  last_rx_ns_ = t_ns;
  ++state_sequence_;
  ++stats_.monitoring;
  if (last_.session_state == SessionState::commanding_active) {
    if (!was_active_) {  // an entry into commanding: a new epoch, and the robot's own position to start from
      ++epoch_;
      ++link_stats_.epochs;
      have_target_ = have_commanded_ = false;
    }
    was_active_ = true;
  } else if (was_active_) {
    const Event s = latch(StopReason::session_dropped);
    if (s == Event::stopped) ev = s;
  }
  if (stop_ != StopReason::none || last_.session_state == SessionState::idle) return ev;
  const std::uint32_t multiplier = last_.receive_multiplier != 0 ? last_.receive_multiplier : 1;
  if (++answer_count_ >= multiplier) {
    answer_count_ = 0;
    if (answer_pending_) {  // the board did not answer the last one in time: it goes now, late
      ++stats_.late_answers;
      answer(pending_rx_ns_);
    }
    if (last_.session_state == SessionState::commanding_active) {
      // Deferred: the board computes from this measurement and send() answers.
      answer_pending_ = true;
      pending_rx_ns_ = t_ns;
    } else {
      answer(t_ns);
    }
  }
  return ev;
}

void Client::answer_now() noexcept {
  if (answer_pending_) answer(pending_rx_ns_);
}

void Client::answer(std::int64_t t_recv_ns) noexcept {
  answer_pending_ = false;
  Command c;
  c.sequence = own_sequence_;
  c.reflected_sequence = last_.sequence;
  const auto* own = own_position(last_);
  if (last_.session_state == SessionState::commanding_active && own != nullptr) {
    const std::array<double, kJoints>& base = have_commanded_ ? commanded_ : *own;
    std::array<double, kJoints> q = have_target_ ? target_ : base;
    const std::uint32_t period_ms = last_.send_period_ms != 0 ? last_.send_period_ms : 1;
    const std::uint32_t multiplier = last_.receive_multiplier != 0 ? last_.receive_multiplier : 1;
    const LimitOutcome o = limit_target(cfg_.limits, base, period_ms * multiplier * 1e-3, q);
    stats_.position_clamped += o.position_clamped;
    stats_.step_clamped += o.step_clamped;
    c.q_rad.present = true;
    c.q_rad.v = q;
  } else if (last_.session_state == SessionState::commanding_wait && own != nullptr) {
    c.q_rad.present = true;
    c.q_rad.v = *own;
  }
  std::size_t n = 0;
  if (encode_command(c, cfg_.framing, tx_, n) != CodecError::ok) {
    ++stats_.send_errors;  // cannot happen with finite, limited values; counted all the same
    return;
  }
  if (!link_.send(std::span<const std::uint8_t>(tx_.data(), n)).ok()) {
    ++stats_.send_errors;
    return;
  }
  ++own_sequence_;
  ++stats_.answered;
  if (c.q_rad.present) {
    commanded_ = c.q_rad.v;
    have_commanded_ = true;
    if (last_.session_state == SessionState::commanding_active) {
      ++stats_.commanded;
      ++link_stats_.commands_sent;
    }
  } else {
    have_commanded_ = false;
  }
  stats_.last_turnaround_ns = clock_.now_ns() - t_recv_ns;
  if (stats_.last_turnaround_ns > stats_.max_turnaround_ns) stats_.max_turnaround_ns = stats_.last_turnaround_ns;
}

hal::RobotLinkStatus Client::read_state(hal::RobotState<kJoints>& out) noexcept {
  ++link_stats_.states_read;
  const auto* own = own_position(last_);
  if (!have_last_ || !last_.measured_q_rad.present) return hal::RobotLinkStatus::not_ready;
  out.t_ns = last_rx_ns_;
  out.sequence = state_sequence_;
  out.q_rad = last_.measured_q_rad.v;
  out.qd_radps = qd_est_;
  out.q_cmd_rad = own != nullptr ? *own : last_.measured_q_rad.v;
  out.command_epoch = epoch_;
  if (state_sequence_ == read_sequence_) {
    ++link_stats_.stale_reads;
    return hal::RobotLinkStatus::stale;
  }
  read_sequence_ = state_sequence_;
  return hal::RobotLinkStatus::ok;
}

hal::RobotLinkStatus Client::send(const hal::JointCommand<kJoints>& cmd) noexcept {
  for (const double v : cmd.q_rad) {
    if (!std::isfinite(v)) {
      ++link_stats_.commands_rejected;
      (void)latch(StopReason::not_finite_command);
      return hal::RobotLinkStatus::rejected;
    }
  }
  if (!running_ || stop_ != StopReason::none || !have_last_ || last_.session_state != SessionState::commanding_active) {
    return hal::RobotLinkStatus::not_ready;
  }
  if (cmd.epoch != epoch_) {
    // Computed before this entry into commanding: the robot holds where it
    // is (the answer carries its own position, or the last target of this epoch).
    ++link_stats_.stale_targets;
    if (answer_pending_) answer(pending_rx_ns_);
    return hal::RobotLinkStatus::stale_target;
  }
  target_ = cmd.q_rad;
  have_target_ = true;
  if (answer_pending_) answer(pending_rx_ns_);
  return hal::RobotLinkStatus::ok;
}

hal::RobotLinkState Client::state() const noexcept {
  if (stop_ != StopReason::none) return hal::RobotLinkState::faulted;
  if (!have_last_) return hal::RobotLinkState::disconnected;
  switch (last_.session_state) {
    case SessionState::idle:
      return hal::RobotLinkState::connecting;
    case SessionState::commanding_active:
      return hal::RobotLinkState::commanding;
    default:
      return hal::RobotLinkState::ready;
  }
}

}  // namespace sidestep::drivers::kuka_fri
