// The device side of the MTi-600 CAN output for tests and the simulation:
// an MTi on a CAN bus node sending, per sample, SampleTime, GroupCounter,
// StatusWord, Quaternion, RateOfTurn and Acceleration (the encoders of
// mti_can.hpp) at the configured period, with the orientation the owner
// sets. Faults: skipped samples (the SampleTime still advances), dropped
// frames, frames with a wrong DLC, unrelated traffic on the bus.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/xsens_mti_can/mti_can.hpp"

namespace sidestep::drivers::xsens_mti_can {

struct EmulatorConfig {
  std::uint32_t period_us = 10'000;
  int skip_every = 0;     ///< every Nth sample is not sent
  int drop_every = 0;     ///< every Nth frame is not sent
  int bad_dlc_every = 0;  ///< every Nth frame goes out one byte short
  int foreign_every = 0;  ///< every Nth sample, a frame on 0x123 (another device)
};

struct EmulatorStats {
  std::uint64_t samples = 0, skipped = 0, frames = 0, dropped = 0, bad_dlc = 0, foreign = 0, write_errors = 0;
};

class Emulator {
 public:
  Emulator(const EmulatorConfig& cfg, hal::CanBus& device_side, const hal::Clock& clock) noexcept;
  /// Sends the samples due by now.
  void poll() noexcept;
  /// The orientation (w, x, y, z) of the next samples.
  void set_quaternion(const std::array<double, 4>& wxyz) noexcept { q_ = wxyz; }
  /// The raw 16-bit quaternion the device sends for `wxyz` (rounded, clamped).
  [[nodiscard]] static std::array<std::int16_t, 4> raw_quaternion(const std::array<double, 4>& wxyz) noexcept;
  [[nodiscard]] const EmulatorStats& stats() const noexcept { return stats_; }

 private:
  void send(const Message& m) noexcept;
  EmulatorConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  std::array<double, 4> q_{1, 0, 0, 0};
  std::int64_t next_ns_ = -1;
  std::uint32_t time_us_ = 0;
  std::uint16_t counter_ = 0;
  std::uint64_t frame_index_ = 0;
  EmulatorStats stats_{};
};

}  // namespace sidestep::drivers::xsens_mti_can
