// The drivers' one hex formatter and parser (drivers/common/.../hex.hpp):
// every digit in both cases, bounds, padding, and everything it must refuse.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <string>

#include "sidestep/drivers/hex.hpp"

namespace {

using sidestep::drivers::format_hex;
using sidestep::drivers::parse_hex;

std::string fmt(std::uint32_t v, int min_digits = 1) {
  char out[8];
  const std::size_t n = format_hex(v, out, min_digits);
  return std::string(out, n);
}

TEST(Hex, FormatsLikePrintfUpperCase) {
  std::mt19937 rng(5);
  for (int i = 0; i < 100000; ++i) {
    const std::uint32_t v = i < 256 ? std::uint32_t(i) : rng();
    char ref[16];
    std::snprintf(ref, sizeof ref, "%X", v);
    ASSERT_EQ(fmt(v), ref) << v;
    std::snprintf(ref, sizeof ref, "%08X", v);
    ASSERT_EQ(fmt(v, 8), ref) << v;
  }
  EXPECT_EQ(fmt(0), "0");
  EXPECT_EQ(fmt(0xF4724744u), "F4724744");
  char small[2];
  EXPECT_EQ(format_hex(0x123u, small), 0u) << "does not fit: nothing written";
}

TEST(Hex, ParsesBothCasesAndRoundTrips) {
  std::mt19937 rng(9);
  for (int i = 0; i < 100000; ++i) {
    const std::uint32_t v = rng();
    std::uint32_t back = 0;
    ASSERT_TRUE(parse_hex(fmt(v), back));
    ASSERT_EQ(back, v);
    char lower[16];
    std::snprintf(lower, sizeof lower, "%x", v);
    ASSERT_TRUE(parse_hex(lower, back));
    ASSERT_EQ(back, v);
  }
}

TEST(Hex, RefusesWhatIsNotOneToEightHexDigits) {
  std::uint32_t v = 77;
  for (const char* bad : {"", "G", "12xyz", "-1", "+1", " 1", "1 ", "0x10", "123456789", "F4724744 "}) {
    EXPECT_FALSE(parse_hex(bad, v)) << '"' << bad << '"';
    EXPECT_EQ(v, 77u) << "untouched on failure";
  }
  EXPECT_FALSE(parse_hex("FFF", v, 2)) << "longer than max_digits";
  EXPECT_TRUE(parse_hex("FF", v, 2));
  EXPECT_EQ(v, 0xFFu);
}

}  // namespace
