#include "sidestep/boards/board.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <filesystem>
#include <map>

#include "sidestep/boards/safety_gateway.hpp"

namespace sidestep::boards {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using Error = FieldError;

V3 vec3(const YAML::Node& n, const std::string& field) {
  if (!n || !n.IsSequence() || n.size() != 3) throw Error{field + ": expected [x, y, z]"};
  V3 v;
  for (int i = 0; i < 3; ++i) v[i] = read_number(n[i], field + "[" + std::to_string(i) + "]", 0);
  return v;
}

void check_keys(const YAML::Node& node, std::initializer_list<const char*> allowed, const std::string& where) {
  if (const std::string k = unknown_key(node, allowed); !k.empty()) throw Error{where + k + ": unknown key"};
}

/// Seconds to ns; a value beyond +-1e6 s becomes the int64 limit of its
/// sign, which every core check refuses (no overflow in the conversion).
std::int64_t to_ns(double sec) {
  if (!(sec < 1e6)) return std::numeric_limits<std::int64_t>::max();
  if (!(sec > -1e6)) return std::numeric_limits<std::int64_t>::min();
  return static_cast<std::int64_t>(std::llround(sec * 1e9));
}

/// The board key of a cell configuration field.
std::string cell_key(const CellCheck<double>& c) {
  switch (c.field) {
    case CellField::working_guard:
      return "working_guard_margin_m";
    case CellField::working_guard_growth:
      return "working_guard_growth_s";
    case CellField::guard_hysteresis:
      return "working_guard_hysteresis_m";
    case CellField::stop_ramp:
      return "stop.ramp_s";
    case CellField::person_speed:
      return "person_policy.speed_mps";
    case CellField::person_timeout:
      return "person_policy.timeout_s";
    case CellField::sensor_timeout:
      return "person_policy.sensor_timeout_s";
    case CellField::estimate_error:
      return "person_estimate.error_m";
    case CellField::estimate_latency:
      return "person_estimate.latency_s";
    case CellField::supervisor:
      return std::string("supervisor.") + (c.element >= 0 && c.element < 6 ? kSupervisorTerms[c.element] : "?");
    case CellField::goal:
      return "goal.accel_mps2";
    case CellField::goal_entry:
      return "goal.working_entry_m";
    case CellField::safety_io_age:
      return "devices.safety.stale_after_s";
    case CellField::safety_io_reduced_speed:
      return "safety_io.reduced_speed_ratio";
    case CellField::path:
      return "path";
    case CellField::fixture:
      return c.element >= 0 ? "fixtures[" + std::to_string(c.element) + "]" : std::string("fixture_approach_s");
    case CellField::none:
      break;
  }
  return "?";
}

/// `fixtures:` (docs/scenarios.md, "Board files"): a list of boxes and
/// capsules in the robot base frame, each with its clearance; the
/// workpiece may be touched by the TCP.
void parse_fixtures(const YAML::Node& list, const YAML::Node& approach, const std::string& w, FixtureSet<double>& out) {
  out.count = 0;
  out.approach_s = read_number(approach, w + "fixture_approach_s", FixtureSet<double>{}.approach_s);
  if (!list) return;
  if (!list.IsSequence()) throw Error{w + "fixtures: a list of {box: ...} or {capsule: ...}"};
  if (list.size() > std::size_t(kMaxFixtures)) {
    throw Error{w + "fixtures: at most " + std::to_string(kMaxFixtures) + " (core/fixtures.hpp)"};
  }
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node n = list[i];
    const std::string f = w + "fixtures[" + std::to_string(i) + "].";
    check_keys(n, {"name", "box", "capsule", "clearance_m", "workpiece"}, f);
    if (bool(n["box"]) == bool(n["capsule"])) throw Error{f + "box or capsule: exactly one of them"};
    Fixture<double> x;
    x.clearance_m = read_number(n["clearance_m"], f + "clearance_m", 0.0);
    x.workpiece = read_flag(n["workpiece"], f + "workpiece", false);
    if (const auto bx = n["box"]) {
      check_keys(bx, {"center_m", "size_m", "rpy_deg"}, f + "box.");
      x.shape = FixtureShape::box;
      x.center_m = vec3(bx["center_m"], f + "box.center_m");
      x.half_extent_m = 0.5 * vec3(bx["size_m"], f + "box.size_m");
      if (bx["rpy_deg"]) {
        const V3 rpy = vec3(bx["rpy_deg"], f + "box.rpy_deg") * (3.14159265358979323846 / 180.0);
        x.rotation = (Eigen::AngleAxisd(rpy[2], V3::UnitZ()) * Eigen::AngleAxisd(rpy[1], V3::UnitY()) *
                      Eigen::AngleAxisd(rpy[0], V3::UnitX()))
                         .toRotationMatrix();
      }
    } else {
      const YAML::Node c = n["capsule"];
      check_keys(c, {"a_m", "b_m", "radius_m"}, f + "capsule.");
      x.shape = FixtureShape::capsule;
      x.capsule.a = vec3(c["a_m"], f + "capsule.a_m");
      x.capsule.b = vec3(c["b_m"], f + "capsule.b_m");
      x.capsule.radius = read_number(c["radius_m"], f + "capsule.radius_m");
    }
    (void)out.push(x);
  }
}

SafetyBit safety_bit(const YAML::Node& n, const std::string& f) {
  if (!n) throw Error{f + ": required ({pdo: 1-4, byte: 0-7, bit: 0-7}: the safety logic's bit)"};
  if (!n.IsMap()) throw Error{f + ": expected {pdo, byte, bit}"};
  check_keys(n, {"pdo", "byte", "bit"}, f + ".");
  const auto part = [&](const char* key, int lo, int hi) {
    const double v = read_number(n[key], f + "." + key);
    if (!(v >= lo && v <= hi && v == std::floor(v))) {
      throw Error{f + "." + key + ": an integer from " + std::to_string(lo) + " to " + std::to_string(hi)};
    }
    return static_cast<int>(v);
  };
  return {part("pdo", 1, 4), part("byte", 0, 7), part("bit", 0, 7)};
}

/// `safety_io:` with a flexisoft_gcan device: both or neither.
void parse_safety_io(const YAML::Node& n, const std::string& w, Board& b) {
  const Device* dev = nullptr;
  for (const Device& d : b.devices.list) {
    if (d.type == DeviceType::flexisoft_gcan) {
      if (dev != nullptr) throw Error{w + "devices." + d.name + ": one flexisoft_gcan gateway per cell"};
      dev = &d;
    }
  }
  if (!n) {
    if (dev != nullptr) throw Error{w + "safety_io: required with the flexisoft_gcan device " + dev->name};
    return;
  }
  if (dev == nullptr) throw Error{w + "safety_io: needs a device of type flexisoft_gcan"};
  const std::string f = w + "safety_io.";
  check_keys(n,
             {"gateway_node", "master_node", "sync_ms", "heartbeat_ms", "gateway_heartbeat_ms", "gateway_consumer_ms",
              "consumer_timeout_ms", "reduced_speed_ratio", "bits"},
             f);
  SafetyIoSetup s;
  const auto integer = [&](const char* key, int fallback, int lo, int hi) {
    const double v = read_number(n[key], f + key, fallback);
    if (!(v >= lo && v <= hi && v == std::floor(v))) {
      throw Error{f + key + ": an integer from " + std::to_string(lo) + " to " + std::to_string(hi)};
    }
    return static_cast<int>(v);
  };
  s.gateway_node = integer("gateway_node", s.gateway_node, 1, 127);
  s.master_node = integer("master_node", s.master_node, 1, 127);
  if (s.master_node == s.gateway_node) throw Error{f + "master_node: must differ from gateway_node"};
  s.sync_ms = integer("sync_ms", s.sync_ms, 1, 1000);
  s.heartbeat_ms = integer("heartbeat_ms", s.heartbeat_ms, 1, 1000);
  s.gateway_heartbeat_ms = integer("gateway_heartbeat_ms", s.gateway_heartbeat_ms, 4, 1000);
  s.gateway_consumer_ms = integer("gateway_consumer_ms", s.gateway_consumer_ms, 2, 65535);
  if (s.gateway_consumer_ms <= s.heartbeat_ms) throw Error{f + "gateway_consumer_ms: must exceed heartbeat_ms"};
  s.consumer_timeout_ms = integer("consumer_timeout_ms", s.consumer_timeout_ms, 5, 10000);
  if (s.consumer_timeout_ms <= s.gateway_heartbeat_ms) {
    throw Error{f + "consumer_timeout_ms: must exceed gateway_heartbeat_ms"};
  }
  b.cell.safety.reduced_speed_ratio =
      read_number(n["reduced_speed_ratio"], f + "reduced_speed_ratio", b.cell.safety.reduced_speed_ratio);
  b.cell.safety.max_age_ns = to_ns(dev->stale_after_s);
  const YAML::Node bits = n["bits"];
  if (!bits || !bits.IsMap()) throw Error{f + "bits: required (emergency_stop, protective_stop, acknowledge)"};
  check_keys(bits, {"emergency_stop", "protective_stop", "acknowledge", "reduced_speed"}, f + "bits.");
  s.emergency_stop = safety_bit(bits["emergency_stop"], f + "bits.emergency_stop");
  s.protective_stop = safety_bit(bits["protective_stop"], f + "bits.protective_stop");
  s.acknowledge = safety_bit(bits["acknowledge"], f + "bits.acknowledge");
  s.has_reduced_speed = static_cast<bool>(bits["reduced_speed"]);
  if (s.has_reduced_speed) s.reduced_speed = safety_bit(bits["reduced_speed"], f + "bits.reduced_speed");
  // The gateway driver's own rule: every bit in range and none shared.
  namespace fx = drivers::flexisoft_gcan;
  fx::Meaning which = fx::Meaning::none;
  if (const fx::MapError e = fx::check(bit_map(s), which); e != fx::MapError::ok) {
    throw Error{f + "bits." + fx::to_string(which) + ": " + fx::to_string(e)};
  }
  b.safety_io = s;
}

void parse(const YAML::Node& root, const std::string& w, Board& b) {
  if (root["working_guard_m"]) {
    throw Error{w +
                "working_guard_m: replaced by working_guard_margin_m, the guard's margin beyond d_cr_effective "
                "(docs/control-law.md, \"The working segment\"); working_guard: false turns the guard off"};
  }
  check_keys(root,
             {"name",
              "description",
              "rate_hz",
              "robot",
              "params",
              "path",
              "laser",
              "hold_goal_in_safety_zone",
              "working_guard",
              "working_guard_margin_m",
              "working_guard_growth_s",
              "working_guard_hysteresis_m",
              "goal",
              "stop",
              "person_policy",
              "person_estimate",
              "supervisor",
              "motion",
              "imu_suit",
              "tracker",
              "devices",
              "layout",
              "safety_io",
              "fixtures",
              "fixture_approach_s",
              "floor_z_m"},
             w);
  b.board_name = read_text(root["name"], w + "name", b.board_name);
  b.rate_hz = read_number(root["rate_hz"], w + "rate_hz", b.rate_hz);
  if (!(b.rate_hz > 0)) throw Error{w + "rate_hz: must be > 0"};
  if (const auto r = root["robot"]) {
    check_keys(r, {"model", "flange", "tool_m", "q0_deg"}, w + "robot.");
    const std::string model = read_text(r["model"], w + "robot.model", "iiwa7");
    if (model == "iiwa7")
      b.variant = IiwaVariant::lbr_iiwa_7_r800;
    else if (model == "iiwa14")
      b.variant = IiwaVariant::lbr_iiwa_14_r820;
    else
      throw Error{w + "robot.model: '" + model + "' (iiwa7 or iiwa14)"};
    const std::string flange = read_text(r["flange"], w + "robot.flange", "media_flange_electric");
    const std::map<std::string, IiwaFlange> flanges = {
        {"none", IiwaFlange::none},
        {"media_flange_electric", IiwaFlange::media_flange_electric},
        {"media_flange_pneumatic", IiwaFlange::media_flange_pneumatic},
        {"media_flange_io_pneumatic", IiwaFlange::media_flange_io_pneumatic},
        {"media_flange_touch_pneumatic", IiwaFlange::media_flange_touch_pneumatic}};
    if (!flanges.count(flange)) throw Error{w + "robot.flange: '" + flange + "'"};
    b.flange = flanges.at(flange);
    if (r["tool_m"]) b.tool_m = vec3(r["tool_m"], w + "robot.tool_m");
    if (const auto q = r["q0_deg"]) {
      if (!q.IsSequence() || q.size() != 7) throw Error{w + "robot.q0_deg: expected 7 angles"};
      for (int i = 0; i < 7; ++i)
        b.q0_rad[i] = read_number(q[i], w + "robot.q0_deg[" + std::to_string(i) + "]", 0) * kDeg;
    }
  }
  if (const auto p = root["params"]) {
    for (const auto& kv : p) {
      const std::string key = kv.first.as<std::string>();
      if (key == "keep_orientation") {
        b.params.keep_orientation = read_flag(kv.second, w + "params.keep_orientation", false);
        continue;
      }
      if (key == "repulsion") {
        if (!parse_repulsion(read_text(kv.second, w + "params.repulsion", "all_pairs"), b.params.repulsion)) {
          throw Error{w + "params.repulsion: '" + kv.second.as<std::string>() + "' (closest_pair or all_pairs)"};
        }
        continue;
      }
      const ParamId id = find_param(key);
      if (id == ParamId::none) throw Error{w + "params." + key + ": unknown parameter"};
      b.params[id] = read_number(kv.second, w + "params." + key, 0);
    }
  }
  if (const ConfigCheck<ParamId, double> c = validate(b.params); !c.ok()) {
    const ParamInfo& info = kParams[static_cast<int>(c.field)];
    throw Error{w + "params." + std::string(info.name) + ": " + std::to_string(c.value) + " " + std::string(info.unit) +
                " " + c.rule};
  }
  const auto path = root["path"];
  if (!path || !path.IsSequence() || path.size() == 0) throw Error{w + "path: at least one segment"};
  b.path.clear();
  V3 prev = V3::Zero();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const auto n = path[i];
    const std::string where = w + "path[" + std::to_string(i) + "]";
    PathSegment<double> seg;
    const std::string type = read_text(n["type"], where + ".type", "line");
    if (type == "line")
      seg.type = SegmentType::line;
    else if (type == "arc")
      seg.type = SegmentType::arc;
    else
      throw Error{where + ".type: '" + type + "' (line or arc)"};
    if (n["from"])
      seg.start_m = vec3(n["from"], where + ".from");
    else if (i > 0)
      seg.start_m = prev;
    else
      throw Error{where + ".from: the first segment needs a start"};
    seg.end_m = vec3(n["to"], where + ".to");
    if (seg.type == SegmentType::arc) seg.centre_m = vec3(n["centre"], where + ".centre");
    seg.speed_mps = read_number(n["speed_mps"], where + ".speed_mps", 0);
    seg.avoidance_enabled = read_flag(n["avoidance"], where + ".avoidance", true);
    Path<double, 1> check;
    if (check.push(seg) != PathStatus::ok) {
      throw Error{where +
                  ": invalid segment (speed must be > 0; an arc's ends must lie on one circle about its centre)"};
    }
    b.path.push_back(seg);
    prev = seg.end_m;
  }
  if (b.path.size() > 16) throw Error{w + "path: at most 16 segments"};
  if (const auto l = root["laser"]) {
    check_keys(l,
               {"x", "y", "height_above_floor_m", "yaw_deg", "rate_hz", "cola", "table_legs", "noise_m",
                "error_bound_m", "person_arms_deg"},
               w + "laser.");
    LaserSetup& s = b.laser;
    s.x_m = read_number(l["x"], w + "laser.x", s.x_m);
    s.y_m = read_number(l["y"], w + "laser.y", s.y_m);
    s.height_above_floor_m =
        read_number(l["height_above_floor_m"], w + "laser.height_above_floor_m", s.height_above_floor_m);
    s.yaw_rad = read_number(l["yaw_deg"], w + "laser.yaw_deg", s.yaw_rad / kDeg) * kDeg;
    s.rate_hz = read_number(l["rate_hz"], w + "laser.rate_hz", s.rate_hz);
    const std::string cola = read_text(l["cola"], w + "laser.cola", "b");
    if (cola != "a" && cola != "b") throw Error{w + "laser.cola: '" + cola + "' (a or b)"};
    s.cola_a = cola == "a";
    s.table_legs = read_flag(l["table_legs"], w + "laser.table_legs", s.table_legs);
    s.noise_m = read_number(l["noise_m"], w + "laser.noise_m", s.noise_m);
    s.error_bound_m = read_number(l["error_bound_m"], w + "laser.error_bound_m", s.error_bound_m);
    if (const auto a = l["person_arms_deg"]) {
      if (!a.IsSequence() || a.size() != 3) throw Error{w + "laser.person_arms_deg: [elevation, azimuth, elbow]"};
      const std::string f = w + "laser.person_arms_deg";
      s.person_arms = {read_number(a[0], f + "[0]") * kDeg, read_number(a[1], f + "[1]") * kDeg,
                       read_number(a[2], f + "[2]") * kDeg};
      if (!(s.person_arms.elevation >= 0 && s.person_arms.elevation <= 3.1416)) throw Error{f + "[0]: 0 to 180"};
    }
    if (!(s.error_bound_m >= 0 && s.error_bound_m <= 1)) throw Error{w + "laser.error_bound_m: in [0, 1] m"};
    if (!(s.rate_hz > 0 && s.rate_hz <= 50)) throw Error{w + "laser.rate_hz: in (0, 50]"};
    if (!(s.noise_m >= 0 && s.noise_m < 0.1)) throw Error{w + "laser.noise_m: in [0, 0.1)"};
  }
  if (const auto u = root["imu_suit"]) {
    check_keys(u,
               {"calibration_pose", "calibration_heading_deg", "angle_error_deg", "calibration_pose_error_deg",
                "nav_heading_deg", "nav_heading_error_deg", "heading_drift_deg_s", "relative_drift_deg_s", "timeout_s",
                "link"},
               w + "imu_suit.");
    b.imu_link = read_text(u["link"], w + "imu_suit.link", b.imu_link);
    if (b.imu_link != "technaid" && b.imu_link != "xbus" && b.imu_link != "liberty") {
      throw Error{w + "imu_suit.link: '" + b.imu_link + "' (technaid, xbus or liberty)"};
    }
    BodyEstimateConfig<double>& m = b.imu_suit;
    const std::string pose = read_text(u["calibration_pose"], w + "imu_suit.calibration_pose", "n_pose");
    if (pose != "n_pose" && pose != "t_pose") {
      throw Error{w + "imu_suit.calibration_pose: '" + pose + "' (n_pose or t_pose)"};
    }
    m.calibration_pose = pose == "t_pose" ? CalibrationPose::t_pose : CalibrationPose::n_pose;
    if (u["calibration_heading_deg"]) {
      const double deg = read_number(u["calibration_heading_deg"], w + "imu_suit.calibration_heading_deg");
      if (!(deg >= -360 && deg <= 360)) throw Error{w + "imu_suit.calibration_heading_deg: in [-360, 360]"};
      b.calibration_heading_rad = deg * kDeg;
    }
    // The suit's navigation frame's heading in the robot base frame (the
    // commissioning's: magnetic north's heading, or the reset jig's). The
    // simulation renders its own and ignores this key.
    const double nav = read_number(u["nav_heading_deg"], w + "imu_suit.nav_heading_deg", m.nav_heading_rad / kDeg);
    if (!(nav >= -360 && nav <= 360)) throw Error{w + "imu_suit.nav_heading_deg: in [-360, 360]"};
    m.nav_heading_rad = nav * kDeg;
    // Angles in degrees, at most 30 (beyond that a capsule is no estimate).
    auto angle = [&](const char* key, double& rad, double max_deg) {
      const double deg = read_number(u[key], w + "imu_suit." + key, rad / kDeg);
      if (!(deg >= 0 && deg <= max_deg)) {
        throw Error{w + "imu_suit." + key + ": in [0, " + std::to_string(int(max_deg)) + "]"};
      }
      rad = deg * kDeg;
    };
    angle("angle_error_deg", m.imu_angle_error_rad, 30);
    angle("calibration_pose_error_deg", m.calibration_pose_error_rad, 30);
    angle("nav_heading_error_deg", m.nav_heading_error_rad, 30);
    angle("heading_drift_deg_s", m.heading_drift_rate_rad_s, 1);
    angle("relative_drift_deg_s", m.relative_drift_rate_rad_s, 1);
    const double timeout = read_number(u["timeout_s"], w + "imu_suit.timeout_s", double(m.imu_timeout_ns) * 1e-9);
    if (!(timeout > 0 && timeout <= 1)) throw Error{w + "imu_suit.timeout_s: in (0, 1] s"};
    m.imu_timeout_ns = std::llround(timeout * 1e9);
  }
  {
    TrackerBodyConfig<double>& m = b.tracker;
    m.calibration_pose = b.imu_suit.calibration_pose;  // the person's, whatever they wear
    m.error_budget_m = tracker_arm_bound(m);
    if (const auto u = root["tracker"]) {
      check_keys(u,
                 {"source_m", "source_yaw_deg", "position_error_m", "angle_error_deg", "mount_error_m",
                  "calibration_pose_error_deg", "timeout_s", "error_budget_m"},
                 w + "tracker.");
      if (u["source_m"]) m.source_position_m = vec3(u["source_m"], w + "tracker.source_m");
      if (m.source_position_m.cwiseAbs().maxCoeff() > 10) throw Error{w + "tracker.source_m: within 10 m"};
      const double yaw = read_number(u["source_yaw_deg"], w + "tracker.source_yaw_deg", 0) * kDeg;
      m.source_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, V3::UnitZ()));
      auto length = [&](const char* key, double& v, double max_m) {
        v = read_number(u[key], w + "tracker." + key, v);
        if (!(v >= 0 && v <= max_m)) throw Error{w + "tracker." + key + ": in [0, " + std::to_string(max_m) + "] m"};
      };
      auto angle = [&](const char* key, double& rad) {
        const double deg = read_number(u[key], w + "tracker." + key, rad / kDeg);
        if (!(deg >= 0 && deg <= 10)) throw Error{w + "tracker." + key + ": in [0, 10] deg"};
        rad = deg * kDeg;
      };
      length("position_error_m", m.position_error_m, 0.1);
      length("mount_error_m", m.mount_error_m, 0.1);
      angle("angle_error_deg", m.angle_error_rad);
      angle("calibration_pose_error_deg", m.calibration_pose_error_rad);
      const double timeout = read_number(u["timeout_s"], w + "tracker.timeout_s", double(m.timeout_ns) * 1e-9);
      if (!(timeout > 0 && timeout <= 1)) throw Error{w + "tracker.timeout_s: in (0, 1] s"};
      m.timeout_ns = std::llround(timeout * 1e9);
      m.error_budget_m = tracker_arm_bound(m);
      length("error_budget_m", m.error_budget_m, 0.2);
    }
  }
  CellConfig<double>& cell = b.cell;
  cell.goal.hold_in_safety_zone =
      read_flag(root["hold_goal_in_safety_zone"], w + "hold_goal_in_safety_zone", cell.goal.hold_in_safety_zone);
  cell.guard.enabled = read_flag(root["working_guard"], w + "working_guard", cell.guard.enabled);
  cell.guard.margin_m = read_number(root["working_guard_margin_m"], w + "working_guard_margin_m", cell.guard.margin_m);
  cell.guard.growth_s = read_number(root["working_guard_growth_s"], w + "working_guard_growth_s", cell.guard.growth_s);
  cell.guard.hysteresis_m =
      read_number(root["working_guard_hysteresis_m"], w + "working_guard_hysteresis_m", cell.guard.hysteresis_m);
  if (const auto pe = root["person_estimate"]) {
    check_keys(pe, {"error_m", "latency_s"}, w + "person_estimate.");
    cell.estimate.error_m = read_number(pe["error_m"], w + "person_estimate.error_m", cell.estimate.error_m);
    cell.estimate.latency_ns = to_ns(read_number(pe["latency_s"], w + "person_estimate.latency_s", 0));
  }
  if (const auto g = root["goal"]) {
    check_keys(g, {"accel_mps2", "working_entry_m"}, w + "goal.");
    cell.goal.accel_mps2 = read_number(g["accel_mps2"], w + "goal.accel_mps2", cell.goal.accel_mps2);
    cell.goal.working_entry_m =
        read_number(g["working_entry_m"], w + "goal.working_entry_m", cell.goal.working_entry_m);
  }
  if (const auto m = root["motion"]) {
    check_keys(m, {"shape"}, w + "motion.");
    cell.shape_command = read_flag(m["shape"], w + "motion.shape", cell.shape_command);
  }
  if (const auto st = root["stop"]) {
    check_keys(st, {"ramp_s"}, w + "stop.");
    cell.stop.ramp_s = read_number(st["ramp_s"], w + "stop.ramp_s", cell.stop.ramp_s);
  }
  if (const auto pp = root["person_policy"]) {
    check_keys(pp, {"speed_mps", "timeout_s", "sensor_timeout_s", "trust_empty_scan"}, w + "person_policy.");
    PersonPolicyConfig<double>& c = cell.person;
    auto ns = [&](const char* key, std::int64_t fallback_ns) {
      return to_ns(read_number(pp[key], w + "person_policy." + key, seconds<double>(fallback_ns)));
    };
    c.speed_mps = read_number(pp["speed_mps"], w + "person_policy.speed_mps", c.speed_mps);
    c.timeout_ns = ns("timeout_s", c.timeout_ns);
    c.sensor_timeout_ns = ns("sensor_timeout_s", c.sensor_timeout_ns);
    c.trust_empty_scan = read_flag(pp["trust_empty_scan"], w + "person_policy.trust_empty_scan", c.trust_empty_scan);
  }
  if (const auto sv = root["supervisor"]) {
    SupervisorConfig<double>& c = cell.supervisor;
    check_keys(sv,
               {"enabled", "extra_reaction_time_s", "stopping_time_s", "intrusion_m", "robot_uncertainty_m",
                "human_speed_floor_mps", "resume_margin_m"},
               w + "supervisor.");
    cell.supervisor_enabled = read_flag(sv["enabled"], w + "supervisor.enabled", cell.supervisor_enabled);
    double* terms[] = {&c.extra_reaction_time_s, &c.stopping_time_s,       &c.intrusion_m,
                       &c.robot_uncertainty_m,   &c.human_speed_floor_mps, &c.resume_margin_m};
    for (int i = 0; i < 6; ++i) {
      *terms[i] = read_number(sv[kSupervisorTerms[i]], w + "supervisor." + kSupervisorTerms[i], *terms[i]);
    }
  }
  parse_devices(root["devices"], root["layout"], w, b.devices);
  parse_safety_io(root["safety_io"], w, b);
  parse_fixtures(root["fixtures"], root["fixture_approach_s"], w, cell.fixtures);
  if (root["floor_z_m"]) {
    b.floor_z_m = read_number(root["floor_z_m"], w + "floor_z_m");
    if (!(*b.floor_z_m > -3 && *b.floor_z_m <= 0)) throw Error{w + "floor_z_m: in (-3, 0] m (below the robot base)"};
  }
  // The core's own checks (core/config_check.hpp), named by the board's keys.
  if (const CellCheck<double> c = validate(cell); !c.ok()) throw Error{w + cell_key(c) + ": " + c.rule};
  if (const auto c = validate(b.imu_suit); !c.ok()) throw Error{w + "imu_suit: " + c.rule};
  if (const auto c = validate(b.tracker); !c.ok()) throw Error{w + "tracker: " + c.rule};
}
}  // namespace

bool parse_board(const YAML::Node& node, const std::string& where, Board& out, std::string& error) {
  try {
    if (!node.IsMap())
      throw Error{where.empty() ? "a board is a map of keys"
                                : where.substr(0, where.size() - 1) + ": expected a map of keys"};
    parse(node, where, out);
    return true;
  } catch (const Error& e) {
    error = e.what;
  } catch (const YAML::Exception& e) {
    error = where + ": " + e.what();
  }
  return false;
}

std::string cells_dir() {
  // The source tree's boards where it exists (a build), else the installed ones (the package).
  std::error_code ec;
  return std::filesystem::is_directory(SIDESTEP_CELLS_DIR, ec) ? SIDESTEP_CELLS_DIR : SIDESTEP_INSTALLED_CELLS_DIR;
}

EstimateBounds<double> estimate_bounds(const Board& b, PersonSensor sensor) {
  EstimateBounds<double> e = b.cell.estimate;
  switch (sensor) {
    case PersonSensor::truth:
      break;
    case PersonSensor::tracker:
      e.error_m = std::max(e.error_m, b.tracker.error_budget_m);
      e.latency_ns = std::max<std::int64_t>(e.latency_ns, 1'000'000'000 / 240);  // one record at 240 Hz
      break;
    case PersonSensor::laser:
    case PersonSensor::imu_suit:
      e.error_m = std::max(e.error_m, b.laser.error_bound_m);
      e.latency_ns = std::max(e.latency_ns, static_cast<std::int64_t>(std::llround(1e9 / b.laser.rate_hz)));
      break;
  }
  return e;
}

std::optional<Board> load_board(const std::string& name_or_path, std::string& error) {
  std::filesystem::path file = name_or_path;
  if (!std::filesystem::exists(file)) file = std::filesystem::path(cells_dir()) / (name_or_path + ".yaml");
  if (!std::filesystem::exists(file)) {
    error = "no board '" + name_or_path + "' (neither a file nor one of " + cells_dir() + ")";
    return std::nullopt;
  }
  Board b;
  std::string why;
  try {
    const YAML::Node root = YAML::LoadFile(file.string());
    if (!parse_board(root, "", b, why)) {
      error = file.string() + ": " + why;
      return std::nullopt;
    }
  } catch (const YAML::Exception& e) {
    error = file.string() + ": " + e.what();
    return std::nullopt;
  }
  b.board_source = file.string();
  if (b.board_name.empty()) b.board_name = file.stem().string();
  return b;
}

drivers::flexisoft_gcan::BitMap bit_map(const SafetyIoSetup& s) noexcept {
  const auto ref = [](const SafetyBit& x) {
    return drivers::flexisoft_gcan::BitRef{static_cast<std::uint8_t>(x.pdo), static_cast<std::uint8_t>(x.byte),
                                           static_cast<std::uint8_t>(x.bit)};
  };
  return {ref(s.emergency_stop), ref(s.protective_stop), ref(s.acknowledge), s.has_reduced_speed, ref(s.reduced_speed)};
}

drivers::flexisoft_gcan::MasterConfig master_config(const SafetyIoSetup& s) noexcept {
  drivers::flexisoft_gcan::MasterConfig c;
  c.gateway_node = static_cast<std::uint8_t>(s.gateway_node);
  c.master_node = static_cast<std::uint8_t>(s.master_node);
  c.sync_ms = static_cast<std::uint16_t>(s.sync_ms);
  c.master_heartbeat_ms = static_cast<std::uint16_t>(s.heartbeat_ms);
  c.gateway_heartbeat_ms = static_cast<std::uint16_t>(s.gateway_heartbeat_ms);
  c.gateway_consumer_ms = static_cast<std::uint16_t>(s.gateway_consumer_ms);
  c.consumer_timeout_ns = std::int64_t(s.consumer_timeout_ms) * 1'000'000;
  c.bits = bit_map(s);
  return c;
}

std::string unknown_key(const YAML::Node& node, std::initializer_list<const char*> allowed) {
  for (const auto& kv : node) {
    std::string key = kv.first.as<std::string>();
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) return key;
  }
  return {};
}

double read_number(const YAML::Node& n, const std::string& field, double fallback) {
  if (!n) return fallback;
  double v = 0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v)) throw FieldError{field + ": expected a number"};
  if (!std::isfinite(v)) throw FieldError{field + ": must be finite"};
  return v;
}

double read_number(const YAML::Node& n, const std::string& field) {
  if (!n) throw FieldError{field + ": missing"};
  return read_number(n, field, 0);
}

bool read_flag(const YAML::Node& n, const std::string& field, bool fallback) {
  if (!n) return fallback;
  bool v = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) throw FieldError{field + ": expected true or false"};
  return v;
}

std::string read_text(const YAML::Node& n, const std::string& field, const std::string& fallback) {
  if (!n) return fallback;
  if (!n.IsScalar()) throw FieldError{field + ": expected a string"};
  return n.Scalar();
}

bool parse_repulsion(const std::string& text, RepulsionMode& out) {
  if (text == "closest_pair") {
    out = RepulsionMode::closest_pair;
  } else if (text == "all_pairs") {
    out = RepulsionMode::all_pairs;
  } else {
    return false;
  }
  return true;
}

bool set_param(AvoidanceParams<double>& p, const std::string& name, double value) {
  const ParamId id = find_param(name);
  if (id == ParamId::none) return false;
  p[id] = value;
  return true;
}

}  // namespace sidestep::boards
