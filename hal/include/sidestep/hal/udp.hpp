// sidestep hal: UDP to one configured peer (the FRI link's transport). The
// socket is bound to a configured local address and port and talks to one
// peer address; the peer's port may be configured, or learnt from the
// first datagram that peer sends (the FRI robot controller sends from a
// port of its choosing, and the client answers there). Datagrams from any
// other source are dropped and counted; a datagram larger than the
// caller's buffer is counted and dropped, never handed out in part.
// Non-blocking underneath, deadlines on the link's clock, errors as
// values; IP_RECVERR brings the peer's ICMP errors back as `refused` /
// `unreachable`. Nothing allocates after open().
#pragma once

#include <netinet/in.h>

#include <cstdint>
#include <span>

#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/datagram.hpp"

namespace sidestep::hal {

struct UdpConfig {
  const char* local_address = "0.0.0.0";   ///< numeric IPv4 to bind
  std::uint16_t local_port = 0;            ///< 0: any free port (see UdpLink::local_port)
  const char* peer_address = "127.0.0.1";  ///< numeric IPv4 of the one peer
  std::uint16_t peer_port = 0;  ///< 0: learnt from the peer's first datagram (send() before that: `not_open`)
};

class UdpLink final : public Datagram {
 public:
  explicit UdpLink(const Clock& clock) noexcept : clock_(&clock) {}
  ~UdpLink() override { close(); }
  UdpLink(const UdpLink&) = delete;
  UdpLink& operator=(const UdpLink&) = delete;

  /// Binds and sets the peer. `unreachable` (EINVAL) for an address that
  /// is not numeric IPv4; the system's error otherwise (EADDRINUSE, ...).
  [[nodiscard]] IoResult open(const UdpConfig& cfg) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] std::uint16_t local_port() const noexcept { return local_port_; }
  /// The peer's port: configured, learnt, or 0 while unknown.
  [[nodiscard]] std::uint16_t peer_port() const noexcept;

  /// Waits up to `timeout_ns` for one datagram from the peer. Others are
  /// dropped (stats). `closed`-style ICMP errors of an earlier send come
  /// back as `refused` or `unreachable`.
  [[nodiscard]] IoResult receive(std::span<std::uint8_t> buf, std::int64_t timeout_ns,
                                 std::int64_t& t_ns) noexcept override;
  [[nodiscard]] IoResult send(std::span<const std::uint8_t> datagram) noexcept override;
  [[nodiscard]] const DatagramStats& stats() const noexcept override { return stats_; }
  void set_clock(const Clock& clock) noexcept { clock_ = &clock; }

 private:
  /// An ICMP error of the peer (counted, its queue entry taken): true.
  bool peer_error(int e) noexcept;
  int fd_ = -1;
  std::uint16_t local_port_ = 0;
  bool peer_port_known_ = false;
  sockaddr_in peer_{};
  DatagramStats stats_{};
  const Clock* clock_;
};

}  // namespace sidestep::hal
