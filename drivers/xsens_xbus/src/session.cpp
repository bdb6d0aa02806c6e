#include "sidestep/drivers/xsens_xbus/session.hpp"

#include <algorithm>

#include "sidestep/drivers/stream_session.hpp"

namespace sidestep::drivers::xsens_xbus {

std::size_t default_outputs(std::uint16_t rate_hz, std::array<OutputConfigEntry, 8>& out) noexcept {
  constexpr std::uint16_t every = 0xFFFF;
  out = {};
  std::size_t n = 0;
  out[n++] = {xdi::packet_counter, every};
  out[n++] = {xdi::sample_time_fine, every};
  out[n++] = {xdi::quaternion, rate_hz};  // float32, ENU
  out[n++] = {xdi::acceleration, rate_hz};
  out[n++] = {xdi::rate_of_turn, rate_hz};
  out[n++] = {xdi::status_word, every};
  return n;
}

Session::Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept
    : cfg_(cfg),
      link_(link),
      clock_(clock),
      reconnector_(hal::Backoff(cfg.backoff_initial_ns, cfg.backoff_max_ns)),
      fresh_(cfg.stale_after_ns) {
  output_count_ = default_outputs(cfg.rate_hz, outputs_);
}

Event Session::drop(std::int64_t now) noexcept {
  reconnector_.failed(link_, now);
  state_ = State::disconnected;
  ++stats_.disconnects;
  return Event::disconnected;
}

Event Session::send_step(std::int64_t now) noexcept {
  if (sent_ && now < deadline_ns_) return Event::none;
  if (sends_ == cfg_.attempts) {
    ++stats_.reply_timeouts;
    (void)drop(now);
    return Event::reply_timeout;
  }
  std::size_t n = 0;
  switch (step_) {
    case Step::goto_config:
      n = encode_goto_config(tx_);
      break;
    case Step::req_did:
      n = encode_req_did(tx_);
      break;
    case Step::set_outputs:
      n = encode_set_output_configuration({outputs_.data(), output_count_}, tx_);
      break;
    case Step::goto_measurement:
      n = encode_goto_measurement(tx_);
      break;
    case Step::done:
      return Event::none;
  }
  last_io_ = link_.write_all({tx_.data(), n}, cfg_.reply_timeout_ns);
  if (!last_io_.ok()) return drop(now);
  if (sent_) ++stats_.resends;
  ++stats_.requests_sent;
  sent_ = true;
  ++sends_;
  deadline_ns_ = now + cfg_.reply_timeout_ns;
  return Event::none;
}

Event Session::handle(const Frame& f, std::int64_t now) noexcept {
  if (f.mid == mid::error) {
    (void)parse_error(f, device_error_);
    ++stats_.device_errors;
    (void)drop(now);
    return Event::rejected;
  }
  if (f.mid == mid::mtdata2) {
    if (state_ != State::streaming) {
      ++stats_.samples_while_configuring;
      return Event::none;
    }
    if (parse_mtdata2(f, sample_.data) != ParseError::ok) {
      ++stats_.parse_errors;
      return Event::none;
    }
    sample_.t_ns = now;
    if (sample_.data.has_packet_counter) {
      stats_.missed += counter_.next(sample_.data.packet_counter);
    }
    fresh_.sample(now);
    ++stats_.samples;
    reconnector_.succeeded();
    return Event::sample;
  }
  if (state_ != State::configuring) {
    ++stats_.other_frames;
    return Event::none;
  }
  const auto advance = [&](Step next) {
    step_ = next;
    sent_ = false;
    sends_ = 0;
  };
  switch (step_) {
    case Step::goto_config:
      if (f.mid != mid::goto_config_ack) break;
      advance(Step::req_did);
      return Event::none;
    case Step::req_did:
      if (f.mid != mid::device_id || parse_device_id(f, device_id_) != ParseError::ok) break;
      advance(Step::set_outputs);
      return Event::none;
    case Step::set_outputs: {
      OutputConfiguration ack;
      if (f.mid != mid::output_configuration || parse_output_configuration(f, ack) != ParseError::ok) break;
      bool same = ack.count == output_count_;
      for (std::size_t k = 0; same && k < ack.count; ++k) {
        same = ack.entries[k].xdi == outputs_[k].xdi && ack.entries[k].frequency == outputs_[k].frequency;
      }
      if (!same) ++stats_.output_mismatches;  // the device adjusted a rate: samples show what it sends
      advance(Step::goto_measurement);
      return Event::none;
    }
    case Step::goto_measurement:
      if (f.mid != mid::goto_measurement_ack) break;
      advance(Step::done);
      state_ = State::streaming;
      stream_start_ns_ = now;
      fresh_.reset();
      counter_.reset();
      return Event::configured;
    case Step::done:
      break;
  }
  ++stats_.other_frames;
  return Event::none;
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  std::int64_t now = clock_.now_ns();
  if (state_ == State::disconnected) {
    const Event c = connect_step(reconnector_, link_, clock_, now, timeout_ns, cfg_.reply_timeout_ns, last_io_, stats_);
    if (c != Event::connected) return c;
    deframer_.reset();
    state_ = State::configuring;
    step_ = Step::goto_config;
    sent_ = false;
    sends_ = 0;
    return Event::connected;
  }
  if (state_ == State::configuring) {
    const Event e = send_step(now);
    if (e != Event::none) return e;
  }
  // Frames already buffered first, then the link.
  for (;;) {
    while (deframer_.next(frame_)) {
      const Event e = handle(frame_, clock_.now_ns());
      if (e != Event::none) return e;
      if (state_ == State::configuring) {
        const Event s = send_step(clock_.now_ns());
        if (s != Event::none) return s;
      }
    }
    now = clock_.now_ns();
    std::int64_t wait = timeout_ns;
    if (state_ == State::configuring) wait = std::min(wait, std::max<std::int64_t>(deadline_ns_ - now, 0));
    last_io_ = link_.read_some(rx_, wait);
    now = clock_.now_ns();
    if (last_io_.ok()) {
      std::size_t off = 0;
      while (off < last_io_.bytes) {
        off += deframer_.push({rx_.data() + off, last_io_.bytes - off});
        Frame& f = frame_;
        while (deframer_.next(f)) {
          const Event e = handle(f, clock_.now_ns());
          if (e != Event::none) {
            // Bytes not yet pushed stay for the next poll.
            if (off < last_io_.bytes) (void)deframer_.push({rx_.data() + off, last_io_.bytes - off});
            return e;
          }
        }
      }
      continue;
    }
    if (last_io_.status != hal::IoStatus::timeout) return drop(now);
    break;
  }
  if (state_ == State::streaming) {
    const std::int64_t since = now - (fresh_.last_ns() >= 0 ? fresh_.last_ns() : stream_start_ns_);
    if (since > cfg_.reconnect_after_ns) return drop(now);
    if (fresh_.became_stale(now)) {
      ++stats_.stale_events;
      return Event::stale;
    }
  }
  if (state_ == State::configuring) return send_step(now);
  return Event::none;
}

}  // namespace sidestep::drivers::xsens_xbus
