// The Flexi Soft FX0-GCAN gateway's device side, for the tests and the
// world: a CANopen node (canopen/emulator: NMT, heartbeat producer, SDO
// server) with the gateway's objects and process data:
//   - 1016h:01 (the consumer heartbeat time of the master's heartbeat),
//     1800h-1803h:02 (each TxPDO's transmission type: 1-240 synchronous,
//     255 on change; 0 is refused here), beside the node's 1017h;
//   - in Operational, every synchronous TxPDO after each SYNC, and the
//     RxPDOs from the master into `received()`;
//   - the master's heartbeat consumed: no heartbeat within the consumer
//     time once one was heard, and the gateway sets the master's data to 0,
//     sends an EMCY and reports a cable break (`cable_break()`), which its
//     logic can wire to the protective stop (`cable_break_stops`).
// The logic's bits are set by the test (`set_bit`). Faults: a stuck bit, a
// toggling bit, silence (nothing heard, nothing sent), and a wrong node id
// (configure `node`).
#pragma once

#include <array>
#include <cstdint>

#include "canopen/emulator/emulator.hpp"
#include "sidestep/drivers/flexisoft_gcan/gateway.hpp"

namespace sidestep::drivers::flexisoft_gcan {

/// The EMCY this emulator sends on a master heartbeat timeout (the manual
/// lists 0x7001-0x7003 without this text saying which is which).
inline constexpr std::uint16_t kEmulatorCableBreakEmcy = 0x7001;

struct GatewayEmulatorConfig {
  std::uint8_t node = 3;
  std::uint16_t heartbeat_ms = 0;  ///< 1017h at power-on (0: none until the master writes it)
  /// The logic wires the cable break to the protective stop: while it
  /// lasts, `protective_stop` reads 0.
  bool cable_break_stops = true;
  BitRef protective_stop{1, 0, 1};
};

struct GatewayEmulatorStats {
  std::uint64_t tpdos = 0;           ///< TxPDOs the bus took
  std::uint64_t tpdos_not_sent = 0;  ///< TxPDOs due while silent or that the bus did not take (the interface down)
  std::uint64_t rpdos = 0, syncs = 0, cable_breaks = 0, emcys = 0;
};

class GatewayEmulator final : private canopen::NodeHooks {
 public:
  GatewayEmulator(const GatewayEmulatorConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept;
  void poll(std::int64_t timeout_ns) noexcept;
  /// The logic's value of one TxPDO bit.
  void set_bit(BitRef r, bool value) noexcept;
  /// Faults.
  void stick(BitRef r, bool value) noexcept;  ///< the bit reads `value` whatever the logic sets
  void unstick() noexcept { stuck_ = false; }
  void toggle(BitRef r, std::int64_t period_ns) noexcept;  ///< the bit flips every period (0: stop)
  void set_silent(bool on) noexcept { node_.set_silent(on); }
  [[nodiscard]] canopen::NmtState state() const noexcept { return node_.state(); }
  [[nodiscard]] bool cable_break() const noexcept { return cable_break_; }
  /// The master's data as the gateway holds them (RxPDO1-4).
  [[nodiscard]] const std::array<std::array<std::uint8_t, kPdoBytes>, kPdos>& received() const noexcept { return rx_; }
  [[nodiscard]] std::uint32_t consumer_word() const noexcept { return consumer_; }
  [[nodiscard]] std::uint8_t transmission_type(int pdo) const noexcept { return tx_type_[pdo - 1]; }
  [[nodiscard]] const GatewayEmulatorStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const canopen::NodeEmulator& node() const noexcept { return node_; }

 private:
  void frame(const canopen::Message& m) noexcept override;
  [[nodiscard]] bool upload(std::uint16_t index, std::uint8_t subindex, std::uint32_t& value,
                            std::uint8_t& size) noexcept override;
  [[nodiscard]] std::uint32_t download(std::uint16_t index, std::uint8_t subindex,
                                       std::uint32_t value) noexcept override;
  [[nodiscard]] std::array<std::uint8_t, kPdoBytes> tx(int k) const noexcept;
  void send_tpdo(int k) noexcept;
  void watch_master(std::int64_t now) noexcept;

  GatewayEmulatorConfig cfg_;
  const hal::Clock& clock_;
  canopen::NodeEmulator node_;
  std::array<std::array<std::uint8_t, kPdoBytes>, kPdos> logic_{};
  std::array<std::array<std::uint8_t, kPdoBytes>, kPdos> last_sent_{};
  std::array<std::array<std::uint8_t, kPdoBytes>, kPdos> rx_{};
  std::array<std::uint8_t, kPdos> tx_type_{255, 255, 255, 255};
  std::uint32_t consumer_ = 0;  ///< 1016h:01: master node << 16 | ms
  std::int64_t master_seen_ns_ = -1;
  bool cable_break_ = false;
  bool stuck_ = false;
  BitRef stuck_ref_{};
  bool stuck_value_ = false;
  BitRef toggle_ref_{};
  std::int64_t toggle_ns_ = 0, next_toggle_ns_ = 0;
  GatewayEmulatorStats stats_{};
};

}  // namespace sidestep::drivers::flexisoft_gcan
