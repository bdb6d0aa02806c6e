// The Xbus session against the MTi emulator through a real pty (the
// session opens the slave by path, as it would /dev/ttyUSB0 or
// /dev/rfcomm0), on a manual clock: configuration and streaming, a device
// already streaming when we connect with unanswered GoToConfig, corrupted
// frames, noise and skipped samples all counted, a rejected configuration,
// a silent device (stale, then reconnect), a vanished device, and no heap
// while streaming.
#include <gtest/gtest.h>
#include <unistd.h>

#include <map>

#include "sidestep/drivers/xsens_xbus/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "support/pty_rig.hpp"
#include "xsens_xbus/emulator/emulator.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_xbus;

namespace {

struct Rig : test::PtyRig<Emulator, EmulatorConfig, Session, SessionConfig, Event> {
  explicit Rig(const EmulatorConfig& ec, const SessionConfig& sc = {}) : PtyRig(ec, sc, 921600) {}
  /// Runs `ms` milliseconds of 1 ms steps: the device, then the host until it has no event.
  void run(int ms, bool device = true) {
    PtyRig::run(ms, device, 8, [](Event) {});
  }
};

}  // namespace

TEST(XsensSession, ConfiguresAndStreamsWithoutHeap) {
  Rig rig(EmulatorConfig{});
  const std::array<double, 4> q{0.944556, -0.323088, 0.0137472, -0.0569126};
  rig.emulator->set_motion(q, {0.1, 0.2, 9.8}, {0.01, -0.02, 0.03});
  rig.run(300);
  ASSERT_EQ(rig.session->state(), State::streaming);
  EXPECT_EQ(rig.events[Event::connected], 1);
  EXPECT_EQ(rig.events[Event::configured], 1);
  EXPECT_EQ(rig.session->device_id(), 0x037003F8U);
  EXPECT_EQ(rig.emulator->rate_hz(), 100);
  EXPECT_EQ(rig.session->stats().output_mismatches, 0U);
  const Sample& s = rig.session->sample();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(s.data.quaternion.value[i], static_cast<double>(static_cast<float>(q[i])));
  EXPECT_EQ(s.data.status_word, 3U);
  EXPECT_FALSE(rig.session->stale(rig.clock.now_ns()));
  const std::uint64_t before = rig.session->stats().samples;
  hal::alloc_count_start();
  rig.run(1000);
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  const std::uint64_t got = rig.session->stats().samples - before;
  EXPECT_GE(got, 95U);  // 100 Hz for one second (the pty may hold the last one)
  EXPECT_LE(got, 101U);
  EXPECT_EQ(rig.session->stats().missed, 0U);
  EXPECT_EQ(rig.session->framing().checksum_errors, 0U);
  EXPECT_EQ(rig.events[Event::stale], 0);
}

TEST(XsensSession, DeviceAlreadyStreamingAndDeafToGoToConfig) {
  EmulatorConfig ec;
  ec.streaming_at_start = true;
  ec.unanswered_goto_config = 2;
  Rig rig(ec);
  rig.run(1500);
  ASSERT_EQ(rig.session->state(), State::streaming);
  EXPECT_EQ(rig.events[Event::configured], 1);
  EXPECT_EQ(rig.events[Event::reply_timeout], 0);
  EXPECT_GE(rig.session->stats().resends, 2U);                     // GoToConfig sent again after each 200 ms
  EXPECT_GT(rig.session->stats().samples_while_configuring, 10U);  // streamed before we configured it
  EXPECT_GT(rig.session->stats().samples, 50U);
}

TEST(XsensSession, CorruptionNoiseAndSkipsAreCounted) {
  EmulatorConfig ec;
  ec.corrupt_every = 10;
  ec.garbage_every = 7;
  ec.skip_every = 13;
  Rig rig(ec);
  rig.run(2000);
  ASSERT_EQ(rig.session->state(), State::streaming);
  const EmulatorStats& e = rig.emulator->stats();
  EXPECT_GT(e.corrupted, 10U);
  EXPECT_GT(e.skipped, 10U);
  EXPECT_EQ(rig.session->framing().checksum_errors, e.corrupted);
  // A corrupted frame is lost like a skipped one: both are gaps in the counter.
  const std::uint64_t lost = e.corrupted + e.skipped;
  EXPECT_GE(rig.session->stats().missed + 2, lost);  // the last one or two may still be in the pty
  EXPECT_LE(rig.session->stats().missed, lost);
  EXPECT_EQ(rig.session->stats().samples + rig.session->stats().missed + 2 >= e.samples_sent + e.skipped, true);
  EXPECT_GT(rig.session->framing().garbage_bytes, 0U);
}

TEST(XsensSession, RejectedConfigurationReconnectsWithBackoff) {
  EmulatorConfig ec;
  ec.reject_output_configuration = true;
  Rig rig(ec);
  rig.run(1000);
  EXPECT_NE(rig.session->state(), State::streaming);
  EXPECT_GE(rig.events[Event::rejected], 2);
  EXPECT_EQ(rig.session->last_device_error(), 0x04);
  EXPECT_GE(rig.events[Event::connected], 2);
  EXPECT_LE(rig.events[Event::connected], 6);  // the back-off spaces the attempts (100 ms doubling)
  EXPECT_TRUE(rig.session->stale(rig.clock.now_ns()));
}

TEST(XsensSession, SilentDeviceGoesStaleThenReconnects) {
  Rig rig(EmulatorConfig{});
  rig.run(300);
  ASSERT_EQ(rig.session->state(), State::streaming);
  rig.run(100, false);  // the device stops talking
  EXPECT_EQ(rig.events[Event::stale], 1);
  EXPECT_TRUE(rig.session->stale(rig.clock.now_ns()));
  rig.run(1000, false);
  EXPECT_GE(rig.events[Event::disconnected], 1);
  rig.run(500);  // back: configured again
  EXPECT_EQ(rig.session->state(), State::streaming);
  EXPECT_EQ(rig.events[Event::configured], 2);
}

TEST(XsensSession, VanishedDeviceIsAConnectFailure) {
  Rig rig(EmulatorConfig{});
  rig.run(300);
  ASSERT_EQ(rig.session->state(), State::streaming);
  rig.device_side->close();  // the adapter is unplugged: the pty goes away
  rig.run(500, false);
  EXPECT_NE(rig.session->state(), State::streaming);
  EXPECT_GE(rig.events[Event::disconnected], 1);
  EXPECT_GE(rig.events[Event::connect_failed], 1);
  EXPECT_TRUE(rig.session->stale(rig.clock.now_ns()));
}
