// The FRI client against the FRI controller emulator, through real UDP
// sockets on loopback. Most tests run in lockstep: the controller's time is
// a ManualClock moved one send period per cycle, the client answers each
// datagram as it arrives, and the controller waits for that answer before
// the next period; so the session, the quality and every fault are
// deterministic. A test sets the cycle's target before the cycle; the
// client answers the cycle's message with it (as a board's send() would).
// test_kuka_fri_realtime.cpp runs both sides on the real clock.
#include <gtest/gtest.h>

#include <cmath>

#include "kuka_fri/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/udp.hpp"
#include "support/iiwa_limits.hpp"

using namespace sidestep;
using namespace sidestep::drivers::kuka_fri;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;

using test::iiwa_limits;

struct Rig {
  hal::ManualClock clock;  // the client's and the controller's time
  hal::UdpLink client_udp{clock};
  hal::UdpLink robot_udp{kRealClock};  // real clock: the controller waits for answers
  ControllerConfig ccfg;
  ClientConfig kcfg;
  std::unique_ptr<Controller> ctl;
  std::unique_ptr<Client> cli;
  std::int64_t period_ns = 0;
  std::uint64_t answered_seen = 0;

  explicit Rig(std::uint32_t period_ms = 5, Framing framing = Framing::bare, std::uint32_t multiplier = 1) {
    ccfg.framing = kcfg.framing = framing;
    ccfg.send_period_ms = period_ms;
    ccfg.receive_multiplier = multiplier;
    ccfg.limits = kcfg.limits = iiwa_limits();
    ccfg.q0_rad = {0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0};
    ccfg.quality_window = 10;
    period_ns = period_ms * kMs;
  }
  void open() {
    hal::UdpConfig c;
    c.local_address = c.peer_address = "127.0.0.1";
    ASSERT_TRUE(client_udp.open(c).ok());
    c.peer_port = client_udp.local_port();
    ASSERT_TRUE(robot_udp.open(c).ok());
    ctl = std::make_unique<Controller>(ccfg, robot_udp, hal::monotonic_clock());
    cli = std::make_unique<Client>(kcfg, client_udp, clock);
    ASSERT_TRUE(cli->start());
  }
  /// One period: the controller sends; the client takes what arrives
  /// (`answer` false: the client is too busy to read it this period).
  Event cycle(bool answer = true) {
    clock.advance_ns(period_ns);
    ctl->step(clock.now_ns());
    Event last = Event::none;
    if (!answer) return last;
    const auto give_up = hal::monotonic_clock().now_ns() + 20 * kMs;
    // Spin (the client's clock does not move by itself) until a datagram is taken.
    while (hal::monotonic_clock().now_ns() < give_up) {
      const Event e = cli->poll(0);
      if (e != Event::none) {
        last = e;
        break;
      }
    }
    for (Event e; (e = cli->poll(0)) != Event::none;) last = e;  // duplicates, held datagrams
    // The board's turn: the target set before this cycle (target()) answers.
    cli->answer_now();
    // Wait for the answer only if the client sent one (every multiplier-th, never when stopped).
    if (cli->client_stats().answered != answered_seen) (void)ctl->await_answer(5 * kMs);
    answered_seen = cli->client_stats().answered;
    return last;
  }
  /// Cycles until the client is commanding (or `n` cycles).
  bool until_commanding(int n = 100) {
    for (int i = 0; i < n; ++i) {
      (void)cycle();
      if (cli->state() == hal::RobotLinkState::commanding) return true;
    }
    return false;
  }
  hal::RobotLinkStatus target(const std::array<double, 7>& q) {
    hal::JointCommand<7> c;
    c.q_rad = q;
    c.epoch = cli->command_epoch();
    return cli->send(c);
  }
};
}  // namespace

TEST(FriLink, SessionStepsToCommandingAndEchoesEveryCounter) {
  Rig rig;
  rig.open();
  EXPECT_EQ(rig.cli->state(), hal::RobotLinkState::disconnected);
  (void)rig.cycle();
  EXPECT_EQ(rig.cli->session_state(), SessionState::monitoring_wait);
  EXPECT_EQ(rig.cli->state(), hal::RobotLinkState::ready);
  // Before COMMANDING_ACTIVE a target is refused as not ready.
  EXPECT_EQ(rig.target(rig.ccfg.q0_rad), hal::RobotLinkStatus::not_ready);
  ASSERT_TRUE(rig.until_commanding());
  EXPECT_EQ(rig.ctl->session_state(), SessionState::commanding_active);
  // Every answer reflected the message it answered, in time.
  EXPECT_EQ(rig.ctl->stats().late_answers, 0u);
  EXPECT_EQ(rig.ctl->stats().missed, 0u);
  EXPECT_EQ(rig.ctl->stats().answers_on_time, rig.ctl->stats().sent - 1);  // the last one is awaited
  EXPECT_EQ(rig.cli->client_stats().answered, rig.ctl->stats().commands);
  EXPECT_EQ(rig.ctl->quality(), Quality::excellent);
  // The controller timed every answer: sent to received, on its (real) clock.
  EXPECT_GT(rig.ctl->stats().max_round_trip_ns, 0);
  EXPECT_LE(rig.ctl->round_trip_percentile_ns(0.5), rig.ctl->round_trip_percentile_ns(0.99));
  EXPECT_LE(rig.ctl->round_trip_percentile_ns(0.99), rig.ctl->stats().max_round_trip_ns + 10'000);

  // Move joint 1 by 0.1 rad: the robot gets there, never faster than its limit.
  auto q = rig.ccfg.q0_rad;
  q[0] += 0.1;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(rig.target(q), hal::RobotLinkStatus::ok);
    (void)rig.cycle();
  }
  EXPECT_NEAR(rig.ctl->q_rad()[0], q[0], 1e-12);
  EXPECT_LE(rig.ctl->max_step_ratio(), 1.0 + 1e-9);
  EXPECT_EQ(rig.ctl->stats().refused, 0u);
  hal::RobotState<7> st;
  ASSERT_EQ(rig.cli->read_state(st), hal::RobotLinkStatus::ok);
  EXPECT_NEAR(st.q_rad[0], q[0], 1e-12);                            // measured, as the controller reports it
  EXPECT_EQ(rig.cli->read_state(st), hal::RobotLinkStatus::stale);  // nothing new since
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::none);
}

TEST(FriLink, TargetsAreLimitedBeforeTheyLeave) {
  Rig rig(2);
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  const auto lim = rig.kcfg.limits;
  // A far target: every step at most qd_max x period; the robot never refuses.
  auto q = rig.ccfg.q0_rad;
  q[0] = 10.0;  // beyond the limit as well
  int steps = 0;
  double prev = rig.ctl->q_rad()[0];
  double max_step = 0;
  while (steps++ < 3000 && rig.cli->last_commanded()[0] < lim.q_max_rad[0] - lim.margin_rad - 1e-12) {
    ASSERT_EQ(rig.target(q), hal::RobotLinkStatus::ok);
    (void)rig.cycle();
    max_step = std::max(max_step, std::fabs(rig.cli->last_commanded()[0] - prev));
    prev = rig.cli->last_commanded()[0];
  }
  EXPECT_LE(max_step, lim.qd_max_radps[0] * 0.002 + 1e-12);
  EXPECT_GT(max_step, lim.qd_max_radps[0] * 0.002 * 0.999);                           // it does move at the limit
  EXPECT_DOUBLE_EQ(rig.cli->last_commanded()[0], lim.q_max_rad[0] - lim.margin_rad);  // and stops short of it
  EXPECT_GT(rig.cli->client_stats().step_clamped, 100u);
  EXPECT_GT(rig.cli->client_stats().position_clamped, 0u);
  EXPECT_EQ(rig.ctl->stats().refused, 0u);
  EXPECT_LE(rig.ctl->max_step_ratio(), 1.0 + 1e-9);
}

TEST(FriLink, Fri27FramingAndReceiveMultiplier) {
  Rig rig(1, Framing::crc32, 2);
  rig.open();
  ASSERT_TRUE(rig.until_commanding(200));
  const auto sent_before = rig.ctl->stats().sent;
  const auto answered_before = rig.cli->client_stats().answered;
  for (int i = 0; i < 100; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.ctl->stats().sent - sent_before, 100u);
  EXPECT_EQ(rig.cli->client_stats().answered - answered_before, 50u);  // every 2nd
  EXPECT_EQ(rig.ctl->stats().missed, 0u);
  EXPECT_EQ(rig.cli->client_stats().decode_errors, 0u);
  EXPECT_EQ(rig.ctl->stats().decode_errors, 0u);
  // The same client on bare framing refuses 2.7 datagrams, counting them.
  Rig wrong(1, Framing::crc32);
  wrong.kcfg.framing = Framing::bare;
  wrong.open();
  for (int i = 0; i < 5; ++i) (void)wrong.cycle();
  EXPECT_EQ(wrong.cli->client_stats().decode_errors, 5u);
  EXPECT_EQ(wrong.cli->client_stats().answered, 0u);
}

TEST(FriLink, LostReorderedDuplicatedDatagramsAreCountedNotAnswered) {
  Rig rig(5);
  rig.ccfg.quality_window = 32;
  rig.ccfg.loss = 0.02;
  rig.ccfg.duplicate = 0.03;
  rig.ccfg.reorder = 0.02;
  rig.ccfg.late = 0.01;
  rig.ccfg.seed = 11;
  rig.open();
  ASSERT_TRUE(rig.until_commanding(200));
  for (int i = 0; i < 400; ++i) {
    ASSERT_EQ(rig.target(rig.ccfg.q0_rad), hal::RobotLinkStatus::ok) << i;
    (void)rig.cycle();
  }
  const auto& cs = rig.cli->client_stats();
  const auto& es = rig.ctl->stats();
  EXPECT_GT(es.lost, 0u);
  EXPECT_GT(es.duplicated, 0u);
  EXPECT_GT(es.reordered, 0u);
  EXPECT_GT(es.delayed, 0u);
  // A duplicate and the older of a reordered pair are dropped, never answered.
  EXPECT_GE(cs.out_of_order, es.duplicated);
  EXPECT_EQ(cs.answered, cs.monitoring);
  EXPECT_GT(cs.sequence_gaps, 0u);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::none);
  EXPECT_EQ(rig.ctl->session_state(), SessionState::commanding_active);
}

TEST(FriLink, LinkLostStopsAnswering) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  rig.ctl->set_silent(true);
  Event e = Event::none;
  for (int i = 0; i < 30 && e != Event::stopped; ++i) {
    rig.clock.advance_ns(5 * kMs);
    e = rig.cli->poll(0);
  }
  EXPECT_EQ(e, Event::stopped);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::link_lost);
  EXPECT_EQ(rig.cli->state(), hal::RobotLinkState::faulted);
  EXPECT_GE(rig.clock.now_ns(), 100 * kMs);
  // The link comes back: the client does not answer (the robot's watchdog stops it).
  rig.ctl->set_silent(false);
  const auto answered = rig.cli->client_stats().answered;
  for (int i = 0; i < 20; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.cli->client_stats().answered, answered);
  EXPECT_EQ(rig.ctl->session_state(), SessionState::monitoring_ready);  // the controller dropped the session
  EXPECT_EQ(rig.target(rig.ccfg.q0_rad), hal::RobotLinkStatus::not_ready);
}

TEST(FriLink, SessionDroppedByQualityIsAStop) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  // The client misses three periods: quality falls below GOOD, the
  // controller drops to MONITORING_READY, the client latches.
  for (int i = 0; i < 3; ++i) (void)rig.cycle(false);
  for (int i = 0; i < 3; ++i) (void)rig.cycle();
  EXPECT_LT(rig.ctl->quality(), Quality::good);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::session_dropped);
  EXPECT_GE(rig.ctl->stats().drops, 1u);
}

TEST(FriLink, QualityRatesTheLastWindowOfAnswers) {
  // A 100-answer window: 10 missed (10 %) keep GOOD and the session; once
  // 100 answers came since, they have left the window (EXCELLENT); 11
  // missed drop the session.
  Rig rig;
  rig.ccfg.quality_window = 100;
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  for (int i = 0; i < 10; ++i) (void)rig.cycle(false);
  for (int i = 0; i < 3; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.ctl->quality(), Quality::good);
  EXPECT_EQ(rig.ctl->session_state(), SessionState::commanding_active);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::none);
  for (int i = 0; i < 97; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.ctl->quality(), Quality::good);  // one miss is still in the window
  (void)rig.cycle();
  EXPECT_EQ(rig.ctl->quality(), Quality::excellent);
  EXPECT_EQ(rig.ctl->stats().missed, 10u);
  for (int i = 0; i < 11; ++i) (void)rig.cycle(false);
  for (int i = 0; i < 3; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.ctl->quality(), Quality::fair);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::session_dropped);
}

TEST(FriLink, NonFiniteCommandIsAStop) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  auto q = rig.ccfg.q0_rad;
  q[4] = std::nan("");
  EXPECT_EQ(rig.target(q), hal::RobotLinkStatus::rejected);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::not_finite_command);
  EXPECT_EQ(rig.cli->stats().commands_rejected, 1u);
  const auto answered = rig.cli->client_stats().answered;
  for (int i = 0; i < 5; ++i) (void)rig.cycle();
  EXPECT_EQ(rig.cli->client_stats().answered, answered);  // nothing more leaves
}

TEST(FriLink, MeasuredJumpIsAStop) {
  Rig rig;
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  rig.ctl->inject_jump(2, 0.2);  // 0.2 rad in 5 ms: 40 rad/s on joint 3
  Event e = Event::none;
  for (int i = 0; i < 3 && e != Event::stopped; ++i) e = rig.cycle();
  EXPECT_EQ(e, Event::stopped);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::measured_jump);
  // reset(): the client answers again, as a new session.
  rig.cli->reset();
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::none);
}

TEST(FriLink, NoAllocationWhileStreaming) {
  Rig rig(1);
  rig.open();
  ASSERT_TRUE(rig.until_commanding());
  auto q = rig.ccfg.q0_rad;
  hal::alloc_count_start();
  for (int i = 0; i < 300; ++i) {
    q[1] += 1e-4;
    (void)rig.target(q);
    (void)rig.cycle();
  }
  const auto n = hal::alloc_count_stop();
  EXPECT_EQ(n, 0);
  EXPECT_EQ(rig.cli->stop_reason(), StopReason::none);
  EXPECT_GE(rig.cli->client_stats().commanded, 300u);
}
