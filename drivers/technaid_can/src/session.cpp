#include "sidestep/drivers/technaid_can/session.hpp"

#include <algorithm>
#include <cmath>

namespace sidestep::drivers::technaid_can {

namespace {

constexpr std::int64_t kNever = INT64_MAX;

bool finite_values(std::span<const float> v) noexcept {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

/// A sample the session hands out: every value finite, a quaternion of
/// norm 1 +- 0.05.
bool plausible(const Measurement& m) noexcept {
  if (!finite_values(m.quaternion_xyzw) || !finite_values(m.acceleration) || !finite_values(m.rate_of_turn) ||
      !finite_values(m.magnetic_field) || !finite_values(m.dcm)) {
    return false;
  }
  if (m.has_quaternion) {
    double n2 = 0;
    for (const float v : m.quaternion_xyzw) n2 += double(v) * double(v);
    if (std::abs(std::sqrt(n2) - 1.0) > 0.05) return false;
  }
  return true;
}

}  // namespace

ConfigError validate(const SessionConfig& c) noexcept {
  if (c.imu_count == 0) return ConfigError::no_imus;
  if (c.imu_count > kMaxImus) return ConfigError::too_many;
  for (std::size_t i = 0; i < c.imu_count; ++i) {
    if (c.imus[i].nid > kMaxNid) return ConfigError::bad_nid;
    if (!is_output_mode(c.imus[i].mode)) return ConfigError::not_output_mode;
  }
  for (std::size_t i = 0; i < c.imu_count; ++i) {
    for (std::size_t j = 0; j < c.imu_count; ++j) {
      if (i != j && c.imus[i].nid == c.imus[j].nid) return ConfigError::duplicate_nid;
      if (reply_id(c.imus[i].nid) == c.imus[j].nid) return ConfigError::id_collision;
    }
  }
  if (c.poll_period_ns <= 0 || c.reply_window_ns <= 0 || c.reply_window_ns >= c.poll_period_ns ||
      c.check_timeout_ns <= 0 || c.check_attempts <= 0 || c.settle_ns < 0 || c.calibration_ns < 0 ||
      c.stale_after_ns <= 0 || c.restart_after_ns <= 0 || c.write_timeout_ns < 0) {
    return ConfigError::bad_timing;
  }
  return ConfigError::none;
}

const char* to_string(ConfigError e) noexcept {
  switch (e) {
    case ConfigError::none:
      return "none";
    case ConfigError::no_imus:
      return "no_imus";
    case ConfigError::too_many:
      return "too_many";
    case ConfigError::bad_nid:
      return "bad_nid";
    case ConfigError::duplicate_nid:
      return "duplicate_nid";
    case ConfigError::id_collision:
      return "id_collision";
    case ConfigError::not_output_mode:
      return "not_output_mode";
    case ConfigError::bad_timing:
      return "bad_timing";
  }
  return "unknown";
}

const char* to_string(State s) noexcept {
  switch (s) {
    case State::invalid_config:
      return "invalid_config";
    case State::checking:
      return "checking";
    case State::starting:
      return "starting";
    case State::calibrating:
      return "calibrating";
    case State::streaming:
      return "streaming";
    case State::bus_off:
      return "bus_off";
  }
  return "unknown";
}

const char* to_string(Event e) noexcept {
  switch (e) {
    case Event::none:
      return "none";
    case Event::present:
      return "present";
    case Event::missing:
      return "missing";
    case Event::started:
      return "started";
    case Event::streaming:
      return "streaming";
    case Event::sample:
      return "sample";
    case Event::stale:
      return "stale";
    case Event::restarted:
      return "restarted";
    case Event::bus_off:
      return "bus_off";
    case Event::bus_recovered:
      return "bus_recovered";
  }
  return "unknown";
}

Session::Session(const SessionConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(bus), clock_(clock), config_error_(validate(cfg)) {
  if (config_error_ != ConfigError::none) {
    state_ = State::invalid_config;
    cfg_.imu_count = 0;
  }
}

bool Session::stale(std::size_t i, std::int64_t now_ns) const noexcept {
  if (i >= cfg_.imu_count || state_ != State::streaming) return true;
  return imus_[i].fresh.stale(now_ns);
}

bool Session::send(const hal::CanFrame& f) noexcept {
  const hal::IoResult r = bus_.write(f, cfg_.write_timeout_ns);
  if (!r.ok()) {
    ++stats_.write_failures;
    return false;
  }
  return true;
}

int Session::index_of_reply(std::uint32_t id) const noexcept {
  for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
    if (reply_id(cfg_.imus[i].nid) == id) return static_cast<int>(i);
  }
  return -1;
}

void Session::start_imu(std::size_t i, std::int64_t now) noexcept {
  ImuStatus& s = imus_[i];
  if (send(encode_command(cfg_.imus[i].nid, cfg_.imus[i].mode))) ++stats_.commands_sent;
  s.trusted_from_ns = now + (calibrates(cfg_.imus[i].mode) ? cfg_.calibration_ns : 0);
  s.fresh = FreshnessWatch(cfg_.stale_after_ns);
  s.fresh.expect_from(s.trusted_from_ns);  // stale until its first sample; a gap from its calibration's end
}

std::int64_t Session::next_deadline(std::int64_t now) const noexcept {
  std::int64_t d = deadline_ns_;
  if (state_ == State::streaming && round_open_) d = std::min(d, poll_t_ns_ + cfg_.reply_window_ns);
  if (state_ == State::bus_off) d = kNever;
  return std::max(d, now);
}

Event Session::step(std::int64_t now) noexcept {
  switch (state_) {
    case State::invalid_config:
      return Event::none;
    case State::checking: {
      if (now < deadline_ns_) return Event::none;
      std::size_t present = 0;
      for (std::size_t i = 0; i < cfg_.imu_count; ++i) present += imus_[i].present ? 1 : 0;
      if (checks_ > 0 && (present == cfg_.imu_count || checks_ >= cfg_.check_attempts)) {
        // Over: start every IMU (an absent one may come up; it is
        // restarted while it stays silent).
        for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
          if (send(encode_command(cfg_.imus[i].nid, Code::stop))) ++stats_.commands_sent;
        }
        state_ = State::starting;
        deadline_ns_ = now + cfg_.settle_ns;
        return present == cfg_.imu_count ? Event::present : Event::missing;
      }
      if (send(encode_command(std::uint8_t(kBroadcastId), Code::check))) ++stats_.checks_sent;
      ++checks_;
      deadline_ns_ = now + cfg_.check_timeout_ns;
      return Event::none;
    }
    case State::starting: {
      if (now < deadline_ns_) return Event::none;
      std::int64_t calibrated_at = now;
      for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
        start_imu(i, now);
        calibrated_at = std::max(calibrated_at, imus_[i].trusted_from_ns);
      }
      state_ = State::calibrating;
      deadline_ns_ = calibrated_at;
      return Event::started;
    }
    case State::calibrating: {
      if (now < deadline_ns_) return Event::none;
      state_ = State::streaming;
      deadline_ns_ = now;
      return Event::streaming;
    }
    case State::streaming: {
      if (const Event e = deliver(); e != Event::none) return e;
      if (round_open_ && (now >= poll_t_ns_ + cfg_.reply_window_ns || now >= deadline_ns_)) {
        if (const Event e = close_round(now); e != Event::none) return e;
        if (const Event e = deliver(); e != Event::none) return e;
      }
      // Stale and restart, before the next poll.
      for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
        ImuStatus& s = imus_[i];
        const std::int64_t since = s.fresh.since_ns();
        if (s.fresh.became_stale(now)) {
          ++stats_.stale_events;
          event_index_ = i;
          return Event::stale;
        }
        if (now >= s.trusted_from_ns && now - since > cfg_.restart_after_ns) {
          start_imu(i, now);
          ++s.restarts;
          ++stats_.restarts;
          event_index_ = i;
          return Event::restarted;
        }
      }
      if (now < deadline_ns_) return Event::none;
      if (send(encode_poll())) ++stats_.polls_sent;
      poll_t_ns_ = now;
      round_open_ = true;
      for (std::size_t i = 0; i < cfg_.imu_count; ++i) {
        rx_[i].start(payload_size(cfg_.imus[i].mode));
        overflowed_[i] = false;
      }
      // The next poll one period on (not later than one period from now
      // when this one was late).
      deadline_ns_ = std::max(deadline_ns_ + cfg_.poll_period_ns, now + cfg_.poll_period_ns / 2);
      return Event::none;
    }
    case State::bus_off:
      return Event::none;
  }
  return Event::none;
}

Event Session::close_round(std::int64_t now) noexcept {
  // Frames the bus received in the window but this thread had not read yet
  // (it was late) still belong to the round: their t_ns says so.
  hal::CanFrame f;
  while (round_open_ && bus_.read(f, 0).ok()) {
    if (const Event e = handle(f, now); e != Event::none) return e;
  }
  if (!round_open_) return Event::none;  // the bus went off meanwhile
  round_open_ = false;
  deliver_next_ = 0;
  return Event::none;
}

Event Session::deliver() noexcept {
  while (deliver_next_ < cfg_.imu_count) {
    const std::size_t k = deliver_next_++;
    Reassembler& r = rx_[k];
    ImuStatus& s = imus_[k];
    const bool complete = r.complete();
    const std::size_t received = r.received();
    if (!complete) {
      r.start(0);
      if (received == 0) {
        ++stats_.no_reply;
        ++s.no_reply;
      } else {
        ++stats_.incomplete;
        ++s.incomplete;
      }
      continue;
    }
    if (overflowed_[k]) {
      r.start(0);
      // More frames than the sample: one of them was another round's, and
      // nothing on the wire says which.
      ++stats_.misaligned;
      ++s.misaligned;
      continue;
    }
    Measurement m;
    const DecodeError de = decode_payload(cfg_.imus[k].mode, r.bytes(), m);
    r.start(0);
    if (de != DecodeError::ok || !plausible(m)) {
      ++stats_.bad_values;
      ++s.bad_values;
      continue;
    }
    const std::int64_t t = last_rx_ns_[k];
    if (t < s.trusted_from_ns) {
      ++stats_.during_calibration;
      continue;
    }
    s.fresh.sample(t);
    ++s.samples;
    ++stats_.samples;
    sample_.index = k;
    sample_.nid = cfg_.imus[k].nid;
    sample_.m = m;
    sample_.t_ns = t;
    sample_.poll_t_ns = poll_t_ns_;
    event_index_ = k;
    return Event::sample;
  }
  return Event::none;
}

Event Session::handle(const hal::CanFrame& f, std::int64_t now) noexcept {
  if (f.error) {
    ++stats_.error_frames;
    const hal::BusState bs = bus_.state();
    if (bs == hal::BusState::bus_off && state_ != State::bus_off) {
      ++stats_.bus_off;
      state_ = State::bus_off;
      round_open_ = false;
      return Event::bus_off;
    }
    if (bs != hal::BusState::bus_off && state_ == State::bus_off) {
      state_ = State::streaming;
      deadline_ns_ = now;
      return Event::bus_recovered;
    }
    return Event::none;
  }
  const int i = f.extended || f.fd || f.remote ? -1 : index_of_reply(f.id);
  if (i < 0) {
    ++stats_.other_frames;
    return Event::none;
  }
  const auto k = static_cast<std::size_t>(i);
  if (state_ == State::checking) {
    imus_[k].present = true;
    return Event::none;
  }
  // When the bus received it: a frame is bound to the poll by its receive
  // time, not by when this thread got round to reading it.
  const std::int64_t rx = f.t_ns > 0 && f.t_ns <= now ? f.t_ns : now;
  if (state_ != State::streaming || !round_open_ || rx < poll_t_ns_ || rx > poll_t_ns_ + cfg_.reply_window_ns) {
    ++stats_.late_frames;
    return Event::none;
  }
  const Reassembler::Status st = rx_[k].feed(f);
  if (st == Reassembler::Status::overflow || st == Reassembler::Status::idle) {
    ++stats_.overflow_frames;
    overflowed_[k] = true;
    return Event::none;
  }
  last_rx_ns_[k] = rx;
  return Event::none;
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  if (state_ == State::invalid_config) return Event::none;
  std::int64_t now = clock_.now_ns();
  const std::int64_t end = now + std::max<std::int64_t>(timeout_ns, 0);
  for (;;) {
    const Event e = step(now);
    if (e != Event::none) return e;
    const std::int64_t wait = std::max<std::int64_t>(0, std::min(end, next_deadline(now)) - now);
    hal::CanFrame f;
    const hal::IoResult r = bus_.read(f, wait);
    now = clock_.now_ns();
    if (r.ok()) {
      const Event h = handle(f, now);
      if (h != Event::none) return h;
      continue;
    }
    // Not a timeout (the bus failed), or the time is up, or the clock
    // cannot wait (a ManualClock: the caller moves time).
    if (r.status != hal::IoStatus::timeout || now >= end || !clock_.can_wait()) return step(now);
  }
}

}  // namespace sidestep::drivers::technaid_can
