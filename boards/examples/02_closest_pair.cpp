// Example 02: read the closest human-robot pair after a step.
//
// An LBR iiwa 7 R800 in a work pose, a co-worker (five capsules) standing in
// front of it with the right forearm reaching towards the tool. One control
// step; then everything about the pair is read from the step's output and
// its workspace (ControllerData), without recomputing kinematics: which
// robot capsule and which body part, the distance, both surface points, the
// repulsion direction, and each robot capsule's own nearest body part.
// Exits non-zero if the numbers disagree with each other.
#include <cmath>
#include <cstdio>

#include "sidestep/core/sidestep.hpp"

int main() {
  using V = Eigen::Vector3d;
  const auto robot =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric,
                                  sidestep::Frame<double>::translation({0, 0, 0.10}));
  sidestep::ControllerModel<double, 7> cm;
  if (!sidestep::ControllerModel<double, 7>::make(robot, sidestep::AvoidanceParams<double>{}, cm).ok()) return 2;

  // The co-worker: 1.5 m in front of the robot, facing it, right hand out.
  sidestep::HumanBodyPose<double> pose;
  pose.x_m = 1.5;
  pose.yaw_rad = 3.14159265358979;  // faces -x, towards the robot
  pose.floor_z_m = -0.9;            // the robot stands on a 0.9 m table
  pose.right = {1.4, 0.0, 0.3};     // raised forward, elbow slightly bent
  const auto skeleton = sidestep::skeleton_from_pose(sidestep::HumanBodyDims<double>{}, pose);
  sidestep::ObstacleSet<double> human;
  if (!sidestep::human_capsules(skeleton, sidestep::HumanSkeleton<double>{}, sidestep::HumanDimensions<double>{},
                                human)) {
    return 2;
  }

  sidestep::StepInput<double, 7> in;
  in.q_rad << 0.0, 0.7, 0.0, -1.3, 0.0, 1.1, 0.0;
  in.dt_ns = 40'000'000;  // 25 Hz
  sidestep::ControllerState<double> state;
  sidestep::ControllerData<double, 7> data;
  sidestep::StepOutput<double, 7> out;
  in.goal_m = V(0.5, 0.0, 0.4);
  if (sidestep::control_step(cm, state, data, in, human, out) != sidestep::StepStatus::ok) return 1;

  const char* robot_names[] = {"R1 upper arm", "R2 forearm", "R3 wrist+tool"};
  const char* human_names[] = {"left upper arm", "left forearm", "right upper arm", "right forearm", "torso+head"};
  std::printf("closest pair: robot %s - human %s, d_min %.4f m\n", robot_names[out.robot_capsule],
              human_names[out.obstacle_capsule], out.d_min_m);
  std::printf("  robot point (%.3f, %.3f, %.3f) m, human point (%.3f, %.3f, %.3f) m, s = (%.3f, %.3f, %.3f)\n",
              out.p_robot.x(), out.p_robot.y(), out.p_robot.z(), out.p_obstacle.x(), out.p_obstacle.y(),
              out.p_obstacle.z(), out.s.x(), out.s.y(), out.s.z());
  std::printf("  TCP (%.3f, %.3f, %.3f) m, from the step's workspace\n", data.kin.tcp.p.x(), data.kin.tcp.p.y(),
              data.kin.tcp.p.z());
  for (int i = 0; i < data.robot.size(); ++i) {
    std::printf("  %-14s nearest %-16s %.4f m\n", robot_names[i], human_names[data.distance.robot_min_obstacle[i]],
                data.distance.robot_min[i]);
  }
  // Consistency: the surface points are d_min apart along s, and the pair's
  // robot capsule has the smallest per-capsule minimum.
  const double gap = (out.p_obstacle - out.p_robot).norm();
  bool ok = std::abs(gap - out.d_min_m) < 1e-9 && (out.p_obstacle - out.p_robot).normalized().dot(-out.s) > 1 - 1e-9;
  for (int i = 0; i < data.robot.size(); ++i) ok = ok && data.distance.robot_min[i] >= out.d_min_m;
  ok = ok && data.distance.robot_min[out.robot_capsule] == out.d_min_m;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
