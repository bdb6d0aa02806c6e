// The Tech-IMU session: several IMUs on one CAN bus, driven by poll().
//
//   checking     `c` to the broadcast id, resent after check_timeout_ns up
//                to check_attempts times; an IMU that answers (any frame on
//                its NID + 16) is present. Then, present or not, every
//                configured IMU is started (an absent one may come up later).
//   starting     `s` to each IMU, settle_ns, then its mode command.
//   calibrating  calibration_ns after a mode that carries the quaternion
//                (the reference: about 6 s; the IMU must not move). An IMU
//                is not trusted before its calibration is over.
//   streaming    a poll (0x3F, DLC 0) every poll_period_ns; each IMU's
//                frames received (the frame's t_ns, not when it is read)
//                within reply_window_ns after the poll are reassembled into
//                one sample. The protocol carries no sequence number, so a
//                sample is handed out only when its round closes (the
//                window over, or the next poll due) with exactly its bytes:
//                a round with more frames than the sample held a frame of
//                another round (a late tail), and is dropped as misaligned.
//                A sample that is not finite, or whose quaternion's norm is
//                not 1 +- 0.05, is dropped and counted. An IMU without a
//                sample for restart_after_ns is sent its mode command again
//                (and calibrates again).
//   bus_off      the controller went bus-off: nothing is written; the
//                session streams again when the bus is back (the IMUs keep
//                their mode).
//
// Every deadline reads the clock it is given (a ManualClock in tests).
// Events are values, drops are counted, nothing allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "sidestep/drivers/freshness.hpp"
#include "sidestep/drivers/technaid_can/techimu.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/clock.hpp"

namespace sidestep::drivers::technaid_can {

inline constexpr std::size_t kMaxImus = 8;

struct ImuConfig {
  std::uint8_t nid = 1;
  Code mode = Code::quaternion;
};

struct SessionConfig {
  std::array<ImuConfig, kMaxImus> imus{};
  std::size_t imu_count = 0;
  std::int64_t poll_period_ns = 10'000'000;  ///< 100 Hz
  std::int64_t reply_window_ns = 8'000'000;  ///< a reply frame later than this after its poll is late
  std::int64_t check_timeout_ns = 100'000'000;
  int check_attempts = 5;
  std::int64_t settle_ns = 100'000'000;  ///< between `s` and the mode command
  std::int64_t calibration_ns = 6'500'000'000;
  std::int64_t stale_after_ns = 50'000'000;
  std::int64_t restart_after_ns = 1'000'000'000;
  std::int64_t write_timeout_ns = 2'000'000;
};

enum class ConfigError : std::uint8_t {
  none,
  no_imus,
  too_many,
  bad_nid,  ///< above kMaxNid
  duplicate_nid,
  id_collision,     ///< one IMU's reply id (NID + 16) is another's NID: its replies would be commands
  not_output_mode,  ///< a mode without samples (s, c, v)
  bad_timing,       ///< a period or timeout <= 0, or the reply window not shorter than the poll period
};

[[nodiscard]] ConfigError validate(const SessionConfig& cfg) noexcept;
[[nodiscard]] const char* to_string(ConfigError e) noexcept;

enum class State : std::uint8_t { invalid_config, checking, starting, calibrating, streaming, bus_off };

enum class Event : std::uint8_t {
  none,
  present,        ///< every configured IMU answered the check
  missing,        ///< the check is over and some IMUs did not answer (imu_present())
  started,        ///< the mode commands are sent (calibration follows where it applies)
  streaming,      ///< polling
  sample,         ///< a new sample is in sample()
  stale,          ///< IMU event_index() has had no sample for stale_after_ns (once per gap)
  restarted,      ///< IMU event_index() was sent its mode command again
  bus_off,        ///< the controller went bus-off
  bus_recovered,  ///< the bus is back: polling again
};

[[nodiscard]] const char* to_string(State s) noexcept;
[[nodiscard]] const char* to_string(Event e) noexcept;

struct Sample {
  std::size_t index = 0;  ///< in SessionConfig::imus
  std::uint8_t nid = 0;
  Measurement m{};
  std::int64_t t_ns = 0;       ///< the session clock when its last frame came
  std::int64_t poll_t_ns = 0;  ///< when the poll it answers was sent
};

struct ImuStatus {
  bool present = false;               ///< answered the last check
  std::int64_t trusted_from_ns = -1;  ///< calibration over
  FreshnessWatch fresh;               ///< its samples, expected from trusted_from_ns
  std::uint64_t samples = 0, no_reply = 0, incomplete = 0, bad_values = 0, misaligned = 0, restarts = 0;
};

struct SessionStats {
  std::uint64_t checks_sent = 0, commands_sent = 0, polls_sent = 0, write_failures = 0;
  std::uint64_t samples = 0;
  std::uint64_t bad_values = 0;          ///< samples dropped: not finite, or a quaternion of the wrong norm
  std::uint64_t during_calibration = 0;  ///< samples dropped: the IMU was still calibrating
  std::uint64_t incomplete = 0;          ///< a round ended with part of a sample
  std::uint64_t no_reply = 0;            ///< a round ended with nothing from a started IMU
  std::uint64_t overflow_frames = 0;     ///< reply frames beyond the sample's size
  std::uint64_t misaligned = 0;          ///< samples dropped: their round carried more frames than the sample
  std::uint64_t late_frames = 0;         ///< reply frames outside a poll's reply window
  std::uint64_t other_frames = 0;        ///< frames on ids that are no configured IMU's reply id
  std::uint64_t error_frames = 0, bus_off = 0, restarts = 0, stale_events = 0;
};

class Session {
 public:
  Session(const SessionConfig& cfg, hal::CanBus& bus, const hal::Clock& clock) noexcept;

  /// One step: sends what is due, waits up to `timeout_ns` for frames and
  /// handles them. Returns at the first event, or `none` after the timeout.
  [[nodiscard]] Event poll(std::int64_t timeout_ns) noexcept;

  [[nodiscard]] State state() const noexcept { return state_; }
  [[nodiscard]] ConfigError config_error() const noexcept { return config_error_; }
  [[nodiscard]] const Sample& sample() const noexcept { return sample_; }
  [[nodiscard]] std::size_t event_index() const noexcept { return event_index_; }
  [[nodiscard]] std::size_t imu_count() const noexcept { return cfg_.imu_count; }
  [[nodiscard]] const ImuStatus& imu(std::size_t i) const noexcept { return imus_[i < kMaxImus ? i : 0]; }
  /// True at `now_ns` (the session's clock) unless IMU i is streaming,
  /// calibrated and had a sample within stale_after_ns (drivers/common's
  /// FreshnessWatch).
  [[nodiscard]] bool stale(std::size_t i, std::int64_t now_ns) const noexcept;
  [[nodiscard]] const SessionStats& stats() const noexcept { return stats_; }

 private:
  [[nodiscard]] Event step(std::int64_t now) noexcept;
  [[nodiscard]] Event handle(const hal::CanFrame& f, std::int64_t now) noexcept;
  /// Reads what the bus already holds, then closes the open round.
  [[nodiscard]] Event close_round(std::int64_t now) noexcept;
  /// Hands out the closed round's samples, one per call.
  [[nodiscard]] Event deliver() noexcept;
  [[nodiscard]] std::int64_t next_deadline(std::int64_t now) const noexcept;
  bool send(const hal::CanFrame& f) noexcept;
  void start_imu(std::size_t i, std::int64_t now) noexcept;
  [[nodiscard]] int index_of_reply(std::uint32_t id) const noexcept;

  SessionConfig cfg_;
  hal::CanBus& bus_;
  const hal::Clock& clock_;
  ConfigError config_error_ = ConfigError::none;
  State state_ = State::checking;
  int checks_ = 0;
  std::int64_t deadline_ns_ = 0;  ///< the current state's next step
  std::int64_t poll_t_ns_ = -1;   ///< the current round's poll
  bool round_open_ = false;
  std::size_t event_index_ = 0;
  std::array<ImuStatus, kMaxImus> imus_{};
  std::array<Reassembler, kMaxImus> rx_{};
  std::array<bool, kMaxImus> overflowed_{};          ///< this round, IMU i sent more than its sample
  std::array<std::int64_t, kMaxImus> last_rx_ns_{};  ///< receive time of IMU i's last frame this round
  std::size_t deliver_next_ = kMaxImus;              ///< the closed round's next IMU to hand out
  Sample sample_{};
  SessionStats stats_{};
};

}  // namespace sidestep::drivers::technaid_can
