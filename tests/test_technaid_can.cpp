// The Tech-IMU CAN driver (drivers/technaid_can): the frames of
// protocols.md byte for byte, the payload layout, reassembly, the session's
// configuration checks, and the session against the device emulator on an
// in-process CAN bus (a third node records every frame, as candump would),
// with its faults; no heap while streaming.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "technaid_can/emulator/emulator.hpp"

using namespace sidestep;
using namespace sidestep::drivers::technaid_can;

namespace {

std::vector<std::uint8_t> bytes_of(const hal::CanFrame& f) { return {f.data.begin(), f.data.begin() + f.size}; }

TEST(TechImuWire, CommandsAreOneAsciiByteToTheNetworkId) {
  // protocols.md: a frame to CAN id NID, DLC 1, data[0] the ASCII code.
  const std::pair<Code, std::uint8_t> codes[] = {{Code::quaternion, 0x41},
                                                 {Code::quaternion_gyro, 0x4B},
                                                 {Code::quaternion_acc_gyro, 0x4C},
                                                 {Code::acceleration, 0x45},
                                                 {Code::gyro, 0x47},
                                                 {Code::magnetometer, 0x48},
                                                 {Code::dcm, 0x4F},
                                                 {Code::stop, 0x73},
                                                 {Code::check, 0x63},
                                                 {Code::version, 0x76}};
  for (const auto& [code, ascii] : codes) {
    const hal::CanFrame f = encode_command(5, code);
    EXPECT_EQ(f.id, 5U);
    EXPECT_FALSE(f.extended || f.remote || f.fd || f.error);
    EXPECT_EQ(bytes_of(f), std::vector<std::uint8_t>{ascii});
    EXPECT_TRUE(hal::valid_can_frame(f));
    Command c;
    ASSERT_EQ(decode_command(f, c), DecodeError::ok);
    EXPECT_EQ(c.code, code);
    EXPECT_EQ(c.nid, 5);
    EXPECT_FALSE(c.broadcast || c.poll);
  }
  const hal::CanFrame b = encode_command(std::uint8_t(kBroadcastId), Code::check);
  EXPECT_EQ(b.id, 0x3FU);
  Command c;
  ASSERT_EQ(decode_command(b, c), DecodeError::ok);
  EXPECT_TRUE(c.broadcast);
  EXPECT_FALSE(c.poll);
  // The poll: id 0x3F, DLC 0.
  const hal::CanFrame p = encode_poll();
  EXPECT_EQ(p.id, 0x3FU);
  EXPECT_EQ(p.size, 0);
  ASSERT_EQ(decode_command(p, c), DecodeError::ok);
  EXPECT_TRUE(c.poll && c.broadcast);
}

TEST(TechImuWire, BadCommandFramesAreNamed) {
  Command c;
  hal::CanFrame f = encode_command(3, Code::quaternion);
  f.data[0] = 'Z';
  EXPECT_EQ(decode_command(f, c), DecodeError::unknown_code);
  f = encode_command(3, Code::quaternion);
  f.size = 2;
  EXPECT_EQ(decode_command(f, c), DecodeError::bad_length);
  f = encode_command(3, Code::quaternion);
  f.size = 0;  // a DLC-0 frame is a poll only on the broadcast id
  EXPECT_EQ(decode_command(f, c), DecodeError::bad_length);
  f = encode_command(3, Code::quaternion);
  f.extended = true;
  EXPECT_EQ(decode_command(f, c), DecodeError::extended_id);
  f = encode_command(3, Code::quaternion);
  f.fd = true;
  EXPECT_EQ(decode_command(f, c), DecodeError::fd_frame);
  f = encode_command(3, Code::quaternion);
  f.remote = true;
  EXPECT_EQ(decode_command(f, c), DecodeError::remote_frame);
  f = encode_command(3, Code::quaternion);
  f.error = true;
  EXPECT_EQ(decode_command(f, c), DecodeError::not_data_frame);
  f = encode_command(3, Code::quaternion);
  f.id = kMaxNid + 1;  // a reply id, or beyond
  EXPECT_EQ(decode_command(f, c), DecodeError::bad_id);
  f.id = 0x100;
  EXPECT_EQ(decode_command(f, c), DecodeError::bad_id);
}

TEST(TechImuWire, QuaternionIsLittleEndianFloat32XyzW) {
  // x = 0.5 (3F000000), y = -0.5 (BF000000), z = 0.25 (3E800000),
  // w = 0.625 (3F200000), least significant byte first.
  const std::uint8_t wire[16] = {0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00, 0xBF,
                                 0x00, 0x00, 0x80, 0x3E, 0x00, 0x00, 0x20, 0x3F};
  Measurement m;
  ASSERT_EQ(decode_payload(Code::quaternion, wire, m), DecodeError::ok);
  EXPECT_TRUE(m.has_quaternion);
  EXPECT_FALSE(m.has_acceleration || m.has_gyro || m.has_dcm || m.has_magnetic_field);
  EXPECT_EQ(m.quaternion_xyzw[0], 0.5F);
  EXPECT_EQ(m.quaternion_xyzw[1], -0.5F);
  EXPECT_EQ(m.quaternion_xyzw[2], 0.25F);
  EXPECT_EQ(m.quaternion_xyzw[3], 0.625F);
  std::array<std::uint8_t, kMaxPayload> back{};
  ASSERT_EQ(encode_payload(m, back), 16U);
  EXPECT_EQ(std::memcmp(back.data(), wire, 16), 0);
  EXPECT_EQ(decode_payload(Code::quaternion, std::span(wire, 15), m), DecodeError::bad_length);
  EXPECT_EQ(decode_payload(Code::stop, std::span(wire, 16), m), DecodeError::not_output_mode);
}

TEST(TechImuWire, EveryModeRoundTripsAndSplitsIntoEightByteFrames) {
  // Sizes: quaternion 16 bytes, three-axis blocks 12, the DCM 36.
  const std::pair<Code, std::size_t> modes[] = {{Code::quaternion, 16},
                                                {Code::quaternion_gyro, 28},
                                                {Code::quaternion_acc_gyro, 40},
                                                {Code::acceleration, 12},
                                                {Code::gyro, 12},
                                                {Code::magnetometer, 12},
                                                {Code::dcm, 36}};
  std::mt19937 rng(7);
  for (const auto& [mode, size] : modes) {
    ASSERT_EQ(payload_size(mode), size) << to_string(mode);
    EXPECT_TRUE(is_output_mode(mode));
    for (int trial = 0; trial < 200; ++trial) {
      std::vector<std::uint8_t> wire(size);
      for (auto& b : wire) b = std::uint8_t(rng());
      Measurement m;
      ASSERT_EQ(decode_payload(mode, wire, m), DecodeError::ok);
      std::array<std::uint8_t, kMaxPayload> back{};
      ASSERT_EQ(encode_payload(m, back), size);
      ASSERT_EQ(std::memcmp(back.data(), wire.data(), size), 0) << to_string(mode);  // NaN patterns too
      std::array<hal::CanFrame, kMaxReplyFrames> frames{};
      const std::size_t n = split_reply(9, wire, frames);
      ASSERT_EQ(n, (size + 7) / 8);
      Reassembler r;
      r.start(size);
      for (std::size_t k = 0; k < n; ++k) {
        EXPECT_EQ(frames[k].id, 25U);  // NID + 16
        EXPECT_EQ(frames[k].size, k + 1 < n ? 8U : size - 8 * (n - 1));
        EXPECT_EQ(r.feed(frames[k]), k + 1 < n ? Reassembler::Status::partial : Reassembler::Status::complete);
      }
      ASSERT_EQ(r.bytes().size(), size);
      EXPECT_EQ(std::memcmp(r.bytes().data(), wire.data(), size), 0);
      EXPECT_EQ(r.feed(frames[0]), Reassembler::Status::overflow);
    }
  }
  // The block order of the combined modes: quaternion first.
  std::array<std::uint8_t, 40> wire{};
  const float vals[10] = {0.F, 0.F, 0.F, 1.F, 1.F, 2.F, 3.F, 4.F, 5.F, 6.F};
  std::memcpy(wire.data(), vals, sizeof vals);  // the host is little-endian, as the wire
  Measurement m;
  ASSERT_EQ(decode_payload(Code::quaternion_acc_gyro, wire, m), DecodeError::ok);
  EXPECT_EQ(m.quaternion_xyzw[3], 1.F);
  EXPECT_EQ(m.acceleration[0], 1.F);
  EXPECT_EQ(m.rate_of_turn[2], 6.F);
  ASSERT_EQ(decode_payload(Code::quaternion_gyro, std::span(wire.data(), 28), m), DecodeError::ok);
  EXPECT_EQ(m.rate_of_turn[0], 1.F);
  EXPECT_FALSE(m.has_acceleration);
}

TEST(TechImuWire, ReassemblerRefusesOverrunsAndIdles) {
  Reassembler r;
  hal::CanFrame f;
  f.id = 17;
  f.size = 8;
  EXPECT_EQ(r.feed(f), Reassembler::Status::idle);
  r.start(12);
  EXPECT_EQ(r.feed(f), Reassembler::Status::partial);
  EXPECT_EQ(r.feed(f), Reassembler::Status::overflow);  // 16 > 12: the frame is not part of it
  EXPECT_EQ(r.received(), 8U);
  f.size = 4;
  EXPECT_EQ(r.feed(f), Reassembler::Status::complete);
  EXPECT_TRUE(r.complete());
}

SessionConfig suit_config() {
  SessionConfig c;
  const std::uint8_t nids[5] = {1, 2, 3, 4, 5};
  for (int i = 0; i < 5; ++i) c.imus[i] = ImuConfig{nids[i], Code::quaternion};
  c.imu_count = 5;
  return c;
}

TEST(TechImuSession, ConfigurationErrorsAreNamed) {
  SessionConfig c = suit_config();
  EXPECT_EQ(validate(c), ConfigError::none);
  c.imu_count = 0;
  EXPECT_EQ(validate(c), ConfigError::no_imus);
  c = suit_config();
  c.imu_count = kMaxImus + 1;
  EXPECT_EQ(validate(c), ConfigError::too_many);
  c = suit_config();
  c.imus[2].nid = kMaxNid + 1;
  EXPECT_EQ(validate(c), ConfigError::bad_nid);
  c = suit_config();
  c.imus[2].nid = 1;
  EXPECT_EQ(validate(c), ConfigError::duplicate_nid);
  c = suit_config();
  c.imus[2].nid = 17;  // IMU 1 replies on 17: IMU 17 would take it for a command
  EXPECT_EQ(validate(c), ConfigError::id_collision);
  c = suit_config();
  c.imus[0].mode = Code::check;
  EXPECT_EQ(validate(c), ConfigError::not_output_mode);
  c = suit_config();
  c.reply_window_ns = c.poll_period_ns;
  EXPECT_EQ(validate(c), ConfigError::bad_timing);
  // A session with a bad configuration sends nothing.
  hal::ManualClock clock;
  hal::CanLoopback bus(clock, false);
  hal::CanBus& host = *bus.attach();
  hal::CanBus& sniffer = *bus.attach();
  Session s(c, host, clock);
  EXPECT_EQ(s.state(), State::invalid_config);
  EXPECT_EQ(s.config_error(), ConfigError::bad_timing);
  EXPECT_EQ(s.poll(0), Event::none);
  hal::CanFrame f;
  EXPECT_EQ(sniffer.read(f, 0).status, hal::IoStatus::timeout);
}

/// The session, the emulator and a recording node on one loopback bus, on a
/// manual clock moved in 1 ms steps.
struct Rig {
  hal::ManualClock clock;
  hal::CanLoopback bus{clock, false};
  hal::CanBus& host = *bus.attach();
  hal::CanBus& device = *bus.attach();
  hal::CanBus& sniffer = *bus.attach();
  Emulator emulator;
  Session session;
  std::vector<hal::CanFrame> wire;
  std::vector<Event> events;
  std::vector<Sample> samples;

  Rig(const SessionConfig& sc, const EmulatorConfig& ec) : emulator(ec, device, clock), session(sc, host, clock) {
    clock.set_ns(1'000'000'000);
  }
  void record() {
    hal::CanFrame f;
    while (sniffer.read(f, 0).ok()) wire.push_back(f);
  }
  void step_ms(int n) {
    for (int k = 0; k < n; ++k) {
      clock.advance_ns(1'000'000);
      for (;;) {
        const Event e = session.poll(0);
        if (e == Event::none) break;
        events.push_back(e);
        if (e == Event::sample) samples.push_back(session.sample());
      }
      emulator.poll(0);
      record();
    }
  }
  /// Time passes and the device answers, but the session's thread does not
  /// run (a host that stalled): what the device sent waits on the bus.
  void stall_ms(int n) {
    for (int k = 0; k < n; ++k) {
      clock.advance_ns(1'000'000);
      emulator.poll(0);
      record();
    }
  }
  [[nodiscard]] std::size_t count(Event e) const { return std::size_t(std::count(events.begin(), events.end(), e)); }
};

EmulatorConfig suit_emulator(std::int64_t calibration_ns = 6'000'000'000) {
  EmulatorConfig c;
  for (int i = 0; i < 5; ++i) c.imus[i].nid = std::uint8_t(i + 1);
  c.imu_count = 5;
  c.calibration_ns = calibration_ns;
  return c;
}

TEST(TechImuSession, TheSuitStartsCalibratesAndStreams) {
  Rig rig(suit_config(), suit_emulator());
  for (std::size_t i = 0; i < 5; ++i) {
    const float a = 0.1F * float(i + 1);
    rig.emulator.set_quaternion(i, {std::sin(a), 0.F, 0.F, std::cos(a)});
  }
  rig.step_ms(300);
  // The check, answered by all five; then `s` to each.
  ASSERT_GE(rig.wire.size(), 11U);
  EXPECT_EQ(rig.wire[0].id, 0x3FU);
  EXPECT_EQ(bytes_of(rig.wire[0]), std::vector<std::uint8_t>{'c'});
  for (int i = 1; i <= 5; ++i) {
    EXPECT_EQ(rig.wire[std::size_t(i)].id, std::uint32_t(16 + i));  // the answers, in IMU order
  }
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(rig.wire[std::size_t(6 + i)].id, std::uint32_t(i + 1));
    EXPECT_EQ(bytes_of(rig.wire[std::size_t(6 + i)]), std::vector<std::uint8_t>{'s'});
  }
  EXPECT_EQ(rig.count(Event::present), 1U);
  EXPECT_EQ(rig.count(Event::started), 1U);
  EXPECT_EQ(rig.session.state(), State::calibrating);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(rig.emulator.mode(i), Code::quaternion);
    EXPECT_TRUE(rig.session.stale(i, rig.clock.now_ns()));
  }
  // The mode commands, then nothing while the IMUs calibrate.
  for (int i = 0; i < 5; ++i) EXPECT_EQ(bytes_of(rig.wire[std::size_t(11 + i)]), std::vector<std::uint8_t>{'A'});
  EXPECT_EQ(rig.wire.size(), 16U);
  rig.step_ms(6500);
  EXPECT_EQ(rig.count(Event::streaming), 1U);
  EXPECT_EQ(rig.session.state(), State::streaming);
  rig.samples.clear();
  rig.step_ms(1000);
  // 100 Hz, five IMUs: 100 polls and 500 samples in a second (+- one poll
  // at the edges), each the emulator's quaternion bit for bit.
  EXPECT_NEAR(double(rig.samples.size()), 500.0, 5.0);
  std::array<int, 5> per{};
  for (const Sample& s : rig.samples) {
    ASSERT_LT(s.index, 5U);
    ++per[s.index];
    EXPECT_EQ(s.nid, s.index + 1);
    EXPECT_EQ(std::memcmp(s.m.quaternion_xyzw.data(), rig.emulator.measurement(s.index).quaternion_xyzw.data(), 16), 0);
    EXPECT_GE(s.t_ns, s.poll_t_ns);
    EXPECT_LE(s.t_ns - s.poll_t_ns, 8'000'000);
  }
  for (const int n : per) EXPECT_NEAR(n, 100, 1);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_FALSE(rig.session.stale(i, rig.clock.now_ns()));
  const SessionStats& st = rig.session.stats();
  EXPECT_EQ(st.checks_sent, 1U);
  EXPECT_EQ(st.bad_values + st.incomplete + st.overflow_frames + st.late_frames + st.other_frames + st.write_failures,
            0U);
  EXPECT_EQ(rig.emulator.stats().bad_frames, 0U);
  // The polls on the wire: 0x3F, DLC 0, every 10 ms.
  std::vector<std::int64_t> polls;
  for (const hal::CanFrame& f : rig.wire) {
    if (f.id == 0x3F && f.size == 0) polls.push_back(f.t_ns);
  }
  ASSERT_GT(polls.size(), 100U);
  for (std::size_t k = 1; k < polls.size(); ++k) EXPECT_EQ(polls[k] - polls[k - 1], 10'000'000);
}

TEST(TechImuSession, AnAbsentImuIsReportedRetriedAndStaysStale) {
  SessionConfig sc = suit_config();
  sc.calibration_ns = 50'000'000;
  EmulatorConfig ec = suit_emulator(50'000'000);
  ec.imus[3].absent = true;
  ec.unanswered_checks = 2;
  Rig rig(sc, ec);
  rig.step_ms(3000);
  const SessionStats& st = rig.session.stats();
  EXPECT_EQ(st.checks_sent, 5U);  // all attempts: one IMU never answers
  EXPECT_EQ(rig.count(Event::missing), 1U);
  EXPECT_EQ(rig.count(Event::present), 0U);
  EXPECT_FALSE(rig.session.imu(3).present);
  EXPECT_TRUE(rig.session.imu(2).present);
  EXPECT_TRUE(rig.session.stale(3, rig.clock.now_ns()));
  EXPECT_FALSE(rig.session.stale(2, rig.clock.now_ns()));
  EXPECT_EQ(rig.session.imu(3).samples, 0U);
  EXPECT_GT(rig.session.imu(0).samples, 200U);
  // Restarted once per restart_after_ns of silence (after its calibration).
  EXPECT_GE(rig.session.imu(3).restarts, 1U);
  EXPECT_EQ(rig.session.imu(3).restarts, st.restarts);
  EXPECT_EQ(rig.count(Event::stale), rig.session.imu(3).restarts + 1);
  EXPECT_EQ(rig.session.imu(3).no_reply + rig.session.imu(3).samples,
            rig.session.imu(0).no_reply + rig.session.imu(0).samples);
}

TEST(TechImuSession, DroppedExtraAndNanFramesAreCountedNeverHandedOut) {
  SessionConfig sc = suit_config();
  sc.calibration_ns = 0;
  sc.imus[4].mode = Code::quaternion_acc_gyro;
  EmulatorConfig ec = suit_emulator(0);
  ec.drop_frame_every = 97;
  ec.extra_frame_every = 13;
  ec.nan_every = 11;
  Rig rig(sc, ec);
  rig.step_ms(2000);
  const SessionStats& st = rig.session.stats();
  const EmulatorStats& es = rig.emulator.stats();
  EXPECT_GT(es.dropped_frames, 10U);
  EXPECT_GT(es.extra_frames, 10U);
  EXPECT_GT(es.nan_samples, 10U);
  // Every sample the emulator sent is accounted for: handed out, dropped
  // for a NaN, or lost with a dropped frame (incomplete, or nothing at all
  // when its only... every sample here has at least two frames).
  EXPECT_EQ(st.samples + st.bad_values + st.incomplete + st.misaligned, es.samples_sent);
  EXPECT_LE(st.bad_values, es.nan_samples);
  EXPECT_GE(st.overflow_frames, 1U);
  EXPECT_LE(st.overflow_frames + st.late_frames, es.extra_frames + es.dropped_frames);
  for (const Sample& s : rig.samples) {
    for (const float v : s.m.quaternion_xyzw) ASSERT_TRUE(std::isfinite(v));
    for (const float v : s.m.acceleration) ASSERT_TRUE(std::isfinite(v));
    for (const float v : s.m.rate_of_turn) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_GT(st.samples, 700U);
  std::printf("faults: %llu samples sent, %llu handed out, %llu NaN dropped, %llu incomplete, %llu overflow frames\n",
              (unsigned long long)es.samples_sent, (unsigned long long)st.samples, (unsigned long long)st.bad_values,
              (unsigned long long)st.incomplete, (unsigned long long)st.overflow_frames);
}

/// The orientation IMU i reports at millisecond `ms`: a rotation about z
/// that turns with time, different for each IMU.
std::array<float, 4> turning(std::size_t i, std::int64_t ms) {
  const float a = 0.1F * float(i + 1) + 0.001F * float(ms % 1000);
  return {0.F, 0.F, std::sin(a), std::cos(a)};
}

TEST(TechImuSession, AThreadThatReadsLateStillBindsFramesToTheirPoll) {
  // The session's thread misses 15 ms now and then. Frames that arrived in
  // their poll's window are that poll's sample (their receive time says
  // so), with the orientation the IMU had when it sent them; nothing is
  // attributed to the poll sent after the stall.
  SessionConfig sc = suit_config();
  sc.calibration_ns = 0;
  Rig rig(sc, suit_emulator(0));
  auto drive = [&rig](int ms, bool stall) {
    for (int k = 0; k < ms; ++k) {
      for (std::size_t i = 0; i < 5; ++i)
        rig.emulator.set_quaternion(i, turning(i, rig.clock.now_ns() / 1'000'000 + 1));
      if (stall) {
        rig.stall_ms(1);
      } else {
        rig.step_ms(1);
      }
    }
  };
  drive(400, false);
  ASSERT_EQ(rig.session.state(), State::streaming);
  rig.samples.clear();
  const SessionStats before = rig.session.stats();
  for (int k = 0; k < 40; ++k) {
    drive(3 + k % 7, false);
    drive(15, true);
  }
  drive(20, false);
  const SessionStats& st = rig.session.stats();
  ASSERT_GT(rig.samples.size(), 300U);
  for (const Sample& s : rig.samples) {
    const std::array<float, 4> q = turning(s.index, s.t_ns / 1'000'000);
    ASSERT_EQ(std::memcmp(s.m.quaternion_xyzw.data(), q.data(), 16), 0) << "IMU " << s.index << " at " << s.t_ns;
    EXPECT_GE(s.t_ns, s.poll_t_ns);
    EXPECT_LE(s.t_ns - s.poll_t_ns, sc.reply_window_ns);
  }
  // Every poll was answered in its window: no round without its reply.
  EXPECT_EQ(st.no_reply - before.no_reply, 0U);
  EXPECT_EQ(st.incomplete + st.misaligned + st.late_frames + st.bad_values, 0U);
  EXPECT_EQ(st.samples - before.samples, 5 * (st.polls_sent - before.polls_sent) - 5);  // the last round is open
}

TEST(TechImuSession, ALateTailIsNeverPairedWithTheNextSample) {
  // The second half of a sample comes after the next poll, just before
  // that poll's reply. The wire has no sequence number, so reassembly
  // alone would take the late (z, w) for the next sample's (x, y), a unit
  // quaternion that passes the norm check. The round that carries one
  // frame too many is dropped instead.
  SessionConfig sc = suit_config();
  sc.calibration_ns = 0;
  EmulatorConfig ec = suit_emulator(0);
  ec.late_tail_every = 7;
  Rig rig(sc, ec);
  for (std::size_t i = 0; i < 5; ++i) rig.emulator.set_quaternion(i, turning(i, 0));
  rig.step_ms(2000);
  const SessionStats& st = rig.session.stats();
  const EmulatorStats& es = rig.emulator.stats();
  ASSERT_GT(es.late_tails, 100U);
  for (const Sample& s : rig.samples) {
    ASSERT_EQ(std::memcmp(s.m.quaternion_xyzw.data(), rig.emulator.measurement(s.index).quaternion_xyzw.data(), 16), 0)
        << "IMU " << s.index << " at " << s.t_ns;
  }
  // A late tail costs two samples: its own (incomplete in its round) and
  // the next one (misaligned); the last tail may still be held.
  EXPECT_LE(st.misaligned, es.late_tails);
  EXPECT_GE(st.misaligned + 1, es.late_tails);
  EXPECT_GE(st.incomplete, es.late_tails);
  EXPECT_EQ(st.samples + st.incomplete + st.misaligned, es.samples_sent);
  EXPECT_GT(st.samples, 600U);
  std::printf("late tails: %llu samples sent, %llu handed out, %llu incomplete, %llu misaligned\n",
              (unsigned long long)es.samples_sent, (unsigned long long)st.samples, (unsigned long long)st.incomplete,
              (unsigned long long)st.misaligned);
}

TEST(TechImuSession, AnImuThatFallsSilentGoesStaleAndIsRestarted) {
  SessionConfig sc = suit_config();
  sc.calibration_ns = 100'000'000;
  EmulatorConfig ec = suit_emulator(100'000'000);
  ec.imus[1].silent_after_polls = 50;
  Rig rig(sc, ec);
  rig.step_ms(780);
  EXPECT_FALSE(rig.session.stale(1, rig.clock.now_ns()));
  rig.step_ms(1520);
  // 50 samples, then silence: stale after 50 ms, restarted after 1 s (its
  // mode command again, then calibration), and streaming again: the
  // emulator's silence counts polls since the last mode command.
  ASSERT_EQ(rig.session.imu(1).restarts, 1U);
  EXPECT_GE(rig.count(Event::stale), 1U);
  std::size_t modes_to_2 = 0;
  for (const hal::CanFrame& f : rig.wire) modes_to_2 += f.id == 2 && f.size == 1 && f.data[0] == 'A';
  EXPECT_EQ(modes_to_2, 2U);
  EXPECT_GT(rig.session.imu(1).samples, 50U);
  EXPECT_EQ(rig.session.imu(0).restarts, 0U);
}

TEST(TechImuSession, BusOffStopsWritingUntilTheBusIsBack) {
  SessionConfig sc = suit_config();
  sc.calibration_ns = 0;
  Rig rig(sc, suit_emulator(0));
  rig.step_ms(400);
  ASSERT_EQ(rig.session.state(), State::streaming);
  hal::CanFrame err;
  err.id = hal::can_err::bus_off;
  err.size = 8;
  rig.bus.inject_error(err);
  rig.step_ms(1);
  EXPECT_EQ(rig.count(Event::bus_off), 1U);
  EXPECT_EQ(rig.session.state(), State::bus_off);
  const std::size_t polls_before = rig.session.stats().polls_sent;
  rig.step_ms(200);
  EXPECT_EQ(rig.session.stats().polls_sent, polls_before);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_TRUE(rig.session.stale(i, rig.clock.now_ns()));
  err.id = hal::can_err::restarted;
  rig.bus.inject_error(err);
  rig.step_ms(100);
  EXPECT_EQ(rig.count(Event::bus_recovered), 1U);
  EXPECT_EQ(rig.session.state(), State::streaming);
  EXPECT_GE(rig.session.stats().polls_sent, polls_before + 9);
  for (std::size_t i = 0; i < 5; ++i) EXPECT_FALSE(rig.session.stale(i, rig.clock.now_ns()));
  EXPECT_EQ(rig.session.stats().bus_off, 1U);
}

TEST(TechImuSession, NoHeapWhileStreaming) {
  SessionConfig sc = suit_config();
  sc.calibration_ns = 0;
  Rig rig(sc, suit_emulator(0));
  rig.step_ms(300);
  ASSERT_EQ(rig.session.state(), State::streaming);
  std::uint64_t n = 0;
  hal::alloc_count_start();
  for (int k = 0; k < 500; ++k) {
    rig.clock.advance_ns(1'000'000);
    for (;;) {
      const Event e = rig.session.poll(0);
      if (e == Event::none) break;
      n += e == Event::sample;
    }
    rig.emulator.poll(0);
  }
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  EXPECT_NEAR(double(n), 250.0, 5.0);
}

}  // namespace
