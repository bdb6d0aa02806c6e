// sidestep hal, internal: what the POSIX stream and datagram
// implementations share (waiting on a descriptor on a Clock, errno to
// IoResult).
#pragma once

#include <poll.h>

#include <cerrno>
#include <cstdint>

#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::hal::detail {

/// poll() for `events` until `deadline_ns` on `clock`; restarts after
/// signals. Returns >0 ready, 0 timeout, <0 error (errno set). On a clock
/// that cannot wait (ManualClock) it only checks readiness: the deadline is
/// in the owner's time, and the owner calls again after moving it.
inline int wait_fd(int fd, short events, std::int64_t deadline_ns, const Clock& clock, short& revents) noexcept {
  for (;;) {
    const std::int64_t left = deadline_ns - clock.now_ns();
    const int ms = left <= 0 || !clock.can_wait() ? 0 : static_cast<int>((left + 999'999) / 1'000'000);
    pollfd p{fd, events, 0};
    const int rc = ::poll(&p, 1, ms);
    if (rc < 0 && errno == EINTR) continue;
    revents = p.revents;
    if (rc != 0 || ms == 0) return rc;
    // poll's ms rounding woke us early: wait the rest.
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
