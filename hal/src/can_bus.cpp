// sidestep hal: what every CanBus shares (frame checks, filters, the bus
// state from error frames) and the in-process CanLoopback.
#include <algorithm>
#include <cerrno>
#include <chrono>

#include "sidestep/hal/can_bus.hpp"

namespace sidestep::hal {

bool valid_can_frame(const CanFrame& f) noexcept {
  if (f.error) return !f.fd && !f.remote && f.size == 8 && (f.id & ~kCanErrMask) == 0;
  if ((f.id & ~(f.extended ? kCanEffMask : kCanSffMask)) != 0) return false;
  if (f.remote) return !f.fd && f.size <= 8;
  if (f.fd) return is_can_fd_size(f.size);
  return f.size <= 8 && !f.brs && !f.esi;
}

bool can_filter_pass(std::span<const CanFilter> filters, const CanFrame& f) noexcept {
  if (filters.empty() || f.error) return true;
  return std::any_of(filters.begin(), filters.end(), [&](const CanFilter& c) {
    const std::uint32_t mask = c.mask & (c.extended ? kCanEffMask : kCanSffMask);
    const bool match = (f.id & mask) == (c.id & mask) && f.extended == c.extended;
    return match != c.invert;
  });
}

const char* to_string(BusState s) noexcept {
  switch (s) {
    case BusState::active:
      return "error-active";
    case BusState::warning:
      return "error-warning";
    case BusState::passive:
      return "error-passive";
    case BusState::bus_off:
      return "bus-off";
  }
  return "?";
}

BusState next_bus_state(BusState now, const CanFrame& f) noexcept {
  if (!f.error) return now;
  if ((f.id & can_err::bus_off) != 0) return BusState::bus_off;
  if ((f.id & can_err::restarted) != 0) return BusState::active;
  if ((f.id & can_err::controller) != 0 && f.size >= 2) {
    const std::uint8_t c = f.data[1];
    if ((c & (can_err::controller_rx_passive | can_err::controller_tx_passive)) != 0) return BusState::passive;
    if ((c & (can_err::controller_rx_warning | can_err::controller_tx_warning)) != 0) return BusState::warning;
    if ((c & can_err::controller_active) != 0) return BusState::active;
  }
  return now;
}

void account_received(const CanFrame& f, BusState& state, CanStats& stats) noexcept {
  if (!f.error) {
    ++stats.received;
    return;
  }
  const BusState next = next_bus_state(state, f);
  if (next == BusState::bus_off && state != BusState::bus_off) ++stats.bus_off;
  state = next;
  ++stats.error_frames;
}

// ---- CanLoopback ----

CanLoopback::Node* CanLoopback::attach() noexcept {
  const std::lock_guard lock(mutex_);
  if (attached_ == kMaxNodes) return nullptr;
  Node& n = nodes_[attached_++];
  n.bus_ = this;
  return &n;
}

void CanLoopback::Node::deliver(const CanFrame& f) noexcept {
  if (!can_filter_pass({filters_.data(), filter_count_}, f)) {
    ++stats_.filtered;
    return;
  }
  if (count_ == kRingFrames) {
    ++stats_.dropped;
    return;
  }
  ring_[(head_ + count_) % kRingFrames] = f;
  ++count_;
}

void CanLoopback::inject_error(const CanFrame& f) noexcept {
  CanFrame e = f;
  e.error = true;
  e.fd = e.remote = e.extended = false;
  e.size = 8;
  e.t_ns = clock_->now_ns();
  {
    const std::lock_guard lock(mutex_);
    for (std::size_t i = 0; i < attached_; ++i) nodes_[i].deliver(e);
  }
  arrived_.notify_all();
}

IoResult CanLoopback::Node::read(CanFrame& out, std::int64_t timeout_ns) noexcept {
  if (bus_ == nullptr) return {IoStatus::not_open, 0, 0};
  const Clock& clock = *bus_->clock_;
  const std::int64_t deadline = clock.now_ns() + std::max<std::int64_t>(timeout_ns, 0);
  std::unique_lock lock(bus_->mutex_);
  for (;;) {
    if (count_ > 0) {
      out = ring_[head_];
      head_ = (head_ + 1) % kRingFrames;
      --count_;
      account_received(out, state_, stats_);
      return {IoStatus::ok, 1, 0};
    }
    const std::int64_t left = deadline - clock.now_ns();
    if (left <= 0 || !clock.can_wait()) return {IoStatus::timeout, 0, 0};
    bus_->arrived_.wait_for(lock, std::chrono::nanoseconds(left));
  }
}

IoResult CanLoopback::Node::write(const CanFrame& frame, std::int64_t timeout_ns) noexcept {
  (void)timeout_ns;  // the loopback never blocks a writer: a full ring drops at the reader
  if (bus_ == nullptr) return {IoStatus::not_open, 0, 0};
  if (!valid_can_frame(frame) || frame.error || (frame.fd && !bus_->fd_)) {
    ++stats_.rejected;
    return {IoStatus::error, 0, EINVAL};
  }
  CanFrame f = frame;
  f.t_ns = bus_->clock_->now_ns();
  {
    const std::lock_guard lock(bus_->mutex_);
    for (std::size_t i = 0; i < bus_->attached_; ++i) {
      if (&bus_->nodes_[i] != this) bus_->nodes_[i].deliver(f);
    }
    ++stats_.sent;
  }
  bus_->arrived_.notify_all();
  return {IoStatus::ok, 1, 0};
}

IoResult CanLoopback::Node::set_filters(std::span<const CanFilter> filters) noexcept {
  if (bus_ == nullptr) return {IoStatus::not_open, 0, 0};
  if (filters.size() > kMaxCanFilters) return {IoStatus::error, 0, EINVAL};
  const std::lock_guard lock(bus_->mutex_);
  std::copy(filters.begin(), filters.end(), filters_.begin());
  filter_count_ = filters.size();
  return {IoStatus::ok, 0, 0};
}

BusState CanLoopback::Node::state() const noexcept {
  if (bus_ == nullptr) return state_;
  const std::lock_guard lock(bus_->mutex_);
  return state_;
}

bool CanLoopback::Node::fd_enabled() const noexcept { return bus_ != nullptr && bus_->fd_; }

}  // namespace sidestep::hal
