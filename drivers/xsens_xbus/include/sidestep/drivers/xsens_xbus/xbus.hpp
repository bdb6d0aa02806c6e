// sidestep drivers: the Xsens Xbus protocol (MT low-level communication) of
// the MTi 1/10/100/600 series over serial, USB (a CDC tty) or Bluetooth
// (/dev/rfcommN): framing, the deframer, the messages the session uses and
// MTData2, decoded from and encoded to bytes. Pure functions and a
// fixed-buffer deframer; the session is in session.hpp.
//
// A frame: 0xFA (preamble), BID (0xFF: the master device), MID, LEN, DATA,
// CS; LEN 0xFF means a big-endian 16-bit extended length follows (at most
// kMaxPayload); (BID + MID + LEN bytes + DATA + CS) mod 256 == 0. All
// multi-byte fields are big-endian.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/drivers/byte_window.hpp"

namespace sidestep::drivers::xsens_xbus {

inline constexpr std::uint8_t kPreamble = 0xFA;
inline constexpr std::uint8_t kMasterBid = 0xFF;
/// The largest payload an extended-length frame carries (Xbus: 2048).
inline constexpr std::size_t kMaxPayload = 2048;
/// The largest whole frame: preamble, BID, MID, LEN, extended length, payload, checksum.
inline constexpr std::size_t kMaxFrame = 1 + 1 + 1 + 1 + 2 + kMaxPayload + 1;

/// Message identifiers (MID) used here. An acknowledgement is the request's MID + 1.
namespace mid {
inline constexpr std::uint8_t req_did = 0x00;
inline constexpr std::uint8_t device_id = 0x01;
inline constexpr std::uint8_t init_mt = 0x02;
inline constexpr std::uint8_t init_mt_results = 0x03;
inline constexpr std::uint8_t req_configuration = 0x0C;
inline constexpr std::uint8_t configuration = 0x0D;
inline constexpr std::uint8_t goto_measurement = 0x10;
inline constexpr std::uint8_t goto_measurement_ack = 0x11;
inline constexpr std::uint8_t req_fw_rev = 0x12;
inline constexpr std::uint8_t firmware_rev = 0x13;
inline constexpr std::uint8_t goto_config = 0x30;
inline constexpr std::uint8_t goto_config_ack = 0x31;
inline constexpr std::uint8_t mtdata2 = 0x36;
inline constexpr std::uint8_t wake_up = 0x3E;
inline constexpr std::uint8_t error = 0x42;
inline constexpr std::uint8_t req_available_filter_profiles = 0x62;
inline constexpr std::uint8_t available_filter_profiles = 0x63;
inline constexpr std::uint8_t set_string_output_type = 0x8E;
inline constexpr std::uint8_t string_output_type_ack = 0x8F;
inline constexpr std::uint8_t req_emts = 0x90;
inline constexpr std::uint8_t set_output_configuration = 0xC0;
inline constexpr std::uint8_t output_configuration = 0xC1;
}  // namespace mid

struct Frame {
  std::uint8_t bid = kMasterBid;
  std::uint8_t mid = 0;
  std::uint16_t size = 0;  ///< payload bytes
  std::array<std::uint8_t, kMaxPayload> payload{};
  [[nodiscard]] std::span<const std::uint8_t> data() const noexcept { return {payload.data(), size}; }
};

/// Writes one frame (`mid`, `payload`, BID 0xFF) into `out`; returns its
/// size, or 0 when `out` is too small or the payload longer than kMaxPayload.
/// Payloads of 255 bytes and more use the extended length.
[[nodiscard]] std::size_t encode_frame(std::uint8_t mid, std::span<const std::uint8_t> payload,
                                       std::span<std::uint8_t> out) noexcept;

/// What the deframer counts instead of logging; every byte pushed is
/// accounted for: in a frame, dropped as garbage (before a preamble, or the
/// preamble of a frame that failed), or still buffered.
struct DeframerStats {
  std::uint64_t frames = 0;
  std::uint64_t frame_bytes = 0;      ///< bytes of the frames delivered, header and checksum included
  std::uint64_t garbage_bytes = 0;    ///< bytes skipped while looking for a preamble
  std::uint64_t checksum_errors = 0;  ///< candidate frames whose checksum failed (their preamble dropped, rescanned)
  std::uint64_t length_errors = 0;    ///< an extended length over kMaxPayload (preamble dropped, rescanned)
  std::uint64_t overflow_bytes = 0;   ///< bytes refused because the buffer was full (push returned fewer)
};

/// Bytes in arbitrary chunks to whole frames, in a fixed buffer. After a
/// checksum or length error it drops only the preamble and rescans, so a
/// frame that starts inside a broken one is still found; a device already
/// streaming when we connect (a frame cut at the start) costs that frame.
class Deframer : public WindowDeframer<2 * kMaxFrame, DeframerStats> {
 public:
  /// The next whole, valid frame, if one is buffered.
  [[nodiscard]] bool next(Frame& out) noexcept;
};

enum class ParseError : std::uint8_t {
  ok,
  wrong_mid,       ///< the frame is another message
  bad_size,        ///< the payload's size does not fit the message
  item_overrun,    ///< an MTData2 item runs past the payload
  bad_item_size,   ///< an MTData2 item's size does not fit its data type and number format
  too_many_items,  ///< more output-configuration entries or filter profiles than fit
};

[[nodiscard]] const char* to_string(ParseError e) noexcept;

/// The number format in an MTData2 identifier's low two bits.
enum class NumberFormat : std::uint8_t { float32 = 0, fp1220 = 1, fp1632 = 2, float64 = 3 };
/// The coordinate frame in bits 2-3.
enum class CoordinateFrame : std::uint8_t { enu = 0, ned = 1, nwu = 2 };

/// MTData2 data identifiers (XDI) with format and frame bits clear.
namespace xdi {
inline constexpr std::uint16_t temperature = 0x0810;
inline constexpr std::uint16_t packet_counter = 0x1020;
inline constexpr std::uint16_t sample_time_fine = 0x1060;
inline constexpr std::uint16_t quaternion = 0x2010;
inline constexpr std::uint16_t rotation_matrix = 0x2020;
inline constexpr std::uint16_t euler_angles = 0x2030;
inline constexpr std::uint16_t baro_pressure = 0x3010;
inline constexpr std::uint16_t delta_v = 0x4010;
inline constexpr std::uint16_t acceleration = 0x4020;
inline constexpr std::uint16_t free_acceleration = 0x4030;
inline constexpr std::uint16_t rate_of_turn = 0x8020;
inline constexpr std::uint16_t delta_q = 0x8030;
inline constexpr std::uint16_t magnetic_field = 0xC020;
inline constexpr std::uint16_t status_word = 0xE020;
}  // namespace xdi

/// One vector-valued output: its values (as the device sent them,
/// converted to double) and how they came.
template <std::size_t N>
struct Field {
  bool present = false;
  NumberFormat format = NumberFormat::float32;
  CoordinateFrame frame = CoordinateFrame::enu;
  std::array<double, N> value{};
};

/// One MTData2 message. Units as the device sends them: quaternion (w, x,
/// y, z) from the sensor frame to the coordinate frame; rotation matrix
/// column-major as on the wire; Euler angles roll, pitch, yaw in degrees;
/// acceleration and free acceleration m/s^2; delta-v m/s; rate of turn
/// rad/s; delta-q a unit quaternion; magnetic field in arbitrary units
/// (normalised to the calibration); temperature degC; pressure Pa.
struct MtData2 {
  bool has_packet_counter = false;
  std::uint16_t packet_counter = 0;
  bool has_sample_time_fine = false;
  std::uint32_t sample_time_fine = 0;  ///< 10 kHz ticks
  bool has_status_word = false;
  std::uint32_t status_word = 0;
  bool has_baro_pressure = false;
  std::uint32_t baro_pressure = 0;  ///< Pa (u32 whatever the format bits say)
  Field<4> quaternion;
  Field<9> rotation_matrix;
  Field<3> euler_angles;
  Field<3> acceleration;
  Field<3> delta_v;
  Field<3> free_acceleration;
  Field<3> rate_of_turn;
  Field<4> delta_q;
  Field<3> magnetic_field;
  Field<1> temperature;
  std::uint16_t unknown_items = 0;  ///< items of other identifiers, skipped
};

[[nodiscard]] ParseError parse_mtdata2(const Frame& f, MtData2& out) noexcept;

struct OutputConfigEntry {
  std::uint16_t xdi = 0;        ///< with format and frame bits
  std::uint16_t frequency = 0;  ///< Hz; 0xFFFF: with every packet (counters, status)
};
inline constexpr std::size_t kMaxOutputConfig = 32;
struct OutputConfiguration {
  std::size_t count = 0;
  std::array<OutputConfigEntry, kMaxOutputConfig> entries{};
};

/// SetOutputConfiguration (0xC0) and its acknowledgement (0xC1) carry the same list.
[[nodiscard]] ParseError parse_output_configuration(const Frame& f, OutputConfiguration& out) noexcept;

struct FirmwareRev {
  std::uint8_t major = 0, minor = 0, revision = 0;
  std::uint32_t build = 0, svn_revision = 0;
};
[[nodiscard]] ParseError parse_firmware_rev(const Frame& f, FirmwareRev& out) noexcept;

/// DeviceID (0x01) and InitMTResults (0x03): the 4-byte device id.
[[nodiscard]] ParseError parse_device_id(const Frame& f, std::uint32_t& out) noexcept;

struct Configuration {
  std::uint32_t device_id = 0;
  std::uint16_t sample_period = 0;  ///< in 1/115200 s
  std::uint16_t output_skip_factor = 0;
  std::uint16_t num_devices = 0;
  std::uint32_t device_id_2 = 0;  ///< the first (only) device's id
  std::uint32_t output_settings = 0;
};
[[nodiscard]] ParseError parse_configuration(const Frame& f, Configuration& out) noexcept;

struct FilterProfile {
  std::uint8_t type = 0;
  std::uint8_t version = 0;
  std::array<char, 21> label{};  ///< NUL-terminated, trailing spaces removed
};
inline constexpr std::size_t kMaxFilterProfiles = 16;
struct FilterProfiles {
  std::size_t count = 0;
  std::array<FilterProfile, kMaxFilterProfiles> profiles{};
};
[[nodiscard]] ParseError parse_filter_profiles(const Frame& f, FilterProfiles& out) noexcept;

/// The Error message (0x42): its one-byte code (e.g. 0x04 message not valid).
[[nodiscard]] ParseError parse_error(const Frame& f, std::uint8_t& code) noexcept;

// ---- host commands: each writes one whole frame into `out` (0: too small) ----

[[nodiscard]] std::size_t encode_goto_config(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_goto_measurement(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_req_did(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_init_mt(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_req_configuration(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_req_fw_rev(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_req_available_filter_profiles(std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_set_string_output_type(std::uint16_t type, std::span<std::uint8_t> out) noexcept;
/// ReqEMTS: the extended-MT-settings bank and length to read (MT Manager: 0x00, 0xFF).
[[nodiscard]] std::size_t encode_req_emts(std::uint8_t bank, std::uint8_t length, std::span<std::uint8_t> out) noexcept;
[[nodiscard]] std::size_t encode_set_output_configuration(std::span<const OutputConfigEntry> entries,
                                                          std::span<std::uint8_t> out) noexcept;

// ---- the device side (emulators, tests): MTData2 from values ----

/// Encodes `d`'s present fields as MTData2 items in the order the MTi sends
/// them (counter, time, orientation, pressure, acceleration, rate of turn,
/// magnetic field, temperature, status), each in its own `format` and
/// `frame`; returns the frame's size (0: too small).
[[nodiscard]] std::size_t encode_mtdata2(const MtData2& d, std::span<std::uint8_t> out) noexcept;

}  // namespace sidestep::drivers::xsens_xbus
