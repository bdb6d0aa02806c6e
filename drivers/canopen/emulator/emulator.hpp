// A CANopen node for tests: an SDO server over a small object dictionary
// (1000h device type, 1008h device name, segmented when longer than 4
// bytes, 1017h producer heartbeat time, 1018h:01 vendor id), the NMT state
// machine (boot-up, pre-operational, operational, stopped, the resets) and
// its heartbeat producer, on any hal::CanBus. Faults: a silent SDO server,
// a wrong toggle bit in one segment, the heartbeat stopped.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/canopen/canopen.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::canopen {

struct NodeEmulatorConfig {
  std::uint8_t node = 5;
  std::uint32_t device_type = 0x00020192;   ///< 1000h
  std::uint32_t vendor_id = 0x0000019A;     ///< 1018h:01
  const char* name = "sidestep test node";  ///< 1008h, at most 32 bytes
  std::uint16_t heartbeat_ms = 100;         ///< 1017h at start (0: none)
  bool silent_sdo = false;                  ///< hears SDO requests and never answers
  int wrong_toggle_segment = -1;            ///< answer this segment (0-based) with the wrong toggle bit
};

/// What a device built on the node adds (the Flexi Soft gateway: its
/// PDOs and objects): every decoded frame, and the SDO objects the node
/// itself does not have.
class NodeHooks {
 public:
  virtual ~NodeHooks() = default;
  virtual void frame(const Message& m) noexcept = 0;
  /// An expedited upload of an object the node does not have: true and the
  /// value (1-4 bytes) if the device has it.
  [[nodiscard]] virtual bool upload(std::uint16_t index, std::uint8_t subindex, std::uint32_t& value,
                                    std::uint8_t& size) noexcept = 0;
  /// An expedited download: an abort code, or 0 when taken.
  [[nodiscard]] virtual std::uint32_t download(std::uint16_t index, std::uint8_t subindex,
                                               std::uint32_t value) noexcept = 0;
};

struct NodeEmulatorStats {
  std::uint64_t sdo_requests = 0, sdo_aborts_sent = 0, sdo_aborts_received = 0, heartbeats = 0, boot_ups = 0;
  std::uint64_t nmt_commands = 0;
  std::uint64_t send_failures = 0;  ///< frames the bus did not take (the interface down, its queue full)
};

class NodeEmulator {
 public:
  NodeEmulator(const NodeEmulatorConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept;
  /// Reads and answers frames (waiting up to `timeout_ns`), then sends
  /// the boot-up (first call, and after a reset) and the heartbeat when due.
  void poll(std::int64_t timeout_ns) noexcept;
  void set_heartbeat(bool on) noexcept { heartbeat_on_ = on; }
  /// Silent: hears nothing and sends nothing (a node off the bus).
  void set_silent(bool on) noexcept { silent_ = on; }
  [[nodiscard]] bool silent() const noexcept { return silent_; }
  void set_hooks(NodeHooks* hooks) noexcept { hooks_ = hooks; }
  /// Sends a frame of the device's (unless silent); true if the bus took it.
  [[nodiscard]] bool try_send(const hal::CanFrame& f) noexcept;
  void send(const hal::CanFrame& f) noexcept { (void)try_send(f); }
  [[nodiscard]] NmtState state() const noexcept { return state_; }
  [[nodiscard]] std::uint16_t heartbeat_ms() const noexcept { return heartbeat_ms_; }
  [[nodiscard]] const NodeEmulatorStats& stats() const noexcept { return stats_; }

 private:
  void answer_sdo(const Sdo& s) noexcept;

  NodeEmulatorConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  NmtState state_ = NmtState::boot_up;
  bool booted_ = false;
  bool heartbeat_on_ = true;
  bool silent_ = false;
  NodeHooks* hooks_ = nullptr;
  std::uint16_t heartbeat_ms_ = 0;
  std::int64_t next_heartbeat_ns_ = 0;
  // A segmented upload in progress.
  bool uploading_ = false;
  bool toggle_ = false;
  std::size_t sent_ = 0;
  int segment_ = 0;
  std::size_t name_size_ = 0;
  NodeEmulatorStats stats_{};
};

}  // namespace sidestep::drivers::canopen
