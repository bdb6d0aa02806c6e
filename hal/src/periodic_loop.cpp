#include "sidestep/hal/periodic_loop.hpp"

#include <algorithm>

namespace sidestep::hal {

CycleEvent DatagramCycleSource::wait_cycle(std::int64_t deadline_ns) noexcept {
  // A datagram too large for the buffer is dropped and counted by the link
  // (oversize) and returns no bytes: wait on until the deadline.
  for (;;) {
    const std::int64_t left = std::max<std::int64_t>(0, deadline_ns - clock_.now_ns());
    const IoResult r = link_.receive(buf_, left, received_ns_);
    if (r.ok() && r.bytes > 0) {
      size_ = r.bytes;
      return CycleEvent::arrived;
    }
    if (r.status == IoStatus::timeout || (r.ok() && left == 0)) return CycleEvent::timeout;
    if (!r.ok()) {
      last_error_ = r.status;
      return CycleEvent::error;
    }
  }
}

bool PeriodicLoop::start(std::int64_t start_ns) noexcept {
  if (!config_.valid()) return false;
  started_ = true;
  deadline_ns_ = start_ns;
  last_cycle_ns_ = start_ns;
  cycle_ = 0;
  stats_ = {};
  last_kick_ns_.store(start_ns, std::memory_order_release);
  return true;
}

void PeriodicLoop::begin_cycle(Tick& t) noexcept {
  t.cycle = ++cycle_;
  t.interval_ns = t.woke_ns - last_cycle_ns_;
  last_cycle_ns_ = t.woke_ns;
  ++stats_.cycles;
  stats_.max_lateness_ns = std::max(stats_.max_lateness_ns, t.lateness_ns);
  last_kick_ns_.store(t.woke_ns, std::memory_order_release);
}

Tick PeriodicLoop::wait() noexcept {
  if (!started_ || !config_.valid()) {
    ++stats_.errors;
    Tick t;
    t.woke_ns = clock_.now_ns();
    return t;
  }
  return source_ == nullptr ? wait_timer() : wait_source();
}

Tick PeriodicLoop::wait_timer() noexcept {
  const std::int64_t period = config_.period_ns;
  std::int64_t due = deadline_ns_ + period;
  Tick t;
  std::int64_t now = clock_.now_ns();
  if (now >= due + period) {
    // The work ran past the next deadline and beyond: skip the whole periods
    // that passed (no burst of catch-up cycles) and stay on the grid.
    t.skipped = static_cast<std::uint64_t>((now - due) / period);
    due += static_cast<std::int64_t>(t.skipped) * period;
    t.status = TickStatus::overrun;
    ++stats_.overruns;
    stats_.skipped_periods += t.skipped;
  } else if (now < due) {
    if (wait_ != nullptr) {
      wait_->wait_until(due);
    } else {
      clock_.sleep_until_ns(due);
    }
    now = clock_.now_ns();
    t.status = TickStatus::on_time;
  } else {
    t.status = TickStatus::overrun;  // past this deadline, not yet the next
    ++stats_.overruns;
  }
  deadline_ns_ = due;
  t.deadline_ns = due;
  t.woke_ns = now;
  t.lateness_ns = now - due;
  if (t.status == TickStatus::on_time && t.lateness_ns > config_.watchdog_ns) {
    t.status = TickStatus::watchdog;
    ++stats_.watchdog_trips;
  }
  begin_cycle(t);
  return t;
}

Tick PeriodicLoop::wait_source() noexcept {
  const std::int64_t period = config_.period_ns;
  const std::int64_t expected = deadline_ns_ + period;
  Tick t;
  t.deadline_ns = expected;
  const bool late_call = clock_.now_ns() > expected;
  const CycleEvent ev = source_->wait_cycle(expected + config_.watchdog_ns);
  const std::int64_t now = clock_.now_ns();
  t.woke_ns = now;
  t.lateness_ns = now - expected;
  if (ev == CycleEvent::timeout) {
    t.status = TickStatus::timeout;
    t.cycle = cycle_;
    ++stats_.timeouts;
    // The next wait gives the source another period + watchdog from now.
    deadline_ns_ = now;
    return t;
  }
  if (ev == CycleEvent::error) {
    t.status = TickStatus::error;
    t.cycle = cycle_;
    ++stats_.errors;
    return t;
  }
  deadline_ns_ = now;
  if (t.lateness_ns >= period) {
    t.skipped = static_cast<std::uint64_t>(t.lateness_ns / period);
    stats_.skipped_periods += t.skipped;
  }
  if (late_call) {
    t.status = TickStatus::overrun;  // the work took longer than the source's period
    ++stats_.overruns;
  } else {
    t.status = TickStatus::on_time;
  }
  begin_cycle(t);
  return t;
}

bool PeriodicLoop::watchdog_expired(std::int64_t now_ns) const noexcept {
  if (!started_) return false;
  return now_ns - last_kick_ns_.load(std::memory_order_acquire) > config_.period_ns + config_.watchdog_ns;
}

const char* to_string(TickStatus status) noexcept {
  switch (status) {
    case TickStatus::on_time:
      return "on_time";
    case TickStatus::overrun:
      return "overrun";
    case TickStatus::watchdog:
      return "watchdog";
    case TickStatus::timeout:
      return "timeout";
    case TickStatus::error:
      return "error";
  }
  return "?";
}

}  // namespace sidestep::hal
