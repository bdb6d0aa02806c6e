#include "xsens_mti_can/emulator/emulator.hpp"

#include <algorithm>
#include <cmath>

namespace sidestep::drivers::xsens_mti_can {

Emulator::Emulator(const EmulatorConfig& cfg, hal::CanBus& device_side, const hal::Clock& clock) noexcept
    : cfg_(cfg), bus_(device_side), clock_(clock) {}

std::array<std::int16_t, 4> Emulator::raw_quaternion(const std::array<double, 4>& wxyz) noexcept {
  std::array<std::int16_t, 4> r{};
  for (int k = 0; k < 4; ++k) {
    const double v = std::clamp(std::round(wxyz[k] / kQuaternionScale), -32768.0, 32767.0);
    r[k] = static_cast<std::int16_t>(v);
  }
  return r;
}

void Emulator::send(const Message& m) noexcept {
  ++frame_index_;
  if (cfg_.drop_every > 0 && frame_index_ % std::uint64_t(cfg_.drop_every) == 0) {
    ++stats_.dropped;
    return;
  }
  hal::CanFrame f = encode(m);
  if (cfg_.bad_dlc_every > 0 && frame_index_ % std::uint64_t(cfg_.bad_dlc_every) == 0) {
    --f.size;
    ++stats_.bad_dlc;
  }
  if (bus_.write(f, 0).ok()) {
    ++stats_.frames;
  } else {
    ++stats_.write_errors;
  }
}

void Emulator::poll() noexcept {
  const std::int64_t now = clock_.now_ns();
  if (next_ns_ < 0) next_ns_ = now;
  const std::int64_t period_ns = std::int64_t(cfg_.period_us) * 1000;
  while (next_ns_ <= now) {
    next_ns_ += period_ns;
    time_us_ += cfg_.period_us;
    ++counter_;
    ++stats_.samples;
    if (cfg_.skip_every > 0 && stats_.samples % std::uint64_t(cfg_.skip_every) == 0) {
      ++stats_.skipped;
      continue;
    }
    Message m;
    m.id = Id::sample_time;
    m.sample_time_us = time_us_;
    send(m);
    m = Message{};
    m.id = Id::group_counter;
    m.group_counter = counter_;
    send(m);
    m = Message{};
    m.id = Id::status_word;
    m.status_word = 0x00000003;  // self test and filter valid
    send(m);
    m = Message{};
    m.id = Id::quaternion;
    const auto q = raw_quaternion(q_);
    for (int k = 0; k < 4; ++k) m.raw[k] = q[k];
    send(m);
    m = Message{};
    m.id = Id::rate_of_turn;
    m.raw = {51, -102, 256, 0};  // 0.0996, -0.1992, 0.5 rad/s
    send(m);
    m = Message{};
    m.id = Id::acceleration;
    m.raw = {0, 0, 2511, 0};  // 9.8086 m/s^2
    send(m);
    if (cfg_.foreign_every > 0 && stats_.samples % std::uint64_t(cfg_.foreign_every) == 0) {
      hal::CanFrame f;
      f.id = 0x123;
      f.size = 2;
      if (bus_.write(f, 0).ok()) ++stats_.foreign;
    }
  }
}

}  // namespace sidestep::drivers::xsens_mti_can
