// CoLa A/B deframing under every fault the issue lists, the LMDscandata
// parser on malformed telegrams, and the encoders against bytes recorded
// from real scanners.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <memory>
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

Bytes hex(const std::string& h) {
  Bytes out;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2)
    out.push_back(std::uint8_t(std::stoul(h.substr(i, 2), nullptr, 16)));
  return out;
}

Bytes b_frame(const std::string& text) {
  Bytes out(text.size() + 9);
  out.resize(frame_payload(Cola::b, Bytes(text.begin(), text.end()), out));
  return out;
}

/// Pushes everything, returns the payloads as strings.
std::vector<std::string> drain(Deframer& d, const Bytes& in) {
  std::vector<std::string> out;
  std::size_t off = 0;
  std::span<const std::uint8_t> p;
  while (off < in.size()) {
    off += d.push(std::span<const std::uint8_t>(in.data() + off, in.size() - off));
    while (d.next(p)) out.emplace_back(p.begin(), p.end());
  }
  while (d.next(p)) out.emplace_back(p.begin(), p.end());
  return out;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

/// The first scan payload of the TiM781S recording.
Bytes first_recorded_scan_payload() {
  const Bytes all = read_file(kData + "tim781s-2021-01-25/scanner-to-host.bin");
  auto d = std::make_unique<Deframer>(Cola::b);
  std::size_t off = 0;
  std::span<const std::uint8_t> p;
  while (off < all.size()) {
    off += d->push(std::span<const std::uint8_t>(all.data() + off, all.size() - off));
    while (d->next(p)) {
      Telegram t;
      if (split_telegram(p, t) && t.name == "LMDscandata" && t.type == "sSN") return Bytes(p.begin(), p.end());
    }
  }
  return {};
}

}  // namespace

TEST(ColaB, SeveralFramesInOneReadAndGarbageBetween) {
  Deframer d(Cola::b);
  const Bytes in = cat({Bytes{0x55, 0x02, 0x02, 0x00}, b_frame("sAN Run \x01"), Bytes{0xff, 0x02, 0x03},
                        b_frame("sEA LMDscandata \x01"), b_frame("sWA EIHstCola ")});
  const auto f = drain(d, in);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0], std::string("sAN Run \x01"));
  EXPECT_EQ(f[2], "sWA EIHstCola ");
  EXPECT_EQ(d.stats().frames, 3u);
  EXPECT_EQ(d.stats().garbage_bytes, 7u);
  EXPECT_EQ(d.stats().errors(), 0u);
}

TEST(ColaB, WrongChecksumIsCountedAndTheNextFrameSurvives) {
  Deframer d(Cola::b);
  Bytes bad = b_frame("sAN Run \x01");
  bad.back() ^= 0x01;
  const auto f = drain(d, cat({bad, b_frame(std::string("sAN LMCstartmeas \x00", 18))}));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], std::string("sAN LMCstartmeas \x00", 18));
  EXPECT_EQ(d.stats().checksum_errors, 1u);
  EXPECT_EQ(d.stats().garbage_bytes, bad.size());
}

TEST(ColaB, AbsurdAndZeroLengthsResynchronise) {
  for (const Bytes& len : {Bytes{0xff, 0xff, 0xff, 0xff}, Bytes{0, 0, 0, 0}, Bytes{0, 1, 0, 0}}) {
    Deframer d(Cola::b);
    const auto f = drain(d, cat({Bytes{2, 2, 2, 2}, len, Bytes{'x', 'y'}, b_frame("sAN Run \x01")}));
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(d.stats().bad_length, 1u);
    EXPECT_EQ(d.stats().frames, 1u);
  }
}

TEST(ColaB, SplitAtEveryByteBoundary) {
  const Bytes frame = b_frame("sSN LMDscandata 0123456789");
  for (std::size_t cut = 1; cut < frame.size(); ++cut) {
    Deframer d(Cola::b);
    std::span<const std::uint8_t> p;
    ASSERT_EQ(d.push(std::span<const std::uint8_t>(frame.data(), cut)), cut);
    EXPECT_FALSE(d.next(p)) << cut;
    ASSERT_EQ(d.push(std::span<const std::uint8_t>(frame.data() + cut, frame.size() - cut)), frame.size() - cut);
    ASSERT_TRUE(d.next(p)) << cut;
    EXPECT_EQ(d.stats().garbage_bytes, 0u) << cut;
  }
}

TEST(ColaB, EndlessGarbageIsDroppedAndCounted) {
  Deframer d(Cola::b);
  std::mt19937 rng(4);
  Bytes junk(200000);
  for (auto& b : junk) b = std::uint8_t(0x10 + rng() % 0xe0);  // never 0x02
  const auto f = drain(d, cat({junk, b_frame("sAN Run \x01")}));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(d.stats().garbage_bytes, junk.size());
  EXPECT_LT(d.buffered(), 16u);
}

TEST(ColaB, RandomCorruptionNeverYieldsAWrongFrame) {
  // Frames with random single-byte damage: whatever comes out is one of the
  // frames that were sent, unchanged, and the damage is counted.
  std::mt19937 rng(11);
  std::vector<std::string> sent;
  Bytes stream;
  for (int i = 0; i < 500; ++i) {
    std::string text = "sSN LMDscandata frame-" + std::to_string(i);
    Bytes f = b_frame(text);
    if (rng() % 4 == 0)
      f[rng() % f.size()] ^= std::uint8_t(1 + rng() % 255);
    else
      sent.push_back(text);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  Deframer d(Cola::b);
  const auto got = drain(d, stream);
  std::size_t k = 0;
  for (const auto& g : got) {
    while (k < sent.size() && sent[k] != g) ++k;
    ASSERT_LT(k, sent.size()) << "a frame that was never sent: " << g;
  }
  EXPECT_GE(got.size(), sent.size() * 9 / 10);
  EXPECT_GT(d.stats().errors() + d.stats().garbage_bytes, 0u);
}

TEST(ColaA, FramesGarbageTruncationAndControlBytes) {
  Deframer d(Cola::a);
  const std::string in = std::string("junk\x02sAN Run 1\x03zz\x02sEA LMDsc") + "\x02sWA EIHstCola \x03" +
                         "\x02sRA bad\x01byte\x03" + "\x02\x03" + "\x02sAN LMCstartmeas 0\x03";
  const auto f = drain(d, Bytes(in.begin(), in.end()));
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0], "sAN Run 1");
  EXPECT_EQ(f[1], "sWA EIHstCola ");
  EXPECT_EQ(f[2], "sAN LMCstartmeas 0");
  EXPECT_EQ(d.stats().truncated, 1u);
  EXPECT_EQ(d.stats().bad_bytes, 2u);  // the 0x01 inside a frame, and an empty frame
}

TEST(ColaA, OversizeFrameIsDropped) {
  Deframer d(Cola::a, 1000);
  std::string in = "\x02" + std::string(5000, 'A') + "\x03\x02sAN Run 1\x03";
  const auto f = drain(d, Bytes(in.begin(), in.end()));
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], "sAN Run 1");
  EXPECT_EQ(d.stats().oversize, 1u);
}

TEST(Commands, EncodingsMatchTheRecordedRequests) {
  // Host-to-scanner bytes of the real TiM781S session (transcript.jsonl).
  Bytes out(256);
  const Arg login[] = {{3, 1}, {0x6fd62c05, 4}};
  out.resize(encode_command(Cola::b, "sMN SetAccessMode", login, out));
  EXPECT_EQ(out, hex("0202020200000017734d4e205365744163636573734d6f646520036fd62c05a6"));
  out.resize(256);
  const Arg one[] = {{1, 1}};
  out.resize(encode_command(Cola::b, "sWN EIHstCola", one, out));
  EXPECT_EQ(out, hex("020202020000000f73574e204549487374436f6c61200109"));
  out.resize(256);
  out.resize(encode_command(Cola::b, "sRN FirmwareVersion", {}, out));
  EXPECT_EQ(out, hex("020202020000001373524e204669726d7761726556657273696f6e24"));
  // CoLa A, as in the TiM5xx documentation examples.
  out.resize(256);
  const Arg login_a[] = {{3, 1}, {0xF4724744, 4}};
  out.resize(encode_command(Cola::a, "sMN SetAccessMode", login_a, out));
  EXPECT_EQ(std::string(out.begin(), out.end()), "\x02sMN SetAccessMode 3 F4724744\x03");
}

TEST(Commands, SplitTelegram) {
  Telegram t;
  const std::string a = "sAN SetAccessMode 1";
  const Bytes ab(a.begin(), a.end());
  ASSERT_TRUE(split_telegram(ab, t));
  EXPECT_EQ(t.type, "sAN");
  EXPECT_EQ(t.name, "SetAccessMode");
  EXPECT_EQ(std::string(t.args.begin(), t.args.end()), "1");
  const Bytes b = hex("735741204549487374436f6c6120");  // sWA EIHstCola + space
  ASSERT_TRUE(split_telegram(b, t));
  EXPECT_EQ(t.name, "EIHstCola");
  EXPECT_TRUE(t.args.empty());
  for (const std::string bad : {"", "s", "xAN Run", "sAN", "sAN ", "sAN R\x01n"}) {
    const Bytes bb(bad.begin(), bad.end());
    EXPECT_FALSE(split_telegram(bb, t) && !t.name.empty()) << bad;
  }
}

TEST(LmdScandata, EncoderReproducesTheRecordedBytes) {
  // Binary: parse a real scan and encode it again: byte for byte the same.
  const Bytes p = first_recorded_scan_payload();
  ASSERT_FALSE(p.empty());
  auto s = std::make_unique<Scan>();
  ASSERT_EQ(parse_lmdscandata(Cola::b, p, *s), ParseError::ok);
  Bytes out(8192);
  out.resize(encode_lmdscandata(Cola::b, *s, out));
  EXPECT_EQ(out, p);
  // ASCII: the same for both TiM55x telegrams.
  for (const char* name : {"sra-single", "ssn-stream"}) {
    const Bytes f = read_file(kData + "tim55x-ascii/" + name + ".cola");
    const Bytes text(f.begin() + 1, f.end() - 1);  // strip STX/ETX
    ASSERT_EQ(parse_lmdscandata(Cola::a, text, *s), ParseError::ok);
    Bytes a(8192);
    a.resize(encode_lmdscandata(Cola::a, *s, a));
    EXPECT_EQ(std::string(a.begin(), a.end()), std::string(text.begin(), text.end())) << name;
  }
}

TEST(LmdScandata, EveryTruncationIsAnError) {
  const Bytes p = first_recorded_scan_payload();
  auto s = std::make_unique<Scan>();
  for (std::size_t n = 0; n < p.size(); ++n) {
    const ParseError e = parse_lmdscandata(Cola::b, std::span<const std::uint8_t>(p.data(), n), *s);
    ASSERT_NE(e, ParseError::ok) << "prefix " << n;
  }
  Bytes longer = p;
  longer.push_back(0);
  EXPECT_EQ(parse_lmdscandata(Cola::b, longer, *s), ParseError::trailing_data);
  // ASCII: every cut at a token boundary, and every cut at all.
  const Bytes f = read_file(kData + "tim55x-ascii/ssn-stream.cola");
  const Bytes text(f.begin() + 1, f.end() - 1);
  for (std::size_t n = 0; n < text.size(); ++n) {
    ASSERT_NE(parse_lmdscandata(Cola::a, std::span<const std::uint8_t>(text.data(), n), *s), ParseError::ok)
        << "prefix " << n;
  }
  Bytes extra = text;
  for (const char c : std::string(" 0")) extra.push_back(std::uint8_t(c));
  EXPECT_EQ(parse_lmdscandata(Cola::a, extra, *s), ParseError::trailing_data);
}

TEST(LmdScandata, MalformedFieldsGiveTheirError) {
  const Bytes p = first_recorded_scan_payload();
  auto s = std::make_unique<Scan>();
  // Offsets within the payload (frame offset - 8): encoders at 52, the
  // 16-bit channel count at 54, DIST1's name at 56, its count at 56+5+4+4+4+2.
  auto with = [&](std::size_t at, std::initializer_list<std::uint8_t> v) {
    Bytes q = p;
    std::size_t i = at;
    for (const auto b : v) q[i++] = b;
    return q;
  };
  EXPECT_EQ(parse_lmdscandata(Cola::b, with(52, {0x00, 0x09}), *s), ParseError::too_many_encoders);
  EXPECT_EQ(parse_lmdscandata(Cola::b, with(54, {0x00, 0x09}), *s), ParseError::too_many_channels);
  EXPECT_EQ(parse_lmdscandata(Cola::b, with(56, {'D', 'I', 0x00}), *s), ParseError::bad_channel_name);
  EXPECT_EQ(parse_lmdscandata(Cola::b, with(56 + 19, {0xff, 0xff}), *s), ParseError::too_many_points);
  // A count one off either way: the fields after it no longer line up.
  EXPECT_NE(parse_lmdscandata(Cola::b, with(56 + 19, {0x03, 0x2a}), *s), ParseError::ok);
  EXPECT_NE(parse_lmdscandata(Cola::b, with(56 + 19, {0x03, 0x2c}), *s), ParseError::ok);
  EXPECT_EQ(parse_lmdscandata(Cola::b, with(56 + 17, {0x00, 0x00}), *s), ParseError::bad_angle_step);
  const std::string not_scan = "sSN LMDscandatX 1";
  EXPECT_EQ(parse_lmdscandata(Cola::a, Bytes(not_scan.begin(), not_scan.end()), *s), ParseError::not_scandata);
  const std::string bad_hex = "sSN LMDscandata 1 1 10737G5C";
  EXPECT_EQ(parse_lmdscandata(Cola::a, Bytes(bad_hex.begin(), bad_hex.end()), *s), ParseError::bad_token);
  const std::string too_wide = "sSN LMDscandata 1 12345";  // a u16 field with five digits
  EXPECT_EQ(parse_lmdscandata(Cola::a, Bytes(too_wide.begin(), too_wide.end()), *s), ParseError::bad_token);
  const std::string two_spaces = "sSN LMDscandata 1  1";
  EXPECT_EQ(parse_lmdscandata(Cola::a, Bytes(two_spaces.begin(), two_spaces.end()), *s), ParseError::bad_token);
}
