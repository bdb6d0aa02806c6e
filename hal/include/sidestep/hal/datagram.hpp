// sidestep hal: the datagram and frame-bus seams, beside ByteStream. A
// driver whose device speaks in packets (FRI over UDP) or in bus frames
// (CANopen over SocketCAN) is written against these, the same way the SICK
// session is written against ByteStream: pure parsers over the bytes of one
// datagram or frame, a session on an injected clock, errors as values.
//
// Implementations: UdpLink (sidestep/hal/udp.hpp, UDP to one peer). The
// SocketCAN FrameBus comes with the CAN sensors.
#pragma once

#include <array>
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

/// A CAN (or CAN FD) frame.
struct CanFrame {
  std::uint32_t id = 0;  ///< 11-bit, or 29-bit with `extended`
  bool extended = false;
  bool remote = false;    ///< RTR
  bool fd = false;        ///< CAN FD (up to 64 data bytes)
  std::uint8_t size = 0;  ///< data bytes used
  std::array<std::uint8_t, 64> data{};
  std::int64_t t_ns = 0;  ///< receive time
};

enum class BusState : std::uint8_t { active, warning, passive, bus_off };

/// A frame bus: frames in and out, the bus state as a value.
class FrameBus {
 public:
  virtual ~FrameBus() = default;
  /// Waits up to `timeout_ns` for one frame that passes the filters.
  [[nodiscard]] virtual IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept = 0;
  [[nodiscard]] virtual IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept = 0;
  [[nodiscard]] virtual BusState state() const noexcept = 0;
};

}  // namespace sidestep::hal
