// sidestep hal: the CAN seam. Raw CAN 2.0 and CAN FD frames in and out,
// receive filters, error frames and the controller's bus state as values,
// a receive time on the bus's clock. Drivers (CANopen, the Tech-IMU and
// MTi CAN sensors) are written against `CanBus` and tested on the
// in-process `CanLoopback`; `SocketCanBus` is the Linux implementation
// (AF_CAN, CAN_RAW); `CanLogReader` / `CanLogWriter` (can_log.hpp) replay
// and record candump log files through the same seam.
//
// Nothing here allocates after construction. Errors are IoResult values:
// `error` with EINVAL for a frame the bus cannot carry, `not_open` before
// open, `timeout` when nothing came (or nothing could be queued) in time,
// `closed` at the end of a replayed log.
#pragma once

#include <array>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <span>

#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::hal {

inline constexpr std::uint32_t kCanSffMask = 0x7FFU;       ///< 11-bit identifier
inline constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFU;  ///< 29-bit identifier
inline constexpr std::uint32_t kCanErrMask = 0x1FFFFFFFU;  ///< the error class bits of an error frame

/// Error classes of an error frame (`CanFrame::id` when `error`): the
/// kernel's CAN_ERR_* bits, with the same values (linux/can/error.h).
namespace can_err {
inline constexpr std::uint32_t tx_timeout = 0x001;
inline constexpr std::uint32_t lost_arbitration = 0x002;
inline constexpr std::uint32_t controller = 0x004;  ///< data[1]: the controller_* bits below
inline constexpr std::uint32_t protocol = 0x008;
inline constexpr std::uint32_t transceiver = 0x010;
inline constexpr std::uint32_t no_ack = 0x020;
inline constexpr std::uint32_t bus_off = 0x040;
inline constexpr std::uint32_t bus_error = 0x080;
inline constexpr std::uint32_t restarted = 0x100;
// data[1] of a `controller` error frame.
inline constexpr std::uint8_t controller_rx_overflow = 0x01;
inline constexpr std::uint8_t controller_tx_overflow = 0x02;
inline constexpr std::uint8_t controller_rx_warning = 0x04;
inline constexpr std::uint8_t controller_tx_warning = 0x08;
inline constexpr std::uint8_t controller_rx_passive = 0x10;
inline constexpr std::uint8_t controller_tx_passive = 0x20;
inline constexpr std::uint8_t controller_active = 0x40;
}  // namespace can_err

/// A CAN 2.0 or CAN FD frame, or an error frame.
struct CanFrame {
  /// The 11-bit identifier, or the 29-bit one with `extended`; for an error
  /// frame, its error class bits (`can_err`).
  std::uint32_t id = 0;
  bool extended = false;
  bool remote = false;    ///< RTR (CAN 2.0 only); `size` is the requested DLC, no data
  bool error = false;     ///< an error frame the controller reported (8 data bytes, CAN_ERR_* layout)
  bool fd = false;        ///< CAN FD: up to 64 data bytes
  bool brs = false;       ///< CAN FD bit-rate switch
  bool esi = false;       ///< CAN FD error-state indicator
  std::uint8_t size = 0;  ///< data bytes: 0-8, or with `fd` one of 0-8, 12, 16, 20, 24, 32, 48, 64
  std::array<std::uint8_t, 64> data{};
  /// Receive time on the bus's clock (ns); for a replayed log, the log's
  /// time stamp (ns since the epoch, as candump wrote it).
  std::int64_t t_ns = 0;
};

/// True when `size` is a length a CAN FD frame can have.
[[nodiscard]] constexpr bool is_can_fd_size(std::size_t size) noexcept {
  return size <= 8 || size == 12 || size == 16 || size == 20 || size == 24 || size == 32 || size == 48 || size == 64;
}

/// True when a bus could carry `f`: the identifier fits its width, the size
/// fits the kind, a remote frame is CAN 2.0 with a DLC of at most 8.
[[nodiscard]] bool valid_can_frame(const CanFrame& f) noexcept;

/// A receive filter, as SocketCAN's: a frame passes when
/// `(frame.id & mask) == (id & mask)` and its format (standard / extended)
/// is `extended`; with `invert`, when it does not.
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
  bool invert = false;
};
inline constexpr std::size_t kMaxCanFilters = 16;

/// True when `f` passes any of `filters` (no filters: every frame passes).
/// Error frames pass always: the bus state is never filtered away.
[[nodiscard]] bool can_filter_pass(std::span<const CanFilter> filters, const CanFrame& f) noexcept;

enum class BusState : std::uint8_t { active, warning, passive, bus_off };

[[nodiscard]] const char* to_string(BusState s) noexcept;

/// The bus state after the error frame `f` (CAN_ERR_BUSOFF, the
/// controller's warning / passive / active bits, CAN_ERR_RESTARTED).
[[nodiscard]] BusState next_bus_state(BusState now, const CanFrame& f) noexcept;

struct CanStats;
/// What every CanBus does with a frame it hands out: an error frame moves
/// `state` (counting a new bus-off) and counts as an error frame; any other
/// counts as received.
void account_received(const CanFrame& f, BusState& state, CanStats& stats) noexcept;

/// What a CAN bus counts instead of logging.
struct CanStats {
  std::uint64_t received = 0;      ///< data and remote frames handed to the caller
  std::uint64_t sent = 0;          ///< frames queued for the bus
  std::uint64_t error_frames = 0;  ///< error frames received (handed to the caller too)
  std::uint64_t bus_off = 0;       ///< times the controller went bus-off
  std::uint64_t dropped = 0;       ///< lost before we read them: the kernel's socket queue, a full loopback ring
  std::uint64_t filtered = 0;      ///< loopback and log replay: frames the filters did not pass
  std::uint64_t rejected = 0;      ///< writes refused: a frame the bus cannot carry (EINVAL)
  std::uint64_t invalid = 0;       ///< received frames of a size the frame kind cannot have, or bad log lines
};

/// The CAN seam.
class CanBus {
 public:
  virtual ~CanBus() = default;
  /// Waits up to `timeout_ns` (on the bus's clock; 0: do not wait) for one
  /// frame that passes the filters, or an error frame (`out.error`, which
  /// has also updated `state()`).
  [[nodiscard]] virtual IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept = 0;
  /// Queues `frame` for the bus within `timeout_ns`. `error` / EINVAL for a
  /// frame `valid_can_frame` refuses or a CAN FD frame on a bus without FD.
  [[nodiscard]] virtual IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept = 0;
  /// Replaces the receive filters (at most kMaxCanFilters; none: all frames).
  [[nodiscard]] virtual IoResult set_filters(std::span<const CanFilter> filters) noexcept = 0;
  [[nodiscard]] virtual BusState state() const noexcept = 0;
  [[nodiscard]] virtual bool fd_enabled() const noexcept = 0;
  [[nodiscard]] virtual const CanStats& stats() const noexcept = 0;
};

/// An in-process CAN bus with up to kMaxNodes nodes, for host tests and the
/// simulation. A frame one node writes reaches every other node (not the
/// writer, as SocketCAN with its default of no own messages), through each
/// node's ring of kRingFrames frames; a full ring drops the frame and counts
/// it at the receiving node. Thread-safe: emulators may run beside the
/// driver. Faults: `inject_error` delivers an error frame to every node.
class CanLoopback {
 public:
  static constexpr std::size_t kMaxNodes = 8;
  static constexpr std::size_t kRingFrames = 256;

  class Node final : public CanBus {
   public:
    [[nodiscard]] IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept override;
    [[nodiscard]] IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept override;
    [[nodiscard]] IoResult set_filters(std::span<const CanFilter> filters) noexcept override;
    [[nodiscard]] BusState state() const noexcept override;
    [[nodiscard]] bool fd_enabled() const noexcept override;
    [[nodiscard]] const CanStats& stats() const noexcept override { return stats_; }

   private:
    friend class CanLoopback;
    CanLoopback* bus_ = nullptr;
    std::array<CanFrame, kRingFrames> ring_{};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    std::array<CanFilter, kMaxCanFilters> filters_{};
    std::size_t filter_count_ = 0;
    BusState state_ = BusState::active;
    CanStats stats_{};
    void deliver(const CanFrame& f) noexcept;  // with the bus's mutex held
  };

  /// `fd`: whether the bus carries CAN FD frames (like an interface whose MTU is CANFD_MTU).
  explicit CanLoopback(const Clock& clock, bool fd = true) noexcept : fd_(fd), clock_(&clock) {}
  CanLoopback(const CanLoopback&) = delete;
  CanLoopback& operator=(const CanLoopback&) = delete;

  /// The next free node, or nullptr when all kMaxNodes are taken.
  [[nodiscard]] Node* attach() noexcept;
  /// Delivers the error frame `f` (its `error` flag is set here) to every node.
  void inject_error(const CanFrame& f) noexcept;

 private:
  std::array<Node, kMaxNodes> nodes_{};
  std::size_t attached_ = 0;
  bool fd_;
  const Clock* clock_;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
};

/// SocketCAN (PF_CAN, SOCK_RAW, CAN_RAW) on one interface: `can0`, `vcan0`,
/// a slcan or a gs_usb adapter. Error frames are enabled (CAN_RAW_ERR_FILTER
/// with every class), CAN FD where the interface's MTU is CANFD_MTU, and
/// kernel-side drops are counted (SO_RXQ_OVFL). The receive time is when
/// the kernel took the frame in (SO_TIMESTAMPNS), on the bus's clock: a
/// frame read late keeps the time it arrived.
class SocketCanBus final : public CanBus {
 public:
  explicit SocketCanBus(const Clock& clock) noexcept : clock_(&clock) {}
  ~SocketCanBus() override { close(); }
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  /// Opens `interface_name`. `unreachable` (ENODEV) when there is no such
  /// interface; `error` with EAFNOSUPPORT on a kernel without CAN.
  [[nodiscard]] IoResult open(const char* interface_name) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  [[nodiscard]] IoResult read(CanFrame& out, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult write(const CanFrame& frame, std::int64_t timeout_ns) noexcept override;
  [[nodiscard]] IoResult set_filters(std::span<const CanFilter> filters) noexcept override;
  [[nodiscard]] BusState state() const noexcept override { return state_; }
  [[nodiscard]] bool fd_enabled() const noexcept override { return fd_enabled_; }
  [[nodiscard]] const CanStats& stats() const noexcept override { return stats_; }

 private:
  const Clock* clock_;
  int fd_ = -1;
  bool fd_enabled_ = false;
  BusState state_ = BusState::active;
  std::uint32_t kernel_drops_ = 0;  // SO_RXQ_OVFL's running count
  CanStats stats_{};
};

}  // namespace sidestep::hal
