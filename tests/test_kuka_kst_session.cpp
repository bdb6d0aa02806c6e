// The KST DirectServo session against the KST server emulator through real
// TCP sockets on loopback, in lockstep: the client's and the server's time
// is one ManualClock moved one cycle (40 ms, 25 Hz) at a time, and each
// side is polled until the other's bytes have arrived, so every fault and
// every reaction is deterministic. Faults the emulator does not make (nak
// while servoing, a jumping measurement) come from a hand-written server
// socket in the test.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "support/iiwa_limits.hpp"

using namespace sidestep;
using namespace sidestep::drivers::kuka_kst;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;
const std::array<double, 7> kHome = {0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0};

using test::iiwa_limits;

/// Calls `step` until `done` or `patience_ms` of real time.
bool spin(std::int64_t patience_ms, const std::function<void()>& step, const std::function<bool()>& done) {
  const auto end = hal::monotonic_clock().now_ns() + patience_ms * kMs;
  while (!done()) {
    if (hal::monotonic_clock().now_ns() > end) return false;
    step();
  }
  return true;
}

struct Rig {
  hal::ManualClock clock;
  ServerConfig scfg;
  SessionConfig kcfg;
  std::unique_ptr<Server> server;
  hal::TcpClient tcp{clock};
  std::unique_ptr<Session> session;
  Event last = Event::none;

  Rig() {
    scfg.limits = kcfg.limits = iiwa_limits();
    scfg.q0_rad = kHome;
  }
  void open() {
    server = std::make_unique<Server>(scfg, clock);
    ASSERT_TRUE(server->listen());
    tcp.set_target("127.0.0.1", server->port());
    session = std::make_unique<Session>(kcfg, tcp, clock);
  }
  /// Polls both sides until the session reports an event (or gives up
  /// after `patience_ms` of real time).
  Event exchange(std::int64_t patience_ms = 500) {
    last = Event::none;
    (void)spin(
        patience_ms,
        [&] {
          server->poll(clock.now_ns(), 0);
          last = session->poll(0);
        },
        [&] { return last != Event::none; });
    return last;
  }
  /// Polls both sides for a while without expecting anything.
  void settle(int rounds = 200) {
    for (int i = 0; i < rounds; ++i) {
      server->poll(clock.now_ns(), 0);
      const Event e = session->poll(0);
      if (e != Event::none) last = e;
    }
  }
  bool start_and_configure() {
    if (!session->start()) return false;
    // tool?, start servo, wait, initial position
    for (int i = 0; i < 100 && session->session_state() == State::configuring; ++i) {
      if (exchange(20) == Event::none) clock.advance_ns(100 * kMs);  // the start wait passes on the manual clock
    }
    return session->session_state() == State::servoing;
  }
  /// One 25 Hz cycle: time passes, a target goes, its reply comes back.
  Event cycle(const std::array<double, 7>& q) {
    clock.advance_ns(40 * kMs);
    server->poll(clock.now_ns(), 0);  // the servo runs up to now
    hal::JointCommand<7> c;
    c.epoch = session->command_epoch();
    c.q_rad = q;
    const auto st = session->send(c);
    if (st != hal::RobotLinkStatus::ok) return Event::stopped;
    return exchange(100);
  }
};
}  // namespace

TEST(KstSession, StartsServoesAndTracks) {
  Rig rig;
  rig.kcfg.set_tool = true;
  rig.kcfg.tool = {0, 0, 126, 0, 0, 0, 0};
  rig.open();
  EXPECT_EQ(rig.session->state(), hal::RobotLinkState::disconnected);
  ASSERT_TRUE(rig.start_and_configure());
  EXPECT_EQ(rig.session->state(), hal::RobotLinkState::commanding);
  EXPECT_TRUE(rig.server->servoing());
  // The start wait was respected: no target was sent before the servo ran.
  EXPECT_EQ(rig.server->stats().targets_lost, 0u);
  // Move joint 4 by 0.2 rad: every step within qd_max x 40 ms, and the robot gets there.
  auto q = kHome;
  q[3] += 0.2;
  for (int i = 0; i < 50; ++i) ASSERT_EQ(rig.cycle(q), Event::measured) << i;
  const auto lim = rig.kcfg.limits;
  EXPECT_LE(rig.server->stats().max_target_step_rad, lim.qd_max_radps[3] * 0.040 + 1e-5);
  EXPECT_NEAR(rig.server->q_rad()[3], q[3], 1e-3);
  hal::RobotState<7> st;
  ASSERT_EQ(rig.session->read_state(st), hal::RobotLinkStatus::ok);
  EXPECT_NEAR(st.q_rad[3], rig.server->q_rad()[3], 1e-12);  // measured, as the server wrote it
  EXPECT_EQ(rig.session->read_state(st), hal::RobotLinkStatus::stale);
  const auto& s = rig.session->session_stats();
  EXPECT_EQ(s.targets_sent, 50u);
  EXPECT_EQ(s.measurements, 51u);  // + the initial getJointsPositions
  EXPECT_EQ(s.bad_replies, 0u);
  EXPECT_EQ(rig.server->stats().malformed, 0u);
  EXPECT_TRUE(rig.server->reader_alive());

  // A clean stop: stopDirectServoJoints, its done, then end.
  rig.session->stop();
  rig.settle();
  EXPECT_EQ(rig.session->session_state(), State::disconnected);
  EXPECT_EQ(rig.session->stop_reason(), StopReason::requested);
  EXPECT_FALSE(rig.server->servoing());
  EXPECT_TRUE(rig.server->ended());
}

TEST(KstSession, WithoutTheStartWaitTheFirstTargetIsLost) {
  // Why the start wait exists: the server answers done before it copies the
  // current position into the target; a target sent at once is overwritten.
  Rig rig;
  rig.kcfg.start_wait_ns = 0;
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  auto q = kHome;
  q[0] = 0.1;
  hal::JointCommand<7> c;
  c.epoch = rig.session->command_epoch();
  c.q_rad = q;
  ASSERT_EQ(rig.session->send(c), hal::RobotLinkStatus::ok);
  (void)rig.exchange();
  EXPECT_GE(rig.server->stats().targets_lost, 1u);
}

TEST(KstSession, TargetsAreLimitedAndNeverKillTheReader) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-4, 4);
  for (int i = 0; i < 300; ++i) {
    std::array<double, 7> q{};
    for (double& v : q) v = u(rng);  // far, and often beyond the limits
    ASSERT_EQ(rig.cycle(q), Event::measured) << i;
  }
  const auto lim = rig.kcfg.limits;
  for (std::size_t j = 0; j < 7; ++j) {
    EXPECT_LE(std::fabs(rig.session->last_target()[j]), lim.q_max_rad[j] - lim.margin_rad + 1e-5);
  }
  double max_step = 0;
  for (std::size_t j = 0; j < 7; ++j) max_step = std::max(max_step, lim.qd_max_radps[j] * 0.040);
  EXPECT_LE(rig.server->stats().max_target_step_rad, max_step + 1e-5);
  EXPECT_GT(rig.session->session_stats().step_clamped, 100u);
  EXPECT_EQ(rig.server->stats().malformed, 0u);
  EXPECT_TRUE(rig.server->reader_alive());
  EXPECT_EQ(rig.server->stats().targets, 300u);
}

TEST(KstSession, StallIsLinkLostAndStopsStreaming) {
  Rig rig;
  rig.scfg.stall_after_lines = 12;  // 2 start-up lines, then 10 targets answered
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  Event e = Event::none;
  int cycles = 0;
  while (e != Event::stopped && cycles < 30) {
    e = rig.cycle(kHome);
    ++cycles;
  }
  EXPECT_EQ(rig.session->stop_reason(), StopReason::link_lost);
  EXPECT_EQ(rig.session->state(), hal::RobotLinkState::faulted);
  EXPECT_EQ(cycles, 10 + rig.kcfg.max_missing_replies + 2);  // the 4th missing reply stops it
  const auto lines = rig.server->stats().lines;
  const auto targets = rig.session->session_stats().targets_sent;
  // Nothing more is streamed; the stop was sent (and, stalled, never answered: failed after the reply timeout).
  hal::JointCommand<7> c;
  c.epoch = rig.session->command_epoch();
  c.q_rad = kHome;
  EXPECT_EQ(rig.session->send(c), hal::RobotLinkStatus::not_ready);
  rig.settle();
  EXPECT_EQ(rig.session->session_stats().targets_sent, targets);
  EXPECT_EQ(rig.server->stats().lines, lines + 1);  // stopDirectServoJoints only
  rig.clock.advance_ns(4'000 * kMs);
  rig.settle();
  EXPECT_EQ(rig.session->session_state(), State::failed);
}

TEST(KstSession, DelayedRepliesAreCountedThenLinkLost) {
  // Replies 50 ms late at 25 Hz: each arrives after the next target went
  // out (counted as missing at send, then late), and the session goes on.
  Rig rig;
  rig.scfg.reply_delay_ns = 50 * kMs;
  rig.kcfg.start_wait_ns = 0;
  rig.kcfg.reply_timeout_ns = 1000 * kMs;
  rig.open();
  // The start-up replies come 50 ms late too: let the manual clock run.
  ASSERT_TRUE(rig.session->start());
  for (int i = 0; i < 50 && rig.session->session_state() == State::configuring; ++i) {
    rig.clock.advance_ns(10 * kMs);
    rig.settle(20);
  }
  ASSERT_EQ(rig.session->session_state(), State::servoing);
  for (int i = 0; i < 20; ++i) {
    rig.clock.advance_ns(40 * kMs);
    rig.server->poll(rig.clock.now_ns(), 0);
    hal::JointCommand<7> c;
    c.epoch = rig.session->command_epoch();
    c.q_rad = kHome;
    ASSERT_EQ(rig.session->send(c), hal::RobotLinkStatus::ok) << i;
    rig.settle(20);
  }
  const auto& s = rig.session->session_stats();
  EXPECT_GE(s.missing_at_send, 15u);
  EXPECT_GE(s.late_replies, 15u);
  EXPECT_EQ(rig.session->stop_reason(), StopReason::none);
  EXPECT_GE(s.max_round_trip_ns, 40 * kMs);  // measured on the session's clock
  // Replies delayed beyond max_missing_replies periods: link lost.
  Rig slow;
  slow.scfg.reply_delay_ns = 400 * kMs;
  slow.kcfg.start_wait_ns = 0;
  slow.kcfg.reply_timeout_ns = 2000 * kMs;
  slow.open();
  ASSERT_TRUE(slow.session->start());
  for (int i = 0; i < 200 && slow.session->session_state() == State::configuring; ++i) {
    slow.clock.advance_ns(10 * kMs);
    slow.settle(5);
  }
  ASSERT_EQ(slow.session->session_state(), State::servoing);
  Event e = Event::none;
  for (int i = 0; i < 10 && slow.session->stop_reason() == StopReason::none; ++i) e = slow.cycle(kHome);
  (void)e;
  EXPECT_EQ(slow.session->stop_reason(), StopReason::link_lost);
}

TEST(KstSession, DroppedConnectionIsAStop) {
  Rig rig;
  rig.scfg.drop_after_lines = 8;
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  Event e = Event::none;
  for (int i = 0; i < 20 && e != Event::stopped; ++i) e = rig.cycle(kHome);
  EXPECT_EQ(e, Event::stopped);
  EXPECT_EQ(rig.session->stop_reason(), StopReason::connection_closed);
  EXPECT_EQ(rig.session->session_state(), State::failed);
  // It does not reconnect by itself.
  rig.settle();
  EXPECT_EQ(rig.session->session_state(), State::failed);
}

TEST(KstSession, NonFiniteCommandHoldsTheLastTargetAndStops) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  auto q = kHome;
  q[1] += 0.01;
  ASSERT_EQ(rig.cycle(q), Event::measured);
  const auto held = rig.server->target_rad();
  auto bad = q;
  bad[2] = std::nan("");
  hal::JointCommand<7> c;
  c.epoch = rig.session->command_epoch();
  c.q_rad = bad;
  EXPECT_EQ(rig.session->send(c), hal::RobotLinkStatus::rejected);
  EXPECT_EQ(rig.session->stop_reason(), StopReason::not_finite_command);
  rig.settle();
  EXPECT_EQ(rig.session->session_state(), State::stopped);  // the server acknowledged the stop
  EXPECT_FALSE(rig.server->servoing());
  EXPECT_EQ(rig.server->target_rad(), held);  // nothing after the last good target
  EXPECT_EQ(rig.server->stats().malformed, 0u);
}

TEST(KstSession, RefusedConnectionAndNakedToolFrame) {
  Rig refused;
  refused.open();
  refused.server->refuse();
  EXPECT_FALSE(refused.session->start());
  EXPECT_EQ(refused.session->stop_reason(), StopReason::connect_failed);

  Rig nak;
  nak.scfg.nak_tool = true;
  nak.kcfg.set_tool = true;
  nak.open();
  EXPECT_FALSE(nak.start_and_configure());
  EXPECT_EQ(nak.session->stop_reason(), StopReason::startup_failed);
  EXPECT_FALSE(nak.server->servoing());
}

namespace {
/// A server written by hand: accepts, answers the start-up, then replies
/// with whatever the test gives for each target line; records every line.
struct HandServer {
  hal::TcpListener listener{kRealClock};
  hal::FdStream conn{kRealClock};
  std::string got;
  bool up() { return listener.listen("127.0.0.1", 0).ok(); }
  void write(const std::string& s) {
    (void)conn.write_all(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()),
                         100 * kMs);
  }
  /// Reads until a full line is there; returns it.
  std::string line() {
    std::array<std::uint8_t, 512> b{};
    const auto end = hal::monotonic_clock().now_ns() + 500 * kMs;
    while (got.find('\n') == std::string::npos && hal::monotonic_clock().now_ns() < end) {
      const auto r = conn.read_some(b, 10 * kMs);
      if (r.ok()) got.append(reinterpret_cast<const char*>(b.data()), r.bytes);
    }
    const auto nl = got.find('\n');
    if (nl == std::string::npos) return "";
    std::string l = got.substr(0, nl);
    got.erase(0, nl + 1);
    return l;
  }
};

/// A session started against a hand server (start-up answered by hand).
struct HandRig {
  hal::ManualClock clock;
  HandServer hs;
  hal::TcpClient tcp{clock};
  SessionConfig cfg;
  std::unique_ptr<Session> s;
  bool up() {
    cfg.limits = iiwa_limits();
    cfg.start_wait_ns = 0;
    if (!hs.up()) return false;
    tcp.set_target("127.0.0.1", hs.listener.port());
    s = std::make_unique<Session>(cfg, tcp, clock);
    if (!s->start() || !hs.listener.accept(hs.conn, 500 * kMs).ok()) return false;
    (void)s->poll(0);
    if (hs.line() != "startDirectServoJoints") return false;
    hs.write("done\n");
    Event e = Event::none;
    spin(
        500, [&] { e = s->poll(0); }, [&] { return e != Event::none; });
    (void)s->poll(0);
    if (hs.line() != "getJointsPositions") return false;
    hs.write("0.0_0.35_0.0_-1.22_0.0_1.57_0.0_\n");
    e = Event::none;
    spin(
        500, [&] { e = s->poll(0); }, [&] { return e == Event::configured; });
    return s->session_state() == State::servoing;
  }
  Event target_and_reply(const std::string& reply) {
    clock.advance_ns(40 * kMs);
    hal::JointCommand<7> c;
    c.epoch = s->command_epoch();
    c.q_rad = kHome;
    if (s->send(c) != hal::RobotLinkStatus::ok) return Event::none;
    (void)hs.line();
    hs.write(reply);
    Event e = Event::none;
    spin(
        500, [&] { e = s->poll(0); }, [&] { return e != Event::none; });
    return e;
  }
};
}  // namespace

TEST(KstSession, NakWhileServoingSendsStop) {
  HandRig rig;
  ASSERT_TRUE(rig.up());
  EXPECT_EQ(rig.target_and_reply("0.0_0.35_0.0_-1.22_0.0_1.57_0.0_\n"), Event::measured);
  EXPECT_EQ(rig.target_and_reply("nak\n"), Event::stopped);
  EXPECT_EQ(rig.s->stop_reason(), StopReason::nak);
  EXPECT_EQ(rig.hs.line(), "stopDirectServoJoints");  // the stop went out, no further target
  rig.hs.write("done\n");
  Event e = Event::none;
  spin(
      500, [&] { e = rig.s->poll(0); }, [&] { return e != Event::none; });
  EXPECT_EQ(rig.s->session_state(), State::stopped);
}

TEST(KstSession, JumpingOrNonFiniteOrGarbledMeasurementIsAStop) {
  {
    HandRig rig;
    ASSERT_TRUE(rig.up());
    EXPECT_EQ(rig.target_and_reply("0.0_0.35_0.0_-1.22_0.5_1.57_0.0_\n"), Event::stopped);  // +0.5 rad in 40 ms
    EXPECT_EQ(rig.s->stop_reason(), StopReason::measured_jump);
    EXPECT_EQ(rig.hs.line(), "stopDirectServoJoints");
  }
  {
    HandRig rig;
    ASSERT_TRUE(rig.up());
    EXPECT_EQ(rig.target_and_reply("0.0_0.35_NaN_-1.22_0.0_1.57_0.0_\n"), Event::stopped);
    EXPECT_EQ(rig.s->stop_reason(), StopReason::measured_not_finite);
  }
  {
    HandRig rig;
    ASSERT_TRUE(rig.up());
    EXPECT_EQ(rig.target_and_reply("0.0_0.35_0.0_-1.22_0.0_1.57_\n"), Event::stopped);  // 6 values
    EXPECT_EQ(rig.s->stop_reason(), StopReason::bad_reply);
  }
  {
    HandRig rig;
    ASSERT_TRUE(rig.up());
    EXPECT_EQ(rig.target_and_reply("d0ne\n"), Event::stopped);
    EXPECT_EQ(rig.s->stop_reason(), StopReason::bad_reply);
    EXPECT_EQ(rig.s->last_wire_error(), WireError::garbage);
  }
}

TEST(KstSession, NoAllocationWhileStreaming) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.start_and_configure());
  auto q = kHome;
  // The session alone: the emulator (a test tool) allocates, so it runs outside the count.
  int measured = 0;
  for (int i = 0; i < 200; ++i) {
    q[5] += 1e-3;
    rig.clock.advance_ns(40 * kMs);
    rig.server->poll(rig.clock.now_ns(), 0);
    hal::JointCommand<7> c;
    c.epoch = rig.session->command_epoch();
    c.q_rad = q;
    hal::alloc_count_start();
    const auto st = rig.session->send(c);
    const auto n_send = hal::alloc_count_stop();
    ASSERT_EQ(st, hal::RobotLinkStatus::ok);
    ASSERT_EQ(n_send, 0);
    Event e = Event::none;
    spin(
        500, [&] { rig.server->poll(rig.clock.now_ns(), 0); }, [&] { return true; });
    spin(
        500,
        [&] {
          rig.server->poll(rig.clock.now_ns(), 0);
          hal::alloc_count_start();
          e = rig.session->poll(0);
          const auto n = hal::alloc_count_stop();
          EXPECT_EQ(n, 0);
        },
        [&] { return e != Event::none; });
    measured += e == Event::measured;
  }
  EXPECT_EQ(measured, 200);
}
