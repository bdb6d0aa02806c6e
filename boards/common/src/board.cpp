#include "sidestep/boards/board.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <map>

namespace sidestep::boards {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Error {
  std::string what;
};

V3 vec3(const YAML::Node& n, const std::string& field) {
  if (!n || !n.IsSequence() || n.size() != 3) throw Error{field + ": expected [x, y, z]"};
  return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()};
}

const char* range_text(ParamRange r) {
  switch (r) {
    case ParamRange::nonneg:
      return ">= 0";
    case ParamRange::positive:
      return "> 0";
    case ParamRange::fraction:
      return "in (0, 1]";
  }
  return "?";
}

void check_keys(const YAML::Node& node, std::initializer_list<const char*> allowed, const std::string& where) {
  if (const std::string k = unknown_key(node, allowed); !k.empty()) throw Error{where + k + ": unknown key"};
}

void parse(const YAML::Node& root, const std::string& w, Board& b) {
  check_keys(root,
             {"name", "description", "rate_hz", "robot", "params", "path", "laser", "hold_goal_in_safety_zone",
              "working_guard_m", "stop", "person_policy"},
             w);
  b.board_name = root["name"].as<std::string>(b.board_name);
  b.rate_hz = root["rate_hz"].as<double>(b.rate_hz);
  if (!(b.rate_hz > 0)) throw Error{w + "rate_hz: must be > 0"};
  if (const auto r = root["robot"]) {
    check_keys(r, {"model", "flange", "tool_m", "q0_deg"}, w + "robot.");
    const std::string model = r["model"].as<std::string>("iiwa7");
    if (model == "iiwa7")
      b.variant = IiwaVariant::lbr_iiwa_7_r800;
    else if (model == "iiwa14")
      b.variant = IiwaVariant::lbr_iiwa_14_r820;
    else
      throw Error{w + "robot.model: '" + model + "' (iiwa7 or iiwa14)"};
    const std::string flange = r["flange"].as<std::string>("media_flange_electric");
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
      for (int i = 0; i < 7; ++i) b.q0_rad[i] = q[i].as<double>() * kDeg;
    }
  }
  if (const auto p = root["params"]) {
    for (const auto& kv : p) {
      const std::string key = kv.first.as<std::string>();
      if (key == "keep_orientation") {
        b.params.keep_orientation = kv.second.as<bool>();
        continue;
      }
      const ParamId id = find_param(key);
      if (id == ParamId::none) throw Error{w + "params." + key + ": unknown parameter"};
      b.params[id] = kv.second.as<double>();
    }
  }
  if (const ParamId bad = first_invalid_param(b.params); bad != ParamId::none) {
    const ParamInfo& info = kParams[static_cast<int>(bad)];
    const std::string why =
        bad == ParamId::l1_m ? "must be >= 0 and below l2_m" : std::string("must be ") + range_text(info.range);
    throw Error{w + "params." + std::string(info.name) + ": " + std::to_string(b.params[bad]) + " " +
                std::string(info.unit) + " " + why};
  }
  const auto path = root["path"];
  if (!path || !path.IsSequence() || path.size() == 0) throw Error{w + "path: at least one segment"};
  b.path.clear();
  V3 prev = V3::Zero();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const auto n = path[i];
    const std::string where = w + "path[" + std::to_string(i) + "]";
    PathSegment<double> seg;
    const std::string type = n["type"].as<std::string>("line");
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
    seg.speed_mps = n["speed_mps"].as<double>(0);
    seg.avoidance_enabled = n["avoidance"].as<bool>(true);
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
    check_keys(l, {"x", "y", "height_above_floor_m", "yaw_deg", "rate_hz", "cola", "table_legs", "noise_m"},
               w + "laser.");
    LaserSetup& s = b.laser;
    s.x_m = l["x"].as<double>(s.x_m);
    s.y_m = l["y"].as<double>(s.y_m);
    s.height_above_floor_m = l["height_above_floor_m"].as<double>(s.height_above_floor_m);
    s.yaw_rad = l["yaw_deg"].as<double>(s.yaw_rad / kDeg) * kDeg;
    s.rate_hz = l["rate_hz"].as<double>(s.rate_hz);
    const std::string cola = l["cola"].as<std::string>("b");
    if (cola != "a" && cola != "b") throw Error{w + "laser.cola: '" + cola + "' (a or b)"};
    s.cola_a = cola == "a";
    s.table_legs = l["table_legs"].as<bool>(s.table_legs);
    s.noise_m = l["noise_m"].as<double>(s.noise_m);
    if (!(s.rate_hz > 0 && s.rate_hz <= 50)) throw Error{w + "laser.rate_hz: in (0, 50]"};
    if (!(s.noise_m >= 0 && s.noise_m < 0.1)) throw Error{w + "laser.noise_m: in [0, 0.1)"};
  }
  CellConfig<double>& cell = b.cell;
  cell.hold_goal_in_safety_zone = root["hold_goal_in_safety_zone"].as<bool>(cell.hold_goal_in_safety_zone);
  cell.working_guard_m = root["working_guard_m"].as<double>(cell.working_guard_m);
  if (const auto st = root["stop"]) {
    check_keys(st, {"separation_m", "resume_m", "ramp_s"}, w + "stop.");
    cell.stop_separation_m = st["separation_m"].as<double>(cell.stop_separation_m);
    cell.stop_resume_m = st["resume_m"].as<double>(cell.stop_resume_m);
    cell.stop_ramp_s = st["ramp_s"].as<double>(cell.stop_ramp_s);
  }
  if (const auto pp = root["person_policy"]) {
    check_keys(pp, {"speed_mps", "timeout_s", "sensor_timeout_s", "trust_empty_scan"}, w + "person_policy.");
    auto ns = [](double sec) { return static_cast<std::int64_t>(std::llround(sec * 1e9)); };
    cell.person_speed_mps = pp["speed_mps"].as<double>(cell.person_speed_mps);
    cell.person_timeout_ns = ns(pp["timeout_s"].as<double>(seconds<double>(cell.person_timeout_ns)));
    cell.sensor_timeout_ns = ns(pp["sensor_timeout_s"].as<double>(seconds<double>(cell.sensor_timeout_ns)));
    cell.trust_empty_scan = pp["trust_empty_scan"].as<bool>(cell.trust_empty_scan);
  }
  if (!(cell.stop_resume_m >= cell.stop_separation_m)) throw Error{w + "stop.resume_m: must be >= stop.separation_m"};
  if (!(cell.stop_ramp_s > 0)) throw Error{w + "stop.ramp_s: must be > 0"};
  if (!(cell.person_speed_mps > 0)) throw Error{w + "person_policy.speed_mps: must be > 0"};
  if (cell.person_timeout_ns <= 0) throw Error{w + "person_policy.timeout_s: must be > 0"};
  if (cell.sensor_timeout_ns <= 0) throw Error{w + "person_policy.sensor_timeout_s: must be > 0"};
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

std::string cells_dir() { return SIDESTEP_CELLS_DIR; }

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

std::string unknown_key(const YAML::Node& node, std::initializer_list<const char*> allowed) {
  for (const auto& kv : node) {
    std::string key = kv.first.as<std::string>();
    bool known = false;
    for (const char* a : allowed) known = known || key == a;
    if (!known) return key;
  }
  return {};
}

bool set_param(AvoidanceParams<double>& p, const std::string& name, double value) {
  const ParamId id = find_param(name);
  if (id == ParamId::none) return false;
  p[id] = value;
  return true;
}

}  // namespace sidestep::boards
