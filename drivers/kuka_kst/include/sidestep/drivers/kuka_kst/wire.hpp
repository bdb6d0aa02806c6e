// The KUKA Sunrise Toolbox (KST) server's text protocol, TCP 30001: pure
// functions over one line. Facts: shared/data/kst/FACTS.md.
//
// Client lines are a command word, then values each followed by `_`, then
// LF. The Java server silently kills its servo reader thread on a number
// that Double.parseDouble refuses, and the robot then stops answering
// motion; so every number this client writes is finite, fixed-point with
// exactly 5 decimals (radians: 10 micro-radians), locale-independent
// (std::to_chars), with no exponent, and every line is checked by
// check_line() (the strict grammar the tests use) before it leaves.
//
// Server replies are `done`, `nak` or values in Java's Double.toString
// forms (`0.0_`, `-1.2217304763960306_`, `1.0E-4_`, `-0.0_`, `NaN_`), each
// followed by `_`, ended by LF; parse_reply() reads them with from_chars
// (locale-independent) and refuses anything else.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace sidestep::drivers::kuka_kst {

inline constexpr int kJoints = 7;
inline constexpr std::uint16_t kDefaultPort = 30001;
inline constexpr std::size_t kMaxLine = 256;  ///< longer lines are refused (ours are < 120 bytes)
inline constexpr int kDecimals = 5;
/// The largest magnitude written: far beyond any joint angle (rad) or tool
/// offset (mm), small enough that fixed-point text never needs an exponent.
inline constexpr double kMaxValue = 1e6;

/// The joint-target commands (each followed by 7 values).
enum class TargetCommand : std::uint8_t {
  jp,    ///< `jp_...`: acknowledged with `done`
  jpJP,  ///< `jpJP_...`: answered with the 7 measured joint positions
  jf,    ///< `jf_...`: no reply
};

[[nodiscard]] std::string_view command_word(TargetCommand c) noexcept;

enum class WireError : std::uint8_t {
  ok,
  not_finite,        ///< a value to write is NaN or infinite
  out_of_range,      ///< a value to write is beyond kMaxValue
  buffer_too_small,  ///< the line does not fit
  bad_line,          ///< check_line: not a line of the strict grammar
  empty,             ///< parse_reply: an empty line
  garbage,           ///< parse_reply: neither done, nak nor values
  bad_number,        ///< parse_reply: a token that is not a Java double
  wrong_count,       ///< parse_reply: not the number of values expected
  too_long,          ///< a line longer than kMaxLine
};

[[nodiscard]] const char* to_string(WireError e) noexcept;

/// Writes `word` + `_` + each value as fixed 5-decimal text + `_`, + LF.
[[nodiscard]] WireError format_line(std::string_view word, std::span<const double> values, std::span<char> out,
                                    std::size_t& size) noexcept;
/// A command without values (`startDirectServoJoints`, `getJointsPositions`,
/// `stopDirectServoJoints`, `end`) + LF.
[[nodiscard]] WireError format_word(std::string_view word, std::span<char> out, std::size_t& size) noexcept;

/// The strict grammar of what this client may send: a command word of
/// letters, optionally `_` and `expected_values` numbers `-?[0-9]+\.[0-9]{5}`
/// each followed by `_`, then exactly one LF. Anything else is `bad_line`.
[[nodiscard]] WireError check_line(std::span<const char> line, int expected_values) noexcept;

enum class ReplyKind : std::uint8_t { done, nak, values };

struct Reply {
  ReplyKind kind = ReplyKind::done;
  int count = 0;                  ///< values read (kind == values)
  std::array<double, 8> value{};  ///< may hold NaN: the caller decides (Java writes NaN as `NaN`)
};

/// One reply line, without its LF (a trailing CR is tolerated). Values must
/// number `expected_values` when that is > 0.
[[nodiscard]] WireError parse_reply(std::string_view line, int expected_values, Reply& out) noexcept;

}  // namespace sidestep::drivers::kuka_kst
