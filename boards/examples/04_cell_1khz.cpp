// Example 04: the cell at 1 kHz, and what it does when the sensor goes blind.
//
// The core's CellController (path, goal point, modes, stops, the person
// policy and the law) drives an LBR iiwa 7 R800 at 1 kHz (FRI's rate) along
// a 0.6 m line while a co-worker's forearm rests 0.25 m below the path.
// From t = 2 s to 4.5 s the sensor reports nobody (an occlusion): the cell
// keeps the person, inflated at walking speed, and after the 1 s timeout
// stops the robot with a ramp. When the person is seen again it resumes
// and finishes. Time is integer nanoseconds. Prints what happened and exits
// non-zero unless: the robot never came within d_cr of the real forearm,
// it stopped during the blind spell, and it reached the end of the path.
#include <cstdio>
#include <memory>

#include "sidestep/core/sidestep.hpp"

int main() {
  using V = Eigen::Vector3d;
  const auto robot =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric,
                                  sidestep::Frame<double>::translation({0, 0, 0.10}));
  sidestep::CellInput<double, 7> in;
  in.q_rad << -0.6, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0;
  sidestep::KinematicsData<double, 7> kin;
  sidestep::forward_kinematics(robot.chain, in.q_rad, kin);
  const V start = kin.tcp.p, end = start + V(0, 0.6, 0);
  sidestep::Path<double, 16> path;
  if (path.push({start, end, 0.15, true}) != sidestep::PathStatus::ok) return 2;
  sidestep::CellConfig<double> cfg;  // documented defaults: 1.6 m/s, 1 s timeout, 0.2 s ramp
  const sidestep::AvoidanceParams<double> params;
  // The cell holds the path, the model and the step's workspace: build it once.
  auto cell = std::make_unique<sidestep::CellController<double, 7, 16>>();
  if (!cell->make(robot, params, cfg, path).ok()) return 2;

  sidestep::ObstacleSet<double> forearm;
  const V mid = start + V(0, 0.3, -0.25);
  if (!forearm.push({mid - V(0.3, 0, 0), mid + V(0.1, 0, 0), 0.05})) return 2;
  sidestep::ObstacleSet<double> nobody;

  sidestep::CellOutput<double, 7> out;
  in.dt_ns = 1'000'000;
  double min_real = 1e9, t_stop = -1, t_resume = -1, t_done = -1;
  for (std::int64_t k = 0; k < 12'000; ++k) {
    in.t_ns = k * in.dt_ns;
    const double t = double(in.t_ns) * 1e-9;
    const bool blind = t >= 2.0 && t < 4.5;
    in.report = blind ? sidestep::SensorReport::empty : sidestep::SensorReport::people;
    if (cell->step(in, blind ? nobody : forearm, out) != sidestep::StepStatus::ok) return 1;
    // The distance to the real forearm, from the capsules the step placed.
    sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> md;
    if (sidestep::min_distance(cell->data().robot, forearm, md) != sidestep::DistanceStatus::ok) return 1;
    min_real = std::min(min_real, md.closest.distance);
    if (out.stop_reason == sidestep::StopReason::person_lost && t_stop < 0) t_stop = t;
    if (t_stop >= 0 && t_resume < 0 && out.stop_reason == sidestep::StopReason::none) t_resume = t;
    if (cell->goal().finished && t_done < 0 && (cell->data().kin.tcp.p - end).norm() < 0.005) t_done = t;
    in.q_rad += out.qd_cmd * 0.001;
    in.qd_radps = out.qd_cmd;
  }
  std::printf("example 04 (cell at 1 kHz): closest approach to the real forearm %.3f m (d_cr %.3f m)\n", min_real,
              params.d_cr_m);
  std::printf("  blind from 2.0 s: stopped for a lost person at %.3f s, resumed at %.3f s, path done at %.3f s\n",
              t_stop, t_resume, t_done);
  const bool ok = min_real > params.d_cr_m && t_stop >= 3.0 && t_stop < 3.1 && t_resume >= 4.5 && t_done > 0;
  std::printf("%s\n", ok ? "PASS" : "FAIL");
  return ok ? 0 : 1;
}
