// sidestep-cell: the program an integrator runs on the industrial PC next
// to the robot (docs/cell.md).
//
//   sidestep-cell --board FILE [--dry-run] [--log DIR] [--duration S] [--at NAME=ADDRESS]...
//                 [--no-stdin] [--operator FIFO]
//
// It reads the board (boards/cells: the same files and loader as
// sidestep-sim), applies the --at overrides, refuses a bad board or
// override with the field's name and exit 1 before any device is opened,
// and runs the cell (cell_runtime.hpp) until SIGINT, SIGTERM or --duration,
// each ending with the stop ramp. `ack` on stdin (or on the --operator
// FIFO, under systemd) restarts after a stop; `calibrate` calibrates a worn
// sensor.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "cell_runtime.hpp"
#include "sidestep/boards/board.hpp"
#include "sidestep/boards/cli.hpp"

using namespace sidestep;

namespace {

std::string default_log_dir() {
  char buf[64];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  (void)localtime_r(&now, &tm);
  (void)std::strftime(buf, sizeof buf, "cell-%Y%m%d-%H%M%S", &tm);
  return buf;
}

/// The resolved configuration, as --dry-run prints it.
nlohmann::json resolved(const boards::Board& b, const std::string& log_dir, double duration_s) {
  nlohmann::json devices = nlohmann::json::object();
  for (const boards::Device& d : b.devices.list) {
    nlohmann::json j = {{"type", to_string(d.type)}};
    switch (boards::reach_of(d.type)) {
      case boards::Reach::network:
        j["address"] = d.address;
        j["port"] = d.port;
        break;
      case boards::Reach::tty:
        j["tty"] = d.address;
        break;
      case boards::Reach::can:
        j["can"] = d.address;
        break;
    }
    if (d.type == boards::DeviceType::fri) j["framing"] = d.crc32 ? "crc32" : "bare";
    if (d.type != boards::DeviceType::fri && d.type != boards::DeviceType::kst) j["stale_after_s"] = d.stale_after_s;
    devices[d.name] = j;
  }
  nlohmann::json safety = nullptr;
  if (b.safety_io) {
    const boards::SafetyIoSetup& x = *b.safety_io;
    const auto bit = [](const boards::SafetyBit& r) {
      return nlohmann::json{{"pdo", r.pdo}, {"byte", r.byte}, {"bit", r.bit}};
    };
    safety = {{"gateway_node", x.gateway_node},
              {"master_node", x.master_node},
              {"sync_ms", x.sync_ms},
              {"heartbeat_ms", x.heartbeat_ms},
              {"gateway_heartbeat_ms", x.gateway_heartbeat_ms},
              {"gateway_consumer_ms", x.gateway_consumer_ms},
              {"consumer_timeout_ms", x.consumer_timeout_ms},
              {"max_age_s", double(b.cell.safety.max_age_ns) * 1e-9},
              {"reduced_speed_ratio", b.cell.safety.reduced_speed_ratio},
              {"bits",
               {{"emergency_stop", bit(x.emergency_stop)},
                {"protective_stop", bit(x.protective_stop)},
                {"acknowledge", bit(x.acknowledge)},
                {"reduced_speed", x.has_reduced_speed ? bit(x.reduced_speed) : nlohmann::json(nullptr)}}}};
  }
  return {{"board", b.board_name},
          {"file", b.board_source},
          {"safety_io", safety},
          {"rate_hz", b.rate_hz},
          {"floor_z_m", b.floor_z_m ? nlohmann::json(*b.floor_z_m) : nlohmann::json(nullptr)},
          {"path_segments", b.path.size()},
          {"devices", devices},
          {"layout",
           {{"rt_cpu", b.devices.layout.rt_cpu},
            {"rt_priority", b.devices.layout.rt_priority},
            {"io_cpu", b.devices.layout.io_cpu}}},
          {"log", log_dir},
          {"duration_s", duration_s > 0 ? nlohmann::json(duration_s) : nlohmann::json("until SIGINT or SIGTERM")},
          {"defaults", b.devices.defaults}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-cell: run a cell: the robot beside people, from a board file"};
  std::string board_name, log_dir, operator_fifo;
  bool dry_run = false, no_stdin = false, repeat = false;
  int trace_every = 1;
  double duration_s = -1;
  std::vector<std::string> at;
  app.add_option("--board", board_name, "a board file, or a shipped board's name (boards/cells)")->required();
  app.add_flag("--dry-run", dry_run, "print the resolved configuration and every default that applied, and exit");
  app.add_option("--log", log_dir, "the log folder (default: cell-YYYYMMDD-HHMMSS)");
  app.add_option("--duration", duration_s, "end after S seconds with the stop ramp (default: at SIGINT or SIGTERM)")
      ->check(CLI::PositiveNumber);
  app.add_option("--at", at, "NAME=ADDRESS: one device's address (HOST[:PORT], a tty path, can:IFACE)");
  app.add_flag("--no-stdin", no_stdin, "do not read the operator's lines (`ack`, `calibrate`) from stdin");
  app.add_option("--operator", operator_fifo,
                 "also read the operator's lines from this named pipe (made if missing, mode 0620): under systemd, "
                 "`echo ack > FIFO`");
  app.add_flag("--repeat", repeat,
               "a cyclic task: the board's path is closed, and the cell starts it again each time the TCP reaches "
               "its end");
  app.add_option("--trace-every", trace_every, "write every Nth cycle to trace.csv (a soak of hours: 100)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;
  std::string error;
  auto board = boards::load_board(board_name, error);
  if (!board) {
    std::fprintf(stderr, "sidestep-cell: %s\n", error.c_str());
    return cli::code(cli::Exit::usage);
  }
  for (const std::string& a : at) {
    if (!boards::override_address(board->devices, a, error)) {
      std::fprintf(stderr, "sidestep-cell: %s\n", error.c_str());
      return cli::code(cli::Exit::usage);
    }
  }
  if (log_dir.empty()) log_dir = default_log_dir();
  std::string refused = cell::check_board(*board);
  if (refused.empty() && repeat && !board->path.empty() &&
      (board->path.back().end_m - board->path.front().start_m).norm() > 1e-9) {
    refused = "--repeat: the path is not closed (its end is not its start)";
  }
  // --dry-run prints what it resolved, also for a board the cell refuses
  // (then with the reason, and exit 1): commissioning sees both.
  if (dry_run) std::printf("%s\n", resolved(*board, log_dir, duration_s).dump(2).c_str());
  if (!refused.empty()) {
    std::fprintf(stderr, "sidestep-cell: %s: %s\n", board->board_source.c_str(), refused.c_str());
    return cli::code(cli::Exit::usage);
  }
  if (dry_run) return cli::code(cli::Exit::ok);
  cli::install_stop_signals();
  cell::RunOptions o;
  o.board = *board;
  o.log_dir = log_dir;
  o.duration_s = duration_s;
  o.read_stdin = !no_stdin;
  o.operator_fifo = operator_fifo;
  o.repeat = repeat;
  o.trace_every = trace_every;
  return cell::run(o);
}
