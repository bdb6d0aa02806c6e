// boards/sim: a cell scenario, loaded from a YAML file (format in
// docs/scenarios.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sidestep/core/sidestep.hpp"

namespace sidestep::sim {

using V3 = Eigen::Vector3d;

struct HumanKeyframe {
  double t_s = 0;
  HumanBodyPose<double> pose{};
};

struct Criteria {
  std::optional<double> min_distance_above_m;    ///< every step: d_min > this (default d_cr)
  std::optional<double> min_distance_at_most_m;  ///< closest approach <= this (the human was in the way)
  bool goal_reached = true;                      ///< TCP within final_error_at_most_m of the path end
  double final_error_at_most_m = 0.005;
  std::optional<double> completion_time_at_most_s;
  std::optional<std::pair<double, double>> reaction_distance_m;  ///< d_min when the robot starts to move
  std::optional<double> reaction_speed_mps;  ///< TCP speed that counts as "starts to move" (default 0.02)
};

/// The laser scanner of the cell (used with --human-source laser).
struct LaserSetup {
  double x_m = 0.45, y_m = 0.0;        ///< robot base frame
  double height_above_floor_m = 0.30;  ///< scan plane: shin height
  double yaw_rad = 0.0;                ///< the scanner's forward axis
  double rate_hz = 15.0;
  bool cola_a = false;     ///< CoLa A instead of B on the loopback link
  bool table_legs = true;  ///< the robot table's four legs (5 cm) are in the scene
  double table_half_x_m = 0.30, table_half_y_m = 0.40;
  double noise_m = 0.01;  ///< half-width of the (seeded) range noise
  /// An occlusion: from..until (s) the person's legs are not in the scans.
  double occluded_from_s = -1, occluded_until_s = -1;
};

struct Scenario {
  std::string name, description, source;
  double rate_hz = 25;
  double duration_s = 10;
  IiwaVariant variant = IiwaVariant::lbr_iiwa_7_r800;
  IiwaFlange flange = IiwaFlange::media_flange_electric;
  V3 tool_m = V3(0, 0, 0.10);
  VecN<double, 7> q0_rad = VecN<double, 7>::Zero();
  AvoidanceParams<double> params{};
  std::vector<PathSegment<double>> path;
  HumanBodyDims<double> dims{};
  std::vector<HumanKeyframe> keyframes;
  /// The cell's logic (core/cell.hpp): the automotive goal hold, the
  /// working-segment guard (not in the paper, which relies on the iiwa's own
  /// collision detection there), the stop strategy's separation and ramp,
  /// and the policy for a person the sensor no longer reports. The
  /// strategy itself is chosen per run (RunOptions).
  CellConfig<double> cell{};
  Criteria criteria{};
  LaserSetup laser{};
};

/// Loads a scenario: NAME (a file in the shipped scenarios folder) or a path.
/// On error returns nullopt and a message naming the file and the field.
[[nodiscard]] std::optional<Scenario> load_scenario(const std::string& name_or_path, std::string& error);

/// Sets one AvoidanceParams field by name ("k1_mps=0"). False if unknown.
[[nodiscard]] bool set_param(AvoidanceParams<double>& p, const std::string& name, double value);

/// The folder of the shipped scenarios.
[[nodiscard]] std::string scenarios_dir();

}  // namespace sidestep::sim
