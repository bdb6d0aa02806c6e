#include "sidestep/drivers/kuka_kst/wire.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

namespace sidestep::drivers::kuka_kst {

namespace {

bool is_letter(char c) noexcept { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }
bool is_digit(char c) noexcept { return c >= '0' && c <= '9'; }

/// Appends `s` at `at`; false if it does not fit.
bool put(std::span<char> out, std::size_t& at, std::string_view s) noexcept {
  if (at + s.size() > out.size()) return false;
  std::memcpy(out.data() + at, s.data(), s.size());
  at += s.size();
  return true;
}

}  // namespace

std::string_view command_word(TargetCommand c) noexcept {
  switch (c) {
    case TargetCommand::jp:
      return "jp";
    case TargetCommand::jpJP:
      return "jpJP";
    case TargetCommand::jf:
      return "jf";
  }
  return "jp";
}

const char* to_string(WireError e) noexcept {
  switch (e) {
    case WireError::ok:
      return "ok";
    case WireError::not_finite:
      return "a value is NaN or infinite";
    case WireError::out_of_range:
      return "a value is out of range";
    case WireError::buffer_too_small:
      return "line buffer too small";
    case WireError::bad_line:
      return "not a well-formed KST command line";
    case WireError::empty:
      return "empty reply";
    case WireError::garbage:
      return "reply is neither done, nak nor values";
    case WireError::bad_number:
      return "reply holds a token that is not a number";
    case WireError::wrong_count:
      return "reply holds the wrong number of values";
    case WireError::too_long:
      return "line too long";
  }
  return "?";
}

WireError format_line(std::string_view word, std::span<const double> values, std::span<char> out,
                      std::size_t& size) noexcept {
  std::size_t at = 0;
  if (!put(out, at, word) || !put(out, at, "_")) return WireError::buffer_too_small;
  for (const double v : values) {
    if (!std::isfinite(v)) return WireError::not_finite;
    if (std::fabs(v) > kMaxValue) return WireError::out_of_range;
    // Rounded to 5 decimals first, so that -0.000001 is written 0.00000, never -0.00000.
    double r = std::round(v * 1e5) / 1e5;
    if (r == 0) r = 0;  // no negative zero
    char num[32];
    const auto res = std::to_chars(num, num + sizeof num, r, std::chars_format::fixed, kDecimals);
    if (res.ec != std::errc{}) return WireError::buffer_too_small;
    if (!put(out, at, std::string_view(num, static_cast<std::size_t>(res.ptr - num))) || !put(out, at, "_")) {
      return WireError::buffer_too_small;
    }
  }
  if (!put(out, at, "\n")) return WireError::buffer_too_small;
  size = at;
  return check_line(out.first(at), static_cast<int>(values.size()));
}

WireError format_word(std::string_view word, std::span<char> out, std::size_t& size) noexcept {
  std::size_t at = 0;
  if (!put(out, at, word) || !put(out, at, "\n")) return WireError::buffer_too_small;
  size = at;
  return check_line(out.first(at), 0);
}

WireError check_line(std::span<const char> line, int expected_values) noexcept {
  if (line.size() > kMaxLine) return WireError::too_long;
  std::size_t i = 0;
  const std::size_t n = line.size();
  if (n == 0 || line[n - 1] != '\n') return WireError::bad_line;
  while (i < n && is_letter(line[i])) ++i;
  if (i == 0) return WireError::bad_line;
  int values = 0;
  if (line[i] == '_') {
    ++i;
    while (i < n - 1) {
      if (line[i] == '-') ++i;
      const std::size_t int_start = i;
      while (i < n - 1 && is_digit(line[i])) ++i;
      if (i == int_start || i >= n - 1 || line[i] != '.') return WireError::bad_line;
      ++i;
      const std::size_t frac_start = i;
      while (i < n - 1 && is_digit(line[i])) ++i;
      if (i - frac_start != kDecimals || i >= n - 1 || line[i] != '_') return WireError::bad_line;
      ++i;
      ++values;
    }
  } else if (expected_values > 0 && values == 0) {
    return WireError::bad_line;
  }
  if (i != n - 1 || values != expected_values) return WireError::bad_line;
  return WireError::ok;
}

WireError parse_reply(std::string_view line, int expected_values, Reply& out) noexcept {
  if (line.size() > kMaxLine) return WireError::too_long;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.empty()) return WireError::empty;
  Reply r;
  if (line == "done") {
    r.kind = ReplyKind::done;
  } else if (line == "nak") {
    r.kind = ReplyKind::nak;
  } else {
    r.kind = ReplyKind::values;
    if (line.back() != '_') return WireError::garbage;
    std::size_t start = 0;
    while (start < line.size()) {
      const std::size_t end = line.find('_', start);  // exists: the line ends with '_'
      const std::string_view tok = line.substr(start, end - start);
      if (tok.empty()) return WireError::bad_number;
      if (r.count >= static_cast<int>(r.value.size())) return WireError::wrong_count;
      double v = 0;
      // Java's forms: digits, '.', 'E' exponent, '-', "NaN", "Infinity".
      const bool is_nan = tok == "NaN";
      const bool is_inf = tok == "Infinity" || tok == "-Infinity";
      if (is_nan) {
        v = std::nan("");
      } else if (is_inf) {
        v = tok[0] == '-' ? -HUGE_VAL : HUGE_VAL;
      } else {
        for (const char c : tok) {
          if (!is_digit(c) && c != '.' && c != 'E' && c != '-') return WireError::bad_number;
        }
        const auto res = std::from_chars(tok.data(), tok.data() + tok.size(), v, std::chars_format::general);
        if (res.ec != std::errc{} || res.ptr != tok.data() + tok.size()) return WireError::bad_number;
      }
      r.value[static_cast<std::size_t>(r.count++)] = v;
      start = end + 1;
    }
    if (expected_values > 0 && r.count != expected_values) return WireError::wrong_count;
  }
  out = r;
  return WireError::ok;
}

}  // namespace sidestep::drivers::kuka_kst
