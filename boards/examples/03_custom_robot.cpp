// Example 03: a robot of your own.
//
// The core is templated on the number of joints: here a 3-joint planar arm
// (links 0.4, 0.3 and 0.15 m, joints about +z), described by its modified-DH
// table, joint limits and two capsules, reaches across a post that stands
// in its way. The law runs at 100 Hz. Prints the closest approach and the
// final error; exits non-zero if the arm came within d_cr or missed the goal.
#include <cstdio>

#include "sidestep/core/sidestep.hpp"

int main() {
  using V = Eigen::Vector3d;
  constexpr int N = 3;
  sidestep::RobotModel<double, N> arm;
  // Modified DH, row i = joint i+1: (alpha_{i-1}, a_{i-1}, d_i, theta_i).
  arm.chain.set_dh(0, 0.0, 0.0, 0.0, 0.0);
  arm.chain.set_dh(1, 0.0, 0.40, 0.0, 0.0);
  arm.chain.set_dh(2, 0.0, 0.30, 0.0, 0.0);
  arm.chain.tool = sidestep::Frame<double>::translation({0.15, 0, 0});
  for (int i = 0; i < N; ++i) {
    arm.q_min_rad[i] = -2.8;
    arm.q_max_rad[i] = 2.8;
    arm.qd_max_radps[i] = 1.5;
  }
  arm.n_capsules = 3;
  arm.capsules[0] = {1, V(0, 0, 0), V(0.40, 0, 0), 0.04};  // link 1, in its own frame
  arm.capsules[1] = {2, V(0, 0, 0), V(0.30, 0, 0), 0.035};
  arm.capsules[2] = {3, V(0, 0, 0), V(0.15, 0, 0), 0.03};
  sidestep::AvoidanceParams<double> params;
  sidestep::ControllerModel<double, N> cm;
  if (const auto d = sidestep::ControllerModel<double, N>::make(arm, params, cm); !d.ok()) {
    std::printf("invalid model: status %d, field %d, element %d\n", int(d.status), int(d.model), d.element);
    return 2;
  }

  // From (0.6, -0.4) to (0.6, 0.4) along a line; a post (r = 4 cm) at (0.74, 0.02), just outside the line.
  sidestep::StepInput<double, N> in;
  in.q_rad << -0.9, 0.9, 0.6;
  sidestep::KinematicsData<double, N> kin;
  sidestep::forward_kinematics(arm.chain, in.q_rad, kin);
  const V start = kin.tcp.p, end(0.6, 0.4, 0.0);
  sidestep::Path<double, 2> path;
  if (path.push({start, end, 0.2, true}) != sidestep::PathStatus::ok) return 2;
  sidestep::ObstacleSet<double> post;
  if (!post.push({V(0.74, 0.02, -0.5), V(0.74, 0.02, 0.5), 0.04})) return 2;

  sidestep::ControllerState<double> state;
  sidestep::ControllerData<double, N> data;
  sidestep::StepOutput<double, N> out;
  sidestep::GoalPoint<double> goal;
  in.dt_ns = 10'000'000;
  double min_d = 1e9;
  for (int k = 0; k < 1000; ++k) {
    in.t_ns = k * in.dt_ns;
    in.goal_m = sidestep::goal_position(path, goal);
    if (sidestep::control_step(cm, state, data, in, post, out) != sidestep::StepStatus::ok) return 1;
    min_d = std::min(min_d, out.d_min_m);
    in.q_rad += out.qd_cmd * 0.01;
    in.qd_radps = out.qd_cmd;
    sidestep::advance_goal(path, 0.01, false, goal);
  }
  sidestep::forward_kinematics(arm.chain, in.q_rad, kin);
  const double err = (kin.tcp.p - end).norm();
  std::printf(
      "example 03 (3-joint planar arm, 100 Hz): start (%.3f, %.3f), closest approach to the post %.3f m "
      "(d_cr %.3f m), final error %.4f m\n",
      start.x(), start.y(), min_d, params.d_cr_m, err);
  const bool ok = min_d > params.d_cr_m && err < 0.005;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
