// The Polhemus Liberty driver: its commands byte for byte, a record
// written by hand from the reference layout (protocols.md) decoded and
// re-encoded, the deframer on random chunkings with garbage and broken
// headers, the device's command reader, and the session against the
// emulator through a real pty on a manual clock (continuous and polled, a
// tracker already streaming in ASCII, a refused output list, corrupted
// records that must never become samples, a silent tracker, no heap while
// streaming).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "polhemus_liberty/emulator/emulator.hpp"
#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "support/pty_rig.hpp"

using namespace sidestep;
using namespace sidestep::drivers::polhemus_liberty;

namespace {

constexpr std::int64_t kMs = 1'000'000;

std::string text(std::size_t (*encode)(std::span<std::uint8_t>)) {
  std::array<std::uint8_t, 64> b{};
  const std::size_t n = encode(b);
  return {reinterpret_cast<const char*>(b.data()), n};
}

/// A record by hand: header 'L' 'Y', station 2, 'P', no error, reserved,
/// size 36 (12 + 16 + 4 + 4); position (10, -5.5, 2) inches, quaternion (0.5, 0.5, -0.5,
/// 0.5), timestamp 0x01020304 ms, frame count 7, all little-endian.
const std::vector<std::uint8_t> kRecord = {
    'L',  'Y',  2,    'P',  0x00, 0x00, 36,   0x00,                                                  // header
    0x00, 0x00, 0x20, 0x41, 0x00, 0x00, 0xB0, 0xC0, 0x00, 0x00, 0x00, 0x40,                          // x y z (inches)
    0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00, 0xBF, 0x00, 0x00, 0x00, 0x3F,  // w x y z
    0x04, 0x03, 0x02, 0x01,                                                                          // timestamp
    0x07, 0x00, 0x00, 0x00,                                                                          // frame count
};

Frame frame_of(const std::vector<std::uint8_t>& bytes) {
  Deframer d;
  EXPECT_EQ(d.push(bytes), bytes.size());
  Frame f;
  EXPECT_TRUE(d.next(f));
  return f;
}

}  // namespace

TEST(LibertyWire, CommandsByteForByte) {
  std::array<std::uint8_t, 64> b{};
  const auto str = [&](std::size_t n) { return std::string(reinterpret_cast<const char*>(b.data()), n); };
  EXPECT_EQ(str(encode_format(true, b)), "F1\r");
  EXPECT_EQ(str(encode_format(false, b)), "F0\r");
  EXPECT_EQ(str(encode_units(false, b)), "U0\r");
  EXPECT_EQ(str(encode_units(true, b)), "U1\r");
  EXPECT_EQ(str(encode_output_list(0, default_output_list(), b)), "O*,2,7,8,9\r");
  EXPECT_EQ(str(encode_output_list(3, default_output_list(), b)), "O3,2,7,8,9\r");
  EXPECT_EQ(str(encode_rate(120, b)), "R3\r");
  EXPECT_EQ(str(encode_rate(240, b)), "R4\r");
  EXPECT_EQ(encode_rate(100, b), 0U);
  EXPECT_EQ(text(encode_continuous), "C\r");
  EXPECT_EQ(text(encode_poll), "P");  // one byte, no carriage return
  OutputList layout;
  layout.items[layout.count++] = Item::position;
  layout.items[layout.count++] = Item::crlf;
  EXPECT_EQ(encode_output_list(0, layout, b), 0U) << "a binary list holds no layout item";
  std::array<std::uint8_t, 5> small{};
  EXPECT_EQ(encode_output_list(0, default_output_list(), small), 0U);
}

TEST(LibertyWire, HandWrittenRecordDecodesAndReencodes) {
  const Frame f = frame_of(kRecord);
  EXPECT_EQ(f.header.station, 2);
  EXPECT_EQ(f.header.command, 'P');
  EXPECT_EQ(f.header.size, 36);
  EXPECT_EQ(default_output_list().payload_size(), 36U);
  Record r;
  ASSERT_EQ(parse_record(f, default_output_list(), r), ParseError::ok);
  EXPECT_EQ(r.station, 2);
  ASSERT_TRUE(r.has_position && r.has_quaternion && r.has_timestamp && r.has_frame_count);
  EXPECT_FALSE(r.has_euler);
  // Inches to metres: 1 in = 0.0254 m exactly.
  EXPECT_DOUBLE_EQ(r.position_m[0], 0.254);
  EXPECT_DOUBLE_EQ(r.position_m[1], -0.1397);
  EXPECT_DOUBLE_EQ(r.position_m[2], 0.0508);
  EXPECT_EQ(r.quaternion_wxyz, (std::array<double, 4>{0.5, 0.5, -0.5, 0.5}));
  EXPECT_EQ(r.timestamp_ms, 0x01020304U);
  EXPECT_EQ(r.frame_count, 7U);
  std::array<std::uint8_t, kMaxRecord> out{};
  const std::size_t n = encode_record(r, default_output_list(), out);
  ASSERT_EQ(n, kRecord.size());
  EXPECT_TRUE(std::equal(kRecord.begin(), kRecord.end(), out.begin())) << "the encoder is the parser's inverse";
}

TEST(LibertyWire, ErrorByteAndSizeChecks) {
  std::vector<std::uint8_t> ascii_blank = kRecord;
  ascii_blank[4] = 0x20;  // the ASCII format's "no error"
  Record r;
  EXPECT_EQ(parse_record(frame_of(ascii_blank), default_output_list(), r), ParseError::ok);
  std::vector<std::uint8_t> error = kRecord;
  error[4] = 0x05;
  EXPECT_EQ(parse_record(frame_of(error), default_output_list(), r), ParseError::device_error);
  EXPECT_EQ(r.error, 0x05);
  EXPECT_FALSE(r.has_position) << "no data is taken from an error record";
  OutputList other;  // position and Euler angles: 24 bytes, not 36
  other.items[other.count++] = Item::position;
  other.items[other.count++] = Item::euler;
  EXPECT_EQ(parse_record(frame_of(kRecord), other, r), ParseError::bad_size);
  EXPECT_EQ(parse_record(frame_of(kRecord), OutputList{}, r), ParseError::bad_output_list);
}

TEST(LibertyWire, DeframerFindsEveryRecordInAnyChunking) {
  // Records of stations 1..4 with garbage between them: a broken header
  // (station 0), a size over 992, a lone 'L', and an ASCII line.
  std::vector<std::uint8_t> stream;
  std::vector<std::uint32_t> counts;
  const std::vector<std::vector<std::uint8_t>> junk = {{'L', 'Y', 0, 'C', 0, 0, 40, 0},
                                                       {'L', 'Y', 1, 'C', 0, 0, 0xE8, 0x03},
                                                       {'L', 'x'},
                                                       {' ', '1', ' ', '2', '\r', '\n'}};
  std::array<std::uint8_t, kMaxRecord> out{};
  std::size_t junk_bytes = 0;
  for (std::uint32_t k = 0; k < 40; ++k) {
    Record r;
    r.station = static_cast<std::uint8_t>(1 + k % 4);
    r.command = 'C';
    r.quaternion_wxyz = {1, 0, 0, 0};
    r.position_m = {0.1 * k, -0.2, 0.3};
    r.frame_count = k;
    const std::size_t n = encode_record(r, default_output_list(), out);
    stream.insert(stream.end(), out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n));
    counts.push_back(k);
    const auto& j = junk[k % junk.size()];
    stream.insert(stream.end(), j.begin(), j.end());
    junk_bytes += j.size();
  }
  std::mt19937 rng(7);
  for (int run = 0; run < 50; ++run) {
    Deframer d;
    Frame f;
    std::vector<std::uint32_t> got;
    for (std::size_t i = 0; i < stream.size();) {
      const std::size_t n = std::min<std::size_t>(1 + rng() % 97, stream.size() - i);
      ASSERT_EQ(d.push({stream.data() + i, n}), n);
      i += n;
      while (d.next(f)) {
        Record r;
        ASSERT_EQ(parse_record(f, default_output_list(), r), ParseError::ok);
        got.push_back(r.frame_count);
      }
    }
    EXPECT_EQ(got, counts) << "chunking run " << run;
    const DeframerStats& s = d.stats();
    EXPECT_EQ(s.frame_bytes + s.garbage_bytes + d.buffered(), stream.size());
    EXPECT_EQ(s.garbage_bytes + d.buffered(), junk_bytes);
    EXPECT_EQ(s.header_errors, 20U);  // the station-0 and the oversized headers, 10 each
  }
}

TEST(LibertyWire, CommandReader) {
  CommandReader rd;
  Command c;
  std::vector<Command> got;
  for (const char ch : std::string("F1\rU0\rPO*,2,7,8,9\rC\rR4\rO2,2,7\rR9\rX\rF1x\r")) {
    if (rd.push(static_cast<std::uint8_t>(ch), c)) got.push_back(c);
  }
  ASSERT_EQ(got.size(), 10U);
  EXPECT_EQ(got[0].kind, Command::Kind::format);
  EXPECT_EQ(got[0].value, 1);
  EXPECT_EQ(got[1].kind, Command::Kind::units);
  EXPECT_EQ(got[2].kind, Command::Kind::poll) << "P acts at once, without a carriage return";
  EXPECT_EQ(got[3].kind, Command::Kind::output_list);
  EXPECT_EQ(got[3].station, 0);
  ASSERT_EQ(got[3].list.count, 4U);
  EXPECT_EQ(got[3].list.items[1], Item::quaternion);
  EXPECT_EQ(got[4].kind, Command::Kind::continuous);
  EXPECT_EQ(got[5].value, 4);
  EXPECT_EQ(got[6].station, 2);
  for (std::size_t k = 0; k < 7; ++k) EXPECT_TRUE(got[k].valid) << k;
  EXPECT_FALSE(got[7].valid);  // R9
  EXPECT_EQ(got[8].kind, Command::Kind::other);
  EXPECT_FALSE(got[9].valid);  // F1x
  // A line longer than the reader holds is dropped whole.
  for (int k = 0; k < 200; ++k) EXPECT_FALSE(rd.push('O', c));
  EXPECT_FALSE(rd.push('\r', c));
  EXPECT_EQ(rd.dropped(), 1U);
  EXPECT_FALSE(rd.push('C', c));
  ASSERT_TRUE(rd.push('\r', c)) << "the reader goes on after a dropped line";
  EXPECT_EQ(c.kind, Command::Kind::continuous);
}

namespace {

struct Rig : test::PtyRig<Emulator, EmulatorConfig, Session, SessionConfig, Event> {
  std::vector<Sample> samples;

  explicit Rig(const EmulatorConfig& ec, const SessionConfig& sc = {}) : PtyRig(ec, sc, 115200) {}
  /// `ms` milliseconds of 1 ms steps: the tracker, then the host until it has no event.
  void run(int ms, bool device = true, bool keep = true) {
    PtyRig::run(ms, device, 12, [&](Event e) {
      if (e == Event::sample && keep) samples.push_back(session->sample());
    });
  }
};

const std::array<double, 3> kP1{0.40, -0.25, 0.10}, kP2{-0.30, 0.55, -0.20};
const std::array<double, 4> kQ1{0.8, 0.6, 0.0, 0.0}, kQ2{0.5, -0.5, 0.5, 0.5};

void expect_pose(const Sample& s) {
  const bool one = s.record.station == 1;
  const auto& p = one ? kP1 : kP2;
  const auto& q = one ? kQ1 : kQ2;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(s.record.position_m[i], p[i], 1e-7);  // float32 inches
  for (int i = 0; i < 4; ++i) EXPECT_EQ(s.record.quaternion_wxyz[i], static_cast<double>(static_cast<float>(q[i])));
}

}  // namespace

TEST(LibertySession, ConfiguresAndStreamsTwoStationsWithoutHeap) {
  EmulatorConfig ec;
  ec.stations = 0x0003;
  SessionConfig sc;
  sc.stations = 0x0003;
  Rig rig(ec, sc);
  rig.emulator->set_pose(1, kP1, kQ1);
  rig.emulator->set_pose(2, kP2, kQ2);
  rig.run(300);
  ASSERT_EQ(rig.session->state(), State::streaming);
  EXPECT_EQ(rig.events[Event::connected], 1);
  EXPECT_EQ(rig.events[Event::configured], 1);
  // The tracker took our configuration.
  EXPECT_TRUE(rig.emulator->binary());
  EXPECT_TRUE(rig.emulator->continuous());
  ASSERT_EQ(rig.emulator->output_list().count, 4U);
  EXPECT_EQ(rig.emulator->output_list().payload_size(), 36U);
  // About 200 ms of output at 240 Hz, two stations: ~96 records.
  ASSERT_GT(rig.samples.size(), 80U);
  int per[3] = {0, 0, 0};
  for (const Sample& s : rig.samples) {
    ASSERT_TRUE(s.record.station == 1 || s.record.station == 2);
    ++per[s.record.station];
    expect_pose(s);
  }
  EXPECT_LE(std::abs(per[1] - per[2]), 1);
  EXPECT_EQ(rig.session->stats().missed, 0U);
  EXPECT_EQ(rig.session->stats().implausible, 0U);
  EXPECT_FALSE(rig.session->stale(1, rig.clock.now_ns()));
  EXPECT_FALSE(rig.session->stale(2, rig.clock.now_ns()));
  EXPECT_TRUE(rig.session->stale(3, rig.clock.now_ns()));

  const std::uint64_t before = rig.session->stats().samples;
  hal::alloc_count_start();
  rig.run(200, true, false);
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  EXPECT_GT(rig.session->stats().samples, before + 80);
}

TEST(LibertySession, TrackerAlreadyStreamingAscii) {
  EmulatorConfig ec;
  ec.continuous_at_start = true;
  ec.ascii_at_start = true;
  Rig rig(ec);
  rig.emulator->set_pose(1, kP1, kQ1);
  rig.run(400);
  ASSERT_EQ(rig.session->state(), State::streaming);
  EXPECT_GT(rig.emulator->stats().ascii_lines, 0U);
  EXPECT_GT(rig.session->framing().garbage_bytes, 0U) << "the text lines are skipped";
  ASSERT_GT(rig.samples.size(), 40U);
  for (const Sample& s : rig.samples) expect_pose(s);
}

TEST(LibertySession, PolledMode) {
  EmulatorConfig ec;
  ec.stations = 0x0003;
  SessionConfig sc;
  sc.stations = 0x0003;
  sc.mode = Mode::polled;
  sc.poll_period_ns = 20 * kMs;
  Rig rig(ec, sc);
  rig.emulator->set_pose(1, kP1, kQ1);
  rig.emulator->set_pose(2, kP2, kQ2);
  rig.run(500);
  ASSERT_EQ(rig.session->state(), State::streaming);
  EXPECT_FALSE(rig.emulator->continuous());
  const SessionStats& st = rig.session->stats();
  EXPECT_GE(st.polls_sent, 19U);
  EXPECT_LE(st.polls_sent, 21U);
  // Every poll answered by both stations (the last may be in flight).
  EXPECT_GE(st.samples, 2 * st.polls_sent - 2);
  EXPECT_LE(st.samples, 2 * st.polls_sent);
  EXPECT_EQ(st.no_reply, 0U);
  for (const Sample& s : rig.samples) {
    EXPECT_EQ(s.record.command, 'P');
    expect_pose(s);
  }
  // A station that does not answer: counted as no reply, then stale.
  SessionConfig three = sc;
  three.stations = 0x0007;
  Rig rig3(ec, three);
  rig3.run(500);
  EXPECT_GT(rig3.session->stats().no_reply, 15U);
  EXPECT_TRUE(rig3.session->stale(3, rig3.clock.now_ns()));
}

TEST(LibertySession, RefusedOutputListIsARejection) {
  EmulatorConfig ec;
  ec.reject_output_list = true;
  Rig rig(ec);
  rig.run(300);
  EXPECT_GE(rig.events[Event::rejected], 1);
  EXPECT_EQ(rig.events[Event::configured], 0);
  EXPECT_EQ(rig.session->last_device_error(), 0x01);
  EXPECT_EQ(rig.session->last_error_command(), 'O');
  EXPECT_TRUE(rig.samples.empty());
}

TEST(LibertySession, CorruptionGarbageAndSkipsAreCountedNeverHandedOut) {
  EmulatorConfig ec;
  ec.stations = 0x0003;
  ec.corrupt_every = 7;
  ec.garbage_every = 5;
  ec.skip_every = 11;
  SessionConfig sc;
  sc.stations = 0x0003;
  Rig rig(ec, sc);
  rig.emulator->set_pose(1, kP1, kQ1);
  rig.emulator->set_pose(2, kP2, kQ2);
  rig.run(1000);
  rig.run(30, false);  // the tracker stops: the host reads what is in flight
  ASSERT_EQ(rig.session->state(), State::streaming);
  const EmulatorStats& es = rig.emulator->stats();
  const SessionStats& st = rig.session->stats();
  ASSERT_GT(es.corrupted, 20U);
  // Every corrupted record is caught (none before the configuration: the
  // tracker was not streaming), and every sample is the pose that was sent.
  EXPECT_EQ(st.implausible, es.corrupted);
  for (const Sample& s : rig.samples) expect_pose(s);
  EXPECT_EQ(st.samples + st.implausible + st.records_while_configuring, es.records_sent);
  EXPECT_GE(rig.session->framing().header_errors, es.records_sent / 5 - 2);
  // A skipped frame is a gap of one in both stations' frame counts, a
  // dropped record one in its station's (a skipped last frame is no gap yet).
  EXPECT_LE(st.missed, 2 * es.skipped + st.implausible);
  EXPECT_GE(st.missed + 2, 2 * es.skipped + st.implausible);
  std::printf(
      "liberty faults: %llu records sent, %llu corrupted, %llu implausible dropped, %llu samples, %llu "
      "frames skipped, %llu missed, %llu header errors, %llu garbage bytes\n",
      static_cast<unsigned long long>(es.records_sent), static_cast<unsigned long long>(es.corrupted),
      static_cast<unsigned long long>(st.implausible), static_cast<unsigned long long>(st.samples),
      static_cast<unsigned long long>(es.skipped), static_cast<unsigned long long>(st.missed),
      static_cast<unsigned long long>(rig.session->framing().header_errors),
      static_cast<unsigned long long>(rig.session->framing().garbage_bytes));
}

TEST(LibertySession, SilentTrackerGoesStaleThenReconnects) {
  Rig rig(EmulatorConfig{});
  rig.run(300);
  ASSERT_EQ(rig.session->state(), State::streaming);
  rig.run(1200, false);  // the tracker stops
  EXPECT_GE(rig.events[Event::stale], 1);
  EXPECT_TRUE(rig.session->stale(1, rig.clock.now_ns()));
  EXPECT_GE(rig.events[Event::disconnected], 1);
  rig.run(600);  // it comes back: configured again
  EXPECT_GE(rig.events[Event::configured], 2);
  EXPECT_FALSE(rig.session->stale(1, rig.clock.now_ns()));
}
