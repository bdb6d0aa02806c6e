// sidestep hal: the clock seam. Monotonic time in integer nanoseconds.
// Every deadline in hal and the drivers reads the clock it was given, so
// that tests and the simulation drive time by hand (ManualClock) and
// nothing else reads a clock.
#pragma once

#include <cstdint>

namespace sidestep::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Monotonic time (ns); never goes backwards.
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;
  /// Whether waiting on this clock passes its time: true for a real clock.
  /// False for a clock that its owner moves (ManualClock): then no wait on
  /// it blocks (I/O polls without waiting, sleeps return at once), and the
  /// owner calls again after moving the clock.
  [[nodiscard]] virtual bool can_wait() const noexcept { return true; }
  /// Sleeps until now_ns() >= deadline_ns where the clock can wait;
  /// returns at once where it cannot.
  virtual void sleep_until_ns(std::int64_t deadline_ns) const noexcept = 0;
};

/// CLOCK_MONOTONIC.
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
  void sleep_until_ns(std::int64_t deadline_ns) const noexcept override;
};

/// The process's CLOCK_MONOTONIC. Every hal and driver object takes its
/// clock as an argument (none defaults to this one): a session on one clock
/// over a stream on another does not compile by accident.
[[nodiscard]] const Clock& monotonic_clock() noexcept;

/// A clock a test (or the simulation) sets by hand. Nothing waits on it:
/// I/O against it only takes what is already there, and every deadline is
/// in this clock's time, which only its owner advances.
class ManualClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return t_ns_; }
  [[nodiscard]] bool can_wait() const noexcept override { return false; }
  void sleep_until_ns(std::int64_t) const noexcept override {}
  void set_ns(std::int64_t t) noexcept { t_ns_ = t; }
  void advance_ns(std::int64_t dt) noexcept { t_ns_ += dt; }

 private:
  std::int64_t t_ns_ = 0;
};

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`, resuming
/// after signals. Returns 0 or the errno of clock_nanosleep.
[[nodiscard]] int sleep_until_ns(std::int64_t deadline_ns) noexcept;

}  // namespace sidestep::hal
