// FRI (KUKA Fast Robot Interface) datagrams: pure functions over bytes.
// The client side decodes monitoring messages (robot to client) and
// encodes command messages (client to robot); the robot side, for the
// emulator and the tests, does the reverse. The protobuf schema is
// proto/fri.proto (written from shared/data/fri/FACTS.md), compiled with
// Debian's nanopb: static sizes, no heap. Framing: FRI 1.x to 2.5 send the
// bare message; FRI 2.7 sends u32 LE length + message + u32 LE CRC-32
// (zlib's) of the message, and a datagram whose length or CRC is wrong is
// refused.
//
// A decoded message is checked beyond the wire format: the message id, 7
// finite values in every joint array, enum values inside their ranges. Units
// as on the wire: rad, Nm, ms; enums keep the protobuf numbers.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace sidestep::drivers::kuka_fri {

inline constexpr std::uint32_t kMonitoringMessageId = 0x245142;
inline constexpr std::uint32_t kCommandMessageId = 0x34001;
inline constexpr std::size_t kMaxDatagram = 1500;  ///< both directions (the SDK's buffers)
inline constexpr int kJoints = 7;                  ///< LBR iiwa
inline constexpr std::uint16_t kDefaultPort = 30200;

enum class Framing : std::uint8_t {
  bare,   ///< FRI 1.11 to 2.5: the protobuf message alone
  crc32,  ///< FRI 2.7: u32 LE length, message, u32 LE CRC-32 of the message
};

enum class SessionState : std::uint8_t {
  idle = 0,
  monitoring_wait = 1,
  monitoring_ready = 2,
  commanding_wait = 3,
  commanding_active = 4,
};

enum class Quality : std::uint8_t { poor = 0, fair = 1, good = 2, excellent = 3 };

[[nodiscard]] const char* to_string(SessionState s) noexcept;
[[nodiscard]] const char* to_string(Quality q) noexcept;

enum class CodecError : std::uint8_t {
  ok,
  too_short,         ///< 2.7: fewer bytes than length + CRC
  length_mismatch,   ///< 2.7: the length prefix does not match the datagram
  bad_crc,           ///< 2.7: the CRC-32 does not match the message
  malformed,         ///< not a valid protobuf message of this schema (incl. a missing required field)
  wrong_message_id,  ///< a well-formed message of another kind
  joint_count,       ///< a joint array without exactly 7 values
  not_finite,        ///< NaN or infinity in a value
  bad_enum,          ///< session state, quality or another enum outside its range
  buffer_too_small,  ///< encode: the output does not fit
};

[[nodiscard]] const char* to_string(CodecError e) noexcept;

/// A joint array that may be absent.
struct Joints {
  bool present = false;
  std::array<double, kJoints> v{};
};

/// What a monitoring message carries that a joint-position client uses.
/// Fields the client does not use (transformations, I/O requests) are
/// checked by the decoder and dropped.
struct Monitoring {
  std::uint32_t sequence = 0;
  std::uint32_t reflected_sequence = 0;

  bool has_connection = false;
  SessionState session_state = SessionState::idle;
  Quality quality = Quality::poor;
  std::uint32_t send_period_ms = 0;      ///< 0: not sent
  std::uint32_t receive_multiplier = 0;  ///< 0: not sent

  bool has_robot_info = false;
  std::int32_t number_of_joints = 0;
  std::uint8_t safety_state = 0;    ///< 0 NORMAL_OPERATION, 1..3 SAFETY_STOP_LEVEL_0..2
  std::uint8_t operation_mode = 0;  ///< 0 T1, 1 T2, 2 AUT
  std::uint8_t control_mode = 0;    ///< 0 position, 1 Cartesian imp., 2 joint imp., 3 none
  std::uint8_t drive_count = 0;
  std::array<std::uint8_t, kJoints> drive_state{};  ///< 0 OFF, 1 TRANSITIONING, 2 ACTIVE

  Joints measured_q_rad;
  Joints measured_torque_nm;
  Joints commanded_q_rad;  ///< 1.x only
  Joints commanded_torque_nm;
  Joints external_torque_nm;
  bool has_timestamp = false;
  std::uint32_t timestamp_sec = 0, timestamp_nanosec = 0;

  Joints ipo_q_rad;                      ///< the robot's interpolator position (what it is commanded now)
  std::uint8_t client_command_mode = 0;  ///< 0 none, 1 joint position, 2 wrench, 3 torque, 4 Cartesian pose
  std::uint8_t overlay_type = 0;         ///< 0 none, 1 joint, 2 Cartesian
  bool has_tracking_performance = false;
  double tracking_performance = 0;
};

/// A joint-position command message (the only kind this client sends).
/// Without `q_rad.present` it is the header-only answer of the
/// monitoring states.
struct Command {
  std::uint32_t sequence = 0;
  std::uint32_t reflected_sequence = 0;
  Joints q_rad;
};

/// Decodes one monitoring datagram. `out` is written only on `ok`.
[[nodiscard]] CodecError decode_monitoring(std::span<const std::uint8_t> datagram, Framing framing,
                                           Monitoring& out) noexcept;
/// Encodes a command into `out`; `size` is its length. Refuses non-finite values.
[[nodiscard]] CodecError encode_command(const Command& cmd, Framing framing, std::span<std::uint8_t> out,
                                        std::size_t& size) noexcept;

/// The robot side (emulator, tests): the reverse pair.
[[nodiscard]] CodecError decode_command(std::span<const std::uint8_t> datagram, Framing framing, Command& out) noexcept;
[[nodiscard]] CodecError encode_monitoring(const Monitoring& msg, Framing framing, std::span<std::uint8_t> out,
                                           std::size_t& size) noexcept;

}  // namespace sidestep::drivers::kuka_fri
