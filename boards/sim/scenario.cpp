#include "scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <cmath>
#include <map>

namespace sidestep::sim {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Error {
  std::string what;
};

V3 vec3(const YAML::Node& n, const std::string& field) {
  if (!n || !n.IsSequence() || n.size() != 3) throw Error{field + ": expected [x, y, z]"};
  return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()};
}

ArmAngles<double> arm(const YAML::Node& n, const std::string& field) {
  if (!n) return {};
  if (!n.IsSequence() || n.size() != 3) throw Error{field + ": expected [elevation, azimuth, elbow] in degrees"};
  return {n[0].as<double>() * kDeg, n[1].as<double>() * kDeg, n[2].as<double>() * kDeg};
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

Scenario parse(const YAML::Node& root) {
  Scenario s;
  s.name = root["name"].as<std::string>("");
  if (s.name.empty()) throw Error{"name: missing"};
  s.description = root["description"].as<std::string>("");
  s.rate_hz = root["rate_hz"].as<double>(25);
  s.duration_s = root["duration_s"].as<double>(10);
  if (!(s.rate_hz > 0) || !(s.duration_s > 0)) throw Error{"rate_hz and duration_s must be > 0"};

  if (const auto r = root["robot"]) {
    const std::string model = r["model"].as<std::string>("iiwa7");
    if (model == "iiwa7")
      s.variant = IiwaVariant::lbr_iiwa_7_r800;
    else if (model == "iiwa14")
      s.variant = IiwaVariant::lbr_iiwa_14_r820;
    else
      throw Error{"robot.model: '" + model + "' (iiwa7 or iiwa14)"};
    const std::string flange = r["flange"].as<std::string>("media_flange_electric");
    const std::map<std::string, IiwaFlange> flanges = {
        {"none", IiwaFlange::none},
        {"media_flange_electric", IiwaFlange::media_flange_electric},
        {"media_flange_pneumatic", IiwaFlange::media_flange_pneumatic},
        {"media_flange_io_pneumatic", IiwaFlange::media_flange_io_pneumatic},
        {"media_flange_touch_pneumatic", IiwaFlange::media_flange_touch_pneumatic}};
    if (!flanges.count(flange)) throw Error{"robot.flange: '" + flange + "'"};
    s.flange = flanges.at(flange);
    if (r["tool_m"]) s.tool_m = vec3(r["tool_m"], "robot.tool_m");
    if (const auto q = r["q0_deg"]) {
      if (!q.IsSequence() || q.size() != 7) throw Error{"robot.q0_deg: expected 7 angles"};
      for (int i = 0; i < 7; ++i) s.q0_rad[i] = q[i].as<double>() * kDeg;
    }
  }
  if (const auto p = root["params"]) {
    for (const auto& kv : p) {
      const std::string key = kv.first.as<std::string>();
      if (key == "keep_orientation") {
        s.params.keep_orientation = kv.second.as<bool>();
        continue;
      }
      const ParamId id = find_param(key);
      if (id == ParamId::none) throw Error{"params." + key + ": unknown parameter"};
      s.params[id] = kv.second.as<double>();
    }
  }
  const auto path = root["path"];
  if (!path || !path.IsSequence() || path.size() == 0) throw Error{"path: at least one segment"};
  V3 prev = V3::Zero();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const auto n = path[i];
    const std::string where = "path[" + std::to_string(i) + "]";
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
    s.path.push_back(seg);
    prev = seg.end_m;
  }
  if (const auto h = root["human"]) {
    if (const auto d = h["dims"]) {
      auto get = [&](const char* k, double& f) {
        if (d[k]) f = d[k].as<double>();
      };
      get("torso_bottom_height_m", s.dims.torso_bottom_height_m);
      get("head_top_height_m", s.dims.head_top_height_m);
      get("shoulder_height_m", s.dims.shoulder_height_m);
      get("shoulder_half_width_m", s.dims.shoulder_half_width_m);
      get("upper_arm_m", s.dims.upper_arm_m);
      get("forearm_m", s.dims.forearm_m);
    }
    const auto kf = h["keyframes"];
    if (!kf || !kf.IsSequence() || kf.size() == 0) throw Error{"human.keyframes: at least one"};
    for (std::size_t i = 0; i < kf.size(); ++i) {
      const auto n = kf[i];
      const std::string where = "human.keyframes[" + std::to_string(i) + "]";
      HumanKeyframe k;
      k.t_s = n["t"].as<double>();
      k.pose.x_m = n["x"].as<double>();
      k.pose.y_m = n["y"].as<double>();
      k.pose.floor_z_m = h["floor_z_m"].as<double>(0.0);
      k.pose.yaw_rad = n["yaw_deg"].as<double>(180) * kDeg;
      k.pose.left = arm(n["left"], where + ".left");
      k.pose.right = arm(n["right"], where + ".right");
      if (!s.keyframes.empty() && !(k.t_s > s.keyframes.back().t_s)) throw Error{where + ".t: times must increase"};
      s.keyframes.push_back(k);
    }
  } else {
    throw Error{"human: missing (give one keyframe far away for an empty cell)"};
  }
  if (const auto l = root["laser"]) {
    s.laser.x_m = l["x"].as<double>(s.laser.x_m);
    s.laser.y_m = l["y"].as<double>(s.laser.y_m);
    s.laser.height_above_floor_m = l["height_above_floor_m"].as<double>(s.laser.height_above_floor_m);
    s.laser.yaw_rad = l["yaw_deg"].as<double>(s.laser.yaw_rad / kDeg) * kDeg;
    s.laser.rate_hz = l["rate_hz"].as<double>(s.laser.rate_hz);
    const std::string cola = l["cola"].as<std::string>("b");
    if (cola != "a" && cola != "b") throw Error{"laser.cola: '" + cola + "' (a or b)"};
    s.laser.cola_a = cola == "a";
    s.laser.table_legs = l["table_legs"].as<bool>(s.laser.table_legs);
    s.laser.noise_m = l["noise_m"].as<double>(s.laser.noise_m);
    if (!(s.laser.rate_hz > 0 && s.laser.rate_hz <= 50)) throw Error{"laser.rate_hz: in (0, 50]"};
    if (!(s.laser.noise_m >= 0 && s.laser.noise_m < 0.1)) throw Error{"laser.noise_m: in [0, 0.1)"};
  }
  CellConfig<double>& cell = s.cell;
  cell.hold_goal_in_safety_zone = root["hold_goal_in_safety_zone"].as<bool>(false);
  cell.working_guard_m = root["working_guard_m"].as<double>(cell.working_guard_m);
  if (const auto st = root["stop"]) {
    cell.stop_separation_m = st["separation_m"].as<double>(cell.stop_separation_m);
    cell.stop_resume_m = st["resume_m"].as<double>(cell.stop_resume_m);
    cell.stop_ramp_s = st["ramp_s"].as<double>(cell.stop_ramp_s);
  }
  if (const auto pp = root["person_policy"]) {
    auto ns = [](double sec) { return static_cast<std::int64_t>(std::llround(sec * 1e9)); };
    cell.person_speed_mps = pp["speed_mps"].as<double>(cell.person_speed_mps);
    cell.person_timeout_ns = ns(pp["timeout_s"].as<double>(seconds<double>(cell.person_timeout_ns)));
    cell.sensor_timeout_ns = ns(pp["sensor_timeout_s"].as<double>(seconds<double>(cell.sensor_timeout_ns)));
    cell.trust_empty_scan = pp["trust_empty_scan"].as<bool>(cell.trust_empty_scan);
  }
  if (const auto c = root["criteria"]) {
    if (c["min_distance_above_m"]) s.criteria.min_distance_above_m = c["min_distance_above_m"].as<double>();
    if (c["min_distance_at_most_m"]) s.criteria.min_distance_at_most_m = c["min_distance_at_most_m"].as<double>();
    s.criteria.goal_reached = c["goal_reached"].as<bool>(true);
    s.criteria.final_error_at_most_m = c["final_error_at_most_m"].as<double>(0.005);
    if (c["completion_time_at_most_s"])
      s.criteria.completion_time_at_most_s = c["completion_time_at_most_s"].as<double>();
    if (const auto r = c["reaction_distance_m"]) {
      if (!r.IsSequence() || r.size() != 2) throw Error{"criteria.reaction_distance_m: expected [low, high]"};
      s.criteria.reaction_distance_m = std::make_pair(r[0].as<double>(), r[1].as<double>());
    }
    if (c["reaction_speed_mps"]) s.criteria.reaction_speed_mps = c["reaction_speed_mps"].as<double>();
  }
  if (const ParamId bad = first_invalid_param(s.params); bad != ParamId::none) {
    const ParamInfo& info = kParams[static_cast<int>(bad)];
    const std::string why =
        bad == ParamId::l1_m ? "must be >= 0 and below l2_m" : std::string("must be ") + range_text(info.range);
    throw Error{"params." + std::string(info.name) + ": " + std::to_string(s.params[bad]) + " " +
                std::string(info.unit) + " " + why};
  }
  if (!(cell.stop_resume_m >= cell.stop_separation_m)) throw Error{"stop.resume_m: must be >= stop.separation_m"};
  if (!(cell.stop_ramp_s > 0)) throw Error{"stop.ramp_s: must be > 0"};
  if (!(cell.person_speed_mps > 0)) throw Error{"person_policy.speed_mps: must be > 0"};
  if (cell.person_timeout_ns <= 0) throw Error{"person_policy.timeout_s: must be > 0"};
  if (cell.sensor_timeout_ns <= 0) throw Error{"person_policy.sensor_timeout_s: must be > 0"};
  return s;
}

}  // namespace

std::string scenarios_dir() { return SIDESTEP_SIM_SCENARIOS_DIR; }

bool set_param(AvoidanceParams<double>& p, const std::string& name, double value) {
  const ParamId id = find_param(name);
  if (id == ParamId::none) return false;
  p[id] = value;
  return true;
}

std::optional<Scenario> load_scenario(const std::string& name_or_path, std::string& error) {
  std::filesystem::path file = name_or_path;
  if (!std::filesystem::exists(file)) file = std::filesystem::path(scenarios_dir()) / (name_or_path + ".yaml");
  if (!std::filesystem::exists(file)) {
    error = "no scenario '" + name_or_path + "' (neither a file nor one of " + scenarios_dir() + ")";
    return std::nullopt;
  }
  try {
    Scenario s = parse(YAML::LoadFile(file.string()));
    s.source = file.string();
    return s;
  } catch (const Error& e) {
    error = file.string() + ": " + e.what;
  } catch (const YAML::Exception& e) {
    error = file.string() + ": " + e.what();
  }
  return std::nullopt;
}

}  // namespace sidestep::sim
