// boards/sim: randomised campaigns over a base scenario.
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "sim.hpp"

namespace sidestep::sim {

/// Limits of the randomised human (ISO 13855 speeds).
struct CampaignLimits {
  double walk_speed_max_mps = 1.6;
  double walk_speed_min_mps = 0.8;
  double hand_speed_max_mps = 2.0;
  double hand_speed_min_mps = 0.5;
  int hesitations_max = 2;
  /// People per run, drawn uniformly (the first always reaches in; each
  /// other one reaches in or walks past the robot, even odds).
  int people_min = 1;
  int people_max = 1;
};

/// Replaces the base scenario's people with people_min..people_max random
/// ones. The first walks in from a random direction to a point in reach of
/// a random point near a CA segment, reaches for it (peak hand speed as
/// drawn), hesitates back and forth 0..2 times, holds, withdraws, walks
/// out; each other one does the same at their own target, or walks past
/// the robot. Deterministic for (base, seed, run, limits); with one person
/// the same as before there were several. A person who at t = 0 would not
/// be beyond the robot's protective separation distance at their speed
/// (StartRule: S_p(0) and d_cr from the robot's start pose; computed here
/// when null) is drawn again from the same stream, and `redraws` (if
/// given) counts them.
[[nodiscard]] Scenario randomise(const Scenario& base, std::uint64_t seed, int run, const CampaignLimits& lim,
                                 const StartRule* rule = nullptr, int* redraws = nullptr);

struct CampaignResult {
  int runs = 0;
  int contacts[2] = {0, 0};  ///< [avoid, stop]
  /// Runs with at least one cycle below d_cr, and those cycles in all runs:
  /// the promise is 0, a contact is only the worst of them.
  int runs_below_critical[2] = {0, 0};
  long long steps_below_critical[2] = {0, 0};
  /// Runs with a cycle below d_cr while the robot moved towards the person
  /// (Summary::steps_below_critical_robot_approaching).
  int runs_below_critical_robot_approaching[2] = {0, 0};
  int worst_run[2] = {-1, -1};           ///< the run with the smallest d_min - d_cr
  int runs_supervisor_stop[2] = {0, 0};  ///< runs where the supervisor's protective stop acted
  int runs_supervisor_slow[2] = {0, 0};  ///< runs where it slowed the robot
  int first_supervisor_stop_run[2] = {-1, -1};
  int runs_supervisor_acted[2] = {0, 0};  ///< runs where it changed the command
  int first_supervisor_acted_run[2] = {-1, -1};
  int runs_limits_scaled[2] = {0, 0};  ///< runs with a cycle whose gated command was scaled into the joint limits
  int completed[2] = {0, 0};
  double min_margin_m[2] = {1e9, 1e9};  ///< min over runs of d_min - d_cr
  std::vector<double> penalty_s[2];     ///< completion time - nominal, completed runs
  /// The path-bound reference's penalty per run (Summary::path_bound_time_s
  /// - nominal; the people's alone, the same for both strategies).
  std::vector<double> path_bound_penalty_s;
  /// The task-bound reference's (Summary::task_bound_time_s - nominal): a
  /// lower bound for any strategy.
  std::vector<double> task_bound_penalty_s;
  /// Maxima over the runs: overshoot past the path's end, deviation off a
  /// CA-off segment (entry included), commanded joint acceleration.
  double max_overshoot_m[2] = {0, 0}, max_working_deviation_m[2] = {0, 0}, max_joint_accel_rad_s2[2] = {0, 0};
  double max_command_accel_ratio[2] = {0, 0}, max_command_jerk_ratio[2] = {0, 0};  ///< of the model's bounds
  /// The board's fixtures: the smallest margin beyond a clearance over the
  /// runs (m; 1e9: none), runs with a cycle inside one, and the largest
  /// final distance of the TCP from the path's end (m).
  double min_fixture_margin_m[2] = {1e9, 1e9}, max_final_error_m[2] = {0, 0};
  int runs_inside_fixture[2] = {0, 0};
  long long redraws = 0;  ///< people drawn again: within S_p(0) (or d_cr) of the robot's start pose at t = 0
  int runs_redrawn = 0;   ///< runs with at least one redraw
  std::string json;
};

[[nodiscard]] CampaignResult run_campaign(const Scenario& base, int runs, std::uint64_t seed, double rate_hz,
                                          const std::string& out_dir, bool progress,
                                          const CampaignLimits& lim = CampaignLimits{});

}  // namespace sidestep::sim
