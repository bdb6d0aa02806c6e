#include "emulator.hpp"

#include <cstring>

#include "sidestep/drivers/canopen/session.hpp"

namespace sidestep::drivers::canopen {

NodeEmulator::NodeEmulator(const NodeEmulatorConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(bus), clock_(clock), heartbeat_ms_(cfg.heartbeat_ms) {
  name_size_ = cfg.name == nullptr ? 0 : std::min<std::size_t>(std::strlen(cfg.name), 32);
}

bool NodeEmulator::try_send(const hal::CanFrame& f) noexcept {
  if (silent_) return false;
  if (bus_.write(f, 10'000'000).ok()) return true;
  ++stats_.send_failures;
  return false;
}

void NodeEmulator::answer_sdo(const Sdo& s) noexcept {
  ++stats_.sdo_requests;
  if (cfg_.silent_sdo) return;
  const std::uint8_t n = cfg_.node;
  const auto abort = [&](std::uint32_t code) {
    uploading_ = false;
    ++stats_.sdo_aborts_sent;
    send(encode_sdo_abort(n, true, s.index, s.subindex, code));
  };
  switch (s.service) {
    case SdoService::abort:
      uploading_ = false;
      ++stats_.sdo_aborts_received;
      return;
    case SdoService::initiate_upload:
      uploading_ = false;
      if (s.index == 0x1000 && s.subindex == 0)
        return send(encode_sdo_upload_response(n, s.index, 0, cfg_.device_type, 4));
      if (s.index == 0x1017 && s.subindex == 0)
        return send(encode_sdo_upload_response(n, s.index, 0, heartbeat_ms_, 2));
      if (s.index == 0x1018 && s.subindex == 1)
        return send(encode_sdo_upload_response(n, s.index, 1, cfg_.vendor_id, 4));
      if (std::uint32_t v = 0; hooks_ != nullptr) {
        std::uint8_t size = 0;
        if (hooks_->upload(s.index, s.subindex, v, size))
          return send(encode_sdo_upload_response(n, s.index, s.subindex, v, size));
      }
      if (s.index == 0x1008 && s.subindex == 0) {
        if (name_size_ <= 4) {
          std::uint32_t v = 0;
          for (std::size_t k = 0; k < name_size_; ++k) v |= std::uint32_t(std::uint8_t(cfg_.name[k])) << (8 * k);
          return send(encode_sdo_upload_response(n, s.index, 0, v, static_cast<std::uint8_t>(name_size_)));
        }
        uploading_ = true;
        toggle_ = false;
        sent_ = 0;
        segment_ = 0;
        return send(encode_sdo_upload_response_segmented(n, s.index, 0, static_cast<std::uint32_t>(name_size_)));
      }
      return abort(abort_code::no_object);
    case SdoService::upload_segment: {
      if (!uploading_) return abort(abort_code::invalid_command);
      if (s.toggle != toggle_) return abort(abort_code::toggle_not_alternated);
      const std::size_t k = std::min<std::size_t>(7, name_size_ - sent_);
      const bool last = sent_ + k == name_size_;
      const bool toggle = segment_ == cfg_.wrong_toggle_segment ? !toggle_ : toggle_;
      send(encode_sdo_upload_segment(n, toggle, reinterpret_cast<const std::uint8_t*>(cfg_.name) + sent_,
                                     static_cast<std::uint8_t>(k), last));
      sent_ += k;
      ++segment_;
      toggle_ = !toggle_;
      if (last) uploading_ = false;
      return;
    }
    case SdoService::initiate_download:
      uploading_ = false;
      if (!s.expedited) return abort(abort_code::invalid_command);
      if (s.index == 0x1017 && s.subindex == 0) {
        heartbeat_ms_ = static_cast<std::uint16_t>(s.value);
        next_heartbeat_ns_ = clock_.now_ns() + std::int64_t(heartbeat_ms_) * 1'000'000;
        return send(encode_sdo_download_response(n, s.index, 0));
      }
      if ((s.index == 0x1000 || s.index == 0x1008 || s.index == 0x1018)) return abort(abort_code::read_only);
      if (hooks_ != nullptr) {
        if (const std::uint32_t code = hooks_->download(s.index, s.subindex, s.value); code != 0) return abort(code);
        return send(encode_sdo_download_response(n, s.index, s.subindex));
      }
      return abort(abort_code::no_object);
    default:
      return abort(abort_code::invalid_command);
  }
}

void NodeEmulator::poll(std::int64_t timeout_ns) noexcept {
  const std::int64_t now = clock_.now_ns();
  if (!booted_ && !silent_) {
    booted_ = true;
    ++stats_.boot_ups;
    send(encode_heartbeat(cfg_.node, NmtState::boot_up));
    state_ = NmtState::preoperational;
    next_heartbeat_ns_ = now + std::int64_t(heartbeat_ms_) * 1'000'000;
  }
  hal::CanFrame f;
  std::int64_t wait = timeout_ns;
  while (bus_.read(f, wait).ok()) {
    wait = 0;
    Message m;
    if (silent_ || decode(f, m) != DecodeError::ok) continue;
    if (hooks_ != nullptr) hooks_->frame(m);
    if (m.kind == Kind::sdo_request && m.node == cfg_.node) answer_sdo(m.sdo);
    if (m.kind == Kind::nmt && (m.nmt_target == 0 || m.nmt_target == cfg_.node)) {
      ++stats_.nmt_commands;
      switch (m.nmt_command) {
        case NmtCommand::start:
          state_ = NmtState::operational;
          break;
        case NmtCommand::stop:
          state_ = NmtState::stopped;
          break;
        case NmtCommand::enter_preoperational:
          state_ = NmtState::preoperational;
          break;
        case NmtCommand::reset_node:
        case NmtCommand::reset_communication:
          booted_ = false;  // boot-up again at the next poll
          heartbeat_ms_ = cfg_.heartbeat_ms;
          break;
      }
    }
  }
  if (heartbeat_on_ && !silent_ && booted_ && heartbeat_ms_ > 0 && clock_.now_ns() >= next_heartbeat_ns_) {
    send(encode_heartbeat(cfg_.node, state_));
    ++stats_.heartbeats;
    next_heartbeat_ns_ += std::int64_t(heartbeat_ms_) * 1'000'000;
    if (next_heartbeat_ns_ <= clock_.now_ns())
      next_heartbeat_ns_ = clock_.now_ns() + std::int64_t(heartbeat_ms_) * 1'000'000;
  }
}

}  // namespace sidestep::drivers::canopen
