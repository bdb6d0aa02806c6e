// sidestep drivers: the CAN output of the Xsens MTi-600 family
// (../shared/reference/protocols.md, "Xsens MTi-600 series CAN output").
//
//   11-bit identifiers, CAN 2.0 data frames; multi-byte values big-endian,
//   the measurements signed 16-bit with a fixed scale:
//     0x005 SampleTime     u32 microseconds                     DLC 4
//     0x006 GroupCounter   u16                                  DLC 2
//     0x011 StatusWord     u32                                  DLC 4
//     0x021 Quaternion     q0 q1 q2 q3 (w x y z), 2^-15         DLC 8
//     0x022 EulerAngles    roll pitch yaw, 1/128 deg            DLC 6
//     0x032 RateOfTurn     x y z, 1/512 rad/s                   DLC 6
//     0x034 Acceleration   x y z, 1/256 m/s^2                   DLC 6
//     0x041 MagneticField  x y z, raw (the reference gives no scale)  DLC 6
//     0x051 Temperature    1/256 degC                           DLC 2
//   A sample starts with its SampleTime frame; the others of the sample
//   follow it.
//
// The device is configured (which messages, which rate, its identifiers)
// with Xsens' tools over Xbus; on CAN it only sends. This driver listens:
// a pure frame decoder with error values, an assembler that groups frames
// into samples, a session that counts and reports staleness, and the
// encoders for the device emulator. Nothing allocates.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/freshness.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::xsens_mti_can {

enum class Id : std::uint16_t {
  sample_time = 0x005,
  group_counter = 0x006,
  status_word = 0x011,
  quaternion = 0x021,
  euler = 0x022,
  rate_of_turn = 0x032,
  acceleration = 0x034,
  magnetic_field = 0x041,
  temperature = 0x051,
};

inline constexpr double kQuaternionScale = 1.0 / 32768.0;  ///< 2^-15
inline constexpr double kEulerScaleDeg = 1.0 / 128.0;
inline constexpr double kRateScale = 1.0 / 512.0;  ///< rad/s
inline constexpr double kAccScale = 1.0 / 256.0;   ///< m/s^2
inline constexpr double kTempScale = 1.0 / 256.0;  ///< degC

enum class DecodeError : std::uint8_t {
  ok,
  not_data_frame,  ///< an error frame
  fd_frame,
  extended_id,
  remote_frame,
  unknown_id,  ///< not one of the MTi's message identifiers
  bad_length,  ///< the wrong DLC for the message
};

[[nodiscard]] const char* to_string(DecodeError e) noexcept;

/// One frame's content.
struct Message {
  Id id = Id::sample_time;
  std::uint32_t sample_time_us = 0;
  std::uint16_t group_counter = 0;
  std::uint32_t status_word = 0;
  std::array<std::int16_t, 4> raw{};  ///< the signed 16-bit values as sent (quaternion w x y z; x y z; temperature)
};

[[nodiscard]] DecodeError decode(const hal::CanFrame& f, Message& out) noexcept;
/// The inverse (the emulator, the tests).
[[nodiscard]] hal::CanFrame encode(const Message& m) noexcept;

/// One sample: the fields its frames carried, scaled to SI units.
struct Sample {
  std::uint32_t sample_time_us = 0;
  bool has_group_counter = false, has_status = false, has_quaternion = false, has_euler = false;
  bool has_rate_of_turn = false, has_acceleration = false, has_magnetic_field = false, has_temperature = false;
  std::uint16_t group_counter = 0;
  std::uint32_t status_word = 0;
  std::array<double, 4> quaternion_wxyz{};
  std::array<double, 3> euler_deg{}, rate_of_turn_radps{}, acceleration_mps2{};
  std::array<std::int16_t, 3> magnetic_field_raw{};
  double temperature_c = 0;
  std::int64_t t_ns = 0;  ///< receive time of its SampleTime frame (the bus's clock)
};

/// Groups decoded frames into samples. A SampleTime frame closes the open
/// sample (handed out) and opens the next; a frame before any SampleTime,
/// or a second frame of the same kind within a sample, is counted and
/// dropped.
class Assembler {
 public:
  enum class Result : std::uint8_t { none, sample, orphan, duplicate };
  /// Feeds one decoded frame received at t_ns. On `sample`, sample() holds
  /// the sample that just closed.
  [[nodiscard]] Result feed(const Message& m, std::int64_t t_ns) noexcept;
  /// Closes the open sample (no more frames will come): true and sample()
  /// if there was one.
  [[nodiscard]] bool flush() noexcept;
  [[nodiscard]] const Sample& sample() const noexcept { return done_; }

 private:
  Sample open_{};
  Sample done_{};
  bool have_open_ = false;
};

enum class Event : std::uint8_t { none, sample, stale };

[[nodiscard]] const char* to_string(Event e) noexcept;

struct SessionConfig {
  std::int64_t stale_after_ns = 50'000'000;
  /// The sample period the device is configured for (its SampleTime steps
  /// by this much, +- half of it; a larger step counts the samples missed).
  std::uint32_t period_us = 10'000;
};

struct SessionStats {
  std::uint64_t frames = 0, samples = 0, decode_errors = 0, other_ids = 0;
  std::uint64_t orphans = 0, duplicates = 0, missed = 0, implausible = 0, error_frames = 0, stale_events = 0;
};

/// Listens to one MTi on a CAN bus: samples with a plausible quaternion
/// (norm 1 +- 0.05, where the sample has one) are handed out; gaps in the
/// SampleTime are counted; no sample for stale_after_ns is `stale`, once
/// per gap. The sample is handed out when the next one's SampleTime comes
/// (one period of latency), the device does not mark a sample's end.
class Session {
 public:
  Session(const SessionConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept;
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;
  [[nodiscard]] const Sample& sample() const noexcept { return sample_; }
  /// True at `now_ns` (the session's clock) when no sample came for
  /// stale_after_ns, or none yet (drivers/common's FreshnessWatch).
  [[nodiscard]] bool stale(std::int64_t now_ns) const noexcept { return fresh_.stale(now_ns); }
  [[nodiscard]] const SessionStats& stats() const noexcept { return stats_; }

 private:
  [[nodiscard]] Event take(const Sample& s) noexcept;
  SessionConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  Assembler assembler_;
  Sample sample_{};
  FreshnessWatch fresh_;  ///< the samples' freshness: stale before the first, the event once per gap
  bool have_time_ = false;
  std::uint32_t last_time_us_ = 0;
  SessionStats stats_{};
};

}  // namespace sidestep::drivers::xsens_mti_can
