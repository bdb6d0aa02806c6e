// sidestep hal: byte streams. One interface for everything that delivers an
// ordered stream of bytes: a TCP connection, a serial tty (including a
// Bluetooth /dev/rfcommN, which is a tty), a raw RFCOMM socket or any other
// file descriptor. Every call is non-blocking underneath (poll with a
// timeout) and every failure is a value. Every deadline is read from the
// stream's clock (the process's CLOCK_MONOTONIC unless one is given), so a
// driver on a ManualClock has deadlines in that clock's time. Nothing here
// allocates after the object is built, except name resolution in
// TcpClient::connect.
#pragma once

#include <algorithm>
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
  /// Opens the stream's own target again (a TCP address, a device path)
  /// within `timeout_ns`; `not_open` if it has none (an adopted descriptor).
  [[nodiscard]] virtual IoResult reopen(std::int64_t timeout_ns) noexcept {
    (void)timeout_ns;
    return {IoStatus::not_open, 0, 0};
  }
  /// A clean close: streams that can (sockets) shut down the sending side,
  /// drain what still comes until the peer closes or `timeout_ns`, then
  /// close; the others just close.
  virtual void close_gracefully(std::int64_t timeout_ns) noexcept {
    (void)timeout_ns;
    close();
  }
};

/// A stream over a file descriptor it owns (set O_NONBLOCK on adoption).
class FdStream : public ByteStream {
 public:
  explicit FdStream(const Clock& clock) noexcept : clock_(&clock) {}
  FdStream(int fd, const Clock& clock) noexcept : clock_(&clock) { adopt(fd); }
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
  void close_gracefully(std::int64_t timeout_ns) noexcept override;
  /// The clock every deadline of this stream reads.
  void set_clock(const Clock& clock) noexcept { clock_ = &clock; }
  [[nodiscard]] const Clock& clock() const noexcept { return *clock_; }

 private:
  int fd_ = -1;
  const Clock* clock_;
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

/// When to reopen a device link: an attempt only when due, and each
/// failure (of the attempt, or of the connection) pushes the next one out by
/// the bounded back-off, on the caller's clock. The caller calls
/// succeeded() once the link has proved good (the device answered), so that
/// a peer that accepts and drops at once is not hammered. Works over any
/// ByteStream that can reopen itself (TcpClient, SerialStream).
class Reconnector {
 public:
  explicit Reconnector(Backoff backoff = Backoff{}) noexcept : backoff_(backoff) {}
  /// Whether an attempt is due at `now_ns` (always, before the first failure).
  [[nodiscard]] bool due(std::int64_t now_ns) const noexcept { return now_ns >= next_attempt_ns_; }
  [[nodiscard]] std::int64_t next_attempt_ns() const noexcept { return next_attempt_ns_; }
  /// One attempt (stream.reopen) if due, `timeout` without trying if not.
  /// A failed attempt schedules the next at now + back-off.
  [[nodiscard]] IoResult attempt(ByteStream& stream, std::int64_t now_ns, std::int64_t timeout_ns) noexcept {
    if (!due(now_ns)) return {IoStatus::timeout, 0, 0};
    const IoResult r = stream.reopen(timeout_ns);
    if (!r.ok()) next_attempt_ns_ = now_ns + backoff_.next();
    return r;
  }
  /// The connection failed (peer closed, stalled): close it and schedule
  /// the next attempt at now + back-off.
  void failed(ByteStream& stream, std::int64_t now_ns) noexcept {
    stream.close();
    next_attempt_ns_ = now_ns + backoff_.next();
  }
  /// The link proved good: the next failure waits the initial delay.
  void succeeded() noexcept { backoff_.reset(); }

  /// What a disconnected session's poll does: no attempt due (it slept
  /// until one is, at most `poll_timeout_ns`, where the clock can wait), an
  /// attempt that failed (`result` says why), or the stream open (already,
  /// or by this attempt).
  enum class Poll { waiting, failed, opened };
  [[nodiscard]] Poll poll(ByteStream& stream, const Clock& clock, std::int64_t now_ns, std::int64_t poll_timeout_ns,
                          std::int64_t open_timeout_ns, IoResult& result) noexcept {
    if (!due(now_ns)) {
      if (clock.can_wait()) clock.sleep_until_ns(std::min(now_ns + poll_timeout_ns, next_attempt_ns_));
      return Poll::waiting;
    }
    result = stream.is_open() ? IoResult{} : attempt(stream, now_ns, open_timeout_ns);
    return result.ok() ? Poll::opened : Poll::failed;
  }

 private:
  Backoff backoff_;
  std::int64_t next_attempt_ns_ = 0;
};

/// A TCP client. connect() resolves the host (name or address), connects
/// non-blocking within the timeout and sets TCP_NODELAY. For a device link,
/// set_target() once; reopen() (through a Reconnector) connects there.
class TcpClient final : public FdStream {
 public:
  explicit TcpClient(const Clock& clock) noexcept : FdStream(clock) {}
  [[nodiscard]] IoResult connect(const char* host, std::uint16_t port, std::int64_t timeout_ns) noexcept;

  /// Where reopen() connects (the host string must outlive the client).
  void set_target(const char* host, std::uint16_t port) noexcept {
    host_ = host;
    port_ = port;
  }
  /// Connects to the target (`not_open` if none is set).
  [[nodiscard]] IoResult reopen(std::int64_t timeout_ns) noexcept override {
    if (host_ == nullptr) return {IoStatus::not_open, 0, 0};
    return connect(host_, port_, timeout_ns);
  }

 private:
  const char* host_ = nullptr;
  std::uint16_t port_ = 0;
};

/// A listening TCP socket (the device side of emulators and tests).
class TcpListener {
 public:
  explicit TcpListener(const Clock& clock) noexcept : clock_(&clock) {}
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
  const Clock* clock_;
};

/// A serial stream: opens a tty (or anything openable), and applies raw
/// termios at `baud` only where isatty() holds, so that /dev/ttyUSBn,
/// /dev/rfcommN, a pty and a plain pipe all fit.
class SerialStream final : public FdStream {
 public:
  explicit SerialStream(const Clock& clock) noexcept : FdStream(clock) {}
  /// Opens `path` (which must outlive the stream) at `baud`; reopen() opens
  /// the same again.
  [[nodiscard]] IoResult open(const char* path, int baud) noexcept;
  [[nodiscard]] IoResult reopen(std::int64_t timeout_ns) noexcept override {
    (void)timeout_ns;  // opening a tty does not block
    if (path_ == nullptr) return {IoStatus::not_open, 0, 0};
    return open(path_, baud_);
  }
  /// Whether termios was applied on open (the descriptor is a tty).
  [[nodiscard]] bool is_tty() const noexcept { return tty_; }

 private:
  const char* path_ = nullptr;
  int baud_ = 0;
  bool tty_ = false;
};

}  // namespace sidestep::hal
