// boards/sim: a scenario, a test of one cell, loaded from a YAML file
// (format in docs/scenarios.md). It names (`board: NAME`, a file in
// boards/cells/) or embeds (`board: {...}`) the board it runs on.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sidestep/boards/board.hpp"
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
  std::optional<double> overshoot_at_most_m;                     ///< the TCP past the path's end (Summary::overshoot_m)
  std::optional<double> working_deviation_at_most_m;             ///< off a CA-off segment, entry included
  std::optional<std::pair<double, double>> reaction_distance_m;  ///< d_min when the robot starts to move
  std::optional<double> reaction_speed_mps;  ///< TCP speed that counts as "starts to move" (default 0.02)
};

using boards::LaserSetup;

/// One person's script: their body and where they are when.
struct HumanScript {
  HumanBodyDims<double> dims{};
  std::vector<HumanKeyframe> keyframes;
};

/// The most people a scenario holds: five capsules each in the cell's
/// obstacle set (kMaxObstacles).
inline constexpr int kMaxScenarioHumans = kMaxObstacles / kHumanCapsules;

/// A test of a cell: the board it runs on (the base: robot, path, gains,
/// the cell's logic, the scanner), and what the test adds: the people's
/// scripts (`human:` for one, `humans:` for a list; person i is body i),
/// the criteria and the duration.
struct Scenario : boards::Board {
  std::string name, description, source;
  double duration_s = 10;
  std::vector<HumanScript> humans;  ///< at least one
  Criteria criteria{};
};

/// Loads a scenario: NAME (a file in the shipped scenarios folder) or a path.
/// On error returns nullopt and a message naming the file and the field.
[[nodiscard]] std::optional<Scenario> load_scenario(const std::string& name_or_path, std::string& error);

using boards::set_param;

/// The folder of the shipped scenarios.
[[nodiscard]] std::string scenarios_dir();

}  // namespace sidestep::sim
