// The LMDscandata telegram (sSN streamed / sRA polled) of SICK TiM, LMS
// and related scanners, in CoLa A (ASCII hex tokens) and CoLa B
// (big-endian binary). Parsed into a fixed-capacity Scan: no heap, every
// length checked against the telegram, an error value for anything else.
// Wire layout (CoLa B, offsets from the first 02 of the frame) is in
// drivers/sick_tim/README.md.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "sidestep/drivers/sick_tim/cola.hpp"

namespace sidestep::drivers::sick_tim {

inline constexpr int kMaxPoints = 2048;   ///< per channel (LMS511: 1141; TiM781: 811)
inline constexpr int kMaxChannels16 = 5;  ///< DIST1..2, RSSI1..2, ANGL1 ...
inline constexpr int kMaxChannels8 = 5;
inline constexpr int kMaxEncoders = 4;
inline constexpr int kMaxText = 32;  ///< device name / comment bytes kept

struct Channel {
  std::array<char, 6> name{};  ///< "DIST1", "RSSI1", ... NUL-terminated
  std::uint8_t bits = 16;      ///< 16 or 8
  float scale = 1.0f;          ///< raw -> value: raw * scale + offset (DIST: mm, so x 0.001 for m)
  float offset = 0.0f;
  std::int32_t start_angle_1e4deg = 0;  ///< as on the wire (not rotated)
  std::uint16_t step_1e4deg = 0;
  std::uint16_t count = 0;
  std::array<std::uint16_t, kMaxPoints> values{};
  [[nodiscard]] bool is_distance() const noexcept { return name[0] == 'D' && name[1] == 'I' && name[2] == 'S'; }
  [[nodiscard]] bool is_rssi() const noexcept { return name[0] == 'R' && name[1] == 'S' && name[2] == 'S'; }
};

struct Encoder {
  std::uint32_t position = 0;
  std::uint16_t speed = 0;
};

struct ScanTime {
  std::uint16_t year = 0;
  std::uint8_t month = 0, day = 0, hour = 0, minute = 0, second = 0;
  std::uint32_t microsecond = 0;
};

struct Scan {
  bool polled = false;  ///< sRA (reply to sRN) rather than sSN (streamed)
  std::uint16_t version = 0, device_number = 0;
  std::uint32_t serial = 0;
  std::array<std::uint8_t, 2> status{};
  std::uint16_t telegram_counter = 0, scan_counter = 0;
  std::uint32_t time_since_startup_us = 0, time_of_transmission_us = 0;
  std::array<std::uint8_t, 2> inputs{}, outputs{};
  std::uint16_t reserved = 0;
  std::uint32_t scan_frequency_centihz = 0, measurement_frequency = 0;
  std::uint16_t encoder_count = 0;
  std::array<Encoder, kMaxEncoders> encoders{};
  std::uint8_t channels16 = 0, channels8 = 0;
  std::array<Channel, kMaxChannels16> ch16{};
  std::array<Channel, kMaxChannels8> ch8{};
  bool has_position = false;
  std::array<float, 6> position{};  ///< x, y, z, rotation x, y, z
  std::uint8_t rotation_type = 0;
  bool has_name = false, has_comment = false, has_time = false, has_event = false;
  std::array<char, kMaxText + 1> name{}, comment{};
  ScanTime time{};
  std::array<std::uint8_t, 16> event{};  ///< raw event block, if any

  /// The first distance channel (DIST1), or nullptr.
  [[nodiscard]] const Channel* distance() const noexcept;
  /// The first RSSI channel in either width, or nullptr.
  [[nodiscard]] const Channel* rssi() const noexcept;
};

/// Distance in metres of point i of a distance channel: raw * 0.001 *
/// scale + offset. NaN for raw 0 (no echo).
[[nodiscard]] double range_m(const Channel& c, int i) noexcept;
/// Every range of a distance channel in metres (NaN: no echo) into `out`,
/// as T (float or double). Returns how many were written: the channel's
/// count, or out.size() if that is smaller.
template <typename T>
[[nodiscard]] std::size_t ranges_m(const Channel& c, std::span<T> out) noexcept {
  const std::size_t n = std::size_t(c.count) < out.size() ? std::size_t(c.count) : out.size();
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<T>(range_m(c, static_cast<int>(i)));
  return n;
}
/// Wire angle (deg) of point i: (start + i * step) / 10000.
[[nodiscard]] double angle_deg(const Channel& c, int i) noexcept;

enum class ParseError : std::uint8_t {
  ok,
  not_scandata,   ///< not "sSN LMDscandata" / "sRA LMDscandata"
  truncated,      ///< the telegram ends inside a field
  trailing_data,  ///< bytes (B) or tokens (A) left after the last block
  bad_token,      ///< CoLa A: a token is not hex, or too long for its field
  too_many_encoders,
  too_many_channels,
  too_many_points,
  bad_channel_name,  ///< not five printable characters
  bad_block_flag,    ///< an optional-block flag other than 0 or 1
  bad_angle_step,    ///< step 0 with more than one point
};

[[nodiscard]] const char* to_string(ParseError e) noexcept;

/// Parses one deframed payload.
[[nodiscard]] ParseError parse_lmdscandata(Cola c, std::span<const std::uint8_t> payload, Scan& out) noexcept;

/// Encodes a Scan as an LMDscandata payload (unframed) in either encoding;
/// returns the length, or 0 if `out` is too small. Used by the emulator and
/// by the simulation board.
[[nodiscard]] std::size_t encode_lmdscandata(Cola c, const Scan& s, std::span<std::uint8_t> out) noexcept;

}  // namespace sidestep::drivers::sick_tim
