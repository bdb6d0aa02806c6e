// sidestep hal: the clock seam. Monotonic time in integer nanoseconds, so
// that tests can drive time by hand and nothing else reads a clock.
#pragma once

#include <cstdint>

namespace sidestep::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Monotonic time (ns); never goes backwards.
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;
};

/// CLOCK_MONOTONIC.
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
};

/// A clock a test sets by hand.
class ManualClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return t_ns_; }
  void set_ns(std::int64_t t) noexcept { t_ns_ = t; }
  void advance_ns(std::int64_t dt) noexcept { t_ns_ += dt; }

 private:
  std::int64_t t_ns_ = 0;
};

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`, resuming
/// after signals. Returns 0 or the errno of clock_nanosleep.
[[nodiscard]] int sleep_until_ns(std::int64_t deadline_ns) noexcept;

}  // namespace sidestep::hal
