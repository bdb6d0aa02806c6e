// hal::start_link, the one start-up of every robot link (boards/sim's
// worlds, sidestep-robot, the cell), against the real drivers and their
// emulators over loopback sockets: each of its outcomes, and the promise
// that it returns on the first commanding cycle with that cycle still open
// (the caller answers it) and never sends a target itself.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>

#include "kuka_fri/emulator/emulator.hpp"
#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/hal/link_start.hpp"
#include "sidestep/hal/udp.hpp"
#include "support/iiwa_limits.hpp"

using namespace sidestep;

namespace {

const hal::Clock& kRealClock = hal::monotonic_clock();
constexpr std::int64_t kMs = 1'000'000;
const std::array<double, 7> kQ0 = {0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0};

bool keep_going(const hal::LinkStart&) { return true; }
/// Give up after 500 ms of the rig's clock.
const hal::LinkStartLimits kHalfSecond{500 * kMs, 100 * kMs};

/// The FRI client on a ManualClock against the controller emulator, in
/// lockstep: the start-up's hook is the robot's time (one send period per
/// message the client took; a message still on its way is waited for).
struct FriRig {
  hal::ManualClock clock;
  hal::UdpLink client_udp{clock};
  hal::UdpLink robot_udp{kRealClock};
  drivers::kuka_fri::ControllerConfig ccfg;
  drivers::kuka_fri::ClientConfig kcfg;
  std::unique_ptr<drivers::kuka_fri::Controller> ctl;
  std::unique_ptr<drivers::kuka_fri::Client> cli;
  int steps = 0;

  FriRig() {
    ccfg.limits = kcfg.limits = test::iiwa_limits();
    ccfg.q0_rad = kQ0;
    ccfg.send_period_ms = 5;
  }
  void open() {
    hal::UdpConfig c;
    c.local_address = c.peer_address = "127.0.0.1";
    ASSERT_TRUE(client_udp.open(c).ok());
    c.peer_port = client_udp.local_port();
    ASSERT_TRUE(robot_udp.open(c).ok());
    ctl = std::make_unique<drivers::kuka_fri::Controller>(ccfg, robot_udp, kRealClock);
    cli = std::make_unique<drivers::kuka_fri::Client>(kcfg, client_udp, clock);
  }
  /// `send`: whether the controller sends at all (false: a silent robot).
  hal::LinkStart start(bool send, const hal::LinkStartLimits& lim = {}) {
    auto sent_at = std::chrono::steady_clock::now();
    return hal::start_link(*cli, clock, lim, [&](const hal::LinkStart& s) {
      if (send && s.waits > 0 && s.last != hal::CycleStatus::cycle) {
        return std::chrono::steady_clock::now() - sent_at < std::chrono::seconds(1);
      }
      if (send && s.waits > 0) (void)ctl->await_answer(100 * kMs);
      clock.advance_ns(ccfg.send_period_ms * kMs);
      if (send) {
        ctl->step(clock.now_ns());
        ++steps;
      }
      sent_at = std::chrono::steady_clock::now();
      return true;
    });
  }
};

TEST(LinkStart, FriReachesCommandingWithTheFirstActiveMessageLeftForTheCaller) {
  FriRig r;
  r.open();
  const hal::LinkStart s = r.start(true);
  ASSERT_EQ(s.result, hal::LinkStartResult::commanding) << hal::to_string(s.result);
  EXPECT_EQ(r.cli->state(), hal::RobotLinkState::commanding);
  EXPECT_EQ(r.cli->session_state(), drivers::kuka_fri::SessionState::commanding_active);
  // The active message waits for the caller: no joint target left yet.
  EXPECT_TRUE(r.cli->answer_pending());
  EXPECT_EQ(r.cli->client_stats().commanded, 0u);
  EXPECT_EQ(r.cli->stats().commands_sent, 0u);
  // Every message before it was a cycle, and each was answered by the client itself.
  EXPECT_EQ(s.cycles, static_cast<std::uint64_t>(r.steps));
  EXPECT_EQ(r.cli->client_stats().answered, s.cycles - 1);
  EXPECT_GE(s.cycles, static_cast<std::uint64_t>(r.ccfg.ready_after + r.ccfg.active_after));
  // The state the caller starts from: the first epoch, at the robot's position.
  hal::RobotState<7> st;
  ASSERT_EQ(r.cli->read_state(st), hal::RobotLinkStatus::ok);
  EXPECT_EQ(st.command_epoch, 1u);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(st.q_rad[i], kQ0[i], 1e-9);
}

TEST(LinkStart, FriSilentControllerIsNoCycleAtTheGiveUpTime) {
  FriRig r;
  r.open();
  const hal::LinkStart s = r.start(false, kHalfSecond);
  EXPECT_EQ(s.result, hal::LinkStartResult::no_cycle);
  EXPECT_EQ(s.cycles, 0u);
  EXPECT_EQ(s.waits, 100u);  // 500 ms of 5 ms steps on the manual clock
  EXPECT_EQ(r.cli->client_stats().answered, 0u);
}

TEST(LinkStart, FriApplicationThatNeverCommandsIsNotCommanding) {
  FriRig r;
  r.ccfg.command = false;  // the robot application monitors only
  r.open();
  const hal::LinkStart s = r.start(true, kHalfSecond);
  EXPECT_EQ(s.result, hal::LinkStartResult::not_commanding);
  EXPECT_GT(s.cycles, 50u);
  EXPECT_EQ(r.cli->client_stats().commanded, 0u);
  EXPECT_NE(r.cli->state(), hal::RobotLinkState::commanding);
}

TEST(LinkStart, TheHookEndsItAsInterrupted) {
  FriRig r;
  r.open();
  int calls = 0;
  const hal::LinkStart s = hal::start_link(*r.cli, r.clock, {}, [&](const hal::LinkStart& so_far) {
    EXPECT_EQ(so_far.waits, static_cast<std::uint64_t>(calls));
    r.clock.advance_ns(5 * kMs);
    return ++calls <= 3;
  });
  EXPECT_EQ(s.result, hal::LinkStartResult::interrupted);
  EXPECT_EQ(s.waits, 3u);
}

TEST(LinkStart, FriBadLimitsCannotStart) {
  FriRig r;
  r.kcfg.limits = {};  // not valid: the client never commands
  r.open();
  const hal::LinkStart s = r.start(true);
  EXPECT_EQ(s.result, hal::LinkStartResult::cannot_start);
  EXPECT_EQ(s.waits, 0u);
  EXPECT_EQ(r.cli->link_stop(), hal::LinkStop::bad_config);
}

/// KST on the real clock, its server emulator on a thread.
struct KstRig {
  drivers::kuka_kst::ServerConfig sc;
  drivers::kuka_kst::SessionConfig kc;
  std::unique_ptr<drivers::kuka_kst::Server> server;
  std::atomic<bool> stop{false};
  std::thread thread;
  hal::TcpClient tcp{kRealClock};
  std::unique_ptr<drivers::kuka_kst::Session> session;

  KstRig() {
    sc.limits = kc.limits = test::iiwa_limits();
    sc.q0_rad = kQ0;
    kc.start_wait_ns = 50 * kMs;
    kc.reply_timeout_ns = 500 * kMs;
  }
  void serve() {
    server = std::make_unique<drivers::kuka_kst::Server>(sc, kRealClock);
    ASSERT_TRUE(server->listen());
    tcp.set_target("127.0.0.1", server->port());
    thread = std::thread([this] { server->run(30'000 * kMs, stop); });
  }
  void make_session() { session = std::make_unique<drivers::kuka_kst::Session>(kc, tcp, kRealClock); }
  ~KstRig() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
};

TEST(LinkStart, KstReachesServoingFromTheMeasuredPositionWithNoTargetSent) {
  KstRig r;
  r.serve();
  r.make_session();
  hal::LinkStartLimits lim;
  lim.cycle_timeout_ns = 2 * r.kc.period_ns;
  const hal::LinkStart s = hal::start_link(*r.session, kRealClock, lim, keep_going);
  ASSERT_EQ(s.result, hal::LinkStartResult::commanding) << hal::to_string(s.result) << " " << r.session->last_error();
  EXPECT_EQ(r.session->session_state(), drivers::kuka_kst::State::servoing);
  EXPECT_EQ(r.session->session_stats().targets_sent, 0u);
  hal::RobotState<7> st;
  (void)r.session->read_state(st);
  EXPECT_EQ(st.command_epoch, 1u);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_NEAR(st.q_rad[i], kQ0[i], 1e-6);
  r.session->stop();
}

TEST(LinkStart, KstRefusedStartUpIsStoppedWithTheRobotsReason) {
  KstRig r;
  r.sc.nak_tool = true;  // the server refuses the tool frame
  r.kc.set_tool = true;
  r.serve();
  r.make_session();
  const hal::LinkStart s = hal::start_link(*r.session, kRealClock, {}, keep_going);
  EXPECT_EQ(s.result, hal::LinkStartResult::stopped);
  EXPECT_EQ(r.session->link_stop(), hal::LinkStop::robot_refused) << r.session->last_error();
  EXPECT_EQ(r.session->session_stats().targets_sent, 0u);
}

TEST(LinkStart, KstNobodyListeningCannotStart) {
  KstRig r;
  // A port that was just free: listen, take the number, close.
  {
    drivers::kuka_kst::Server probe(r.sc, kRealClock);
    ASSERT_TRUE(probe.listen());
    r.tcp.set_target("127.0.0.1", probe.port());
  }
  r.kc.connect_timeout_ns = 200 * kMs;
  r.make_session();
  const hal::LinkStart s = hal::start_link(*r.session, kRealClock, {}, keep_going);
  EXPECT_EQ(s.result, hal::LinkStartResult::cannot_start);
  EXPECT_EQ(r.session->link_stop(), hal::LinkStop::connect_failed);
}

}  // namespace
