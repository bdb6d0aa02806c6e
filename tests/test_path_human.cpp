// The goal point on the nominal path, and the five-capsule human.
#include <gtest/gtest.h>

#include "sidestep/core/sidestep.hpp"

namespace {

using V = Eigen::Vector3d;

TEST(Path, GoalMovesAtSegmentSpeedAcrossSegmentsAndStopsAtTheEnd) {
  sidestep::Path<double, 3> path;
  ASSERT_EQ(path.push({V(0, 0, 0), V(1, 0, 0), 0.5, true}), sidestep::PathStatus::ok);
  ASSERT_EQ(path.push({V(1, 0, 0), V(1, 0.2, 0), 0.1, false}), sidestep::PathStatus::ok);
  sidestep::GoalPoint<double> g;
  sidestep::advance_goal(path, 1.0, false, g);
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(0.5, 0, 0)));
  sidestep::advance_goal(path, 1.0, true, g);  // held: no motion
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(0.5, 0, 0)));
  sidestep::advance_goal(path, 1.5, false, g);  // 1 s to the corner, then 0.5 s at 0.1 m/s
  EXPECT_EQ(g.segment, 1);
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(1, 0.05, 0), 1e-12));
  sidestep::advance_goal(path, 10.0, false, g);
  EXPECT_TRUE(g.finished);
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(1, 0.2, 0)));
}

TEST(Path, TheDrivenGoalAcceleratesBrakesForSlowerSegmentsAndStopsAtTheEnd) {
  // 1 m at 0.2 m/s, then 0.1 m at 0.05 m/s; a = 1 m/s^2, 1 ms cycles.
  sidestep::Path<double, 3> path;
  ASSERT_EQ(path.push({V(0, 0, 0), V(1, 0, 0), 0.2, true}), sidestep::PathStatus::ok);
  ASSERT_EQ(path.push({V(1, 0, 0), V(1, 0.1, 0), 0.05, true}), sidestep::PathStatus::ok);
  sidestep::GoalDrive<double> drive;
  drive.accel_mps2 = 1.0;
  sidestep::GoalPoint<double> g;
  const double dt = 0.001, a_dt = 1.0 * dt;
  double prev_speed = 0, t = 0, speed_at_corner = -1;
  for (; !g.finished && t < 20; t += dt) {
    const int seg = g.segment;
    const V p0 = sidestep::goal_position(path, g);
    const V v = sidestep::goal_velocity(path, g, dt, drive);
    sidestep::advance_goal(path, dt, drive, g);
    // The fed-forward velocity is the displacement this cycle makes.
    EXPECT_LT((p0 + v * dt - sidestep::goal_position(path, g)).norm(), 1e-12);
    // The speed changes by at most a dt per cycle (a braking cap can bite
    // within a few ulps more), and never exceeds the segment's.
    EXPECT_LE(std::abs(g.speed_mps - prev_speed), a_dt * (1 + 1e-6)) << t;
    EXPECT_LE(g.speed_mps, path[g.segment].speed_mps + a_dt) << t;
    if (seg == 0 && g.segment == 1) speed_at_corner = prev_speed;
    prev_speed = g.speed_mps;
  }
  EXPECT_TRUE(g.finished);
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(1, 0.1, 0)));
  EXPECT_LE(speed_at_corner, 0.05 + a_dt);  // braked for the slower segment
  EXPECT_GE(speed_at_corner, 0.05 - 2 * a_dt);
  // Time: 1 m at 0.2 with 0.2 s up and the braking to 0.05 (s = (v0^2 - v1^2) / 2a),
  // then 0.1 m at 0.05 less the final braking: about 5.1 + 2.0 s.
  const double t1 = 1.0 / 0.2 + 0.2 / 2 + (0.2 - 0.05) * (0.2 - 0.05) / (2 * 0.2 * 1.0);
  const double t2 = 0.1 / 0.05 + 0.05 / 2;
  EXPECT_NEAR(t, t1 + t2, 0.01);
}

TEST(Path, TheDrivenGoalWaitsBeforeAWorkingSegment) {
  sidestep::Path<double, 3> path;
  ASSERT_EQ(path.push({V(0, 0, 0), V(0.1, 0, 0), 0.1, true}), sidestep::PathStatus::ok);
  ASSERT_EQ(path.push({V(0.1, 0, 0), V(0.2, 0, 0), 0.1, false}), sidestep::PathStatus::ok);
  sidestep::GoalDrive<double> drive;
  drive.accel_mps2 = 1.0;
  drive.stop_before_working = true;
  sidestep::GoalPoint<double> g;
  for (int k = 0; k < 3000; ++k) sidestep::advance_goal(path, 0.001, drive, g);
  EXPECT_EQ(g.segment, 0);  // waiting at the boundary, stopped
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(V(0.1, 0, 0), 1e-12));
  EXPECT_EQ(g.speed_mps, 0.0);
  drive.stop_before_working = false;
  for (int k = 0; k < 100; ++k) sidestep::advance_goal(path, 0.001, drive, g);
  EXPECT_EQ(g.segment, 1);
  EXPECT_GT(g.speed_mps, 0.0);
  EXPECT_LE(g.speed_mps, 0.1);
  // A hold brakes the goal at a, it does not stop it dead; the paper's
  // goal (accel 0) stops at once.
  drive.rate = 0;
  const double before = g.speed_mps;
  sidestep::advance_goal(path, 0.001, drive, g);
  EXPECT_NEAR(g.speed_mps, before - 0.001, 1e-12);
  drive.accel_mps2 = 0;
  const double arc = g.arc_m;
  sidestep::advance_goal(path, 0.001, drive, g);
  EXPECT_EQ(g.arc_m, arc);
  EXPECT_EQ(g.speed_mps, 0.0);
}

TEST(Path, AGoalOnAPathOfNoLengthIsFinishedAtOnce) {
  sidestep::Path<double, 2> path;
  ASSERT_EQ(path.push({V(0.5, 0, 0.6), V(0.5, 0, 0.6), 0.1, true}), sidestep::PathStatus::ok);
  sidestep::GoalDrive<double> drive;
  drive.accel_mps2 = 1.0;
  sidestep::GoalPoint<double> g;
  sidestep::advance_goal(path, 0.04, drive, g);
  EXPECT_TRUE(g.finished);
  EXPECT_EQ(g.speed_mps, 0.0);
  EXPECT_TRUE(sidestep::goal_velocity(path, g, 0.04, drive).isZero());
  EXPECT_TRUE(path[0].tangent(0).isZero());
}

TEST(Path, TheTangentIsTheDerivativeOfThePoint) {
  sidestep::PathSegment<double> arc;
  arc.type = sidestep::SegmentType::arc;
  arc.centre_m = V(0.5, 0, 0.4);
  arc.start_m = V(0.7, 0, 0.4);
  arc.end_m = V(0.5, 0.2, 0.3);
  arc.start_m = arc.centre_m + (arc.start_m - arc.centre_m).normalized() * 0.2;
  arc.end_m = arc.centre_m + (arc.end_m - arc.centre_m).normalized() * 0.2;
  arc.speed_mps = 0.1;
  const double L = arc.length_m(), h = 1e-6;
  for (double s : {0.0 + h, 0.25 * L, 0.5 * L, 0.9 * L, L - h}) {
    const V fd = (arc.at(s + h) - arc.at(s - h)) / (2 * h);
    EXPECT_NEAR((arc.tangent(s) - fd).norm(), 0.0, 1e-8) << s;
    EXPECT_NEAR(arc.tangent(s).norm(), 1.0, 1e-12);
  }
  sidestep::PathSegment<double> line{V(0, 0, 0), V(0, 3, 4), 0.1, true};
  EXPECT_TRUE(line.tangent(1.0).isApprox(V(0, 0.6, 0.8)));
}

TEST(Path, RejectsBadSegmentsAndOverflow) {
  sidestep::Path<double, 1> path;
  EXPECT_EQ(path.push({V(0, 0, 0), V(1, 0, 0), 0.0, true}), sidestep::PathStatus::invalid_segment);
  EXPECT_EQ(path.push({V(0, 0, std::nan("")), V(1, 0, 0), 1.0, true}), sidestep::PathStatus::invalid_segment);
  EXPECT_EQ(path.push({V(0, 0, 0), V(1, 0, 0), 1.0, true}), sidestep::PathStatus::ok);
  EXPECT_EQ(path.push({V(0, 0, 0), V(1, 0, 0), 1.0, true}), sidestep::PathStatus::full);
}

TEST(Human, FiveCapsulesWithEndpointVelocities) {
  sidestep::HumanSkeleton<double> pose, vel;
  pose.torso_bottom = V(1, 0, 0.9);
  pose.head_top = V(1, 0, 1.7);
  pose.shoulder = {V(1, 0.2, 1.45), V(1, -0.2, 1.45)};
  pose.elbow = {V(1, 0.25, 1.15), V(0.7, -0.2, 1.45)};
  pose.hand = {V(1, 0.25, 0.9), V(0.45, -0.2, 1.45)};
  vel.hand[1] = V(-1.0, 0, 0);
  sidestep::CapsuleSet<double, 5> caps;
  const sidestep::HumanDimensions<double> dims;
  ASSERT_TRUE(sidestep::human_capsules(pose, vel, dims, caps));
  ASSERT_EQ(caps.size(), sidestep::kHumanCapsules);
  const int rf = static_cast<int>(sidestep::HumanPart::right_forearm);
  EXPECT_EQ(caps[rf].a, pose.elbow[1]);
  EXPECT_EQ(caps[rf].b, pose.hand[1]);
  EXPECT_EQ(caps[rf].radius, dims.forearm_radius_m);
  EXPECT_TRUE(caps.point_velocity(rf, 0.5).isApprox(V(-0.5, 0, 0)));
  const int torso = static_cast<int>(sidestep::HumanPart::torso_head);
  EXPECT_EQ(caps[torso].radius, 0.217);
  EXPECT_EQ(caps[static_cast<int>(sidestep::HumanPart::left_upper_arm)].radius, 0.1);
}

}  // namespace

namespace {

TEST(Path, ArcSegmentFollowsTheCircleAtConstantSpeed) {
  sidestep::Path<double, 2> path;
  sidestep::PathSegment<double> arc;
  arc.type = sidestep::SegmentType::arc;
  arc.centre_m = V(0.5, 0, 0.4);
  arc.start_m = V(0.7, 0, 0.4);
  arc.end_m = V(0.5, 0.2, 0.4);  // a quarter turn of radius 0.2 m
  arc.speed_mps = 0.1;
  ASSERT_EQ(path.push(arc), sidestep::PathStatus::ok);
  EXPECT_NEAR(path[0].length_m(), 0.2 * M_PI / 2, 1e-12);
  sidestep::GoalPoint<double> g;
  V prev = sidestep::goal_position(path, g);
  for (int k = 0; k < 100; ++k) {
    sidestep::advance_goal(path, 0.01, false, g);
    const V p = sidestep::goal_position(path, g);
    EXPECT_NEAR((p - arc.centre_m).norm(), 0.2, 1e-12);  // on the circle
    EXPECT_NEAR(p.z(), 0.4, 1e-12);                      // in its plane
    EXPECT_NEAR((p - prev).norm(), 0.001, 1e-6);         // 0.1 m/s * 10 ms
    prev = p;
  }
  sidestep::advance_goal(path, 10.0, false, g);
  EXPECT_TRUE(sidestep::goal_position(path, g).isApprox(arc.end_m, 1e-12));
}

TEST(Path, RejectsArcsThatAreNotCircles) {
  sidestep::Path<double, 1> path;
  sidestep::PathSegment<double> arc;
  arc.type = sidestep::SegmentType::arc;
  arc.speed_mps = 0.1;
  arc.centre_m = V(0, 0, 0);
  arc.start_m = V(0.2, 0, 0);
  arc.end_m = V(0, 0.3, 0);  // radius differs
  EXPECT_EQ(path.push(arc), sidestep::PathStatus::invalid_segment);
  arc.end_m = V(-0.2, 0, 0);  // half turn: no plane
  EXPECT_EQ(path.push(arc), sidestep::PathStatus::invalid_segment);
}

}  // namespace

namespace {

TEST(HumanBody, PoseGivesTheExpectedKeyPoints) {
  sidestep::HumanBodyDims<double> d;
  sidestep::HumanBodyPose<double> p;
  p.x_m = 1.0;
  p.y_m = 0.5;
  p.yaw_rad = M_PI;  // facing -x, towards the robot
  // Right arm raised forward to horizontal, elbow straight: the hand points at the robot.
  p.right.elevation = M_PI / 2;
  // Left arm hanging, elbow bent 90 degrees: the forearm points forward.
  p.left.elbow = M_PI / 2;
  const auto k = sidestep::skeleton_from_pose(d, p);
  EXPECT_TRUE(k.torso_bottom.isApprox(V(1.0, 0.5, 0.9)));
  // Facing -x, the right shoulder is at +y.
  EXPECT_TRUE(k.shoulder[1].isApprox(V(1.0, 0.7, 1.45), 1e-12));
  EXPECT_TRUE(k.hand[1].isApprox(V(1.0 - 0.63, 0.7, 1.45), 1e-12));
  EXPECT_TRUE(k.shoulder[0].isApprox(V(1.0, 0.3, 1.45), 1e-12));
  EXPECT_TRUE(k.elbow[0].isApprox(V(1.0, 0.3, 1.15), 1e-12));
  EXPECT_TRUE(k.hand[0].isApprox(V(1.0 - 0.33, 0.3, 1.15), 1e-12));
}

TEST(HumanBody, ArmSegmentsKeepTheirLengths) {
  sidestep::HumanBodyDims<double> d;
  for (double e = 0; e <= M_PI; e += 0.3) {
    for (double az = -1; az <= 1.5; az += 0.5) {
      for (double el = 0; el <= 2.5; el += 0.5) {
        sidestep::HumanBodyPose<double> p;
        p.yaw_rad = az * 0.7;
        p.left = {e, az, el};
        p.right = {e, -az, el};
        const auto k = sidestep::skeleton_from_pose(d, p);
        for (int s = 0; s < 2; ++s) {
          ASSERT_NEAR((k.elbow[s] - k.shoulder[s]).norm(), d.upper_arm_m, 1e-12);
          ASSERT_NEAR((k.hand[s] - k.elbow[s]).norm(), d.forearm_m, 1e-12);
        }
      }
    }
  }
}

}  // namespace
