// sidestep hal: the real-time loop's clock. Who clocks the cycle is a
// property of the robot link:
// - the host (KST at its rate, the simulation): PeriodicLoop in timer mode
//   sleeps to absolute deadlines start + k * period on the clock it was
//   given, so a late wake-up never shifts the grid;
// - the robot (FRI: the controller sends a monitoring datagram every send
//   period and expects the answer within it): PeriodicLoop over a
//   CycleSource wakes when the source's event arrives, and a source that
//   stays silent past period + watchdog is a timeout, the loop's value for
//   "the robot stopped clocking".
// Either way wait() returns a Tick that says what happened (on time, an
// overrun with the whole periods it skipped, a watchdog trip, a timeout, an
// error), and the loop counts them; nothing is logged from it.
//
// Time is integer nanoseconds of the injected clock. The clock is
// mandatory: there is no default.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/datagram.hpp"

namespace sidestep::hal {

/// What a CycleSource's wait found.
enum class CycleEvent : std::uint8_t {
  arrived,  ///< the event that clocks the cycle (the controller's datagram)
  timeout,  ///< nothing by the deadline
  error,    ///< the source failed (see the source's own last error)
};

/// Whatever clocks the cycle from outside the host. wait_cycle blocks until
/// the event or the absolute deadline (on the loop's clock).
class CycleSource {
 public:
  virtual ~CycleSource() = default;
  [[nodiscard]] virtual CycleEvent wait_cycle(std::int64_t deadline_ns) noexcept = 0;
};

/// A CycleSource over one datagram peer: a cycle is one datagram from it,
/// kept in the source's buffer for the loop's owner to parse (FRI's
/// monitoring message). Datagrams from others are the Datagram's to drop
/// and count (UdpLink's wrong_source).
class DatagramCycleSource final : public CycleSource {
 public:
  static constexpr std::size_t kCapacity = 2048;
  DatagramCycleSource(Datagram& link, const Clock& clock) noexcept : link_(link), clock_(clock) {}
  [[nodiscard]] CycleEvent wait_cycle(std::int64_t deadline_ns) noexcept override;
  /// The last datagram received (valid until the next wait_cycle).
  [[nodiscard]] std::span<const std::uint8_t> datagram() const noexcept { return {buf_.data(), size_}; }
  /// Its receive time on the link's clock.
  [[nodiscard]] std::int64_t received_ns() const noexcept { return received_ns_; }
  [[nodiscard]] IoStatus last_error() const noexcept { return last_error_; }

 private:
  Datagram& link_;
  const Clock& clock_;
  std::array<std::uint8_t, kCapacity> buf_{};
  std::size_t size_ = 0;
  std::int64_t received_ns_ = 0;
  IoStatus last_error_ = IoStatus::ok;
};

/// How timer mode waits for a deadline: by default the loop sleeps on its
/// clock. A host-clocked link that must read its replies meanwhile (the KST
/// session) waits by handling them until the deadline.
class DeadlineWait {
 public:
  virtual ~DeadlineWait() = default;
  /// Returns at `deadline_ns` on the loop's clock, or earlier when the owner
  /// has reason to (its link stopped).
  virtual void wait_until(std::int64_t deadline_ns) noexcept = 0;
};

struct LoopConfig {
  std::int64_t period_ns = 1'000'000;  ///< the cycle (timer mode), or the source's expected period
  /// Timer mode: a wake-up later than this past its deadline trips the
  /// watchdog (the tick says so; the owner decides). Source mode: silence
  /// longer than period + watchdog is a timeout.
  std::int64_t watchdog_ns = 1'000'000;
  /// Checks the configuration: a positive period, a non-negative watchdog.
  [[nodiscard]] bool valid() const noexcept { return period_ns > 0 && watchdog_ns >= 0; }
};

enum class TickStatus : std::uint8_t {
  on_time,   ///< woke at the deadline (or on the source's event) within the watchdog
  overrun,   ///< the work ran past the next deadline: no sleep, `skipped` whole periods passed
  watchdog,  ///< woke later than the watchdog allows past the deadline
  timeout,   ///< source mode: nothing clocked the cycle within period + watchdog
  error,     ///< source mode: the source failed; or the loop was not started / badly configured
};

struct Tick {
  std::uint64_t cycle = 0;       ///< cycles that began so far, this one included (timeouts are not cycles)
  std::int64_t deadline_ns = 0;  ///< when this cycle was due (source mode: previous arrival + period)
  std::int64_t woke_ns = 0;      ///< when wait() returned
  std::int64_t lateness_ns = 0;  ///< woke - deadline (negative: the source was early)
  std::int64_t interval_ns = 0;  ///< since the previous cycle began
  std::uint64_t skipped = 0;     ///< whole periods passed without a cycle (overrun, or the source's gap)
  TickStatus status = TickStatus::error;
};

struct LoopStats {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  std::uint64_t skipped_periods = 0;
  std::uint64_t watchdog_trips = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t errors = 0;
  std::int64_t max_lateness_ns = 0;
};

class PeriodicLoop {
 public:
  /// Timer mode: the host clocks the cycle.
  PeriodicLoop(const Clock& clock, const LoopConfig& config) noexcept : clock_(clock), config_(config) {}
  /// Timer mode, waiting through `wait` instead of sleeping (it must outlive the loop).
  PeriodicLoop(const Clock& clock, const LoopConfig& config, DeadlineWait& wait) noexcept
      : clock_(clock), config_(config), wait_(&wait) {}
  /// Source mode: `source` clocks the cycle (it must outlive the loop).
  PeriodicLoop(const Clock& clock, const LoopConfig& config, CycleSource& source) noexcept
      : clock_(clock), config_(config), source_(&source) {}

  [[nodiscard]] bool host_clocked() const noexcept { return source_ == nullptr; }
  [[nodiscard]] const LoopConfig& config() const noexcept { return config_; }

  /// Anchors the grid: the first cycle is due one period after `start_ns`
  /// (timer mode); in source mode the first event is awaited until
  /// start_ns + period + watchdog. False on a bad configuration.
  [[nodiscard]] bool start(std::int64_t start_ns) noexcept;

  /// Blocks until the next cycle is due (or the source's event), and says
  /// what happened. Never blocks past the deadline plus the clock's own
  /// wake-up latency; on a clock that cannot wait (ManualClock) it returns
  /// at once.
  [[nodiscard]] Tick wait() noexcept;

  [[nodiscard]] const LoopStats& stats() const noexcept { return stats_; }
  /// Whether start() anchored the grid.
  [[nodiscard]] bool started() const noexcept { return started_; }
  /// Timer mode: when the next cycle is due.
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return deadline_ns_ + config_.period_ns; }

  /// For another thread: whether the loop has not begun a cycle for longer
  /// than period + watchdog as of `now_ns` (the loop's thread is stuck, or
  /// the source silent). False before start().
  [[nodiscard]] bool watchdog_expired(std::int64_t now_ns) const noexcept;

 private:
  [[nodiscard]] Tick wait_timer() noexcept;
  [[nodiscard]] Tick wait_source() noexcept;
  void begin_cycle(Tick& t) noexcept;

  const Clock& clock_;
  LoopConfig config_;
  CycleSource* source_ = nullptr;
  DeadlineWait* wait_ = nullptr;
  bool started_ = false;
  std::int64_t deadline_ns_ = 0;    // the current cycle's deadline (timer), or its arrival (source)
  std::int64_t last_cycle_ns_ = 0;  // when the current cycle began
  std::uint64_t cycle_ = 0;
  LoopStats stats_{};
  std::atomic<std::int64_t> last_kick_ns_{0};
};

[[nodiscard]] const char* to_string(TickStatus status) noexcept;

}  // namespace sidestep::hal
