// sidestep drivers: Polhemus Liberty records and commands.
#include "sidestep/drivers/polhemus_liberty/liberty.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace sidestep::drivers::polhemus_liberty {

namespace {

std::uint32_t le32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
float lef(const std::uint8_t* p) noexcept {
  const std::uint32_t bits = le32(p);
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
void putf(std::uint8_t* p, double v) noexcept {
  const auto f = static_cast<float>(v);
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  put32(p, bits);
}

bool valid_header(const std::uint8_t* p) noexcept {
  const int station = p[2];
  const auto size = static_cast<std::int16_t>(static_cast<std::uint16_t>(p[6] | (p[7] << 8)));
  return station >= 1 && station <= kMaxStations && size >= 0 && static_cast<std::size_t>(size) <= kMaxPayload;
}

std::size_t put_text(const char* text, std::span<std::uint8_t> out) noexcept {
  const std::size_t n = std::strlen(text);
  if (out.size() < n) return 0;
  std::memcpy(out.data(), text, n);
  return n;
}

/// A decimal integer of at most 3 digits at `s`; advances `s`; -1 if none.
int read_int(std::span<const char> line, std::size_t& s) noexcept {
  int v = 0, digits = 0;
  while (s < line.size() && line[s] >= '0' && line[s] <= '9' && digits < 3) {
    v = v * 10 + (line[s] - '0');
    ++s;
    ++digits;
  }
  return digits > 0 ? v : -1;
}

}  // namespace

std::size_t binary_size(Item i) noexcept {
  switch (i) {
    case Item::space:
    case Item::crlf:
      return 0;
    case Item::position:
    case Item::position_extended:
    case Item::euler:
    case Item::euler_extended:
      return 12;  // three float32 (the extended forms differ only in the ASCII format)
    case Item::direction_cosines:
      return 36;  // nine float32
    case Item::quaternion:
      return 16;
    case Item::timestamp:
    case Item::frame_count:
    case Item::stylus:
    case Item::distortion:
    case Item::external_sync:
      return 4;
  }
  return 0;
}

std::size_t OutputList::payload_size() const noexcept {
  if (count == 0 || count > kMaxItems) return 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const std::size_t s = binary_size(items[k]);
    if (s == 0) return 0;
    n += s;
  }
  return n <= kMaxPayload ? n : 0;
}

OutputList default_output_list() noexcept {
  OutputList l;
  l.items[l.count++] = Item::position;
  l.items[l.count++] = Item::quaternion;
  l.items[l.count++] = Item::timestamp;
  l.items[l.count++] = Item::frame_count;
  return l;
}

const char* to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::ok:
      return "ok";
    case ParseError::device_error:
      return "device_error";
    case ParseError::bad_size:
      return "bad_size";
    case ParseError::bad_output_list:
      return "bad_output_list";
  }
  return "?";
}

bool Deframer::next(Frame& out) noexcept {
  for (;;) {
    // Skip to an 'L' followed by 'Y' (or an 'L' at the end: it may be one).
    while (!win_.empty() && !(win_[0] == 'L' && (win_.size() == 1 || win_[1] == 'Y'))) {
      win_.consume(1);
      ++stats_.garbage_bytes;
    }
    if (win_.size() < kHeaderSize) return false;
    const std::uint8_t* p = win_.data();
    if (!valid_header(p)) {
      ++stats_.header_errors;
      win_.consume(1);
      ++stats_.garbage_bytes;
      continue;
    }
    const auto size = static_cast<std::size_t>(p[6] | (p[7] << 8));
    if (win_.size() < kHeaderSize + size) return false;
    out.header.station = p[2];
    out.header.command = static_cast<char>(p[3]);
    out.header.error = p[4];
    out.header.reserved = p[5];
    out.header.size = static_cast<std::int16_t>(size);
    std::memcpy(out.payload.data(), p + kHeaderSize, size);
    win_.consume(kHeaderSize + size);
    ++stats_.frames;
    stats_.frame_bytes += kHeaderSize + size;
    return true;
  }
}

ParseError parse_record(const Frame& f, const OutputList& list, Record& out) noexcept {
  out = Record{};
  out.station = f.header.station;
  out.command = f.header.command;
  out.error = f.header.error;
  if (!no_error(f.header.error)) return ParseError::device_error;
  const std::size_t expected = list.payload_size();
  if (expected == 0) return ParseError::bad_output_list;
  if (static_cast<std::size_t>(f.header.size) != expected) return ParseError::bad_size;
  const std::uint8_t* p = f.payload.data();
  for (std::size_t k = 0; k < list.count; ++k) {
    switch (list.items[k]) {
      case Item::position:
      case Item::position_extended:
        out.has_position = true;
        for (int i = 0; i < 3; ++i) out.position_m[i] = static_cast<double>(lef(p + 4 * i)) * kMetresPerInch;
        break;
      case Item::euler:
      case Item::euler_extended:
        out.has_euler = true;
        for (int i = 0; i < 3; ++i) out.euler_deg[i] = static_cast<double>(lef(p + 4 * i));
        break;
      case Item::quaternion:
        out.has_quaternion = true;
        for (int i = 0; i < 4; ++i) out.quaternion_wxyz[i] = static_cast<double>(lef(p + 4 * i));
        break;
      case Item::timestamp:
        out.has_timestamp = true;
        out.timestamp_ms = le32(p);
        break;
      case Item::frame_count:
        out.has_frame_count = true;
        out.frame_count = le32(p);
        break;
      case Item::distortion:
        out.has_distortion = true;
        out.distortion = le32(p);
        break;
      default:
        break;  // direction cosines, stylus, sync: sized, not decoded
    }
    p += binary_size(list.items[k]);
  }
  return ParseError::ok;
}

std::size_t encode_record(const Record& r, const OutputList& list, std::span<std::uint8_t> out) noexcept {
  const std::size_t size = list.payload_size();
  if (size == 0 || out.size() < kHeaderSize + size) return 0;
  std::uint8_t* h = out.data();
  h[0] = 'L';
  h[1] = 'Y';
  h[2] = r.station;
  h[3] = static_cast<std::uint8_t>(r.command);
  h[4] = r.error;
  h[5] = 0;
  h[6] = static_cast<std::uint8_t>(size & 0xFF);
  h[7] = static_cast<std::uint8_t>(size >> 8);
  std::uint8_t* p = h + kHeaderSize;
  std::memset(p, 0, size);
  for (std::size_t k = 0; k < list.count; ++k) {
    switch (list.items[k]) {
      case Item::position:
      case Item::position_extended:
        for (int i = 0; i < 3; ++i) putf(p + 4 * i, r.position_m[i] / kMetresPerInch);
        break;
      case Item::euler:
      case Item::euler_extended:
        for (int i = 0; i < 3; ++i) putf(p + 4 * i, r.euler_deg[i]);
        break;
      case Item::quaternion:
        for (int i = 0; i < 4; ++i) putf(p + 4 * i, r.quaternion_wxyz[i]);
        break;
      case Item::timestamp:
        put32(p, r.timestamp_ms);
        break;
      case Item::frame_count:
        put32(p, r.frame_count);
        break;
      case Item::distortion:
        put32(p, r.distortion);
        break;
      default:
        break;
    }
    p += binary_size(list.items[k]);
  }
  return kHeaderSize + size;
}

std::size_t encode_format(bool binary, std::span<std::uint8_t> out) noexcept {
  return put_text(binary ? "F1\r" : "F0\r", out);
}
std::size_t encode_units(bool centimetres, std::span<std::uint8_t> out) noexcept {
  return put_text(centimetres ? "U1\r" : "U0\r", out);
}
std::size_t encode_rate(int hz, std::span<std::uint8_t> out) noexcept {
  if (hz == 120) return put_text("R3\r", out);
  if (hz == 240) return put_text("R4\r", out);
  return 0;
}
std::size_t encode_continuous(std::span<std::uint8_t> out) noexcept { return put_text("C\r", out); }
std::size_t encode_poll(std::span<std::uint8_t> out) noexcept { return put_text("P", out); }

std::size_t encode_output_list(int station, const OutputList& list, std::span<std::uint8_t> out) noexcept {
  if (station < 0 || station > kMaxStations || list.payload_size() == 0) return 0;
  char text[CommandReader::kMaxCommand];
  int n = station == 0 ? std::snprintf(text, sizeof text, "O*") : std::snprintf(text, sizeof text, "O%d", station);
  for (std::size_t k = 0; k < list.count; ++k) {
    n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), ",%d", static_cast<int>(list.items[k]));
  }
  n += std::snprintf(text + n, sizeof text - static_cast<std::size_t>(n), "\r");
  return put_text(text, out);
}

Command parse_command(std::span<const char> line) noexcept {
  Command c;
  if (line.empty()) return c;
  c.letter = line[0];
  std::size_t s = 1;
  switch (line[0]) {
    case 'P':
    case 'p':
      c.kind = Command::Kind::poll;
      c.valid = line.size() == 1;
      return c;
    case 'C':
    case 'c':
      c.kind = Command::Kind::continuous;
      c.valid = line.size() == 1;
      return c;
    case 'F':
    case 'f':
    case 'U':
    case 'u':
    case 'R':
    case 'r': {
      const char l = static_cast<char>(line[0] & ~0x20);
      c.kind = l == 'F' ? Command::Kind::format : l == 'U' ? Command::Kind::units : Command::Kind::rate;
      c.value = read_int(line, s);
      const int max = c.kind == Command::Kind::rate ? 4 : 1;
      c.valid = s == line.size() && c.value >= (c.kind == Command::Kind::rate ? 1 : 0) && c.value <= max;
      return c;
    }
    case 'O':
    case 'o': {
      c.kind = Command::Kind::output_list;
      if (s < line.size() && line[s] == '*') {
        c.station = 0;
        ++s;
      } else {
        c.station = read_int(line, s);
        if (c.station < 1 || c.station > kMaxStations) return c;
      }
      while (s < line.size()) {
        if (line[s] != ',' || c.list.count == kMaxItems) return c;
        ++s;
        const int item = read_int(line, s);
        if (item < 0 || item > static_cast<int>(Item::external_sync)) return c;
        c.list.items[c.list.count++] = static_cast<Item>(item);
      }
      c.valid = c.list.count > 0;
      return c;
    }
    default:
      return c;
  }
}

bool CommandReader::push(std::uint8_t byte, Command& out) noexcept {
  const char ch = static_cast<char>(byte);
  if (size_ == 0 && !overflow_ && (ch == 'P' || ch == 'p')) {
    out = parse_command({&ch, 1});
    return true;
  }
  if (ch == '\r' || ch == '\n') {
    const bool had = size_ > 0 && !overflow_;
    if (overflow_) ++dropped_;
    const std::size_t n = size_;
    size_ = 0;
    overflow_ = false;
    if (!had) return false;
    out = parse_command({line_.data(), n});
    return true;
  }
  if (size_ == kMaxCommand) {
    overflow_ = true;
    return false;
  }
  if (!overflow_) line_[size_++] = ch;
  return false;
}

}  // namespace sidestep::drivers::polhemus_liberty
