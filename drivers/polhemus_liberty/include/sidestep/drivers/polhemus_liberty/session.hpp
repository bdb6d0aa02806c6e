// The session with a Polhemus Liberty: an explicit state machine for
// connect, configure, stream (continuous or polled) and reconnect, driven
// by poll(), over any hal::ByteStream that can reopen itself (a
// SerialStream on /dev/ttyS0 or the tracker's USB tty, a pty in tests).
//
// The Liberty acknowledges no command; it answers a command it refuses
// with an error record. So the session writes its configuration at once —
// P (ends the continuous output of a tracker already streaming), F1
// (binary), U0 (inches), O*,2,7,8,9 (position, quaternion, timestamp,
// frame count) and, if asked, the rate — waits `settle_ns` for an error
// record, then starts the output: C (continuous) or one P per poll period.
// Records that arrive while configuring (a tracker already streaming) are
// counted and ignored. A record is handed out only if it parses by our
// output list, names an expected station, and is plausible (a unit
// quaternion within `quaternion_tolerance`, a finite position within
// `max_range_m` of the source): the records carry no checksum, so these
// checks are what stands between a corrupted byte and a sample. Every
// deadline reads the clock it is given. Nothing allocates.
#pragma once

#include <array>
#include <cstdint>

#include "sidestep/drivers/counter_gap.hpp"
#include "sidestep/drivers/freshness.hpp"
#include "sidestep/drivers/polhemus_liberty/liberty.hpp"
#include "sidestep/drivers/link_state.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::polhemus_liberty {

enum class Mode : std::uint8_t { continuous, polled };

struct SessionConfig {
  /// The stations (1-based) expected: bit k-1 for station k. Records of
  /// others are counted and dropped.
  std::uint16_t stations = 0x0001;
  Mode mode = Mode::continuous;
  int rate_hz = 0;                                  ///< 120 or 240 to set it; 0 leaves the tracker's (240 by default)
  std::int64_t poll_period_ns = 10'000'000;         ///< polled mode: one P per period
  std::int64_t settle_ns = 100'000'000;             ///< after the configuration, before output starts
  std::int64_t stale_after_ns = 50'000'000;         ///< a station without a sample this long: stale
  std::int64_t reconnect_after_ns = 1'000'000'000;  ///< no record at all this long: reconnect (and configure again)
  std::int64_t write_timeout_ns = 100'000'000;
  std::int64_t backoff_initial_ns = 100'000'000;
  std::int64_t backoff_max_ns = 2'000'000'000;
  double max_range_m = 5.0;            ///< farther from the source: implausible (the Liberty's range is a few metres)
  double quaternion_tolerance = 1e-3;  ///< | |q| - 1 | above this: implausible
};

using State = LinkState;
using drivers::to_string;

/// The session's events: the stream sessions' one set (drivers/common/link_state.hpp).
using Event = LinkEvent;

struct SessionStats {
  std::uint64_t connect_attempts = 0, connects = 0, disconnects = 0;
  std::uint64_t commands_sent = 0, polls_sent = 0;
  std::uint64_t samples = 0;
  std::uint64_t records_while_configuring = 0;  ///< a tracker already streaming: ignored
  std::uint64_t device_errors = 0;              ///< records with the error byte set
  std::uint64_t parse_errors = 0;               ///< records of another size than our output list's
  std::uint64_t implausible = 0;                ///< not a unit quaternion, or a position out of range or not finite
  std::uint64_t other_stations = 0;             ///< records of stations not expected
  std::uint64_t missed = 0;                     ///< frame-count gaps, per station
  std::uint64_t no_reply = 0;                   ///< polled: a poll some expected station did not answer before the next
  std::uint64_t stale_events = 0;
};

struct Sample {
  Record record{};
  std::int64_t t_ns = 0;  ///< host receive time on the session's clock
};

class Session {
 public:
  Session(const SessionConfig& cfg, hal::ByteStream& link, const hal::Clock& clock) noexcept;

  /// One step: connects when due, configures, sends the poll when due,
  /// waits up to `timeout_ns` for bytes and handles them. Returns at the
  /// first event, or `none` after the timeout.
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] const Sample& sample() const noexcept { return sample_; }
  /// Whether station `s` (1-based) is stale at `now_ns` (the session's
  /// clock): not streaming, or no sample for stale_after_ns (drivers/common's
  /// FreshnessWatch).
  [[nodiscard]] bool stale(int s, std::int64_t now_ns) const noexcept;
  [[nodiscard]] int event_station() const noexcept { return event_station_; }
  [[nodiscard]] const SessionStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const DeframerStats& framing() const noexcept { return deframer_.stats(); }
  [[nodiscard]] std::uint8_t last_device_error() const noexcept { return device_error_; }
  [[nodiscard]] char last_error_command() const noexcept { return error_command_; }
  [[nodiscard]] hal::IoResult last_io() const noexcept { return last_io_; }

 private:
  struct Station {
    FreshnessWatch fresh;               ///< its samples (the limit set at construction)
    CounterGap<std::uint32_t> count{};  ///< the frame count
    bool answered = false;              ///< polled: answered the last poll
  };
  [[nodiscard]] bool expected(int s) const noexcept {
    return s >= 1 && s <= kMaxStations && ((cfg_.stations >> (s - 1)) & 1U) != 0;
  }
  [[nodiscard]] Event send_configuration(std::int64_t now) noexcept;
  [[nodiscard]] Event start_output(std::int64_t now) noexcept;
  [[nodiscard]] Event send_poll(std::int64_t now) noexcept;
  [[nodiscard]] Event handle(const Frame& f, std::int64_t now) noexcept;
  [[nodiscard]] Event timers(std::int64_t now) noexcept;
  [[nodiscard]] Event drop(std::int64_t now) noexcept;
  [[nodiscard]] bool write(std::size_t n) noexcept;
  [[nodiscard]] bool plausible(const Record& r) const noexcept;

  SessionConfig cfg_;
  hal::ByteStream& link_;
  const hal::Clock& clock_;
  hal::Reconnector reconnector_;
  OutputList list_;
  State state_ = State::disconnected;
  std::int64_t settle_until_ns_ = 0;
  std::int64_t next_poll_ns_ = 0;
  std::int64_t last_record_ns_ = 0;
  bool poll_outstanding_ = false;
  int event_station_ = 0;
  std::uint8_t device_error_ = 0;
  char error_command_ = 0;
  std::array<Station, kMaxStations> stations_{};
  SessionStats stats_{};
  hal::IoResult last_io_{};
  Deframer deframer_;
  Frame frame_{};
  Record record_{};
  Sample sample_{};
  std::array<std::uint8_t, 512> rx_{};
  std::array<std::uint8_t, 64> tx_{};
};

}  // namespace sidestep::drivers::polhemus_liberty
