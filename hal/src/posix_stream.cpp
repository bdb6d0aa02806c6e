#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "posix_io.hpp"
#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::hal {

namespace {
using detail::from_errno;
using detail::wait_fd;

void set_nonblocking(int fd) noexcept {
  const int fl = ::fcntl(fd, F_GETFL, 0);
  if (fl >= 0) (void)::fcntl(fd, F_SETFL, fl | O_NONBLOCK);
  (void)::fcntl(fd, F_SETFD, FD_CLOEXEC);
}

speed_t baud_constant(int baud) noexcept {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 921600:
      return B921600;
    default:
      return B0;
  }
}

}  // namespace

const char* to_string(IoStatus s) noexcept {
  switch (s) {
    case IoStatus::ok:
      return "ok";
    case IoStatus::timeout:
      return "timeout";
    case IoStatus::closed:
      return "closed by peer";
    case IoStatus::not_open:
      return "not open";
    case IoStatus::refused:
      return "connection refused";
    case IoStatus::unreachable:
      return "unreachable";
    case IoStatus::error:
      return "system error";
  }
  return "?";
}

void FdStream::adopt(int fd) noexcept {
  close();
  fd_ = fd;
  if (fd_ >= 0) set_nonblocking(fd_);
}

void FdStream::close() noexcept {
  if (fd_ >= 0) {
    (void)::close(fd_);
    fd_ = -1;
  }
}

IoResult FdStream::read_some(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, EBADF};
  if (buf.empty()) return {IoStatus::ok, 0, 0};
  const std::int64_t deadline = clock().now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  for (;;) {
    const ssize_t n = ::read(fd_, buf.data(), buf.size());
    if (n > 0) return {IoStatus::ok, static_cast<std::size_t>(n), 0};
    if (n == 0) return {IoStatus::closed, 0, 0};
    if (errno == EINTR) continue;
    // A pty whose other side closed reports EIO: that is an end of stream.
    if (errno == EIO) return {IoStatus::closed, 0, EIO};
    if (errno != EAGAIN && errno != EWOULDBLOCK) return from_errno(errno);
    short rev = 0;
    const int rc = wait_fd(fd_, POLLIN, deadline, clock(), rev);
    if (rc < 0) return from_errno(errno);
    if (rc == 0) return {IoStatus::timeout, 0, 0};
    // POLLHUP/POLLERR: the next read() reports what happened.
  }
}

IoResult FdStream::write_all(std::span<const std::uint8_t> data, std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, EBADF};
  const std::int64_t deadline = clock().now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  std::size_t done = 0;
  while (done < data.size()) {
    // MSG_NOSIGNAL where it is a socket; write() for ttys and pipes.
    ssize_t n = ::send(fd_, data.data() + done, data.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd_, data.data() + done, data.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      IoResult r = from_errno(errno);
      r.bytes = done;
      return r;
    }
    short rev = 0;
    const int rc = wait_fd(fd_, POLLOUT, deadline, clock(), rev);
    if (rc < 0) {
      IoResult r = from_errno(errno);
      r.bytes = done;
      return r;
    }
    if (rc == 0) return {IoStatus::timeout, done, 0};
    if (rev & (POLLERR | POLLHUP)) {
      if (!(rev & POLLOUT)) return {IoStatus::closed, done, 0};
    }
  }
  return {IoStatus::ok, done, 0};
}

IoResult TcpClient::connect(const char* host, std::uint16_t port, std::int64_t timeout_ns) noexcept {
  close();
  const std::int64_t deadline = clock().now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  char service[8];
  std::snprintf(service, sizeof service, "%u", static_cast<unsigned>(port));
  if (::getaddrinfo(host, service, &hints, &res) != 0 || res == nullptr) {
    return {IoStatus::unreachable, 0, 0};
  }
  const int fd = ::socket(res->ai_family, res->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, res->ai_protocol);
  if (fd < 0) {
    ::freeaddrinfo(res);
    return from_errno(errno);
  }
  int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  ::freeaddrinfo(res);
  if (rc < 0 && errno != EINPROGRESS) {
    const int e = errno;
    ::close(fd);
    return from_errno(e);
  }
  if (rc < 0) {
    short rev = 0;
    rc = wait_fd(fd, POLLOUT, deadline, clock(), rev);
    if (rc <= 0) {
      const int e = rc < 0 ? errno : ETIMEDOUT;
      ::close(fd);
      return rc == 0 ? IoResult{IoStatus::timeout, 0, e} : from_errno(e);
    }
    int err = 0;
    socklen_t len = sizeof err;
    (void)::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) {
      ::close(fd);
      return from_errno(err);
    }
  }
  int one = 1;
  (void)::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  adopt(fd);
  return {IoStatus::ok, 0, 0};
}

void FdStream::close_gracefully(std::int64_t timeout_ns) noexcept {
  if (!is_open()) return;
  if (::shutdown(fd_, SHUT_WR) != 0) {  // not a socket (a tty, a pipe): nothing to drain
    close();
    return;
  }
  const std::int64_t deadline = clock().now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  std::uint8_t sink[512];
  for (;;) {
    const std::int64_t left = deadline - clock().now_ns();
    if (left <= 0) break;
    const IoResult r = read_some(sink, left);
    if (!r.ok()) break;  // closed by the peer, timeout or error: done
  }
  close();
}

IoResult TcpListener::listen(const char* address, std::uint16_t port) noexcept {
  close();
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return from_errno(errno);
  int one = 1;
  (void)::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (::inet_pton(AF_INET, address, &a.sin_addr) != 1) {
    ::close(fd);
    return {IoStatus::unreachable, 0, EINVAL};
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 || ::listen(fd, 4) < 0) {
    const int e = errno;
    ::close(fd);
    return from_errno(e);
  }
  socklen_t len = sizeof a;
  (void)::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  fd_ = fd;
  port_ = ntohs(a.sin_port);
  return {IoStatus::ok, 0, 0};
}

IoResult TcpListener::accept(FdStream& out, std::int64_t timeout_ns) noexcept {
  if (fd_ < 0) return {IoStatus::not_open, 0, EBADF};
  const std::int64_t deadline = clock_->now_ns() + (timeout_ns > 0 ? timeout_ns : 0);
  for (;;) {
    const int c = ::accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (c >= 0) {
      int one = 1;
      (void)::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      out.adopt(c);
      return {IoStatus::ok, 0, 0};
    }
    if (errno == EINTR || errno == ECONNABORTED) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) return from_errno(errno);
    short rev = 0;
    const int rc = wait_fd(fd_, POLLIN, deadline, *clock_, rev);
    if (rc < 0) return from_errno(errno);
    if (rc == 0) return {IoStatus::timeout, 0, 0};
  }
}

void TcpListener::close() noexcept {
  if (fd_ >= 0) {
    (void)::close(fd_);
    fd_ = -1;
  }
}

IoResult SerialStream::open(const char* path, int baud) noexcept {
  close();
  tty_ = false;
  path_ = path;
  baud_ = baud;
  const int fd = ::open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return from_errno(errno);
  if (::isatty(fd)) {
    termios t{};
    if (::tcgetattr(fd, &t) != 0) {
      const int e = errno;
      ::close(fd);
      return from_errno(e);
    }
    ::cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    // VMIN 1: with O_NONBLOCK an empty tty gives EAGAIN (VMIN 0 would read 0,
    // indistinguishable from end of stream).
    t.c_cc[VMIN] = 1;
    t.c_cc[VTIME] = 0;
    const speed_t sp = baud_constant(baud);
    if (sp == B0) {
      ::close(fd);
      return {IoStatus::error, 0, EINVAL};
    }
    (void)::cfsetispeed(&t, sp);
    (void)::cfsetospeed(&t, sp);
    if (::tcsetattr(fd, TCSANOW, &t) != 0) {
      const int e = errno;
      ::close(fd);
      return from_errno(e);
    }
    tty_ = true;
  }
  adopt(fd);
  return {IoStatus::ok, 0, 0};
}

}  // namespace sidestep::hal
