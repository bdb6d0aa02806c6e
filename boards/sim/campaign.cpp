#include "campaign.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace sidestep::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
// A draw that keeps landing on the robot is a broken limit, not bad luck:
// after this many the last one stands (and the run shows it).
constexpr int kMaxRedraws = 100;
// smoothstep's peak speed is 1.5 times its average: a move of length L at
// peak speed v takes 1.5 L / v.
double move_time(double length, double peak_speed) { return std::max(0.2, 1.5 * length / peak_speed); }
}  // namespace

namespace {

/// Appends a keyframe: standing at `at` (floor height floor_z), facing yaw.
void add_key(HumanScript& h, double t, const V3& at, double floor_z, double yaw, const ArmAngles<double>& left,
             const ArmAngles<double>& right) {
  HumanKeyframe k;
  k.t_s = t;
  k.pose.x_m = at.x();
  k.pose.y_m = at.y();
  k.pose.floor_z_m = floor_z;
  k.pose.yaw_rad = yaw;
  k.pose.left = left;
  k.pose.right = right;
  h.keyframes.push_back(k);
}

double nominal_time(const Scenario& s) {
  double t = 0;
  for (const auto& sg : s.path) t += sg.length_m() / sg.speed_mps;
  return t;
}

/// A co-worker who walks in from a random direction to a point in reach of
/// a random point near a CA segment, reaches for it (peak hand speed as
/// drawn), hesitates back and forth 0..2 times, holds, withdraws and walks
/// out. Returns the time they are gone in `t_end`.
HumanScript reacher(const Scenario& s, const HumanScript& base, std::mt19937_64& rng, const CampaignLimits& lim,
                    double& t_end) {
  auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  HumanScript h;
  h.dims = base.dims;
  // Target: a point on a CA segment, 5 to 20 cm beside it (the workpiece).
  std::vector<int> ca;
  for (int i = 0; i < static_cast<int>(s.path.size()); ++i) {
    if (s.path[i].avoidance_enabled && s.path[i].length_m() > 0) ca.push_back(i);
  }
  const auto& seg = s.path[ca.empty() ? 0 : ca[std::uniform_int_distribution<std::size_t>(0, ca.size() - 1)(rng)]];
  V3 target = seg.at(uni(0, 1) * seg.length_m());
  const double phi = uni(-kPi, kPi);
  target += uni(0.05, 0.20) * V3(std::cos(phi), std::sin(phi), 0) + V3(0, 0, uni(-0.05, 0.05));
  // Where the human stands: in front of the robot (x > 0 side), facing the target.
  const double theta = uni(-kPi / 3, kPi / 3);
  const V3 dir(std::cos(theta), std::sin(theta), 0);
  const double reach = h.dims.upper_arm_m + h.dims.forearm_m;
  const double floor_z = base.keyframes.empty() ? 0.0 : base.keyframes.front().pose.floor_z_m;
  const double drop = floor_z + h.dims.shoulder_height_m - target.z();
  const double want = reach + uni(0.0, 0.15);  // the hand stops 0 to 15 cm short of the target
  const double horiz = want > std::abs(drop) ? std::sqrt(want * want - drop * drop) : 0.25;
  const V3 stand = target + dir * std::max(0.30, horiz);
  const V3 start = stand + dir * 2.5;
  const double yaw = std::atan2(-dir.y(), -dir.x());
  // The right arm's angles that point it at the target, from the shoulder.
  const V3 shoulder = stand + V3(-std::sin(yaw), std::cos(yaw), 0) * (-h.dims.shoulder_half_width_m) +
                      V3(0, 0, floor_z + h.dims.shoulder_height_m);
  V3 d = (target - shoulder).normalized();
  const double bx = std::cos(yaw) * d.x() + std::sin(yaw) * d.y();  // body frame
  const double by = -std::sin(yaw) * d.x() + std::cos(yaw) * d.y();
  ArmAngles<double> reach_arm{std::acos(std::clamp(-d.z(), -1.0, 1.0)), std::atan2(-by, bx), 0.0};
  ArmAngles<double> rest{0.1, 0.0, 0.3};
  ArmAngles<double> hesitate = reach_arm;
  hesitate.elevation *= 0.6;
  hesitate.elbow = 0.8;

  const double v_walk = uni(lim.walk_speed_min_mps, lim.walk_speed_max_mps);
  const double v_hand = uni(lim.hand_speed_min_mps, lim.hand_speed_max_mps);
  const int hes = std::uniform_int_distribution<int>(0, lim.hesitations_max)(rng);
  const double t_walk = move_time(2.5, v_walk);
  const double t_reach = move_time(reach * reach_arm.elevation, v_hand);
  const double t_hes = move_time(reach * 0.4 * reach_arm.elevation, v_hand);
  const double arrive = uni(0.5, std::max(1.0, 0.8 * nominal_time(s)));
  auto key = [&](double t, const V3& at, const ArmAngles<double>& right) {
    add_key(h, t, at, floor_z, yaw, rest, right);
  };
  double t = arrive - t_walk;
  key(t, start, rest);
  key(t += t_walk, stand, rest);
  key(t += t_reach, stand, reach_arm);
  for (int i = 0; i < hes; ++i) {
    key(t += t_hes, stand, hesitate);
    key(t += t_hes, stand, reach_arm);
  }
  key(t += 1.0, stand, reach_arm);  // places the sticker
  key(t += t_reach, stand, rest);
  key(t += t_walk, start, rest);
  t_end = t;
  return h;
}

/// A co-worker who walks past the robot at a drawn speed, arms at rest,
/// along a straight line whose closest approach to the robot base is 0.9
/// to 1.4 m (in front of it, x > 0), 3 m before and after.
HumanScript walker(const Scenario& s, const HumanScript& base, std::mt19937_64& rng, const CampaignLimits& lim,
                   double& t_end) {
  auto uni = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  HumanScript h;
  h.dims = base.dims;
  const double floor_z = base.keyframes.empty() ? 0.0 : base.keyframes.front().pose.floor_z_m;
  const double theta = uni(-kPi / 3, kPi / 3);  // where the line passes closest to the base
  const double r = uni(0.9, 1.4);
  const V3 closest = r * V3(std::cos(theta), std::sin(theta), 0);
  const V3 along = (uni(0, 1) < 0.5 ? 1.0 : -1.0) * V3(-std::sin(theta), std::cos(theta), 0);
  const double v_walk = uni(lim.walk_speed_min_mps, lim.walk_speed_max_mps);
  const double pass = uni(0.5, std::max(1.0, 0.8 * nominal_time(s)));  // at `closest`
  const double t_half = move_time(3.0, v_walk) / 1.5;                  // constant speed through the middle
  const double yaw = std::atan2(along.y(), along.x());
  const ArmAngles<double> rest{0.1, 0.0, 0.3};
  auto key = [&](double t, const V3& at) { add_key(h, t, at, floor_z, yaw, rest, rest); };
  key(pass - t_half, closest - 3.0 * along);
  key(pass, closest);
  key(pass + t_half, closest + 3.0 * along);
  t_end = pass + t_half;
  return h;
}

}  // namespace

Scenario randomise(const Scenario& base, std::uint64_t seed, int run, const CampaignLimits& lim, const StartRule* rule,
                   int* redraws) {
  Scenario s = base;
  s.name = base.name + "#" + std::to_string(run);
  const HumanScript& person = base.humans.front();
  StartRule own;
  if (rule == nullptr) {
    own = start_rule(base);
    rule = &own;
  }
  // A person drawn within the robot's protective separation distance at
  // their speed (or within d_cr, or inside the robot) at t = 0 is drawn
  // again from the same stream: the run would start where even a robot at
  // rest is too close for that person, which no law can undo. Counted.
  int again = 0;
  auto draw = [&](auto&& make) {
    for (int k = 0;; ++k) {
      HumanScript h = make();
      if (k >= kMaxRedraws || rule->margin_m(h) > 0) return h;
      ++again;
    }
  };
  // The first person: a co-worker reaching in, drawn exactly as when the
  // campaigns had one person (the same seed gives the same first person).
  std::mt19937_64 rng(seed * 1000003ULL + static_cast<std::uint64_t>(run));
  double t_end = 0;
  s.humans.clear();
  s.humans.push_back(draw([&] { return reacher(s, person, rng, lim, t_end); }));
  // The others, each from its own stream: half reach in, half walk past.
  std::mt19937_64 crowd(seed * 1000003ULL + static_cast<std::uint64_t>(run) + 0x9e3779b97f4a7c15ULL);
  const int people =
      std::uniform_int_distribution<int>(lim.people_min, std::max(lim.people_min, lim.people_max))(crowd);
  for (int i = 1; i < people; ++i) {
    double t = 0;
    s.humans.push_back(draw([&] {
      return std::uniform_real_distribution<double>(0, 1)(crowd) < 0.5 ? reacher(s, person, crowd, lim, t)
                                                                       : walker(s, person, crowd, lim, t);
    }));
    t_end = std::max(t_end, t);
  }
  if (redraws != nullptr) *redraws = again;
  // Enough time to finish after everybody has left.
  s.duration_s = std::max(base.duration_s, t_end + nominal_time(s) + 6.0);
  return s;
}

CampaignResult run_campaign(const Scenario& base, int runs, std::uint64_t seed, double rate_hz,
                            const std::string& out_dir, bool progress, const CampaignLimits& lim) {
  CampaignResult res;
  res.runs = runs;
  nlohmann::json rows = nlohmann::json::array();
  const StartRule rule = start_rule(base);
  for (int i = 0; i < runs; ++i) {
    int redraws = 0;
    const Scenario s = randomise(base, seed, i, lim, &rule, &redraws);
    res.redraws += redraws;
    if (redraws > 0) ++res.runs_redrawn;
    nlohmann::json row = {{"run", i}, {"people", s.humans.size()}, {"redraws", redraws}};
    for (int k = 0; k < 2; ++k) {
      RunOptions opt;
      opt.strategy = k == 0 ? Strategy::avoid : Strategy::stop;
      opt.rate_hz = rate_hz;
      opt.keep_trace = false;
      const Summary sum = run(s, opt).summary;
      if (sum.contact) ++res.contacts[k];
      if (sum.steps_below_critical > 0) ++res.runs_below_critical[k];
      res.steps_below_critical[k] += sum.steps_below_critical;
      if (sum.steps_below_critical_robot_approaching > 0) ++res.runs_below_critical_robot_approaching[k];
      if (sum.steps_supervisor_stop > 0) {
        if (res.runs_supervisor_stop[k]++ == 0) res.first_supervisor_stop_run[k] = i;
      }
      if (sum.steps_supervisor_slow > 0) ++res.runs_supervisor_slow[k];
      if (sum.steps_supervisor_acted > 0) {
        if (res.runs_supervisor_acted[k]++ == 0) res.first_supervisor_acted_run[k] = i;
      }
      if (sum.steps_limits_scaled > 0) ++res.runs_limits_scaled[k];
      if (sum.min_distance_m - sum.critical_distance_m < res.min_margin_m[k]) {
        res.min_margin_m[k] = sum.min_distance_m - sum.critical_distance_m;
        res.worst_run[k] = i;
      }
      res.max_overshoot_m[k] = std::max(res.max_overshoot_m[k], sum.overshoot_m);
      res.min_fixture_margin_m[k] = std::min(res.min_fixture_margin_m[k], sum.fixture_margin_m);
      res.max_final_error_m[k] = std::max(res.max_final_error_m[k], sum.final_error_m);
      res.runs_inside_fixture[k] += sum.steps_inside_fixture > 0 ? 1 : 0;
      res.max_working_deviation_m[k] =
          std::max({res.max_working_deviation_m[k], sum.working_deviation_m, sum.working_entry_m});
      res.max_joint_accel_rad_s2[k] = std::max(res.max_joint_accel_rad_s2[k], sum.max_joint_accel_rad_s2);
      res.max_command_accel_ratio[k] = std::max(res.max_command_accel_ratio[k], sum.max_command_accel_ratio);
      res.max_command_jerk_ratio[k] = std::max(res.max_command_jerk_ratio[k], sum.max_command_jerk_ratio);
      if (sum.goal_reached && sum.completion_time_s >= 0) {
        ++res.completed[k];
        res.penalty_s[k].push_back(sum.completion_time_s - sum.nominal_time_s);
      }
      if (k == 0) {
        row["nominal_time_s"] = sum.nominal_time_s;
        row["path_bound_time_s"] = sum.path_bound_time_s;
        if (sum.path_bound_time_s >= 0) res.path_bound_penalty_s.push_back(sum.path_bound_time_s - sum.nominal_time_s);
        row["task_bound_time_s"] = sum.task_bound_time_s;
        if (sum.task_bound_time_s >= 0) res.task_bound_penalty_s.push_back(sum.task_bound_time_s - sum.nominal_time_s);
      }
      row[k == 0 ? "avoid" : "stop"] = {
          {"min_distance_m", sum.min_distance_m},
          {"contact", sum.contact},
          {"steps_below_critical", sum.steps_below_critical},
          {"steps_below_critical_robot_approaching", sum.steps_below_critical_robot_approaching},
          {"steps_supervisor_stop", sum.steps_supervisor_stop},
          {"steps_supervisor_slow", sum.steps_supervisor_slow},
          {"steps_supervisor_acted", sum.steps_supervisor_acted},
          {"steps_limits_scaled", sum.steps_limits_scaled},
          {"goal_reached", sum.goal_reached},
          {"completion_time_s", sum.completion_time_s},
          {"overshoot_m", sum.overshoot_m},
          {"fixture_margin_m", sum.fixture_margin_m},
          {"final_error_m", sum.final_error_m},
          {"working_deviation_m", std::max(sum.working_deviation_m, sum.working_entry_m)},
          {"max_joint_accel_rad_s2", sum.max_joint_accel_rad_s2}};
    }
    rows.push_back(row);
    if (progress && (runs < 10 || (i + 1) % (runs / 10) == 0)) {
      std::printf("  campaign: %d/%d runs, runs below d_cr avoid %d stop %d, contacts avoid %d stop %d\n", i + 1, runs,
                  res.runs_below_critical[0], res.runs_below_critical[1], res.contacts[0], res.contacts[1]);
      std::fflush(stdout);
    }
  }
  auto pct = [](std::vector<double> v, double p) {
    if (v.empty()) return -1.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(std::lround(p * double(v.size() - 1))))];
  };
  // A penalty's p50, p90 and max (with_count: and "runs", how many values).
  auto spread = [&](const std::vector<double>& v, bool with_count) {
    nlohmann::json j = {{"p50", pct(v, 0.5)}, {"p90", pct(v, 0.9)}, {"max", pct(v, 1.0)}};
    if (with_count) j["runs"] = v.size();
    return j;
  };
  nlohmann::json agg = {{"base_scenario", base.name},
                        {"runs", runs},
                        {"seed", seed},
                        {"rate_hz", rate_hz},
                        {"repulsion", base.params.repulsion == RepulsionMode::all_pairs ? "all_pairs" : "closest_pair"},
                        {"shape_command", base.cell.shape_command},
                        {"people", {lim.people_min, lim.people_max}},
                        {"people_redrawn", res.redraws},
                        {"runs_with_a_redraw", res.runs_redrawn},
                        {"path_bound_penalty_s", spread(res.path_bound_penalty_s, true)},
                        {"task_bound_penalty_s", spread(res.task_bound_penalty_s, true)}};
  for (int k = 0; k < 2; ++k) {
    agg[k == 0 ? "avoid" : "stop"] = {
        {"runs_below_critical", res.runs_below_critical[k]},
        {"steps_below_critical", res.steps_below_critical[k]},
        {"runs_below_critical_robot_approaching", res.runs_below_critical_robot_approaching[k]},
        {"contacts", res.contacts[k]},
        {"worst_run", res.worst_run[k]},
        {"runs_supervisor_stop", res.runs_supervisor_stop[k]},
        {"runs_supervisor_slow", res.runs_supervisor_slow[k]},
        {"first_supervisor_stop_run", res.first_supervisor_stop_run[k]},
        {"runs_supervisor_acted", res.runs_supervisor_acted[k]},
        {"first_supervisor_acted_run", res.first_supervisor_acted_run[k]},
        {"runs_limits_scaled", res.runs_limits_scaled[k]},
        {"completion_rate", runs ? double(res.completed[k]) / runs : 0.0},
        {"min_margin_over_critical_m", res.min_margin_m[k]},
        {"max_overshoot_m", res.max_overshoot_m[k]},
        {"min_fixture_margin_m", res.min_fixture_margin_m[k]},
        {"runs_inside_fixture", res.runs_inside_fixture[k]},
        {"max_final_error_m", res.max_final_error_m[k]},
        {"max_working_deviation_m", res.max_working_deviation_m[k]},
        {"max_joint_accel_rad_s2", res.max_joint_accel_rad_s2[k]},
        {"max_command_accel_ratio", res.max_command_accel_ratio[k]},
        {"max_command_jerk_ratio", res.max_command_jerk_ratio[k]},
        {"time_penalty_s", spread(res.penalty_s[k], false)}};
  }
  res.json = agg.dump(2);
  if (!out_dir.empty()) {
    std::filesystem::create_directories(out_dir);
    std::ofstream(out_dir + "/campaign.json") << res.json << '\n';
    std::ofstream(out_dir + "/campaign_runs.json") << rows.dump(1) << '\n';
  }
  return res;
}

}  // namespace sidestep::sim
