// sidestep drivers: one meaning of "missed" for every device with a
// wrapping sequence counter (the SICK scan counter, the Xbus packet
// counter, the Liberty frame count, the FRI sequence counter).
//
// - The step between two counter values is taken the short way round: a
//   step of half the counter's range or more is backwards (sequence_step).
// - A forward step of 2..max_step means step - 1 values were missed. A
//   repeat (step 0), a step backwards or a step beyond max_step is a
//   device restart, not a gap: nothing is counted, and counting goes on
//   from the new value.
// - Before the first value, and after reset() (a reconnection), nothing is
//   missed.
#pragma once

#include <cstdint>
#include <limits>
#include <type_traits>

namespace sidestep::drivers {

/// Signed steps from `before` to `now` of an unsigned wrapping counter, in
/// [-2^(B-1), 2^(B-1)).
template <typename T>
[[nodiscard]] constexpr std::int64_t sequence_step(T now, T before) noexcept {
  static_assert(std::is_unsigned_v<T> && sizeof(T) <= 4, "an unsigned counter of at most 32 bits");
  using Signed = std::make_signed_t<T>;
  return static_cast<Signed>(static_cast<T>(now - before));
}

template <typename T>
class CounterGap {
 public:
  /// The largest forward step that is still one stream (default: half the range).
  static constexpr std::uint64_t kHalfRange = (std::uint64_t{std::numeric_limits<T>::max()} >> 1) + 1;

  constexpr CounterGap() noexcept = default;
  explicit constexpr CounterGap(std::uint64_t max_step) noexcept : max_step_(max_step) {}

  /// The next counter value: how many values were missed since the last one.
  constexpr std::uint64_t next(T counter) noexcept {
    std::uint64_t missed = 0;
    if (have_) {
      const std::int64_t step = sequence_step(counter, last_);
      if (step >= 2 && static_cast<std::uint64_t>(step) <= max_step_) missed = static_cast<std::uint64_t>(step) - 1;
    }
    have_ = true;
    last_ = counter;
    return missed;
  }
  /// A new stream (a reconnection): the next value starts counting afresh.
  constexpr void reset() noexcept { have_ = false; }
  [[nodiscard]] constexpr bool started() const noexcept { return have_; }

 private:
  std::uint64_t max_step_ = kHalfRange - 1;
  T last_ = 0;
  bool have_ = false;
};

}  // namespace sidestep::drivers
