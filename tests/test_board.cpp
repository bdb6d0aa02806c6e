// The board loader (boards/common), on every preset: the industrial-PC
// cell reads the same files as sidestep-sim, so the loader is tested where
// the cell runs (x86_64-ipc natively, aarch64 under qemu-user). The
// expected values are the ones this test writes into its own YAML, and the
// unit conversions are computed here, not by the loader.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "sidestep/boards/board.hpp"

namespace sb = sidestep::boards;
using sidestep::AvoidanceParams;
using sidestep::CellConfig;
using sidestep::FixtureSet;
using sidestep::FixtureShape;
using sidestep::IiwaFlange;
using sidestep::IiwaVariant;
using sidestep::SegmentType;
using sidestep::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A board that sets every key to a value other than its default.
const char* const kFull = R"(
name: test-cell
rate_hz: 100
robot: {model: iiwa14, flange: none, tool_m: [0.01, -0.02, 0.15], q0_deg: [10, 20, -30, -60, 5, 45, -90]}
params: {d_cr_m: 0.05, k1_mps: 0.07, keep_orientation: true, repulsion: closest_pair}
motion: {shape: false}
path:
  - {type: line, from: [0.6, -0.3, 0.5], to: [0.6, 0.3, 0.5], speed_mps: 0.2, avoidance: false}
  - {type: arc, to: [0.6, 0.5, 0.7], centre: [0.6, 0.3, 0.7], speed_mps: 0.1}
laser: {x: 0.5, y: -0.1, height_above_floor_m: 0.25, yaw_deg: 90, rate_hz: 25, cola: a, table_legs: false, noise_m: 0.02, error_bound_m: 0.08}
hold_goal_in_safety_zone: true
working_guard: false
working_guard_margin_m: 0.03
working_guard_growth_s: 0.4
person_estimate: {error_m: 0.06, latency_s: 0.12}
stop: {ramp_s: 0.3}
goal: {accel_mps2: 0.8, working_entry_m: 0.004}
supervisor: {enabled: false, extra_reaction_time_s: 0.04, stopping_time_s: 0.35, intrusion_m: 0.02, robot_uncertainty_m: 0.01, resume_margin_m: 0.1}
person_policy: {speed_mps: 2.0, timeout_s: 0.75, sensor_timeout_s: 0.25, trust_empty_scan: true}
imu_suit: {calibration_pose: t_pose, angle_error_deg: 0.5, calibration_pose_error_deg: 3, nav_heading_error_deg: 2, heading_drift_deg_s: 0.05, relative_drift_deg_s: 0.02, timeout_s: 0.2, link: xbus}
tracker: {source_m: [1.0, -0.5, 0.1], source_yaw_deg: 90, position_error_m: 0.004, angle_error_deg: 0.3, mount_error_m: 0.015, calibration_pose_error_deg: 1.5, timeout_s: 0.05, error_budget_m: 0.03}
)";

// The board parsed from `text`, or the loader's message in `error`.
bool parse(const std::string& text, sb::Board& b, std::string& error) {
  return sb::parse_board(YAML::Load(text), "", b, error);
}

// The loader's error for kFull with the first `from` replaced by `to`.
std::string error_of(const std::string& from, const std::string& to) {
  std::string text = kFull;
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  sb::Board b;
  std::string error;
  EXPECT_FALSE(parse(text, b, error)) << "accepted: " << to;
  return error;
}

}  // namespace

TEST(BoardLoader, EveryKeyReachesItsField) {
  sb::Board b;
  std::string error;
  ASSERT_TRUE(parse(kFull, b, error)) << error;
  EXPECT_EQ(b.board_name, "test-cell");
  EXPECT_EQ(b.rate_hz, 100.0);
  EXPECT_EQ(b.variant, IiwaVariant::lbr_iiwa_14_r820);
  EXPECT_EQ(b.flange, IiwaFlange::none);
  EXPECT_EQ(b.tool_m, sb::V3(0.01, -0.02, 0.15));
  const double q0_deg[7] = {10, 20, -30, -60, 5, 45, -90};
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(b.q0_rad[i], q0_deg[i] * kPi / 180) << i;
  EXPECT_EQ(b.params.d_cr_m, 0.05);
  EXPECT_EQ(b.params.k1_mps, 0.07);
  EXPECT_TRUE(b.params.keep_orientation);
  EXPECT_EQ(b.params.repulsion, sidestep::RepulsionMode::closest_pair);
  EXPECT_FALSE(b.cell.shape_command);
  EXPECT_EQ(b.params.k2, AvoidanceParams<double>{}.k2);  // not in the file: the default
  ASSERT_EQ(b.path.size(), 2u);
  EXPECT_EQ(b.path[0].type, SegmentType::line);
  EXPECT_EQ(b.path[0].start_m, sb::V3(0.6, -0.3, 0.5));
  EXPECT_EQ(b.path[0].end_m, sb::V3(0.6, 0.3, 0.5));
  EXPECT_EQ(b.path[0].speed_mps, 0.2);
  EXPECT_FALSE(b.path[0].avoidance_enabled);
  EXPECT_EQ(b.path[1].type, SegmentType::arc);
  EXPECT_EQ(b.path[1].start_m, b.path[0].end_m);  // no `from`: the previous segment's end
  EXPECT_EQ(b.path[1].centre_m, sb::V3(0.6, 0.3, 0.7));
  EXPECT_TRUE(b.path[1].avoidance_enabled);  // the default
  EXPECT_EQ(b.laser.x_m, 0.5);
  EXPECT_EQ(b.laser.y_m, -0.1);
  EXPECT_EQ(b.laser.height_above_floor_m, 0.25);
  EXPECT_DOUBLE_EQ(b.laser.yaw_rad, kPi / 2);
  EXPECT_EQ(b.laser.rate_hz, 25.0);
  EXPECT_TRUE(b.laser.cola_a);
  EXPECT_FALSE(b.laser.table_legs);
  EXPECT_EQ(b.laser.noise_m, 0.02);
  EXPECT_EQ(b.laser.error_bound_m, 0.08);
  EXPECT_TRUE(b.cell.goal.hold_in_safety_zone);
  EXPECT_FALSE(b.cell.guard.enabled);
  EXPECT_EQ(b.cell.guard.margin_m, 0.03);
  EXPECT_EQ(b.cell.guard.growth_s, 0.4);
  EXPECT_EQ(b.cell.estimate.error_m, 0.06);
  EXPECT_EQ(b.cell.estimate.latency_ns, 120'000'000);
  EXPECT_FALSE(b.cell.supervisor_enabled);
  EXPECT_EQ(b.cell.supervisor.extra_reaction_time_s, 0.04);
  EXPECT_EQ(b.cell.supervisor.stopping_time_s, 0.35);
  EXPECT_EQ(b.cell.supervisor.intrusion_m, 0.02);
  EXPECT_EQ(b.cell.supervisor.robot_uncertainty_m, 0.01);
  EXPECT_EQ(b.cell.supervisor.resume_margin_m, 0.1);
  EXPECT_EQ(b.cell.stop.ramp_s, 0.3);
  EXPECT_EQ(b.cell.goal.accel_mps2, 0.8);
  EXPECT_EQ(b.cell.goal.working_entry_m, 0.004);
  EXPECT_EQ(b.cell.person.speed_mps, 2.0);
  EXPECT_EQ(b.cell.person.timeout_ns, 750'000'000);
  EXPECT_EQ(b.cell.person.sensor_timeout_ns, 250'000'000);
  EXPECT_TRUE(b.cell.person.trust_empty_scan);
  const double deg = kPi / 180;
  EXPECT_EQ(b.imu_suit.calibration_pose, sidestep::CalibrationPose::t_pose);
  EXPECT_DOUBLE_EQ(b.imu_suit.imu_angle_error_rad, 0.5 * deg);
  EXPECT_DOUBLE_EQ(b.imu_suit.calibration_pose_error_rad, 3 * deg);
  EXPECT_DOUBLE_EQ(b.imu_suit.nav_heading_error_rad, 2 * deg);
  EXPECT_DOUBLE_EQ(b.imu_suit.heading_drift_rate_rad_s, 0.05 * deg);
  EXPECT_DOUBLE_EQ(b.imu_suit.relative_drift_rate_rad_s, 0.02 * deg);
  EXPECT_EQ(b.imu_suit.imu_timeout_ns, 200'000'000);
  EXPECT_EQ(b.imu_link, "xbus");
  EXPECT_EQ(b.tracker.calibration_pose, sidestep::CalibrationPose::t_pose);  // the person's, from imu_suit
  EXPECT_EQ(b.tracker.source_position_m, sb::V3(1.0, -0.5, 0.1));
  EXPECT_NEAR((b.tracker.source_orientation * sb::V3::UnitX() - sb::V3::UnitY()).norm(), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(b.tracker.position_error_m, 0.004);
  EXPECT_DOUBLE_EQ(b.tracker.angle_error_rad, 0.3 * deg);
  EXPECT_DOUBLE_EQ(b.tracker.mount_error_m, 0.015);
  EXPECT_DOUBLE_EQ(b.tracker.calibration_pose_error_rad, 1.5 * deg);
  EXPECT_EQ(b.tracker.timeout_ns, 50'000'000);
  EXPECT_DOUBLE_EQ(b.tracker.error_budget_m, 0.03);
}

TEST(BoardLoader, AbsentKeysAreTheDocumentedDefaults) {
  sb::Board b;
  std::string error;
  ASSERT_TRUE(parse("path: [{from: [0.6, 0, 0.5], to: [0.6, 0.2, 0.5], speed_mps: 0.1}]", b, error)) << error;
  const CellConfig<double> cell{};
  EXPECT_EQ(b.rate_hz, 25.0);
  EXPECT_EQ(b.variant, IiwaVariant::lbr_iiwa_7_r800);
  EXPECT_EQ(b.tool_m, sb::V3(0, 0, 0.10));
  EXPECT_EQ(b.params.d_cr_m, 0.03);  // params.hpp's default
  EXPECT_EQ(b.cell.person.timeout_ns, cell.person.timeout_ns);
  EXPECT_EQ(b.cell.person.sensor_timeout_ns, cell.person.sensor_timeout_ns);
  EXPECT_EQ(b.cell.person.trust_empty_scan, false);  // silence never proves the cell empty
  EXPECT_TRUE(b.cell.guard.enabled);
  EXPECT_EQ(b.cell.guard.margin_m, cell.guard.margin_m);
  EXPECT_EQ(b.cell.estimate.error_m, 0.0);  // ground truth unless the board says otherwise
  EXPECT_EQ(b.cell.estimate.latency_ns, 0);
  EXPECT_TRUE(b.cell.supervisor_enabled);         // the last line is on unless a board turns it off
  EXPECT_EQ(b.cell.goal.accel_mps2, 1.0);         // the goal brakes to the path's end
  EXPECT_EQ(b.cell.goal.working_entry_m, 0.002);  // and waits for the TCP before a CA-off segment
  // The body estimate's error model: the core's defaults (1 deg per sample,
  // the data sheet of the paper's IMUs; 2 deg of posture; 1 deg of heading).
  const sidestep::BodyEstimateConfig<double> model{};
  EXPECT_EQ(b.imu_suit.calibration_pose, sidestep::CalibrationPose::n_pose);
  EXPECT_EQ(b.imu_suit.imu_angle_error_rad, model.imu_angle_error_rad);
  EXPECT_EQ(b.imu_suit.calibration_pose_error_rad, model.calibration_pose_error_rad);
  EXPECT_EQ(b.imu_suit.nav_heading_error_rad, model.nav_heading_error_rad);
  EXPECT_EQ(b.imu_suit.heading_drift_rate_rad_s, model.heading_drift_rate_rad_s);
  EXPECT_EQ(b.imu_suit.relative_drift_rate_rad_s, model.relative_drift_rate_rad_s);
  EXPECT_EQ(b.imu_suit.imu_timeout_ns, model.imu_timeout_ns);
  // The suit's link and the tracker's model: the Tech-IMUs, and the core's
  // defaults with the arms' bound as the budget (0.5 deg, 5 mm, 1 cm of
  // mounting, 2 deg of posture: about 2.4 cm).
  const sidestep::TrackerBodyConfig<double> tracker{};
  EXPECT_EQ(b.imu_link, "technaid");
  EXPECT_EQ(b.tracker.source_position_m, sb::V3::Zero());
  EXPECT_EQ(b.tracker.angle_error_rad, tracker.angle_error_rad);
  EXPECT_EQ(b.tracker.position_error_m, tracker.position_error_m);
  EXPECT_EQ(b.tracker.mount_error_m, tracker.mount_error_m);
  EXPECT_EQ(b.tracker.calibration_pose_error_rad, tracker.calibration_pose_error_rad);
  EXPECT_EQ(b.tracker.timeout_ns, tracker.timeout_ns);
  EXPECT_NEAR(b.tracker.error_budget_m, 0.0239, 0.0005);
  EXPECT_EQ(b.tracker.error_budget_m, sidestep::tracker_arm_bound(tracker));
}

TEST(BoardLoader, FixturesReachTheCellAndTheirErrorsAreNamed) {
  const std::string base =
      "{rate_hz: 25, path: [{type: line, from: [0.4, 0, 0.3], to: [0.5, 0, 0.3], speed_mps: 0.1}], ";
  sb::Board b;
  std::string error;
  ASSERT_TRUE(parse(base +
                        "fixture_approach_s: 0.2, fixtures: [{name: jig, box: {center_m: [0.6, 0, 0.3], size_m: [0.2, "
                        "0.4, 0.6], rpy_deg: [0, 0, 90]}, clearance_m: 0.01, workpiece: true}, {capsule: {a_m: [0, 1, "
                        "0], b_m: [1, 1, 0], radius_m: 0.05}, clearance_m: 0.02}]}",
                    b, error))
      << error;
  const FixtureSet<double>& f = b.cell.fixtures;
  ASSERT_EQ(f.count, 2);
  EXPECT_EQ(f.approach_s, 0.2);
  EXPECT_EQ(f.items[0].shape, FixtureShape::box);
  EXPECT_TRUE(f.items[0].workpiece);
  EXPECT_EQ(f.items[0].half_extent_m, Vec3<double>(0.1, 0.2, 0.3));
  EXPECT_NEAR(f.items[0].rotation(1, 0), 1.0, 1e-12);  // yaw 90: the box's x along the base's y
  EXPECT_EQ(f.items[1].shape, FixtureShape::capsule);
  EXPECT_EQ(f.items[1].capsule.radius, 0.05);
  EXPECT_EQ(f.items[1].clearance_m, 0.02);
  EXPECT_FALSE(f.items[1].workpiece);
  EXPECT_FALSE(parse(base + "fixtures: [{box: {center_m: [0, 0, 0], size_m: [0, 1, 1]}}]}", b, error));
  EXPECT_EQ(error, "fixtures[0]: bad_size");
  EXPECT_FALSE(parse(base + "fixtures: [{box: {center_m: [0, 0, 0], size_m: [1, 1, 1]}, clearance_m: -1}]}", b, error));
  EXPECT_EQ(error, "fixtures[0]: bad_clearance");
  EXPECT_FALSE(parse(base + "fixtures: [{clearance_m: 0.1}]}", b, error));
  EXPECT_EQ(error, "fixtures[0].box or capsule: exactly one of them");
  EXPECT_FALSE(parse(base + "fixtures: [{box: {center_m: [0, 0, 0], size_m: [1, 1, 1]}, colour: red}]}", b, error));
  EXPECT_EQ(error, "fixtures[0].colour: unknown key");
}

TEST(BoardLoader, ErrorsNameTheField) {
  struct Case {
    const char* from;      // text in kFull
    const char* to;        // what replaces it
    const char* expected;  // the loader's message
    bool prefix;           // expected is only the message's start
  };
  const Case cases[] = {
      {"flange: none", "flang: none", "robot.flang: unknown key", false},
      {"model: iiwa14", "model: iiwa99", "robot.model: 'iiwa99' (iiwa7 or iiwa14)", false},
      {"q0_deg: [10, 20, -30, -60, 5, 45, -90]", "q0_deg: [10, 20, -30, -60, 5, 45]", "robot.q0_deg: expected 7 angles",
       false},
      {"q0_deg: [10, 20,", "q0_deg: [10, ten,", "robot.q0_deg[1]: expected a number", false},
      {"tool_m: [0.01, -0.02, 0.15]", "tool_m: [0.01, .nan, 0.15]", "robot.tool_m[1]: must be finite", false},
      {"rate_hz: 100", "rate_hz: .inf", "rate_hz: must be finite", false},
      {"rate_hz: 100", "rate_hz: 0", "rate_hz: must be > 0", false},
      {"k1_mps: 0.07", "k1_mps: -0.07", "params.k1_mps: -0.070000 m/s must be >= 0", false},
      {"k1_mps: 0.07", "k_1: 0.07", "params.k_1: unknown parameter", false},
      {"repulsion: closest_pair", "repulsion: nearest", "params.repulsion: 'nearest' (closest_pair or all_pairs)",
       false},
      {"motion: {shape: false}", "motion: {shape: 3}", "motion.shape: expected true or false", false},
      {"motion: {shape: false}", "motion: {jerk: 3}", "motion.jerk: unknown key", false},
      {"type: arc", "type: spline", "path[1].type: 'spline' (line or arc)", false},
      {"avoidance: false", "avoidance: ture", "path[0].avoidance: expected true or false", false},
      {"centre: [0.6, 0.3, 0.7]", "centre: [0.6, 0.3, 0.9]", "path[1]: invalid segment", true},
      {"cola: a", "cola: c", "laser.cola: 'c' (a or b)", false},
      {"rate_hz: 25", "rate_hz: 80", "laser.rate_hz: in (0, 50]", false},
      {"stop: {ramp_s: 0.3}", "stop: {ramp_s: 0.3, separation_m: 0.5}", "stop.separation_m: unknown key", false},
      {"intrusion_m: 0.02", "intrusion_m: -0.02", "supervisor.intrusion_m: must be >= 0", false},
      // The core's validate() decides (core/config_check.hpp); the loader names the key.
      {"resume_margin_m: 0.1", "resume_margin_m: -0.1", "supervisor.resume_margin_m: must be >= 0", false},
      {"speed_mps: 2.0", "speed_mps: 12", "person_policy.speed_mps: must be in (0, 10] m/s", false},
      {"sensor_timeout_s: 0.25", "sensor_timeout_s: -1e9", "person_policy.sensor_timeout_s: must be in (0, 60] s",
       false},
      {"ramp_s: 0.3}", "ramp_s: 0}", "stop.ramp_s: must be > 0", false},
      {"enabled: false", "enabled: no way", "supervisor.enabled: expected true or false", false},
      {"timeout_s: 0.75", "timeout_s: 0", "person_policy.timeout_s: must be in (0, 60] s", false},
      {"timeout_s: 0.75", "timeout_s: 1e300", "person_policy.timeout_s: must be in (0, 60] s", false},
      {"trust_empty_scan: true", "trust_empty_scan: [true]", "person_policy.trust_empty_scan: expected true or false",
       false},
      {"name: test-cell", "name: {first: test}", "name: expected a string", false},
      {"working_guard_margin_m: 0.03", "working_guard_margin_m: -0.3", "working_guard_margin_m: must be >= 0", false},
      {"working_guard: false", "working_guard: 0.25", "working_guard: expected true or false", false},
      {"working_guard_margin_m: 0.03", "working_guard_m: 0.25",
       "working_guard_m: replaced by working_guard_margin_m, the guard's margin beyond d_cr_effective "
       "(docs/control-law.md, \"The working segment\"); working_guard: false turns the guard off",
       false},
      {"error_m: 0.06", "error_m: -0.06", "person_estimate.error_m: must be in [0, 1] m", false},
      {"latency_s: 0.12", "latency_s: 5", "person_estimate.latency_s: must be in [0, 1] s", false},
      {"latency_s: 0.12", "latency: 0.12", "person_estimate.latency: unknown key", false},
      {"accel_mps2: 0.8", "accel_mps2: -1", "goal.accel_mps2: must be >= 0 (0: the paper's goal point)", false},
      {"working_entry_m: 0.004", "working_entry_m: .nan", "goal.working_entry_m: must be finite", false},
      {"working_entry_m: 0.004", "entry_m: 0.004", "goal.entry_m: unknown key", false},
      {"pose: t_pose", "pose: x_pose", "imu_suit.calibration_pose: 'x_pose' (n_pose or t_pose)", false},
      {"link: xbus", "link: zigbee", "imu_suit.link: 'zigbee' (technaid, xbus or liberty)", false},
      {"source_m: [1.0, -0.5, 0.1]", "source_m: [1.0, -0.5]", "tracker.source_m: expected [x, y, z]", false},
      {"source_m: [1.0, -0.5, 0.1]", "source_m: [1.0, -0.5, 40]", "tracker.source_m: within 10 m", false},
      {"position_error_m: 0.004", "position_error_m: 0.4", "tracker.position_error_m: in [0, 0.100000] m", false},
      {"angle_error_deg: 0.3", "angle_error_deg: 20", "tracker.angle_error_deg: in [0, 10] deg", false},
      {"error_budget_m: 0.03", "error_budget_m: -1", "tracker.error_budget_m: in [0, 0.200000] m", false},
      {"timeout_s: 0.05", "timeout_s: 2", "tracker.timeout_s: in (0, 1] s", false},
      {"mount_error_m: 0.015", "mounting_error_m: 0.015", "tracker.mounting_error_m: unknown key", false},
      {"angle_error_deg: 0.5", "angle_error_deg: -1", "imu_suit.angle_error_deg: in [0, 30]", false},
      {"nav_heading_error_deg: 2", "nav_heading_error_deg: 45", "imu_suit.nav_heading_error_deg: in [0, 30]", false},
      {"heading_drift_deg_s: 0.05", "heading_drift_deg_s: 2", "imu_suit.heading_drift_deg_s: in [0, 1]", false},
      {"timeout_s: 0.2,", "timeout_s: 0,", "imu_suit.timeout_s: in (0, 1] s", false},
      {"angle_error_deg: 0.5", "angle_error_rad: 0.5", "imu_suit.angle_error_rad: unknown key", false},
  };
  for (const Case& c : cases) {
    const std::string error = error_of(c.from, c.to);
    if (c.prefix) {
      EXPECT_EQ(error.rfind(c.expected, 0), 0u) << c.to << " -> " << error;
    } else {
      EXPECT_EQ(error, c.expected) << c.to;
    }
  }
}

TEST(BoardLoader, EmbeddedBoardsPrefixTheirFields) {
  sb::Board b;
  std::string error;
  EXPECT_FALSE(sb::parse_board(YAML::Load("{rate_hz: -1, path: []}"), "board.", b, error));
  EXPECT_EQ(error, "board.rate_hz: must be > 0");
  EXPECT_FALSE(sb::parse_board(YAML::Load("[1, 2]"), "board.", b, error));
  EXPECT_EQ(error, "board: expected a map of keys");
}

TEST(BoardLoader, FilesAndNames) {
  // Every shipped board loads, and names itself after its file.
  int shipped = 0;
  for (const auto& entry : std::filesystem::directory_iterator(sb::cells_dir())) {
    if (entry.path().extension() != ".yaml") continue;
    std::string error;
    const auto b = sb::load_board(entry.path().stem().string(), error);
    ASSERT_TRUE(b) << error;
    EXPECT_EQ(b->board_name, entry.path().stem().string());
    EXPECT_EQ(b->board_source, entry.path().string());
    EXPECT_FALSE(b->path.empty());
    ++shipped;
  }
  EXPECT_GE(shipped, 5);

  std::string error;
  EXPECT_FALSE(sb::load_board("no-such-cell", error));
  EXPECT_EQ(error.rfind("no board 'no-such-cell'", 0), 0u) << error;

  // A syntax error names the file and the line.
  const auto file = std::filesystem::temp_directory_path() / "sidestep-test-board-syntax.yaml";
  {
    std::ofstream out(file);
    out << "name: broken\nrate_hz: [25\npath: []\n";
  }
  EXPECT_FALSE(sb::load_board(file.string(), error));
  EXPECT_EQ(error.rfind(file.string() + ": yaml-cpp: error at line", 0), 0u) << error;
  std::filesystem::remove(file);
}

namespace {
// The d_cr budget and the latency follow from the board's sensors (the
// loader's rule; sidestep-sim and the cell program both take it).
TEST(BoardLoader, TheEstimateBoundsFollowTheSensors) {
  sb::Board b;
  b.laser.error_bound_m = 0.06;
  b.laser.rate_hz = 15;
  b.tracker.error_budget_m = 0.03;
  auto e = sb::estimate_bounds(b, sb::PersonSensor::truth);
  EXPECT_EQ(e.error_m, 0.0);
  EXPECT_EQ(e.latency_ns, 0);
  e = sb::estimate_bounds(b, sb::PersonSensor::laser);
  EXPECT_EQ(e.error_m, 0.06);
  EXPECT_EQ(e.latency_ns, 66'666'667);                                          // one scan at 15 Hz
  EXPECT_EQ(sb::estimate_bounds(b, sb::PersonSensor::imu_suit).error_m, 0.06);  // the suit rides on the laser's base
  e = sb::estimate_bounds(b, sb::PersonSensor::tracker);
  EXPECT_EQ(e.error_m, 0.03);
  EXPECT_EQ(e.latency_ns, 4'166'666);  // one record at 240 Hz
  // The board's own person_estimate wins where it is larger.
  b.cell.estimate.error_m = 0.1;
  b.cell.estimate.latency_ns = 200'000'000;
  e = sb::estimate_bounds(b, sb::PersonSensor::laser);
  EXPECT_EQ(e.error_m, 0.1);
  EXPECT_EQ(e.latency_ns, 200'000'000);
}
}  // namespace
