// The device side of the Tech-IMU CAN protocol for tests and the
// simulation: several IMUs on the far node of a CAN bus (a CanLoopback
// node, or a SocketCanBus on vcan). It reads the host's frames with the
// driver's own decode_command and answers as protocols.md describes: `c`
// with one frame on NID + 16, an output-mode code by starting that mode
// (calibrating first, for the quaternion modes, with no replies meanwhile),
// `s` by stopping, a poll by each IMU in a mode sending its sample split
// into 8-byte frames on NID + 16. Faults: absent IMUs, unanswered checks,
// an IMU that falls silent, dropped and extra reply frames, NaN values, and
// a sample whose later frames come only after the next poll.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/technaid_can/session.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::technaid_can {

struct EmulatedImu {
  std::uint8_t nid = 1;
  bool absent = false;          ///< answers nothing
  int silent_after_polls = -1;  ///< stops answering polls after this many (-1: never)
};

struct EmulatorConfig {
  std::array<EmulatedImu, kMaxImus> imus{};
  std::size_t imu_count = 0;
  std::int64_t calibration_ns = 6'000'000'000;
  int unanswered_checks = 0;  ///< the first N `c` are not answered
  int drop_frame_every = 0;   ///< every Nth reply frame is not sent
  int extra_frame_every = 0;  ///< after every Nth sample, one more frame
  int nan_every = 0;          ///< every Nth sample carries a NaN
  /// Every Nth sample sends its first frame at once and the others just
  /// before its IMU answers the next poll (a device, or a bus, that held
  /// them back for a poll period).
  int late_tail_every = 0;
};

struct EmulatorStats {
  std::uint64_t commands = 0, polls = 0, checks_answered = 0, samples_sent = 0, frames_sent = 0;
  std::uint64_t dropped_frames = 0, extra_frames = 0, nan_samples = 0, late_tails = 0, bad_frames = 0, write_errors = 0;
};

class Emulator {
 public:
  Emulator(const EmulatorConfig& cfg, hal::CanBus& device_side, const hal::Clock& clock) noexcept;
  /// Reads and answers the host's frames, waiting up to `timeout_ns` for the first.
  void poll(std::int64_t timeout_ns) noexcept;
  /// The orientation (x, y, z, w) IMU i reports from now on.
  void set_quaternion(std::size_t i, const std::array<float, 4>& xyzw) noexcept;
  /// The mode IMU i is in (Code::stop: none).
  [[nodiscard]] Code mode(std::size_t i) const noexcept { return imus_[i].mode; }
  [[nodiscard]] bool calibrating(std::size_t i) const noexcept;
  /// The measurement IMU i would send now.
  [[nodiscard]] Measurement measurement(std::size_t i) const noexcept;
  [[nodiscard]] const EmulatorStats& stats() const noexcept { return stats_; }

 private:
  struct Imu {
    Code mode = Code::stop;
    std::int64_t calibrated_at_ns = 0;
    int polls = 0;
    std::array<float, 4> q{0.F, 0.F, 0.F, 1.F};
    std::array<hal::CanFrame, kMaxReplyFrames> held{};  ///< a late tail, sent before the next reply
    std::size_t held_count = 0;
  };
  void answer(const Command& c, std::int64_t now) noexcept;
  void reply(std::size_t i) noexcept;
  void write(const hal::CanFrame& f) noexcept;

  EmulatorConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  std::array<Imu, kMaxImus> imus_{};
  int checks_ = 0;
  std::uint64_t frames_ = 0;
  EmulatorStats stats_{};
};

}  // namespace sidestep::drivers::technaid_can
