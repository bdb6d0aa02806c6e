// sidestep hal, internal: what the POSIX stream and datagram
// implementations share (waiting on a descriptor on a Clock, errno to
// IoResult).
#pragma once

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cstdint>

#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::hal::detail {

/// ppoll() for `events` until `deadline_ns` on `clock` (nanosecond
/// timeouts: a 1 ms cycle cannot afford poll's millisecond rounding);
/// restarts after signals. Returns >0 ready, 0 timeout, <0 error (errno
/// set). On a clock that cannot wait (ManualClock) it only checks
/// readiness: the deadline is in the owner's time, and the owner calls
/// again after moving it.
inline int wait_fd(int fd, short events, std::int64_t deadline_ns, const Clock& clock, short& revents) noexcept {
  for (;;) {
    const std::int64_t left = deadline_ns - clock.now_ns();
    const std::int64_t wait = left <= 0 || !clock.can_wait() ? 0 : left;
    const timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    pollfd p{fd, events, 0};
    const int rc = ::ppoll(&p, 1, &ts, nullptr);
    if (rc < 0 && errno == EINTR) continue;
    revents = p.revents;
    if (rc != 0 || wait == 0) return rc;
    // The clock seam may run apart from the kernel's timeout clock: wait the rest.
  }
}

inline IoResult from_errno(int e) noexcept {
  switch (e) {
    case EPIPE:
    case ECONNRESET:
    case ENOTCONN:
      return {IoStatus::closed, 0, e};
    case ECONNREFUSED:
      return {IoStatus::refused, 0, e};
    case ENETUNREACH:
    case EHOSTUNREACH:
    case EADDRNOTAVAIL:
      return {IoStatus::unreachable, 0, e};
    case ETIMEDOUT:
      return {IoStatus::timeout, 0, e};
    default:
      return {IoStatus::error, 0, e};
  }
}

}  // namespace sidestep::hal::detail
