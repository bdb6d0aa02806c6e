#include "emulator.hpp"

#include "sidestep/drivers/canopen/session.hpp"

namespace sidestep::drivers::flexisoft_gcan {

namespace {
canopen::NodeEmulatorConfig node_config(const GatewayEmulatorConfig& cfg) {
  canopen::NodeEmulatorConfig n;
  n.node = cfg.node;
  n.heartbeat_ms = cfg.heartbeat_ms;
  n.device_type = 0;  // the gateway follows no device profile
  n.vendor_id = 0x01000056;
  n.name = "FX0-GCAN (sidestep emulator)";
  return n;
}
void put(std::array<std::array<std::uint8_t, kPdoBytes>, kPdos>& image, BitRef r, bool value) {
  if (!r.valid()) return;
  std::uint8_t& b = image[r.pdo - 1U][r.byte];
  b = static_cast<std::uint8_t>(value ? (b | (1U << r.bit)) : (b & ~(1U << r.bit)));
}
}  // namespace

GatewayEmulator::GatewayEmulator(const GatewayEmulatorConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept
    : cfg_(cfg), clock_(clock), node_(node_config(cfg), bus, clock) {
  node_.set_hooks(this);
}

void GatewayEmulator::set_bit(BitRef r, bool value) noexcept { put(logic_, r, value); }

void GatewayEmulator::stick(BitRef r, bool value) noexcept {
  stuck_ = true;
  stuck_ref_ = r;
  stuck_value_ = value;
}

void GatewayEmulator::toggle(BitRef r, std::int64_t period_ns) noexcept {
  toggle_ref_ = r;
  toggle_ns_ = period_ns;
  next_toggle_ns_ = clock_.now_ns() + period_ns;
}

std::array<std::uint8_t, kPdoBytes> GatewayEmulator::tx(int k) const noexcept {
  auto image = logic_;
  if (cable_break_ && cfg_.cable_break_stops) put(image, cfg_.protective_stop, false);
  if (stuck_) put(image, stuck_ref_, stuck_value_);
  return image[static_cast<std::size_t>(k)];
}

void GatewayEmulator::send_tpdo(int k) noexcept {
  const auto data = tx(k);
  last_sent_[static_cast<std::size_t>(k)] = data;
  if (node_.try_send(canopen::encode_pdo(cfg_.node, static_cast<std::uint8_t>(k + 1), true, data.data(), kPdoBytes))) {
    ++stats_.tpdos;
  } else {
    ++stats_.tpdos_not_sent;
  }
}

void GatewayEmulator::frame(const canopen::Message& m) noexcept {
  using canopen::Kind;
  const std::uint8_t master = static_cast<std::uint8_t>(consumer_ >> 16);
  if (m.kind == Kind::heartbeat && !m.remote && master != 0 && m.node == master) {
    master_seen_ns_ = clock_.now_ns();
    cable_break_ = false;
    return;
  }
  if (m.kind == Kind::nmt && (m.nmt_target == 0 || m.nmt_target == cfg_.node) &&
      (m.nmt_command == canopen::NmtCommand::reset_node || m.nmt_command == canopen::NmtCommand::reset_communication)) {
    consumer_ = 0;
    master_seen_ns_ = -1;
    tx_type_ = {255, 255, 255, 255};
    rx_ = {};
    return;
  }
  if (node_.state() != canopen::NmtState::operational) return;
  if (m.kind == Kind::sync) {
    ++stats_.syncs;
    for (int k = 0; k < kPdos; ++k) {
      if (tx_type_[static_cast<std::size_t>(k)] >= 1 && tx_type_[static_cast<std::size_t>(k)] <= 240) send_tpdo(k);
    }
    return;
  }
  if (m.kind == Kind::rpdo && m.node == cfg_.node && !m.remote && m.size == kPdoBytes) {
    ++stats_.rpdos;
    for (int i = 0; i < kPdoBytes; ++i)
      rx_[m.pdo - 1U][static_cast<std::size_t>(i)] = m.data[static_cast<std::size_t>(i)];
  }
}

bool GatewayEmulator::upload(std::uint16_t index, std::uint8_t subindex, std::uint32_t& value,
                             std::uint8_t& size) noexcept {
  if (index == 0x1016 && subindex == 1) {
    value = consumer_;
    size = 4;
    return true;
  }
  if (index >= 0x1800 && index < 0x1800 + kPdos && subindex == 2) {
    value = tx_type_[index - 0x1800U];
    size = 1;
    return true;
  }
  return false;
}

std::uint32_t GatewayEmulator::download(std::uint16_t index, std::uint8_t subindex, std::uint32_t value) noexcept {
  if (index == 0x1016 && subindex == 1) {
    consumer_ = value;
    master_seen_ns_ = -1;  // monitoring starts with the master's next heartbeat
    return 0;
  }
  if (index >= 0x1800 && index < 0x1800 + kPdos && subindex == 2) {
    if (value == 0 || (value > 240 && value != 255)) return 0x06090030;  // value range of parameter exceeded
    tx_type_[index - 0x1800U] = static_cast<std::uint8_t>(value);
    return 0;
  }
  return canopen::abort_code::no_object;
}

void GatewayEmulator::watch_master(std::int64_t now) noexcept {
  const std::int64_t limit = std::int64_t(consumer_ & 0xFFFFU) * 1'000'000;
  if (limit <= 0 || master_seen_ns_ < 0 || cable_break_ || now - master_seen_ns_ <= limit) return;
  // The master is gone: its data to 0, an EMCY, the cable break to the logic.
  cable_break_ = true;
  rx_ = {};
  ++stats_.cable_breaks;
  ++stats_.emcys;
  node_.send(canopen::encode_emcy(cfg_.node, kEmulatorCableBreakEmcy, 0x11, {0, 0, 0, 0, 0}));
}

void GatewayEmulator::poll(std::int64_t timeout_ns) noexcept {
  node_.poll(timeout_ns);
  const std::int64_t now = clock_.now_ns();
  if (toggle_ns_ > 0 && now >= next_toggle_ns_) {
    put(logic_, toggle_ref_, !((logic_[toggle_ref_.pdo - 1U][toggle_ref_.byte] >> toggle_ref_.bit) & 1U));
    next_toggle_ns_ += toggle_ns_;
    if (next_toggle_ns_ <= now) next_toggle_ns_ = now + toggle_ns_;
  }
  watch_master(now);
  if (node_.state() != canopen::NmtState::operational) return;
  for (int k = 0; k < kPdos; ++k) {  // transmission type 255: on change
    if (tx_type_[static_cast<std::size_t>(k)] == 255 && tx(k) != last_sent_[static_cast<std::size_t>(k)]) send_tpdo(k);
  }
}

}  // namespace sidestep::drivers::flexisoft_gcan
