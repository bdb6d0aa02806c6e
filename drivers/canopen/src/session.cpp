#include "sidestep/drivers/canopen/session.hpp"

#include <algorithm>

namespace sidestep::drivers::canopen {

const char* to_string(HeartbeatEvent e) noexcept {
  switch (e) {
    case HeartbeatEvent::none:
      return "none";
    case HeartbeatEvent::boot_up:
      return "boot-up";
    case HeartbeatEvent::state_changed:
      return "state changed";
    case HeartbeatEvent::lost:
      return "lost";
    case HeartbeatEvent::missing:
      return "missing";
    case HeartbeatEvent::returned:
      return "returned";
  }
  return "?";
}

bool HeartbeatConsumer::configure(const ConsumedNode* nodes, std::size_t count,
                                  std::int64_t startup_grace_ns) noexcept {
  count_ = 0;
  if (count > kMaxConsumedNodes || startup_grace_ns < 0) return false;
  for (std::size_t i = 0; i < count; ++i) {
    if (nodes[i].node < 1 || nodes[i].node > 127 || nodes[i].consumer_time_ns <= 0) return false;
    for (std::size_t j = 0; j < i; ++j) {
      if (nodes[j].node == nodes[i].node) return false;
    }
  }
  std::copy(nodes, nodes + count, nodes_.begin());
  count_ = count;
  grace_ns_ = startup_grace_ns;
  return true;
}

void HeartbeatConsumer::start(std::int64_t now_ns) noexcept {
  start_ns_ = now_ns;
  for (auto& s : status_) s = NodeStatus{};
}

const NodeStatus* HeartbeatConsumer::status(std::uint8_t node) const noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    if (nodes_[i].node == node) return &status_[i];
  }
  return nullptr;
}

bool HeartbeatConsumer::all_operational() const noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    if (!status_[i].alive || status_[i].state != NmtState::operational) return false;
  }
  return count_ > 0;
}

HeartbeatEvent HeartbeatConsumer::observe(const Message& m, std::int64_t now_ns) noexcept {
  if (m.kind != Kind::heartbeat || m.remote) return HeartbeatEvent::none;
  for (std::size_t i = 0; i < count_; ++i) {
    if (nodes_[i].node != m.node) continue;
    NodeStatus& s = status_[i];
    const bool was_alive = s.alive, was_heard = s.heard;
    const NmtState before = s.state;
    s.heard = s.alive = true;
    s.reported = false;
    s.last_ns = now_ns;
    s.state = m.state;
    event_node_ = m.node;
    if (m.state == NmtState::boot_up) {
      ++s.boot_ups;
      return HeartbeatEvent::boot_up;
    }
    ++s.heartbeats;
    if (was_heard && !was_alive) return HeartbeatEvent::returned;
    if (!was_heard && now_ns - start_ns_ > grace_ns_) return HeartbeatEvent::returned;  // after `missing`
    if (was_heard && before != m.state) return HeartbeatEvent::state_changed;
    return HeartbeatEvent::none;
  }
  return HeartbeatEvent::none;
}

HeartbeatEvent HeartbeatConsumer::check(std::int64_t now_ns) noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    NodeStatus& s = status_[i];
    if (s.reported) continue;
    if (!s.heard && now_ns - start_ns_ > grace_ns_) {
      s.reported = true;
      event_node_ = nodes_[i].node;
      return HeartbeatEvent::missing;
    }
    if (s.alive && now_ns - s.last_ns > nodes_[i].consumer_time_ns) {
      s.alive = false;
      s.reported = true;
      ++s.losses;
      event_node_ = nodes_[i].node;
      return HeartbeatEvent::lost;
    }
  }
  return HeartbeatEvent::none;
}

const char* to_string(SdoResult r) noexcept {
  switch (r) {
    case SdoResult::pending:
      return "pending";
    case SdoResult::done:
      return "done";
    case SdoResult::aborted:
      return "aborted";
    case SdoResult::timeout:
      return "timeout";
    case SdoResult::protocol:
      return "protocol error";
    case SdoResult::too_large:
      return "too large";
    case SdoResult::bus_error:
      return "bus error";
    case SdoResult::idle:
      return "idle";
  }
  return "?";
}

SdoResult SdoClient::send(const hal::CanFrame& f) noexcept {
  if (!bus_.write(f, timeout_ns_).ok()) {
    step_ = Step::idle;
    return SdoResult::bus_error;
  }
  deadline_ns_ = clock_.now_ns() + timeout_ns_;
  return SdoResult::pending;
}

SdoResult SdoClient::fail(SdoResult r, std::uint32_t code) noexcept {
  step_ = Step::idle;
  abort_code_ = code;
  (void)bus_.write(encode_sdo_abort(node_, false, index_, subindex_, code), timeout_ns_);
  if (r == SdoResult::timeout) ++stats_.timeouts;
  if (r == SdoResult::protocol || r == SdoResult::too_large) ++stats_.protocol_errors;
  return r;
}

SdoResult SdoClient::start_upload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept {
  if (node < 1 || node > 127) return SdoResult::protocol;
  node_ = node;
  index_ = index;
  subindex_ = subindex;
  value_ = 0;
  size_ = 0;
  abort_code_ = 0;
  step_ = Step::upload;
  ++stats_.requests;
  return send(encode_sdo_upload_request(node, index, subindex));
}

SdoResult SdoClient::start_download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                                    std::uint8_t size) noexcept {
  if (node < 1 || node > 127 || size < 1 || size > 4) return SdoResult::protocol;
  node_ = node;
  index_ = index;
  subindex_ = subindex;
  size_ = 0;
  abort_code_ = 0;
  step_ = Step::download;
  ++stats_.requests;
  return send(encode_sdo_download_expedited(node, index, subindex, value, size));
}

SdoResult SdoClient::handle(const Sdo& s) noexcept {
  if (s.service == SdoService::abort) {
    step_ = Step::idle;
    abort_code_ = s.abort_code;
    ++stats_.aborted;
    return SdoResult::aborted;
  }
  const bool names_object = s.index == index_ && s.subindex == subindex_;
  switch (step_) {
    case Step::upload:
      if (s.service != SdoService::initiate_upload || !names_object)
        return fail(SdoResult::protocol, abort_code::invalid_command);
      if (s.expedited) {
        value_ = s.value;
        size_ = s.size;
        for (std::size_t k = 0; k < size_; ++k) data_[k] = static_cast<std::uint8_t>(value_ >> (8 * k));
        step_ = Step::idle;
        ++stats_.done;
        return SdoResult::done;
      }
      announced_ = s.size_indicated ? s.size : 0;
      if (announced_ > kMaxSdoData) return fail(SdoResult::too_large, abort_code::out_of_memory);
      step_ = Step::upload_segments;
      toggle_ = false;
      ++stats_.segments;
      return send(encode_sdo_upload_segment_request(node_, toggle_));
    case Step::upload_segments: {
      if (s.service != SdoService::upload_segment) return fail(SdoResult::protocol, abort_code::invalid_command);
      if (s.toggle != toggle_) return fail(SdoResult::protocol, abort_code::toggle_not_alternated);
      if (size_ + s.segment_size > kMaxSdoData) return fail(SdoResult::too_large, abort_code::out_of_memory);
      std::copy(s.segment.begin(), s.segment.begin() + s.segment_size,
                data_.begin() + static_cast<std::ptrdiff_t>(size_));
      size_ += s.segment_size;
      if (s.last) {
        step_ = Step::idle;
        if (announced_ != 0 && size_ != announced_) {  // the server ended the transfer: nothing to abort
          ++stats_.protocol_errors;
          return SdoResult::protocol;
        }
        ++stats_.done;
        return SdoResult::done;
      }
      toggle_ = !toggle_;
      ++stats_.segments;
      return send(encode_sdo_upload_segment_request(node_, toggle_));
    }
    case Step::download:
      if (s.service != SdoService::initiate_download || !names_object)
        return fail(SdoResult::protocol, abort_code::invalid_command);
      step_ = Step::idle;
      ++stats_.done;
      return SdoResult::done;
    case Step::idle:
      break;
  }
  return SdoResult::idle;
}

SdoResult SdoClient::observe(const Message& m) noexcept {
  if (step_ == Step::idle) return SdoResult::idle;
  if (m.kind != Kind::sdo_response || m.node != node_) {
    ++stats_.other_frames;
    return SdoResult::pending;
  }
  return handle(m.sdo);
}

SdoResult SdoClient::check(std::int64_t now_ns) noexcept {
  if (step_ == Step::idle) return SdoResult::idle;
  if (now_ns >= deadline_ns_) return fail(SdoResult::timeout, abort_code::timed_out);
  return SdoResult::pending;
}

SdoResult SdoClient::poll(std::int64_t wait_ns) noexcept {
  if (step_ == Step::idle) return SdoResult::idle;
  hal::CanFrame f;
  const std::int64_t now = clock_.now_ns();
  const hal::IoResult r = bus_.read(f, std::max<std::int64_t>(0, std::min(wait_ns, deadline_ns_ - now)));
  if (r.ok()) {
    Message m;
    if (decode(f, m) == DecodeError::ok) {
      const SdoResult s = observe(m);
      if (s != SdoResult::pending) return s;
    } else {
      ++stats_.other_frames;
    }
  } else if (r.status != hal::IoStatus::timeout) {
    step_ = Step::idle;
    return SdoResult::bus_error;
  }
  return check(clock_.now_ns());
}

SdoResult SdoClient::finish() noexcept {
  SdoResult r = SdoResult::pending;
  while (r == SdoResult::pending) r = poll(timeout_ns_);
  return r;
}

}  // namespace sidestep::drivers::canopen
