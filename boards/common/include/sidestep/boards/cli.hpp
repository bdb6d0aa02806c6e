// boards/common: the command-line kit every sidestep program shares (the
// commissioning tools, the simulation, the timing tool): one set of exit
// codes documented once, CLI11's parse errors mapped onto it, strict
// HOST:PORT parsing, the stop signals installed once, and one JSON-lines
// writer. Not for the real-time paths: it allocates and writes to streams.
#pragma once

#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

namespace CLI {
class App;
}

namespace sidestep::cli {

/// The exit codes of every sidestep program.
enum class Exit : int {
  ok = 0,              ///< done: the run ended as asked (after N records, on SIGINT / SIGTERM, a scenario that passed)
  usage = 1,           ///< a bad option, value, board or scenario: nothing was opened
  cannot_connect = 2,  ///< nobody at the address, a device or file that does not open
  refused = 3,         ///< the device or robot refused a request or its start-up
  lost = 4,            ///< the link or the data stopped while running
  failed = 5,          ///< the run completed and did not meet its criteria
};

[[nodiscard]] constexpr int code(Exit e) noexcept { return static_cast<int>(e); }

/// The exit codes, for every program's --help (its footer).
[[nodiscard]] const char* exit_codes_help() noexcept;

/// Parses the command line. nullopt: go on; otherwise the exit code to
/// return now (0 after --help, Exit::usage after a parse error, which is
/// printed to stderr with the program's name). CLI11's own codes (105-109)
/// never reach the shell. Adds exit_codes_help() to the help's footer.
[[nodiscard]] std::optional<int> parse(CLI::App& app, int argc, char** argv);

struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};

/// HOST or HOST:PORT, strictly: a port is 1..65535 in decimal digits only
/// ("30200x", "0", "-1", "" and "65536" are refused), HOST is non-empty
/// and has no ':' of its own. Without a port, `default_port`. nullopt and
/// `error` (naming what is wrong) on a bad address.
[[nodiscard]] std::optional<HostPort> parse_host_port(std::string_view text, std::uint16_t default_port,
                                                      std::string& error);

/// Installs the SIGINT and SIGTERM handlers once (later calls do nothing);
/// stop_requested() turns true after either, and stop_signal() names it.
void install_stop_signals() noexcept;
[[nodiscard]] bool stop_requested() noexcept;
[[nodiscard]] int stop_signal() noexcept;

/// One JSON object per line, flushed (a reader on a pipe sees it at once).
void write_json_line(std::FILE* out, const nlohmann::json& j);

}  // namespace sidestep::cli
