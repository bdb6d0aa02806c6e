// The cell's logic (core/cell.hpp): the person policy (unknown is not
// empty), the stops and their ramp, the guard on working segments, the
// goal hold, and the configuration check. The law underneath is tested in
// test_control_law.cpp; here the cell must give the law's own command when
// nothing else applies.
#include <gtest/gtest.h>

#include <cstring>

#include "sidestep/core/sidestep.hpp"

namespace {

using V = Eigen::Vector3d;
using Q = sidestep::VecN<double, 7>;
using Cell = sidestep::CellController<double, 7, 16>;
constexpr std::int64_t kMs = 1'000'000;

struct Rig {
  sidestep::RobotModel<double, 7> robot =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none);
  sidestep::AvoidanceParams<double> params{};
  sidestep::CellConfig<double> cfg{};
  sidestep::Path<double, 16> path{};
  Cell cell{};
  sidestep::CellInput<double, 7> in{};
  sidestep::CellOutput<double, 7> out{};
  sidestep::ObstacleSet<double> person{};
  V tcp;

  explicit Rig(bool ca_segment = true) {
    in.q_rad << 0.0, 0.6, 0.0, -1.2, 0.0, 1.0, 0.0;
    in.dt_ns = 10 * kMs;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(robot.chain, in.q_rad, kin);
    tcp = kin.tcp.p;
    EXPECT_EQ(path.push({tcp, tcp + V(0, 0.3, 0), 0.1, ca_segment}), sidestep::PathStatus::ok);
    // A forearm-sized capsule 0.3 m beside the TCP.
    EXPECT_TRUE(person.push({tcp + V(-0.3, 0.0, 0.3), tcp + V(0.3, 0.0, 0.3), 0.05}));
  }
  bool make() { return cell.make(robot, params, cfg, path).ok(); }
  sidestep::StepStatus step(sidestep::SensorReport r) {
    in.report = r;
    const auto st = cell.step(in, person, out);
    in.t_ns += in.dt_ns;
    return st;
  }
};

TEST(Cell, WithNothingElseToDoItCommandsWhatTheLawCommands) {
  Rig rig;
  ASSERT_TRUE(rig.make());
  sidestep::ControllerModel<double, 7> cm;
  ASSERT_TRUE((sidestep::ControllerModel<double, 7>::make(rig.robot, rig.params, cm).ok()));
  sidestep::ControllerState<double> st;
  sidestep::ControllerData<double, 7> data;
  sidestep::StepOutput<double, 7> law;
  sidestep::GoalPoint<double> goal;
  sidestep::KinematicsData<double, 7> k0;
  sidestep::forward_kinematics(rig.robot.chain, rig.in.q_rad, k0);  // the cell's goal orientation
  // The goal as the cell drives it with nothing to hold it: full rate, its
  // acceleration bound, its velocity over the coming cycle fed forward.
  sidestep::GoalDrive<double> drive;
  drive.accel_mps2 = rig.cfg.goal.accel_mps2;
  for (int k = 0; k < 50; ++k) {
    sidestep::StepInput<double, 7> si;
    si.t_ns = rig.in.t_ns;
    si.dt_ns = rig.in.dt_ns;
    si.q_rad = rig.in.q_rad;
    si.goal_m = sidestep::goal_position(rig.path, goal);
    si.goal_R = k0.tcp.R;
    si.goal_velocity_mps = sidestep::goal_velocity(rig.path, goal, 0.01, drive);
    ASSERT_EQ(sidestep::control_step(cm, st, data, si, rig.person, law), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    // Bit for bit (the claim), hence memcmp and not a value comparison.
    // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
    ASSERT_EQ(0, std::memcmp(law.qd_cmd.data(), rig.out.qd_target.data(), sizeof(double) * 7)) << "cycle " << k;
    // The shaper passes the law's command unchanged while it is within the
    // robot's acceleration and jerk bounds.
    if (!rig.out.shaped) {
      // NOLINTNEXTLINE(bugprone-suspicious-memory-comparison)
      ASSERT_EQ(0, std::memcmp(rig.out.qd_target.data(), rig.out.qd_cmd.data(), sizeof(double) * 7)) << "cycle " << k;
    }
    ASSERT_EQ(rig.out.mode, sidestep::CellMode::avoid);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
    sidestep::advance_goal(rig.path, 0.01, drive, goal);
    rig.in.q_rad += law.qd_cmd * 0.01;
  }
}

namespace {
/// Runs the rig (nobody near: the person capsule far away) for `seconds`,
/// integrating the command; returns the largest TCP excursion past the
/// path's end along +y, and calls `each` every cycle.
template <typename F>
double run_to_the_end(Rig& rig, double seconds, F each) {
  rig.person.clear();
  EXPECT_TRUE(rig.person.push({rig.tcp + V(3, 0, 0), rig.tcp + V(3, 0.1, 0), 0.05}));
  const V end = rig.path[rig.path.size() - 1].end_m;
  double past = -1;
  for (int k = 0; k < static_cast<int>(seconds * 100); ++k) {
    EXPECT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    rig.in.q_rad += rig.out.qd_cmd * 0.01;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(rig.robot.chain, rig.in.q_rad, kin);
    if (rig.cell.goal().finished) past = std::max(past, (kin.tcp.p - end).y());
    each(kin.tcp.p);
  }
  return past;
}
}  // namespace

TEST(Cell, TheGoalBrakesToThePathsEndAndTheTcpStopsThere) {
  // 0.3 m along +y at 0.1 m/s. With the defaults the TCP ends within
  // 0.5 mm past the end; with the paper's goal and law (no feed-forward, an
  // unbounded integral, a goal that stops dead) a PI tracking a ramp
  // overshoots by about v / (e sqrt(K_i)): some 18 mm here.
  Rig rig;
  ASSERT_TRUE(rig.make());
  double last_speed = 0, worst_change = 0;
  const double past = run_to_the_end(rig, 6.0, [&](const V&) {
    worst_change = std::max(worst_change, std::abs(rig.cell.goal().speed_mps - last_speed));
    last_speed = rig.cell.goal().speed_mps;
  });
  EXPECT_TRUE(rig.cell.goal().finished);
  EXPECT_LT(past, 0.0005);
  EXPECT_GE(past, 0.0);
  EXPECT_LE(worst_change, rig.cfg.goal.accel_mps2 * 0.01 * (1 + 1e-9));  // the goal's speed is rate limited

  Rig paper;
  paper.params.k_ff = 0;
  paper.params.i_band_m = 1e9;
  paper.params.approach_a_mps2 = 0;
  paper.cfg.goal.accel_mps2 = 0;
  ASSERT_TRUE(paper.make());
  const double paper_past = run_to_the_end(paper, 6.0, [](const V&) {});
  EXPECT_GT(paper_past, 0.010);
}

TEST(Cell, TheGoalWaitsBeforeAWorkingSegmentUntilTheTcpIsThere) {
  // A 1 cm CA segment, then a CA-off (working) one. The robot starts 6 cm
  // off the path: the goal waits at the boundary until the TCP is within
  // working_entry_m, so the working segment begins on the path. Without the
  // wait (working_entry_m = 0) the goal enters with the TCP still off.
  auto entry_error = [](double working_entry_m) {
    Rig rig;
    rig.path = {};
    EXPECT_EQ(rig.path.push({rig.tcp, rig.tcp + V(0, 0.01, 0), 0.1, true}), sidestep::PathStatus::ok);
    EXPECT_EQ(rig.path.push({rig.tcp + V(0, 0.01, 0), rig.tcp + V(0, 0.2, 0), 0.05, false}), sidestep::PathStatus::ok);
    rig.in.q_rad[0] += 0.09;  // about 6 cm off, sideways
    rig.cfg.goal.working_entry_m = working_entry_m;
    EXPECT_TRUE(rig.make());
    double at_entry = -1;
    (void)run_to_the_end(rig, 1.5, [&](const V& tcp) {
      if (at_entry < 0 && rig.out.segment == 1) at_entry = (tcp - rig.out.goal_m).norm();
    });
    return at_entry;
  };
  const double waited = entry_error(0.002);
  const double not_waited = entry_error(0.0);
  EXPECT_GE(waited, 0.0);
  EXPECT_LE(waited, 0.0025);  // within 2 mm when the goal crossed, plus one cycle's motion
  EXPECT_GT(not_waited, 0.005);
}

TEST(Cell, AStalePersonIsKeptAndGrowsAtWalkingSpeed) {
  Rig rig;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  const double d_seen = rig.out.law.d_min_m;
  EXPECT_FALSE(rig.out.people.person_remembered);
  const std::int64_t t_seen = rig.in.t_ns - rig.in.dt_ns;
  // The sensor loses the person: occlusion. They are kept, inflated.
  for (int k = 0; k < 30; ++k) {
    for (auto r : {sidestep::SensorReport::empty, sidestep::SensorReport::no_data}) {
      const std::int64_t t = rig.in.t_ns;
      ASSERT_EQ(rig.step(r), sidestep::StepStatus::ok);
      ASSERT_TRUE(rig.out.people.person_remembered);
      ASSERT_EQ(rig.out.people.person_age_ns, t - t_seen);
      const double grow = 1.6 * double(t - t_seen) * 1e-9;
      ASSERT_DOUBLE_EQ(rig.out.people.inflation_m, grow);
      ASSERT_EQ(rig.cell.obstacles().size(), 1);
      ASSERT_DOUBLE_EQ(rig.cell.obstacles()[0].radius, 0.05 + grow);
      ASSERT_LT(rig.out.law.d_min_m, d_seen) << "the unseen person is closer than when last seen";
      ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
    }
  }
}

TEST(Cell, AfterTheTimeoutALostPersonStopsTheCellUntilSeenAgain) {
  Rig rig;
  rig.cfg.person.timeout_ns = 300 * kMs;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  const std::int64_t t_seen = rig.in.t_ns - rig.in.dt_ns;
  int stopped_cycles = 0;
  double arc_at_stop = -1;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
    const std::int64_t age = rig.in.t_ns - rig.in.dt_ns - t_seen;
    if (age <= rig.cfg.person.timeout_ns) {
      ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none) << "age " << age;
      continue;
    }
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::person_lost);
    ASSERT_EQ(rig.out.mode, sidestep::CellMode::stopped);
    ASSERT_FALSE(rig.out.people.person_remembered);
    ++stopped_cycles;
    // The override ramps down over stop_ramp_s (0.2 s = 20 cycles), then holds 0.
    if (stopped_cycles >= 20) {
      ASSERT_EQ(rig.out.override_ratio, 0.0);
      ASSERT_EQ(rig.out.qd_cmd, Q::Zero());
      if (arc_at_stop < 0) arc_at_stop = rig.cell.goal().arc_m;
      ASSERT_EQ(rig.cell.goal().arc_m, arc_at_stop) << "the goal waits while stopped";
    } else {
      ASSERT_NEAR(rig.out.override_ratio, 1.0 - stopped_cycles * 0.05, 1e-12);
    }
  }
  ASSERT_GT(stopped_cycles, 50);
  // Seen again: the stop ends and the override ramps back up.
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  EXPECT_NEAR(rig.out.override_ratio, 0.05, 1e-12);
}

TEST(Cell, TheOperatorCanClearALostPerson) {
  Rig rig;
  rig.cfg.person.timeout_ns = 100 * kMs;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  for (int k = 0; k < 20; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
  ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::person_lost);
  rig.cell.acknowledge_clear();
  ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  EXPECT_TRUE(rig.cell.obstacles().empty());
}

TEST(Cell, ATrustedEmptyScanClearsTheAreaAfterTheTimeout) {
  Rig rig;
  rig.cfg.person.timeout_ns = 300 * kMs;
  rig.cfg.person.trust_empty_scan = true;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  for (int k = 0; k < 60; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  }
  EXPECT_FALSE(rig.out.people.person_remembered);
  EXPECT_TRUE(rig.cell.obstacles().empty());
  // But silence is not a proof, even when empty scans are trusted.
  Rig quiet;
  quiet.cfg.person.timeout_ns = 300 * kMs;
  quiet.cfg.person.trust_empty_scan = true;
  ASSERT_TRUE(quiet.make());
  ASSERT_EQ(quiet.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  for (int k = 0; k < 60; ++k) ASSERT_EQ(quiet.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
  EXPECT_EQ(quiet.out.stop_reason, sidestep::StopReason::person_lost);
}

TEST(Cell, NoSensorDataStopsAfterTheSensorTimeoutAndResumesWithData) {
  Rig rig;
  rig.cfg.person.sensor_timeout_ns = 200 * kMs;
  ASSERT_TRUE(rig.make());
  // At the start nobody is remembered: an empty scan is accepted.
  for (int k = 0; k < 10; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  }
  const std::int64_t t_data = rig.in.t_ns - rig.in.dt_ns;
  for (int k = 0; k < 40; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
    const bool late = rig.in.t_ns - rig.in.dt_ns - t_data > rig.cfg.person.sensor_timeout_ns;
    ASSERT_EQ(rig.out.stop_reason, late ? sidestep::StopReason::no_sensor_data : sidestep::StopReason::none);
  }
  ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
}

// The stop baseline is the supervisor alone, with ISO 13855's approach
// speeds: S_p(0) = 2.0 m/s x (T_r + T_s) + Z_r within 0.5 m.
TEST(Cell, TheStopStrategyIsTheSupervisorAloneWithIsoSpeeds) {
  Rig rig;
  rig.cfg.strategy = sidestep::CellStrategy::stop;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  ASSERT_LT(rig.out.law.d_min_m, 0.5);
  const auto& t = rig.out.supervisor.terms;
  EXPECT_EQ(t.v_h_mps, 2.0);  // the person stands still: the ISO speed, not the measured 0
  // One period, no estimate latency, and the shaper's lag: the iiwa's
  // acceleration turns round in 2 x kIiwaJerkTime_s.
  const double t_r = 0.01 + 2 * sidestep::kIiwaJerkTime_s;
  EXPECT_DOUBLE_EQ(t.t_r_s, t_r);
  EXPECT_DOUBLE_EQ(t.t_s_s, rig.cfg.stop.ramp_s);  // longer than the iiwa's braking from full speed (0.1 s)
  EXPECT_DOUBLE_EQ(t.s_p_rest_m, 2.0 * (t_r + rig.cfg.stop.ramp_s) + rig.cfg.supervisor.robot_uncertainty_m);
  EXPECT_EQ(rig.out.supervisor.verdict, sidestep::SupervisorVerdict::protective_stop);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::protective_stop);
  EXPECT_EQ(rig.out.mode, sidestep::CellMode::stopped);
  EXPECT_EQ(rig.out.law.v_rep_mod_mps, 0.0) << "the baseline never repels";
  // The person leaves to 5 m: beyond S_p + the resume margin, it resumes.
  rig.person.clear();
  ASSERT_TRUE(rig.person.push({rig.tcp + V(-0.3, 0.0, 5.0), rig.tcp + V(0.3, 0.0, 5.0), 0.05}));
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.supervisor.terms.v_h_mps, 1.6);  // beyond 0.5 m
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  EXPECT_GT(rig.out.override_ratio, 0.0);
}

// With avoidance, the supervisor removes from the command only what moves
// the robot towards a person inside S_p(0): the rest of the command, and
// any motion away, goes on (a projection: what it removed is orthogonal to
// what it kept).
TEST(Cell, TheSupervisorRemovesOnlyTheMotionTowardsAPersonInsideSp) {
  for (const bool enabled : {true, false}) {
    Rig rig(/*ca_segment=*/false);
    rig.cfg.guard.enabled = false;  // only attraction: the goal leads the TCP towards the person
    rig.cfg.supervisor_enabled = enabled;
    rig.cfg.shape_command = false;                                 // qd_cmd is the gated command itself
    rig.params.repulsion = sidestep::RepulsionMode::closest_pair;  // one pair
    rig.person.clear();
    // The person stands at 45 degrees to the path, ahead of the TCP, and
    // walks towards it: half the goal's pull closes on them.
    const V towards = V(-1.0, -1.0, 0).normalized();
    ASSERT_TRUE(rig.person.push({rig.tcp + V(0.2, 0.2, -0.3), rig.tcp + V(0.2, 0.2, 0.3), 0.05}, towards, towards));
    ASSERT_TRUE(rig.make());
    int gated = 0, kept_moving = 0, moved = 0;
    for (int k = 0; k < 40; ++k) {
      const Q q = rig.in.q_rad;
      ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
      const auto& sv = rig.out.supervisor;
      const V v_cp = rig.cell.data().J_cp * rig.out.qd_cmd;
      const Q law = rig.out.law.qd_cmd * rig.out.override_ratio;
      if (enabled && sv.verdict == sidestep::SupervisorVerdict::protective_stop) {
        EXPECT_GE(v_cp.dot(rig.out.law.s), -1e-6) << "no motion towards the person, cycle " << k;
        if (rig.out.supervisor_scale < 1.0) {
          ++gated;
          // One pair (the closest): the nearest command that does not
          // close it, law - (a . law / |a|^2) a with a its closing direction.
          const Q a = -(rig.cell.data().J_cp.transpose() * rig.out.law.s);
          const Q expected = law - (a.dot(law) / a.squaredNorm()) * a;
          EXPECT_LT((rig.out.qd_cmd - expected).norm(), 1e-9 * law.norm()) << "cycle " << k;
          if (rig.out.qd_cmd.norm() > 0.1 * law.norm()) ++kept_moving;
        } else {
          EXPECT_EQ(rig.out.qd_cmd, law) << "nothing closes: the command goes on whole";
        }
      }
      if (!enabled) {
        EXPECT_EQ(rig.out.supervisor_scale, 1.0);
        if (v_cp.dot(rig.out.law.s) < 0) ++moved;
      }
      rig.in.q_rad = q + rig.out.qd_cmd * 0.01;
    }
    if (enabled) {
      EXPECT_GT(gated, 0);
      EXPECT_GT(kept_moving, 0) << "the gate keeps the part of the command that does not close";
    } else {
      EXPECT_GT(moved, 0) << "without the supervisor the goal pulls the robot towards the person";
    }
  }
}

TEST(Cell, TheGuardOnAWorkingSegmentRepelsAndHoldsTheGoal) {
  Rig rig(/*ca_segment=*/false);
  rig.cfg.guard.margin_m = 0.25;
  ASSERT_TRUE(rig.make());
  // First cycle: the guard reads the previous cycle's distance (none yet).
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.mode, sidestep::CellMode::working);
  ASSERT_LT(rig.out.law.d_min_m, 0.25);
  const double arc = rig.cell.goal().arc_m;
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.mode, sidestep::CellMode::guard);
  EXPECT_TRUE(rig.out.goal_held);
  EXPECT_EQ(rig.cell.goal().arc_m, arc);
  // Guard off: a working segment ignores the person.
  Rig off(false);
  off.cfg.guard.enabled = false;
  ASSERT_TRUE(off.make());
  for (int k = 0; k < 3; ++k) ASSERT_EQ(off.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(off.out.mode, sidestep::CellMode::working);
  EXPECT_EQ(off.out.law.v_rep_mod_mps, 0.0);
}

// The guard grows with the closing speed: a person beyond the guard's
// static distance (d_cr_effective + 0.25 m) but closing fast engages it;
// the same person standing still does not.
TEST(Cell, TheGuardDistanceGrowsWithTheClosingSpeed) {
  for (const double speed : {1.5, 0.0}) {
    Rig rig(/*ca_segment=*/false);
    rig.cfg.guard.margin_m = 0.25;
    rig.cfg.guard.growth_s = 0.3;
    rig.person.clear();
    const V towards(0, -speed, 0);
    ASSERT_TRUE(rig.person.push({rig.tcp + V(-0.3, 0.6, 0.0), rig.tcp + V(0.3, 0.6, 0.0), 0.05}, towards, towards));
    ASSERT_TRUE(rig.make());
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    const double d = rig.out.law.d_min_m, closing = rig.out.law.closing_mps, d_cr_eff = rig.out.law.d_cr_eff_m;
    EXPECT_GE(d_cr_eff, rig.params.d_cr_m);
    ASSERT_GT(d, d_cr_eff + 0.25 + 0.1);  // beyond the static guard and its hysteresis
    ASSERT_LT(d, d_cr_eff + 0.25 + 0.3 * 1.5);
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    EXPECT_DOUBLE_EQ(rig.out.guard_m, d_cr_eff + 0.25 + 0.3 * closing) << speed;
    if (speed > 0) {
      EXPECT_GT(closing, 1.4);
      EXPECT_EQ(rig.out.mode, sidestep::CellMode::guard);
      EXPECT_TRUE(rig.out.goal_held);
    } else {
      EXPECT_EQ(rig.out.mode, sidestep::CellMode::working);
    }
  }
}

// The guard looks at every obstacle, not only the closest pair: a walker
// closing at 1.6 m/s from 0.4 m engages it although a still hand 0.15 m
// away is the closest and alone would not; the same walker passing
// sideways does not, nor does the hand alone.
TEST(Cell, AWalkerClosingBeyondANearerStillHandEngagesTheGuard) {
  enum class Walker { none, closing, passing };
  for (const Walker w : {Walker::closing, Walker::passing, Walker::none}) {
    Rig rig(/*ca_segment=*/false);
    rig.person.clear();
    const V hand = rig.tcp + V(0.15 + 0.05 + 0.08, 0, 0);  // about 0.13 m from the tool capsule
    ASSERT_TRUE(rig.person.push({hand + V(0, 0, -0.1), hand + V(0, 0, 0.1), 0.05}, V::Zero(), V::Zero(), 0));
    const V body = rig.tcp + V(0, -(0.40 + 0.15 + 0.08), 0);
    const V vel = w == Walker::closing ? V(0, 1.6, 0) : V(1.6, 0, 0);
    if (w != Walker::none) {
      ASSERT_TRUE(rig.person.push({body + V(0, 0, -0.5), body + V(0, 0, 0.5), 0.15}, vel, vel, 1));
    }
    ASSERT_TRUE(rig.make());
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    EXPECT_EQ(rig.out.law.obstacle_capsule, 0) << "the still hand is the closest";
    EXPECT_GT(rig.out.law.d_min_m, rig.out.law.d_cr_eff_m + rig.cfg.guard.margin_m + 0.05);  // alone: no guard
    EXPECT_LT(rig.out.law.closing_mps, 0.1);
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    EXPECT_EQ(rig.out.mode, w == Walker::closing ? sidestep::CellMode::guard : sidestep::CellMode::working)
        << static_cast<int>(w);
    EXPECT_EQ(rig.out.goal_held, w == Walker::closing);
  }
}

// On a working segment the goal waits while a person stands where the tool
// goes next (within the guard's distance of the path ahead), although they
// are beyond the guard from the robot itself; a person as near but beside
// the path lets it go on, and so does the first once they step back.
TEST(Cell, AWorkingSegmentWaitsWhileSomebodyStandsOnThePathAhead) {
  const double ahead = 0.1 * [] {
    Rig r(false);
    EXPECT_TRUE(r.make());
    return r.cell.stop_budget_s();
  }();
  ASSERT_GT(ahead, 0.01);
  for (const bool on_path : {true, false}) {
    Rig rig(/*ca_segment=*/false);
    rig.person.clear();
    // A standing person (a vertical capsule of radius 5 cm) whose surface is
    // `gap` beyond the path ahead's end, on the path or 0.2 m beside it.
    const double gap = 0.045;
    const double r_tool = rig.robot.capsules[rig.robot.n_capsules - 1].radius_m;
    const V at = rig.tcp + (on_path ? V(0, ahead + r_tool + gap + 0.05, 0) : V(0.2 + r_tool + 0.05, 0, 0));
    ASSERT_TRUE(rig.person.push({at + V(0, 0, -0.4), at + V(0, 0, 0.4), 0.05}));
    ASSERT_TRUE(rig.make());
    // The first cycle's guard has no d_cr_effective yet (the guard reads
    // the last cycle's).
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    const double arc0 = rig.cell.goal().arc_m;
    int held = 0;
    for (int k = 1; k < 5; ++k) {
      ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
      EXPECT_EQ(rig.out.mode, sidestep::CellMode::working) << "the robot itself is beyond the guard";
      EXPECT_GT(rig.out.law.d_min_m, rig.out.guard_m);
      if (on_path) {
        EXPECT_LT(rig.out.path_ahead_m, rig.out.guard_m);
        EXPECT_NEAR(rig.out.path_ahead_m, gap, 1e-3);
      } else {
        EXPECT_GT(rig.out.path_ahead_m, rig.out.guard_m);
      }
      held += rig.out.goal_held;
    }
    EXPECT_EQ(held, on_path ? 4 : 0);
    EXPECT_EQ(rig.cell.goal().arc_m > arc0, !on_path);
    if (!on_path) continue;
    // The person steps back 0.3 m: the path ahead is clear, the goal moves.
    rig.person.clear();
    ASSERT_TRUE(rig.person.push({at + V(0, 0.3, -0.4), at + V(0, 0.3, 0.4), 0.05}));
    for (int k = 0; k < 3; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    EXPECT_FALSE(rig.out.goal_held);
    EXPECT_GT(rig.cell.goal().arc_m, arc0);
  }
}

// The detour's rig: a 0.15 m tool (the wrist stays above the box), the TCP
// on a workpiece box's top face 3 mm behind the plane of its front face
// (normal -y), the path's segment from tcp + a to tcp + b, and the person
// far away. Returns the box, or false.
bool on_a_workpieces_top_face(Rig& rig, const V& a, const V& b, sidestep::Fixture<double>& box) {
  sidestep::Frame<double> tool;
  tool.p = V(0, 0, 0.15);
  rig.robot = sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::none, tool);
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(rig.robot.chain, rig.in.q_rad, kin);
  rig.tcp = kin.tcp.p;
  rig.path = {};
  if (rig.path.push({rig.tcp + a, rig.tcp + b, 0.1, true}) != sidestep::PathStatus::ok) return false;
  box = {};
  box.center_m = V(rig.tcp.x(), rig.tcp.y() - 0.003 + 0.1, rig.tcp.z() - 0.1);
  box.half_extent_m = V(0.15, 0.1, 0.1);
  box.clearance_m = 0.01;
  box.workpiece = true;
  rig.person.clear();
  return rig.cfg.fixtures.push(box) && rig.make() &&
         rig.person.push({rig.tcp + V(3, 0, 0), rig.tcp + V(3, 0.1, 0), 0.05});
}

TEST(Cell, TheToolGoesRoundAWorkpiecesEdgeToATargetOnItsFace) {
  // The TCP rests on a workpiece's top face, 3 mm behind the plane of its
  // front face; the path ends on the front face 0.1 m below. The straight
  // line to the target runs into the box, and its part along the top face
  // is 3 % of it: the attraction would press the tool into the top face
  // (which the TCP's limit stops) and barely move it; on the edge, not at
  // all (without the detour the TCP stops there, 0.100 m from the target).
  // The cell aims in front of the front face until the TCP is past its plane.
  Rig rig;
  sidestep::Fixture<double> box;
  ASSERT_TRUE(on_a_workpieces_top_face(rig, V(0, -0.003, -0.099), V(0, -0.003, -0.1), box));
  const V target = rig.tcp + V(0, -0.003, -0.1);
  double deepest = 1, error = 1;
  int detours = 0;
  for (int k = 0; k < 800; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    detours += rig.out.detour == 0 ? 1 : 0;
    rig.in.q_rad += rig.out.qd_cmd * 0.01;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(rig.robot.chain, rig.in.q_rad, kin);
    deepest = std::min(deepest, sidestep::segment_fixture_distance(kin.tcp.p, kin.tcp.p, box).distance);
    error = (kin.tcp.p - target).norm();
  }
  EXPECT_GT(detours, 0);
  EXPECT_LT(error, 0.001);
  EXPECT_GT(deepest, -1e-4);  // never into the box
}

TEST(Cell, ADetourDoesNotFeedTheMovingGoalsVelocityForward) {
  // The TCP on a workpiece's top face, 3 mm behind its front face's plane;
  // the goal runs down the front face at 0.1 m/s. While the cell aims round
  // the edge, the attraction is along the front face's normal (-y) only:
  // the goal's velocity (-z) is the goal's, not the aim's, and fed forward
  // it would press the tool into the top face.
  Rig rig;
  sidestep::Fixture<double> box;
  ASSERT_TRUE(on_a_workpieces_top_face(rig, V(0, -0.003, -0.02), V(0, -0.003, -0.17), box));
  int detours = 0;
  double across = 0;
  V goal0 = V::Zero();
  for (int k = 0; k < 40; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    if (k == 0) goal0 = rig.out.goal_m;
    if (rig.out.detour == 0) {
      ++detours;
      across = std::max(across, rig.out.law.v_att.head<3>().cwiseProduct(V(1, 0, 1)).norm());
      EXPECT_LT(rig.out.law.v_att.y(), 0);  // out of the front face
    }
    rig.in.q_rad += rig.out.qd_cmd * 0.01;
  }
  EXPECT_GT(detours, 0);
  EXPECT_GT((rig.out.goal_m - goal0).norm(), 0.005);  // the goal did move down the face meanwhile
  EXPECT_LT(across, 1e-3);                            // fed forward it would be about 0.1 m/s
}

TEST(Cell, ARefusedStepHoldsWithTheGoal) {
  Rig rig;
  ASSERT_TRUE(rig.make());
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  const double arc = rig.cell.goal().arc_m;
  rig.in.q_rad[3] = std::nan("");
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::non_finite_input);
  EXPECT_EQ(rig.out.qd_cmd, Q::Zero());
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::step_error);
  EXPECT_TRUE(rig.out.goal_held);
  EXPECT_EQ(rig.cell.goal().arc_m, arc);
}

TEST(Cell, EveryConfigurationFaultIsNamed) {
  using F = sidestep::CellField;
  struct Case {
    void (*edit)(Rig&);
    F field;
  };
  const Case cases[] = {
      {[](Rig& r) { r.cfg.guard.margin_m = NAN; }, F::working_guard},
      {[](Rig& r) { r.cfg.guard.hysteresis_m = -0.1; }, F::guard_hysteresis},
      {[](Rig& r) { r.cfg.guard.growth_s = -0.3; }, F::working_guard_growth},
      {[](Rig& r) { r.cfg.estimate.error_m = INFINITY; }, F::estimate_error},
      {[](Rig& r) { r.cfg.estimate.latency_ns = -1; }, F::estimate_latency},
      {[](Rig& r) { r.cfg.supervisor.robot_uncertainty_m = -0.01; }, F::supervisor},
      {[](Rig& r) { r.cfg.supervisor.extra_reaction_time_s = NAN; }, F::supervisor},
      {[](Rig& r) { r.cfg.stop.ramp_s = 0; }, F::stop_ramp},
      {[](Rig& r) { r.cfg.person.speed_mps = 0; }, F::person_speed},
      {[](Rig& r) { r.cfg.person.timeout_ns = 0; }, F::person_timeout},
      {[](Rig& r) { r.cfg.person.sensor_timeout_ns = -5; }, F::sensor_timeout},
      {[](Rig& r) { r.path = {}; }, F::path},
  };
  for (const Case& c : cases) {
    Rig rig;
    c.edit(rig);
    const auto d = rig.cell.make(rig.robot, rig.params, rig.cfg, rig.path);
    EXPECT_EQ(d.field, c.field);
    EXPECT_FALSE(d.ok());
    EXPECT_FALSE(rig.cell.valid());
  }
  Rig bad_gain;
  bad_gain.params.k1_mps = -1;
  const auto d = bad_gain.cell.make(bad_gain.robot, bad_gain.params, bad_gain.cfg, bad_gain.path);
  EXPECT_EQ(d.field, F::none);
  EXPECT_EQ(d.controller.param, sidestep::ParamId::k1_mps);
  EXPECT_FALSE(d.ok());
}

}  // namespace

namespace {
/// One capsule per body: a short vertical post at (x, y) beside the TCP,
/// tagged `body`, moving at `v`.
void post(sidestep::ObstacleSet<double>& set, const V& tcp, double x, double y, int body, const V& v = V::Zero()) {
  ASSERT_TRUE(set.push({tcp + V(x, y, -0.1), tcp + V(x, y, 0.1), 0.05}, v, v, body));
}
}  // namespace

// Several people: the policy is per body. A person missing from the
// observation is kept as last seen and grows, while the others stay fresh
// (their own radii and velocities), each body's capsules in tag order.
TEST(Cell, SeveralPeopleOneMissingIsKeptAndGrowsTheOthersStayFresh) {
  Rig rig;
  rig.cfg.person.timeout_ns = 300 * kMs;
  ASSERT_TRUE(rig.make());
  const V walk(0.5, 0, 0);
  rig.person.clear();
  post(rig.person, rig.tcp, 0.0, 0.6, 7, walk);  // the tags need not be in order, nor small
  post(rig.person, rig.tcp, 0.6, 0.0, 3);
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.people.bodies_fresh, 2);
  EXPECT_EQ(rig.out.people.bodies_remembered, 0);
  ASSERT_EQ(rig.cell.obstacles().size(), 2);
  EXPECT_EQ(rig.cell.obstacles().body(0), 3);  // ascending tags: stable indices for the law's filters
  EXPECT_EQ(rig.cell.obstacles().body(1), 7);
  const std::int64_t t_seen = rig.in.t_ns - rig.in.dt_ns;
  // Body 3 walks out of the sensor's view; body 7 is still seen.
  rig.person.clear();
  post(rig.person, rig.tcp, 0.0, 0.6, 7, walk);
  for (int k = 0; k < 29; ++k) {
    const std::int64_t t = rig.in.t_ns;
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
    ASSERT_EQ(rig.out.people.bodies_fresh, 1);
    ASSERT_EQ(rig.out.people.bodies_remembered, 1);
    ASSERT_TRUE(rig.out.people.person_remembered);
    ASSERT_EQ(rig.out.people.person_age_ns, t - t_seen);
    const auto& o = rig.cell.obstacles();
    ASSERT_EQ(o.size(), 2);
    ASSERT_EQ(o.body(0), 3);
    ASSERT_DOUBLE_EQ(o[0].radius, 0.05 + 1.6 * double(t - t_seen) * 1e-9);  // kept, grown
    ASSERT_EQ(o.vel_a(0), V::Zero());                                       // where it goes is unknown
    ASSERT_EQ(o.body(1), 7);
    ASSERT_EQ(o[1].radius, 0.05);  // fresh: as observed
    ASSERT_EQ(o.vel_a(1), walk);
  }
  // Past the timeout: the cell stops although somebody is still seen.
  for (int k = 0; k < 5; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::person_lost);
  ASSERT_EQ(rig.cell.obstacles().size(), 1);
  EXPECT_EQ(rig.cell.obstacles().body(0), 7);
  // It stays stopped while only one of the two is accounted for ...
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::person_lost);
  }
  // ... and resumes when two are seen again (the tracker's new id for the
  // person it lost).
  post(rig.person, rig.tcp, 0.6, 0.1, 11);
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  EXPECT_EQ(rig.out.people.bodies_fresh, 2);
}

// One person among several hidden, then everybody: each body ages from its
// own last sighting.
TEST(Cell, EachBodyAgesFromItsOwnLastSighting) {
  Rig rig;
  ASSERT_TRUE(rig.make());
  rig.person.clear();
  post(rig.person, rig.tcp, 0.0, 0.6, 1);
  post(rig.person, rig.tcp, 0.6, 0.0, 2);
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  const std::int64_t t_both = rig.in.t_ns - rig.in.dt_ns;
  rig.person.clear();
  post(rig.person, rig.tcp, 0.0, 0.6, 1);
  for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  const std::int64_t t_one = rig.in.t_ns - rig.in.dt_ns;
  for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
  const std::int64_t t = rig.in.t_ns - rig.in.dt_ns;
  const auto& o = rig.cell.obstacles();
  ASSERT_EQ(o.size(), 2);
  EXPECT_EQ(rig.out.people.bodies_remembered, 2);
  EXPECT_DOUBLE_EQ(o[0].radius, 0.05 + 1.6 * double(t - t_one) * 1e-9);
  EXPECT_DOUBLE_EQ(o[1].radius, 0.05 + 1.6 * double(t - t_both) * 1e-9);
  EXPECT_EQ(rig.out.people.person_age_ns, t - t_both);  // the oldest
}

// More people than the cell holds: it stops, and the law still sees every
// person it was given this cycle.
TEST(Cell, MoreBodiesThanItHoldsStopTheCell) {
  Rig rig;
  ASSERT_TRUE(rig.make());
  rig.person.clear();
  for (int b = 0; b <= sidestep::kMaxCellBodies; ++b) post(rig.person, rig.tcp, 0.6, 0.1 * b, b);
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::too_many_obstacles);
  EXPECT_EQ(rig.out.mode, sidestep::CellMode::stopped);
  EXPECT_EQ(rig.cell.obstacles().size(), sidestep::kMaxCellBodies + 1);
  // Six bodies of five capsules fill 30 of the 32 slots; one of them
  // hidden and a seventh new one would need 35: that does not fit either.
  Rig full;
  ASSERT_TRUE(full.make());
  full.person.clear();
  for (int b = 0; b < 6; ++b) {
    for (int c = 0; c < 5; ++c) post(full.person, full.tcp, 0.6 + 0.05 * c, 0.1 * b, b);
  }
  ASSERT_EQ(full.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(full.out.stop_reason, sidestep::StopReason::none);
  EXPECT_EQ(full.out.people.bodies_fresh, 6);
  sidestep::ObstacleSet<double> next;
  for (int i = 5; i < 30; ++i) post(next, full.tcp, 0.6, 0.0, full.person.body(i));  // body 0 hidden
  for (int c = 0; c < 5; ++c) post(next, full.tcp, 0.8, 0.05 * c, 6);                // a seventh arrives
  full.person = next;
  ASSERT_EQ(full.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(full.out.stop_reason, sidestep::StopReason::too_many_obstacles);
  EXPECT_GT(full.out.people.capsules_dropped, 0);
}

// ---- The cell's parts, each on its own (core/person_policy.hpp,
// working_guard.hpp, stop_ramp.hpp, goal_drive.hpp, supervisor_gate.hpp) --

namespace {

using sidestep::CellField;

TEST(CellParts, EachValidateNamesItsFieldValueAndRule) {
  sidestep::PersonPolicyConfig<double> person;
  person.timeout_ns = 61'000'000'000;  // longer than a person may be remembered
  auto c = validate(person);
  EXPECT_EQ(c.field, CellField::person_timeout);
  EXPECT_EQ(c.value, 61e9);
  EXPECT_STREQ(c.rule, "must be in (0, 60] s");
  person = {};
  person.speed_mps = NAN;
  EXPECT_EQ(validate(person).field, CellField::person_speed);

  sidestep::WorkingGuardConfig<double> guard;
  guard.hysteresis_m = -0.01;
  c = validate(guard);
  EXPECT_EQ(c.field, CellField::guard_hysteresis);
  EXPECT_EQ(c.value, -0.01);

  sidestep::StopRampConfig<double> ramp;
  ramp.ramp_s = INFINITY;
  EXPECT_EQ(validate(ramp).field, CellField::stop_ramp);

  sidestep::GoalDriveConfig<double> goal;
  goal.working_entry_m = -1;
  EXPECT_EQ(validate(goal).field, CellField::goal_entry);

  sidestep::SupervisorConfig<double> sv;
  sv.resume_margin_m = -0.05;
  c = validate(sv);
  EXPECT_EQ(c.field, CellField::supervisor);
  EXPECT_STREQ(sidestep::kSupervisorTerms[c.element], "resume_margin_m");

  sidestep::EstimateBounds<double> est;
  est.latency_ns = 2'000'000'000;
  EXPECT_EQ(validate(est).field, CellField::estimate_latency);

  // The defaults of every part are valid, and the cell's check is theirs.
  EXPECT_TRUE(validate(sidestep::CellConfig<double>{}).ok());
  sidestep::CellConfig<double> cell;
  cell.supervisor = sv;
  EXPECT_EQ(validate(cell).element, c.element);
}

TEST(CellParts, TheGuardEngagesWithTheClosingSpeedAndReleasesAboveItsHysteresis) {
  sidestep::WorkingGuard<double> guard({true, 0.25, 0.3, 0.1});
  EXPECT_DOUBLE_EQ(guard.update(0.5, 0.0, 0.03), 0.28);  // d_cr_effective + the margin
  EXPECT_FALSE(guard.engaged());
  EXPECT_DOUBLE_EQ(guard.update(0.5, 1.0, 0.03), 0.58);  // a hand closing at 1 m/s: engaged at 0.5 m
  EXPECT_TRUE(guard.engaged());
  guard.update(0.37, 0.0, 0.03);  // within guard + hysteresis (0.38 m): stays on
  EXPECT_TRUE(guard.engaged());
  guard.update(0.39, 0.0, 0.03);
  EXPECT_FALSE(guard.engaged());
  EXPECT_DOUBLE_EQ(guard.update(0.5, 0.0, 0.09), 0.34);   // an older or coarser estimate widens it
  EXPECT_DOUBLE_EQ(guard.update(0.5, -1.0, -1.0), 0.25);  // an opening pair never narrows it
  // Another obstacle's approach (the cell's approach_gap) engages it too,
  // and it releases only when both are clear by the hysteresis.
  sidestep::WorkingGuard<double> near({true, 0.02, 0.3, 0.1});
  near.update(0.5, 0.0, 0.03, 0.049);  // below d_cr_effective + 0.02
  EXPECT_TRUE(near.engaged());
  near.update(0.5, 0.0, 0.03, 0.14);  // within 0.05 + 0.1
  EXPECT_TRUE(near.engaged());
  near.update(0.5, 0.0, 0.03, 0.16);
  EXPECT_FALSE(near.engaged());
  near.update(0.5, 0.0, 0.03, NAN);  // a gap that could not be taken
  EXPECT_TRUE(near.engaged());
  sidestep::WorkingGuard<double> off({false, 0.25, 0.3, 0.1});
  EXPECT_EQ(off.update(0.0, 5.0, 0.03), 0.0);
  EXPECT_FALSE(off.engaged());
}

TEST(CellParts, TheRampTakesItsTimeBothWays) {
  sidestep::StopRamp<double> ramp({0.2});
  int down = 0;
  while (ramp.update(true, 0.01) > 0) ++down;
  EXPECT_EQ(down + 1, 20);  // 0.2 s at 10 ms
  int up = 0;
  while (ramp.update(false, 0.01) < 1) ++up;
  EXPECT_EQ(up + 1, 20);
  EXPECT_DOUBLE_EQ(ramp.limit_rise(0.0, 1.0, 0.01), 0.05);  // a scale rises at the ramp's rate
  EXPECT_DOUBLE_EQ(ramp.limit_rise(1.0, 0.2, 0.01), 0.2);   // and falls at once
}

TEST(CellParts, TheGoalWaitsForTheRulesOfItsStrategy) {
  sidestep::GoalDriveConfig<double> cfg;
  cfg.hold_in_safety_zone = true;
  sidestep::GoalSituation<double> x;
  bool held = false;
  x.in_safety_zone = true;
  auto d = drive_goal(cfg, x, held);
  EXPECT_TRUE(held);  // the automotive algorithm
  EXPECT_EQ(d.rate, 0.0);
  x.in_safety_zone = false;
  x.override_ratio = 0.5;
  x.supervisor_scale = 0.5;
  d = drive_goal(cfg, x, held);
  EXPECT_FALSE(held);
  EXPECT_EQ(d.scale, 0.25);  // it moves no faster than the robot may
  x.override_ratio = 1;
  x.supervisor_scale = 1;
  x.path_ahead_blocked = true;  // somebody where the tool goes next: only a working segment waits
  (void)drive_goal(cfg, x, held);
  EXPECT_FALSE(held);
  x.ca_segment = false;
  x.ca = false;
  d = drive_goal(cfg, x, held);
  EXPECT_TRUE(held);
  EXPECT_EQ(d.rate, 0.0);
  x.path_ahead_blocked = false;
  (void)drive_goal(cfg, x, held);
  EXPECT_FALSE(held);
  x.lag_m = 0.01;  // a working segment, the TCP 1 cm off it
  d = drive_goal(cfg, x, held);
  EXPECT_TRUE(held);
  EXPECT_TRUE(d.stop_before_working);
  x = {};
  x.avoid = false;  // the stop baseline waits while the override is ramping
  x.override_ratio = 0.99;
  (void)drive_goal(cfg, x, held);
  EXPECT_TRUE(held);
}

// The one rule every person source reports by (the laser person, the IMU
// suit, the tracker; the simulation and the cell).
TEST(CellParts, NothingFreshOrSomeoneUnplacedIsNeverEmpty) {
  using sidestep::classify;
  using sidestep::SensorReport;
  using sidestep::SourceObservation;
  EXPECT_EQ(classify(SourceObservation{false, 0, false}), SensorReport::no_data);  // a late scan, a lost link
  EXPECT_EQ(classify(SourceObservation{false, 2, false}), SensorReport::no_data);  // old bodies are not fresh ones
  EXPECT_EQ(classify(SourceObservation{true, 0, true}), SensorReport::no_data);    // a suit without its base
  EXPECT_EQ(classify(SourceObservation{true, 1, true}), SensorReport::no_data);
  EXPECT_EQ(classify(SourceObservation{true, 0, false}), SensorReport::empty);  // a fresh scan of nobody
  EXPECT_EQ(classify(SourceObservation{true, 3, false}), SensorReport::people);
}

TEST(CellParts, ThePolicyKeepsAnUnseenPersonGrowingThenStops) {
  sidestep::PersonPolicyConfig<double> cfg;
  cfg.timeout_ns = 100 * kMs;
  sidestep::PersonPolicy<double> policy(cfg);
  sidestep::ObstacleSet<double> seen, law;
  ASSERT_TRUE(seen.push({V(1, 0, 0), V(1, 0, 1), 0.1}, V::Zero(), V::Zero(), 4));
  sidestep::PersonPolicyOutput<double> out;
  policy.start(0);
  policy.resolve(0, sidestep::SensorReport::people, seen, law, out);
  EXPECT_EQ(out.bodies_fresh, 1);
  EXPECT_FALSE(policy.remembered(0));
  // Silence is not empty: the person is kept, inflated at 1.6 m/s.
  policy.resolve(50 * kMs, sidestep::SensorReport::empty, seen, law, out);
  ASSERT_EQ(law.size(), 1);
  EXPECT_TRUE(policy.remembered(0));
  EXPECT_DOUBLE_EQ(law[0].radius, 0.1 + 1.6 * 0.05);
  EXPECT_EQ(out.stop, sidestep::StopReason::none);
  policy.resolve(101 * kMs, sidestep::SensorReport::no_data, seen, law, out);
  EXPECT_EQ(out.stop, sidestep::StopReason::person_lost);
  // Seen again: the stop lifts.
  policy.resolve(120 * kMs, sidestep::SensorReport::people, seen, law, out);
  EXPECT_EQ(out.stop, sidestep::StopReason::none);
}

// An observation older than the estimate's latency bound covers (a scan
// reused while its source is not yet stale, a late one): the person is
// where they were that long ago, so they are grown by the walking speed
// over the excess, and the timeout counts from the sample, not from now.
TEST(CellParts, ALateObservationIsGrownAndItsTimeoutCountsFromTheSample) {
  sidestep::PersonPolicyConfig<double> cfg;
  cfg.timeout_ns = 1000 * kMs;
  sidestep::PersonPolicy<double> policy(cfg);
  sidestep::ObstacleSet<double> seen, law;
  ASSERT_TRUE(seen.push({V(1, 0, 0), V(1, 0, 1), 0.1}, V(0.5, 0, 0), V(0.5, 0, 0), 4));
  sidestep::PersonPolicyOutput<double> out;
  policy.start(0);
  policy.resolve(0, sidestep::SensorReport::people, seen, law, out);
  EXPECT_EQ(law[0].radius, 0.1);  // on time: as observed
  policy.resolve(10 * kMs, sidestep::SensorReport::people, seen, law, out, 250 * kMs);
  ASSERT_EQ(law.size(), 1);
  EXPECT_DOUBLE_EQ(law[0].radius, 0.1 + 1.6 * 0.25);
  EXPECT_EQ(law.vel_a(0), V(0.5, 0, 0));  // still the observed person, with their velocity
  EXPECT_FALSE(policy.remembered(0));
  // The same 250 ms late sample until 1.25 s: seen at 1.0 s at the latest, lost after 2.0 s.
  for (std::int64_t t = 20; t <= 1250; t += 10) {
    policy.resolve(t * kMs, sidestep::SensorReport::people, seen, law, out, 250 * kMs);
  }
  policy.resolve(1900 * kMs, sidestep::SensorReport::no_data, seen, law, out);
  EXPECT_EQ(out.stop, sidestep::StopReason::none);
  EXPECT_NEAR(law[0].radius, 0.1 + 1.6 * 0.9, 1e-12);  // remembered since 1.0 s
  policy.resolve(2001 * kMs, sidestep::SensorReport::no_data, seen, law, out);
  EXPECT_EQ(out.stop, sidestep::StopReason::person_lost);
  // In the cell: the age beyond the estimate's latency bound is what counts.
  Rig rig;
  rig.cfg.estimate.latency_ns = 60 * kMs;
  ASSERT_TRUE(rig.make());
  rig.in.observed_age_ns = 60 * kMs;  // within the bound: as observed
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.cell.obstacles()[0].radius, 0.05);
  rig.in.observed_age_ns = 160 * kMs;
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_DOUBLE_EQ(rig.cell.obstacles()[0].radius, 0.05 + 1.6 * 0.1);
}

// A worn sensor stale: its segment is a reach sphere meanwhile (the
// estimator's rule), and past the person policy's timeout the cell stops.
TEST(CellParts, AWornSensorLostPastThePersonTimeoutIsAStop) {
  Rig rig;
  rig.cfg.person.timeout_ns = 1000 * kMs;
  ASSERT_TRUE(rig.make());
  for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  rig.in.sensor_stale_ns = 1000 * kMs;  // at the timeout: still moving
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
  rig.in.sensor_stale_ns = 1000 * kMs + 1;
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::sensor_lost);
  EXPECT_LT(rig.out.override_ratio, 1.0);
  rig.in.sensor_stale_ns = 0;  // back: without the latch the stop lifts
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
}

}  // namespace

// The cell program's restart rule (core/restart_latch.hpp, latch_stops).
TEST(CellLatch, ItStartsHeldAndMovesOnlyOnceTheInputsAreFresh) {
  Rig rig;
  rig.cfg.latch_stops = true;
  ASSERT_TRUE(rig.make());
  EXPECT_EQ(rig.cell.latched(), sidestep::StopReason::awaiting_inputs);
  for (int k = 0; k < 100; ++k) {  // a second of no data: it never moves
    ASSERT_EQ(rig.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.qd_cmd.norm(), 0.0) << "cycle " << k;
    ASSERT_EQ(rig.out.override_ratio, 0.0);
  }
  EXPECT_NE(rig.out.stop_reason, sidestep::StopReason::none);
  // Fresh data: it starts without an acknowledgement, and ramps up.
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.cell.latched(), sidestep::StopReason::none);
  EXPECT_GT(rig.out.override_ratio, 0.0);
  EXPECT_LT(rig.out.override_ratio, 0.1);  // one 10 ms step of the 0.2 s ramp
  EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::nothing_latched);
}

TEST(CellLatch, EveryStopHoldsUntilTheOperatorsWordAndOnlyWhenItsCauseIsGone) {
  Rig rig;
  rig.cfg.latch_stops = true;
  ASSERT_TRUE(rig.make());
  for (int k = 0; k < 30; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  ASSERT_EQ(rig.out.override_ratio, 1.0);
  ASSERT_GT(rig.out.qd_cmd.norm(), 0.0);
  // The outside asks for a stop (a lost robot link): the ramp starts in this cycle.
  rig.in.stop_request = sidestep::StopReason::robot_link;
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::robot_link);
  EXPECT_LT(rig.out.override_ratio, 1.0);
  EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::cause_present);
  for (int k = 0; k < 30; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.out.override_ratio, 0.0);
  // The cause clears: it holds all the same.
  rig.in.stop_request = sidestep::StopReason::none;
  for (int k = 0; k < 50; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.override_ratio, 0.0);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::robot_link);
  }
  // Stale inputs refuse the word; fresh ones take it, and the speed ramps back.
  ASSERT_EQ(rig.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::inputs_stale);
  ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
  EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::restarted);
  double prev = 0;
  for (int k = 0; k < 30; ++k) {
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    ASSERT_LE(rig.out.override_ratio - prev, 0.05 + 1e-12);  // 10 ms of a 0.2 s ramp
    prev = rig.out.override_ratio;
  }
  EXPECT_EQ(prev, 1.0);
}

TEST(CellLatch, ThePersonPoliciesStopLatchesTooAndWithoutTheRuleItLifts) {
  for (const bool latch : {true, false}) {
    Rig rig;
    rig.cfg.latch_stops = latch;
    ASSERT_TRUE(rig.make());
    for (int k = 0; k < 10; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
    // No data past the sensor timeout (0.5 s): the policy stops.
    for (int k = 0; k < 80; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::no_data), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.stop_reason, sidestep::StopReason::no_sensor_data);
    for (int k = 0; k < 40; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::empty), sidestep::StepStatus::ok);
    if (latch) {
      EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::no_sensor_data) << "latched";
      EXPECT_EQ(rig.out.override_ratio, 0.0);
      EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::restarted);
    } else {
      EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none) << "lifted with its cause";
      EXPECT_EQ(rig.out.override_ratio, 1.0);
    }
  }
}

namespace {

// A person source whose set was full (CellInput::source_dropped): the
// cell stops in that cycle, as for the policy's own overflow, and a source
// that holds everyone again lets it go on (or, latched, wait for the word).
TEST(CellLatch, APersonTheSourceCouldNotHoldIsAStop) {
  for (const bool latch : {false, true}) {
    Rig rig;
    rig.cfg.latch_stops = latch;
    ASSERT_TRUE(rig.make());
    for (int k = 0; k < 30; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    ASSERT_EQ(rig.out.override_ratio, 1.0);
    rig.in.source_dropped = 5;
    ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::too_many_obstacles);
    EXPECT_EQ(rig.out.people.capsules_dropped, 5);
    EXPECT_LT(rig.out.override_ratio, 1.0);  // the ramp started in this cycle
    rig.in.source_dropped = 0;
    for (int k = 0; k < 40; ++k) ASSERT_EQ(rig.step(sidestep::SensorReport::people), sidestep::StepStatus::ok);
    if (latch) {
      EXPECT_EQ(rig.out.override_ratio, 0.0);
      EXPECT_EQ(rig.cell.acknowledge(), sidestep::RestartAck::restarted);
    } else {
      EXPECT_EQ(rig.out.stop_reason, sidestep::StopReason::none);
      EXPECT_EQ(rig.out.override_ratio, 1.0);
    }
  }
}

}  // namespace
