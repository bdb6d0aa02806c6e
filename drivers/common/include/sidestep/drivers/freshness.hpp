// sidestep drivers: one meaning of "stale" for every device session (the
// SICK scanner, the Xsens Xbus and MTi-600 CAN sessions, each Tech-IMU, each
// Liberty station).
//
// - A source is stale before its first sample, and whenever its last sample
//   is older than the limit: now - last > stale_after_ns.
// - The stale event is reported once per gap, and only after a sample, or
//   after the time from which the source is expected to speak (expect_from:
//   a Tech-IMU's calibration end), so that a source that never spoke is
//   reported too. Before either, a source is stale without an event (the
//   session reports a start-up failure or a timeout of its own).
// - The time is an argument: nothing here reads a clock (the session passes
//   its clock's time, so that tests and the simulation drive it by hand).
#pragma once

#include <cstdint>

namespace sidestep::drivers {

class FreshnessWatch {
 public:
  constexpr FreshnessWatch() noexcept = default;
  explicit constexpr FreshnessWatch(std::int64_t stale_after_ns) noexcept : limit_ns_(stale_after_ns) {}

  /// A sample at t_ns: fresh again (a later gap is reported anew).
  constexpr void sample(std::int64_t t_ns) noexcept {
    last_ns_ = t_ns;
    reported_ = false;
  }
  /// Forgets the last sample (the link went down, a new start-up): stale,
  /// with nothing to report until the next sample's gap.
  constexpr void reset() noexcept {
    last_ns_ = -1;
    expected_ns_ = -1;
    reported_ = false;
  }
  /// Forgets the last sample and expects the source from t_ns: stale until
  /// its first sample, and a gap counted from t_ns until then.
  constexpr void expect_from(std::int64_t t_ns) noexcept {
    reset();
    expected_ns_ = t_ns;
  }
  [[nodiscard]] constexpr bool stale(std::int64_t now_ns) const noexcept {
    return last_ns_ < 0 || now_ns - last_ns_ > limit_ns_;
  }
  /// True exactly once per gap: the first call at which a source that had
  /// a sample is older than the limit.
  [[nodiscard]] constexpr bool became_stale(std::int64_t now_ns) noexcept {
    const std::int64_t ref = since_ns();
    if (ref < 0 || reported_ || now_ns - ref <= limit_ns_) return false;
    reported_ = true;
    return true;
  }
  /// Where the current gap began: the last sample, else the time the source
  /// was expected from; -1 for neither.
  [[nodiscard]] constexpr std::int64_t since_ns() const noexcept { return last_ns_ >= 0 ? last_ns_ : expected_ns_; }
  /// How long until became_stale() would fire (for a poll's timeout), or
  /// -1 when it will not (nothing to count from, or this gap already reported).
  [[nodiscard]] constexpr std::int64_t until_stale_ns(std::int64_t now_ns) const noexcept {
    const std::int64_t ref = since_ns();
    if (ref < 0 || reported_) return -1;
    const std::int64_t left = ref + limit_ns_ + 1 - now_ns;
    return left > 0 ? left : 0;
  }
  /// The last sample's time (-1: none since the last reset).
  [[nodiscard]] constexpr std::int64_t last_ns() const noexcept { return last_ns_; }
  [[nodiscard]] constexpr std::int64_t limit_ns() const noexcept { return limit_ns_; }

 private:
  // reported_ first: after the int64_ts, GCC 12's -Wstringop-overflow at -O3
  // takes the stores of an array of sessions' stations for an overflow of
  // limit_ns_ (a false positive; drivers/polhemus_liberty's session).
  bool reported_ = false;
  std::int64_t limit_ns_ = 0;
  std::int64_t last_ns_ = -1;
  std::int64_t expected_ns_ = -1;
};

}  // namespace sidestep::drivers
