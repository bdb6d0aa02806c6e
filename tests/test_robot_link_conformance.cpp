// One conformance suite for every robot link behind hal::RobotLink: the
// simulated iiwa in process, KST DirectServo over its server emulator (TCP),
// FRI 1.x (bare) and FRI 2.7 (CRC-32 framing) over the controller emulator
// (UDP). Each runs the real driver against the robot's side over loopback,
// in lockstep (boards/sim's RobotWorld), and is held to the same promises:
// the lifecycle, who clocks the cycle, refusals counted and never sent,
// motion only by commands of the current epoch, and re-entry into command
// mode from the measured position, never a stale target.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "robot_links.hpp"
#include "sidestep/core/robot_model.hpp"
#include "sidestep/hal/joint_target.hpp"

namespace {

using namespace sidestep;
using sim::RobotLinkKind;

struct DirectLink {
  static constexpr RobotLinkKind kind = RobotLinkKind::direct;
  static constexpr bool crc32 = false;
  static constexpr double dt = 0.004;
  static constexpr hal::CycleClock clock = hal::CycleClock::host;
  static constexpr bool can_drop = true;
};
struct KstLink {
  static constexpr RobotLinkKind kind = RobotLinkKind::kst;
  static constexpr bool crc32 = false;
  static constexpr double dt = 0.040;
  static constexpr hal::CycleClock clock = hal::CycleClock::host;
  static constexpr bool can_drop = false;  // the server emulator has no own stop
};
struct Fri1Link {
  static constexpr RobotLinkKind kind = RobotLinkKind::fri;
  static constexpr bool crc32 = false;
  static constexpr double dt = 0.005;
  static constexpr hal::CycleClock clock = hal::CycleClock::robot;
  static constexpr bool can_drop = true;
};
struct Fri27Link {
  static constexpr RobotLinkKind kind = RobotLinkKind::fri;
  static constexpr bool crc32 = true;
  static constexpr double dt = 0.001;
  static constexpr hal::CycleClock clock = hal::CycleClock::robot;
  static constexpr bool can_drop = true;
};

template <typename L>
class RobotLinkConformance : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none);
    q0_ << 0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0;
    world_ = sim::make_robot_world(L::kind, model_, q0_, L::dt, L::crc32);
    ASSERT_TRUE(world_);
    const std::string err = world_->start();
    ASSERT_EQ(err, "");
  }
  hal::RobotLink<7>& link() { return world_->link(); }
  /// One robot cycle: the state, the command (if any), the robot moves.
  hal::RobotLinkStatus cycle(const hal::JointCommand<7>* cmd) {
    hal::RobotLinkStatus st = hal::RobotLinkStatus::ok;
    if (cmd != nullptr) st = link().send(*cmd);
    t_ns_ += std::llround(L::dt * 1e9);
    world_->advance(t_ns_, L::dt);
    return st;
  }
  hal::RobotState<7> state() {
    hal::RobotState<7> s;
    (void)link().read_state(s);
    return s;
  }
  /// `n` cycles at joint speed `qd1` on joint 1 through the integrator.
  void move(int n, double qd1) {
    for (int k = 0; k < n; ++k) {
      const hal::RobotState<7> s = state();
      std::array<double, 7> qd{};
      qd[0] = qd1;
      hal::JointCommand<7> c;
      ASSERT_NE(integrate_.next(s, qd, link().period_ns(), c), hal::JointTargetIntegrator<7>::Step::refused);
      ASSERT_EQ(cycle(&c), hal::RobotLinkStatus::ok) << "cycle " << k;
    }
  }
  double q1() const { return world_->q_true()[0]; }

  RobotModel<double, 7> model_;
  VecN<double, 7> q0_;
  std::unique_ptr<sim::RobotWorld> world_;
  hal::JointTargetIntegrator<7> integrate_;
  std::int64_t t_ns_ = 0;
};

using Links = ::testing::Types<DirectLink, KstLink, Fri1Link, Fri27Link>;
TYPED_TEST_SUITE(RobotLinkConformance, Links);

TYPED_TEST(RobotLinkConformance, StartsIntoCommandingInTheFirstEpochAndSaysWhoClocks) {
  auto& l = this->link();
  EXPECT_EQ(l.state(), hal::RobotLinkState::commanding);
  EXPECT_EQ(l.link_stop(), hal::LinkStop::none);
  EXPECT_EQ(l.cycle_clock(), TypeParam::clock);
  EXPECT_EQ(l.period_ns(), std::llround(TypeParam::dt * 1e9));
  EXPECT_EQ(this->state().command_epoch, 1u);
  EXPECT_EQ(l.stats().epochs, 1u);
  // Host-clocked: a cycle whenever the board's loop asks (this clock
  // cannot wait); robot-clocked: no cycle without the robot's datagram.
  EXPECT_EQ(l.wait_cycle(0),
            TypeParam::clock == hal::CycleClock::host ? hal::CycleStatus::cycle : hal::CycleStatus::timeout);
}

TYPED_TEST(RobotLinkConformance, MovesByCommandsOfTheCurrentEpoch) {
  const double before = this->q1();
  this->move(25, 0.2);
  const double moved = this->q1() - before;
  // 25 periods at 0.2 rad/s, less what the robot's side still trails.
  EXPECT_GT(moved, 0.2 * 23 * TypeParam::dt) << moved;
  EXPECT_LT(moved, 0.2 * 25 * TypeParam::dt + 1e-9) << moved;
  EXPECT_EQ(this->link().stats().stale_targets, 0u);
}

TYPED_TEST(RobotLinkConformance, AStaleEpochIsRefusedCountedAndTheRobotHolds) {
  const hal::RobotState<7> s = this->state();
  hal::JointCommand<7> c;
  c.q_rad = s.q_rad;
  c.q_rad[0] += 0.01;
  c.epoch = s.command_epoch + 1;  // not the link's
  const double before = this->q1();
  EXPECT_EQ(this->cycle(&c), hal::RobotLinkStatus::stale_target);
  c.epoch = 0;
  EXPECT_EQ(this->cycle(&c), hal::RobotLinkStatus::stale_target);
  for (int k = 0; k < 3; ++k) (void)this->cycle(nullptr);
  EXPECT_EQ(this->link().stats().stale_targets, 2u);
  EXPECT_NEAR(this->q1(), before, 1e-12);
  EXPECT_EQ(this->link().state(), hal::RobotLinkState::commanding);  // refused, not a fault
}

TYPED_TEST(RobotLinkConformance, NonFiniteIsRefusedCountedAndNeverMoves) {
  const hal::RobotState<7> s = this->state();
  hal::JointCommand<7> c;
  c.q_rad = s.q_rad;
  c.epoch = s.command_epoch;
  c.q_rad[3] = std::numeric_limits<double>::quiet_NaN();
  const double before = this->q1();
  EXPECT_EQ(this->cycle(&c), hal::RobotLinkStatus::rejected);
  for (int k = 0; k < 3; ++k) (void)this->cycle(nullptr);
  EXPECT_GE(this->link().stats().commands_rejected, 1u);
  EXPECT_NEAR(this->q1(), before, 1e-12);
  for (int j = 0; j < 7; ++j) EXPECT_TRUE(std::isfinite(this->world_->q_true()[j]));
}

TYPED_TEST(RobotLinkConformance, StopEndsCommandingAndSendIsRefused) {
  this->move(5, 0.1);
  auto& l = this->link();
  l.stop();
  (void)this->cycle(nullptr);
  EXPECT_EQ(l.link_stop(), hal::LinkStop::requested);
  EXPECT_NE(l.state(), hal::RobotLinkState::commanding);
  const hal::RobotState<7> s = this->state();
  hal::JointCommand<7> c;
  c.q_rad = s.q_rad;
  c.q_rad[0] += 0.01;
  c.epoch = s.command_epoch;
  const double before = this->q1();
  EXPECT_NE(this->cycle(&c), hal::RobotLinkStatus::ok);
  for (int k = 0; k < 3; ++k) (void)this->cycle(nullptr);
  EXPECT_NEAR(this->q1(), before, 2e-3);  // at most what was in flight when it stopped
  EXPECT_EQ(l.wait_cycle(0), hal::CycleStatus::stopped);
}

// The re-entry: the board's old target (epoch 1, far from where the robot
// is after it moved) is refused; the integrator starts the new epoch from
// the measured position, so the first command is one period's step from it.
TYPED_TEST(RobotLinkConformance, ReEntryAfterAStopNeverResumesAStaleTarget) {
  this->move(20, 0.3);
  hal::RobotState<7> s = this->state();
  hal::JointCommand<7> stale;
  stale.q_rad = s.q_rad;
  stale.q_rad[0] -= 0.05;  // where an old plan wanted the robot
  stale.epoch = s.command_epoch;
  this->link().stop();
  (void)this->cycle(nullptr);
  ASSERT_EQ(this->world_->restart(), "");
  s = this->state();
  EXPECT_EQ(s.command_epoch, 2u);
  EXPECT_EQ(this->link().stats().epochs, 2u);
  const double at = this->q1();
  EXPECT_EQ(this->cycle(&stale), hal::RobotLinkStatus::stale_target);
  (void)this->cycle(nullptr);
  EXPECT_NEAR(this->q1(), at, 1e-9);
  s = this->state();
  std::array<double, 7> qd{};
  qd[0] = 0.3;
  hal::JointCommand<7> c;
  EXPECT_EQ(this->integrate_.next(s, qd, this->link().period_ns(), c), hal::JointTargetIntegrator<7>::Step::seeded);
  EXPECT_NEAR(c.q_rad[0], s.q_rad[0] + 0.3 * TypeParam::dt, 1e-12);
  EXPECT_EQ(this->cycle(&c), hal::RobotLinkStatus::ok);
  this->move(5, 0.3);
  EXPECT_GT(this->q1(), at);
}

// The robot leaves command mode by itself (FRI: the controller drops the
// session): the link stops, and after the restart the same re-entry rule.
TYPED_TEST(RobotLinkConformance, ADropByTheRobotIsAStopAndReEntryHolds) {
  if (!TypeParam::can_drop) GTEST_SKIP() << "this emulator cannot leave command mode by itself";
  this->move(10, 0.2);
  ASSERT_TRUE(this->world_->drop_commanding());
  for (int k = 0; k < 3; ++k) (void)this->cycle(nullptr);
  EXPECT_NE(this->link().state(), hal::RobotLinkState::commanding);
  EXPECT_NE(this->link().link_stop(), hal::LinkStop::none);
  ASSERT_EQ(this->world_->restart(), "");
  const hal::RobotState<7> s = this->state();
  EXPECT_EQ(s.command_epoch, 2u);
  hal::JointCommand<7> old;
  old.q_rad = s.q_rad;
  old.q_rad[0] += 0.05;
  old.epoch = 1;
  const double at = this->q1();
  EXPECT_EQ(this->cycle(&old), hal::RobotLinkStatus::stale_target);
  (void)this->cycle(nullptr);
  EXPECT_NEAR(this->q1(), at, 1e-9);
}

}  // namespace
