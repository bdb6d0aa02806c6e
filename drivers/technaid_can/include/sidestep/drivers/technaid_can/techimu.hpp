// sidestep drivers: Technaid Tech-IMU sensors on a CAN bus
// (../shared/reference/protocols.md, "Technaid Tech-IMU over CAN").
//
//   Commands: a CAN 2.0 data frame to the IMU's network id NID (11-bit),
//   DLC 1, data[0] an ASCII code (Code below); to the broadcast id 0x3F it
//   addresses every IMU. A poll is a data frame to 0x3F with DLC 0: every
//   IMU in an output mode answers with one sample.
//   Replies: on CAN id NID + 16, the sample's bytes split over as many
//   frames as it takes (8 bytes each, the last one shorter), in order, no
//   sequence number. The values are float32, little-endian (the IMU's and
//   the x86 / ARM host's byte order). The quaternion is 16 bytes in the
//   order x, y, z, w. After `A` the unit calibrates for about 6 s.
//
// What the reference leaves open, and what this driver assumes (no
// recording of a real Tech-IMU exists here): the order of the blocks in
// the combined modes follows their names (K: quaternion, rate of turn; L:
// quaternion, acceleration, rate of turn); the direction-cosine matrix is
// 9 values row by row; the modes that carry the quaternion (A, K, L) all
// calibrate; the answer to `c` is any frame on NID + 16. The values are in
// the units the IMU sends (its manual: m/s^2, rad/s; the magnetic field in
// its own units); nothing is converted.
//
// Pure functions: no allocation, no I/O. The session (session.hpp) and the
// device emulator (emulator/) are built on them.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "sidestep/hal/can_bus.hpp"

namespace sidestep::drivers::technaid_can {

inline constexpr std::uint32_t kBroadcastId = 0x3F;
inline constexpr std::uint32_t kReplyOffset = 16;
/// The largest network id whose reply id (NID + 16) stays below the
/// broadcast id.
inline constexpr std::uint8_t kMaxNid = 0x2E;
/// The longest sample (L: quaternion, acceleration, rate of turn).
inline constexpr std::size_t kMaxPayload = 40;
inline constexpr std::size_t kMaxReplyFrames = (kMaxPayload + 7) / 8;

enum class Code : std::uint8_t {
  quaternion = 'A',
  quaternion_gyro = 'K',
  quaternion_acc_gyro = 'L',
  acceleration = 'E',
  gyro = 'G',
  magnetometer = 'H',
  dcm = 'O',
  stop = 's',
  check = 'c',
  version = 'v',
};

/// True for the ten codes of the reference.
[[nodiscard]] bool is_code(std::uint8_t c) noexcept;
/// True for the codes that start an output mode (A K L E G H O).
[[nodiscard]] bool is_output_mode(Code c) noexcept;
/// True for the modes that carry the quaternion (A K L): they calibrate.
[[nodiscard]] bool calibrates(Code c) noexcept;
/// The sample's bytes in an output mode; 0 for the other codes.
[[nodiscard]] std::size_t payload_size(Code c) noexcept;
[[nodiscard]] const char* to_string(Code c) noexcept;

/// One sample, as the IMU sent it.
struct Measurement {
  Code mode = Code::quaternion;
  bool has_quaternion = false, has_acceleration = false, has_gyro = false;
  bool has_magnetic_field = false, has_dcm = false;
  std::array<float, 4> quaternion_xyzw{};  ///< wire order x, y, z, w
  std::array<float, 3> acceleration{};     ///< m/s^2
  std::array<float, 3> rate_of_turn{};     ///< rad/s
  std::array<float, 3> magnetic_field{};   ///< the IMU's units
  std::array<float, 9> dcm{};              ///< row by row
};

enum class DecodeError : std::uint8_t {
  ok,
  not_data_frame,  ///< an error frame
  fd_frame,        ///< CAN FD: the Tech-IMU is CAN 2.0
  extended_id,     ///< the Tech-IMU uses 11-bit identifiers
  remote_frame,
  bad_id,      ///< not a command id (0..kMaxNid, 0x3F)
  bad_length,  ///< a command is 1 byte (a poll 0); a sample has payload_size bytes
  unknown_code,
  not_output_mode,  ///< a sample for a code that has none
};

[[nodiscard]] const char* to_string(DecodeError e) noexcept;

/// A frame the host sends.
struct Command {
  bool poll = false;       ///< the broadcast poll (no code)
  bool broadcast = false;  ///< to every IMU (id 0x3F)
  std::uint8_t nid = 0;    ///< the addressed IMU, kBroadcastId when broadcast
  Code code = Code::check;
};

/// The frame for `code` to `nid` (0..kMaxNid, or kBroadcastId).
[[nodiscard]] hal::CanFrame encode_command(std::uint8_t nid, Code code) noexcept;
/// The poll: id 0x3F, DLC 0.
[[nodiscard]] hal::CanFrame encode_poll() noexcept;
/// What the device side makes of a frame: a command, a poll, or an error.
[[nodiscard]] DecodeError decode_command(const hal::CanFrame& f, Command& out) noexcept;

/// A sample's bytes in mode `mode` (exactly payload_size(mode) of them).
[[nodiscard]] DecodeError decode_payload(Code mode, std::span<const std::uint8_t> bytes, Measurement& out) noexcept;
/// The inverse: writes payload_size(m.mode) bytes; 0 if `out` is short or
/// the mode has no sample.
[[nodiscard]] std::size_t encode_payload(const Measurement& m, std::span<std::uint8_t> out) noexcept;
/// The reply frames of `nid` carrying `payload` (at most kMaxPayload):
/// 8-byte frames on NID + 16, the last one shorter. Returns their number.
[[nodiscard]] std::size_t split_reply(std::uint8_t nid, std::span<const std::uint8_t> payload,
                                      std::span<hal::CanFrame> out) noexcept;

/// The reply id of `nid`, or 0 when `nid` is out of range.
[[nodiscard]] constexpr std::uint32_t reply_id(std::uint8_t nid) noexcept {
  return nid <= kMaxNid ? nid + kReplyOffset : 0;
}

/// One IMU's reply, reassembled from its frames in order.
class Reassembler {
 public:
  enum class Status : std::uint8_t {
    partial,   ///< more bytes to come
    complete,  ///< bytes() holds the whole sample
    overflow,  ///< more bytes than the sample has (or data after it was complete): dropped
    idle,      ///< not expecting a reply (no mode, or reset() not called)
  };
  /// Expect a sample of `size` bytes (0: none).
  void start(std::size_t size) noexcept {
    expected_ = size < kMaxPayload ? size : kMaxPayload;
    have_ = 0;
    done_ = false;
  }
  /// Appends the data bytes of one reply frame.
  [[nodiscard]] Status feed(const hal::CanFrame& f) noexcept;
  [[nodiscard]] std::span<const std::uint8_t> bytes() const noexcept { return {buf_.data(), have_}; }
  [[nodiscard]] std::size_t received() const noexcept { return have_; }
  [[nodiscard]] std::size_t expected() const noexcept { return expected_; }
  [[nodiscard]] bool complete() const noexcept { return done_; }

 private:
  std::array<std::uint8_t, kMaxPayload> buf_{};
  std::size_t expected_ = 0;
  std::size_t have_ = 0;
  bool done_ = false;
};

}  // namespace sidestep::drivers::technaid_can
