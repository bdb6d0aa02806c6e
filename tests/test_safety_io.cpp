// The safety controller's word (core/safety_io.hpp) by itself and inside
// the cell (core/cell.hpp): active-low stop bits, the link as part of the
// word (no data, stale, heartbeat lost, not Operational), the acknowledge
// button's rising edge only on a fresh link, the reduced-speed cap, and the
// latched restart that takes the button's word only when every cause is gone.
#include <gtest/gtest.h>

#include "sidestep/core/sidestep.hpp"

namespace {

constexpr std::int64_t kMs = 1'000'000;
using sidestep::SafetyIoInput;
using sidestep::SafetyLinkFault;
using sidestep::StopReason;
using V = sidestep::Vec3<double>;

SafetyIoInput clear_word() {
  SafetyIoInput in;
  in.configured = true;
  in.received = true;
  in.age_ns = 5 * kMs;
  in.heartbeat_alive = true;
  in.operational = true;
  in.emergency_stop_ok = true;
  in.protective_stop_ok = true;
  return in;
}

TEST(SafetyIo, WithoutASafetyControllerItSaysNothing) {
  sidestep::SafetyIoMonitor<double> m;
  const auto v = m.update(SafetyIoInput{});
  EXPECT_EQ(v.stop, StopReason::none);
  EXPECT_TRUE(v.fresh);
  EXPECT_EQ(v.speed_limit, 1.0);
}

TEST(SafetyIo, TheStopBitsAreActiveLowAndTheEmergencyStopComesFirst) {
  sidestep::SafetyIoMonitor<double> m;
  SafetyIoInput in = clear_word();
  EXPECT_EQ(m.update(in).stop, StopReason::none);
  in.protective_stop_ok = false;
  EXPECT_EQ(m.update(in).stop, StopReason::safety_stop);
  in.emergency_stop_ok = false;
  EXPECT_EQ(m.update(in).stop, StopReason::emergency_stop);
  in.protective_stop_ok = true;
  EXPECT_EQ(m.update(in).stop, StopReason::emergency_stop);
  // A word of all zeros (the gateway's process data after a cable break) is a stop.
  SafetyIoInput zero = clear_word();
  zero.emergency_stop_ok = zero.protective_stop_ok = false;
  EXPECT_NE(m.update(zero).stop, StopReason::none);
  sidestep::SafetyIoMonitor<float> f;  // the float build decides the same
  EXPECT_EQ(f.update(zero).stop, StopReason::emergency_stop);
  EXPECT_EQ(f.update(clear_word()).speed_limit, 1.0F);
}

TEST(SafetyIo, AnUnknownWordIsAStopWhateverItsLastBitsSaid) {
  sidestep::SafetyIoConfig<double> cfg;
  cfg.max_age_ns = 50 * kMs;
  sidestep::SafetyIoMonitor<double> m(cfg);
  const auto expect = [&](SafetyIoInput in, SafetyLinkFault f) {
    const auto v = m.update(in);
    EXPECT_EQ(v.stop, StopReason::safety_link) << to_string(f);
    EXPECT_EQ(v.link, f);
    EXPECT_FALSE(v.fresh);
  };
  SafetyIoInput in = clear_word();
  in.received = false;
  expect(in, SafetyLinkFault::no_data);
  in = clear_word();
  in.age_ns = 50 * kMs + 1;
  expect(in, SafetyLinkFault::stale);
  in.age_ns = -1;  // a time from the future is not fresh either
  expect(in, SafetyLinkFault::stale);
  in = clear_word();
  in.heartbeat_alive = false;
  expect(in, SafetyLinkFault::heartbeat_lost);
  in = clear_word();
  in.operational = false;
  expect(in, SafetyLinkFault::not_operational);
  in = clear_word();
  in.age_ns = 50 * kMs;  // at the limit it is still fresh
  EXPECT_EQ(m.update(in).stop, StopReason::none);
}

TEST(SafetyIo, TheAcknowledgeButtonCountsOnlyOnAFreshRisingEdge) {
  sidestep::SafetyIoMonitor<double> m;
  SafetyIoInput in = clear_word();
  in.acknowledge = true;  // held at the start: not an edge
  EXPECT_FALSE(m.update(in).acknowledged);
  EXPECT_FALSE(m.update(in).acknowledged);
  in.acknowledge = false;
  EXPECT_FALSE(m.update(in).acknowledged);
  in.acknowledge = true;
  EXPECT_TRUE(m.update(in).acknowledged);
  EXPECT_FALSE(m.update(in).acknowledged);  // held: once
  // Low, then the link goes away and comes back with the button high: the
  // level before it is unknown, so it is no edge.
  in.acknowledge = false;
  EXPECT_FALSE(m.update(in).acknowledged);
  SafetyIoInput lost = in;
  lost.heartbeat_alive = false;
  lost.acknowledge = true;
  EXPECT_FALSE(m.update(lost).acknowledged);
  in.acknowledge = true;
  EXPECT_FALSE(m.update(in).acknowledged);
  in.acknowledge = false;
  EXPECT_FALSE(m.update(in).acknowledged);
  in.acknowledge = true;
  EXPECT_TRUE(m.update(in).acknowledged);
}

TEST(SafetyIo, TheConfigurationIsChecked) {
  sidestep::SafetyIoConfig<double> c;
  EXPECT_TRUE(validate(c).ok());
  c.max_age_ns = 0;
  EXPECT_EQ(validate(c).field, sidestep::CellField::safety_io_age);
  c = {};
  c.reduced_speed_ratio = 1.5;
  EXPECT_EQ(validate(c).field, sidestep::CellField::safety_io_reduced_speed);
  c.reduced_speed_ratio = 0.0;
  EXPECT_EQ(validate(c).field, sidestep::CellField::safety_io_reduced_speed);
  sidestep::CellConfig<double> cell;
  cell.safety.max_age_ns = -5;
  EXPECT_EQ(validate(cell).field, sidestep::CellField::safety_io_age);
}

// The cell at 100 Hz on one CA segment, latched as the cell program runs it.
struct Rig {
  sidestep::RobotModel<double, 7> robot =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::CellConfig<double> cfg{};
  sidestep::Path<double, 16> path{};
  sidestep::CellController<double, 7, 16> cell{};
  sidestep::CellInput<double, 7> in{};
  sidestep::CellOutput<double, 7> out{};
  sidestep::ObstacleSet<double> nobody{};

  Rig() {
    in.q_rad << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
    in.dt_ns = 10 * kMs;
    in.safety = clear_word();
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(robot.chain, in.q_rad, kin);
    EXPECT_EQ(path.push({kin.tcp.p, kin.tcp.p + V(0, 0.3, 0), 0.1, true}), sidestep::PathStatus::ok);
    cfg.latch_stops = true;
    EXPECT_TRUE(cell.make(robot, sidestep::AvoidanceParams<double>{}, cfg, path).ok());
  }
  void step(int cycles = 1) {
    for (int k = 0; k < cycles; ++k) {
      in.report = sidestep::SensorReport::empty;
      ASSERT_EQ(cell.step(in, nobody, out), sidestep::StepStatus::ok);
      in.t_ns += in.dt_ns;
    }
  }
  void press_acknowledge() {
    in.safety.acknowledge = true;
    step();
    in.safety.acknowledge = false;
  }
};

TEST(SafetyIoCell, ItStartsOnlyOnceTheSafetyControllersWordIsKnownAndClear) {
  Rig rig;
  rig.in.safety.received = false;
  rig.step(50);
  EXPECT_EQ(rig.out.override_ratio, 0.0);
  EXPECT_EQ(rig.cell.latched(), StopReason::awaiting_inputs);
  EXPECT_EQ(rig.out.stop_reason, StopReason::awaiting_inputs);  // the latch reports what it waits for
  EXPECT_EQ(rig.out.safety.stop, StopReason::safety_link);      // and the verdict why
  EXPECT_EQ(rig.out.safety.link, SafetyLinkFault::no_data);
  rig.in.safety.received = true;
  rig.in.safety.protective_stop_ok = false;  // known, but a stop
  rig.step(20);
  EXPECT_EQ(rig.out.override_ratio, 0.0);
  EXPECT_EQ(rig.cell.latched(), StopReason::awaiting_inputs);
  rig.in.safety.protective_stop_ok = true;
  rig.step();
  EXPECT_EQ(rig.cell.latched(), StopReason::none);
  EXPECT_GT(rig.out.override_ratio, 0.0);
}

TEST(SafetyIoCell, AStopBitRampsInTheCycleThatSeesItAndTheButtonRestartsOnlyWhenEveryCauseIsGone) {
  Rig rig;
  rig.step(40);
  ASSERT_EQ(rig.out.override_ratio, 1.0);
  ASSERT_GT(rig.out.qd_cmd.norm(), 0.0);
  rig.in.safety.protective_stop_ok = false;
  rig.step();
  EXPECT_EQ(rig.out.stop_reason, StopReason::safety_stop);
  EXPECT_EQ(rig.out.mode, sidestep::CellMode::stopped);
  EXPECT_LT(rig.out.override_ratio, 1.0);
  rig.step(30);
  EXPECT_EQ(rig.out.override_ratio, 0.0);
  // The button while the bit is still 0: refused.
  rig.press_acknowledge();
  EXPECT_TRUE(rig.out.safety.acknowledged);
  EXPECT_EQ(rig.out.safety_ack, sidestep::RestartAck::cause_present);
  // The bit clears: the cell holds, latched, until the button.
  rig.in.safety.protective_stop_ok = true;
  rig.step(30);
  EXPECT_EQ(rig.out.override_ratio, 0.0);
  EXPECT_EQ(rig.cell.latched(), StopReason::safety_stop);
  // While the link is lost the button is not heard at all.
  rig.in.safety.heartbeat_alive = false;
  rig.press_acknowledge();
  EXPECT_FALSE(rig.out.safety.acknowledged);
  EXPECT_EQ(rig.out.stop_reason, StopReason::safety_stop);  // latched first: the reason stays the first one
  rig.in.safety.heartbeat_alive = true;
  rig.step();
  EXPECT_EQ(rig.cell.latched(), StopReason::safety_stop);
  rig.press_acknowledge();
  EXPECT_EQ(rig.out.safety_ack, sidestep::RestartAck::restarted);
  EXPECT_EQ(rig.cell.latched(), StopReason::none);
  rig.step(30);
  EXPECT_EQ(rig.out.override_ratio, 1.0);
}

TEST(SafetyIoCell, AStaleWordStopsInTheCycleItIsStaleAndTheEmergencyStopIsReportedFirst) {
  Rig rig;
  rig.step(40);
  rig.in.safety.age_ns = rig.cfg.safety.max_age_ns + 1;
  rig.step();
  EXPECT_EQ(rig.out.stop_reason, StopReason::safety_link);
  EXPECT_EQ(rig.out.safety.link, SafetyLinkFault::stale);
  EXPECT_LT(rig.out.override_ratio, 1.0);
  Rig e;
  e.step(40);
  e.in.safety.emergency_stop_ok = false;
  e.in.stop_request = StopReason::requested;  // a signal in the same cycle
  e.step();
  EXPECT_EQ(e.out.stop_reason, StopReason::emergency_stop);
}

TEST(SafetyIoCell, ReducedSpeedCapsTheOverrideAtTheRampsRateAndLiftsTheSameWay) {
  Rig rig;
  rig.step(40);
  ASSERT_EQ(rig.out.override_ratio, 1.0);
  rig.in.safety.reduced_speed = true;
  double prev = 1.0;
  for (int k = 0; k < 40; ++k) {
    rig.step();
    ASSERT_GE(rig.out.override_ratio, 0.25 - 1e-12);
    ASSERT_LE(prev - rig.out.override_ratio, 0.05 + 1e-12);  // 10 ms of the 0.2 s ramp
    prev = rig.out.override_ratio;
  }
  EXPECT_DOUBLE_EQ(rig.out.override_ratio, 0.25);
  EXPECT_EQ(rig.out.stop_reason, StopReason::none);  // slower, not stopped
  rig.in.safety.reduced_speed = false;
  rig.step(20);
  EXPECT_EQ(rig.out.override_ratio, 1.0);
}

}  // namespace
