// sidestep hal: SocketCAN (PF_CAN, SOCK_RAW, CAN_RAW).
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "posix_io.hpp"
#include "sidestep/hal/can_bus.hpp"

namespace sidestep::hal {

static_assert(can_err::bus_off == CAN_ERR_BUSOFF && can_err::restarted == CAN_ERR_RESTARTED &&
              can_err::controller == CAN_ERR_CRTL && can_err::controller_rx_passive == CAN_ERR_CRTL_RX_PASSIVE &&
              can_err::controller_tx_warning == CAN_ERR_CRTL_TX_WARNING &&
              can_err::controller_active == CAN_ERR_CRTL_ACTIVE && kCanErrMask == CAN_ERR_MASK);

namespace {

void to_kernel(const CanFrame& f, canfd_frame& k) noexcept {
  k = {};
  k.can_id = f.id;
  if (f.extended) k.can_id |= CAN_EFF_FLAG;
  if (f.remote) k.can_id |= CAN_RTR_FLAG;
  k.len = f.size;
  if (f.fd) k.flags = static_cast<__u8>(CANFD_FDF | (f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
  if (!f.remote) std::memcpy(k.data, f.data.data(), f.size);
}

void from_kernel(const canfd_frame& k, bool fd, CanFrame& f) noexcept {
  f = {};
  f.error = (k.can_id & CAN_ERR_FLAG) != 0;
  f.extended = !f.error && (k.can_id & CAN_EFF_FLAG) != 0;
  f.remote = !f.error && !fd && (k.can_id & CAN_RTR_FLAG) != 0;
  f.id = k.can_id & (f.error ? CAN_ERR_MASK : f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  f.fd = fd;
  f.brs = fd && (k.flags & CANFD_BRS) != 0;
  f.esi = fd && (k.flags & CANFD_ESI) != 0;
  f.size = k.len;
  if (!f.remote) std::memcpy(f.data.data(), k.data, std::min<std::size_t>(k.len, sizeof k.data));
}

/// The kernel stamps a frame on CLOCK_REALTIME when it arrives; the bus
/// reports it on its own clock: now, less the frame's age on the wall
/// clock. A wall clock stepped back meanwhile gives age 0 (now); stepped
/// forward, an earlier time. A clock the caller moves has no age to take.
std::int64_t receive_time(const timespec* stamp, const Clock& clock) noexcept {
  const std::int64_t now = clock.now_ns();
  if (stamp == nullptr || !clock.can_wait()) return now;
  timespec wall{};
  ::clock_gettime(CLOCK_REALTIME, &wall);
  const std::int64_t age = (std::int64_t(wall.tv_sec) - std::int64_t(stamp->tv_sec)) * 1'000'000'000 +
                           (std::int64_t(wall.tv_nsec) - std::int64_t(stamp->tv_nsec));
  return age > 0 && age < now ? now - age : now;
}
}  // namespace

IoResult SocketCanBus::open(const char* interface_name) noexcept {
  close();
  if (interface_name == nullptr || std::strlen(interface_name) >= IFNAMSIZ) return {IoStatus::unreachable, 0, EINVAL};
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return detail::from_errno(errno);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, interface_name, IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int e = errno;
    ::close(fd);
    return {e == ENODEV ? IoStatus::unreachable : IoStatus::error, 0, e};
  }
  const int index = ifr.ifr_ifindex;
  bool fd_capable = false;
  if (::ioctl(fd, SIOCGIFMTU, &ifr) == 0 && ifr.ifr_mtu == static_cast<int>(CANFD_MTU)) {
    const int one = 1;
    fd_capable = ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) == 0;
  }
  const can_err_mask_t errors = CAN_ERR_MASK;
  const int one = 1;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &errors, sizeof errors) < 0 ||
      ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0 ||
      ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0) {
    const int e = errno;
    ::close(fd);
    return {IoStatus::error, 0, e};
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0) {
    const int e = errno;
    ::close(fd);
    return detail::from_errno(e);
  }
  fd_ = fd;
  fd_enabled_ = fd_capable;
  state_ = BusState::active;
  kernel_drops_ = 0;
  return {IoStatus::ok, 0, 0};
}

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

IoResult SocketCanBus::read(CanFrame& out, std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, 0};
  const std::int64_t deadline = clock_->now_ns() + std::max<std::int64_t>(timeout_ns, 0);
  for (;;) {
    canfd_frame k{};
    iovec iov{&k, sizeof k};
    alignas(cmsghdr) std::uint8_t control[CMSG_SPACE(sizeof(std::uint32_t)) + CMSG_SPACE(sizeof(timespec))];
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT);
    timespec stamp{};
    bool stamped = false;
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) return detail::from_errno(errno);
      short revents = 0;
      const int rc = detail::wait_fd(fd_, POLLIN, deadline, *clock_, revents);
      if (rc < 0) return detail::from_errno(errno);
      if (rc == 0) return {IoStatus::timeout, 0, 0};
      continue;
    }
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
        std::uint32_t drops = 0;
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        stats_.dropped += drops - kernel_drops_;  // the kernel's count only grows (mod 2^32)
        kernel_drops_ = drops;
      } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        std::memcpy(&stamp, CMSG_DATA(c), sizeof stamp);
        stamped = true;
      }
    }
    const bool fd = n == static_cast<ssize_t>(CANFD_MTU);
    if (!fd && n != static_cast<ssize_t>(CAN_MTU)) {
      ++stats_.invalid;
      continue;
    }
    from_kernel(k, fd, out);
    if (!valid_can_frame(out)) {
      ++stats_.invalid;
      continue;
    }
    out.t_ns = receive_time(stamped ? &stamp : nullptr, *clock_);
    account_received(out, state_, stats_);
    return {IoStatus::ok, 1, 0};
  }
}

IoResult SocketCanBus::write(const CanFrame& frame, std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, 0};
  if (!valid_can_frame(frame) || frame.error || (frame.fd && !fd_enabled_)) {
    ++stats_.rejected;
    return {IoStatus::error, 0, EINVAL};
  }
  canfd_frame k{};
  to_kernel(frame, k);
  const std::size_t size = frame.fd ? CANFD_MTU : CAN_MTU;
  const std::int64_t deadline = clock_->now_ns() + std::max<std::int64_t>(timeout_ns, 0);
  for (;;) {
    const ssize_t n = ::send(fd_, &k, size, MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(size)) {
      ++stats_.sent;
      return {IoStatus::ok, 1, 0};
    }
    if (n >= 0) return {IoStatus::error, 0, EIO};
    if (errno == EINTR) continue;
    // A full transmit queue is ENOBUFS on CAN (poll may not wait for it):
    // retried until the deadline, then a timeout.
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != ENOBUFS) {
      if (errno == EINVAL) ++stats_.rejected;
      return detail::from_errno(errno);
    }
    if (clock_->now_ns() >= deadline || !clock_->can_wait()) return {IoStatus::timeout, 0, errno};
    short revents = 0;
    if (detail::wait_fd(fd_, POLLOUT, std::min(deadline, clock_->now_ns() + 100'000), *clock_, revents) < 0) {
      return detail::from_errno(errno);
    }
  }
}

IoResult SocketCanBus::set_filters(std::span<const CanFilter> filters) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, 0};
  if (filters.size() > kMaxCanFilters) return {IoStatus::error, 0, EINVAL};
  std::array<can_filter, kMaxCanFilters> k{};
  for (std::size_t i = 0; i < filters.size(); ++i) {
    const CanFilter& f = filters[i];
    // The format bit is part of the match, and RTR frames pass as data frames do.
    k[i].can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0U);
    k[i].can_mask = (f.mask & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK)) | CAN_EFF_FLAG;
    if (f.invert) k[i].can_id |= CAN_INV_FILTER;
  }
  // No filters: the kernel's default, every frame.
  can_filter all{0, 0};
  const void* data = filters.empty() ? static_cast<const void*>(&all) : static_cast<const void*>(k.data());
  const auto bytes = static_cast<socklen_t>(sizeof(can_filter) * std::max<std::size_t>(filters.size(), 1));
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, data, bytes) < 0) return detail::from_errno(errno);
  return {IoStatus::ok, 0, 0};
}

}  // namespace sidestep::hal
