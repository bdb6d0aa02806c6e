#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

#include "posix_io.hpp"
#include "sidestep/hal/udp.hpp"

namespace sidestep::hal {

namespace {

bool parse_ipv4(const char* text, std::uint16_t port, sockaddr_in& out) noexcept {
  out = {};
  out.sin_family = AF_INET;
  out.sin_port = htons(port);
  return text != nullptr && ::inet_pton(AF_INET, text, &out.sin_addr) == 1;
}

/// Takes one queued ICMP error off the socket's error queue (IP_RECVERR
/// keeps them there, and poll keeps reporting POLLERR until it is read).
void drain_error_queue(int fd) noexcept {
  std::uint8_t control[256];
  std::uint8_t payload[64];
  for (int i = 0; i < 8; ++i) {
    iovec iov{payload, sizeof payload};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    if (::recvmsg(fd, &m, MSG_ERRQUEUE | MSG_DONTWAIT) < 0) return;
  }
}

}  // namespace

IoResult UdpLink::open(const UdpConfig& cfg) noexcept {
  close();
  sockaddr_in local{};
  if (!parse_ipv4(cfg.local_address, cfg.local_port, local) || !parse_ipv4(cfg.peer_address, cfg.peer_port, peer_)) {
    return {IoStatus::unreachable, 0, EINVAL};
  }
  peer_port_known_ = cfg.peer_port != 0;
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return detail::from_errno(errno);
  int one = 1;
  (void)::setsockopt(fd, IPPROTO_IP, IP_RECVERR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&local), sizeof local) < 0) {
    const int e = errno;
    ::close(fd);
    return detail::from_errno(e);
  }
  socklen_t len = sizeof local;
  (void)::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &len);
  local_port_ = ntohs(local.sin_port);
  fd_ = fd;
  return {IoStatus::ok, 0, 0};
}

void UdpLink::close() noexcept {
  if (fd_ >= 0) {
    (void)::close(fd_);
    fd_ = -1;
  }
}

std::uint16_t UdpLink::peer_port() const noexcept { return peer_port_known_ ? ntohs(peer_.sin_port) : 0; }

bool UdpLink::peer_error(int e) noexcept {
  if (e != ECONNREFUSED && e != EHOSTUNREACH && e != ENETUNREACH) return false;
  ++stats_.peer_errors;
  drain_error_queue(fd_);
  return true;
}

IoResult UdpLink::receive(std::span<std::uint8_t> buf, std::int64_t timeout_ns, std::int64_t& t_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, EBADF};
  const std::int64_t deadline = clock_->now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  for (;;) {
    sockaddr_in from{};
    socklen_t from_len = sizeof from;
    // MSG_TRUNC: the datagram's real size, so that an oversize one is seen.
    const ssize_t n = ::recvfrom(fd_, buf.data(), buf.size(), MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n >= 0) {
      const bool same_host = from.sin_family == AF_INET && from.sin_addr.s_addr == peer_.sin_addr.s_addr;
      const bool same_port = !peer_port_known_ || from.sin_port == peer_.sin_port;
      if (!same_host || !same_port) {
        ++stats_.wrong_source;
        continue;
      }
      if (static_cast<std::size_t>(n) > buf.size()) {
        ++stats_.oversize;
        continue;
      }
      if (!peer_port_known_) {
        peer_.sin_port = from.sin_port;
        peer_port_known_ = true;
      }
      ++stats_.received;
      t_ns = clock_->now_ns();
      return {IoStatus::ok, static_cast<std::size_t>(n), 0};
    }
    const int e = errno;
    if (e == EINTR) continue;
    if (peer_error(e)) return detail::from_errno(e);
    if (e != EAGAIN && e != EWOULDBLOCK) return detail::from_errno(e);
    short rev = 0;
    const int rc = detail::wait_fd(fd_, POLLIN, deadline, *clock_, rev);
    if (rc < 0) return detail::from_errno(errno);
    if (rc == 0) return {IoStatus::timeout, 0, 0};
  }
}

IoResult UdpLink::send(std::span<const std::uint8_t> datagram) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, EBADF};
  if (!peer_port_known_) return {IoStatus::not_open, 0, EDESTADDRREQ};
  for (;;) {
    const ssize_t n = ::sendto(fd_, datagram.data(), datagram.size(), MSG_NOSIGNAL,
                               reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_);
    if (n >= 0) {
      ++stats_.sent;
      return {IoStatus::ok, static_cast<std::size_t>(n), 0};
    }
    const int e = errno;
    if (e == EINTR) continue;
    (void)peer_error(e);
    // EAGAIN: the socket's send buffer is full; a datagram link does not
    // wait for room (the next cycle sends a newer one).
    return e == EAGAIN || e == EWOULDBLOCK ? IoResult{IoStatus::timeout, 0, e} : detail::from_errno(e);
  }
}

}  // namespace sidestep::hal
