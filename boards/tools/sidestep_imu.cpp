// sidestep-imu: the commissioning check of an IMU (or IMU hub) link.
//
//   sidestep-imu PORT --device xbus [--count N] [--json] [--baud B] [--rate HZ] [--timeout S]
//
// PORT is a serial device: /dev/ttyUSBn, /dev/ttyACMn, a Bluetooth
// /dev/rfcommN (bound with `rfcomm bind`), or a pty. The tool configures
// the device (Xbus: GoToConfig, ReqDID, SetOutputConfiguration with packet
// counter, SampleTimeFine, quaternion, acceleration, rate of turn and
// status, GoToMeasurement) and prints one line per sample: a summary, or
// with --json an object with sensor (the device id, hex), packet_counter
// (or null), sample_time_fine (or null), t_s (host receive time, seconds
// on the monotonic clock), quaternion ([w, x, y, z]) and status (the status
// word, or null). Frames with a bad checksum are never printed: they are
// counted and reported on stderr at the end, with the other counters.
// Exit status: 0 after N samples (or on Ctrl-C), 2 cannot open the port,
// 3 the device rejected a request, 4 no sample arrived in time, 1 usage.
//
// The other devices of the IMU issue (technaid and mti-can over
// can:IFACE, liberty over serial) are not implemented yet: the tool says
// so and exits 1.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "sidestep/drivers/xsens_xbus/session.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_xbus;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr std::int64_t kSecond = 1'000'000'000;

nlohmann::json sample_json(std::uint32_t device_id, const Sample& s) {
  nlohmann::json j;
  char id[16];
  std::snprintf(id, sizeof id, "%08X", device_id);
  j["sensor"] = id;
  const MtData2& d = s.data;
  j["packet_counter"] = d.has_packet_counter ? nlohmann::json(d.packet_counter) : nlohmann::json(nullptr);
  j["sample_time_fine"] = d.has_sample_time_fine ? nlohmann::json(d.sample_time_fine) : nlohmann::json(nullptr);
  j["t_s"] = static_cast<double>(s.t_ns) / 1e9;
  j["quaternion"] = d.quaternion.present ? nlohmann::json(d.quaternion.value) : nlohmann::json(nullptr);
  j["status"] = d.has_status_word ? nlohmann::json(d.status_word) : nlohmann::json(nullptr);
  return j;
}

void print_text(std::uint32_t device_id, const Sample& s) {
  const MtData2& d = s.data;
  std::printf("%08X  counter %5u  t %.6f s  q (%+.6f %+.6f %+.6f %+.6f)  status %08X\n", device_id, d.packet_counter,
              static_cast<double>(s.t_ns) / 1e9, d.quaternion.value[0], d.quaternion.value[1], d.quaternion.value[2],
              d.quaternion.value[3], d.status_word);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-imu: check an IMU link (Xsens Xbus over serial, USB or Bluetooth) before wiring a cell"};
  std::string port;
  std::string device = "xbus";
  int count = 10;
  bool json = false;
  int baud = 115200;
  int rate = 100;
  double timeout_s = 2.0;
  app.add_option("port", port, "serial device (/dev/ttyUSB0, /dev/rfcomm0, a pty) or can:IFACE")->required();
  app.add_option("--device", device, "the protocol: xbus (technaid, mti-can, liberty: not implemented yet)")
      ->check(CLI::IsMember({"xbus", "technaid", "mti-can", "liberty"}));
  app.add_option("--count", count, "samples to print, 0 for until Ctrl-C")->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "one JSON object per sample");
  app.add_option("--baud", baud, "serial baud rate (the MTi's default is 115200)")->check(CLI::PositiveNumber);
  app.add_option("--rate", rate, "output rate to configure, Hz")->check(CLI::Range(1, 2000));
  app.add_option("--timeout", timeout_s, "seconds to wait for the configuration and for samples")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  if (device != "xbus") {
    std::fprintf(stderr, "sidestep-imu: --device %s is not implemented yet (only xbus is)\n", device.c_str());
    return 1;
  }
  if (port.rfind("can:", 0) == 0) {
    std::fprintf(stderr, "sidestep-imu: xbus runs over a serial port, not %s\n", port.c_str());
    return 1;
  }

  SessionConfig cfg;
  cfg.rate_hz = static_cast<std::uint16_t>(rate);
  cfg.reply_timeout_ns = static_cast<std::int64_t>(timeout_s * kSecond / 5);
  cfg.reconnect_after_ns = static_cast<std::int64_t>(timeout_s * kSecond);
  cfg.stale_after_ns = std::max<std::int64_t>(5 * kSecond / rate, 20'000'000);

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  hal::MonotonicClock clock;
  hal::SerialStream link(clock);
  if (const hal::IoResult r = link.open(port.c_str(), baud); !r.ok()) {
    std::fprintf(stderr, "sidestep-imu: cannot open %s: %s (errno %d)\n", port.c_str(), hal::to_string(r.status),
                 r.sys_errno);
    return 2;
  }
  auto session = std::make_unique<Session>(cfg, link, clock);

  int printed = 0;
  const std::int64_t start = clock.now_ns();
  std::int64_t configured_at = -1;
  int code = 0;
  while (!g_stop && (count == 0 || printed < count)) {
    const Event e = session->poll(50'000'000);
    if (e == Event::rejected) {
      std::fprintf(stderr, "sidestep-imu: the device answered with error 0x%02X\n", session->last_device_error());
      code = 3;
      break;
    }
    if (e == Event::connect_failed) {
      std::fprintf(stderr, "sidestep-imu: cannot reopen %s: %s\n", port.c_str(),
                   hal::to_string(session->last_io().status));
      code = 2;
      break;
    }
    if (e == Event::configured) configured_at = clock.now_ns();
    if (e == Event::disconnected) std::fprintf(stderr, "sidestep-imu: warning: the link dropped; reconnecting\n");
    if (e == Event::reply_timeout) std::fprintf(stderr, "sidestep-imu: warning: a request went unanswered\n");
    if (e == Event::stale) std::fprintf(stderr, "sidestep-imu: warning: samples stopped\n");
    if (e == Event::sample) {
      if (json) {
        std::printf("%s\n", sample_json(session->device_id(), session->sample()).dump().c_str());
      } else {
        print_text(session->device_id(), session->sample());
      }
      std::fflush(stdout);
      ++printed;
    }
    const std::int64_t since = configured_at >= 0 ? configured_at : start;
    if (printed == 0 && clock.now_ns() - since > static_cast<std::int64_t>(timeout_s * kSecond)) {
      const DeframerStats& f = session->framing();
      std::fprintf(stderr,
                   "sidestep-imu: no sample from %s within %.1f s (state %s; %llu frames, %llu garbage bytes%s)\n",
                   port.c_str(), static_cast<double>(clock.now_ns() - start) / 1e9, to_string(session->state()),
                   static_cast<unsigned long long>(f.frames), static_cast<unsigned long long>(f.garbage_bytes),
                   f.frames == 0 && f.garbage_bytes > 0 ? "; is the baud rate right, is this an Xsens MTi?" : "");
      code = 4;
      break;
    }
  }
  const SessionStats& st = session->stats();
  const DeframerStats& f = session->framing();
  std::fprintf(stderr,
               "sidestep-imu: %d samples; %llu checksum errors, %llu garbage bytes, %llu missed, %llu parse errors, "
               "%llu resends, %llu reconnects\n",
               printed, static_cast<unsigned long long>(f.checksum_errors),
               static_cast<unsigned long long>(f.garbage_bytes), static_cast<unsigned long long>(st.missed),
               static_cast<unsigned long long>(st.parse_errors), static_cast<unsigned long long>(st.resends),
               static_cast<unsigned long long>(st.connects > 0 ? st.connects - 1 : 0));
  return code;
}
