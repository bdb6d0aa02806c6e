// The FRI codec against the four derived datagrams of shared/data/fri
// (made with KUKA's nanopb tables, decoded independently into
// expected.json): every value decodes to the independent decode, our
// command encoding is byte for byte the SDK's, 2.7's length and CRC are
// checked; then every refusal the decoder promises, and random corruption.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <random>

#include "sidestep/drivers/kuka_fri/codec.hpp"
#include "support/test_data.hpp"

using namespace sidestep::drivers::kuka_fri;
using sidestep::test::Bytes;
using sidestep::test::read_file;

namespace {
const std::string kDir = SIDESTEP_TEST_DATA_DIR "/fri-derived/";

nlohmann::json expected() {
  std::ifstream f(kDir + "expected.json");
  return nlohmann::json::parse(f);
}

void expect_joints(const Joints& j, const nlohmann::json& want, const char* what) {
  ASSERT_TRUE(j.present) << what;
  ASSERT_EQ(want.size(), 7u) << what;
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(j.v[i], want[i].get<double>()) << what << "[" << i << "]";
}

std::uint32_t hex_id(const nlohmann::json& v) {
  return static_cast<std::uint32_t>(std::stoul(v.get<std::string>(), nullptr, 16));
}

void check_monitoring(const std::string& file, Framing framing, bool has_commanded_q) {
  const auto want = expected()[file]["decoded"];
  const Bytes b = read_file(kDir + file);
  ASSERT_EQ(b.size(), expected()[file]["bytes"].get<std::size_t>());
  Monitoring m;
  ASSERT_EQ(decode_monitoring(b, framing, m), CodecError::ok);
  EXPECT_EQ(hex_id(want["header"]["messageIdentifier"]), kMonitoringMessageId);
  EXPECT_EQ(m.sequence, want["header"]["sequenceCounter"].get<std::uint32_t>());
  EXPECT_EQ(m.reflected_sequence, want["header"]["reflectedSequenceCounter"].get<std::uint32_t>());
  const auto& ri = want["robotInfo"];
  ASSERT_TRUE(m.has_robot_info);
  EXPECT_EQ(m.number_of_joints, ri["numberOfJoints"].get<int>());
  EXPECT_EQ(m.safety_state, ri["safetyState"].get<int>());
  EXPECT_EQ(m.operation_mode, ri["operationMode"].get<int>());
  EXPECT_EQ(m.control_mode, ri["controlMode"].get<int>());
  ASSERT_EQ(m.drive_count, ri["driveState"].size());
  for (std::size_t i = 0; i < m.drive_count; ++i) EXPECT_EQ(m.drive_state[i], ri["driveState"][i].get<int>());
  const auto& md = want["monitorData"];
  expect_joints(m.measured_q_rad, md["measuredJointPosition"], "measuredJointPosition");
  expect_joints(m.measured_torque_nm, md["measuredTorque"], "measuredTorque");
  expect_joints(m.commanded_torque_nm, md["commandedTorque"], "commandedTorque");
  expect_joints(m.external_torque_nm, md["externalTorque"], "externalTorque");
  EXPECT_EQ(m.commanded_q_rad.present, has_commanded_q);
  if (has_commanded_q) expect_joints(m.commanded_q_rad, md["commandedJointPosition"], "commandedJointPosition");
  ASSERT_TRUE(m.has_timestamp);
  EXPECT_EQ(m.timestamp_sec, md["timestamp"]["sec"].get<std::uint32_t>());
  EXPECT_EQ(m.timestamp_nanosec, md["timestamp"]["nanosec"].get<std::uint32_t>());
  const auto& ci = want["connectionInfo"];
  ASSERT_TRUE(m.has_connection);
  EXPECT_EQ(static_cast<int>(m.session_state), ci["sessionState"].get<int>());
  EXPECT_EQ(static_cast<int>(m.quality), ci["quality"].get<int>());
  EXPECT_EQ(m.send_period_ms, ci["sendPeriod"].get<std::uint32_t>());
  EXPECT_EQ(m.receive_multiplier, ci["receiveMultiplier"].get<std::uint32_t>());
  const auto& ipo = want["ipoData"];
  expect_joints(m.ipo_q_rad, ipo["jointPosition"], "ipo jointPosition");
  EXPECT_EQ(m.client_command_mode, ipo["clientCommandMode"].get<int>());
  EXPECT_EQ(m.overlay_type, ipo["overlayType"].get<int>());
  ASSERT_TRUE(m.has_tracking_performance);
  EXPECT_EQ(m.tracking_performance, ipo["trackingPerformance"].get<double>());
}

void check_command(const std::string& file, Framing framing) {
  const auto want = expected()[file]["decoded"];
  const Bytes b = read_file(kDir + file);
  Command c;
  ASSERT_EQ(decode_command(b, framing, c), CodecError::ok);
  EXPECT_EQ(c.sequence, want["header"]["sequenceCounter"].get<std::uint32_t>());
  EXPECT_EQ(c.reflected_sequence, want["header"]["reflectedSequenceCounter"].get<std::uint32_t>());
  expect_joints(c.q_rad, want["commandData"]["jointPosition"], "jointPosition");
  // Our encoder writes what KUKA's nanopb tables wrote, byte for byte.
  Command mine;
  mine.sequence = want["header"]["sequenceCounter"].get<std::uint32_t>();
  mine.reflected_sequence = want["header"]["reflectedSequenceCounter"].get<std::uint32_t>();
  mine.q_rad.present = true;
  for (std::size_t i = 0; i < 7; ++i) mine.q_rad.v[i] = want["commandData"]["jointPosition"][i].get<double>();
  std::array<std::uint8_t, kMaxDatagram> out{};
  std::size_t n = 0;
  ASSERT_EQ(encode_command(mine, framing, out, n), CodecError::ok);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n)), b);
}
}  // namespace

TEST(FriCodec, DerivedMonitoring115) {
  check_monitoring("fri115-monitoring-commanding-active.bin", Framing::bare, true);
}
TEST(FriCodec, DerivedMonitoring27) {
  check_monitoring("fri27-monitoring-commanding-active.bin", Framing::crc32, false);
}
TEST(FriCodec, DerivedCommand115) { check_command("fri115-command-joint-position.bin", Framing::bare); }
TEST(FriCodec, DerivedCommand27) { check_command("fri27-command-joint-position.bin", Framing::crc32); }

TEST(FriCodec, FramingIsCheckedAndNotGuessed) {
  const Bytes b27 = read_file(kDir + "fri27-monitoring-commanding-active.bin");
  const Bytes b115 = read_file(kDir + "fri115-monitoring-commanding-active.bin");
  Monitoring m;
  Bytes bad = b27;
  bad[100] ^= 0x01;  // one bit in the body
  EXPECT_EQ(decode_monitoring(bad, Framing::crc32, m), CodecError::bad_crc);
  bad = b27;
  bad.back() ^= 0x80;  // one bit in the CRC
  EXPECT_EQ(decode_monitoring(bad, Framing::crc32, m), CodecError::bad_crc);
  bad = b27;
  bad.pop_back();
  EXPECT_EQ(decode_monitoring(bad, Framing::crc32, m), CodecError::length_mismatch);
  EXPECT_EQ(decode_monitoring(Bytes(b27.begin(), b27.begin() + 7), Framing::crc32, m), CodecError::too_short);
  // The wrong version's framing is an error, not a different reading.
  EXPECT_NE(decode_monitoring(b115, Framing::crc32, m), CodecError::ok);
  EXPECT_NE(decode_monitoring(b27, Framing::bare, m), CodecError::ok);
}

TEST(FriCodec, RefusesWhatAClientMustNotUse) {
  Monitoring m;
  const Bytes cmd = read_file(kDir + "fri115-command-joint-position.bin");
  EXPECT_NE(decode_monitoring(cmd, Framing::bare, m), CodecError::ok);  // another schema: does not parse
  const Bytes mon = read_file(kDir + "fri115-monitoring-commanding-active.bin");
  Command c;
  EXPECT_NE(decode_command(mon, Framing::bare, c), CodecError::ok);
  // A header that parses but names another message (id c2 a2 91 01 -> c2 a2 91 02).
  Bytes other_id = mon;
  ASSERT_EQ(other_id[6], 0x01);
  other_id[6] = 0x02;
  EXPECT_EQ(decode_monitoring(other_id, Framing::bare, m), CodecError::wrong_message_id);

  // Built messages: each fault alone.
  Monitoring good;
  good.has_connection = true;
  good.session_state = SessionState::commanding_active;
  good.measured_q_rad = {true, {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7}};
  std::array<std::uint8_t, kMaxDatagram> buf{};
  std::size_t n = 0;
  ASSERT_EQ(encode_monitoring(good, Framing::bare, buf, n), CodecError::ok);
  ASSERT_EQ(decode_monitoring(std::span(buf.data(), n), Framing::bare, m), CodecError::ok);
  EXPECT_EQ(m.measured_q_rad.v[6], 0.7);

  // NaN in a joint value: refused by the encoder, and by the decoder (bytes patched).
  Monitoring nan = good;
  nan.measured_q_rad.v[3] = std::nan("");
  EXPECT_EQ(encode_monitoring(nan, Framing::bare, buf, n), CodecError::not_finite);
  ASSERT_EQ(encode_monitoring(good, Framing::bare, buf, n), CodecError::ok);
  Bytes patched(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  const double v = 0.4, q = std::nan("");
  auto at = std::search(patched.begin(), patched.end(), reinterpret_cast<const std::uint8_t*>(&v),
                        reinterpret_cast<const std::uint8_t*>(&v) + 8);
  ASSERT_NE(at, patched.end());
  std::copy(reinterpret_cast<const std::uint8_t*>(&q), reinterpret_cast<const std::uint8_t*>(&q) + 8, at);
  EXPECT_EQ(decode_monitoring(patched, Framing::bare, m), CodecError::not_finite);

  // An 8th joint value: refused (KUKA's client would wrap it onto joint 1).
  Command many;
  many.reflected_sequence = 1000;  // the header of the derived command: 11 bytes
  many.q_rad.present = true;
  ASSERT_EQ(encode_command(many, Framing::bare, buf, n), CodecError::ok);
  Bytes c8(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  // c8: 0a 09 <header 9> 12 41 0a 3f <7 x (09 + 8 bytes)>: add an 8th element, lengths +9.
  ASSERT_EQ(c8[11], 0x12);
  ASSERT_EQ(c8[12], 0x41);
  ASSERT_EQ(c8[14], 0x3f);
  c8[12] = 0x41 + 9;
  c8[14] = 0x3f + 9;
  const std::uint8_t extra[9] = {0x09, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f};
  c8.insert(c8.end(), std::begin(extra), std::end(extra));
  EXPECT_EQ(decode_command(c8, Framing::bare, c), CodecError::joint_count);

  // Fewer than 7 values: a joint-count error.
  Bytes c6(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  c6[12] = 0x41 - 9;
  c6[14] = 0x3f - 9;
  c6.resize(c6.size() - 9);
  EXPECT_EQ(decode_command(c6, Framing::bare, c), CodecError::joint_count);

  // A session state outside the enum.
  Monitoring odd = good;
  odd.session_state = static_cast<SessionState>(9);
  ASSERT_EQ(encode_monitoring(odd, Framing::bare, buf, n), CodecError::ok);
  EXPECT_EQ(decode_monitoring(std::span(buf.data(), n), Framing::bare, m), CodecError::bad_enum);

  // No header at all (required): malformed.
  const std::uint8_t only_connection[] = {0x22, 0x04, 0x08, 0x04, 0x10, 0x03};
  EXPECT_EQ(decode_monitoring(only_connection, Framing::bare, m), CodecError::malformed);
  // Empty datagram: the header is missing.
  EXPECT_EQ(decode_monitoring(std::span<const std::uint8_t>(), Framing::bare, m), CodecError::malformed);
  // Too small an output buffer.
  std::array<std::uint8_t, 20> tiny{};
  many.q_rad.present = true;
  EXPECT_EQ(encode_command(many, Framing::crc32, tiny, n), CodecError::buffer_too_small);
}

TEST(FriCodec, FieldOrderAndPackedArraysDoNotMatter) {
  // Field order reversed at top level, and measuredJointPosition packed
  // (JointValues 0a 3a { value 0a 38 + 56 bytes }): the decoder must not
  // depend on either.
  Bytes b;
  const std::uint8_t header[] = {0x0a, 0x0b, 0x08, 0xc2, 0xa2, 0x91, 0x01, 0x10, 0xe8, 0x07, 0x18, 0xe7, 0x07};
  const std::uint8_t conn[] = {0x22, 0x04, 0x08, 0x04, 0x10, 0x02};
  Bytes md = {0x1a, 0x3c, 0x0a, 0x3a, 0x0a, 0x38};
  for (int i = 0; i < 7; ++i) {
    const double v = 0.1 * (i + 1);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    md.insert(md.end(), p, p + 8);
  }
  b.insert(b.end(), std::begin(conn), std::end(conn));
  b.insert(b.end(), md.begin(), md.end());
  b.insert(b.end(), std::begin(header), std::end(header));
  Monitoring m;
  ASSERT_EQ(decode_monitoring(b, Framing::bare, m), CodecError::ok);
  EXPECT_EQ(m.sequence, 1000u);
  EXPECT_EQ(m.session_state, SessionState::commanding_active);
  EXPECT_EQ(m.quality, Quality::good);
  ASSERT_TRUE(m.measured_q_rad.present);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(m.measured_q_rad.v[i], 0.1 * static_cast<double>(i + 1));
}

TEST(FriCodec, RandomCorruptionNeverCrashesAndIsCounted) {
  // Every single-byte change and random truncation of both derived
  // monitoring datagrams either decodes to finite, in-range values or is
  // refused with an error value (the fuzz target goes further).
  std::mt19937 rng(7);
  int refused = 0, accepted = 0;
  for (const auto& [file, framing] : {std::pair{"fri115-monitoring-commanding-active.bin", Framing::bare},
                                      std::pair{"fri27-monitoring-commanding-active.bin", Framing::crc32}}) {
    const Bytes b = read_file(kDir + file);
    for (int k = 0; k < 4000; ++k) {
      Bytes c = b;
      c[rng() % c.size()] = static_cast<std::uint8_t>(rng());
      if (k % 4 == 0) c.resize(rng() % c.size());
      Monitoring m;
      if (decode_monitoring(c, framing, m) == CodecError::ok) {
        ++accepted;
        for (const double v : m.measured_q_rad.v) ASSERT_TRUE(std::isfinite(v));
        ASSERT_LE(static_cast<int>(m.session_state), 4);
      } else {
        ++refused;
      }
    }
  }
  EXPECT_GT(refused, 1000);
  EXPECT_GT(accepted, 0);  // a changed torque digit is still a message
}
