// sidestep-sim: the cell simulation. One closed-loop run of a scenario, or a
// randomised campaign over it; see docs/scenarios.md.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <cstdlib>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "sidestep/boards/cli.hpp"
#include "campaign.hpp"
#include "sim.hpp"

namespace cli = sidestep::cli;

extern char** environ;

namespace {

/// Runs `script DIR` under Debian's python3; its exit status (-1: not run).
int run_script(const char* script, const std::string& dir) {
  // Debian's interpreter, which has python3-matplotlib (a pyenv or venv
  // python3 earlier on PATH may not).
  const char* python = access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  std::vector<std::string> args = {python, script, dir};
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid;
  if (posix_spawnp(&pid, python, nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-sim: closed-loop cell simulation of the sidestep controller"};
  std::string scenario_name = "config3", out_dir, strategy = "avoid";
  double rate = 0;
  int runs = 0;
  std::uint64_t seed = 1;
  bool no_plots = false, quiet = false;
  int replay = -1;
  std::string human_source = "truth";
  std::string robot_link = "direct";
  std::vector<std::string> sets;
  app.add_option("--scenario", scenario_name, "a shipped scenario name or a YAML file")->capture_default_str();
  app.add_option("--out", out_dir, "output folder")->required();
  app.add_option("--strategy", strategy, "avoid (sidestep) or stop (industrial baseline)")
      ->check(CLI::IsMember({"avoid", "stop"}))
      ->capture_default_str();
  app.add_option("--rate", rate, "control rate in Hz (default: the scenario's)")->check(CLI::PositiveNumber);
  app.add_option("--runs", runs, "randomised campaign of N runs (both strategies)")->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "campaign seed")->capture_default_str();
  app.add_option("--replay", replay,
                 "run campaign run K alone (same --seed; with --runs N, K < N), with all outputs: a campaign's "
                 "command plus --replay K replays its run K")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--set", sets, "override a gain: NAME=VALUE (AvoidanceParams field)");
  std::string repulsion, shape;
  app.add_option("--repulsion", repulsion, "closest_pair (the paper) or all_pairs (default: the board's)")
      ->check(CLI::IsMember({"closest_pair", "all_pairs"}));
  app.add_option("--shape", shape,
                 "on or off: shape the command within the robot's acceleration and jerk bounds (default: the "
                 "board's)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--robot-link", robot_link,
                 "the robot behind: direct (in process), kst (DirectServo over TCP to the KST server emulator) "
                 "or fri (FRI over UDP to the controller emulator; the rate must be 1000/N Hz, N = 1..10 ms)")
      ->check(CLI::IsMember({"direct", "kst", "fri"}))
      ->capture_default_str();
  app.add_option("--human-source", human_source,
                 "truth (the scenario's human), laser (legs rendered as TiM781S scans, served by the scanner "
                 "emulator on loopback, read by the real driver and the leg perception) or sensors (the laser's "
                 "base and five Tech-IMUs on an in-process CAN bus, through the real driver and the core's body "
                 "estimate)")
      ->check(CLI::IsMember({"truth", "laser", "sensors"}))
      ->capture_default_str();
  std::string imu_link;
  app.add_option("--imu-link", imu_link,
                 "sensors: the suit's link, by default the board's imu_suit.link: technaid (five Tech-IMUs on an "
                 "in-process CAN bus), xbus (five Xsens MTis, each on its own pty through the Xbus driver) or "
                 "liberty (a Polhemus Liberty's five sensors, stations 1 to 5, on one pty through the Liberty "
                 "driver; their positions and orientations give the body, as the paper's configurations 1 and 2)")
      ->check(CLI::IsMember({"technaid", "xbus", "liberty"}));
  std::vector<double> occlude;
  app.add_option("--occlude", occlude,
                 "laser path: the person is hidden from the scanner from FROM to TO seconds (an occlusion; "
                 "the cell's person policy keeps them)")
      ->expected(2);
  std::vector<double> dropout;
  app.add_option("--sensor-dropout", dropout,
                 "sensors path: the suit's samples are lost on their way to the body estimate from FROM to TO "
                 "seconds (a link dropout; the estimate's stale rules and the cell's person policy act)")
      ->expected(2);
  std::string people = "1";
  app.add_option("--people", people,
                 "campaigns: people per run, N or MIN-MAX (drawn uniformly; the first reaches in, each other one "
                 "reaches in or walks past the robot)")
      ->capture_default_str();
  app.add_flag("--no-plots", no_plots, "do not call the plotting script nor write the replay page");
  app.add_flag("--quiet", quiet, "print only errors and the result line");
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;

  std::string error;
  auto scenario = sidestep::sim::load_scenario(scenario_name, error);
  if (!scenario) {
    std::fprintf(stderr, "sidestep-sim: %s\n", error.c_str());
    return cli::code(cli::Exit::usage);
  }
  for (const auto& kv : sets) {
    const auto eq = kv.find('=');
    char* end = nullptr;
    const double v = eq == std::string::npos ? 0 : std::strtod(kv.c_str() + eq + 1, &end);
    if (eq == std::string::npos || end == kv.c_str() + eq + 1 ||
        !sidestep::sim::set_param(scenario->params, kv.substr(0, eq), v)) {
      std::fprintf(stderr, "sidestep-sim: --set %s: expected NAME=VALUE with a known parameter\n", kv.c_str());
      return cli::code(cli::Exit::usage);
    }
  }
  if (!repulsion.empty()) (void)sidestep::boards::parse_repulsion(repulsion, scenario->params.repulsion);
  if (!shape.empty()) scenario->cell.shape_command = shape == "on";
  if (const auto c = sidestep::validate(scenario->params); !c.ok()) {
    const auto& info = sidestep::kParams[static_cast<int>(c.field)];
    std::fprintf(stderr, "sidestep-sim: params.%.*s = %g %.*s: %s\n", int(info.name.size()), info.name.data(), c.value,
                 int(info.unit.size()), info.unit.data(), c.rule);
    return cli::code(cli::Exit::usage);
  }

  if (!imu_link.empty() && human_source != "sensors") {
    std::fprintf(stderr, "sidestep-sim: --imu-link needs --human-source sensors\n");
    return cli::code(cli::Exit::usage);
  }
  if (!dropout.empty() && (human_source != "sensors" || !(dropout[1] > dropout[0]) || dropout[0] < 0)) {
    std::fprintf(stderr, "sidestep-sim: --sensor-dropout FROM TO needs --human-source sensors and 0 <= FROM < TO\n");
    return cli::code(cli::Exit::usage);
  }
  if (!occlude.empty()) {
    if (human_source == "truth" || !(occlude[1] > occlude[0])) {
      std::fprintf(stderr, "sidestep-sim: --occlude FROM TO needs --human-source laser or sensors and TO > FROM\n");
      return cli::code(cli::Exit::usage);
    }
    scenario->laser.occluded_from_s = occlude[0];
    scenario->laser.occluded_until_s = occlude[1];
  }
  sidestep::sim::CampaignLimits limits;
  {
    const auto dash = people.find('-');
    char* end = nullptr;
    const long lo = std::strtol(people.c_str(), &end, 10);
    const bool lo_ok =
        end != people.c_str() && (dash == std::string::npos ? *end == '\0' : end == people.c_str() + dash);
    const long hi = dash == std::string::npos ? lo : std::strtol(people.c_str() + dash + 1, &end, 10);
    const bool hi_ok = dash == std::string::npos || (end != people.c_str() + dash + 1 && *end == '\0');
    if (!lo_ok || !hi_ok || lo < 1 || hi < lo || hi > sidestep::sim::kMaxScenarioHumans) {
      std::fprintf(stderr, "sidestep-sim: --people %s: expected N or MIN-MAX with 1 <= MIN <= MAX <= %d\n",
                   people.c_str(), sidestep::sim::kMaxScenarioHumans);
      return cli::code(cli::Exit::usage);
    }
    limits.people_min = static_cast<int>(lo);
    limits.people_max = static_cast<int>(hi);
  }
  if (runs > 0 && human_source != "truth") {
    std::fprintf(stderr, "sidestep-sim: --human-source %s runs single scenarios, not campaigns\n",
                 human_source.c_str());
    return cli::code(cli::Exit::usage);
  }
  if (runs > 0 && replay < 0 && robot_link != "direct") {
    std::fprintf(stderr, "sidestep-sim: --robot-link %s runs single scenarios (or --replay K), not campaigns\n",
                 robot_link.c_str());
    return cli::code(cli::Exit::usage);
  }
  if (replay >= 0 && runs > 0 && replay >= runs) {
    std::fprintf(stderr, "sidestep-sim: --replay %d is not a run of a %d-run campaign (0..%d)\n", replay, runs,
                 runs - 1);
    return cli::code(cli::Exit::usage);
  }
  if (runs > 0 && replay < 0) {
    const double r = rate > 0 ? rate : scenario->rate_hz;
    std::printf(
        "sidestep-sim: campaign of %d randomised runs on %s at %.0f Hz, seed %llu, %d-%d people, both strategies\n",
        runs, scenario->name.c_str(), r, static_cast<unsigned long long>(seed), limits.people_min, limits.people_max);
    const auto c = sidestep::sim::run_campaign(*scenario, runs, seed, r, out_dir, !quiet, limits);
    std::printf("%s\n", c.json.c_str());
    const bool paged = !no_plots && !out_dir.empty() && run_script(SIDESTEP_SIM_CAMPAIGN_SCRIPT, out_dir) == 0;
    std::printf("sidestep-sim: results in %s/campaign.json (per run: campaign_runs.json%s)\n", out_dir.c_str(),
                paged ? "; the summary page: campaign.html" : "");
    return cli::code(cli::Exit::ok);
  }

  if (replay >= 0) *scenario = sidestep::sim::randomise(*scenario, seed, replay, limits);
  sidestep::sim::RunOptions opt;
  opt.strategy = strategy == "stop" ? sidestep::sim::Strategy::stop : sidestep::sim::Strategy::avoid;
  opt.rate_hz = rate;
  opt.human_source = human_source == "laser"     ? sidestep::sim::HumanSource::laser
                     : human_source == "sensors" ? sidestep::sim::HumanSource::sensors
                                                 : sidestep::sim::HumanSource::truth;
  if (imu_link.empty()) imu_link = scenario->imu_link;
  opt.imu_link = imu_link == "xbus"      ? sidestep::sim::ImuLink::xbus_pty
                 : imu_link == "liberty" ? sidestep::sim::ImuLink::liberty_pty
                                         : sidestep::sim::ImuLink::technaid_can;
  opt.robot_link = robot_link == "kst"   ? sidestep::sim::RobotLinkKind::kst
                   : robot_link == "fri" ? sidestep::sim::RobotLinkKind::fri
                                         : sidestep::sim::RobotLinkKind::direct;
  if (!dropout.empty()) {
    opt.sensor_dropout_from_s = dropout[0];
    opt.sensor_dropout_until_s = dropout[1];
  }
  const auto result = sidestep::sim::run(*scenario, opt);
  if (const auto err = sidestep::sim::write_outputs(result, out_dir); !err.empty()) {
    std::fprintf(stderr, "sidestep-sim: %s\n", err.c_str());
    return cli::code(cli::Exit::cannot_connect);  // the output folder does not open
  }
  const auto& s = result.summary;
  if (!quiet) {
    std::printf("sidestep-sim: %s (%s), strategy %s at %.0f Hz\n", s.scenario.c_str(), scenario->description.c_str(),
                s.strategy.c_str(), s.rate_hz);
    std::printf("  closest approach  %.3f m (critical distance %.3f m)%s\n", s.min_distance_m, s.critical_distance_m,
                s.contact ? ", CONTACT" : "");
    if (s.completion_time_s >= 0) {
      std::printf("  goal reached      at %.2f s (nominal %.2f s)\n", s.completion_time_s, s.nominal_time_s);
    } else {
      std::printf("  goal not reached  (final error %.4f m)\n", s.final_error_m);
    }
    std::printf("  precision         overshoot past the end %.1f mm", s.overshoot_m * 1e3);
    if (s.working_deviation_m > 0) {
      std::printf(", off the working segment %.1f mm (%.1f mm on entry)", s.working_deviation_m * 1e3,
                  s.working_entry_m * 1e3);
    }
    std::printf("\n");
    // Only meaningful where the robot starts at rest and has to react (config2).
    if (scenario->criteria.reaction_distance_m && s.reaction_distance_m >= 0) {
      std::printf("  robot reacted at  d_min %.3f m\n", s.reaction_distance_m);
    }
    if (s.laser_scans >= 0) {
      std::printf(
          "  laser path        %d scans through the driver (%d lost); base position error p50 %.3f m, "
          "p95 %.3f m, max %.3f m; first estimate at %.2f s; %d steps with the person near and no estimate\n",
          s.laser_scans, s.laser_scans_lost, s.laser_error_p50_m, s.laser_error_p95_m, s.laser_error_max_m,
          s.laser_first_estimate_s, s.laser_steps_without_estimate);
    }
    if (s.imu_samples >= 0 && s.imu_link != "technaid") {
      const bool xbus = s.imu_link == "xbus";
      std::printf(
          "  IMU suit          %lld samples through the %s (%lld missed, %lld %s, %lld parse errors, %lld "
          "lockstep timeouts); capsule endpoint error p50 %.3f m, p95 "
          "%.3f m, max %.3f m; bound p50 %.3f m, max %.3f m; %d endpoints beyond the bound (%d beyond its IMU "
          "chain part); %d of %d steps with a reach sphere\n",
          s.imu_samples, xbus ? "Xbus driver from five MTis on ptys" : "Liberty driver from one tracker on a pty",
          s.imu_missed, s.imu_checksum_errors, xbus ? "checksum errors" : "framing errors", s.imu_implausible,
          s.imu_lockstep_timeouts, s.body_error_p50_m, s.body_error_p95_m, s.body_error_max_m, s.body_bound_p50_m,
          s.body_bound_max_m, s.body_bound_exceeded, s.body_chain_bound_exceeded, s.body_steps_conservative,
          s.body_steps);
    } else if (s.imu_samples >= 0) {
      std::printf(
          "  IMU suit          %lld samples through the Tech-IMU driver (%lld polls, %lld without reply, %lld "
          "incomplete, %lld implausible); capsule endpoint error p50 %.3f m, p95 %.3f m, max %.3f m; bound p50 "
          "%.3f m, max %.3f m; %d endpoints beyond the bound (%d beyond its IMU chain part); %d of %d steps "
          "with a reach sphere\n",
          s.imu_samples, s.imu_polls, s.imu_no_reply, s.imu_incomplete, s.imu_implausible, s.body_error_p50_m,
          s.body_error_p95_m, s.body_error_max_m, s.body_bound_p50_m, s.body_bound_max_m, s.body_bound_exceeded,
          s.body_chain_bound_exceeded, s.body_steps_conservative, s.body_steps);
    }
    if (s.robot_link != "direct") {
      std::printf("  robot link        %s: %llu commands, %llu late or missed, max %s %.3f ms, stop: %s\n",
                  s.robot_link.c_str(), static_cast<unsigned long long>(s.link_commands),
                  static_cast<unsigned long long>(s.link_late),
                  s.robot_link == "kst" ? "round trip" : "receive to send", s.link_round_trip_max_ms,
                  s.link_stop_reason.c_str());
    }
    std::printf("  max |qd|/limit    %.3f, max joint accel %.2f rad/s^2, max command step %.4f rad\n",
                s.max_joint_speed_ratio, s.max_joint_accel_rad_s2, s.max_command_step_rad);
    std::printf(
        "  command shaping   %s: accel %.3f, jerk %.3f of the bounds; repulsion %s, up to %d pairs (%ld left out)\n",
        scenario->cell.shape_command ? "on" : "off", s.max_command_accel_ratio, s.max_command_jerk_ratio,
        scenario->params.repulsion == sidestep::RepulsionMode::all_pairs ? "all_pairs" : "closest_pair", s.max_pairs,
        s.pairs_dropped);
    for (const auto& f : s.failed) std::printf("  FAILED: %s\n", f.c_str());
  }
  bool plotted = false, replayed = false;
  if (!no_plots) {
    plotted = run_script(SIDESTEP_SIM_PLOT_SCRIPT, out_dir) == 0;
    if (!plotted) std::printf("  warning: plots not made (plot.py failed: its error is above)\n");
    replayed = run_script(SIDESTEP_SIM_REPLAY_SCRIPT, out_dir) == 0;
    if (!replayed) std::printf("  warning: replay.html not made (replay.py failed: its error is above)\n");
  }
  std::printf("sidestep-sim: %s %s; results in %s (trace.csv, summary.json%s%s)\n", s.scenario.c_str(),
              s.passed ? "PASSED" : "FAILED", out_dir.c_str(),
              plotted ? ", timeseries.png, path3d.png, path_plane.png" : "", replayed ? ", replay.html" : "");
  return cli::code(s.passed ? cli::Exit::ok : cli::Exit::failed);
}
