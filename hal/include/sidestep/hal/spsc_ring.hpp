// sidestep hal: a single-producer, single-consumer ring of fixed capacity,
// for records the real-time thread hands to a slower thread (the cell's
// trace and events to its log writer, a tool's lines to its printer).
//
// Wait-free on both sides: push and pop are a bounded number of loads and
// stores, never a lock, never a loop on the other side's progress. A full
// ring refuses the record and counts it (dropped()); nothing is lost
// silently and the producer never waits for the consumer.
//
// Memory orders (the only shared state is `head_` and `tail_`):
// - the producer writes the slot, then publishes it with head_.store(release);
//   the consumer's head_.load(acquire) makes the slot's bytes visible before
//   it reads them;
// - the consumer reads the slot, then frees it with tail_.store(release); the
//   producer's tail_.load(acquire) orders its next write to that slot after
//   the consumer's read;
// - each side reads its own index relaxed (only it writes it) and keeps a
//   cached copy of the other's, refreshed only when the cache says full or
//   empty, so the common case touches no shared cache line.
// No standalone fences: ThreadSanitizer models these acquire/release pairs,
// so its verdict on the stress test means something.
//
// Indices count up without wrapping the slot (64-bit: at a record every
// nanosecond they would wrap after 584 years); the slot is index % Capacity.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

namespace sidestep::hal {

/// One cache line: keeps the two sides' indices apart.
inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity > 0, "a ring holds at least one record");
  static_assert(std::is_nothrow_copy_assignable_v<T>, "records are copied in and out without throwing");
  static_assert(std::is_nothrow_default_constructible_v<T>, "the slots are built up front");

 public:
  static constexpr std::size_t capacity() noexcept { return Capacity; }

  /// Producer side. Copies `record` into the ring; false (and counted) when
  /// the ring is full.
  [[nodiscard]] bool push(const T& record) noexcept {
    const std::uint64_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_cache_ >= Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (h - tail_cache_ >= Capacity) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[h % Capacity] = record;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side. Copies the oldest record into `out`; false when empty.
  [[nodiscard]] bool pop(T& out) noexcept {
    const std::uint64_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (t == head_cache_) return false;
    }
    out = slots_[t % Capacity];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }

  /// Records pushed so far (either side may read it; exact on the producer's).
  [[nodiscard]] std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  /// Records popped so far.
  [[nodiscard]] std::uint64_t popped() const noexcept { return tail_.load(std::memory_order_acquire); }
  /// Records refused because the ring was full (written by the producer only).
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Records waiting, as the calling side sees it (a lower bound for the
  /// consumer, an upper bound for the producer).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(h >= t ? h - t : 0);
  }

 private:
  // The producer's line: what it writes, and its cache of the consumer's index.
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  // The consumer's line.
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;
  alignas(kCacheLine) std::array<T, Capacity> slots_{};
};

}  // namespace sidestep::hal
