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
