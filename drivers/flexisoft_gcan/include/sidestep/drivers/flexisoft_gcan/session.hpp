// The cell as the gateway's CANopen master, over any hal::CanBus
// (SocketCAN, the loopback):
//   waiting     until the gateway's boot-up is heard: at start, every
//               restart_ns while it hears nothing, and at once when it hears
//               a gateway already running, an NMT reset communication, so
//               that the gateway boots up with its defaults and is
//               configured from them;
//   configuring its producer heartbeat time (1017h), its consumer time for
//               the master's heartbeat (1016h:01, so that the gateway
//               zeroes the master's data and reports a cable break when
//               the cell dies), and each TxPDO's transmission type
//               (1800h-1803h:02: 1, synchronous, sent after every SYNC), by
//               SDO, each answer checked;
//   starting    NMT start to the gateway, until its heartbeat says
//               Operational;
//   operational the master sends SYNC every sync period, then RxPDO1 (the
//               cell's own bytes for the safety logic), and its heartbeat;
//               the TxPDOs fill the process image.
// A boot-up of the gateway (it restarted) or an SDO that fails takes the
// master back to waiting, and the gateway is configured again; a gateway
// that leaves Operational is started again after `restart_ns`. The word
// (word()) is the bits and their age; what they mean for the robot is the
// core's (core/safety_io.hpp). Events as values, counters in Stats.
#pragma once

#include <cstdint>

#include "sidestep/drivers/canopen/session.hpp"
#include "sidestep/drivers/flexisoft_gcan/gateway.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::flexisoft_gcan {

struct MasterConfig {
  std::uint8_t gateway_node = 3;            ///< the gateway's node id (its rotary switches), 1-127
  std::uint8_t master_node = 1;             ///< the node id of the master's heartbeat, 1-127, not the gateway's
  std::uint16_t sync_ms = 10;               ///< SYNC period: the TxPDOs' rate (1-1000)
  std::uint16_t master_heartbeat_ms = 20;   ///< the master's heartbeat period (1-1000)
  std::uint16_t gateway_heartbeat_ms = 20;  ///< written to the gateway's 1017h (it rounds to 4 ms), 4-1000
  /// Written to the gateway's 1016h:01: no master heartbeat for this long
  /// and the gateway zeroes the master's data (> master_heartbeat_ms).
  std::uint16_t gateway_consumer_ms = 100;
  /// No gateway heartbeat for this long: lost (> gateway_heartbeat_ms).
  std::int64_t consumer_timeout_ns = 100'000'000;
  std::int64_t sdo_timeout_ns = 200'000'000;
  std::int64_t restart_ns = 1'000'000'000;  ///< retry after a failed configuration or a stopped gateway
  BitMap bits{};
};

enum class ConfigError : std::uint8_t { ok, node, master_node, sync, heartbeat, consumer, timeout, bits };
[[nodiscard]] const char* to_string(ConfigError e) noexcept;
[[nodiscard]] ConfigError check(const MasterConfig& c) noexcept;

enum class MasterState : std::uint8_t { waiting, configuring, starting, operational };
[[nodiscard]] const char* to_string(MasterState s) noexcept;

enum class MasterEvent : std::uint8_t {
  none,
  heard,             ///< the gateway's first boot-up
  configured,        ///< every SDO write was confirmed; NMT start sent
  sdo_failed,        ///< a write was aborted or timed out (sdo_result() says which): back to waiting
  operational,       ///< the gateway's heartbeat says Operational
  left_operational,  ///< its heartbeat says another state
  heartbeat_lost,    ///< no heartbeat within the consumer time
  heartbeat_back,    ///< a heartbeat again after it was lost
  rebooted,          ///< a boot-up while configured or running: configured again
  emergency,         ///< an EMCY from the gateway (emcy_code())
  bus_error,         ///< the bus refused a write or is off
};
[[nodiscard]] const char* to_string(MasterEvent e) noexcept;

struct MasterStats {
  std::uint64_t tpdos = 0;       ///< TxPDOs taken into the image
  std::uint64_t bad_pdos = 0;    ///< the gateway's PDOs refused (length, RTR)
  std::uint64_t bad_frames = 0;  ///< frames that are not valid CANopen
  std::uint64_t foreign = 0;     ///< valid frames not from the gateway nor for it
  std::uint64_t syncs = 0, rpdos = 0, heartbeats_sent = 0, nmt_starts = 0, nmt_resets = 0;
  std::uint64_t sdo_writes = 0, sdo_failures = 0, configurations = 0, reboots = 0, emergencies = 0;
  std::uint64_t heartbeat_losses = 0, write_errors = 0;
};

/// The word with its link: everything the core's SafetyIoInput needs.
struct LinkWord {
  Word word{};
  bool heartbeat_alive = false;
  bool operational = false;  ///< its last heartbeat, within the consumer time, said Operational
  MasterState state = MasterState::waiting;
};

class Master {
 public:
  /// `cfg` must pass check(); a master with a bad one never leaves waiting.
  Master(const MasterConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept;
  void start(std::int64_t now_ns) noexcept;
  /// Reads frames (waiting up to `wait_ns` for the first), runs the timers
  /// and the start-up; returns the first event.
  [[nodiscard]] MasterEvent poll(std::int64_t wait_ns) noexcept;
  /// The cell's bytes for the safety logic, sent as RxPDO1 after each SYNC.
  void set_outputs(const std::array<std::uint8_t, kPdoBytes>& bytes) noexcept { outputs_ = bytes; }
  [[nodiscard]] LinkWord word() const noexcept;
  [[nodiscard]] MasterState state() const noexcept { return state_; }
  [[nodiscard]] const ProcessImage& image() const noexcept { return image_; }
  [[nodiscard]] const MasterStats& stats() const noexcept { return stats_; }
  /// How the last failed configuration write ended (idle: none failed).
  [[nodiscard]] canopen::SdoResult sdo_result() const noexcept { return sdo_failure_; }
  [[nodiscard]] std::uint16_t emcy_code() const noexcept { return emcy_code_; }
  [[nodiscard]] bool config_ok() const noexcept { return config_ok_; }

 private:
  [[nodiscard]] MasterEvent take(const canopen::Message& m, std::int64_t now) noexcept;
  [[nodiscard]] MasterEvent configure_step(std::int64_t now) noexcept;
  [[nodiscard]] MasterEvent timers(std::int64_t now) noexcept;
  [[nodiscard]] bool write(const hal::CanFrame& f) noexcept;
  void back_to_waiting(std::int64_t now) noexcept;

  MasterConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  bool config_ok_ = false;
  canopen::HeartbeatConsumer hb_{};
  canopen::SdoClient sdo_;
  MasterState state_ = MasterState::waiting;
  int write_step_ = 0;  ///< which SDO write of the configuration is next
  bool heard_ = false;
  std::int64_t retry_at_ns_ = 0;
  std::int64_t next_sync_ns_ = 0, next_heartbeat_ns_ = 0;
  ProcessImage image_{};
  std::array<std::uint8_t, kPdoBytes> outputs_{};
  canopen::SdoResult sdo_result_ = canopen::SdoResult::idle;
  canopen::SdoResult sdo_failure_ = canopen::SdoResult::idle;
  std::uint16_t emcy_code_ = 0;
  MasterStats stats_{};
};

}  // namespace sidestep::drivers::flexisoft_gcan
