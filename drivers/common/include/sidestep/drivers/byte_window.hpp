// sidestep drivers: the fixed buffer under every stream deframer (SICK
// CoLa A/B, Xsens Xbus, Polhemus Liberty). Bytes arrive in arbitrary chunks
// (push); the deframer reads the unconsumed bytes in place (data, size,
// operator[]) and consumes whole frames or the garbage it skips. Nothing is
// allocated: the window is an array of Capacity bytes, and a push that does
// not fit behind the unconsumed bytes first moves them to the front.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace sidestep::drivers {

template <std::size_t Capacity>
class ByteWindow {
 public:
  static constexpr std::size_t kCapacity = Capacity;

  /// Appends as much of `bytes` as fits; returns how many it took (fewer
  /// only when the window is full of unconsumed bytes).
  std::size_t push(std::span<const std::uint8_t> bytes) noexcept {
    if (begin_ > 0 && end_ + bytes.size() > Capacity) {
      std::memmove(buf_.data(), buf_.data() + begin_, end_ - begin_);
      end_ -= begin_;
      begin_ = 0;
    }
    const std::size_t n = std::min(bytes.size(), Capacity - end_);
    if (n > 0) std::memcpy(buf_.data() + end_, bytes.data(), n);
    end_ += n;
    return n;
  }
  /// The unconsumed bytes.
  [[nodiscard]] const std::uint8_t* data() const noexcept { return buf_.data() + begin_; }
  [[nodiscard]] std::size_t size() const noexcept { return end_ - begin_; }
  [[nodiscard]] bool empty() const noexcept { return end_ == begin_; }
  /// Holds Capacity unconsumed bytes: no push can take more.
  [[nodiscard]] bool full() const noexcept { return size() == Capacity; }
  /// The i-th unconsumed byte (i < size()).
  [[nodiscard]] std::uint8_t operator[](std::size_t i) const noexcept { return buf_[begin_ + i]; }
  [[nodiscard]] std::span<const std::uint8_t> view(std::size_t from, std::size_t n) const noexcept {
    return {buf_.data() + begin_ + from, n};
  }
  /// Drops the first n unconsumed bytes (n <= size()).
  void consume(std::size_t n) noexcept {
    begin_ += n;
    if (begin_ == end_) begin_ = end_ = 0;
  }
  void clear() noexcept { begin_ = end_ = 0; }

 private:
  std::array<std::uint8_t, Capacity> buf_{};
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
};

/// What the binary deframers (Xbus, Liberty) share: the window, push()
/// counting the bytes it refuses in Stats::overflow_bytes, and the
/// accessors. The deframer adds next().
template <std::size_t Capacity, typename Stats>
class WindowDeframer {
 public:
  /// Takes up to `bytes.size()` bytes; returns how many it took (fewer only
  /// when the buffer is full: call next() first).
  std::size_t push(std::span<const std::uint8_t> bytes) noexcept {
    const std::size_t n = win_.push(bytes);
    stats_.overflow_bytes += bytes.size() - n;
    return n;
  }
  [[nodiscard]] std::size_t buffered() const noexcept { return win_.size(); }
  [[nodiscard]] const Stats& stats() const noexcept { return stats_; }
  /// Forgets the buffered bytes (a reconnection); keeps the counters.
  void reset() noexcept { win_.clear(); }

 protected:
  ByteWindow<Capacity> win_{};
  Stats stats_{};
};

}  // namespace sidestep::drivers
