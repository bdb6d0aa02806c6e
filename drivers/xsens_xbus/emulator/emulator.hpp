// The device side of Xbus for tests, the tool's tests and the simulation:
// an MTi on the far end of a byte stream (a pty's master side, a socket).
// It reads the host's commands with the driver's own Deframer, answers
// them as the MTi-300 recordings do (GoToConfig, ReqDID, ReqFWRev,
// SetOutputConfiguration echoed, GoToMeasurement), and in measurement mode
// streams MTData2 at the configured quaternion rate with the orientation
// the owner sets. Faults: already streaming at start, unanswered
// GoToConfig, an Error reply to SetOutputConfiguration, corrupted
// checksums, garbage between frames, skipped samples.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/xsens_xbus/xbus.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::xsens_xbus {

struct EmulatorConfig {
  std::uint32_t device_id = 0x037003F8;      ///< the recorded MTi-300's
  bool streaming_at_start = false;           ///< in measurement mode (100 Hz) before any command
  int unanswered_goto_config = 0;            ///< the first N GoToConfig are lost (no effect, no acknowledgement)
  bool reject_output_configuration = false;  ///< answer SetOutputConfiguration with Error 0x04
  int corrupt_every = 0;                     ///< flip a payload byte of every Nth MTData2 frame
  int garbage_every = 0;                     ///< three noise bytes before every Nth MTData2 frame
  int skip_every = 0;                        ///< every Nth sample is not sent (the counter still counts)
};

struct EmulatorStats {
  std::uint64_t commands = 0, acks = 0, samples_sent = 0, corrupted = 0, skipped = 0, write_errors = 0;
};

class Emulator {
 public:
  Emulator(const EmulatorConfig& cfg, hal::ByteStream& device_side, const hal::Clock& clock) noexcept;
  /// Reads and answers the host's commands (waiting up to `timeout_ns`),
  /// then sends the samples due by now.
  void poll(std::int64_t timeout_ns) noexcept;
  /// The orientation (w, x, y, z), acceleration and rate of turn of the next samples.
  void set_motion(const std::array<double, 4>& q, const std::array<double, 3>& acc,
                  const std::array<double, 3>& gyro) noexcept;
  /// Faults while running: no samples at all (a sensor gone quiet), and
  /// every Nth sample's payload corrupted (0: none), as corrupt_every.
  void set_silent(bool on) noexcept { silent_ = on; }
  void set_corrupt_every(int n) noexcept { cfg_.corrupt_every = n; }
  [[nodiscard]] bool measuring() const noexcept { return measuring_; }
  [[nodiscard]] std::uint16_t rate_hz() const noexcept { return rate_hz_; }
  [[nodiscard]] const EmulatorStats& stats() const noexcept { return stats_; }

 private:
  void answer(const Frame& f, std::int64_t now) noexcept;
  void send(std::uint8_t m, std::span<const std::uint8_t> payload) noexcept;
  void send_sample() noexcept;

  EmulatorConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  Deframer deframer_;
  Frame frame_{};
  bool measuring_ = false;
  bool silent_ = false;
  std::uint16_t rate_hz_ = 100;
  std::int64_t next_sample_ns_ = 0;
  std::uint16_t counter_ = 0;
  std::uint32_t sample_time_fine_ = 0;
  int goto_configs_ = 0;
  std::array<double, 4> q_{1, 0, 0, 0};
  std::array<double, 3> acc_{0, 0, 9.81};
  std::array<double, 3> gyro_{};
  EmulatorStats stats_{};
  std::array<std::uint8_t, 1024> rx_{};
  std::array<std::uint8_t, kMaxFrame> tx_{};
};

}  // namespace sidestep::drivers::xsens_xbus
