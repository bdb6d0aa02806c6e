// The Xbus session with an Xsens MTi: an explicit state machine for
// connect, configure (GoToConfig, ReqDID, SetOutputConfiguration,
// GoToMeasurement, each acknowledged), stream and reconnect, driven by
// poll(). It talks over any hal::ByteStream that can reopen itself: a
// SerialStream on /dev/ttyUSBn, /dev/ttyACMn or a Bluetooth /dev/rfcommN,
// or a pty in tests. A device may already be streaming when we connect:
// its MTData2 frames are counted and ignored until the configuration is
// done, and GoToConfig is repeated until it is acknowledged. Every deadline
// reads the clock it is given. Nothing allocates after construction.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/counter_gap.hpp"
#include "sidestep/drivers/freshness.hpp"
#include "sidestep/drivers/xsens_xbus/xbus.hpp"
#include "sidestep/drivers/link_state.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::xsens_xbus {

struct SessionConfig {
  /// The outputs to configure; the default: packet counter, SampleTimeFine
  /// and status with every packet, quaternion, acceleration and rate of
  /// turn (float32, ENU) at `rate_hz`.
  std::uint16_t rate_hz = 100;
  std::int64_t reply_timeout_ns = 200'000'000;      ///< per configuration request, before it is sent again
  int attempts = 5;                                 ///< sends of one request before the session reconnects
  std::int64_t stale_after_ns = 50'000'000;         ///< no sample for this long: stale
  std::int64_t reconnect_after_ns = 1'000'000'000;  ///< no sample for this long while streaming: reconnect
  std::int64_t backoff_initial_ns = 100'000'000;
  std::int64_t backoff_max_ns = 2'000'000'000;
};

/// The output list SessionConfig asks for.
[[nodiscard]] std::size_t default_outputs(std::uint16_t rate_hz, std::array<OutputConfigEntry, 8>& out) noexcept;

using State = LinkState;
using drivers::to_string;

/// The session's events: the stream sessions' one set (drivers/common/link_state.hpp).
using Event = LinkEvent;

struct SessionStats {
  std::uint64_t connect_attempts = 0, connects = 0, disconnects = 0;
  std::uint64_t requests_sent = 0, resends = 0, reply_timeouts = 0, device_errors = 0;
  std::uint64_t samples = 0;
  std::uint64_t samples_while_configuring = 0;  ///< MTData2 of a device already streaming, ignored
  std::uint64_t parse_errors = 0;               ///< MTData2 frames that failed to parse
  std::uint64_t missed = 0;                     ///< gaps in the packet counter
  std::uint64_t other_frames = 0;               ///< neither the awaited reply nor a sample
  std::uint64_t output_mismatches = 0;          ///< the device acknowledged another output list than we sent
  std::uint64_t stale_events = 0;
};

struct Sample {
  MtData2 data{};
  std::int64_t t_ns = 0;  ///< host receive time on the session's clock
};

class Session {
 public:
  Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept;

  /// One step: connects when due, sends the pending request (again after
  /// its timeout), waits up to `timeout_ns` for bytes and handles them.
  /// Returns at the first event, or `none` after the timeout.
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] const Sample& sample() const noexcept { return sample_; }
  [[nodiscard]] std::uint32_t device_id() const noexcept { return device_id_; }
  /// True at `now_ns` (the session's clock) while not streaming, or no
  /// sample for stale_after_ns (drivers/common's FreshnessWatch).
  [[nodiscard]] bool stale(std::int64_t now_ns) const noexcept {
    return state_ != State::streaming || fresh_.stale(now_ns);
  }
  [[nodiscard]] const SessionStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const DeframerStats& framing() const noexcept { return deframer_.stats(); }
  [[nodiscard]] std::uint8_t last_device_error() const noexcept { return device_error_; }
  [[nodiscard]] hal::IoResult last_io() const noexcept { return last_io_; }

 private:
  enum class Step : std::uint8_t { goto_config, req_did, set_outputs, goto_measurement, done };
  [[nodiscard]] Event send_step(std::int64_t now) noexcept;
  [[nodiscard]] Event handle(const Frame& f, std::int64_t now) noexcept;
  [[nodiscard]] Event drop(std::int64_t now) noexcept;

  SessionConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  hal::Reconnector reconnector_;
  State state_ = State::disconnected;
  Step step_ = Step::goto_config;
  bool sent_ = false;
  int sends_ = 0;
  std::int64_t deadline_ns_ = 0;
  FreshnessWatch fresh_;  ///< the samples' freshness: stale before the first, the event once per gap
  std::int64_t stream_start_ns_ = 0;
  CounterGap<std::uint16_t> counter_{};  ///< the packet counter
  std::uint32_t device_id_ = 0;
  std::uint8_t device_error_ = 0;
  std::array<OutputConfigEntry, 8> outputs_{};
  std::size_t output_count_ = 0;
  SessionStats stats_{};
  hal::IoResult last_io_{};
  Deframer deframer_;
  Frame frame_{};
  Sample sample_{};
  std::array<std::uint8_t, 1024> rx_{};
  std::array<std::uint8_t, 256> tx_{};
};

}  // namespace sidestep::drivers::xsens_xbus
