#include "sidestep/drivers/sick_tim/session.hpp"

#include <cstdio>
#include <cstring>

#include "sidestep/drivers/hex.hpp"

namespace sidestep::drivers::sick_tim {

namespace {

/// The first value of a reply: CoLa B its first byte, CoLa A its first hex
/// token. -1 when the reply carries none.
long first_value(Cola c, std::span<const std::uint8_t> args) noexcept {
  if (args.empty()) return -1;
  if (c == Cola::b) return args[0];
  std::size_t n = 0;
  while (n < args.size() && args[n] != ' ') ++n;
  std::uint32_t v = 0;
  if (!parse_hex(std::string_view(reinterpret_cast<const char*>(args.data()), n), v)) return -1;
  return long(v);
}

}  // namespace

const char* to_string(State s) noexcept {
  switch (s) {
    case State::disconnected:
      return "disconnected";
    case State::configuring:
      return "configuring";
    case State::streaming:
      return "streaming";
    case State::stopped:
      return "stopped";
  }
  return "?";
}

Session::Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept
    : cfg_(cfg),
      link_(link),
      clock_(clock),
      reconnector_(hal::Backoff(cfg.backoff_initial_ns, cfg.backoff_max_ns)),
      fresh_(cfg.stale_after_ns),
      deframer_(cfg.cola) {
  const std::uint32_t cola_b = cfg.cola == Cola::b ? 1u : 0u;
  steps_[nsteps_++] = {
      "sMN SetAccessMode", "sAN", "SetAccessMode", {Arg{cfg.access_level, 1}, Arg{cfg.password, 4}}, 2, 1};
  steps_[nsteps_++] = {"sWN EIHstCola", "sWA", "EIHstCola", {Arg{cola_b, 1}, Arg{0, 0}}, 1, -1};
  steps_[nsteps_++] = {"sMN LMCstartmeas", "sAN", "LMCstartmeas", {}, 0, 0};
  steps_[nsteps_++] = {"sMN Run", "sAN", "Run", {}, 0, 1};
  if (cfg.stream) steps_[nsteps_++] = {"sEN LMDscandata", "sEA", "LMDscandata", {Arg{1, 1}, Arg{0, 0}}, 1, 1};
}

void Session::set_error(const char* a, const char* b) noexcept {
  std::snprintf(last_error_.data(), last_error_.size(), "%s%s", a, b);
}

bool Session::send(const Step& s) noexcept {
  const std::size_t n = encode_command(cfg_.cola, s.command, std::span<const Arg>(s.args.data(), s.nargs), tx_);
  if (n == 0) return false;
  last_io_ = link_.write_all(std::span<const std::uint8_t>(tx_.data(), n), cfg_.reply_timeout_ns);
  return last_io_.ok();
}

Event Session::drop(const char* why, std::int64_t now) noexcept {
  reconnector_.failed(link_, now);
  deframer_.reset();
  rx_off_ = rx_len_ = 0;
  state_ = State::disconnected;
  ++stats_.disconnects;
  set_error(why);
  return Event::disconnected;
}

Event Session::try_connect(std::int64_t now) noexcept {
  ++stats_.connect_attempts;
  last_io_ = reconnector_.attempt(link_, now, cfg_.connect_timeout_ns);  // schedules the next attempt on failure
  if (!last_io_.ok()) {
    set_error("connect: ", hal::to_string(last_io_.status));
    return Event::connect_failed;
  }
  ++stats_.connects;
  deframer_.reset();
  rx_off_ = rx_len_ = 0;
  state_ = State::configuring;
  step_ = 0;
  step_sent_ = false;
  counter_.reset();
  stream_start_ns_ = now;
  return Event::connected;
}

Event Session::next_step(std::int64_t now) noexcept {
  if (step_ >= nsteps_) {
    state_ = State::streaming;
    stream_start_ns_ = now;
    reconnector_.succeeded();  // the scanner answered: the link is good
    return Event::configured;
  }
  if (!step_sent_) {
    if (!send(steps_[step_])) return drop("send failed during start-up", now);
    step_sent_ = true;
    step_deadline_ns_ = now + cfg_.reply_timeout_ns;
    return Event::none;
  }
  if (now >= step_deadline_ns_) {
    ++stats_.reply_timeouts;
    set_error("no reply to ", steps_[step_].command);
    ++step_;
    step_sent_ = false;
    return Event::reply_timeout;
  }
  return Event::none;
}

Event Session::handle_frame(std::span<const std::uint8_t> payload, std::int64_t now) noexcept {
  Telegram t;
  if (!split_telegram(payload, t)) {
    ++stats_.other_telegrams;
    return Event::none;
  }
  if (t.name == "LMDscandata" && (t.type == "sSN" || t.type == "sRA")) {
    const ParseError pe = parse_lmdscandata(deframer_.cola(), payload, work_);
    if (pe != ParseError::ok) {
      last_parse_ = pe;
      ++stats_.parse_errors;
      return Event::none;
    }
    std::memcpy(static_cast<void*>(&scan_), &work_, sizeof(Scan));
    stats_.scans_missed += counter_.next(scan_.scan_counter);
    fresh_.sample(now);
    ++stats_.scans;
    return Event::sample;
  }
  if (state_ == State::configuring && step_sent_ && step_ < nsteps_) {
    const Step& s = steps_[step_];
    if (t.type == "sFA") {
      ++stats_.rejected;
      char msg[96];
      std::snprintf(msg, sizeof msg, "%s: the scanner answered with an error (sFA)", s.command);
      (void)drop(msg, now);
      return Event::rejected;
    }
    if (t.type == s.reply_type && t.name == s.reply_name) {
      const long v = first_value(deframer_.cola(), t.args);
      if (s.expect >= 0 && v != s.expect) {
        ++stats_.rejected;
        char msg[96];
        std::snprintf(msg, sizeof msg, "%s: the scanner answered %ld, expected %d%s", s.command, v, s.expect,
                      step_ == 0 ? " (wrong password or access level?)" : "");
        (void)drop(msg, now);
        return Event::rejected;
      }
      ++step_;
      step_sent_ = false;
      return Event::none;
    }
  }
  ++stats_.other_telegrams;
  return Event::none;
}

Event Session::poll(std::int64_t timeout_ns) noexcept {
  const std::int64_t t0 = clock_.now_ns();
  const std::int64_t deadline = t0 + (timeout_ns > 0 ? timeout_ns : 0);
  bool did_read = false;
  for (;;) {
    std::int64_t now = clock_.now_ns();
    if (state_ == State::stopped) return Event::none;
    if (state_ == State::disconnected) {
      if (reconnector_.due(now)) return try_connect(now);
      const std::int64_t until = reconnector_.next_attempt_ns() < deadline ? reconnector_.next_attempt_ns() : deadline;
      if (until <= now) return Event::none;
      if (!clock_.can_wait()) return Event::none;  // a clock its owner moves: called again later
      clock_.sleep_until_ns(until);
      continue;
    }
    // Frames already buffered come first, then bytes of the last read
    // that did not fit the deframer yet.
    for (;;) {
      std::span<const std::uint8_t> payload;
      bool any = false;
      while (deframer_.next(payload)) {
        any = true;
        const Event e = handle_frame(payload, now);
        if (e != Event::none) return e;
        if (state_ == State::disconnected) break;
      }
      if (state_ == State::disconnected) break;
      if (rx_off_ < rx_len_) {
        rx_off_ += deframer_.push(std::span<const std::uint8_t>(rx_.data() + rx_off_, rx_len_ - rx_off_));
        continue;
      }
      if (!any) break;
    }
    if (state_ == State::disconnected) continue;
    if (state_ == State::configuring) {
      const Event e = next_step(now);
      if (e != Event::none) return e;
    }
    if (fresh_.became_stale(now)) {
      ++stats_.stale_events;
      return Event::stale;
    }
    if (state_ == State::streaming && cfg_.stream) {
      const std::int64_t since = fresh_.last_ns() > stream_start_ns_ ? fresh_.last_ns() : stream_start_ns_;
      if (now - since > cfg_.reconnect_after_ns) {
        ++stats_.stall_reconnects;
        return drop("no scan within reconnect_after_ns: reconnecting", now);
      }
    }
    // Past the deadline: done, once at least one read has been tried (so
    // that poll(0) takes what has arrived).
    if (now >= deadline && did_read) return Event::none;
    std::int64_t wait = deadline - now;
    if (state_ == State::configuring && step_sent_ && step_deadline_ns_ - now < wait) wait = step_deadline_ns_ - now;
    if (const std::int64_t to_stale = fresh_.until_stale_ns(now); to_stale > 0 && to_stale < wait) wait = to_stale;
    if (wait < 0) wait = 0;
    const hal::IoResult r = link_.read_some(rx_, wait);
    did_read = true;
    if (r.ok()) {
      rx_off_ = 0;
      rx_len_ = r.bytes;
      continue;
    }
    if (r.status == hal::IoStatus::timeout) {
      if (!clock_.can_wait()) return Event::none;  // a clock its owner moves: called again later
      continue;
    }
    last_io_ = r;
    return drop(r.status == hal::IoStatus::closed ? "the scanner closed the connection" : "read error", now);
  }
}

bool Session::request_scan() noexcept {
  if (state_ != State::streaming) return false;
  const std::size_t n = encode_command(cfg_.cola, "sRN LMDscandata", {}, tx_);
  last_io_ = link_.write_all(std::span<const std::uint8_t>(tx_.data(), n), cfg_.reply_timeout_ns);
  return last_io_.ok();
}

void Session::stop() noexcept {
  if (state_ == State::configuring || state_ == State::streaming) {
    const Arg stream_off{0, 1};
    const std::size_t n = encode_command(cfg_.cola, "sEN LMDscandata", std::span<const Arg>(&stream_off, 1), tx_);
    if (link_.write_all(std::span<const std::uint8_t>(tx_.data(), n), cfg_.reply_timeout_ns).ok()) {
      const std::int64_t deadline = clock_.now_ns() + cfg_.reply_timeout_ns;
      bool acked = false;
      while (!acked && clock_.now_ns() < deadline) {
        const hal::IoResult r = link_.read_some(rx_, deadline - clock_.now_ns());
        if (!r.ok()) break;
        std::size_t off = 0;
        while (off < r.bytes) {
          off += deframer_.push(std::span<const std::uint8_t>(rx_.data() + off, r.bytes - off));
          std::span<const std::uint8_t> p;
          while (deframer_.next(p)) {
            Telegram t;
            if (split_telegram(p, t) && t.type == "sEA" && t.name == "LMDscandata") acked = true;
          }
        }
      }
    }
  }
  link_.close_gracefully(cfg_.reply_timeout_ns);
  state_ = State::stopped;
}

}  // namespace sidestep::drivers::sick_tim
