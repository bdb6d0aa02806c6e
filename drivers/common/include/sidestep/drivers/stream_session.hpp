// sidestep drivers: what the stream sessions (the SICK scanner, the Xsens
// Xbus, the Polhemus Liberty: their poll() returns a LinkEvent) share.
//
// connect_step(): a disconnected session's poll, the reconnector's attempt
// when due, counted in the session's stats.
//
// pump_stream(): one pump loop for a stream session. It polls, hands every sample to the caller, and ends on the
// first of: stop() (a signal), `count` samples taken, the device refusing
// its configuration (rejected), a connection that cannot be made
// (connect_failed), or no sample in time: `no_sample_configured_ns` after
// the device was configured, `no_sample_configuring_ns` after the start
// while it is still configuring. The other events (disconnected, stale,
// reply_timeout) go to the caller's `on_warning` and the pump goes on; the
// session reconnects by itself. Time is the session's clock.
#pragma once

#include <cstdint>

#include "sidestep/drivers/link_state.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers {

/// A disconnected session's poll: none (no attempt was due; it waited at
/// most `poll_timeout_ns`), connect_failed (`last_io` says why), or
/// connected: the stream is open and the session configures its device.
/// `stats` counts connect_attempts and connects.
template <typename Stats>
[[nodiscard]] LinkEvent connect_step(hal::Reconnector& reconnector, hal::ByteStream& link, const hal::Clock& clock,
                                     std::int64_t now_ns, std::int64_t poll_timeout_ns, std::int64_t open_timeout_ns,
                                     hal::IoResult& last_io, Stats& stats) noexcept {
  const auto r = reconnector.poll(link, clock, now_ns, poll_timeout_ns, open_timeout_ns, last_io);
  if (r == hal::Reconnector::Poll::waiting) return LinkEvent::none;
  ++stats.connect_attempts;
  if (r == hal::Reconnector::Poll::failed) return LinkEvent::connect_failed;
  ++stats.connects;
  return LinkEvent::connected;
}

enum class PumpEnd : std::uint8_t {
  stopped,         ///< stop() said so
  count_reached,   ///< `count` samples were taken
  refused,         ///< the device answered its configuration with an error
  cannot_connect,  ///< a connection attempt failed
  no_sample,       ///< nothing came in time (see the header comment)
};

struct PumpLimits {
  int count = 0;  ///< samples to take; 0: until stopped
  std::int64_t poll_timeout_ns = 50'000'000;
  std::int64_t no_sample_configured_ns = 1'000'000'000;
  std::int64_t no_sample_configuring_ns = 1'000'000'000;
};

struct PumpResult {
  PumpEnd end = PumpEnd::stopped;
  int samples = 0;
  std::int64_t configured_at_ns = -1;  ///< when the device was first configured (-1: never)
};

/// `on_sample()` and `on_warning(LinkEvent)` are called for the events;
/// `stop()` is asked after every poll.
template <typename Session, typename OnSample, typename OnWarning, typename Stop>
[[nodiscard]] PumpResult pump_stream(Session& session, const hal::Clock& clock, const PumpLimits& lim,
                                     OnSample&& on_sample, OnWarning&& on_warning, Stop&& stop) {
  PumpResult r;
  const std::int64_t start = clock.now_ns();
  for (;;) {
    if (stop()) return r;
    if (lim.count > 0 && r.samples >= lim.count) {
      r.end = PumpEnd::count_reached;
      return r;
    }
    const LinkEvent e = session.poll(lim.poll_timeout_ns);
    switch (e) {
      case LinkEvent::rejected:
        r.end = PumpEnd::refused;
        return r;
      case LinkEvent::connect_failed:
        r.end = PumpEnd::cannot_connect;
        return r;
      case LinkEvent::configured:
        if (r.configured_at_ns < 0) r.configured_at_ns = clock.now_ns();
        break;
      case LinkEvent::sample:
        on_sample();
        ++r.samples;
        break;
      case LinkEvent::disconnected:
      case LinkEvent::stale:
      case LinkEvent::reply_timeout:
        on_warning(e);
        break;
      case LinkEvent::none:
      case LinkEvent::connected:
        break;
    }
    const bool configured = r.configured_at_ns >= 0;
    const std::int64_t since = configured ? r.configured_at_ns : start;
    const std::int64_t limit = configured ? lim.no_sample_configured_ns : lim.no_sample_configuring_ns;
    if (r.samples == 0 && clock.now_ns() - since > limit) {
      r.end = PumpEnd::no_sample;
      return r;
    }
  }
}

}  // namespace sidestep::drivers
