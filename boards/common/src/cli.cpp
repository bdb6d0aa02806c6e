#include "sidestep/boards/cli.hpp"

#include <CLI/CLI.hpp>

#include <atomic>
#include <charconv>

namespace sidestep::cli {

namespace {
volatile std::sig_atomic_t g_signal = 0;
std::atomic<bool> g_installed{false};
void on_signal(int s) { g_signal = s; }
}  // namespace

const char* exit_codes_help() noexcept {
  return "Exit status: 0 done; 1 usage (a bad option, value, board or scenario; nothing opened); 2 cannot "
         "connect (nobody at the address, a device that does not open); 3 refused (the device or robot refused a "
         "request or the start-up); 4 lost (the link or the data stopped while running); 5 failed (the run ended "
         "and missed its criteria).";
}

std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  if (app.get_footer().find("Exit status:") == std::string::npos) {
    app.footer(app.get_footer().empty() ? exit_codes_help() : app.get_footer() + "\n" + exit_codes_help());
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return code(Exit::ok);
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help("", CLI::AppFormatMode::All).c_str(), stdout);
    return code(Exit::ok);
  } catch (const CLI::CallForVersion&) {
    std::fputs(app.version().c_str(), stdout);
    return code(Exit::ok);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\nRun with --help for more information.\n", app.get_name().c_str(), e.what());
    return code(Exit::usage);
  }
  return std::nullopt;
}

std::optional<HostPort> parse_host_port(std::string_view text, std::uint16_t default_port, std::string& error) {
  HostPort hp;
  const auto colon = text.find(':');
  hp.host = std::string(text.substr(0, colon));
  if (hp.host.empty()) {
    error = "no host in \"" + std::string(text) + "\" (HOST[:PORT])";
    return std::nullopt;
  }
  if (colon == std::string_view::npos) {
    hp.port = default_port;
    return hp;
  }
  const std::string_view p = text.substr(colon + 1);
  unsigned value = 0;
  const auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), value);
  const bool digits = !p.empty() && p.find_first_not_of("0123456789") == std::string_view::npos;
  if (!digits || ec != std::errc{} || end != p.data() + p.size() || value < 1 || value > 65535) {
    error = "bad port \"" + std::string(p) + "\" in \"" + std::string(text) + "\" (1 to 65535)";
    return std::nullopt;
  }
  hp.port = static_cast<std::uint16_t>(value);
  return hp;
}

void install_stop_signals() noexcept {
  if (g_installed.exchange(true)) return;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

bool stop_requested() noexcept { return g_signal != 0; }
int stop_signal() noexcept { return g_signal; }

void write_json_line(std::FILE* out, const nlohmann::json& j) {
  const std::string s = j.dump();
  std::fwrite(s.data(), 1, s.size(), out);
  std::fputc('\n', out);
  std::fflush(out);
}

}  // namespace sidestep::cli
