// sidestep hal: byte streams. One interface for everything that delivers an
// ordered stream of bytes: a TCP connection, a serial tty (including a
// Bluetooth /dev/rfcommN, which is a tty), a raw RFCOMM socket or any other
// file descriptor. Every call is non-blocking underneath (poll with a
// timeout) and every failure is a value. Nothing here allocates after the
// object is built, except name resolution in TcpClient::connect.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/hal/clock.hpp"

namespace sidestep::hal {

enum class IoStatus : std::uint8_t {
  ok,           ///< bytes moved (IoResult::bytes > 0), or the connect succeeded
  timeout,      ///< nothing happened before the deadline
  closed,       ///< the peer closed the stream (EOF, EPIPE, ECONNRESET)
  not_open,     ///< the stream has no descriptor
  refused,      ///< connect: nobody listens there (ECONNREFUSED)
  unreachable,  ///< connect: bad address, no route, name not resolved
  error,        ///< any other system error; IoResult::sys_errno says which
};

[[nodiscard]] const char* to_string(IoStatus s) noexcept;

struct IoResult {
  IoStatus status = IoStatus::ok;
  std::size_t bytes = 0;  ///< bytes read or written
  int sys_errno = 0;      ///< errno behind `error` (and others where known)
  [[nodiscard]] bool ok() const noexcept { return status == IoStatus::ok; }
};

class ByteStream {
 public:
  virtual ~ByteStream() = default;
  /// Waits up to `timeout_ns` (0: do not wait) for at least one byte and
  /// reads what is there, up to `buf.size()`.
  [[nodiscard]] virtual IoResult read_some(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept = 0;
  /// Writes all of `data` within `timeout_ns`; on timeout, `bytes` says how
  /// much went out.
  [[nodiscard]] virtual IoResult write_all(std::span<const std::uint8_t> data, std::int64_t timeout_ns) noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;
  virtual void close() noexcept = 0;
};

/// A stream over a file descriptor it owns (set O_NONBLOCK on adoption).
class FdStream : public ByteStream {
 public:
  FdStream() noexcept = default;
  explicit FdStream(int fd) noexcept { adopt(fd); }
  ~FdStream() override { close(); }
  FdStream(const FdStream&) = delete;
  FdStream& operator=(const FdStream&) = delete;

  /// Takes ownership of `fd` (closing any previous one) and makes it non-blocking.
  void adopt(int fd) noexcept;
  [[nodiscard]] int fd() const noexcept { return fd_; }

  [[nodiscard]] IoResult read_some(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult write_all(std::span<const std::uint8_t> data, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] bool is_open() const noexcept override { return fd_ >= 0; }
  void close() noexcept override;

 private:
  int fd_ = -1;
};

/// Bounded exponential back-off for reconnection: first `initial_ns`, then
/// doubling up to `max_ns`; reset() after a success.
class Backoff {
 public:
  constexpr Backoff(std::int64_t initial_ns = 100'000'000, std::int64_t max_ns = 5'000'000'000) noexcept
      : initial_ns_(initial_ns), max_ns_(max_ns), next_ns_(initial_ns) {}
  /// The delay before the next attempt; grows the one after.
  [[nodiscard]] std::int64_t next() noexcept {
    const std::int64_t d = next_ns_;
    next_ns_ = next_ns_ >= max_ns_ / 2 ? max_ns_ : next_ns_ * 2;
    return d;
  }
  void reset() noexcept { next_ns_ = initial_ns_; }

 private:
  std::int64_t initial_ns_, max_ns_, next_ns_;
};

/// A TCP client. connect() resolves the host (name or address), connects
/// non-blocking within the timeout and sets TCP_NODELAY. For a device link,
/// set_target() once, then reconnect() on the caller's clock: an attempt
/// is made only when due, and each failure (of the attempt, or of the
/// connection, reported with schedule_reconnect) pushes the next attempt out
/// by the bounded back-off. The caller resets the back-off once the
/// connection has proved good (e.g. the device answered), so that a peer
/// that accepts and drops at once is not hammered.
class TcpClient final : public FdStream {
 public:
  [[nodiscard]] IoResult connect(const char* host, std::uint16_t port, std::int64_t timeout_ns) noexcept;

  /// Where reconnect() connects (the host string must outlive the client).
  void set_target(const char* host, std::uint16_t port, Backoff backoff = Backoff{}) noexcept {
    host_ = host;
    port_ = port;
    backoff_ = backoff;
    next_attempt_ns_ = 0;
  }
  /// Whether an attempt is due at `now_ns` (always, before the first failure).
  [[nodiscard]] bool reconnect_due(std::int64_t now_ns) const noexcept { return now_ns >= next_attempt_ns_; }
  [[nodiscard]] std::int64_t next_attempt_ns() const noexcept { return next_attempt_ns_; }
  /// One attempt at the target if due (`not_open` if no target is set,
  /// `timeout` without trying if not due). A failed attempt schedules the
  /// next one at now + back-off.
  [[nodiscard]] IoResult reconnect(std::int64_t now_ns, std::int64_t timeout_ns) noexcept;
  /// The connection failed (peer closed, stalled): close it and schedule
  /// the next attempt at now + back-off.
  void schedule_reconnect(std::int64_t now_ns) noexcept {
    close();
    next_attempt_ns_ = now_ns + backoff_.next();
  }
  /// The connection proved good: the next failure waits the initial delay.
  void reset_backoff() noexcept { backoff_.reset(); }
  /// A clean close: shut down the sending side (the peer sees the end of
  /// the stream after everything sent), read and drop what still comes
  /// until the peer closes or `timeout_ns`, then close.
  void close_gracefully(std::int64_t timeout_ns) noexcept;

 private:
  const char* host_ = nullptr;
  std::uint16_t port_ = 0;
  Backoff backoff_{};
  std::int64_t next_attempt_ns_ = 0;
};

/// A listening TCP socket (the device side of emulators and tests).
class TcpListener {
 public:
  TcpListener() noexcept = default;
  ~TcpListener() { close(); }
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;
  /// Binds `address` (numeric IPv4) and `port` (0: any free port).
  [[nodiscard]] IoResult listen(const char* address, std::uint16_t port) noexcept;
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  /// Waits up to `timeout_ns` for a client; on success `out` owns it.
  [[nodiscard]] IoResult accept(FdStream& out, std::int64_t timeout_ns) noexcept;
  void close() noexcept;

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

/// A serial stream: opens a tty (or anything openable), and applies raw
/// termios at `baud` only where isatty() holds, so that /dev/ttyUSBn,
/// /dev/rfcommN, a pty and a plain pipe all fit.
class SerialStream final : public FdStream {
 public:
  [[nodiscard]] IoResult open(const char* path, int baud) noexcept;
  /// Whether termios was applied on open (the descriptor is a tty).
  [[nodiscard]] bool is_tty() const noexcept { return tty_; }

 private:
  bool tty_ = false;
};

}  // namespace sidestep::hal
