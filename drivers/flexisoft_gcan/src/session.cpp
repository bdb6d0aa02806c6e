#include "sidestep/drivers/flexisoft_gcan/session.hpp"

#include <limits>

namespace sidestep::drivers::flexisoft_gcan {

namespace {
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kWriteTimeoutNs = 2 * kMs;
constexpr int kMaxFramesPerPoll = 64;
constexpr int kConfigWrites = 2 + kPdos;  // 1017h, 1016h:01, 1800h-1803h:02
constexpr std::uint8_t kSynchronous = 1;  // transmission type 1: after every SYNC
}  // namespace

const char* to_string(ConfigError e) noexcept {
  switch (e) {
    case ConfigError::ok:
      return "ok";
    case ConfigError::node:
      return "gateway_node must be 1-127";
    case ConfigError::master_node:
      return "master_node must be 1-127 and not the gateway's";
    case ConfigError::sync:
      return "sync_ms must be 1-1000";
    case ConfigError::heartbeat:
      return "the heartbeat periods must be 1-1000 ms (the gateway's at least 4)";
    case ConfigError::consumer:
      return "each consumer time must exceed its producer's period";
    case ConfigError::timeout:
      return "the SDO timeout and the restart time must be > 0";
    case ConfigError::bits:
      return "the bit map is invalid";
  }
  return "?";
}

ConfigError check(const MasterConfig& c) noexcept {
  if (c.gateway_node < 1 || c.gateway_node > 127) return ConfigError::node;
  if (c.master_node < 1 || c.master_node > 127 || c.master_node == c.gateway_node) return ConfigError::master_node;
  if (c.sync_ms < 1 || c.sync_ms > 1000) return ConfigError::sync;
  if (c.master_heartbeat_ms < 1 || c.master_heartbeat_ms > 1000 || c.gateway_heartbeat_ms < 4 ||
      c.gateway_heartbeat_ms > 1000) {
    return ConfigError::heartbeat;
  }
  if (c.gateway_consumer_ms <= c.master_heartbeat_ms || c.consumer_timeout_ns <= c.gateway_heartbeat_ms * kMs) {
    return ConfigError::consumer;
  }
  if (c.sdo_timeout_ns <= 0 || c.restart_ns <= 0) return ConfigError::timeout;
  Meaning which = Meaning::none;
  if (flexisoft_gcan::check(c.bits, which) != MapError::ok) return ConfigError::bits;
  return ConfigError::ok;
}

const char* to_string(MasterState s) noexcept {
  switch (s) {
    case MasterState::waiting:
      return "waiting";
    case MasterState::configuring:
      return "configuring";
    case MasterState::starting:
      return "starting";
    case MasterState::operational:
      return "operational";
  }
  return "?";
}

const char* to_string(MasterEvent e) noexcept {
  switch (e) {
    case MasterEvent::none:
      return "none";
    case MasterEvent::heard:
      return "heard";
    case MasterEvent::configured:
      return "configured";
    case MasterEvent::sdo_failed:
      return "sdo_failed";
    case MasterEvent::operational:
      return "operational";
    case MasterEvent::left_operational:
      return "left_operational";
    case MasterEvent::heartbeat_lost:
      return "heartbeat_lost";
    case MasterEvent::heartbeat_back:
      return "heartbeat_back";
    case MasterEvent::rebooted:
      return "rebooted";
    case MasterEvent::emergency:
      return "emergency";
    case MasterEvent::bus_error:
      return "bus_error";
  }
  return "?";
}

Master::Master(const MasterConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(bus), clock_(clock), sdo_(bus, clock, cfg.sdo_timeout_ns > 0 ? cfg.sdo_timeout_ns : 1) {
  config_ok_ = check(cfg) == ConfigError::ok;
  const canopen::ConsumedNode node{cfg.gateway_node, cfg.consumer_timeout_ns > 0 ? cfg.consumer_timeout_ns : 1};
  // Never heard is `waiting`, not an event: the cell's word is no data.
  config_ok_ = hb_.configure(&node, 1, std::numeric_limits<std::int64_t>::max() / 4) && config_ok_;
}

void Master::start(std::int64_t now_ns) noexcept {
  hb_.start(now_ns);
  state_ = MasterState::waiting;
  heard_ = false;
  write_step_ = 0;
  image_ = {};
  retry_at_ns_ = next_sync_ns_ = next_heartbeat_ns_ = now_ns;
}

bool Master::write(const hal::CanFrame& f) noexcept {
  if (bus_.write(f, kWriteTimeoutNs).ok()) return true;
  ++stats_.write_errors;
  return false;
}

void Master::back_to_waiting(std::int64_t now) noexcept {
  state_ = MasterState::waiting;
  write_step_ = 0;
  retry_at_ns_ = now + cfg_.restart_ns;
}

MasterEvent Master::take(const canopen::Message& m, std::int64_t now) noexcept {
  using canopen::Kind;
  if (m.node != cfg_.gateway_node) {
    ++stats_.foreign;
    return MasterEvent::none;
  }
  switch (m.kind) {
    case Kind::tpdo:
      if (take_tpdo(m, cfg_.gateway_node, now, image_) == PdoError::ok) {
        ++stats_.tpdos;
      } else {
        ++stats_.bad_pdos;
      }
      return MasterEvent::none;
    case Kind::emcy:
      ++stats_.emergencies;
      emcy_code_ = m.error_code;
      return MasterEvent::emergency;
    case Kind::sdo_response:
      if (sdo_.busy()) sdo_result_ = sdo_.observe(m);
      return MasterEvent::none;
    case Kind::heartbeat:
      break;
    default:
      ++stats_.foreign;
      return MasterEvent::none;
  }
  if (m.remote) {
    ++stats_.foreign;
    return MasterEvent::none;
  }
  const canopen::HeartbeatEvent ev = hb_.observe(m, now);
  if (ev == canopen::HeartbeatEvent::boot_up) {
    // Pre-operational with its defaults again: configure it from the start,
    // and forget the process data from before.
    const bool again = heard_;
    heard_ = true;
    image_ = {};
    state_ = MasterState::configuring;
    write_step_ = 0;
    retry_at_ns_ = now;
    if (again) ++stats_.reboots;
    return again ? MasterEvent::rebooted : MasterEvent::heard;
  }
  if (!heard_) {
    // A gateway already running (in whatever state someone left it): reset
    // its communication now, and configure it from its defaults after the
    // boot-up that follows.
    retry_at_ns_ = now;
    return MasterEvent::none;
  }
  if (ev == canopen::HeartbeatEvent::returned) return MasterEvent::heartbeat_back;
  if (state_ == MasterState::starting && m.state == canopen::NmtState::operational) {
    state_ = MasterState::operational;
    return MasterEvent::operational;
  }
  if (state_ == MasterState::operational && m.state != canopen::NmtState::operational) {
    state_ = MasterState::starting;
    retry_at_ns_ = now + cfg_.restart_ns;
    return MasterEvent::left_operational;
  }
  return MasterEvent::none;
}

MasterEvent Master::configure_step(std::int64_t now) noexcept {
  if (state_ == MasterState::waiting && !heard_) {
    // Nothing heard: reset the gateway's communication, so that it boots
    // up with its defaults and is configured from them.
    if (now < retry_at_ns_) return MasterEvent::none;
    retry_at_ns_ = now + cfg_.restart_ns;
    ++stats_.nmt_resets;
    if (!write(canopen::encode_nmt(canopen::NmtCommand::reset_communication, cfg_.gateway_node))) {
      return MasterEvent::bus_error;
    }
    return MasterEvent::none;
  }
  if (state_ == MasterState::waiting) {
    const canopen::NodeStatus* s = hb_.status(cfg_.gateway_node);
    if (heard_ && s != nullptr && s->alive && now >= retry_at_ns_) state_ = MasterState::configuring;
    return MasterEvent::none;
  }
  if (state_ == MasterState::starting) {
    if (now >= retry_at_ns_) {
      ++stats_.nmt_starts;
      retry_at_ns_ = now + cfg_.restart_ns;
      if (!write(canopen::encode_nmt(canopen::NmtCommand::start, cfg_.gateway_node))) return MasterEvent::bus_error;
    }
    return MasterEvent::none;
  }
  if (state_ != MasterState::configuring) return MasterEvent::none;
  if (sdo_.busy()) {
    if (sdo_result_ == canopen::SdoResult::pending) sdo_result_ = sdo_.check(now);
    if (sdo_result_ == canopen::SdoResult::pending) return MasterEvent::none;
  }
  if (sdo_result_ != canopen::SdoResult::idle) {
    const canopen::SdoResult r = sdo_result_;
    sdo_result_ = canopen::SdoResult::idle;
    if (r != canopen::SdoResult::done) {
      ++stats_.sdo_failures;
      sdo_failure_ = r;
      back_to_waiting(now);
      return MasterEvent::sdo_failed;
    }
    ++write_step_;
  }
  if (write_step_ >= kConfigWrites) {
    ++stats_.configurations;
    ++stats_.nmt_starts;
    state_ = MasterState::starting;
    retry_at_ns_ = now + cfg_.restart_ns;
    if (!write(canopen::encode_nmt(canopen::NmtCommand::start, cfg_.gateway_node))) return MasterEvent::bus_error;
    return MasterEvent::configured;
  }
  const std::uint8_t n = cfg_.gateway_node;
  ++stats_.sdo_writes;
  if (write_step_ == 0) {
    sdo_result_ = sdo_.start_download(n, 0x1017, 0, cfg_.gateway_heartbeat_ms, 2);
  } else if (write_step_ == 1) {
    const std::uint32_t consumer = (std::uint32_t(cfg_.master_node) << 16) | cfg_.gateway_consumer_ms;
    sdo_result_ = sdo_.start_download(n, 0x1016, 1, consumer, 4);
  } else {
    const auto index = static_cast<std::uint16_t>(0x1800 + (write_step_ - 2));
    sdo_result_ = sdo_.start_download(n, index, 2, kSynchronous, 1);
  }
  if (sdo_result_ == canopen::SdoResult::bus_error) {
    ++stats_.write_errors;
    back_to_waiting(now);
    return MasterEvent::bus_error;
  }
  return MasterEvent::none;
}

MasterEvent Master::timers(std::int64_t now) noexcept {
  // Counted as sent only when the bus took them (a bus that is down refuses: write_errors).
  bool refused = false;
  const auto send = [&](const hal::CanFrame& f, std::uint64_t& sent) {
    if (write(f)) {
      ++sent;
    } else {
      refused = true;
    }
  };
  if (now >= next_heartbeat_ns_) {
    next_heartbeat_ns_ = std::max(next_heartbeat_ns_ + cfg_.master_heartbeat_ms * kMs, now);
    send(canopen::encode_heartbeat(cfg_.master_node, canopen::NmtState::operational), stats_.heartbeats_sent);
  }
  if (now >= next_sync_ns_) {
    next_sync_ns_ = std::max(next_sync_ns_ + cfg_.sync_ms * kMs, now);
    send(canopen::encode_sync(), stats_.syncs);
    if (state_ == MasterState::operational) {
      send(canopen::encode_pdo(cfg_.gateway_node, 1, false, outputs_.data(), kPdoBytes), stats_.rpdos);
    }
  }
  return refused ? MasterEvent::bus_error : MasterEvent::none;
}

MasterEvent Master::poll(std::int64_t wait_ns) noexcept {
  if (!config_ok_) return MasterEvent::none;
  MasterEvent first = MasterEvent::none;
  const auto note = [&first](MasterEvent e) {
    if (first == MasterEvent::none) first = e;
  };
  hal::CanFrame f;
  std::int64_t wait = wait_ns;
  for (int k = 0; k < kMaxFramesPerPoll && bus_.read(f, wait).ok(); ++k) {
    wait = 0;
    if (f.error) continue;  // the bus state is the bus's (hal::CanBus::state)
    canopen::Message m;
    if (canopen::decode(f, m) != canopen::DecodeError::ok) {
      ++stats_.bad_frames;
      continue;
    }
    note(take(m, f.t_ns > 0 ? f.t_ns : clock_.now_ns()));
  }
  const std::int64_t now = clock_.now_ns();
  if (hb_.check(now) == canopen::HeartbeatEvent::lost) {
    ++stats_.heartbeat_losses;
    note(MasterEvent::heartbeat_lost);
  }
  note(configure_step(now));
  note(timers(now));
  if (bus_.state() == hal::BusState::bus_off) note(MasterEvent::bus_error);
  return first;
}

LinkWord Master::word() const noexcept {
  LinkWord w;
  w.word = read_word(image_, cfg_.bits);
  const canopen::NodeStatus* s = hb_.status(cfg_.gateway_node);
  w.heartbeat_alive = s != nullptr && s->alive;
  // Operational as last heard, and heard within the consumer time.
  w.operational = w.heartbeat_alive && state_ == MasterState::operational && s->state == canopen::NmtState::operational;
  w.state = state_;
  return w;
}

}  // namespace sidestep::drivers::flexisoft_gcan
