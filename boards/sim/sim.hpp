// boards/sim: one closed-loop run of a scenario.
#pragma once

#include <algorithm>

#include <string>
#include <vector>

#include "robot_links.hpp"
#include "scenario.hpp"

namespace sidestep::sim {

enum class Strategy { avoid, stop };
/// Where the controller's human comes from: the scenario's ground truth,
/// or the laser path (emulated TiM781S on loopback, the real driver, leg
/// perception) for the base position, the arms still from ground truth.
enum class HumanSource { truth, laser, sensors };
/// How the IMU suit reaches the driver (--human-source sensors): five
/// Tech-IMUs on an in-process CAN bus, or five Xsens MTis, each on its own
/// pty (as five Bluetooth /dev/rfcommN) through the Xbus driver.
enum class ImuLink { technaid_can, xbus_pty, liberty_pty };

struct RunOptions {
  Strategy strategy = Strategy::avoid;
  double rate_hz = 0;      ///< 0: the scenario's
  bool keep_trace = true;  ///< record every step (off for campaigns)
  HumanSource human_source = HumanSource::truth;
  /// The robot: in process, or behind the KST or FRI driver and its emulator.
  RobotLinkKind robot_link = RobotLinkKind::direct;
  ImuLink imu_link = ImuLink::technaid_can;
  /// Sensors path: the suit's samples are lost on their way to the body
  /// estimate from this time to that (s; a link dropout), none if from < 0.
  double sensor_dropout_from_s = -1, sensor_dropout_until_s = -1;
};

struct TraceRow {
  double t;
  VecN<double, 7> q, qd;
  V3 ee, goal;
  double ee_speed, d_min, v_rel;
  V3 p_robot, p_human;
  int robot_capsule, human_capsule, segment;
  const char* mode = "";
  double gamma, beta;
  bool hold;
  double d_cr_eff, gamma_threat, guard;
  const char* supervisor = "";  // never null: a null char* would stop the trace's stream
  double s_p, speed_scale;
  double path_ahead;    ///< on a working segment: the path ahead's distance to the nearest person (m; inf elsewhere)
  double limits_scale;  ///< CellOutput::limits_scale (1: the gated command was within the joint limits)
  /// The law's closest pair: its repulsion speed (gamma min(v_rep1 + v_rep2,
  /// v_rep_max), m/s) and the person's speed towards the robot along s
  /// (m/s); the pairs the all-pairs law took; the law's speed-limit factor
  /// and the joints its position limits slowed.
  double v_rep, human_towards;
  int pairs;
  double law_speed_scale;
  int position_limited;
  /// The scene of this cycle, for the replay page (capsules.csv): the
  /// robot's capsules at the measured q and the people's true capsules
  /// (five per person, HumanPart order), robot base frame.
  std::vector<Capsule<double>> robot, people;
};

struct Summary {
  std::string scenario, strategy;
  double rate_hz = 0;
  double min_distance_m = 1e9, critical_distance_m = 0;
  bool contact = false;
  int steps_below_critical = 0;  ///< cycles with the true d_min below d_cr (the promise: 0)
  /// Of these, the cycles in which the robot's closest point moved towards
  /// the person (faster than 1 mm/s): the others are a person walking into a
  /// robot that was at rest or moving away from them.
  int steps_below_critical_robot_approaching = 0;
  bool goal_reached = false;
  double completion_time_s = -1, nominal_time_s = 0, final_error_m = 0;
  /// The path-bound reference (s; -1: not within the run): a tool that
  /// follows the nominal path at its speeds and waits while the point it
  /// would move to next is within d_cr (plus the tool capsule's radius) of
  /// a person. Its time minus the nominal one is the time the people's
  /// reach covered the path still ahead: a lower bound on the penalty of
  /// any strategy that keeps the tool on the path and d_cr from people (the
  /// stop baseline); avoidance, which may leave the path on a CA segment,
  /// can beat it there.
  double path_bound_time_s = -1;
  /// The task-bound reference (s; -1: not within the run): the same tool,
  /// but through people on a CA segment (as if going round them cost
  /// nothing); it waits only where the next point of a CA-off segment, or
  /// the path's end, is within d_cr (plus its radius) of a person. Every
  /// strategy that does the task (the tool on a CA-off segment within its
  /// tolerance, at the path's end at last), keeps d_cr from people and
  /// whose goal moves no faster than the path's speeds waits at least as
  /// long: its time minus the nominal one is a lower bound on any
  /// strategy's penalty, avoidance's included.
  double task_bound_time_s = -1;
  /// Precision (m): the TCP past the path's end along the direction of
  /// arrival, once the goal is there and nobody is in the safety zone (0:
  /// never past); the TCP off the goal point while the goal moves along a
  /// working segment (CA off, nobody near), and where it starts or resumes
  /// moving there (both 0: no working segment).
  double overshoot_m = 0, working_deviation_m = 0, working_entry_m = 0;
  /// The board's fixtures (core/fixtures.hpp), on the true robot: the
  /// smallest margin beyond a clearance over the run (m; a robot capsule,
  /// or the TCP against a workpiece at clearance 0; 1e9: no fixtures), and
  /// the cycles more than 0.1 mm inside one (the promise: 0).
  double fixture_margin_m = 1e9;
  int steps_inside_fixture = 0;
  double max_joint_speed_ratio = 0, max_joint_accel_rad_s2 = 0, max_command_step_rad = 0;
  /// The cell's command against the robot model's bounds, the largest over
  /// joints and cycles of |qdd_j| / qdd_max_j and |qddd_j| / qddd_max_j
  /// (qdd, qddd: differences of the commanded speeds over the period; 0
  /// when the model has no bound).
  double max_command_accel_ratio = 0, max_command_jerk_ratio = 0;
  int max_pairs = 0;                ///< the most pairs the all-pairs repulsion took in one cycle
  long pairs_dropped = 0;           ///< pairs within reach it left out (more than kMaxRepulsionPairs)
  double reaction_distance_m = -1;  ///< d_min when the TCP first moved faster than the reaction speed
  int step_errors = 0;
  int commands_rejected = 0;        ///< commands the (simulated) robot link refused
  int steps_person_remembered = 0;  ///< cycles on a remembered (unseen, inflated) person
  int steps_person_stop = 0;        ///< cycles stopped by the person policy (lost person, no data)
  int steps_supervisor_slow = 0;    ///< cycles the supervisor slowed (d_min < S_p at the commanded speed)
  int steps_supervisor_stop = 0;    ///< cycles with the verdict protective_stop (d_min < S_p(0))
  double first_supervisor_stop_s = -1;
  /// Cycles the supervisor changed the command for a person's sake (not a
  /// fixture's: CellOutput::supervisor_acted), or its protective stop.
  int steps_supervisor_acted = 0;
  /// Cycles in which the gated command was scaled back into the law's joint
  /// limits (CellOutput::limits_scale < 1: the gate's projection had sped
  /// a joint up past them).
  int steps_limits_scaled = 0;
  std::string human_source = "truth";
  /// The robot link and what it counted (direct: commands only).
  std::string robot_link = "direct";
  std::uint64_t link_commands = 0, link_late = 0, link_robot_refused = 0;
  double link_round_trip_max_ms = 0;
  std::string link_stop_reason = "none";
  /// Laser source only: scans through the driver, base-position error
  /// (m) over the steps with an estimate, and steps with the person near
  /// (within 2.5 m) but no estimate.
  int laser_scans = -1, laser_scans_lost = 0, laser_steps_without_estimate = 0;
  double laser_error_p50_m = -1, laser_error_p95_m = -1, laser_error_max_m = -1, laser_first_estimate_s = -1;
  /// The IMU suit (--human-source sensors): samples through the Tech-IMU
  /// driver, the body estimate's capsule endpoint error against the truth
  /// and its bound (p50 / p95 / max), bound violations, conservative steps.
  /// Tech-IMU: polls, polls without reply, incomplete and implausible
  /// samples; Xbus: packet-counter gaps (imu_missed), checksum errors and
  /// MTData2 that did not parse (imu_implausible), lockstep waits on the ptys.
  std::string imu_link = "technaid";
  long long imu_samples = -1, imu_polls = 0, imu_no_reply = 0, imu_incomplete = 0, imu_implausible = 0;
  long long imu_missed = 0, imu_checksum_errors = 0, imu_lockstep_timeouts = 0;
  long long imu_dropped = 0;  ///< samples lost in a --sensor-dropout
  double body_error_p50_m = -1, body_error_p95_m = -1, body_error_max_m = -1;
  double body_bound_p50_m = -1, body_bound_max_m = -1;
  int body_bound_exceeded = 0, body_chain_bound_exceeded = 0, body_steps_conservative = 0, body_steps = 0;
  /// The calibration step (sensors path): the commissioned pose and heading,
  /// when (simulated s, before the run's t = 0), the sensors it calibrated.
  std::string calibration_pose;
  double calibration_heading_deg = 0, calibration_t_s = 0;
  int calibration_sensors = -1;
  bool passed = false;
  std::vector<std::string> failed;
};

struct RunResult {
  Summary summary;
  std::vector<TraceRow> trace;
  std::vector<Capsule<double>> human_at_closest;  ///< the five capsules at the closest approach
  std::vector<V3> nominal;                        ///< the nominal path, sampled
  double floor_z_m = 0;                           ///< the floor in the robot base frame (the first person's)
  bool floor_known = false;                       ///< false: no person, no floor height
};

/// The human's pose at time t: keyframes with smooth (C1, zero velocity at
/// each keyframe) interpolation; before the first and after the last it
/// holds still.
[[nodiscard]] HumanBodyPose<double> human_pose_at(const HumanScript& s, double t);
/// The person's skeleton at t and its endpoint velocities (central
/// differences over 1 ms).
void human_at(const HumanScript& s, double t, HumanSkeleton<double>& pose, HumanSkeleton<double>& vel);
/// Jogs the TCP from `q` to `target` with the law itself (no human), at
/// 1 kHz: the pose a run starts from (the robot at the path's start). With
/// the default parameters, whatever --set says: a parameter sweep starts
/// every run from the same pose, so its runs differ by the law alone.
[[nodiscard]] VecN<double, 7> settle(const RobotModel<double, 7>& m, VecN<double, 7> q, const Vec3<double>& target);

[[nodiscard]] RunResult run(const Scenario& s, const RunOptions& opt);

/// The robot's capsules at its start pose: the scenario's q0 jogged to the
/// path's start, as run() starts it (an empty set for a scenario without
/// a path).
[[nodiscard]] RobotCapsuleSet<double> robot_start_capsules(const Scenario& s);
/// The smallest distance (m) from `person` at t = 0 to those capsules (0
/// where they overlap; infinite for an empty set).
[[nodiscard]] double start_clearance_m(const RobotCapsuleSet<double>& robot, const HumanScript& person);
/// The fastest point of `person`'s body at t = 0 (m/s): their approach
/// speed, at most.
[[nodiscard]] double start_speed_mps(const HumanScript& person);

/// Where a campaign may place a person at t = 0: beyond the robot's
/// protective separation distance S_p(0) at their speed, as the scenario's
/// cell computes it (its supervisor terms, stopping time and shaper, the
/// board's rate, the true person's estimate bounds), kept beyond d_cr as
/// the supervisor's gate keeps it: d_cr + S_p(0).
/// S_p(0) is linear in the person's speed: rest + per_speed * v.
struct StartRule {
  RobotCapsuleSet<double> robot{};  ///< the robot at its start pose (empty: no rule)
  double d_cr_m = 0;
  double s_p_rest_m = 0;       ///< S_p(0) for a person standing still
  double s_p_per_speed_s = 0;  ///< its growth with the person's speed (T_r + T_s)
  /// The separation a person at `speed_mps` needs at t = 0 (m).
  [[nodiscard]] double required_m(double speed_mps) const {
    return d_cr_m + s_p_rest_m + s_p_per_speed_s * std::max(speed_mps, 0.0);
  }
  /// Clearance minus what is required (> 0: the person may start there).
  [[nodiscard]] double margin_m(const HumanScript& person) const {
    return start_clearance_m(robot, person) - required_m(start_speed_mps(person));
  }
};
/// The scenario's rule (an empty robot where the cell cannot be made).
[[nodiscard]] StartRule start_rule(const Scenario& s);

/// Writes trace.csv, summary.json, human_at_closest.csv and nominal_path.csv.
/// Returns an empty string or an error message.
[[nodiscard]] std::string write_outputs(const RunResult& r, const std::string& dir);

[[nodiscard]] std::string summary_json(const Summary& s);

}  // namespace sidestep::sim
