// sidestep hal: a latest-value mailbox (a triple buffer), for a value one
// thread keeps producing and another only ever wants the newest of: an I/O
// thread's person estimate or robot state to the real-time thread.
//
// Wait-free on both sides, for any T: three slots, one owned by the writer
// (back), one by the reader (front) and one in the middle. The writer fills
// its back slot and swaps it with the middle one; the reader, when the
// middle holds something new, swaps its front slot with it. Each swap is one
// atomic exchange, so neither side ever waits for, or retries because of,
// the other (a seqlock's reader retries while a writer is inside, and a
// SCHED_FIFO reader above a preempted writer can spin forever: not here).
// A value is never torn, and the reader never goes back to an older value.
//
// Memory orders: `state_` holds the middle slot's index and a "fresh" bit.
// - publish: the writer's stores into its back slot happen before its
//   exchange(acq_rel) that hands the slot over (release); the acquire half
//   makes the slot it gets back, which the reader last read, safe to
//   overwrite;
// - take: the reader's exchange(acq_rel) acquires the writer's stores into
//   the slot it receives, and releases its own reads of the slot it hands
//   back;
// - the reader's first look at the fresh bit is relaxed: it only decides
//   whether to exchange, and the exchange is what orders the data.
// Read-modify-write operations only, no standalone fences: ThreadSanitizer
// models them, so its verdict on the stress test means something.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

#include "sidestep/hal/spsc_ring.hpp"  // kCacheLine

namespace sidestep::hal {

/// What Mailbox::take found.
enum class MailboxTake : std::uint8_t {
  empty,  ///< nothing was ever published: front() holds a default value
  fresh,  ///< a value published since the last take: front() is it
  same,   ///< nothing new since the last take: front() is the value taken then
};

template <typename T>
class Mailbox {
  static_assert(std::is_nothrow_copy_assignable_v<T>, "values are copied without throwing");
  static_assert(std::is_nothrow_default_constructible_v<T>, "the slots are built up front");

 public:
  // --- writer side (one thread) ---

  /// The writer's own slot, to fill in place (large values need no copy);
  /// then publish(). Holds whatever the reader handed back: overwrite it.
  [[nodiscard]] T& back() noexcept { return slots_[back_].value; }

  /// Hands the back slot to the reader as the newest value.
  void publish() noexcept {
    const std::uint64_t n = published_.load(std::memory_order_relaxed) + 1;
    published_.store(n, std::memory_order_relaxed);
    slots_[back_].sequence = n;
    const std::uint8_t previous = state_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = static_cast<std::uint8_t>(previous & kIndex);
  }

  /// Copies `value` into the back slot and publishes it.
  void publish(const T& value) noexcept {
    back() = value;
    publish();
  }

  // --- reader side (one thread) ---

  /// Moves the newest published value, if any new, to front().
  [[nodiscard]] MailboxTake take() noexcept {
    if ((state_.load(std::memory_order_relaxed) & kFresh) != 0) {
      const std::uint8_t previous = state_.exchange(front_, std::memory_order_acq_rel);
      front_ = static_cast<std::uint8_t>(previous & kIndex);
      ++taken_;
      return MailboxTake::fresh;
    }
    return taken_ == 0 ? MailboxTake::empty : MailboxTake::same;
  }

  /// The value last taken (a default value before the first).
  [[nodiscard]] const T& front() const noexcept { return slots_[front_].value; }
  /// The publication number of front(): 1 for the first value published,
  /// 0 before any. The reader sees how many it skipped from the gaps.
  [[nodiscard]] std::uint64_t front_sequence() const noexcept { return slots_[front_].sequence; }

  /// Values published so far (either side).
  [[nodiscard]] std::uint64_t published() const noexcept { return published_.load(std::memory_order_relaxed); }
  /// Fresh takes so far (the reader's count).
  [[nodiscard]] std::uint64_t taken() const noexcept { return taken_; }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  struct Slot {
    T value{};
    std::uint64_t sequence = 0;
  };
  struct alignas(kCacheLine) Padded : Slot {};

  std::array<Padded, 3> slots_{};
  alignas(kCacheLine) std::atomic<std::uint8_t> state_{1};  // the middle slot is 1, nothing fresh
  std::atomic<std::uint64_t> published_{0};
  alignas(kCacheLine) std::uint8_t back_ = 0;   // the writer's
  alignas(kCacheLine) std::uint8_t front_ = 2;  // the reader's
  std::uint64_t taken_ = 0;
};

}  // namespace sidestep::hal
