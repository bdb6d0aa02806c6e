#include "emulator.hpp"

#include <algorithm>
#include <cmath>

namespace sidestep::drivers::kuka_fri {

Controller::Controller(const ControllerConfig& cfg, hal::Datagram& link, const hal::Clock& clock) noexcept
    : cfg_(cfg), link_(link), clock_(clock), rng_(cfg.seed), q_(cfg.q0_rad), ipo_(cfg.q0_rad) {
  if (cfg_.quality_window < 1) cfg_.quality_window = 1;
  if (cfg_.quality_window > kMaxQualityWindow) cfg_.quality_window = kMaxQualityWindow;
  if (cfg_.receive_multiplier < 1) cfg_.receive_multiplier = 1;
  armed_ = cfg_.command;
}

void Controller::restart_commanding() noexcept { armed_ = true; }

void Controller::inject_jump(int joint, double dq_rad) noexcept {
  jump_joint_ = joint;
  jump_rad_ = dq_rad;
}

void Controller::drop_session() noexcept {
  session_ = SessionState::monitoring_ready;
  ++stats_.drops;
  armed_ = false;
  consecutive_ = 0;
}

void Controller::take_answers(std::int64_t first_timeout_ns) noexcept {
  std::int64_t timeout = first_timeout_ns;
  for (;;) {
    std::int64_t t = 0;
    const hal::IoResult r = link_.receive(rx_, timeout, t);
    if (!r.ok()) return;
    on_datagram(std::span<const std::uint8_t>(rx_.data(), r.bytes), t);
    timeout = 0;
  }
}

bool Controller::await_answer(std::int64_t timeout_ns) noexcept {
  const std::uint64_t before = stats_.commands;
  take_answers(timeout_ns);
  return stats_.commands > before;
}

void Controller::on_datagram(std::span<const std::uint8_t> d, std::int64_t t_ns) noexcept {
  Command c;
  if (decode_command(d, cfg_.framing, c) != CodecError::ok) {
    ++stats_.decode_errors;
    return;
  }
  ++stats_.commands;
  own_reflected_ = c.sequence;
  if (awaiting_ && !answered_ && c.reflected_sequence == expected_) {
    answered_ = true;
    // The round trip: this message sent to its answer received, on the link's clock.
    const std::int64_t rtt = t_ns - sent_at_ns_;
    stats_.max_round_trip_ns = std::max(stats_.max_round_trip_ns, rtt);
    const std::int64_t bin = std::clamp<std::int64_t>(rtt / kRoundTripBinNs, 0, kRoundTripBins - 1);
    ++round_trip_bins_[static_cast<std::size_t>(bin)];
    on_command(c);
  } else {
    ++stats_.late_answers;
  }
}

void Controller::on_command(const Command& c) noexcept {
  if (session_ != SessionState::commanding_active || !c.q_rad.present) return;
  const double period_s = cfg_.send_period_ms * cfg_.receive_multiplier * 1e-3;
  for (std::size_t i = 0; i < kJoints; ++i) {
    const double allowed = cfg_.limits.qd_max_radps[i] * period_s;
    const double ratio = std::fabs(c.q_rad.v[i] - ipo_[i]) / allowed;
    if (ratio > max_step_ratio_) max_step_ratio_ = ratio;
    const bool beyond = c.q_rad.v[i] < cfg_.limits.q_min_rad[i] || c.q_rad.v[i] > cfg_.limits.q_max_rad[i];
    if (ratio > 1 + 1e-9 || beyond) {
      ++stats_.refused;
      drop_session();
      return;
    }
  }
  command_ = c.q_rad.v;
  have_command_ = true;
}

void Controller::update_session() noexcept {
  const bool good = quality_ >= Quality::good;
  switch (session_) {
    case SessionState::idle:
    case SessionState::monitoring_wait:
      if (consecutive_ >= cfg_.ready_after && good) {
        session_ = SessionState::monitoring_ready;
        consecutive_ = 0;
      }
      break;
    case SessionState::monitoring_ready:
      if (armed_ && good) {
        session_ = SessionState::commanding_wait;
        consecutive_ = 0;
      }
      break;
    case SessionState::commanding_wait:
      if (!good) {
        drop_session();
      } else if (consecutive_ >= cfg_.active_after) {
        session_ = SessionState::commanding_active;
        consecutive_ = 0;
      }
      break;
    case SessionState::commanding_active:
      if (!good) drop_session();
      break;
  }
}

void Controller::step(std::int64_t now_ns) noexcept {
  take_answers(0);
  if (awaiting_) {
    const std::uint8_t missed = answered_ ? 0 : 1;
    if (answered_) {
      ++stats_.answers_on_time;
      ++consecutive_;
      missed_run_ = 0;
    } else {
      ++stats_.missed;
      consecutive_ = 0;
      if (session_ == SessionState::commanding_active) {
        stats_.max_missed_run = std::max(stats_.max_missed_run, ++missed_run_);
      }
    }
    std::uint8_t& slot = history_[static_cast<std::size_t>(history_at_)];
    history_misses_ += missed - slot;
    slot = missed;
    history_at_ = (history_at_ + 1) % cfg_.quality_window;
    const int misses = history_misses_;
    const int w = cfg_.quality_window;
    quality_ = misses == 0        ? Quality::excellent
               : misses * 10 <= w ? Quality::good
               : misses * 3 <= w  ? Quality::fair
                                  : Quality::poor;
  }
  update_session();
  // The robot: the measured position lags the interpolator by one period.
  q_ = ipo_;
  if (session_ == SessionState::commanding_active && have_command_) {
    ipo_ = command_;
    ++stats_.commanded_steps;
  }
  have_command_ = false;
  send_monitoring(now_ns);
}

void Controller::transmit(std::span<const std::uint8_t> d) noexcept {
  if (!silent_) (void)link_.send(d);
}

void Controller::send_monitoring(std::int64_t now_ns) noexcept {
  ++sequence_;
  awaiting_ = sequence_ % cfg_.receive_multiplier == 0;
  expected_ = sequence_;
  answered_ = false;

  Monitoring m;
  m.sequence = sequence_;
  m.reflected_sequence = own_reflected_;
  m.has_connection = true;
  m.session_state = session_;
  m.quality = quality_;
  m.send_period_ms = cfg_.send_period_ms;
  m.receive_multiplier = cfg_.receive_multiplier;
  m.has_robot_info = true;
  m.number_of_joints = kJoints;
  m.drive_count = kJoints;
  m.drive_state.fill(2);  // ACTIVE
  m.operation_mode = 2;   // AUT
  m.control_mode = 0;     // position control
  m.measured_q_rad = {true, q_};
  if (jump_joint_ >= 0 && jump_joint_ < kJoints) {
    m.measured_q_rad.v[static_cast<std::size_t>(jump_joint_)] += jump_rad_;
    jump_joint_ = -1;
  }
  m.measured_torque_nm = {true, {}};
  m.external_torque_nm = {true, {}};
  m.ipo_q_rad = {true, ipo_};
  m.client_command_mode = 1;  // joint position
  m.overlay_type = 1;         // joint
  m.has_tracking_performance = true;
  m.tracking_performance = 1.0;
  m.has_timestamp = true;
  m.timestamp_sec = static_cast<std::uint32_t>(now_ns / 1'000'000'000);
  m.timestamp_nanosec = static_cast<std::uint32_t>(now_ns % 1'000'000'000);
  std::size_t n = 0;
  if (encode_monitoring(m, cfg_.framing, tx_, n) != CodecError::ok) return;
  ++stats_.sent;
  sent_at_ns_ = clock_.now_ns();
  const std::span<const std::uint8_t> now(tx_.data(), n);

  // A datagram held back by the last period goes out first (late) or after this one (reordered).
  const bool had_held = held_;
  if (held_ && !held_after_next_) {
    transmit(std::span<const std::uint8_t>(held_buf_.data(), held_size_));
    held_ = false;
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = u(rng_);
  double edge = cfg_.loss;
  if (r < edge) {
    ++stats_.lost;
  } else if (r < (edge += cfg_.reorder) && !had_held) {
    ++stats_.reordered;
    hold(now, true);
  } else if (r < (edge += cfg_.late) && !had_held) {
    ++stats_.delayed;
    hold(now, false);
  } else {
    transmit(now);
    if (r < edge + cfg_.duplicate) {
      ++stats_.duplicated;
      transmit(now);
    }
  }
  if (held_ && held_after_next_ && had_held) {
    transmit(std::span<const std::uint8_t>(held_buf_.data(), held_size_));
    held_ = false;
  }
  (void)clock_;
}

void Controller::hold(std::span<const std::uint8_t> d, bool after_next) noexcept {
  std::copy(d.begin(), d.end(), held_buf_.begin());
  held_size_ = d.size();
  held_ = true;
  held_after_next_ = after_next;
}

std::int64_t Controller::round_trip_percentile_ns(double p) const noexcept {
  std::uint64_t total = 0;
  for (const std::uint32_t b : round_trip_bins_) total += b;
  if (total == 0) return 0;
  const auto want = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(total)));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < round_trip_bins_.size(); ++i) {
    seen += round_trip_bins_[i];
    if (seen >= want) return static_cast<std::int64_t>(i + 1) * kRoundTripBinNs;  // the bin's upper edge
  }
  return kRoundTripBins * kRoundTripBinNs;
}

void Controller::run(std::int64_t duration_ns, const std::atomic<bool>& stop) noexcept {
  const std::int64_t period = static_cast<std::int64_t>(cfg_.send_period_ms) * 1'000'000;
  const std::int64_t start = clock_.now_ns();
  std::int64_t next = start;
  while (!stop.load(std::memory_order_relaxed) && next - start < duration_ns) {
    const std::int64_t now = clock_.now_ns();
    // A controller never sends a burst to catch up: woken late (this host
    // is not a real-time controller), it restarts its period from now.
    if (now > next + period / 2) {
      ++stats_.overruns;
      next = now;
    }
    step(now);
    next += period;
    // Wait for the answer until the next period, taking it as it arrives:
    // the round trip is timed to the datagram, not to the next period.
    if (!clock_.can_wait()) {
      clock_.sleep_until_ns(next);
      continue;
    }
    for (std::int64_t left = next - clock_.now_ns(); left > 0; left = next - clock_.now_ns()) take_answers(left);
  }
}

}  // namespace sidestep::drivers::kuka_fri
