// Example 01: closed loop around a point obstacle.
//
// An LBR iiwa 7 R800 moves its TCP 0.9 m along +y at 0.26 m/s, from
// (0.55, -0.4, 0.45) to (0.55, 0.5, 0.45) in the robot base frame. A static
// spherical obstacle (r = 5 cm) sits 12 cm below the path, 0.4 m from the
// start: the nominal path would hit it. The control law runs at 25 Hz, as
// with the iiwa's DirectServo, and its joint speed commands are integrated as
// position commands. The program prints the closest approach and the final
// error, and exits non-zero if the robot came closer than d_cr or missed the
// goal by more than 5 mm.
#include <cstdio>

#include "sidestep/core/sidestep.hpp"

int main() {
  using V = Eigen::Vector3d;
  const auto model =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric,
                                  sidestep::Frame<double>::translation({0, 0, 0.10}));
  const sidestep::AvoidanceParams<double> params;  // documented defaults
  // The model is checked once, here; the loop never re-checks it.
  sidestep::ControllerModel<double, 7> cm;
  if (const auto d = sidestep::ControllerModel<double, 7>::make(model, params, cm); !d.ok()) return 2;
  sidestep::ControllerData<double, 7> data;  // the step's workspace, built once
  sidestep::StepInput<double, 7> in;
  const V start(0.55, -0.4, 0.45), end(0.55, 0.5, 0.45);
  sidestep::ControllerState<double> state;
  sidestep::StepOutput<double, 7> out;
  sidestep::ObstacleSet<double> obstacles;

  // Jog to the start of the path with the law itself (no obstacle yet).
  in.q_rad << -0.6, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0;
  in.dt_ns = 1'000'000;  // 1 kHz; times are integer nanoseconds
  in.goal_m = start;
  for (int k = 0; k < 5000; ++k) {
    in.t_ns = k * in.dt_ns;
    if (sidestep::control_step(cm, state, data, in, obstacles, out) != sidestep::StepStatus::ok) return 2;
    in.q_rad += out.qd_cmd * 0.001;
  }
  state.reset();
  sidestep::KinematicsData<double, 7> kin;

  sidestep::Path<double, 1> path;
  if (path.push({start, end, 0.26, true}) != sidestep::PathStatus::ok) return 2;
  sidestep::GoalPoint<double> goal;
  const V centre(0.55, 0.0, 0.45 - 0.12);
  if (!obstacles.push({centre, centre, 0.05})) return 2;

  const double rate_hz = 25.0, dt = 1.0 / rate_hz;
  in.dt_ns = 40'000'000;
  double min_d = 1e9, t_min = 0;
  for (int k = 0; k < static_cast<int>(8.0 * rate_hz); ++k) {
    in.t_ns = k * in.dt_ns;
    in.goal_m = sidestep::goal_position(path, goal);
    const sidestep::StepStatus st = sidestep::control_step(cm, state, data, in, obstacles, out);
    if (st != sidestep::StepStatus::ok) {
      std::printf("control step failed: status %d\n", static_cast<int>(st));
      return 1;
    }
    if (out.d_min_m < min_d) {
      min_d = out.d_min_m;
      t_min = k * dt;
    }
    in.q_rad += out.qd_cmd * dt;
    in.qd_radps = out.qd_cmd;
    sidestep::advance_goal(path, dt, false, goal);
  }
  sidestep::forward_kinematics(model.chain, in.q_rad, kin);
  const double err = (kin.tcp.p - end).norm();
  std::printf(
      "example 01 (point obstacle, %.0f Hz): closest approach %.3f m at t = %.2f s "
      "(d_cr = %.3f m), final TCP error %.4f m\n",
      rate_hz, min_d, t_min, params.d_cr_m, err);
  const bool ok = min_d > params.d_cr_m && err < 0.005;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
