// sidestep drivers: Xsens Xbus framing, messages and MTData2.
#include "sidestep/drivers/xsens_xbus/xbus.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace sidestep::drivers::xsens_xbus {

namespace {

std::uint16_t be16(const std::uint8_t* p) noexcept { return static_cast<std::uint16_t>((p[0] << 8) | p[1]); }
std::uint32_t be32(const std::uint8_t* p) noexcept {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | p[3];
}
std::uint64_t be64(const std::uint8_t* p) noexcept { return (static_cast<std::uint64_t>(be32(p)) << 32) | be32(p + 4); }
void put16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}

/// Bytes of one number in `f`.
std::size_t number_size(NumberFormat f) noexcept {
  switch (f) {
    case NumberFormat::float32:
    case NumberFormat::fp1220:
      return 4;
    case NumberFormat::fp1632:
      return 6;
    case NumberFormat::float64:
      return 8;
  }
  return 4;
}

double read_number(const std::uint8_t* p, NumberFormat f) noexcept {
  switch (f) {
    case NumberFormat::float32: {
      const std::uint32_t bits = be32(p);
      float v;
      std::memcpy(&v, &bits, sizeof v);
      return static_cast<double>(v);
    }
    case NumberFormat::fp1220:
      return static_cast<double>(static_cast<std::int32_t>(be32(p))) / 1048576.0;  // 2^20
    case NumberFormat::fp1632: {
      // A 32-bit fraction, then the signed 16-bit integer part: a signed
      // 48-bit fixed-point number with 32 fraction bits.
      const std::uint32_t fraction = be32(p);
      const auto integer = static_cast<std::int16_t>(be16(p + 4));
      const std::int64_t raw = static_cast<std::int64_t>(integer) * 4294967296LL + fraction;
      return static_cast<double>(raw) / 4294967296.0;
    }
    case NumberFormat::float64: {
      const std::uint64_t bits = be64(p);
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
  }
  return 0.0;
}

void write_number(std::uint8_t* p, double v, NumberFormat f) noexcept {
  switch (f) {
    case NumberFormat::float32: {
      const auto x = static_cast<float>(v);
      std::uint32_t bits;
      std::memcpy(&bits, &x, sizeof bits);
      put32(p, bits);
      return;
    }
    case NumberFormat::fp1220: {
      const double s = std::clamp(std::nearbyint(v * 1048576.0), -2147483648.0, 2147483647.0);
      put32(p, static_cast<std::uint32_t>(static_cast<std::int32_t>(s)));
      return;
    }
    case NumberFormat::fp1632: {
      const double s = std::clamp(std::nearbyint(v * 4294967296.0), -140737488355328.0, 140737488355327.0);
      const auto raw = static_cast<std::int64_t>(s);
      put32(p, static_cast<std::uint32_t>(raw & 0xFFFFFFFF));
      put16(p + 4, static_cast<std::uint16_t>(static_cast<std::uint64_t>(raw >> 32) & 0xFFFF));
      return;
    }
    case NumberFormat::float64: {
      std::uint64_t bits;
      std::memcpy(&bits, &v, sizeof bits);
      put32(p, static_cast<std::uint32_t>(bits >> 32));
      put32(p + 4, static_cast<std::uint32_t>(bits));
      return;
    }
  }
}

template <std::size_t N>
ParseError read_field(const std::uint8_t* p, std::size_t size, std::uint16_t id, Field<N>& out) noexcept {
  const auto format = static_cast<NumberFormat>(id & 0x3);
  if (size != N * number_size(format)) return ParseError::bad_item_size;
  out.present = true;
  out.format = format;
  const unsigned frame = (id >> 2) & 0x3;
  out.frame = frame <= 2 ? static_cast<CoordinateFrame>(frame) : CoordinateFrame::enu;
  for (std::size_t i = 0; i < N; ++i) out.value[i] = read_number(p + i * number_size(format), format);
  return ParseError::ok;
}

std::size_t command(std::uint8_t m, std::span<std::uint8_t> out) noexcept { return encode_frame(m, {}, out); }

}  // namespace

std::size_t encode_frame(std::uint8_t m, std::span<const std::uint8_t> payload, std::span<std::uint8_t> out) noexcept {
  if (payload.size() > kMaxPayload) return 0;
  const bool extended = payload.size() >= 0xFF;
  const std::size_t total = 4 + (extended ? 2 : 0) + payload.size() + 1;
  if (out.size() < total) return 0;
  std::size_t n = 0;
  out[n++] = kPreamble;
  out[n++] = kMasterBid;
  out[n++] = m;
  if (extended) {
    out[n++] = 0xFF;
    put16(&out[n], static_cast<std::uint16_t>(payload.size()));
    n += 2;
  } else {
    out[n++] = static_cast<std::uint8_t>(payload.size());
  }
  if (!payload.empty()) std::memcpy(&out[n], payload.data(), payload.size());
  n += payload.size();
  unsigned sum = 0;
  for (std::size_t i = 1; i < n; ++i) sum += out[i];
  out[n++] = static_cast<std::uint8_t>(-sum & 0xFF);
  return n;
}

// ---- Deframer ----

bool Deframer::next(Frame& out) noexcept {
  for (;;) {
    // Skip to a preamble followed by the master's BID.
    while (!win_.empty() && win_[0] != kPreamble) {
      win_.consume(1);
      ++stats_.garbage_bytes;
    }
    const std::size_t have = win_.size();
    if (have < 4) return false;
    const std::uint8_t* p = win_.data();
    std::size_t header = 4;
    std::size_t size = p[3];
    if (p[3] == 0xFF) {
      if (have < 6) return false;
      size = be16(p + 4);
      header = 6;
      if (size > kMaxPayload) {
        ++stats_.length_errors;
        ++stats_.garbage_bytes;
        win_.consume(1);
        continue;
      }
    }
    const std::size_t total = header + size + 1;
    if (have < total) return false;
    unsigned sum = 0;
    for (std::size_t i = 1; i < total; ++i) sum += p[i];
    if ((sum & 0xFF) != 0) {
      ++stats_.checksum_errors;
      ++stats_.garbage_bytes;  // the preamble; the rest is rescanned
      win_.consume(1);
      continue;
    }
    out.bid = p[1];
    out.mid = p[2];
    out.size = static_cast<std::uint16_t>(size);
    std::memcpy(out.payload.data(), p + header, size);
    win_.consume(total);
    ++stats_.frames;
    stats_.frame_bytes += total;
    return true;
  }
}

const char* to_string(ParseError e) noexcept {
  switch (e) {
    case ParseError::ok:
      return "ok";
    case ParseError::wrong_mid:
      return "another message";
    case ParseError::bad_size:
      return "wrong payload size";
    case ParseError::item_overrun:
      return "an MTData2 item runs past the payload";
    case ParseError::bad_item_size:
      return "an MTData2 item's size does not fit its type";
    case ParseError::too_many_items:
      return "more entries than fit";
  }
  return "?";
}

ParseError parse_mtdata2(const Frame& f, MtData2& out) noexcept {
  out = {};
  if (f.mid != mid::mtdata2) return ParseError::wrong_mid;
  const std::uint8_t* p = f.payload.data();
  std::size_t i = 0;
  while (i < f.size) {
    if (f.size - i < 3) return ParseError::item_overrun;
    const std::uint16_t id = be16(p + i);
    const std::size_t size = p[i + 2];
    i += 3;
    if (size > f.size - i) return ParseError::item_overrun;
    const std::uint8_t* d = p + i;
    i += size;
    ParseError e = ParseError::ok;
    switch (id & 0xFFF0) {
      case xdi::packet_counter:
        if (size != 2) return ParseError::bad_item_size;
        out.has_packet_counter = true;
        out.packet_counter = be16(d);
        break;
      case xdi::sample_time_fine:
        if (size != 4) return ParseError::bad_item_size;
        out.has_sample_time_fine = true;
        out.sample_time_fine = be32(d);
        break;
      case xdi::status_word:
        if (size != 4) return ParseError::bad_item_size;
        out.has_status_word = true;
        out.status_word = be32(d);
        break;
      case xdi::baro_pressure:
        if (size != 4) return ParseError::bad_item_size;
        out.has_baro_pressure = true;
        out.baro_pressure = be32(d);
        break;
      case xdi::quaternion:
        e = read_field(d, size, id, out.quaternion);
        break;
      case xdi::rotation_matrix:
        e = read_field(d, size, id, out.rotation_matrix);
        break;
      case xdi::euler_angles:
        e = read_field(d, size, id, out.euler_angles);
        break;
      case xdi::acceleration:
        e = read_field(d, size, id, out.acceleration);
        break;
      case xdi::delta_v:
        e = read_field(d, size, id, out.delta_v);
        break;
      case xdi::free_acceleration:
        e = read_field(d, size, id, out.free_acceleration);
        break;
      case xdi::rate_of_turn:
        e = read_field(d, size, id, out.rate_of_turn);
        break;
      case xdi::delta_q:
        e = read_field(d, size, id, out.delta_q);
        break;
      case xdi::magnetic_field:
        e = read_field(d, size, id, out.magnetic_field);
        break;
      case xdi::temperature:
        e = read_field(d, size, id, out.temperature);
        break;
      default:
        ++out.unknown_items;
        break;
    }
    if (e != ParseError::ok) return e;
  }
  return ParseError::ok;
}

ParseError parse_output_configuration(const Frame& f, OutputConfiguration& out) noexcept {
  out = {};
  if (f.mid != mid::output_configuration && f.mid != mid::set_output_configuration) return ParseError::wrong_mid;
  if (f.size % 4 != 0) return ParseError::bad_size;
  if (f.size / 4 > kMaxOutputConfig) return ParseError::too_many_items;
  out.count = f.size / 4;
  for (std::size_t k = 0; k < out.count; ++k) {
    out.entries[k] = {be16(&f.payload[4 * k]), be16(&f.payload[4 * k + 2])};
  }
  return ParseError::ok;
}

ParseError parse_firmware_rev(const Frame& f, FirmwareRev& out) noexcept {
  out = {};
  if (f.mid != mid::firmware_rev) return ParseError::wrong_mid;
  if (f.size != 3 && f.size != 11) return ParseError::bad_size;  // older firmware: the three bytes alone
  out.major = f.payload[0];
  out.minor = f.payload[1];
  out.revision = f.payload[2];
  if (f.size == 11) {
    out.build = be32(&f.payload[3]);
    out.svn_revision = be32(&f.payload[7]);
  }
  return ParseError::ok;
}

ParseError parse_device_id(const Frame& f, std::uint32_t& out) noexcept {
  out = 0;
  if (f.mid != mid::device_id && f.mid != mid::init_mt_results) return ParseError::wrong_mid;
  if (f.size != 4 && f.size != 8) return ParseError::bad_size;  // 8: the MTi-600's 64-bit id, its low word kept
  out = be32(&f.payload[f.size - 4]);
  return ParseError::ok;
}

ParseError parse_configuration(const Frame& f, Configuration& out) noexcept {
  out = {};
  if (f.mid != mid::configuration) return ParseError::wrong_mid;
  if (f.size != 118) return ParseError::bad_size;
  const std::uint8_t* p = f.payload.data();
  out.device_id = be32(p);
  out.sample_period = be16(p + 4);
  out.output_skip_factor = be16(p + 6);
  out.num_devices = be16(p + 96);
  out.device_id_2 = be32(p + 98);
  out.output_settings = be32(p + 106);
  return ParseError::ok;
}

ParseError parse_filter_profiles(const Frame& f, FilterProfiles& out) noexcept {
  out = {};
  if (f.mid != mid::available_filter_profiles) return ParseError::wrong_mid;
  if (f.size % 22 != 0) return ParseError::bad_size;
  if (f.size / 22 > kMaxFilterProfiles) return ParseError::too_many_items;
  out.count = f.size / 22;
  for (std::size_t k = 0; k < out.count; ++k) {
    const std::uint8_t* r = &f.payload[22 * k];
    FilterProfile& p = out.profiles[k];
    p.type = r[0];
    p.version = r[1];
    std::size_t n = 20;
    while (n > 0 && (r[2 + n - 1] == ' ' || r[2 + n - 1] == 0)) --n;
    for (std::size_t c = 0; c < n; ++c) p.label[c] = static_cast<char>(r[2 + c]);
  }
  return ParseError::ok;
}

ParseError parse_error(const Frame& f, std::uint8_t& code) noexcept {
  code = 0;
  if (f.mid != mid::error) return ParseError::wrong_mid;
  if (f.size < 1) return ParseError::bad_size;
  code = f.payload[0];
  return ParseError::ok;
}

std::size_t encode_goto_config(std::span<std::uint8_t> out) noexcept { return command(mid::goto_config, out); }
std::size_t encode_goto_measurement(std::span<std::uint8_t> out) noexcept {
  return command(mid::goto_measurement, out);
}
std::size_t encode_req_did(std::span<std::uint8_t> out) noexcept { return command(mid::req_did, out); }
std::size_t encode_init_mt(std::span<std::uint8_t> out) noexcept { return command(mid::init_mt, out); }
std::size_t encode_req_configuration(std::span<std::uint8_t> out) noexcept {
  return command(mid::req_configuration, out);
}
std::size_t encode_req_fw_rev(std::span<std::uint8_t> out) noexcept { return command(mid::req_fw_rev, out); }
std::size_t encode_req_available_filter_profiles(std::span<std::uint8_t> out) noexcept {
  return command(mid::req_available_filter_profiles, out);
}
std::size_t encode_set_string_output_type(std::uint16_t type, std::span<std::uint8_t> out) noexcept {
  std::uint8_t p[2];
  put16(p, type);
  return encode_frame(mid::set_string_output_type, p, out);
}
std::size_t encode_req_emts(std::uint8_t bank, std::uint8_t length, std::span<std::uint8_t> out) noexcept {
  const std::uint8_t p[2] = {bank, length};
  return encode_frame(mid::req_emts, p, out);
}
std::size_t encode_set_output_configuration(std::span<const OutputConfigEntry> entries,
                                            std::span<std::uint8_t> out) noexcept {
  if (entries.size() > kMaxOutputConfig) return 0;
  std::array<std::uint8_t, 4 * kMaxOutputConfig> p{};
  for (std::size_t k = 0; k < entries.size(); ++k) {
    put16(&p[4 * k], entries[k].xdi);
    put16(&p[4 * k + 2], entries[k].frequency);
  }
  return encode_frame(mid::set_output_configuration, {p.data(), 4 * entries.size()}, out);
}

std::size_t encode_mtdata2(const MtData2& d, std::span<std::uint8_t> out) noexcept {
  std::array<std::uint8_t, kMaxPayload> p{};
  std::size_t n = 0;
  auto header = [&](std::uint16_t id, std::size_t size) {
    put16(&p[n], id);
    p[n + 2] = static_cast<std::uint8_t>(size);
    n += 3;
  };
  auto u16_item = [&](std::uint16_t id, std::uint16_t v) {
    header(id, 2);
    put16(&p[n], v);
    n += 2;
  };
  auto u32_item = [&](std::uint16_t id, std::uint32_t v) {
    header(id, 4);
    put32(&p[n], v);
    n += 4;
  };
  auto field = [&](std::uint16_t base, const auto& f) {
    if (!f.present) return;
    const std::size_t each = number_size(f.format);
    header(static_cast<std::uint16_t>(base | (static_cast<unsigned>(f.frame) << 2) | static_cast<unsigned>(f.format)),
           f.value.size() * each);
    for (double v : f.value) {
      write_number(&p[n], v, f.format);
      n += each;
    }
  };
  if (d.has_packet_counter) u16_item(xdi::packet_counter, d.packet_counter);
  if (d.has_sample_time_fine) u32_item(xdi::sample_time_fine, d.sample_time_fine);
  field(xdi::quaternion, d.quaternion);
  field(xdi::rotation_matrix, d.rotation_matrix);
  field(xdi::euler_angles, d.euler_angles);
  field(xdi::acceleration, d.acceleration);
  field(xdi::delta_v, d.delta_v);
  field(xdi::free_acceleration, d.free_acceleration);
  field(xdi::rate_of_turn, d.rate_of_turn);
  field(xdi::delta_q, d.delta_q);
  field(xdi::magnetic_field, d.magnetic_field);
  field(xdi::temperature, d.temperature);
  if (d.has_baro_pressure) u32_item(xdi::baro_pressure, d.baro_pressure);
  if (d.has_status_word) u32_item(xdi::status_word, d.status_word);
  return encode_frame(mid::mtdata2, {p.data(), n}, out);
}

}  // namespace sidestep::drivers::xsens_xbus
