// sidestep-imu: the commissioning check of an IMU (or IMU hub) link.
//
//   sidestep-imu PORT --device xbus [--count N] [--json] [--baud B] [--rate HZ] [--timeout S]
//   sidestep-imu can:IFACE --device technaid [--nid 1,2,...] [--mode A] [--calibration S]
//                [--count N] [--json] [--timeout S]
//   sidestep-imu can:IFACE --device mti-can [--rate HZ] [--count N] [--json] [--timeout S]
//   sidestep-imu PORT --device liberty [--station 1,2,...] [--polled] [--rate 120|240] [--count N]
//                [--json] [--baud B] [--timeout S]
//
// xbus: PORT is a serial device: /dev/ttyUSBn, /dev/ttyACMn, a Bluetooth
// /dev/rfcommN (bound with `rfcomm bind`), or a pty. The tool configures
// the device (GoToConfig, ReqDID, SetOutputConfiguration with packet
// counter, SampleTimeFine, quaternion, acceleration, rate of turn and
// status, GoToMeasurement) and prints one line per sample: a summary, or
// with --json an object with sensor (the device id, hex), packet_counter
// (or null), sample_time_fine (or null), t_s (host receive time, seconds
// on the monotonic clock), quaternion ([w, x, y, z]) and status (the status
// word, or null). Frames with a bad checksum are never printed: they are
// counted and reported on stderr at the end, with the other counters.
//
// technaid: Tech-IMUs on the SocketCAN interface IFACE (can0, vcan0, an
// slcan or gs_usb adapter). The tool checks which of the network ids
// answer, starts each in the mode (A quaternion by default; K, L, E, G, H,
// O), waits out the calibration (the IMUs must not move; 6.5 s by
// default) and polls at 100 Hz. One line per sample; with --json an object
// with sensor (the network id), t_s, quaternion ([w, x, y, z], or null)
// and, where the mode has them, acceleration, rate_of_turn,
// magnetic_field and dcm. An id that does not answer the check is a
// warning; dropped, incomplete and implausible samples are counted on
// stderr at the end.
//
// mti-can: an MTi-600 sending its CAN output on IFACE (configured with
// Xsens' tools; on CAN it only sends). The tool listens and prints one line
// per sample; --rate is the configured rate (for counting gaps). JSON as
// for xbus, with packet_counter the GroupCounter and sample_time_us.
//
// liberty: a Polhemus Liberty on the serial port PORT (its RS-232 port or
// USB tty; 115200 baud by default). The tool configures binary output in
// inches with position, quaternion, timestamp and frame count for every
// station, then streams (C) or, with --polled, polls (P) at 100 Hz. One
// line per record; with --json: sensor (the station, 1-based),
// packet_counter (the frame count), sample_time_fine (null), t_s,
// quaternion ([w, x, y, z]), status (the record's error byte), position_m
// ([x, y, z] in metres, from the wire's inches) and timestamp_ms. The
// records carry no checksum: records of the wrong size, of stations not
// asked for, or implausible (not a unit quaternion, a position out of
// range) are never printed; they are counted on stderr at the end.
//
// Exit status: 0 after N samples (or on Ctrl-C), 2 cannot open the port,
// 3 the device rejected a request, 4 no sample arrived in time, 1 usage.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sidestep/boards/cli.hpp"
#include "sidestep/drivers/stream_session.hpp"
#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/drivers/technaid_can/session.hpp"
#include "sidestep/drivers/xsens_mti_can/mti_can.hpp"
#include "sidestep/drivers/xsens_xbus/session.hpp"
#include "sidestep/hal/can_bus.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_xbus;
namespace technaid = sidestep::drivers::technaid_can;
namespace mtican = sidestep::drivers::xsens_mti_can;
namespace liberty = sidestep::drivers::polhemus_liberty;

namespace {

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

struct TechnaidOptions {
  std::string iface;
  std::vector<int> nids;
  char mode = 'A';
  double calibration_s = 6.5;
  int count = 10;
  bool json = false;
  double timeout_s = 2.0;
};

nlohmann::json technaid_json(const technaid::Sample& s) {
  nlohmann::json j;
  j["sensor"] = s.nid;
  j["packet_counter"] = nullptr;  // the Tech-IMU sends neither a counter nor a sample time
  j["sample_time_fine"] = nullptr;
  j["t_s"] = static_cast<double>(s.t_ns) / 1e9;
  j["status"] = nullptr;
  const technaid::Measurement& m = s.m;
  const auto& q = m.quaternion_xyzw;
  j["quaternion"] = m.has_quaternion ? nlohmann::json({q[3], q[0], q[1], q[2]}) : nlohmann::json(nullptr);
  if (m.has_acceleration) j["acceleration"] = m.acceleration;
  if (m.has_gyro) j["rate_of_turn"] = m.rate_of_turn;
  if (m.has_magnetic_field) j["magnetic_field"] = m.magnetic_field;
  if (m.has_dcm) j["dcm"] = m.dcm;
  return j;
}

int run_technaid(const TechnaidOptions& o) {
  technaid::SessionConfig cfg;
  if (o.nids.size() > technaid::kMaxImus) {
    std::fprintf(stderr, "sidestep-imu: at most %zu network ids\n", technaid::kMaxImus);
    return cli::code(cli::Exit::usage);
  }
  for (const int nid : o.nids) {
    if (nid < 0 || nid > technaid::kMaxNid) {
      std::fprintf(stderr, "sidestep-imu: network id %d is out of range (0..%d)\n", nid, technaid::kMaxNid);
      return cli::code(cli::Exit::usage);
    }
    cfg.imus[cfg.imu_count++] = technaid::ImuConfig{static_cast<std::uint8_t>(nid), technaid::Code(o.mode)};
  }
  cfg.calibration_ns = static_cast<std::int64_t>(o.calibration_s * kSecond);
  if (const technaid::ConfigError e = technaid::validate(cfg); e != technaid::ConfigError::none) {
    std::fprintf(stderr, "sidestep-imu: invalid IMU set: %s\n", technaid::to_string(e));
    return cli::code(cli::Exit::usage);
  }
  hal::MonotonicClock clock;
  hal::SocketCanBus bus(clock);
  if (const hal::IoResult r = bus.open(o.iface.c_str()); !r.ok()) {
    std::fprintf(stderr, "sidestep-imu: cannot open can:%s: %s (errno %d%s)\n", o.iface.c_str(),
                 hal::to_string(r.status), r.sys_errno,
                 r.sys_errno == EAFNOSUPPORT ? ": this kernel has no SocketCAN" : "");
    return cli::code(cli::Exit::cannot_connect);
  }
  auto session = std::make_unique<technaid::Session>(cfg, bus, clock);
  int printed = 0;
  std::int64_t streaming_at = -1;
  int code = 0;
  while (!cli::stop_requested() && (o.count == 0 || printed < o.count)) {
    const technaid::Event e = session->poll(50'000'000);
    if (e == technaid::Event::missing) {
      for (std::size_t i = 0; i < session->imu_count(); ++i) {
        if (!session->imu(i).present) {
          std::fprintf(stderr, "sidestep-imu: warning: network id %d did not answer the check\n", o.nids[i]);
        }
      }
    }
    if (e == technaid::Event::started && technaid::calibrates(technaid::Code(o.mode))) {
      std::fprintf(stderr, "sidestep-imu: calibrating for %.1f s: keep the IMUs still\n", o.calibration_s);
    }
    if (e == technaid::Event::streaming) streaming_at = clock.now_ns();
    if (e == technaid::Event::bus_off) std::fprintf(stderr, "sidestep-imu: warning: the bus went off\n");
    if (e == technaid::Event::stale) {
      std::fprintf(stderr, "sidestep-imu: warning: network id %d stopped answering\n", o.nids[session->event_index()]);
    }
    if (e == technaid::Event::sample) {
      const technaid::Sample& s = session->sample();
      if (o.json) {
        cli::write_json_line(stdout, technaid_json(s));
      } else {
        const auto& q = s.m.quaternion_xyzw;
        std::printf("nid %2u  t %.6f s  q (%+.6f %+.6f %+.6f %+.6f)\n", s.nid, static_cast<double>(s.t_ns) / 1e9,
                    double(q[3]), double(q[0]), double(q[1]), double(q[2]));
      }
      std::fflush(stdout);
      ++printed;
    }
    if (printed == 0 && streaming_at >= 0 &&
        clock.now_ns() - streaming_at > static_cast<std::int64_t>(o.timeout_s * kSecond)) {
      std::fprintf(stderr, "sidestep-imu: no sample on can:%s within %.1f s of polling (state %s)\n", o.iface.c_str(),
                   o.timeout_s, technaid::to_string(session->state()));
      code = cli::code(cli::Exit::lost);
      break;
    }
  }
  const technaid::SessionStats& st = session->stats();
  std::fprintf(
      stderr,
      "sidestep-imu: %d samples; %llu polls, %llu no reply, %llu incomplete, %llu misaligned, %llu implausible, "
      "%llu late frames, %llu restarts, %llu bus-off\n",
      printed, static_cast<unsigned long long>(st.polls_sent), static_cast<unsigned long long>(st.no_reply),
      static_cast<unsigned long long>(st.incomplete), static_cast<unsigned long long>(st.misaligned),
      static_cast<unsigned long long>(st.bad_values), static_cast<unsigned long long>(st.late_frames),
      static_cast<unsigned long long>(st.restarts), static_cast<unsigned long long>(st.bus_off));
  return code;
}

nlohmann::json mti_can_json(const std::string& iface, const mtican::Sample& s, std::int64_t t_ns) {
  nlohmann::json j;
  j["sensor"] = "can:" + iface;
  j["packet_counter"] = s.has_group_counter ? nlohmann::json(s.group_counter) : nlohmann::json(nullptr);
  j["sample_time_fine"] = nullptr;  // the CAN output carries SampleTime in microseconds instead
  j["sample_time_us"] = s.sample_time_us;
  j["t_s"] = static_cast<double>(t_ns) / 1e9;
  j["quaternion"] = s.has_quaternion ? nlohmann::json(s.quaternion_wxyz) : nlohmann::json(nullptr);
  j["status"] = s.has_status ? nlohmann::json(s.status_word) : nlohmann::json(nullptr);
  if (s.has_acceleration) j["acceleration"] = s.acceleration_mps2;
  if (s.has_rate_of_turn) j["rate_of_turn"] = s.rate_of_turn_radps;
  return j;
}

/// The MTi-600's CAN output: listen, print, count.
int run_mti_can(const std::string& iface, int rate_hz, int count, bool json, double timeout_s) {
  hal::MonotonicClock clock;
  hal::SocketCanBus bus(clock);
  if (const hal::IoResult r = bus.open(iface.c_str()); !r.ok()) {
    std::fprintf(stderr, "sidestep-imu: cannot open can:%s: %s (errno %d%s)\n", iface.c_str(), hal::to_string(r.status),
                 r.sys_errno, r.sys_errno == EAFNOSUPPORT ? ": this kernel has no SocketCAN" : "");
    return cli::code(cli::Exit::cannot_connect);
  }
  mtican::SessionConfig cfg;
  cfg.period_us = static_cast<std::uint32_t>(1'000'000 / rate_hz);
  cfg.stale_after_ns = std::max<std::int64_t>(5 * kSecond / rate_hz, 20'000'000);
  mtican::Session session(cfg, bus, clock);
  const std::int64_t start = clock.now_ns();
  int printed = 0, code = 0;
  while (!cli::stop_requested() && (count == 0 || printed < count)) {
    const mtican::Event e = session.poll(50'000'000);
    if (e == mtican::Event::stale) std::fprintf(stderr, "sidestep-imu: warning: samples stopped\n");
    if (e == mtican::Event::sample) {
      const mtican::Sample& s = session.sample();
      if (json) {
        cli::write_json_line(stdout, mti_can_json(iface, s, clock.now_ns()));
      } else {
        const auto& q = s.quaternion_wxyz;
        std::printf("can:%s  time %10u us  q (%+.6f %+.6f %+.6f %+.6f)  status %08X\n", iface.c_str(), s.sample_time_us,
                    q[0], q[1], q[2], q[3], s.status_word);
      }
      std::fflush(stdout);
      ++printed;
    }
    if (printed == 0 && clock.now_ns() - start > static_cast<std::int64_t>(timeout_s * kSecond)) {
      std::fprintf(stderr, "sidestep-imu: no sample on can:%s within %.1f s (%llu frames)\n", iface.c_str(), timeout_s,
                   static_cast<unsigned long long>(session.stats().frames));
      code = cli::code(cli::Exit::lost);
      break;
    }
  }
  const mtican::SessionStats& st = session.stats();
  std::fprintf(stderr,
               "sidestep-imu: %d samples; %llu frames, %llu bad frames, %llu other ids, %llu missed, %llu "
               "implausible\n",
               printed, static_cast<unsigned long long>(st.frames), static_cast<unsigned long long>(st.decode_errors),
               static_cast<unsigned long long>(st.other_ids), static_cast<unsigned long long>(st.missed),
               static_cast<unsigned long long>(st.implausible));
  return code;
}

struct LibertyOptions {
  std::string port;
  std::vector<int> stations;
  bool polled = false;
  int rate_hz = 0;  // 0: the tracker's own
  int count = 10;
  bool json = false;
  int baud = 115200;
  double timeout_s = 2.0;
};

nlohmann::json liberty_json(const liberty::Sample& s) {
  const liberty::Record& r = s.record;
  nlohmann::json j;
  j["sensor"] = r.station;
  j["packet_counter"] = r.has_frame_count ? nlohmann::json(r.frame_count) : nlohmann::json(nullptr);
  j["sample_time_fine"] = nullptr;  // the Liberty has a millisecond timestamp instead
  j["timestamp_ms"] = r.has_timestamp ? nlohmann::json(r.timestamp_ms) : nlohmann::json(nullptr);
  j["t_s"] = static_cast<double>(s.t_ns) / 1e9;
  j["quaternion"] = r.quaternion_wxyz;
  j["status"] = r.error;
  j["position_m"] = r.position_m;
  return j;
}

/// The Polhemus Liberty: configure, stream or poll, print, count.
int run_liberty(const LibertyOptions& o) {
  liberty::SessionConfig cfg;
  cfg.stations = 0;
  for (const int s : o.stations) {
    if (s < 1 || s > liberty::kMaxStations) {
      std::fprintf(stderr, "sidestep-imu: station %d is out of range (1..%d)\n", s, liberty::kMaxStations);
      return cli::code(cli::Exit::usage);
    }
    cfg.stations = static_cast<std::uint16_t>(cfg.stations | (1U << (s - 1)));
  }
  if (o.rate_hz != 0 && o.rate_hz != 120 && o.rate_hz != 240) {
    std::fprintf(stderr, "sidestep-imu: the Liberty runs at 120 or 240 Hz, not %d\n", o.rate_hz);
    return cli::code(cli::Exit::usage);
  }
  cfg.rate_hz = o.rate_hz;
  cfg.mode = o.polled ? liberty::Mode::polled : liberty::Mode::continuous;
  cfg.reconnect_after_ns = static_cast<std::int64_t>(o.timeout_s * kSecond);
  hal::MonotonicClock clock;
  hal::SerialStream link(clock);
  if (const hal::IoResult r = link.open(o.port.c_str(), o.baud); !r.ok()) {
    std::fprintf(stderr, "sidestep-imu: cannot open %s: %s (errno %d)\n", o.port.c_str(), hal::to_string(r.status),
                 r.sys_errno);
    return cli::code(cli::Exit::cannot_connect);
  }
  auto session = std::make_unique<liberty::Session>(cfg, link, clock);
  const std::int64_t start = clock.now_ns();
  drivers::PumpLimits lim;
  lim.count = o.count;
  lim.no_sample_configured_ns = lim.no_sample_configuring_ns = static_cast<std::int64_t>(o.timeout_s * kSecond);
  auto on_sample = [&] {
    const liberty::Sample& s = session->sample();
    if (o.json) {
      cli::write_json_line(stdout, liberty_json(s));
    } else {
      const liberty::Record& r = s.record;
      std::printf("station %2u  frame %8u  t %.6f s  p (%+.4f %+.4f %+.4f) m  q (%+.6f %+.6f %+.6f %+.6f)\n", r.station,
                  r.frame_count, static_cast<double>(s.t_ns) / 1e9, r.position_m[0], r.position_m[1], r.position_m[2],
                  r.quaternion_wxyz[0], r.quaternion_wxyz[1], r.quaternion_wxyz[2], r.quaternion_wxyz[3]);
    }
    std::fflush(stdout);
  };
  auto on_warning = [&](liberty::Event e) {
    if (e == liberty::Event::disconnected)
      std::fprintf(stderr, "sidestep-imu: warning: the link dropped; reconnecting\n");
    if (e == liberty::Event::stale) {
      std::fprintf(stderr, "sidestep-imu: warning: station %d stopped\n", session->event_station());
    }
  };
  const drivers::PumpResult pr = drivers::pump_stream(*session, clock, lim, on_sample, on_warning, cli::stop_requested);
  const int printed = pr.samples;
  int code = 0;
  if (pr.end == drivers::PumpEnd::refused) {
    std::fprintf(stderr, "sidestep-imu: the tracker refused the command '%c' with error 0x%02X\n",
                 session->last_error_command(), session->last_device_error());
    code = cli::code(cli::Exit::refused);
  } else if (pr.end == drivers::PumpEnd::cannot_connect) {
    std::fprintf(stderr, "sidestep-imu: cannot reopen %s: %s\n", o.port.c_str(),
                 hal::to_string(session->last_io().status));
    code = cli::code(cli::Exit::cannot_connect);
  } else if (pr.end == drivers::PumpEnd::no_sample) {
    const liberty::DeframerStats& f = session->framing();
    std::fprintf(
        stderr, "sidestep-imu: no sample from %s within %.1f s (state %s; %llu records, %llu garbage bytes%s)\n",
        o.port.c_str(), static_cast<double>(clock.now_ns() - start) / 1e9, liberty::to_string(session->state()),
        static_cast<unsigned long long>(f.frames), static_cast<unsigned long long>(f.garbage_bytes),
        f.frames == 0 && f.garbage_bytes > 0 ? "; is the baud rate right, is this a Liberty?" : "");
    code = cli::code(cli::Exit::lost);
  }
  const liberty::SessionStats& st = session->stats();
  const liberty::DeframerStats& f = session->framing();
  std::fprintf(stderr,
               "sidestep-imu: %d samples; %llu header errors, %llu garbage bytes, %llu wrong size, %llu implausible, "
               "%llu other stations, %llu device errors, %llu missed, %llu unanswered polls, %llu reconnects\n",
               printed, static_cast<unsigned long long>(f.header_errors),
               static_cast<unsigned long long>(f.garbage_bytes), static_cast<unsigned long long>(st.parse_errors),
               static_cast<unsigned long long>(st.implausible), static_cast<unsigned long long>(st.other_stations),
               static_cast<unsigned long long>(st.device_errors), static_cast<unsigned long long>(st.missed),
               static_cast<unsigned long long>(st.no_reply),
               static_cast<unsigned long long>(st.connects > 0 ? st.connects - 1 : 0));
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sidestep-imu: check an IMU or tracker link (Xsens Xbus over serial, USB or Bluetooth; Tech-IMUs and the "
      "MTi-600 over SocketCAN; the Polhemus Liberty over serial) before wiring a cell"};
  std::string port;
  std::string device = "xbus";
  int count = 10;
  bool json = false;
  int baud = 115200;
  int rate = 100;
  double timeout_s = 2.0;
  app.add_option("port", port, "serial device (/dev/ttyUSB0, /dev/rfcomm0, a pty) or can:IFACE")->required();
  app.add_option("--device", device, "the protocol: xbus, technaid, mti-can, liberty")
      ->check(CLI::IsMember({"xbus", "technaid", "mti-can", "liberty"}));
  app.add_option("--count", count, "samples to print, 0 for until Ctrl-C")->check(CLI::NonNegativeNumber);
  app.add_flag("--json", json, "one JSON object per sample");
  app.add_option("--baud", baud, "serial baud rate (the MTi's default is 115200)")->check(CLI::PositiveNumber);
  auto* rate_option =
      app.add_option("--rate", rate, "output rate to configure, Hz (liberty: 120 or 240)")->check(CLI::Range(1, 2000));
  app.add_option("--timeout", timeout_s, "seconds to wait for the configuration and for samples")
      ->check(CLI::PositiveNumber);
  std::vector<int> nids{1};
  std::string mode = "A";
  double calibration_s = 6.5;
  app.add_option("--nid", nids, "technaid: the network ids on the bus")->delimiter(',');
  app.add_option("--mode", mode, "technaid: the output mode (A quaternion, K +gyro, L +acc +gyro, E, G, H, O)")
      ->check(CLI::IsMember({"A", "K", "L", "E", "G", "H", "O"}));
  app.add_option("--calibration", calibration_s, "technaid: seconds the IMUs calibrate after A, K or L")
      ->check(CLI::NonNegativeNumber);
  std::vector<int> stations{1};
  bool polled = false;
  app.add_option("--station", stations, "liberty: the stations (sensors, 1-based) to read")->delimiter(',');
  app.add_flag("--polled", polled, "liberty: poll (P) at 100 Hz instead of continuous output");
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;
  if (device == "liberty") {
    if (port.rfind("can:", 0) == 0) {
      std::fprintf(stderr, "sidestep-imu: liberty runs over a serial port, not %s\n", port.c_str());
      return cli::code(cli::Exit::usage);
    }
    cli::install_stop_signals();
    const int liberty_rate = rate_option->count() > 0 ? rate : 0;
    return run_liberty(LibertyOptions{port, stations, polled, liberty_rate, count, json, baud, timeout_s});
  }
  if (device == "technaid") {
    if (port.rfind("can:", 0) != 0 || port.size() <= 4) {
      std::fprintf(stderr, "sidestep-imu: technaid runs on a CAN interface: can:IFACE, not %s\n", port.c_str());
      return cli::code(cli::Exit::usage);
    }
    cli::install_stop_signals();
    return run_technaid(TechnaidOptions{port.substr(4), nids, mode[0], calibration_s, count, json, timeout_s});
  }
  if (device == "mti-can") {
    if (port.rfind("can:", 0) != 0 || port.size() <= 4) {
      std::fprintf(stderr, "sidestep-imu: mti-can runs on a CAN interface: can:IFACE, not %s\n", port.c_str());
      return cli::code(cli::Exit::usage);
    }
    cli::install_stop_signals();
    return run_mti_can(port.substr(4), rate, count, json, timeout_s);
  }
  if (port.rfind("can:", 0) == 0) {
    std::fprintf(stderr, "sidestep-imu: xbus runs over a serial port, not %s\n", port.c_str());
    return cli::code(cli::Exit::usage);
  }

  SessionConfig cfg;
  cfg.rate_hz = static_cast<std::uint16_t>(rate);
  cfg.reply_timeout_ns = static_cast<std::int64_t>(timeout_s * kSecond / 5);
  cfg.reconnect_after_ns = static_cast<std::int64_t>(timeout_s * kSecond);
  cfg.stale_after_ns = std::max<std::int64_t>(5 * kSecond / rate, 20'000'000);

  cli::install_stop_signals();
  hal::MonotonicClock clock;
  hal::SerialStream link(clock);
  if (const hal::IoResult r = link.open(port.c_str(), baud); !r.ok()) {
    std::fprintf(stderr, "sidestep-imu: cannot open %s: %s (errno %d)\n", port.c_str(), hal::to_string(r.status),
                 r.sys_errno);
    return cli::code(cli::Exit::cannot_connect);
  }
  auto session = std::make_unique<Session>(cfg, link, clock);
  const std::int64_t start = clock.now_ns();
  drivers::PumpLimits lim;
  lim.count = count;
  lim.no_sample_configured_ns = lim.no_sample_configuring_ns = static_cast<std::int64_t>(timeout_s * kSecond);
  auto on_sample = [&] {
    if (json) {
      cli::write_json_line(stdout, sample_json(session->device_id(), session->sample()));
    } else {
      print_text(session->device_id(), session->sample());
    }
    std::fflush(stdout);
  };
  auto on_warning = [](Event e) {
    if (e == Event::disconnected) std::fprintf(stderr, "sidestep-imu: warning: the link dropped; reconnecting\n");
    if (e == Event::reply_timeout) std::fprintf(stderr, "sidestep-imu: warning: a request went unanswered\n");
    if (e == Event::stale) std::fprintf(stderr, "sidestep-imu: warning: samples stopped\n");
  };
  const drivers::PumpResult pr = drivers::pump_stream(*session, clock, lim, on_sample, on_warning, cli::stop_requested);
  const int printed = pr.samples;
  int code = 0;
  if (pr.end == drivers::PumpEnd::refused) {
    std::fprintf(stderr, "sidestep-imu: the device answered with error 0x%02X\n", session->last_device_error());
    code = cli::code(cli::Exit::refused);
  } else if (pr.end == drivers::PumpEnd::cannot_connect) {
    std::fprintf(stderr, "sidestep-imu: cannot reopen %s: %s\n", port.c_str(),
                 hal::to_string(session->last_io().status));
    code = cli::code(cli::Exit::cannot_connect);
  } else if (pr.end == drivers::PumpEnd::no_sample) {
    const DeframerStats& f = session->framing();
    std::fprintf(stderr,
                 "sidestep-imu: no sample from %s within %.1f s (state %s; %llu frames, %llu garbage bytes%s)\n",
                 port.c_str(), static_cast<double>(clock.now_ns() - start) / 1e9, to_string(session->state()),
                 static_cast<unsigned long long>(f.frames), static_cast<unsigned long long>(f.garbage_bytes),
                 f.frames == 0 && f.garbage_bytes > 0 ? "; is the baud rate right, is this an Xsens MTi?" : "");
    code = cli::code(cli::Exit::lost);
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
