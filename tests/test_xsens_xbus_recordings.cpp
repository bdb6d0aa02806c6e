// Xsens Xbus against a real MTi-300 (tests/data/xsens, MT Manager
// recordings): the 17 device frames deframed in random chunks and decoded
// field for field to the independently decoded expected.json, in every
// number format they carry (float32, fixed 12.20 and 16.32, float64); the 9
// host commands byte for byte equal to what our encoder writes for the
// same requests; the concatenated stream; MTData2 re-encoded byte for
// byte; resynchronisation after garbage, a cut frame and bad checksums,
// with every byte accounted for.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "sidestep/drivers/xsens_xbus/xbus.hpp"

using namespace sidestep::drivers::xsens_xbus;
using nlohmann::json;

namespace {

const std::string kDir = std::string(SIDESTEP_TEST_DATA_DIR) + "/xsens/";

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const json& expected() {
  static const json j = [] {
    std::ifstream in(kDir + "expected.json");
    return json::parse(in);
  }();
  return j;
}

std::uint32_t hex(const std::string& s) { return static_cast<std::uint32_t>(std::stoul(s, nullptr, 16)); }

/// Pushes `bytes` in random chunks and collects the frames.
std::vector<Frame> deframe(const std::vector<std::uint8_t>& bytes, std::mt19937& rng, Deframer& d) {
  std::vector<Frame> frames;
  std::size_t i = 0;
  Frame f;
  while (i < bytes.size()) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 40, bytes.size() - i);
    EXPECT_EQ(d.push({bytes.data() + i, n}), n);
    i += n;
    while (d.next(f)) frames.push_back(f);
  }
  return frames;
}

Frame one_frame(const std::string& file) {
  std::mt19937 rng(7);
  Deframer d;
  const std::vector<Frame> frames = deframe(read_bytes(kDir + file), rng, d);
  EXPECT_EQ(frames.size(), 1U) << file;
  EXPECT_EQ(d.buffered(), 0U);
  EXPECT_EQ(d.stats().garbage_bytes, 0U);
  return frames.empty() ? Frame{} : frames[0];
}

/// expected.json prints every number rounded to 9 decimals: the decoded
/// value (exact in double for every format) is within half a unit of that.
constexpr double kPrinted = 0.5e-9 + 1e-15;

template <std::size_t N>
void check_field(const Field<N>& f, const json& item) {
  ASSERT_TRUE(f.present) << item["name"];
  const std::map<std::string, NumberFormat> formats{{"float32", NumberFormat::float32},
                                                    {"fp12.20", NumberFormat::fp1220},
                                                    {"fp16.32", NumberFormat::fp1632},
                                                    {"float64", NumberFormat::float64}};
  const std::string format = item["format"];
  EXPECT_EQ(f.format, formats.at(format)) << item["name"];
  if (item.contains("coord")) {
    EXPECT_EQ(item["coord"], "ENU");
    EXPECT_EQ(f.frame, CoordinateFrame::enu);
  }
  ASSERT_EQ(item["value"].size(), N) << item["name"];
  for (std::size_t i = 0; i < N; ++i) {
    const double want = item["value"][i];
    EXPECT_NEAR(f.value[i], want, kPrinted) << item["name"] << "[" << i << "] " << format;
  }
}

void check_items(const MtData2& m, const json& items) {
  for (const json& item : items) {
    const std::string name = item["name"];
    SCOPED_TRACE(name);
    if (name == "PacketCounter") {
      EXPECT_TRUE(m.has_packet_counter);
      EXPECT_EQ(m.packet_counter, item["value"].get<unsigned>());
    } else if (name == "SampleTimeFine") {
      EXPECT_TRUE(m.has_sample_time_fine);
      EXPECT_EQ(m.sample_time_fine, item["value"].get<std::uint32_t>());
    } else if (name == "StatusWord") {
      EXPECT_TRUE(m.has_status_word);
      EXPECT_EQ(m.status_word, item["value"].get<std::uint32_t>());
    } else if (name == "BaroPressure") {
      EXPECT_TRUE(m.has_baro_pressure);
      EXPECT_EQ(m.baro_pressure, item["value"].get<std::uint32_t>());
    } else if (name == "Quaternion") {
      check_field(m.quaternion, item);
    } else if (name == "RotationMatrix") {
      check_field(m.rotation_matrix, item);
    } else if (name == "EulerAngles") {
      check_field(m.euler_angles, item);
    } else if (name == "Acceleration") {
      check_field(m.acceleration, item);
    } else if (name == "DeltaV") {
      check_field(m.delta_v, item);
    } else if (name == "FreeAcceleration") {
      check_field(m.free_acceleration, item);
    } else if (name == "RateOfTurn") {
      check_field(m.rate_of_turn, item);
    } else if (name == "DeltaQ") {
      check_field(m.delta_q, item);
    } else if (name == "MagneticField") {
      check_field(m.magnetic_field, item);
    } else if (name == "Temperature") {
      check_field(m.temperature, item);
    } else {
      ADD_FAILURE() << "an item the test does not know: " << name;
    }
  }
  EXPECT_EQ(m.unknown_items, 0);
}

}  // namespace

TEST(XsensRecordings, DeviceFramesDecodeFieldForField) {
  int frames = 0;
  int mtdata2 = 0;
  for (const auto& [file, e] : expected().items()) {
    if (file.rfind("derived/device-stream", 0) == 0 || file.find("/host-") != std::string::npos) continue;
    SCOPED_TRACE(file);
    const Frame f = one_frame(file);
    const std::vector<std::uint8_t> raw = read_bytes(kDir + file);
    EXPECT_EQ(raw.size(), e["bytes"].get<std::size_t>());
    EXPECT_EQ(f.bid, hex(e["bid"]));
    EXPECT_EQ(f.mid, hex(e["mid"]));
    EXPECT_EQ(f.size, e["len"].get<unsigned>());
    EXPECT_EQ(raw.back(), hex(e["checksum"]));
    ++frames;
    if (e.contains("items")) {
      MtData2 m;
      ASSERT_EQ(parse_mtdata2(f, m), ParseError::ok);
      check_items(m, e["items"]);
      ++mtdata2;
    }
    if (e.contains("output_config")) {
      OutputConfiguration c;
      ASSERT_EQ(parse_output_configuration(f, c), ParseError::ok);
      ASSERT_EQ(c.count, e["output_config"].size());
      for (std::size_t k = 0; k < c.count; ++k) {
        EXPECT_EQ(c.entries[k].xdi, hex(e["output_config"][k]["xdi"]));
        EXPECT_EQ(c.entries[k].frequency, e["output_config"][k]["freq"].get<unsigned>());
      }
    }
    if (e.contains("device_id")) {
      std::uint32_t id = 0;
      ASSERT_EQ(parse_device_id(f, id), ParseError::ok);
      EXPECT_EQ(id, hex(e["device_id"]));
    }
    if (e.contains("configuration")) {
      Configuration c;
      ASSERT_EQ(parse_configuration(f, c), ParseError::ok);
      const json& x = e["configuration"];
      EXPECT_EQ(c.device_id, hex(x["device_id"]));
      EXPECT_EQ(c.sample_period, x["sample_period"].get<unsigned>());
      EXPECT_EQ(c.output_skip_factor, x["output_skip_factor"].get<unsigned>());
      EXPECT_EQ(c.num_devices, x["num_devices"].get<unsigned>());
      EXPECT_EQ(c.device_id_2, hex(x["device_id_2"]));
      EXPECT_EQ(c.output_settings, x["output_settings"].get<unsigned>());
    }
    if (e.contains("firmware")) {
      FirmwareRev r;
      ASSERT_EQ(parse_firmware_rev(f, r), ParseError::ok);
      const json& x = e["firmware"];
      EXPECT_EQ(r.major, x["major"].get<unsigned>());
      EXPECT_EQ(r.minor, x["minor"].get<unsigned>());
      EXPECT_EQ(r.revision, x["revision"].get<unsigned>());
      EXPECT_EQ(r.build, x["build"].get<unsigned>());
      EXPECT_EQ(r.svn_revision, x["svnrev"].get<unsigned>());
    }
    if (e.contains("filter_profiles")) {
      FilterProfiles p;
      ASSERT_EQ(parse_filter_profiles(f, p), ParseError::ok);
      ASSERT_EQ(p.count, e["filter_profiles"].size());
      for (std::size_t k = 0; k < p.count; ++k) {
        EXPECT_EQ(p.profiles[k].type, e["filter_profiles"][k]["type"].get<unsigned>());
        EXPECT_EQ(p.profiles[k].version, e["filter_profiles"][k]["version"].get<unsigned>());
        EXPECT_STREQ(p.profiles[k].label.data(), e["filter_profiles"][k]["label"].get<std::string>().c_str());
      }
    }
  }
  EXPECT_EQ(frames, 20);  // 17 real, 3 derived from the doc's payloads
  EXPECT_EQ(mtdata2, 12);
}

TEST(XsensRecordings, HostCommandsAreWhatOurEncoderWrites) {
  std::array<std::uint8_t, kMaxFrame> out{};
  auto ours = [&](std::size_t n) { return std::vector<std::uint8_t>(out.begin(), out.begin() + n); };
  // SetOutputConfiguration: the list MT Manager sent, from expected.json.
  std::vector<OutputConfigEntry> config;
  for (const json& x : expected()["mti300/host-03-SetOutputConfiguration.bin"]["output_config"]) {
    config.push_back({static_cast<std::uint16_t>(hex(x["xdi"])), x["freq"].get<std::uint16_t>()});
  }
  ASSERT_EQ(config.size(), 12U);
  const std::map<std::string, std::vector<std::uint8_t>> cases{
      {"host-01-GoToConfig.bin", ours(encode_goto_config(out))},
      {"host-02-SetStringOutputType.bin", ours(encode_set_string_output_type(0, out))},
      {"host-03-SetOutputConfiguration.bin", ours(encode_set_output_configuration(config, out))},
      {"host-04-InitMT.bin", ours(encode_init_mt(out))},
      {"host-05-ReqConfiguration.bin", ours(encode_req_configuration(out))},
      {"host-06-ReqFWRev.bin", ours(encode_req_fw_rev(out))},
      {"host-07-ReqAvailableFilterProfiles.bin", ours(encode_req_available_filter_profiles(out))},
      {"host-08-ReqEMTS.bin", ours(encode_req_emts(0x00, 0xFF, out))},
      {"host-09-GoToMeasurement.bin", ours(encode_goto_measurement(out))},
  };
  for (const auto& [file, bytes] : cases) {
    EXPECT_EQ(bytes, read_bytes(kDir + "mti300/" + file)) << file;
    EXPECT_EQ(bytes.size(), expected()["mti300/" + file]["bytes"].get<std::size_t>());
  }
  EXPECT_EQ(ours(encode_req_did(out)), (std::vector<std::uint8_t>{0xFA, 0xFF, 0x00, 0x00, 0x01}));
}

TEST(XsensRecordings, DeviceStreamInRandomChunks) {
  const std::vector<std::uint8_t> stream = read_bytes(kDir + "derived/device-stream.bin");
  ASSERT_EQ(stream.size(), 1005U);
  const char* order[] = {"01", "02", "03", "04", "05", "06", "07", "17", "08",
                         "09", "10", "11", "12", "13", "14", "15", "16"};
  for (unsigned seed = 0; seed < 50; ++seed) {
    std::mt19937 rng(seed);
    Deframer d;
    const std::vector<Frame> frames = deframe(stream, rng, d);
    ASSERT_EQ(frames.size(), 17U);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      std::string file;
      for (const auto& [name, e] : expected().items()) {
        if (name.rfind(std::string("mti300/dev-") + order[k], 0) == 0) file = name;
      }
      ASSERT_FALSE(file.empty());
      EXPECT_EQ(frames[k].mid, hex(expected()[file]["mid"])) << file;
    }
    EXPECT_EQ(d.stats().frames, 17U);
    EXPECT_EQ(d.stats().garbage_bytes + d.stats().checksum_errors, 0U);
  }
}

TEST(XsensRecordings, Mtdata2ReencodesByteForByte) {
  int exact = 0;
  for (const auto& [file, e] : expected().items()) {
    if (!e.contains("items")) continue;
    SCOPED_TRACE(file);
    const Frame f = one_frame(file);
    MtData2 m;
    ASSERT_EQ(parse_mtdata2(f, m), ParseError::ok);
    std::array<std::uint8_t, kMaxFrame> out{};
    const std::size_t n = encode_mtdata2(m, out);
    ASSERT_GT(n, 0U);
    const std::vector<std::uint8_t> raw = read_bytes(kDir + file);
    if (file.find("dev-12") != std::string::npos) {
      // Its pressure item is 0x3013 (format bits set on a u32); we write 0x3010.
      EXPECT_NE(std::vector<std::uint8_t>(out.begin(), out.begin() + n), raw);
    } else {
      EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + n), raw);
      ++exact;
    }
    // Always: the re-encoded frame decodes to the same numbers, bit for bit.
    Deframer d;
    ASSERT_EQ(d.push({out.data(), n}), n);
    Frame g;
    ASSERT_TRUE(d.next(g));
    MtData2 back;
    ASSERT_EQ(parse_mtdata2(g, back), ParseError::ok);
    EXPECT_EQ(back.quaternion.value, m.quaternion.value);
    EXPECT_EQ(back.rotation_matrix.value, m.rotation_matrix.value);
    EXPECT_EQ(back.euler_angles.value, m.euler_angles.value);
    EXPECT_EQ(back.delta_q.value, m.delta_q.value);
    EXPECT_EQ(back.magnetic_field.value, m.magnetic_field.value);
    EXPECT_EQ(back.temperature.value, m.temperature.value);
    EXPECT_EQ(back.baro_pressure, m.baro_pressure);
  }
  EXPECT_EQ(exact, 11);
}

TEST(XbusDeframer, ResynchronisesAndAccountsForEveryByte) {
  const std::vector<std::uint8_t> quat = read_bytes(kDir + "mti300/dev-08-mdata2_quat_minimal.bin");
  const std::vector<std::uint8_t> ack = read_bytes(kDir + "mti300/dev-01-GoToConfigAck.bin");
  std::vector<std::uint8_t> s;
  // Connected while streaming: the tail of a frame first.
  s.insert(s.end(), quat.begin() + 17, quat.end());
  s.insert(s.end(), {0x00, 0x13, 0x37});  // line noise
  s.insert(s.end(), quat.begin(), quat.end());
  std::vector<std::uint8_t> bad = quat;
  bad[20] ^= 0x01;  // a flipped bit: the checksum fails
  s.insert(s.end(), bad.begin(), bad.end());
  s.insert(s.end(), ack.begin(), ack.end());
  // A frame inside the tail of a broken one, found by rescanning.
  s.insert(s.end(), {0xFA, 0xFF, 0x36, 0x40});
  s.insert(s.end(), ack.begin(), ack.end());
  s.insert(s.end(), {0xFA, 0xFF, 0x36, 0xFF, 0x09, 0x00});  // extended length 2304 > 2048
  s.insert(s.end(), quat.begin(), quat.end());
  std::mt19937 rng(3);
  Deframer d;
  std::vector<Frame> frames = deframe(s, rng, d);
  // The 0x40-byte candidate waits for its bytes: the stream ends first.
  std::vector<std::uint8_t> pad(80, 0x00);
  d.push(pad);
  Frame f;
  while (d.next(f)) frames.push_back(f);
  std::vector<std::uint8_t> mids;
  mids.reserve(frames.size());
  for (const Frame& x : frames) mids.push_back(x.mid);
  EXPECT_EQ(mids, (std::vector<std::uint8_t>{0x36, 0x31, 0x31, 0x36}));
  EXPECT_GE(d.stats().checksum_errors, 2U);
  EXPECT_EQ(d.stats().length_errors, 1U);
  std::size_t framed = 0;
  for (const Frame& x : frames) framed += 5 + x.size;
  EXPECT_EQ(d.stats().frame_bytes, framed);
  EXPECT_EQ(framed + d.stats().garbage_bytes + d.buffered(), s.size() + pad.size());
}

TEST(XbusFrame, ExtendedLengthAndLimits) {
  std::vector<std::uint8_t> payload(300);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  std::array<std::uint8_t, kMaxFrame> out{};
  const std::size_t n = encode_frame(0x36, payload, out);
  ASSERT_EQ(n, 4U + 2U + 300U + 1U);
  EXPECT_EQ(out[3], 0xFF);
  EXPECT_EQ(out[4], 0x01);
  EXPECT_EQ(out[5], 0x2C);
  Deframer d;
  ASSERT_EQ(d.push({out.data(), n}), n);
  Frame f;
  ASSERT_TRUE(d.next(f));
  EXPECT_EQ(f.size, 300);
  EXPECT_TRUE(std::equal(payload.begin(), payload.end(), f.payload.begin()));
  std::vector<std::uint8_t> too_big(kMaxPayload + 1);
  EXPECT_EQ(encode_frame(0x36, too_big, out), 0U);
  std::array<std::uint8_t, 4> small{};
  EXPECT_EQ(encode_goto_config(small), 0U);
  // Parsers refuse what does not fit.
  Frame bad;
  bad.mid = mid::mtdata2;
  bad.size = 5;
  const std::uint8_t item[] = {0x20, 0x10, 0x10, 0x3F, 0x80};  // 16 bytes announced, 2 there
  std::copy(std::begin(item), std::end(item), bad.payload.begin());
  MtData2 m;
  EXPECT_EQ(parse_mtdata2(bad, m), ParseError::item_overrun);
  const std::uint8_t wrong[] = {0x20, 0x10, 0x02, 0x3F, 0x80};  // a quaternion of 2 bytes
  std::copy(std::begin(wrong), std::end(wrong), bad.payload.begin());
  EXPECT_EQ(parse_mtdata2(bad, m), ParseError::bad_item_size);
  bad.mid = mid::goto_config_ack;
  EXPECT_EQ(parse_mtdata2(bad, m), ParseError::wrong_mid);
  std::uint32_t id = 0;
  bad.mid = mid::device_id;
  EXPECT_EQ(parse_device_id(bad, id), ParseError::bad_size);
}
