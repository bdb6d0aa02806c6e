#include "sidestep/drivers/polhemus_liberty/session.hpp"

#include <algorithm>
#include <cmath>

#include "sidestep/drivers/stream_session.hpp"

namespace sidestep::drivers::polhemus_liberty {

Session::Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept
    : cfg_(cfg),
      link_(link),
      clock_(clock),
      reconnector_(hal::Backoff(cfg.backoff_initial_ns, cfg.backoff_max_ns)),
      list_(default_output_list()) {
  for (Station& st : stations_) st.fresh = FreshnessWatch(cfg_.stale_after_ns);
}

bool Session::stale(int s, std::int64_t now_ns) const noexcept {
  if (state_ != State::streaming || s < 1 || s > kMaxStations) return true;
  return stations_[static_cast<std::size_t>(s - 1)].fresh.stale(now_ns);
}

Event Session::drop(std::int64_t now) noexcept {
  reconnector_.failed(link_, now);
  state_ = State::disconnected;
  ++stats_.disconnects;
  return Event::disconnected;
}

bool Session::write(std::size_t n) noexcept {
  last_io_ = link_.write_all({tx_.data(), n}, cfg_.write_timeout_ns);
  if (!last_io_.ok()) return false;
  ++stats_.commands_sent;
  return true;
}

Event Session::send_configuration(std::int64_t now) noexcept {
  // P first: a tracker in continuous output stops; one that is not answers
  // with a record per station, ignored like any record while configuring.
  bool ok = write(encode_poll(tx_)) && write(encode_format(true, tx_)) && write(encode_units(false, tx_)) &&
            write(encode_output_list(0, list_, tx_));
  if (ok && cfg_.rate_hz != 0) {
    const std::size_t n = encode_rate(cfg_.rate_hz, tx_);
    ok = n > 0 && write(n);
  }
  if (!ok) return drop(now);
  settle_until_ns_ = now + cfg_.settle_ns;
  return Event::none;
}

Event Session::start_output(std::int64_t now) noexcept {
  if (cfg_.mode == Mode::continuous && !write(encode_continuous(tx_))) return drop(now);
  state_ = State::streaming;
  last_record_ns_ = now;
  next_poll_ns_ = now;
  poll_outstanding_ = false;
  for (Station& s : stations_) {
    s = Station{};
    s.fresh = FreshnessWatch(cfg_.stale_after_ns);
  }
  return Event::configured;
}

Event Session::send_poll(std::int64_t now) noexcept {
  if (poll_outstanding_) {
    for (int s = 1; s <= kMaxStations; ++s) {
      if (expected(s) && !stations_[static_cast<std::size_t>(s - 1)].answered) {
        ++stats_.no_reply;
        break;
      }
    }
  }
  if (!write(encode_poll(tx_))) return drop(now);
  ++stats_.polls_sent;
  for (Station& s : stations_) s.answered = false;
  poll_outstanding_ = true;
  next_poll_ns_ += cfg_.poll_period_ns;
  if (next_poll_ns_ <= now) next_poll_ns_ = now + cfg_.poll_period_ns;  // behind: no burst of polls
  return Event::none;
}

bool Session::plausible(const Record& r) const noexcept {
  if (!r.has_quaternion || !r.has_position) return false;
  double n2 = 0, p2 = 0;
  for (const double v : r.quaternion_wxyz) n2 += v * v;
  for (const double v : r.position_m) p2 += v * v;
  if (!std::isfinite(n2) || !std::isfinite(p2)) return false;
  return std::fabs(std::sqrt(n2) - 1.0) <= cfg_.quaternion_tolerance && std::sqrt(p2) <= cfg_.max_range_m;
}

Event Session::handle(const Frame& f, std::int64_t now) noexcept {
  if (state_ == State::configuring) {
    if (!no_error(f.header.error)) {
      ++stats_.device_errors;
      device_error_ = f.header.error;
      error_command_ = f.header.command;
      (void)drop(now);
      return Event::rejected;
    }
    ++stats_.records_while_configuring;
    return Event::none;
  }
  if (state_ != State::streaming) return Event::none;
  last_record_ns_ = now;
  const ParseError e = parse_record(f, list_, record_);
  if (e == ParseError::device_error) {
    ++stats_.device_errors;
    device_error_ = f.header.error;
    error_command_ = f.header.command;
    return Event::none;
  }
  if (e != ParseError::ok) {
    ++stats_.parse_errors;
    return Event::none;
  }
  if (!expected(record_.station)) {
    ++stats_.other_stations;
    return Event::none;
  }
  if (!plausible(record_)) {
    ++stats_.implausible;
    return Event::none;
  }
  Station& st = stations_[static_cast<std::size_t>(record_.station - 1)];
  // The frame count runs at the tracker's rate (continuous mode; polled
  // records are not consecutive).
  const std::uint64_t missed = st.count.next(record_.frame_count);
  if (cfg_.mode == Mode::continuous) stats_.missed += missed;
  st.fresh.sample(now);
  st.answered = true;
  sample_.record = record_;
  sample_.t_ns = now;
  ++stats_.samples;
  reconnector_.succeeded();
  return Event::sample;
}

Event Session::timers(std::int64_t now) noexcept {
  if (state_ == State::configuring) return now >= settle_until_ns_ ? start_output(now) : Event::none;
  if (state_ != State::streaming) return Event::none;
  if (now - last_record_ns_ > cfg_.reconnect_after_ns) return drop(now);
  for (int s = 1; s <= kMaxStations; ++s) {
    Station& st = stations_[static_cast<std::size_t>(s - 1)];
    if (expected(s) && st.fresh.became_stale(now)) {
      ++stats_.stale_events;
      event_station_ = s;
      return Event::stale;
    }
  }
  if (cfg_.mode == Mode::polled && now >= next_poll_ns_) return send_poll(now);
  return Event::none;
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  std::int64_t now = clock_.now_ns();
  if (state_ == State::disconnected) {
    const Event c = connect_step(reconnector_, link_, clock_, now, timeout_ns, cfg_.write_timeout_ns, last_io_, stats_);
    if (c != Event::connected) return c;
    deframer_.reset();
    state_ = State::configuring;
    if (send_configuration(now) != Event::none) return Event::disconnected;
    return Event::connected;
  }
  // Records already buffered, then the timers, then the link.
  while (deframer_.next(frame_)) {
    const Event e = handle(frame_, clock_.now_ns());
    if (e != Event::none) return e;
  }
  if (const Event e = timers(now); e != Event::none) return e;
  std::int64_t wait = timeout_ns;
  if (state_ == State::configuring) wait = std::min(wait, settle_until_ns_ - now);
  if (state_ == State::streaming && cfg_.mode == Mode::polled) wait = std::min(wait, next_poll_ns_ - now);
  last_io_ = link_.read_some(rx_, std::max<std::int64_t>(wait, 0));
  now = clock_.now_ns();
  if (last_io_.ok()) {
    // The buffer holds two records: after next() ran dry, rx_ always fits.
    (void)deframer_.push({rx_.data(), last_io_.bytes});
    while (deframer_.next(frame_)) {
      const Event e = handle(frame_, now);
      if (e != Event::none) return e;
    }
  } else if (last_io_.status != hal::IoStatus::timeout) {
    return drop(now);
  }
  return timers(now);
}

}  // namespace sidestep::drivers::polhemus_liberty
