// The SICK TiM driver against recordings of real scanners
// (tests/data/sick/, decoded independently into the expected files).
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "sidestep/drivers/hex.hpp"
#include "sidestep/drivers/sick_tim/cola.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"
#include "support/test_data.hpp"

using namespace sidestep::drivers::sick_tim;
using sidestep::test::Bytes;
using sidestep::test::read_file;

namespace {

const std::string kData = sidestep::test::kSickData;

std::vector<nlohmann::json> read_jsonl(const std::string& path) {
  std::ifstream f(path);
  std::vector<nlohmann::json> out;
  std::string line;
  while (std::getline(f, line)) {
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

float float_from_hex(const std::string& h) {
  std::uint32_t bits = 0;
  EXPECT_TRUE(sidestep::drivers::parse_hex(h, bits)) << h;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

/// Field-for-field comparison of a parsed scan with an expected object.
void expect_scan_matches(const Scan& s, const nlohmann::json& e, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(s.version, e["version"].get<int>());
  EXPECT_EQ(s.device_number, e["device_number"].get<int>());
  EXPECT_EQ(s.serial, e["serial"].get<std::uint32_t>());
  EXPECT_EQ(s.status[0], e["status"][0].get<int>());
  EXPECT_EQ(s.status[1], e["status"][1].get<int>());
  EXPECT_EQ(s.telegram_counter, e["telegram_counter"].get<int>());
  EXPECT_EQ(s.scan_counter, e["scan_counter"].get<int>());
  EXPECT_EQ(s.time_since_startup_us, e["time_since_startup_us"].get<std::uint32_t>());
  EXPECT_EQ(s.time_of_transmission_us, e["time_of_transmission_us"].get<std::uint32_t>());
  EXPECT_EQ(s.scan_frequency_centihz, e["scan_frequency_centihz"].get<std::uint32_t>());
  EXPECT_EQ(s.measurement_frequency, e["measurement_frequency"].get<std::uint32_t>());
  EXPECT_EQ(s.encoder_count, e["encoders"].get<int>());
  const auto& chans = e["channels"];
  int n16 = 0, n8 = 0;
  for (const auto& c : chans) (c["bits"].get<int>() == 16 ? n16 : n8)++;
  ASSERT_EQ(s.channels16, n16);
  ASSERT_EQ(s.channels8, n8);
  int i16 = 0, i8 = 0;
  for (const auto& c : chans) {
    const bool wide = c["bits"].get<int>() == 16;
    const Channel& ch = wide ? s.ch16[i16++] : s.ch8[i8++];
    SCOPED_TRACE(c["name"].get<std::string>());
    EXPECT_EQ(std::string(ch.name.data()), c["name"].get<std::string>());
    EXPECT_EQ(ch.bits, c["bits"].get<int>());
    if (c.contains("scale")) {
      EXPECT_EQ(ch.scale, c["scale"].get<float>());
      EXPECT_EQ(ch.offset, c["offset"].get<float>());
    } else {
      EXPECT_EQ(ch.scale, float_from_hex(c["scale_hex"].get<std::string>()));
      EXPECT_EQ(ch.offset, float_from_hex(c["offset_hex"].get<std::string>()));
    }
    EXPECT_EQ(ch.start_angle_1e4deg, c["start_angle_1e4deg"].get<std::int32_t>());
    EXPECT_EQ(ch.step_1e4deg, c["step_1e4deg"].get<int>());
    ASSERT_EQ(ch.count, c["count"].get<int>());
    const auto first = c["first"].get<std::vector<int>>();
    const auto last = c["last"].get<std::vector<int>>();
    for (std::size_t k = 0; k < first.size(); ++k) EXPECT_EQ(ch.values[k], first[k]) << "first[" << k << "]";
    for (std::size_t k = 0; k < last.size(); ++k) {
      EXPECT_EQ(ch.values[ch.count - last.size() + k], last[k]) << "last[" << k << "]";
    }
    long long sum = 0;
    int zeros = 0;
    for (int k = 0; k < ch.count; ++k) {
      sum += ch.values[k];
      zeros += ch.values[k] == 0;
    }
    EXPECT_EQ(sum, c["sum"].get<long long>());
    EXPECT_EQ(zeros, c["zeros"].get<int>());
  }
}

/// Feeds `bytes` to a deframer in random chunks (1..max_chunk) and parses
/// every LMDscandata frame. Returns the scans and counts the other frames.
std::vector<std::unique_ptr<Scan>> deframe_all(const Bytes& bytes, Cola c, std::mt19937& rng, std::size_t max_chunk,
                                               int& other_frames, DeframerStats& stats) {
  auto d = std::make_unique<Deframer>(c);
  std::vector<std::unique_ptr<Scan>> scans;
  std::uniform_int_distribution<std::size_t> chunk(1, max_chunk);
  std::size_t off = 0;
  other_frames = 0;
  while (off < bytes.size()) {
    const std::size_t n = std::min(chunk(rng), bytes.size() - off);
    std::size_t taken = 0;
    while (taken < n) {
      taken += d->push(std::span<const std::uint8_t>(bytes.data() + off + taken, n - taken));
      std::span<const std::uint8_t> p;
      while (d->next(p)) {
        auto s = std::make_unique<Scan>();
        const ParseError e = parse_lmdscandata(c, p, *s);
        if (e == ParseError::ok) {
          scans.push_back(std::move(s));
        } else {
          EXPECT_EQ(e, ParseError::not_scandata) << "a scan frame failed to parse: " << to_string(e);
          ++other_frames;
        }
      }
    }
    off += n;
  }
  stats = d->stats();
  return scans;
}

}  // namespace

TEST(SickRecordings, Tim781sAll140ScansMatchInRandomChunks) {
  const Bytes bytes = read_file(kData + "tim781s-2021-01-25/scanner-to-host.bin");
  const auto expected = read_jsonl(kData + "tim781s-2021-01-25/expected-scans.jsonl");
  ASSERT_EQ(expected.size(), 140u);
  for (const std::size_t max_chunk :
       {std::size_t(1), std::size_t(7), std::size_t(64), std::size_t(1500), std::size_t(5000), std::size_t(40000)}) {
    for (const unsigned seed : {1u, 2u, 3u}) {
      SCOPED_TRACE("max chunk " + std::to_string(max_chunk) + ", seed " + std::to_string(seed));
      std::mt19937 rng(seed);
      int other = 0;
      DeframerStats st;
      const auto scans = deframe_all(bytes, Cola::b, rng, max_chunk, other, st);
      ASSERT_EQ(scans.size(), 140u);
      for (std::size_t i = 0; i < scans.size(); ++i) {
        expect_scan_matches(*scans[i], expected[i], "scan " + std::to_string(i));
        if (HasFailure()) return;
      }
      // Every byte belongs to a frame: no garbage, no errors.
      EXPECT_EQ(st.garbage_bytes, 0u);
      EXPECT_EQ(st.errors(), 0u);
      EXPECT_EQ(st.frames, 140u + std::uint64_t(other));
      EXPECT_GT(other, 10);  // the login and configuration replies
      // DIST1 + RSSI1 16-bit, no 8-bit channel; the time block present.
      EXPECT_TRUE(scans[0]->has_time);
      EXPECT_FALSE(scans[0]->has_position || scans[0]->has_name || scans[0]->has_comment || scans[0]->has_event);
    }
  }
}

TEST(SickRecordings, Tim781sRangesAndAngles) {
  const Bytes bytes = read_file(kData + "tim781s-2021-01-25/scanner-to-host.bin");
  std::mt19937 rng(9);
  int other = 0;
  DeframerStats st;
  const auto scans = deframe_all(bytes, Cola::b, rng, 4096, other, st);
  ASSERT_FALSE(scans.empty());
  const Channel* d = scans[0]->distance();
  ASSERT_NE(d, nullptr);
  ASSERT_NE(scans[0]->rssi(), nullptr);
  // raw 1356 -> 1.356 m; the wire angles run -45 deg .. 225 deg.
  EXPECT_DOUBLE_EQ(range_m(*d, 0), 1.356);
  EXPECT_DOUBLE_EQ(angle_deg(*d, 0), -45.0);
  EXPECT_NEAR(angle_deg(*d, d->count - 1), -45.0 + 810 * 0.3333, 1e-9);
}

TEST(SickRecordings, Lms511EightBitRssi) {
  const Bytes frame = read_file(kData + "lms511-8bit-rssi/frame.bin");
  std::ifstream f(kData + "lms511-8bit-rssi/expected-scan.json");
  const auto expected = nlohmann::json::parse(f);
  auto d = std::make_unique<Deframer>(Cola::b);
  ASSERT_EQ(d->push(frame), frame.size());
  std::span<const std::uint8_t> p;
  ASSERT_TRUE(d->next(p));
  auto s = std::make_unique<Scan>();
  ASSERT_EQ(parse_lmdscandata(Cola::b, p, *s), ParseError::ok);
  expect_scan_matches(*s, expected, "lms511");
  EXPECT_EQ(s->channels8, 1);
  EXPECT_EQ(s->rssi(), &s->ch8[0]);
  EXPECT_FALSE(d->next(p));
}

class SickAscii : public ::testing::TestWithParam<const char*> {};

TEST_P(SickAscii, Tim55xTelegramMatches) {
  const std::string base = kData + "tim55x-ascii/" + GetParam();
  const Bytes bytes = read_file(base + ".cola");
  std::ifstream f(base + ".expected.json");
  const auto expected = nlohmann::json::parse(f);
  auto d = std::make_unique<Deframer>(Cola::a);
  // One byte at a time: the worst split there is.
  std::span<const std::uint8_t> p;
  int frames = 0;
  auto s = std::make_unique<Scan>();
  for (const std::uint8_t b : bytes) {
    ASSERT_EQ(d->push(std::span<const std::uint8_t>(&b, 1)), 1u);
    while (d->next(p)) {
      ++frames;
      ASSERT_EQ(parse_lmdscandata(Cola::a, p, *s), ParseError::ok);
      // The token count of the telegram, with the name "not defined" as two.
      int tokens = 1;
      for (const auto c : p) tokens += c == ' ';
      EXPECT_EQ(tokens, expected["tokens"].get<int>());
    }
  }
  ASSERT_EQ(frames, 1);
  expect_scan_matches(*s, expected, GetParam());
  EXPECT_EQ(s->polled, expected["command"].get<std::string>() == "sRA LMDscandata");
  EXPECT_TRUE(s->has_name);
  EXPECT_STREQ(s->name.data(), "not defined");
  // Seven points without echo in DIST1: range NaN, never 0 m.
  const Channel* dist = s->distance();
  ASSERT_NE(dist, nullptr);
  int nan = 0;
  for (int i = 0; i < dist->count; ++i) nan += std::isnan(range_m(*dist, i));
  EXPECT_EQ(nan, expected["channels"][0]["zeros"].get<int>());
}

INSTANTIATE_TEST_SUITE_P(Telegrams, SickAscii, ::testing::Values("sra-single", "ssn-stream"));
