// Turns fuzzer bytes into numbers. Modes let one byte choose between raw
// IEEE-754 patterns (NaN, inf, subnormals, huge values), coarse grid values
// (which make exactly parallel, collinear, intersecting and zero-length axes
// common) and scaled values (tiny to huge magnitudes).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace sidestep::fuzz {

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  [[nodiscard]] bool empty() const { return pos_ >= size_; }
  /// The input's last byte (0 if empty), not consumed: a switch that does
  /// not move where the other numbers are read from.
  [[nodiscard]] std::uint8_t last_byte() const { return size_ > 0 ? data_[size_ - 1] : 0; }

  double raw_double() {
    std::uint64_t bits = 0;
    for (int i = 0; i < 8; ++i) bits |= std::uint64_t(byte()) << (8 * i);
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }

  /// One number in the chosen mode: 0 raw bits, 1 grid of 5 cm in [-3.2, 3.2]
  /// m, 2 a 16-bit mantissa times 2^(exponent byte - 128).
  double number(int mode) {
    switch (mode % 3) {
      case 0:
        return raw_double();
      case 1:
        return 0.05 * static_cast<std::int8_t>(byte()) / 2.0;
      default: {
        const int mant = static_cast<std::int16_t>(byte() | (byte() << 8));
        const int exp = int(byte()) - 128;
        return std::ldexp(double(mant) / 32768.0, exp);
      }
    }
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace sidestep::fuzz
