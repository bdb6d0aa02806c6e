// sidestep hal: the datagram seam, beside ByteStream. A driver whose device
// speaks in packets (FRI over UDP) is written against it, the same way the
// SICK session is written against ByteStream: pure parsers over the bytes
// of one datagram, a session on an injected clock, errors as values. (Bus
// frames have their own seam: CanBus in sidestep/hal/can_bus.hpp.)
//
// Implementations: UdpLink (sidestep/hal/udp.hpp, UDP to one peer).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::hal {

/// What a datagram link counts instead of logging.
struct DatagramStats {
  std::uint64_t received = 0;
  std::uint64_t sent = 0;
  std::uint64_t wrong_source = 0;  ///< from another address than the configured peer: dropped
  std::uint64_t oversize = 0;      ///< larger than the caller's buffer: dropped, never parsed
  std::uint64_t peer_errors = 0;   ///< ICMP errors the peer's host sent back (port unreachable, ...)
};

/// One datagram in, one out: connected to a single configured peer.
class Datagram {
 public:
  virtual ~Datagram() = default;
  /// Waits up to `timeout_ns` (on the link's clock) for one datagram from
  /// the peer; `bytes` is its size. `t_ns` is its receive time.
  [[nodiscard]] virtual IoResult receive(std::span<std::uint8_t> buf, std::int64_t timeout_ns,
                                         std::int64_t& t_ns) noexcept = 0;
  [[nodiscard]] virtual IoResult send(std::span<const std::uint8_t> datagram) noexcept = 0;
  [[nodiscard]] virtual const DatagramStats& stats() const noexcept = 0;
};

}  // namespace sidestep::hal
