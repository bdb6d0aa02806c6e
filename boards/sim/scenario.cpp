#include "scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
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

double* param_field(AvoidanceParams<double>& p, const std::string& name) {
  const std::map<std::string, double*> fields = {
      {"d_cr_m", &p.d_cr_m},         {"d1_m", &p.d1_m},
      {"c_v_s", &p.c_v_s},           {"k1_mps", &p.k1_mps},
      {"k2", &p.k2},                 {"l1_m", &p.l1_m},
      {"l2_m", &p.l2_m},             {"v_rep_max_mps", &p.v_rep_max_mps},
      {"v_max_mps", &p.v_max_mps},   {"a_max_mps2", &p.a_max_mps2},
      {"k_p_per_s", &p.k_p_per_s},   {"k_i_per_s2", &p.k_i_per_s2},
      {"v_att_max_mps", &p.v_att_max_mps}, {"k_o_per_s", &p.k_o_per_s},
      {"lambda_m", &p.lambda_m},     {"joint_speed_fraction", &p.joint_speed_fraction},
      {"q_limit_margin_rad", &p.q_limit_margin_rad}, {"q_limit_band_rad", &p.q_limit_band_rad},
      {"v_rel_filter_tau_s", &p.v_rel_filter_tau_s}};
  const auto it = fields.find(name);
  return it == fields.end() ? nullptr : it->second;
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
    if (model == "iiwa7") s.variant = IiwaVariant::lbr_iiwa_7_r800;
    else if (model == "iiwa14") s.variant = IiwaVariant::lbr_iiwa_14_r820;
    else throw Error{"robot.model: '" + model + "' (iiwa7 or iiwa14)"};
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
      double* f = param_field(s.params, key);
      if (!f) throw Error{"params." + key + ": unknown parameter"};
      *f = kv.second.as<double>();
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
    if (type == "line") seg.type = SegmentType::line;
    else if (type == "arc") seg.type = SegmentType::arc;
    else throw Error{where + ".type: '" + type + "' (line or arc)"};
    if (n["from"]) seg.start_m = vec3(n["from"], where + ".from");
    else if (i > 0) seg.start_m = prev;
    else throw Error{where + ".from: the first segment needs a start"};
    seg.end_m = vec3(n["to"], where + ".to");
    if (seg.type == SegmentType::arc) seg.centre_m = vec3(n["centre"], where + ".centre");
    seg.speed_mps = n["speed_mps"].as<double>(0);
    seg.avoidance_enabled = n["avoidance"].as<bool>(true);
    Path<double, 1> check;
    if (check.push(seg) != PathStatus::ok) {
      throw Error{where + ": invalid segment (speed must be > 0; an arc's ends must lie on one circle about its centre)"};
    }
    s.path.push_back(seg);
    prev = seg.end_m;
  }
  if (const auto h = root["human"]) {
    if (const auto d = h["dims"]) {
      auto get = [&](const char* k, double& f) { if (d[k]) f = d[k].as<double>(); };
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
  s.hold_goal_in_safety_zone = root["hold_goal_in_safety_zone"].as<bool>(false);
  s.working_guard_m = root["working_guard_m"].as<double>(s.working_guard_m);
  if (const auto st = root["stop"]) {
    s.stop_separation_m = st["separation_m"].as<double>(s.stop_separation_m);
    s.stop_resume_m = st["resume_m"].as<double>(s.stop_resume_m);
    s.stop_ramp_s = st["ramp_s"].as<double>(s.stop_ramp_s);
  }
  if (const auto c = root["criteria"]) {
    if (c["min_distance_above_m"]) s.criteria.min_distance_above_m = c["min_distance_above_m"].as<double>();
    if (c["min_distance_at_most_m"]) s.criteria.min_distance_at_most_m = c["min_distance_at_most_m"].as<double>();
    s.criteria.goal_reached = c["goal_reached"].as<bool>(true);
    s.criteria.final_error_at_most_m = c["final_error_at_most_m"].as<double>(0.005);
    if (c["completion_time_at_most_s"]) s.criteria.completion_time_at_most_s = c["completion_time_at_most_s"].as<double>();
    if (const auto r = c["reaction_distance_m"]) {
      if (!r.IsSequence() || r.size() != 2) throw Error{"criteria.reaction_distance_m: expected [low, high]"};
      s.criteria.reaction_distance_m = std::make_pair(r[0].as<double>(), r[1].as<double>());
    }
    if (c["reaction_speed_mps"]) s.criteria.reaction_speed_mps = c["reaction_speed_mps"].as<double>();
  }
  if (const Diagnostic<double> d = validate(s.params); d.status != StepStatus::ok) {
    throw Error{"params: invalid value " + std::to_string(d.value) + " (parameter #" + std::to_string(d.index) + ")"};
  }
  return s;
}

}  // namespace

std::string scenarios_dir() { return SIDESTEP_SIM_SCENARIOS_DIR; }

bool set_param(AvoidanceParams<double>& p, const std::string& name, double value) {
  double* f = param_field(p, name);
  if (!f) return false;
  *f = value;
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
