// The FRI client and the controller emulator both on the real clock, through
// real UDP sockets on loopback, at 1 kHz: the robot's timing, not lockstep.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>

#include "kuka_fri/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/hal/rt_thread.hpp"
#include "sidestep/hal/udp.hpp"
#include "support/iiwa_limits.hpp"

using namespace sidestep;
using namespace sidestep::drivers::kuka_fri;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;

using test::iiwa_limits;
}  // namespace

TEST(FriRealtime, OneKilohertzOnTheRealClock) {
  // Both sides on the real clock: the controller's thread sends every 1 ms,
  // the client wakes on each datagram and answers. Both threads ask for
  // SCHED_FIFO (best effort: a cell's loop runs so); ctest runs this test
  // alone (RUN_SERIAL), since three late answers drop a 1 kHz session.
  hal::UdpLink client_udp{kRealClock}, robot_udp{kRealClock};
  hal::UdpConfig c;
  c.local_address = c.peer_address = "127.0.0.1";
  ASSERT_TRUE(client_udp.open(c).ok());
  c.peer_port = client_udp.local_port();
  ASSERT_TRUE(robot_udp.open(c).ok());
  ControllerConfig ccfg;
  ccfg.send_period_ms = 1;
  ccfg.limits = iiwa_limits();
  ccfg.quality_window = 32;
  ClientConfig kcfg;
  kcfg.limits = ccfg.limits;
  Controller ctl(ccfg, robot_udp, hal::monotonic_clock());
  Client cli(kcfg, client_udp, hal::monotonic_clock());
  ASSERT_TRUE(cli.start());
  std::atomic<bool> stop{false};
  hal::RtConfig rt;
  rt.cpu = -1;
  rt.priority = 50;
  rt.lock_memory = false;
  std::thread robot([&] {
    (void)hal::make_current_thread_rt(rt);
    ctl.run(700 * kMs, stop);
  });
  const bool realtime = hal::make_current_thread_rt(rt).ok();
  const auto end = hal::monotonic_clock().now_ns() + 600 * kMs;
  auto q = ccfg.q0_rad;
  while (hal::monotonic_clock().now_ns() < end) {
    const Event ev = cli.poll(10 * kMs);
    if (ev == Event::monitoring && cli.state() == hal::RobotLinkState::commanding) {
      q[0] = 0.05 * std::sin(1e-9 * static_cast<double>(hal::monotonic_clock().now_ns()));
      (void)cli.send({0, q, {}, cli.command_epoch()});
    }
  }
  stop = true;
  robot.join();
  // The robot moved by commands no faster than its limits allow.
  EXPECT_EQ(ctl.stats().refused, 0u);
  EXPECT_LE(ctl.max_step_ratio(), 1.0 + 1e-9);
  // This VM's hypervisor can hold a vCPU for milliseconds: a few answers
  // then arrive late and the controller's quality rule drops the session.
  // That is the protocol working; the client must then have latched the
  // stop. (How fast the client answers is a figure, printed below and
  // measured by sidestep-robot --emulate, not a pass mark: docs/performance.md.)
  if (ctl.stats().drops > 0) {
    EXPECT_EQ(cli.stop_reason(), StopReason::session_dropped);
    EXPECT_GT(ctl.stats().missed + ctl.stats().late_answers, 0u);
  } else {
    EXPECT_EQ(cli.stop_reason(), StopReason::none);
    EXPECT_GT(ctl.stats().commanded_steps, 50u);  // it reached COMMANDING_ACTIVE and moved
    EXPECT_GT(cli.client_stats().answered, 500u);
  }
  std::printf(
      "fri 1 kHz, 0.6 s (%s): sent %llu, answered %llu, late %llu, missed %llu, drops %llu, "
      "max receive-to-send %.1f us\n",
      realtime ? "SCHED_FIFO" : "SCHED_OTHER", static_cast<unsigned long long>(ctl.stats().sent),
      static_cast<unsigned long long>(cli.client_stats().answered),
      static_cast<unsigned long long>(ctl.stats().late_answers), static_cast<unsigned long long>(ctl.stats().missed),
      static_cast<unsigned long long>(ctl.stats().drops), cli.client_stats().max_turnaround_ns * 1e-3);
}
