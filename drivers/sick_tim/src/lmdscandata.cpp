#include "sidestep/drivers/sick_tim/lmdscandata.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <string_view>

#include "sidestep/drivers/hex.hpp"

namespace sidestep::drivers::sick_tim {

namespace {

constexpr std::string_view kName = "LMDscandata";

/// CoLa B fields: big-endian, bounds-checked; the first failure sticks.
class BinReader {
 public:
  explicit BinReader(std::span<const std::uint8_t> p, std::size_t start) noexcept : p_(p), i_(start) {}
  std::uint32_t u(int width) noexcept {
    if (err_ != ParseError::ok) return 0;
    if (p_.size() - i_ < std::size_t(width)) {
      err_ = ParseError::truncated;
      return 0;
    }
    std::uint32_t v = 0;
    for (int k = 0; k < width; ++k) v = (v << 8) | p_[i_++];
    return v;
  }
  float f32() noexcept { return std::bit_cast<float>(u(4)); }
  void name5(std::array<char, 6>& out) noexcept { chars(out.data(), 5, true); }
  /// A length-prefixed text (u8 length), kept up to kMaxText bytes.
  void text(std::array<char, kMaxText + 1>& out) noexcept {
    const std::uint32_t n = u(1);
    skip_text(out, n);
  }
  void raw(std::uint8_t* out, std::size_t n) noexcept {
    if (err_ != ParseError::ok) return;
    if (p_.size() - i_ < n) {
      err_ = ParseError::truncated;
      return;
    }
    std::memcpy(out, p_.data() + i_, n);
    i_ += n;
  }
  [[nodiscard]] bool at_end() const noexcept { return i_ == p_.size(); }
  ParseError err_ = ParseError::ok;

 private:
  void chars(char* out, std::size_t n, bool printable) noexcept {
    if (err_ != ParseError::ok) return;
    if (p_.size() - i_ < n) {
      err_ = ParseError::truncated;
      return;
    }
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint8_t b = p_[i_ + k];
      if (printable && (b < 0x21 || b > 0x7e)) {
        err_ = ParseError::bad_channel_name;
        return;
      }
      out[k] = static_cast<char>(b);
    }
    out[n] = '\0';
    i_ += n;
  }
  void skip_text(std::array<char, kMaxText + 1>& out, std::uint32_t n) noexcept {
    if (err_ != ParseError::ok) return;
    if (p_.size() - i_ < n) {
      err_ = ParseError::truncated;
      return;
    }
    const std::size_t keep = n < std::uint32_t(kMaxText) ? n : kMaxText;
    std::memcpy(out.data(), p_.data() + i_, keep);
    out[keep] = '\0';
    i_ += n;
  }
  std::span<const std::uint8_t> p_;
  std::size_t i_;
};

/// CoLa A fields: one upper- or lower-case hex token per field, separated
/// by single spaces; at most 2 x width digits.
class AsciiReader {
 public:
  explicit AsciiReader(std::span<const std::uint8_t> p, std::size_t start) noexcept : p_(p), i_(start) {}
  std::uint32_t u(int width) noexcept {
    std::string_view t = token();
    if (err_ != ParseError::ok) return 0;
    if (t.size() > 2 * std::size_t(width)) {
      err_ = ParseError::bad_token;
      return 0;
    }
    std::uint32_t v = 0;
    if (!parse_hex(t, v)) {
      err_ = ParseError::bad_token;
      return 0;
    }
    return v;
  }
  float f32() noexcept { return std::bit_cast<float>(u(4)); }
  void name5(std::array<char, 6>& out) noexcept {
    std::string_view t = token();
    if (err_ != ParseError::ok) return;
    if (t.size() != 5) {
      err_ = ParseError::bad_channel_name;
      return;
    }
    std::memcpy(out.data(), t.data(), 5);
    out[5] = '\0';
  }
  /// A hex length token, one space, then exactly that many characters
  /// (which may contain spaces).
  void text(std::array<char, kMaxText + 1>& out) noexcept {
    const std::uint32_t n = u(2);
    if (err_ != ParseError::ok) return;
    if (n == 0) {
      out[0] = '\0';
      return;
    }
    if (i_ >= p_.size() || p_[i_] != ' ' || p_.size() - i_ - 1 < n) {
      err_ = ParseError::truncated;
      return;
    }
    ++i_;
    const std::size_t keep = n < std::uint32_t(kMaxText) ? n : kMaxText;
    std::memcpy(out.data(), p_.data() + i_, keep);
    out[keep] = '\0';
    i_ += n;
  }
  void raw(std::uint8_t* out, std::size_t n) noexcept {  // the event block: 4-char type + 3 numbers
    std::array<char, 6> type{};
    std::string_view t = token();
    if (err_ != ParseError::ok) return;
    std::memcpy(type.data(), t.data(), t.size() < 4 ? t.size() : 4);
    std::memcpy(out, type.data(), 4);
    for (std::size_t k = 4; k + 4 <= n; k += 4) {
      const std::uint32_t v = u(4);
      out[k] = std::uint8_t(v >> 24);
      out[k + 1] = std::uint8_t(v >> 16);
      out[k + 2] = std::uint8_t(v >> 8);
      out[k + 3] = std::uint8_t(v);
    }
  }
  [[nodiscard]] bool at_end() const noexcept { return i_ == p_.size(); }
  ParseError err_ = ParseError::ok;

 private:
  std::string_view token() noexcept {
    if (err_ != ParseError::ok) return {};
    if (i_ >= p_.size() || p_[i_] != ' ') {
      err_ = ParseError::truncated;
      return {};
    }
    ++i_;
    const std::size_t s = i_;
    while (i_ < p_.size() && p_[i_] != ' ') ++i_;
    if (i_ == s) {
      err_ = ParseError::bad_token;  // two spaces in a row, or a trailing space
      return {};
    }
    return std::string_view(reinterpret_cast<const char*>(p_.data() + s), i_ - s);
  }
  std::span<const std::uint8_t> p_;
  std::size_t i_;
};

template <class R>
ParseError parse_body(R& r, Scan& s) noexcept {
  s.version = std::uint16_t(r.u(2));
  s.device_number = std::uint16_t(r.u(2));
  s.serial = r.u(4);
  s.status[0] = std::uint8_t(r.u(1));
  s.status[1] = std::uint8_t(r.u(1));
  s.telegram_counter = std::uint16_t(r.u(2));
  s.scan_counter = std::uint16_t(r.u(2));
  s.time_since_startup_us = r.u(4);
  s.time_of_transmission_us = r.u(4);
  s.inputs[0] = std::uint8_t(r.u(1));
  s.inputs[1] = std::uint8_t(r.u(1));
  s.outputs[0] = std::uint8_t(r.u(1));
  s.outputs[1] = std::uint8_t(r.u(1));
  s.reserved = std::uint16_t(r.u(2));
  s.scan_frequency_centihz = r.u(4);
  s.measurement_frequency = r.u(4);
  s.encoder_count = std::uint16_t(r.u(2));
  if (r.err_ != ParseError::ok) return r.err_;
  if (s.encoder_count > kMaxEncoders) return ParseError::too_many_encoders;
  for (int e = 0; e < s.encoder_count; ++e) {
    s.encoders[e].position = r.u(4);
    s.encoders[e].speed = std::uint16_t(r.u(2));
  }
  for (int width = 16; width >= 8; width -= 8) {
    const std::uint32_t n = r.u(2);
    if (r.err_ != ParseError::ok) return r.err_;
    const int cap = width == 16 ? kMaxChannels16 : kMaxChannels8;
    if (n > std::uint32_t(cap)) return ParseError::too_many_channels;
    auto& chans = width == 16 ? s.ch16 : s.ch8;
    (width == 16 ? s.channels16 : s.channels8) = std::uint8_t(n);
    for (std::uint32_t c = 0; c < n; ++c) {
      Channel& ch = chans[c];
      ch.bits = std::uint8_t(width);
      r.name5(ch.name);
      ch.scale = r.f32();
      ch.offset = r.f32();
      ch.start_angle_1e4deg = static_cast<std::int32_t>(r.u(4));
      ch.step_1e4deg = std::uint16_t(r.u(2));
      const std::uint32_t count = r.u(2);
      if (r.err_ != ParseError::ok) return r.err_;
      if (count > std::uint32_t(kMaxPoints)) return ParseError::too_many_points;
      if (ch.step_1e4deg == 0 && count > 1) return ParseError::bad_angle_step;
      ch.count = std::uint16_t(count);
      for (std::uint32_t k = 0; k < count; ++k) ch.values[k] = std::uint16_t(r.u(width / 8));
      if (r.err_ != ParseError::ok) return r.err_;
    }
  }
  auto flag = [&]() noexcept -> int {
    const std::uint32_t f = r.u(2);
    if (r.err_ != ParseError::ok) return -1;
    if (f > 1) {
      r.err_ = ParseError::bad_block_flag;
      return -1;
    }
    return int(f);
  };
  int f = flag();
  if (f < 0) return r.err_;
  s.has_position = f == 1;
  if (s.has_position) {
    for (float& v : s.position) v = r.f32();
    s.rotation_type = std::uint8_t(r.u(1));
  }
  if ((f = flag()) < 0) return r.err_;
  s.has_name = f == 1;
  if (s.has_name) r.text(s.name);
  if ((f = flag()) < 0) return r.err_;
  s.has_comment = f == 1;
  if (s.has_comment) r.text(s.comment);
  if ((f = flag()) < 0) return r.err_;
  s.has_time = f == 1;
  if (s.has_time) {
    s.time.year = std::uint16_t(r.u(2));
    s.time.month = std::uint8_t(r.u(1));
    s.time.day = std::uint8_t(r.u(1));
    s.time.hour = std::uint8_t(r.u(1));
    s.time.minute = std::uint8_t(r.u(1));
    s.time.second = std::uint8_t(r.u(1));
    s.time.microsecond = r.u(4);
  }
  if ((f = flag()) < 0) return r.err_;
  s.has_event = f == 1;
  if (s.has_event) r.raw(s.event.data(), s.event.size());
  if (r.err_ != ParseError::ok) return r.err_;
  if (!r.at_end()) return ParseError::trailing_data;
  return ParseError::ok;
}

}  // namespace

const Channel* Scan::distance() const noexcept {
  for (int i = 0; i < channels16; ++i) {
    if (ch16[i].is_distance()) return &ch16[i];
  }
  return nullptr;
}

const Channel* Scan::rssi() const noexcept {
  for (int i = 0; i < channels16; ++i) {
    if (ch16[i].is_rssi()) return &ch16[i];
  }
  for (int i = 0; i < channels8; ++i) {
    if (ch8[i].is_rssi()) return &ch8[i];
  }
  return nullptr;
}

double range_m(const Channel& c, int i) noexcept {
  const std::uint16_t raw = c.values[std::size_t(i)];
  if (raw == 0) return std::numeric_limits<double>::quiet_NaN();
  return double(raw) * 0.001 * double(c.scale) + double(c.offset);
}

double angle_deg(const Channel& c, int i) noexcept {
  return (double(c.start_angle_1e4deg) + double(i) * double(c.step_1e4deg)) / 10000.0;
}

const char* to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::ok:
      return "ok";
    case ParseError::not_scandata:
      return "not an LMDscandata telegram";
    case ParseError::truncated:
      return "telegram ends inside a field";
    case ParseError::trailing_data:
      return "data after the last block";
    case ParseError::bad_token:
      return "malformed CoLa A token";
    case ParseError::too_many_encoders:
      return "too many encoders";
    case ParseError::too_many_channels:
      return "too many channels";
    case ParseError::too_many_points:
      return "too many points in a channel";
    case ParseError::bad_channel_name:
      return "bad channel name";
    case ParseError::bad_block_flag:
      return "optional-block flag not 0 or 1";
    case ParseError::bad_angle_step:
      return "angular step 0";
  }
  return "?";
}

ParseError parse_lmdscandata(Cola c, std::span<const std::uint8_t> payload, Scan& out) noexcept {
  Telegram t;
  if (!split_telegram(payload, t) || t.name != kName || (t.type != "sSN" && t.type != "sRA")) {
    return ParseError::not_scandata;
  }
  out.polled = t.type == "sRA";
  const std::size_t start = 4 + kName.size();  // at the space after the name
  if (c == Cola::b) {
    if (payload.size() <= start || payload[start] != ' ') return ParseError::truncated;
    BinReader r(payload, start + 1);
    return parse_body(r, out);
  }
  AsciiReader r(payload, start);
  return parse_body(r, out);
}

// ---------------------------------------------------------------- encoder

namespace {

class Writer {
 public:
  Writer(Cola c, std::span<std::uint8_t> out) noexcept : c_(c), out_(out) {}
  void bytes(std::string_view s) noexcept {
    for (const char ch : s) put(std::uint8_t(ch));
  }
  void u(std::uint32_t v, int width) noexcept {
    if (c_ == Cola::b) {
      for (int b = width - 1; b >= 0; --b) put(std::uint8_t(v >> (8 * b)));
      return;
    }
    put(' ');
    char d[8];
    const std::size_t k = format_hex(v, d);
    for (std::size_t i = 0; i < k; ++i) put(std::uint8_t(d[i]));
  }
  void f32(float f) noexcept {
    const auto v = std::bit_cast<std::uint32_t>(f);
    if (c_ == Cola::b) {
      u(v, 4);
      return;
    }
    // CoLa A floats are the eight hex digits of the IEEE bits.
    put(' ');
    char d[8];
    const std::size_t k = format_hex(v, d, 8);
    for (std::size_t i = 0; i < k; ++i) put(std::uint8_t(d[i]));
  }
  void name(const char* n, std::size_t len) noexcept {
    if (c_ == Cola::a) put(' ');
    for (std::size_t k = 0; k < len; ++k) put(std::uint8_t(n[k]));
  }
  void text(const char* s) noexcept {
    const std::size_t n = std::strlen(s);
    if (c_ == Cola::b) {
      u(std::uint32_t(n), 1);
    } else {
      u(std::uint32_t(n), 2);
      if (n > 0) put(' ');
    }
    for (std::size_t k = 0; k < n; ++k) put(std::uint8_t(s[k]));
  }
  [[nodiscard]] std::size_t size() const noexcept { return n_ <= out_.size() ? n_ : 0; }

 private:
  void put(std::uint8_t b) noexcept {
    if (n_ < out_.size()) out_[n_] = b;
    ++n_;
  }
  Cola c_;
  std::span<std::uint8_t> out_;
  std::size_t n_ = 0;
};

}  // namespace

std::size_t encode_lmdscandata(Cola c, const Scan& s, std::span<std::uint8_t> out) noexcept {
  Writer w(c, out);
  w.bytes(s.polled ? "sRA LMDscandata" : "sSN LMDscandata");
  if (c == Cola::b) w.bytes(" ");
  w.u(s.version, 2);
  w.u(s.device_number, 2);
  w.u(s.serial, 4);
  w.u(s.status[0], 1);
  w.u(s.status[1], 1);
  w.u(s.telegram_counter, 2);
  w.u(s.scan_counter, 2);
  w.u(s.time_since_startup_us, 4);
  w.u(s.time_of_transmission_us, 4);
  w.u(s.inputs[0], 1);
  w.u(s.inputs[1], 1);
  w.u(s.outputs[0], 1);
  w.u(s.outputs[1], 1);
  w.u(s.reserved, 2);
  w.u(s.scan_frequency_centihz, 4);
  w.u(s.measurement_frequency, 4);
  const int enc = s.encoder_count < kMaxEncoders ? s.encoder_count : kMaxEncoders;
  w.u(std::uint32_t(enc), 2);
  for (int e = 0; e < enc; ++e) {
    w.u(s.encoders[e].position, 4);
    w.u(s.encoders[e].speed, 2);
  }
  for (int width = 16; width >= 8; width -= 8) {
    const int n = width == 16 ? s.channels16 : s.channels8;
    const auto& chans = width == 16 ? s.ch16 : s.ch8;
    w.u(std::uint32_t(n), 2);
    for (int k = 0; k < n; ++k) {
      const Channel& ch = chans[k];
      w.name(ch.name.data(), 5);
      w.f32(ch.scale);
      w.f32(ch.offset);
      w.u(static_cast<std::uint32_t>(ch.start_angle_1e4deg), 4);
      w.u(ch.step_1e4deg, 2);
      w.u(ch.count, 2);
      for (int i = 0; i < ch.count; ++i) w.u(width == 16 ? ch.values[i] : (ch.values[i] & 0xffu), width / 8);
    }
  }
  w.u(s.has_position ? 1 : 0, 2);
  if (s.has_position) {
    for (const float v : s.position) w.f32(v);
    w.u(s.rotation_type, 1);
  }
  w.u(s.has_name ? 1 : 0, 2);
  if (s.has_name) w.text(s.name.data());
  w.u(s.has_comment ? 1 : 0, 2);
  if (s.has_comment) w.text(s.comment.data());
  w.u(s.has_time ? 1 : 0, 2);
  if (s.has_time) {
    w.u(s.time.year, 2);
    w.u(s.time.month, 1);
    w.u(s.time.day, 1);
    w.u(s.time.hour, 1);
    w.u(s.time.minute, 1);
    w.u(s.time.second, 1);
    w.u(s.time.microsecond, 4);
  }
  w.u(s.has_event ? 1 : 0, 2);
  if (s.has_event) {
    w.name(reinterpret_cast<const char*>(s.event.data()), 4);
    for (int k = 4; k < 16; k += 4) {
      w.u((std::uint32_t(s.event[k]) << 24) | (std::uint32_t(s.event[k + 1]) << 16) |
              (std::uint32_t(s.event[k + 2]) << 8) | s.event[k + 3],
          4);
    }
  }
  return w.size();
}

}  // namespace sidestep::drivers::sick_tim
