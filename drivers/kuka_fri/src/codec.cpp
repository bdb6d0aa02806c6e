#include "sidestep/drivers/kuka_fri/codec.hpp"

#include <pb_decode.h>
#include <pb_encode.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <type_traits>

#include "fri.pb.h"

namespace sidestep::drivers::kuka_fri {

namespace {

constexpr std::size_t kFrameOverhead = 8;  // 2.7: length + CRC

std::uint32_t get_le32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}

void put_le32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::uint32_t crc32_of(std::span<const std::uint8_t> body) noexcept {
  return static_cast<std::uint32_t>(::crc32(::crc32(0L, Z_NULL, 0), body.data(), static_cast<uInt>(body.size())));
}

/// The protobuf body of a datagram (2.7: checked and unwrapped).
CodecError unframe(std::span<const std::uint8_t> datagram, Framing framing,
                   std::span<const std::uint8_t>& body) noexcept {
  if (framing == Framing::bare) {
    body = datagram;
    return CodecError::ok;
  }
  if (datagram.size() < kFrameOverhead) return CodecError::too_short;
  const std::uint32_t n = get_le32(datagram.data());
  if (n != datagram.size() - kFrameOverhead) return CodecError::length_mismatch;
  body = datagram.subspan(4, n);
  if (get_le32(datagram.data() + 4 + n) != crc32_of(body)) return CodecError::bad_crc;
  return CodecError::ok;
}

/// Encodes `fields`/`msg` into `out`, framed.
CodecError frame_encode(const pb_msgdesc_t* fields, const void* msg, Framing framing, std::span<std::uint8_t> out,
                        std::size_t& size) noexcept {
  const std::size_t off = framing == Framing::crc32 ? 4 : 0;
  const std::size_t tail = framing == Framing::crc32 ? 4 : 0;
  if (out.size() < off + tail) return CodecError::buffer_too_small;
  pb_ostream_t s = pb_ostream_from_buffer(out.data() + off, out.size() - off - tail);
  if (!pb_encode(&s, fields, msg)) return CodecError::buffer_too_small;
  const std::size_t n = s.bytes_written;
  if (framing == Framing::crc32) {
    put_le32(out.data(), static_cast<std::uint32_t>(n));
    put_le32(out.data() + 4 + n, crc32_of(out.subspan(4, n)));
  }
  size = off + n + tail;
  return CodecError::ok;
}

/// Where a JointValues callback puts its values while decoding.
struct JointSink {
  Joints* out = nullptr;
  std::size_t count = 0;
  bool overflow = false;
};

/// One double per call (nanopb loops over a packed array itself).
bool decode_joint_value(pb_istream_t* s, const pb_field_iter_t* /*field*/, void** arg) {
  auto* sink = static_cast<JointSink*>(*arg);
  double v = 0;
  if (!pb_decode_fixed64(s, &v)) return false;
  if (sink->count >= kJoints) {
    sink->overflow = true;
    return false;
  }
  sink->out->v[sink->count++] = v;
  return true;
}

/// Seven doubles, one tag each, as KUKA's encoder writes them.
bool encode_joint_values(pb_ostream_t* s, const pb_field_iter_t* field, void* const* arg) {
  const auto* j = static_cast<const Joints*>(*arg);
  for (const double v : j->v) {
    if (!pb_encode_tag_for_field(s, field) || !pb_encode_fixed64(s, &v)) return false;
  }
  return true;
}

void bind_decode(sidestep_fri_JointValues& jv, JointSink& sink, Joints& out) noexcept {
  sink.out = &out;
  jv.value.funcs.decode = decode_joint_value;
  jv.value.arg = &sink;
}

/// After a successful decode: present (the submessage was there) with 7 finite values.
CodecError take_joints(bool has, const JointSink& sink, Joints& out) noexcept {
  out.present = has;
  if (!has) return CodecError::ok;
  if (sink.count != kJoints) return CodecError::joint_count;
  for (const double v : out.v) {
    if (!std::isfinite(v)) return CodecError::not_finite;
  }
  return CodecError::ok;
}

CodecError put_joints(const Joints& in, bool& has, sidestep_fri_JointValues& out) noexcept {
  has = in.present;
  if (!in.present) return CodecError::ok;
  for (const double v : in.v) {
    if (!std::isfinite(v)) return CodecError::not_finite;
  }
  out.value.funcs.encode = encode_joint_values;
  out.value.arg = const_cast<Joints*>(&in);  // nanopb's arg is void*; the encoder only reads it
  return CodecError::ok;
}

/// The first error of a list of checks.
CodecError first_error(std::initializer_list<CodecError> errors) noexcept {
  for (const CodecError e : errors) {
    if (e != CodecError::ok) return e;
  }
  return CodecError::ok;
}

/// The number in a nanopb enum field, read without loading it as the enum
/// type: the wire can hold any number, and C++ enums without a fixed
/// underlying type may not (UBSan rightly refuses the load).
template <typename E>
int enum_value(const E& e) noexcept {
  std::underlying_type_t<E> v;
  static_assert(sizeof v == sizeof e);
  std::memcpy(&v, &e, sizeof v);
  return static_cast<int>(v);
}

/// Writes a number into a nanopb enum field (the emulator and the tests
/// write values outside the enum on purpose).
template <typename E>
void set_enum(E& e, int value) noexcept {
  const auto v = static_cast<std::underlying_type_t<E>>(value);
  static_assert(sizeof v == sizeof e);
  std::memcpy(&e, &v, sizeof v);
}

template <typename E>
bool in_range(const E& e, int hi) noexcept {
  const int v = enum_value(e);
  return v >= 0 && v <= hi;
}

}  // namespace

const char* to_string(SessionState s) noexcept {
  switch (s) {
    case SessionState::idle:
      return "IDLE";
    case SessionState::monitoring_wait:
      return "MONITORING_WAIT";
    case SessionState::monitoring_ready:
      return "MONITORING_READY";
    case SessionState::commanding_wait:
      return "COMMANDING_WAIT";
    case SessionState::commanding_active:
      return "COMMANDING_ACTIVE";
  }
  return "?";
}

const char* to_string(Quality q) noexcept {
  switch (q) {
    case Quality::poor:
      return "POOR";
    case Quality::fair:
      return "FAIR";
    case Quality::good:
      return "GOOD";
    case Quality::excellent:
      return "EXCELLENT";
  }
  return "?";
}

const char* to_string(CodecError e) noexcept {
  switch (e) {
    case CodecError::ok:
      return "ok";
    case CodecError::too_short:
      return "shorter than the 2.7 length and CRC";
    case CodecError::length_mismatch:
      return "2.7 length prefix does not match the datagram";
    case CodecError::bad_crc:
      return "2.7 CRC-32 mismatch";
    case CodecError::malformed:
      return "not a valid FRI protobuf message";
    case CodecError::wrong_message_id:
      return "wrong message identifier";
    case CodecError::joint_count:
      return "a joint array without 7 values";
    case CodecError::not_finite:
      return "a value is NaN or infinite";
    case CodecError::bad_enum:
      return "an enum value out of range";
    case CodecError::buffer_too_small:
      return "output buffer too small";
  }
  return "?";
}

CodecError decode_monitoring(std::span<const std::uint8_t> datagram, Framing framing, Monitoring& out) noexcept {
  std::span<const std::uint8_t> body;
  if (const CodecError e = unframe(datagram, framing, body); e != CodecError::ok) return e;
  sidestep_fri_FRIMonitoringMessage m = sidestep_fri_FRIMonitoringMessage_init_zero;
  Monitoring r;
  std::array<JointSink, 6> sinks{};
  auto& md = m.monitorData;
  bind_decode(md.measuredJointPosition, sinks[0], r.measured_q_rad);
  bind_decode(md.measuredTorque, sinks[1], r.measured_torque_nm);
  bind_decode(md.commandedJointPosition, sinks[2], r.commanded_q_rad);
  bind_decode(md.commandedTorque, sinks[3], r.commanded_torque_nm);
  bind_decode(md.externalTorque, sinks[4], r.external_torque_nm);
  bind_decode(m.ipoData.jointPosition, sinks[5], r.ipo_q_rad);
  pb_istream_t s = pb_istream_from_buffer(body.data(), body.size());
  if (!pb_decode(&s, sidestep_fri_FRIMonitoringMessage_fields, &m)) {
    for (const JointSink& k : sinks) {
      if (k.overflow) return CodecError::joint_count;
    }
    return CodecError::malformed;
  }
  if (m.header.messageIdentifier != kMonitoringMessageId) return CodecError::wrong_message_id;

  r.sequence = m.header.sequenceCounter;
  r.reflected_sequence = m.header.reflectedSequenceCounter;
  if (m.has_connectionInfo) {
    const auto& c = m.connectionInfo;
    if (!in_range(c.sessionState, 4) || !in_range(c.quality, 3)) return CodecError::bad_enum;
    r.has_connection = true;
    r.session_state = static_cast<SessionState>(enum_value(c.sessionState));
    r.quality = static_cast<Quality>(enum_value(c.quality));
    r.send_period_ms = c.has_sendPeriod ? c.sendPeriod : 0;
    r.receive_multiplier = c.has_receiveMultiplier ? c.receiveMultiplier : 0;
  }
  if (m.has_robotInfo) {
    const auto& ri = m.robotInfo;
    if (!in_range(ri.safetyState, 3) || !in_range(ri.operationMode, 2) || !in_range(ri.controlMode, 3)) {
      return CodecError::bad_enum;
    }
    r.has_robot_info = true;
    r.number_of_joints = ri.has_numberOfJoints ? ri.numberOfJoints : 0;
    r.safety_state = static_cast<std::uint8_t>(enum_value(ri.safetyState));
    r.operation_mode = static_cast<std::uint8_t>(enum_value(ri.operationMode));
    r.control_mode = static_cast<std::uint8_t>(enum_value(ri.controlMode));
    r.drive_count = static_cast<std::uint8_t>(ri.driveState_count);
    for (pb_size_t i = 0; i < ri.driveState_count; ++i) {
      if (!in_range(ri.driveState[i], 2)) return CodecError::bad_enum;
      r.drive_state[i] = static_cast<std::uint8_t>(enum_value(ri.driveState[i]));
    }
  }
  if (m.has_monitorData) {
    const CodecError e = first_error({take_joints(md.has_measuredJointPosition, sinks[0], r.measured_q_rad),
                                      take_joints(md.has_measuredTorque, sinks[1], r.measured_torque_nm),
                                      take_joints(md.has_commandedJointPosition, sinks[2], r.commanded_q_rad),
                                      take_joints(md.has_commandedTorque, sinks[3], r.commanded_torque_nm),
                                      take_joints(md.has_externalTorque, sinks[4], r.external_torque_nm)});
    if (e != CodecError::ok) return e;
    r.has_timestamp = md.has_timestamp;
    r.timestamp_sec = md.timestamp.sec;
    r.timestamp_nanosec = md.timestamp.nanosec;
  }
  if (m.has_ipoData) {
    const auto& ipo = m.ipoData;
    if (const CodecError e = take_joints(ipo.has_jointPosition, sinks[5], r.ipo_q_rad); e != CodecError::ok) {
      return e;
    }
    if (!in_range(ipo.clientCommandMode, 4) || !in_range(ipo.overlayType, 2)) return CodecError::bad_enum;
    r.client_command_mode = static_cast<std::uint8_t>(enum_value(ipo.clientCommandMode));
    r.overlay_type = static_cast<std::uint8_t>(enum_value(ipo.overlayType));
    r.has_tracking_performance = ipo.has_trackingPerformance;
    r.tracking_performance = ipo.trackingPerformance;
    if (ipo.has_trackingPerformance && !std::isfinite(ipo.trackingPerformance)) return CodecError::not_finite;
  }
  out = r;
  return CodecError::ok;
}

CodecError encode_command(const Command& cmd, Framing framing, std::span<std::uint8_t> out,
                          std::size_t& size) noexcept {
  sidestep_fri_FRICommandMessage m = sidestep_fri_FRICommandMessage_init_zero;
  m.header.messageIdentifier = kCommandMessageId;
  m.header.sequenceCounter = cmd.sequence;
  m.header.reflectedSequenceCounter = cmd.reflected_sequence;
  if (cmd.q_rad.present) {
    m.has_commandData = true;
    if (const CodecError e = put_joints(cmd.q_rad, m.commandData.has_jointPosition, m.commandData.jointPosition);
        e != CodecError::ok) {
      return e;
    }
  }
  return frame_encode(sidestep_fri_FRICommandMessage_fields, &m, framing, out, size);
}

CodecError decode_command(std::span<const std::uint8_t> datagram, Framing framing, Command& out) noexcept {
  std::span<const std::uint8_t> body;
  if (const CodecError e = unframe(datagram, framing, body); e != CodecError::ok) return e;
  sidestep_fri_FRICommandMessage m = sidestep_fri_FRICommandMessage_init_zero;
  Command r;
  Joints torque;
  JointSink q_sink, torque_sink;
  bind_decode(m.commandData.jointPosition, q_sink, r.q_rad);
  bind_decode(m.commandData.jointTorque, torque_sink, torque);
  pb_istream_t s = pb_istream_from_buffer(body.data(), body.size());
  if (!pb_decode(&s, sidestep_fri_FRICommandMessage_fields, &m)) {
    return q_sink.overflow || torque_sink.overflow ? CodecError::joint_count : CodecError::malformed;
  }
  if (m.header.messageIdentifier != kCommandMessageId) return CodecError::wrong_message_id;
  r.sequence = m.header.sequenceCounter;
  r.reflected_sequence = m.header.reflectedSequenceCounter;
  if (m.has_commandData) {
    if (const CodecError e = take_joints(m.commandData.has_jointPosition, q_sink, r.q_rad); e != CodecError::ok) {
      return e;
    }
  }
  out = r;
  return CodecError::ok;
}

CodecError encode_monitoring(const Monitoring& msg, Framing framing, std::span<std::uint8_t> out,
                             std::size_t& size) noexcept {
  sidestep_fri_FRIMonitoringMessage m = sidestep_fri_FRIMonitoringMessage_init_zero;
  m.header.messageIdentifier = kMonitoringMessageId;
  m.header.sequenceCounter = msg.sequence;
  m.header.reflectedSequenceCounter = msg.reflected_sequence;
  if (msg.has_robot_info) {
    auto& ri = m.robotInfo;
    m.has_robotInfo = true;
    ri.has_numberOfJoints = true;
    ri.numberOfJoints = msg.number_of_joints;
    ri.has_safetyState = true;
    set_enum(ri.safetyState, msg.safety_state);
    ri.driveState_count = msg.drive_count > kJoints ? kJoints : msg.drive_count;
    for (pb_size_t i = 0; i < ri.driveState_count; ++i) set_enum(ri.driveState[i], msg.drive_state[i]);
    ri.has_operationMode = true;
    set_enum(ri.operationMode, msg.operation_mode);
    ri.has_controlMode = true;
    set_enum(ri.controlMode, msg.control_mode);
  }
  auto& md = m.monitorData;
  const CodecError e =
      first_error({put_joints(msg.measured_q_rad, md.has_measuredJointPosition, md.measuredJointPosition),
                   put_joints(msg.measured_torque_nm, md.has_measuredTorque, md.measuredTorque),
                   put_joints(msg.commanded_q_rad, md.has_commandedJointPosition, md.commandedJointPosition),
                   put_joints(msg.commanded_torque_nm, md.has_commandedTorque, md.commandedTorque),
                   put_joints(msg.external_torque_nm, md.has_externalTorque, md.externalTorque),
                   put_joints(msg.ipo_q_rad, m.ipoData.has_jointPosition, m.ipoData.jointPosition)});
  if (e != CodecError::ok) return e;
  md.has_timestamp = msg.has_timestamp;
  md.timestamp.sec = msg.timestamp_sec;
  md.timestamp.nanosec = msg.timestamp_nanosec;
  m.has_monitorData = md.has_measuredJointPosition || md.has_measuredTorque || md.has_commandedJointPosition ||
                      md.has_commandedTorque || md.has_externalTorque || md.has_timestamp;
  if (msg.has_connection) {
    m.has_connectionInfo = true;
    set_enum(m.connectionInfo.sessionState, static_cast<int>(msg.session_state));
    set_enum(m.connectionInfo.quality, static_cast<int>(msg.quality));
    m.connectionInfo.has_sendPeriod = msg.send_period_ms != 0;
    m.connectionInfo.sendPeriod = msg.send_period_ms;
    m.connectionInfo.has_receiveMultiplier = msg.receive_multiplier != 0;
    m.connectionInfo.receiveMultiplier = msg.receive_multiplier;
  }
  auto& ipo = m.ipoData;
  ipo.has_clientCommandMode = msg.client_command_mode != 0 || ipo.has_jointPosition;
  set_enum(ipo.clientCommandMode, msg.client_command_mode);
  ipo.has_overlayType = ipo.has_clientCommandMode;
  set_enum(ipo.overlayType, msg.overlay_type);
  ipo.has_trackingPerformance = msg.has_tracking_performance;
  ipo.trackingPerformance = msg.tracking_performance;
  m.has_ipoData = ipo.has_jointPosition || ipo.has_clientCommandMode || ipo.has_trackingPerformance;
  return frame_encode(sidestep_fri_FRIMonitoringMessage_fields, &m, framing, out, size);
}

}  // namespace sidestep::drivers::kuka_fri
