// drivers: the one hex formatter and parser of the drivers (SOPAS CoLa A
// tokens, command arguments, passwords). Pure, noexcept, no heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace sidestep::drivers {

/// The value of one hex digit (either case), or -1.
[[nodiscard]] constexpr int hex_digit(char ch) noexcept {
  if (ch >= '0' && ch <= '9') return ch - '0';
  if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
  if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
  return -1;
}

/// Parses `text`, which must be 1 to max_digits hex digits and nothing else.
/// False (and `out` untouched) otherwise.
[[nodiscard]] constexpr bool parse_hex(std::string_view text, std::uint32_t& out, std::size_t max_digits = 8) noexcept {
  if (text.empty() || text.size() > max_digits || max_digits > 8) return false;
  std::uint32_t v = 0;
  for (const char ch : text) {
    const int d = hex_digit(ch);
    if (d < 0) return false;
    v = (v << 4) | std::uint32_t(d);
  }
  out = v;
  return true;
}

/// Upper-case hex of v, at least min_digits long (zero-padded), no prefix.
/// Writes at most 8 characters into `out` and returns how many (0 if `out`
/// is too small).
[[nodiscard]] constexpr std::size_t format_hex(std::uint32_t v, std::span<char> out, int min_digits = 1) noexcept {
  constexpr char kHex[] = "0123456789ABCDEF";
  char d[8] = {};
  int k = 0;
  do {
    d[k++] = kHex[v & 0xf];
    v >>= 4;
  } while (v != 0 && k < 8);
  while (k < min_digits && k < 8) d[k++] = '0';
  if (out.size() < std::size_t(k)) return 0;
  for (int i = 0; i < k; ++i) out[std::size_t(i)] = d[k - 1 - i];
  return std::size_t(k);
}

}  // namespace sidestep::drivers
