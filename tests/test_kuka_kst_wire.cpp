// The KST wire format: the client's lines byte for byte as FACTS.md gives
// them, the strict grammar every line passes before it leaves, the server's
// replies in Java's Double.toString forms, and locale independence.
#include <gtest/gtest.h>

#include <bit>
#include <clocale>
#include <cmath>
#include <cstring>
#include <random>
#include <string>

#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_kst/wire.hpp"

using namespace sidestep::drivers::kuka_kst;

namespace {
std::string line_of(std::string_view word, std::initializer_list<double> v) {
  std::array<char, kMaxLine> buf{};
  std::size_t n = 0;
  const std::vector<double> values(v);
  EXPECT_EQ(format_line(word, values, buf, n), WireError::ok);
  return std::string(buf.data(), n);
}
WireError check(const std::string& s, int n) { return check_line(std::span<const char>(s.data(), s.size()), n); }
}  // namespace

TEST(KstWire, TheLineOfFactsByteForByte) {
  // FACTS.md: jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_ LF
  EXPECT_EQ(line_of("jp", {0.0, 20 * M_PI / 180, 0.0, -70 * M_PI / 180, 0.0, M_PI / 2, 0.0}),
            "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n");
  EXPECT_EQ(line_of("jpJP", {1, 2, 3, 4, 5, 6, 7}), "jpJP_1.00000_2.00000_3.00000_4.00000_5.00000_6.00000_7.00000_\n");
  // Rounding to 5 decimals never writes a negative zero or an exponent.
  EXPECT_EQ(line_of("jf", {-0.000001, -0.0, 1e-12, -2.999995, 123456.5, 0.000005, -0.000005}),
            "jf_0.00000_0.00000_0.00000_-3.00000_123456.50000_0.00001_-0.00001_\n");
  std::array<char, kMaxLine> buf{};
  std::size_t n = 0;
  EXPECT_EQ(format_word("startDirectServoJoints", buf, n), WireError::ok);
  EXPECT_EQ(std::string(buf.data(), n), "startDirectServoJoints\n");
}

TEST(KstWire, NothingTheServerCouldChokeOnLeaves) {
  std::array<char, kMaxLine> buf{};
  std::size_t n = 0;
  const double nan[] = {0, std::nan(""), 0, 0, 0, 0, 0};
  const double inf[] = {0, 0, HUGE_VAL, 0, 0, 0, 0};
  const double huge[] = {0, 0, 0, 2e6, 0, 0, 0};
  EXPECT_EQ(format_line("jp", nan, buf, n), WireError::not_finite);
  EXPECT_EQ(format_line("jp", inf, buf, n), WireError::not_finite);
  EXPECT_EQ(format_line("jp", huge, buf, n), WireError::out_of_range);
  std::array<char, 20> small{};
  const double ok[] = {0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(format_line("jp", ok, small, n), WireError::buffer_too_small);

  // The strict grammar.
  EXPECT_EQ(check("jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n", 7), WireError::ok);
  for (const char* bad : {
           "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_",      // no LF
           "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n\n",  // a second LF
           "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\r\n",  // CRLF
           "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000\n",     // last _ missing
           "jp_0.0000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",     // 4 decimals
           "jp_0,00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",    // a decimal comma
           "jp_1.0e-4_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",     // an exponent
           "jp_nan_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",        // NaN
           "jp_ 0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",   // a space
           "jp_+0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",   // a plus sign
           "jp_.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",     // no integer digit
           "jp_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_\n",            // six values
           "_0.00000_0.34907_0.00000_-1.22173_0.00000_1.57080_0.00000_\n",      // no command word
       }) {
    EXPECT_EQ(check(bad, 7), WireError::bad_line) << bad;
  }
  EXPECT_EQ(check("end\n", 0), WireError::ok);
  EXPECT_EQ(check("end\n", 7), WireError::bad_line);
  EXPECT_EQ(check(std::string(300, 'a') + "\n", 0), WireError::too_long);
}

TEST(KstWire, RepliesInJavasForms) {
  Reply r;
  ASSERT_EQ(parse_reply("done", 0, r), WireError::ok);
  EXPECT_EQ(r.kind, ReplyKind::done);
  ASSERT_EQ(parse_reply("nak", 0, r), WireError::ok);
  EXPECT_EQ(r.kind, ReplyKind::nak);
  ASSERT_EQ(parse_reply("done\r", 0, r), WireError::ok);  // a CR before the LF is tolerated
  // FACTS.md's jpJP_ reply example.
  ASSERT_EQ(parse_reply("0.0_0.3490658503988659_0.0_-1.2217304763960306_0.0_1.5707963267948966_0.0_", 7, r),
            WireError::ok);
  EXPECT_EQ(r.kind, ReplyKind::values);
  EXPECT_EQ(r.count, 7);
  EXPECT_EQ(r.value[1], 0.3490658503988659);
  EXPECT_EQ(r.value[3], -1.2217304763960306);
  ASSERT_EQ(parse_reply("1.0E-4_-0.0_1.0E7_-2.5E-10_NaN_Infinity_-Infinity_", 7, r), WireError::ok);
  EXPECT_EQ(r.value[0], 1e-4);
  EXPECT_TRUE(std::signbit(r.value[1]));
  EXPECT_EQ(r.value[2], 1e7);
  EXPECT_EQ(r.value[3], -2.5e-10);
  EXPECT_TRUE(std::isnan(r.value[4]));  // parsed; the session refuses it as a measurement
  EXPECT_EQ(r.value[5], HUGE_VAL);
  EXPECT_EQ(r.value[6], -HUGE_VAL);

  EXPECT_EQ(parse_reply("", 0, r), WireError::empty);
  EXPECT_EQ(parse_reply("dome", 0, r), WireError::garbage);
  EXPECT_EQ(parse_reply("1.0", 0, r), WireError::garbage);  // no trailing _
  EXPECT_EQ(parse_reply("1.0_abc_", 0, r), WireError::bad_number);
  EXPECT_EQ(parse_reply("1.0__2.0_", 0, r), WireError::bad_number);
  EXPECT_EQ(parse_reply("0x1p3_", 0, r), WireError::bad_number);
  EXPECT_EQ(parse_reply("1.0_ 2.0_", 0, r), WireError::bad_number);
  EXPECT_EQ(parse_reply("1.0_2.0_", 7, r), WireError::wrong_count);
  EXPECT_EQ(parse_reply("1_2_3_4_5_6_7_8_9_", 0, r), WireError::wrong_count);
  EXPECT_EQ(parse_reply(std::string(300, '1') + "_", 0, r), WireError::too_long);
}

TEST(KstWire, JavasFormsRoundTripThroughOurParser) {
  // The emulator writes numbers as Java's Double.toString; 100 000 random
  // doubles of every magnitude come back bit for bit.
  EXPECT_EQ(java_double_to_string(1e-4), "1.0E-4");
  EXPECT_EQ(java_double_to_string(-0.0), "-0.0");
  EXPECT_EQ(java_double_to_string(0.0), "0.0");
  EXPECT_EQ(java_double_to_string(-1.2217304763960306), "-1.2217304763960306");
  EXPECT_EQ(java_double_to_string(100.0), "100.0");
  EXPECT_EQ(java_double_to_string(1e7), "1.0E7");
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> mant(-1, 1);
  std::uniform_int_distribution<int> ex(-300, 300);
  int n = 0;
  for (int k = 0; k < 100000; ++k) {
    const double v = mant(rng) * std::pow(10.0, k % 2 ? ex(rng) : ex(rng) % 8);
    const std::string s = java_double_to_string(v) + "_";
    Reply r;
    ASSERT_EQ(parse_reply(s, 1, r), WireError::ok) << s;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(r.value[0]), std::bit_cast<std::uint64_t>(v)) << s;
    ++n;
  }
  EXPECT_EQ(n, 100000);
}

TEST(KstWire, LocaleDoesNotChangeTheBytes) {
  // A cell PC set to a German locale writes decimal commas with printf; the
  // client must not. Try the locales this machine has.
  const char* previous = std::setlocale(LC_ALL, nullptr);
  const std::string saved = previous ? previous : "C";
  bool tried = false;
  for (const char* loc : {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "C.UTF-8"}) {
    if (std::setlocale(LC_ALL, loc) == nullptr) continue;
    tried = true;
    EXPECT_EQ(line_of("jp", {0.5, -1.25, 0, 0, 0, 0, 0}),
              "jp_0.50000_-1.25000_0.00000_0.00000_0.00000_0.00000_0.00000_\n")
        << loc;
    Reply r;
    ASSERT_EQ(parse_reply("0.5_-1.25_", 2, r), WireError::ok);
    EXPECT_EQ(r.value[1], -1.25) << loc;
  }
  std::setlocale(LC_ALL, saved.c_str());
  EXPECT_TRUE(tried);
}
