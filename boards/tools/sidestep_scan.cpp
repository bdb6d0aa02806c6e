// sidestep-scan: the commissioning check of a SICK TiM/LMS scanner.
//
//   sidestep-scan HOST[:PORT] [--cola a|b] [--count N] [--json]
//
// Connects (port 2112 by default), runs the start-up sequence (login,
// encoding, start measurement, run, start streaming), and prints one line
// per scan: a summary, or with --json an object with telegram_counter,
// scan_counter, scan_frequency_hz, start_angle_deg, step_deg (the wire
// angles), ranges_m (null = no echo), rssi (or null) and people (x, y, vx,
// vy in the scanner frame). Warnings go to stderr. Exit status: 0 after N
// scans (or on Ctrl-C), 2 cannot connect, 3 the scanner rejected a
// request, 4 no scan arrived in time, 1 usage.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sidestep/boards/cli.hpp"
#include "sidestep/core/legs.hpp"
#include "sidestep/drivers/hex.hpp"
#include "sidestep/drivers/sick_tim/session.hpp"
#include "sidestep/drivers/stream_session.hpp"

using namespace sidestep;
using namespace sidestep::drivers::sick_tim;

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

nlohmann::json scan_json(const Scan& s, const LegData<double>& seen) {
  nlohmann::json j;
  j["telegram_counter"] = s.telegram_counter;
  j["scan_counter"] = s.scan_counter;
  j["scan_frequency_hz"] = s.scan_frequency_centihz / 100.0;
  const Channel* d = s.distance();
  j["start_angle_deg"] = d ? d->start_angle_1e4deg / 1e4 : 0.0;
  j["step_deg"] = d ? d->step_1e4deg / 1e4 : 0.0;
  nlohmann::json ranges = nlohmann::json::array();
  if (d) {
    for (int i = 0; i < d->count; ++i) {
      const double r = range_m(*d, i);
      if (std::isnan(r))
        ranges.push_back(nullptr);
      else
        ranges.push_back(r);
    }
  }
  j["ranges_m"] = std::move(ranges);
  if (const Channel* q = s.rssi()) {
    nlohmann::json rssi = nlohmann::json::array();
    for (int i = 0; i < q->count; ++i) rssi.push_back(q->values[i]);
    j["rssi"] = std::move(rssi);
  } else {
    j["rssi"] = nullptr;
  }
  nlohmann::json people = nlohmann::json::array();
  for (const auto& t : seen.tracker.tracks) {
    if (t.state != TrackState::confirmed && t.state != TrackState::stale) continue;
    people.push_back({{"id", t.id},
                      {"x", t.p.x()},
                      {"y", t.p.y()},
                      {"vx", t.v.x()},
                      {"vy", t.v.y()},
                      {"confidence", t.confidence},
                      {"stale", t.state == TrackState::stale}});
  }
  j["people"] = std::move(people);
  return j;
}

void print_text(const Scan& s, const LegData<double>& seen) {
  const Channel* d = s.distance();
  int no_echo = 0;
  if (d) {
    for (int i = 0; i < d->count; ++i) no_echo += d->values[i] == 0;
  }
  std::printf("scan %u telegram %u  %.2f Hz  %d points %.4f..%.4f deg  %d no echo  RSSI %s  people", s.scan_counter,
              s.telegram_counter, s.scan_frequency_centihz / 100.0, d ? d->count : 0, d ? angle_deg(*d, 0) : 0.0,
              d ? angle_deg(*d, d->count - 1) : 0.0, no_echo,
              s.rssi() ? (s.rssi()->bits == 8 ? "8-bit" : "16-bit") : "none");
  int n = 0;
  for (const auto& t : seen.tracker.tracks) {
    if (t.state != TrackState::confirmed && t.state != TrackState::stale) continue;
    std::printf(" (%.2f, %.2f m)", t.p.x(), t.p.y());
    ++n;
  }
  if (n == 0) std::printf(" none");
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-scan: check a SICK TiM/LMS scanner over SOPAS (TCP) before wiring a cell"};
  std::string target;
  std::string cola = "b";
  int count = 10;
  bool json = false;
  double timeout_s = 3.0;
  std::string password = "F4724744";
  app.add_option("target", target, "HOST[:PORT] of the scanner (port 2112 if omitted)")->required();
  app.add_option("--cola", cola, "encoding: a (ASCII) or b (binary)")->check(CLI::IsMember({"a", "b"}));
  app.add_option("--count", count, "scans to print, 0 for until Ctrl-C")->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "one JSON object per scan");
  app.add_option("--timeout", timeout_s, "seconds to wait for each reply and for scans")->check(CLI::PositiveNumber);
  app.add_option("--password", password, "SetAccessMode level-3 password hash (hex)");
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;

  std::string bad;
  const auto hp = cli::parse_host_port(target, 2112, bad);
  if (!hp) {
    std::fprintf(stderr, "sidestep-scan: %s\n", bad.c_str());
    return cli::code(cli::Exit::usage);
  }
  const std::string& host = hp->host;
  const std::uint16_t port = hp->port;
  SessionConfig cfg;
  cfg.cola = cola == "a" ? Cola::a : Cola::b;
  {
    // Up to 8 hex digits, nothing else (std::stoul would throw, or accept
    // "12xyz" and a leading minus).
    std::uint32_t pw = 0;
    if (!sidestep::drivers::parse_hex(password, pw)) {
      std::fprintf(stderr, "sidestep-scan: --password '%s': expected 1 to 8 hex digits\n", password.c_str());
      return cli::code(cli::Exit::usage);
    }
    cfg.password = pw;
  }
  cfg.connect_timeout_ns = static_cast<std::int64_t>(timeout_s * kSecond);
  cfg.reply_timeout_ns = static_cast<std::int64_t>(timeout_s * kSecond);
  cfg.reconnect_after_ns = static_cast<std::int64_t>(2 * timeout_s * kSecond);

  cli::install_stop_signals();
  hal::MonotonicClock clock;
  hal::TcpClient link(clock);
  link.set_target(host.c_str(), port);
  auto session = std::make_unique<Session>(cfg, link, clock);
  // People in the scanner frame: the identity mount.
  const LegModel<double> perception{};  // people in the scanner frame: the identity mount
  auto people = std::make_unique<LegData<double>>();
  std::vector<double> ranges(kMaxPoints);

  drivers::PumpLimits lim;
  lim.count = count;
  lim.poll_timeout_ns = 100'000'000;
  // Configured (or still configuring) and nothing came: give up clearly.
  lim.no_sample_configured_ns = cfg.reply_timeout_ns;
  lim.no_sample_configuring_ns = 6 * cfg.reply_timeout_ns;
  const std::int64_t start = clock.now_ns();
  auto on_scan = [&] {
    const Scan& s = session->scan();
    if (const Channel* d = s.distance()) {
      const std::size_t n = ranges_m(*d, std::span<double>(ranges));
      perceive(perception, *people, std::span<const double>(ranges.data(), n), d->start_angle_1e4deg / 1e4,
               d->step_1e4deg / 1e4, session->last_scan_ns());
    }
    if (json)
      cli::write_json_line(stdout, scan_json(s, *people));
    else
      print_text(s, *people);
    std::fflush(stdout);
  };
  auto on_warning = [&](Event e) {
    if (e == Event::reply_timeout) {
      std::fprintf(stderr, "sidestep-scan: warning: %s within %.1f s; continuing\n", session->last_error(), timeout_s);
    } else if (e == Event::disconnected) {
      std::fprintf(stderr, "sidestep-scan: warning: %s; reconnecting\n", session->last_error());
    } else if (e == Event::stale) {
      std::fprintf(stderr, "sidestep-scan: warning: no scan for %.2f s\n", cfg.stale_after_ns / 1e9);
    }
  };
  const drivers::PumpResult r = drivers::pump_stream(*session, clock, lim, on_scan, on_warning, cli::stop_requested);
  const int printed = r.samples;
  switch (r.end) {
    case drivers::PumpEnd::cannot_connect:
      std::fprintf(stderr, "sidestep-scan: cannot connect to %s:%u: %s\n", host.c_str(), port,
                   hal::to_string(session->last_io().status));
      return cli::code(cli::Exit::cannot_connect);
    case drivers::PumpEnd::refused:
      std::fprintf(stderr, "sidestep-scan: the scanner rejected a request: %s\n", session->last_error());
      return cli::code(cli::Exit::refused);
    case drivers::PumpEnd::no_sample: {
      const auto& f = session->framing();
      std::fprintf(stderr,
                   "sidestep-scan: no scan from %s:%u within %.1f s (state %s; %llu frames, %llu garbage bytes, "
                   "%llu parse errors%s)\n",
                   host.c_str(), port, double(clock.now_ns() - start) / 1e9, to_string(session->state()),
                   static_cast<unsigned long long>(f.frames), static_cast<unsigned long long>(f.garbage_bytes),
                   static_cast<unsigned long long>(session->stats().parse_errors),
                   f.garbage_bytes > 0 && f.frames == 0 ? "; is this a SICK scanner speaking this CoLa?" : "");
      return cli::code(cli::Exit::lost);
    }
    case drivers::PumpEnd::stopped:
    case drivers::PumpEnd::count_reached:
      break;
  }
  session->stop();
  const auto& st = session->stats();
  std::fprintf(
      stderr, "sidestep-scan: %d scans; %llu missed, %llu parse errors, %llu checksum errors, %llu reconnects\n",
      printed, static_cast<unsigned long long>(st.scans_missed), static_cast<unsigned long long>(st.parse_errors),
      static_cast<unsigned long long>(session->framing().checksum_errors),
      static_cast<unsigned long long>(st.connects > 0 ? st.connects - 1 : 0));
  return 0;
}
