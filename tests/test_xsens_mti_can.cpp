// The MTi-600 CAN output (drivers/xsens_mti_can): frames decoded from bytes
// written by hand from protocols.md's table, every message re-encoded
// byte for byte, the sample assembler, and the listening session against
// the device emulator on an in-process CAN bus, with its faults; no heap
// while streaming.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "xsens_mti_can/emulator/emulator.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_mti_can;

namespace {

hal::CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  hal::CanFrame f;
  f.id = id;
  f.size = static_cast<std::uint8_t>(bytes.size());
  std::size_t k = 0;
  for (const std::uint8_t b : bytes) f.data[k++] = b;
  return f;
}

TEST(MtiCan, MessagesDecodeAsTheTableSays) {
  Message m;
  ASSERT_EQ(decode(frame(0x005, {0x00, 0x01, 0xE2, 0x40}), m), DecodeError::ok);
  EXPECT_EQ(m.id, Id::sample_time);
  EXPECT_EQ(m.sample_time_us, 123456U);  // big-endian
  ASSERT_EQ(decode(frame(0x006, {0x12, 0x34}), m), DecodeError::ok);
  EXPECT_EQ(m.group_counter, 0x1234);
  ASSERT_EQ(decode(frame(0x011, {0x00, 0x00, 0x00, 0x03}), m), DecodeError::ok);
  EXPECT_EQ(m.status_word, 3U);
  // q0 = 0x7FFF (32767 x 2^-15), q1 = 0x8000 (-1), q2 = 0x4000 (0.5), q3 = 0xC000 (-0.5).
  ASSERT_EQ(decode(frame(0x021, {0x7F, 0xFF, 0x80, 0x00, 0x40, 0x00, 0xC0, 0x00}), m), DecodeError::ok);
  EXPECT_EQ(m.id, Id::quaternion);
  EXPECT_EQ(m.raw[0], 32767);
  EXPECT_EQ(m.raw[1], -32768);
  EXPECT_EQ(m.raw[2], 16384);
  EXPECT_EQ(m.raw[3], -16384);
  Assembler a;
  Message t;
  t.id = Id::sample_time;
  EXPECT_EQ(a.feed(t, 0), Assembler::Result::none);
  EXPECT_EQ(a.feed(m, 0), Assembler::Result::none);
  // Rate of turn 0x0200 = 1 rad/s (1/512), acceleration 0x09CF = 9.80859 m/s^2
  // (1/256), Euler 0xFF80 = -1 deg (1/128), temperature 0x1900 = 25 degC (1/256).
  ASSERT_EQ(decode(frame(0x032, {0x02, 0x00, 0xFE, 0x00, 0x00, 0x01}), m), DecodeError::ok);
  EXPECT_EQ(a.feed(m, 0), Assembler::Result::none);
  ASSERT_EQ(decode(frame(0x034, {0x00, 0x00, 0x00, 0x00, 0x09, 0xCF}), m), DecodeError::ok);
  EXPECT_EQ(a.feed(m, 0), Assembler::Result::none);
  ASSERT_EQ(decode(frame(0x022, {0xFF, 0x80, 0x00, 0x80, 0x2D, 0x00}), m), DecodeError::ok);
  EXPECT_EQ(a.feed(m, 0), Assembler::Result::none);
  ASSERT_EQ(decode(frame(0x051, {0x19, 0x00}), m), DecodeError::ok);
  EXPECT_EQ(a.feed(m, 0), Assembler::Result::none);
  ASSERT_TRUE(a.flush());
  const Sample& s = a.sample();
  EXPECT_DOUBLE_EQ(s.quaternion_wxyz[0], 32767.0 / 32768.0);
  EXPECT_DOUBLE_EQ(s.quaternion_wxyz[1], -1.0);
  EXPECT_DOUBLE_EQ(s.quaternion_wxyz[2], 0.5);
  EXPECT_DOUBLE_EQ(s.rate_of_turn_radps[0], 1.0);
  EXPECT_DOUBLE_EQ(s.rate_of_turn_radps[1], -1.0);
  EXPECT_DOUBLE_EQ(s.rate_of_turn_radps[2], 1.0 / 512);
  EXPECT_DOUBLE_EQ(s.acceleration_mps2[2], 2511.0 / 256);
  EXPECT_DOUBLE_EQ(s.euler_deg[0], -1.0);
  EXPECT_DOUBLE_EQ(s.euler_deg[1], 1.0);
  EXPECT_DOUBLE_EQ(s.euler_deg[2], 90.0);
  EXPECT_DOUBLE_EQ(s.temperature_c, 25.0);
  EXPECT_TRUE(s.has_quaternion && s.has_rate_of_turn && s.has_acceleration && s.has_euler && s.has_temperature);
  EXPECT_FALSE(s.has_status || s.has_group_counter || s.has_magnetic_field);
}

TEST(MtiCan, BadFramesAreNamed) {
  Message m;
  EXPECT_EQ(decode(frame(0x021, {1, 2, 3, 4, 5, 6, 7}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x005, {1, 2, 3, 4, 5}), m), DecodeError::bad_length);
  EXPECT_EQ(decode(frame(0x123, {1, 2}), m), DecodeError::unknown_id);
  hal::CanFrame f = frame(0x005, {0, 0, 0, 1});
  f.extended = true;
  EXPECT_EQ(decode(f, m), DecodeError::extended_id);
  f = frame(0x005, {0, 0, 0, 1});
  f.fd = true;
  EXPECT_EQ(decode(f, m), DecodeError::fd_frame);
  f = frame(0x005, {0, 0, 0, 1});
  f.remote = true;
  EXPECT_EQ(decode(f, m), DecodeError::remote_frame);
  f = frame(0x005, {0, 0, 0, 1});
  f.error = true;
  EXPECT_EQ(decode(f, m), DecodeError::not_data_frame);
}

TEST(MtiCan, EveryMessageReencodesByteForByte) {
  const std::uint32_t ids[] = {0x005, 0x006, 0x011, 0x021, 0x022, 0x032, 0x034, 0x041, 0x051};
  const std::uint8_t sizes[] = {4, 2, 4, 8, 6, 6, 6, 6, 2};
  std::mt19937 rng(3);
  for (int i = 0; i < 9; ++i) {
    for (int trial = 0; trial < 300; ++trial) {
      hal::CanFrame f;
      f.id = ids[i];
      f.size = sizes[i];
      for (std::size_t k = 0; k < f.size; ++k) f.data[k] = std::uint8_t(rng());
      Message m;
      ASSERT_EQ(decode(f, m), DecodeError::ok);
      const hal::CanFrame back = encode(m);
      ASSERT_EQ(back.id, f.id);
      ASSERT_EQ(back.size, f.size);
      ASSERT_EQ(std::memcmp(back.data.data(), f.data.data(), f.size), 0) << std::hex << f.id;
    }
  }
}

TEST(MtiCan, AssemblerCountsOrphansAndDuplicates) {
  Assembler a;
  Message q;
  q.id = Id::quaternion;
  EXPECT_EQ(a.feed(q, 0), Assembler::Result::orphan);  // before any SampleTime
  Message t;
  t.id = Id::sample_time;
  t.sample_time_us = 10;
  EXPECT_EQ(a.feed(t, 5), Assembler::Result::none);
  EXPECT_EQ(a.feed(q, 6), Assembler::Result::none);
  EXPECT_EQ(a.feed(q, 7), Assembler::Result::duplicate);
  t.sample_time_us = 20;
  EXPECT_EQ(a.feed(t, 8), Assembler::Result::sample);
  EXPECT_EQ(a.sample().sample_time_us, 10U);
  EXPECT_EQ(a.sample().t_ns, 5);
  EXPECT_TRUE(a.sample().has_quaternion);
  ASSERT_TRUE(a.flush());
  EXPECT_EQ(a.sample().sample_time_us, 20U);
  EXPECT_FALSE(a.sample().has_quaternion);
  EXPECT_FALSE(a.flush());
}

struct Rig {
  hal::ManualClock clock;
  hal::CanLoopback bus{clock, false};
  hal::CanBus& host = *bus.attach();
  hal::CanBus& device = *bus.attach();
  Emulator emulator;
  Session session;
  std::vector<Sample> samples;
  int stale = 0;
  Rig(const EmulatorConfig& ec, const SessionConfig& sc = {}) : emulator(ec, device, clock), session(sc, host, clock) {}
  void run_ms(int n, bool device_on = true) {
    for (int k = 0; k < n; ++k) {
      clock.advance_ns(1'000'000);
      if (device_on) emulator.poll();
      for (;;) {
        const Event e = session.poll(0);
        if (e == Event::none) break;
        if (e == Event::sample) samples.push_back(session.sample());
        if (e == Event::stale) ++stale;
      }
    }
  }
};

TEST(MtiCanSession, SamplesAtTheDevicesRateWithItsQuaternion) {
  Rig rig(EmulatorConfig{});
  const std::array<double, 4> q{0.8, 0.0, 0.6, 0.0};
  rig.emulator.set_quaternion(q);
  rig.run_ms(1000);
  // 100 Hz: 100 samples sent, each handed out when the next one starts.
  EXPECT_NEAR(double(rig.samples.size()), 99.0, 1.0);
  const auto raw = Emulator::raw_quaternion(q);
  for (const Sample& s : rig.samples) {
    ASSERT_TRUE(s.has_quaternion && s.has_status && s.has_group_counter && s.has_rate_of_turn && s.has_acceleration);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(s.quaternion_wxyz[k], raw[k] / 32768.0);
    EXPECT_DOUBLE_EQ(s.acceleration_mps2[2], 2511.0 / 256);
  }
  for (std::size_t k = 1; k < rig.samples.size(); ++k) {
    EXPECT_EQ(rig.samples[k].sample_time_us - rig.samples[k - 1].sample_time_us, 10'000U);
    EXPECT_EQ(std::uint16_t(rig.samples[k].group_counter - rig.samples[k - 1].group_counter), 1);
  }
  const SessionStats& st = rig.session.stats();
  EXPECT_EQ(st.missed + st.decode_errors + st.orphans + st.duplicates + st.implausible + st.other_ids, 0U);
  EXPECT_FALSE(rig.session.stale(rig.clock.now_ns()));
  // The device stops: stale once, after 50 ms.
  rig.run_ms(200, false);
  EXPECT_EQ(rig.stale, 1);
  EXPECT_TRUE(rig.session.stale(rig.clock.now_ns()));
}

TEST(MtiCanSession, FaultsAreCountedNeverHandedOut) {
  EmulatorConfig ec;
  ec.skip_every = 7;
  ec.bad_dlc_every = 30;  // six frames a sample: always its acceleration frame
  ec.foreign_every = 5;
  Rig rig(ec);
  rig.emulator.set_quaternion({1.0, 0.0, 0.0, 0.0});
  rig.run_ms(2000);
  const SessionStats& st = rig.session.stats();
  const EmulatorStats& es = rig.emulator.stats();
  EXPECT_GT(es.skipped, 20U);
  EXPECT_EQ(st.decode_errors, es.bad_dlc);
  EXPECT_EQ(st.other_ids, es.foreign);
  // A skipped sample is a SampleTime step of two periods: one missed each
  // (the last skip may still be ahead of the last handed-out sample).
  EXPECT_NEAR(double(st.missed), double(es.skipped), 1.0);
  // A bad frame leaves its field out of the sample; nothing else changes.
  std::uint64_t without_acc = 0;
  for (const Sample& s : rig.samples) {
    ASSERT_TRUE(s.has_quaternion);
    EXPECT_EQ(s.quaternion_wxyz[0], 32767.0 / 32768.0);
    without_acc += !s.has_acceleration;
  }
  EXPECT_NEAR(double(without_acc), double(es.bad_dlc), 1.0);
  EXPECT_NEAR(double(rig.samples.size() + es.skipped), 199.0, 2.0);
}

TEST(MtiCanSession, NoHeapWhileStreaming) {
  Rig rig(EmulatorConfig{});
  rig.run_ms(50);
  std::uint64_t n = 0;
  hal::alloc_count_start();
  for (int k = 0; k < 500; ++k) {
    rig.clock.advance_ns(1'000'000);
    rig.emulator.poll();
    for (;;) {
      const Event e = rig.session.poll(0);
      if (e == Event::none) break;
      n += e == Event::sample;
    }
  }
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  EXPECT_NEAR(double(n), 50.0, 1.0);
}

}  // namespace
