#include "scenario.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>

namespace sidestep::sim {

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

using Error = boards::FieldError;
using boards::read_flag;
using boards::read_number;
using boards::read_text;

ArmAngles<double> arm(const YAML::Node& n, const std::string& field) {
  if (!n) return {};
  if (!n.IsSequence() || n.size() != 3) throw Error{field + ": expected [elevation, azimuth, elbow] in degrees"};
  ArmAngles<double> a;
  a.elevation = read_number(n[0], field + "[0]") * kDeg;
  a.azimuth = read_number(n[1], field + "[1]") * kDeg;
  a.elbow = read_number(n[2], field + "[2]") * kDeg;
  return a;
}

/// Every key must be known: a misspelt key is an error, never a default.
void check_keys(const YAML::Node& node, std::initializer_list<const char*> allowed, const std::string& where) {
  if (const std::string k = boards::unknown_key(node, allowed); !k.empty()) {
    throw Error{where + k + ": unknown key" +
                (where.empty() ? " (the cell's keys, robot, path, params, ..., go in the board)" : "")};
  }
}

/// One person: `where` is the field's prefix ("human." or "humans[i].").
HumanScript person(const YAML::Node& h, const std::string& where) {
  if (!h.IsMap()) throw Error{where.substr(0, where.size() - 1) + ": expected a map (dims, floor_z_m, keyframes)"};
  check_keys(h, {"dims", "floor_z_m", "keyframes"}, where);
  HumanScript p;
  if (const auto d = h["dims"]) {
    check_keys(d,
               {"torso_bottom_height_m", "head_top_height_m", "shoulder_height_m", "shoulder_half_width_m",
                "upper_arm_m", "forearm_m"},
               where + "dims.");
    auto get = [&](const char* k, double& f) { f = read_number(d[k], where + "dims." + k, f); };
    get("torso_bottom_height_m", p.dims.torso_bottom_height_m);
    get("head_top_height_m", p.dims.head_top_height_m);
    get("shoulder_height_m", p.dims.shoulder_height_m);
    get("shoulder_half_width_m", p.dims.shoulder_half_width_m);
    get("upper_arm_m", p.dims.upper_arm_m);
    get("forearm_m", p.dims.forearm_m);
  }
  const auto kf = h["keyframes"];
  if (!kf || !kf.IsSequence() || kf.size() == 0) throw Error{where + "keyframes: at least one"};
  for (std::size_t i = 0; i < kf.size(); ++i) {
    const auto n = kf[i];
    const std::string at = where + "keyframes[" + std::to_string(i) + "]";
    HumanKeyframe k;
    check_keys(n, {"t", "x", "y", "yaw_deg", "left", "right"}, at + ".");
    k.t_s = read_number(n["t"], at + ".t");
    k.pose.x_m = read_number(n["x"], at + ".x");
    k.pose.y_m = read_number(n["y"], at + ".y");
    k.pose.floor_z_m = read_number(h["floor_z_m"], where + "floor_z_m", 0.0);
    k.pose.yaw_rad = read_number(n["yaw_deg"], at + ".yaw_deg", 180) * kDeg;
    k.pose.left = arm(n["left"], at + ".left");
    k.pose.right = arm(n["right"], at + ".right");
    if (!p.keyframes.empty() && !(k.t_s > p.keyframes.back().t_s)) throw Error{at + ".t: times must increase"};
    p.keyframes.push_back(k);
  }
  return p;
}

Scenario parse(const YAML::Node& root) {
  check_keys(root, {"name", "description", "duration_s", "board", "rate_hz", "human", "humans", "criteria"}, "");
  Scenario s;
  s.name = read_text(root["name"], "name", "");
  if (s.name.empty()) throw Error{"name: missing"};
  s.description = read_text(root["description"], "description", "");
  s.duration_s = read_number(root["duration_s"], "duration_s", 10);
  if (!(s.duration_s > 0)) throw Error{"duration_s: must be > 0"};
  // The cell: a board file by name, or embedded.
  const auto b = root["board"];
  std::string error;
  if (!b) throw Error{"board: missing (the name of a file in " + boards::cells_dir() + ", or the board's keys)"};
  if (b.IsScalar()) {
    const auto board = boards::load_board(b.Scalar(), error);
    if (!board) throw Error{"board: " + error};
    static_cast<boards::Board&>(s) = *board;
  } else {
    if (!boards::parse_board(b, "board.", s, error)) throw Error{error};
    s.board_source = "embedded";
  }
  s.rate_hz = read_number(root["rate_hz"], "rate_hz", s.rate_hz);  // the test may run the cell at another rate
  if (!(s.rate_hz > 0)) throw Error{"rate_hz: must be > 0"};
  const auto one = root["human"], many = root["humans"];
  if (one && many) throw Error{"human, humans: give one of them (human: one person, humans: a list)"};
  if (one) {
    s.humans.push_back(person(one, "human."));
  } else if (many) {
    if (!many.IsSequence() || many.size() == 0) throw Error{"humans: expected a list of people (at least one)"};
    if (many.size() > static_cast<std::size_t>(kMaxScenarioHumans)) {
      throw Error{"humans: " + std::to_string(many.size()) + " people, the cell holds " +
                  std::to_string(kMaxScenarioHumans) + " (kMaxObstacles capsules)"};
    }
    for (std::size_t i = 0; i < many.size(); ++i) {
      s.humans.push_back(person(many[i], "humans[" + std::to_string(i) + "]."));
    }
  } else {
    throw Error{"human: missing (give one keyframe far away for an empty cell)"};
  }
  if (const auto c = root["criteria"]) {
    check_keys(c,
               {"min_distance_above_m", "min_distance_at_most_m", "goal_reached", "final_error_at_most_m",
                "completion_time_at_most_s", "reaction_distance_m", "reaction_speed_mps", "overshoot_at_most_m",
                "working_deviation_at_most_m"},
               "criteria.");
    auto optional = [&](const char* k, std::optional<double>& f) {
      if (c[k]) f = read_number(c[k], std::string("criteria.") + k);
    };
    optional("min_distance_above_m", s.criteria.min_distance_above_m);
    optional("min_distance_at_most_m", s.criteria.min_distance_at_most_m);
    s.criteria.goal_reached = read_flag(c["goal_reached"], "criteria.goal_reached", true);
    s.criteria.final_error_at_most_m =
        read_number(c["final_error_at_most_m"], "criteria.final_error_at_most_m", s.criteria.final_error_at_most_m);
    optional("completion_time_at_most_s", s.criteria.completion_time_at_most_s);
    optional("overshoot_at_most_m", s.criteria.overshoot_at_most_m);
    optional("working_deviation_at_most_m", s.criteria.working_deviation_at_most_m);
    if (const auto r = c["reaction_distance_m"]) {
      if (!r.IsSequence() || r.size() != 2) throw Error{"criteria.reaction_distance_m: expected [low, high]"};
      s.criteria.reaction_distance_m = std::make_pair(read_number(r[0], "criteria.reaction_distance_m[0]"),
                                                      read_number(r[1], "criteria.reaction_distance_m[1]"));
    }
    optional("reaction_speed_mps", s.criteria.reaction_speed_mps);
  }
  return s;
}

}  // namespace

std::string scenarios_dir() { return SIDESTEP_SIM_SCENARIOS_DIR; }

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
