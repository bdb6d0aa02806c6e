// The CANopen master's two services that a safety gateway's cell needs
// before its PDOs: a heartbeat consumer (is every node there, and in
// which NMT state?) and an SDO client (read and write a node's object
// dictionary), over any hal::CanBus (SocketCAN, the loopback). Both are
// driven by the caller with the bus clock's time; nothing allocates.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/canopen/canopen.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::canopen {

// ---- heartbeat consumer ----

inline constexpr std::size_t kMaxConsumedNodes = 8;

struct ConsumedNode {
  std::uint8_t node = 0;              ///< 1..127
  std::int64_t consumer_time_ns = 0;  ///< no heartbeat for this long: lost (CiA 301 1016h: > the producer time)
};

enum class HeartbeatEvent : std::uint8_t {
  none,
  boot_up,        ///< the node sent its boot-up message (it restarted)
  state_changed,  ///< a heartbeat with another NMT state than the last one
  lost,           ///< no heartbeat within the consumer time (monitoring starts with the first one)
  missing,        ///< never heard within `startup_grace_ns` of start()
  returned,       ///< a heartbeat again after `lost` or `missing`
};
[[nodiscard]] const char* to_string(HeartbeatEvent e) noexcept;

struct NodeStatus {
  bool heard = false;  ///< a heartbeat or boot-up came since start()
  bool alive = false;  ///< heard, and within its consumer time
  NmtState state = NmtState::boot_up;
  std::int64_t last_ns = -1;
  std::uint64_t heartbeats = 0, boot_ups = 0, losses = 0;
  bool reported = false;  ///< lost or missing already reported (once per gap)
};

/// Heartbeats to per-node status. Feed it every decoded frame (observe) and
/// call check() each cycle; each returns the first event and its node
/// (event_node()).
class HeartbeatConsumer {
 public:
  /// The nodes to watch (at most kMaxConsumedNodes; node-ids 1..127, each
  /// once, consumer time > 0); false (and nothing watched) otherwise.
  [[nodiscard]] bool configure(const ConsumedNode* nodes, std::size_t count, std::int64_t startup_grace_ns) noexcept;
  void start(std::int64_t now_ns) noexcept;
  [[nodiscard]] HeartbeatEvent observe(const Message& m, std::int64_t now_ns) noexcept;
  [[nodiscard]] HeartbeatEvent check(std::int64_t now_ns) noexcept;
  [[nodiscard]] std::uint8_t event_node() const noexcept { return event_node_; }
  /// The status of `node`, or nullptr if it is not watched.
  [[nodiscard]] const NodeStatus* status(std::uint8_t node) const noexcept;
  /// Every watched node alive and operational.
  [[nodiscard]] bool all_operational() const noexcept;

 private:
  std::array<ConsumedNode, kMaxConsumedNodes> nodes_{};
  std::array<NodeStatus, kMaxConsumedNodes> status_{};
  std::size_t count_ = 0;
  std::int64_t start_ns_ = 0;
  std::int64_t grace_ns_ = 0;
  std::uint8_t event_node_ = 0;
};

// ---- SDO client ----

enum class SdoResult : std::uint8_t {
  pending,    ///< in progress: poll again
  done,       ///< the transfer succeeded (upload: value() or data())
  aborted,    ///< the server aborted it (abort_code())
  timeout,    ///< no answer within the timeout: the client sent an abort (0x05040000)
  protocol,   ///< an answer that does not fit the transfer (wrong object, toggle, size): the client aborted
  too_large,  ///< a segmented upload longer than kMaxSdoData: the client aborted (0x05040005)
  bus_error,  ///< the bus refused a write or is off
  idle,       ///< no transfer was started
};
[[nodiscard]] const char* to_string(SdoResult r) noexcept;

inline constexpr std::size_t kMaxSdoData = 64;

struct SdoClientStats {
  std::uint64_t requests = 0, segments = 0, done = 0, aborted = 0, timeouts = 0, protocol_errors = 0;
  std::uint64_t other_frames = 0;  ///< frames that are not this transfer's response
};

/// One transfer at a time: an upload (expedited, or segmented into a
/// kMaxSdoData buffer) or an expedited download. Start it, then poll()
/// until it is no longer pending; every response must name the requested
/// object, and every segment carry the expected toggle.
class SdoClient {
 public:
  SdoClient(hal::CanBus& bus, const hal::Clock& clock, std::int64_t timeout_ns = 200'000'000) noexcept
      : bus_(bus), clock_(clock), timeout_ns_(timeout_ns) {}

  [[nodiscard]] SdoResult start_upload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept;
  /// An expedited download of `size` (1-4) bytes of `value`.
  [[nodiscard]] SdoResult start_download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                         std::uint32_t value, std::uint8_t size) noexcept;
  /// A master that reads the bus itself (and feeds the heartbeat consumer
  /// from the same frames) hands every decoded frame to observe() and calls
  /// check() each cycle; frames that are not this transfer's response
  /// leave it pending.
  [[nodiscard]] SdoResult observe(const Message& m) noexcept;
  /// The timeout: past it the client sends an abort and returns timeout.
  [[nodiscard]] SdoResult check(std::int64_t now_ns) noexcept;
  /// For a bus the client has to itself: reads one frame (waiting up to
  /// `wait_ns`), observe(), check().
  [[nodiscard]] SdoResult poll(std::int64_t wait_ns) noexcept;
  [[nodiscard]] bool busy() const noexcept { return step_ != Step::idle; }
  /// Runs the transfer to its end (polls until it is not pending). On a
  /// clock that cannot wait (a ManualClock) the caller polls instead.
  [[nodiscard]] SdoResult finish() noexcept;

  [[nodiscard]] std::uint32_t value() const noexcept { return value_; }
  [[nodiscard]] const std::uint8_t* data() const noexcept { return data_.data(); }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::uint32_t abort_code() const noexcept { return abort_code_; }
  [[nodiscard]] const SdoClientStats& stats() const noexcept { return stats_; }

 private:
  enum class Step : std::uint8_t { idle, upload, upload_segments, download };
  [[nodiscard]] SdoResult send(const hal::CanFrame& f) noexcept;
  [[nodiscard]] SdoResult fail(SdoResult r, std::uint32_t code) noexcept;
  [[nodiscard]] SdoResult handle(const Sdo& s) noexcept;

  hal::CanBus& bus_;
  const hal::Clock& clock_;
  std::int64_t timeout_ns_;
  Step step_ = Step::idle;
  std::uint8_t node_ = 0;
  std::uint16_t index_ = 0;
  std::uint8_t subindex_ = 0;
  bool toggle_ = false;
  std::uint32_t announced_ = 0;
  std::int64_t deadline_ns_ = 0;
  std::uint32_t value_ = 0;
  std::array<std::uint8_t, kMaxSdoData> data_{};
  std::size_t size_ = 0;
  std::uint32_t abort_code_ = 0;
  SdoClientStats stats_{};
};

/// CiA 301 abort codes the client sends and the emulator answers with.
namespace abort_code {
inline constexpr std::uint32_t toggle_not_alternated = 0x05030000;
inline constexpr std::uint32_t timed_out = 0x05040000;
inline constexpr std::uint32_t invalid_command = 0x05040001;
inline constexpr std::uint32_t out_of_memory = 0x05040005;
inline constexpr std::uint32_t read_only = 0x06010002;
inline constexpr std::uint32_t no_object = 0x06020000;
inline constexpr std::uint32_t general_error = 0x08000000;
}  // namespace abort_code

}  // namespace sidestep::drivers::canopen
