// boards/common: a board description, the data of one cell. What describes
// the cell (robot, tool, start pose, gains, the nominal path, the cell's
// logic and its person policy, the laser scanner's mount) is here; what
// describes a test (the human's script, criteria, duration) is the
// scenario's (boards/sim/scenario.hpp), which names or embeds a board.
//
// One schema and one loader (yaml-cpp), with errors that name the file and
// the field, for sidestep-sim and sidestep-cell (boards/cell). Board files
// live in boards/cells/ (format in docs/scenarios.md). Units: m, s, rad
// (degrees only where the key says _deg); robot base frame.
#pragma once

#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include "sidestep/boards/devices.hpp"
#include "sidestep/core/sidestep.hpp"

namespace YAML {
class Node;
}

namespace sidestep::boards {

using V3 = Eigen::Vector3d;

/// The cell's laser scanner (used with --human-source laser). The last
/// three groups describe the simulated scene, not the scanner.
struct LaserSetup {
  double x_m = 0.45, y_m = 0.0;        ///< robot base frame
  double height_above_floor_m = 0.30;  ///< scan plane: shin height
  double yaw_rad = 0.0;                ///< the scanner's forward axis
  double rate_hz = 15.0;
  /// The tracker's base-position error bound for d_cr_effective: the p95
  /// measured through the real driver in the simulation (docs/scenarios.md,
  /// 4 cm in config3 at 25 Hz; ctest requires <= 6 cm). Not a worst case:
  /// where a walking person turns, single scans err by up to 0.23 m.
  double error_bound_m = 0.06;
  /// The laser person's arms (laser.person_arms_deg: elevation, azimuth,
  /// elbow; core/human.hpp's ArmAngles): a scanner at shin height cannot
  /// see them, so the cell assumes both reach horizontally towards the
  /// robot, the worst case at the working height.
  ArmAngles<double> person_arms{1.5707963267948966, 0.0, 0.0};
  bool cola_a = false;     ///< CoLa A instead of B on the link
  bool table_legs = true;  ///< simulation: the robot table's four legs (5 cm) are in the scene
  double table_half_x_m = 0.30, table_half_y_m = 0.40;
  double noise_m = 0.01;  ///< simulation: half-width of the (seeded) range noise
  /// Simulation: an occlusion, from..until (s) the person's legs are not in the scans.
  double occluded_from_s = -1, occluded_until_s = -1;
};

/// One bit of the safety gateway's TxPDOs (drivers/flexisoft_gcan's BitRef).
struct SafetyBit {
  int pdo = 1, byte = 0, bit = 0;  ///< TxPDO 1-4, byte 0-7, bit 0-7
};

/// The safety controller behind its CANopen gateway (the board's
/// `safety_io:` keys, with a `flexisoft_gcan` device). The bits' meanings
/// are the safety logic's, so the board names each; none has a default.
/// The process data's age limit is the device's stale_after_s, the
/// reduced-speed cap is cell.safety.
struct SafetyIoSetup {
  int gateway_node = 3;           ///< the gateway's node id, 1-127
  int master_node = 1;            ///< the cell's heartbeat node id, 1-127
  int sync_ms = 10;               ///< the SYNC period: the TxPDOs' rate
  int heartbeat_ms = 20;          ///< the cell's heartbeat period
  int gateway_heartbeat_ms = 20;  ///< written to the gateway's 1017h
  int gateway_consumer_ms = 100;  ///< written to its 1016h:01 (the cell's heartbeat lost after this)
  int consumer_timeout_ms = 100;  ///< the gateway's heartbeat lost after this
  SafetyBit emergency_stop, protective_stop, acknowledge;
  bool has_reduced_speed = false;
  SafetyBit reduced_speed;
};

struct Board {
  std::string board_name;    ///< the board's `name`
  std::string board_source;  ///< its file, or "embedded"
  double rate_hz = 25;       ///< control rate (DirectServo 25 Hz; FRI up to 1 kHz)
  IiwaVariant variant = IiwaVariant::lbr_iiwa_7_r800;
  IiwaFlange flange = IiwaFlange::media_flange_electric;
  V3 tool_m = V3(0, 0, 0.10);                        ///< TCP in the flange frame
  VecN<double, 7> q0_rad = VecN<double, 7>::Zero();  ///< start pose (jogged to the path's start)
  AvoidanceParams<double> params{};
  std::vector<PathSegment<double>> path;
  /// The cell's logic (core/cell.hpp): the automotive goal hold, the
  /// working-segment guard, the stop strategy's separation and ramp, and
  /// the person policy. The strategy itself is chosen per run.
  CellConfig<double> cell{};
  LaserSetup laser{};
  /// floor_z_m: the floor in the robot base frame (m). The laser's scan
  /// height is measured from it and the laser person stands on it. Unset: a
  /// simulation takes its scenario's floor (sidestep-cell refuses a laser
  /// without it).
  std::optional<double> floor_z_m;
  /// The body-worn IMUs (used with --human-source sensors): the board's
  /// `imu_suit` keys set the calibration pose and the error model of the
  /// body estimate (docs/body-estimate.md); the body's dimensions, the
  /// floor and the error budget in it are the scenario's and the cell's.
  BodyEstimateConfig<double> imu_suit{};
  /// imu_suit.link: the suit's default device with --human-source sensors
  /// (technaid, xbus or liberty; --imu-link overrides it).
  std::string imu_link = "technaid";
  /// imu_suit.calibration_heading_deg: the heading (robot base frame, about
  /// +z from +x) the commissioning has the person face in the calibration
  /// pose (N or T, imu_suit.calibration_pose); the estimators are
  /// calibrated with it, never with a measured yaw. Unset: a simulation
  /// has the person face where their script starts (a real cell must set
  /// it).
  std::optional<double> calibration_heading_rad;
  /// The six-degree-of-freedom tracker (a Polhemus Liberty, imu_suit.link
  /// liberty): the board's `tracker` keys set its source's pose and its
  /// error model (docs/body-estimate.md). `error_budget_m` in it is the
  /// share of the bound the cell adds to d_cr; by default the largest arm
  /// capsule's bound, so that the arms keep their radii.
  TrackerBodyConfig<double> tracker{};
  /// The board's `devices:` and `layout:` (devices.hpp): what sidestep-cell
  /// opens, and where its threads run.
  CellDevices devices{};
  /// The safety controller (with a flexisoft_gcan device; its `safety_io:` keys).
  std::optional<SafetyIoSetup> safety_io;
};

/// Which of the board's sensors estimates the person (sidestep-sim's
/// --human-source; the cell program's person sensors).
enum class PersonSensor : unsigned char {
  truth,     ///< the simulation's ground truth: no error, no latency
  laser,     ///< the laser scanner's leg track (LaserSetup)
  imu_suit,  ///< the IMU suit on the laser's base (the body from the IMUs, the base from the scanner)
  tracker,   ///< the six-degree-of-freedom tracker (TrackerBodyConfig)
};

/// The human estimate's bounds the cell adds to d_cr (EstimateBounds), as
/// the board's sensors make them: the laser's base error bound and one scan
/// period of age (the IMU suit rides on the laser's base); the tracker's
/// error budget and one record period at 240 Hz. The board's own
/// person_estimate keys, where larger, win.
[[nodiscard]] EstimateBounds<double> estimate_bounds(const Board& b, PersonSensor sensor);

/// Reads the board keys of `node` into `out` (defaults where a key is
/// absent). `where` prefixes every field name in errors ("" for a board
/// file, "board." for one embedded in a scenario). False and a message
/// naming the field on any error.
[[nodiscard]] bool parse_board(const YAML::Node& node, const std::string& where, Board& out, std::string& error);

/// Loads a board file: NAME (boards/cells/NAME.yaml) or a path. On error
/// returns nullopt and a message naming the file and the field.
[[nodiscard]] std::optional<Board> load_board(const std::string& name_or_path, std::string& error);

/// The folder of the shipped board files: the source tree's where it exists (a
/// build), otherwise the installed ones (share/sidestep/cells: the package).
[[nodiscard]] std::string cells_dir();

/// The first key of the map `node` that is not in `allowed`, or "" if all
/// are known (a misspelt key is an error, never silently a default).
[[nodiscard]] std::string unknown_key(const YAML::Node& node, std::initializer_list<const char*> allowed);

/// Field-named readers shared by the board and scenario loaders. They throw
/// FieldError (a message that starts with the field) where yaml-cpp's
/// as<T>(fallback) would silently return the fallback for a value that does
/// not convert. Numbers must be finite. An absent node gives `fallback`; the
/// overloads without one require the field.
struct FieldError {
  std::string what;
};
[[nodiscard]] double read_number(const YAML::Node& n, const std::string& field, double fallback);
[[nodiscard]] double read_number(const YAML::Node& n, const std::string& field);
[[nodiscard]] bool read_flag(const YAML::Node& n, const std::string& field, bool fallback);
[[nodiscard]] std::string read_text(const YAML::Node& n, const std::string& field, const std::string& fallback);

/// Sets one AvoidanceParams field by name ("k1_mps", 0). False if unknown.
[[nodiscard]] bool set_param(AvoidanceParams<double>& p, const std::string& name, double value);
/// "closest_pair" or "all_pairs" (AvoidanceParams::repulsion); false for anything else.
[[nodiscard]] bool parse_repulsion(const std::string& text, RepulsionMode& out);

}  // namespace sidestep::boards
