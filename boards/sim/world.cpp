// sidestep-world: the device side of a cell, on real time, for sidestep-cell's
// end-to-end runs (a second process, real sockets).
//
//   sidestep-world --scenario NAME --robot fri|kst [--framing bare|crc32]
//                  [--rate HZ] [--robot-port P] [--laser-port P] [--ports-file F]
//                  [--duration S] [--out DIR] [--foreign-every-ms N]
//                  [--laser-silent FROM UNTIL] [--robot-silent FROM UNTIL] [--rearm-after S]
//                  [--quality-window N] [--tracker | --suit technaid|xbus [--can IFACE]] [--person-period S]
//                  [--gateway IFACE --gateway-board FILE [--gateway-stop FROM UNTIL]
//                   [--gateway-silent FROM UNTIL] [--gateway-ack T...] [--gateway-reduced FROM UNTIL]
//                   [--can-down FROM UNTIL]]
//
// The robot: the FRI controller emulator (it sends to 127.0.0.1:P, the
// cell's FRI port, at the scenario's rate) or the KST server emulator
// (listening on P; 0: any). The people: every person's legs rendered as
// SICK TiM scans and served by the scanner emulator (listening on
// --laser-port; 0: any) at the board's laser rate, or with --tracker the
// first person's five Liberty sensors served on a pty; with --suit the
// scanner serves the legs and the person wears five IMUs as well: Tech-IMUs
// (NID 1 to 5, ImuSite order) answering on the CAN interface --can names,
// or Xsens MTis on five ptys. Each IMU reports its segment's orientation
// through its own mounting, in the navigation frame the board's
// imu_suit.nav_heading_deg commissions. The person's script starts when
// the robot first moves; until then they stand in the board's calibration
// pose. --ports-file gets {"robot": P, "laser": P, "imu": PATHS} once all
// listen (the tty paths: the tracker's one, the suit's five comma-separated).
//
// The world's own measure, in --out/summary.json: every control period,
// the distance from the emulated robot (its own joint positions) to every
// true person; cycles below d_cr, the closest approach, contact, the TCP's
// final distance from the path's end, and what the robot refused.
// --foreign-every-ms sends a junk datagram from 127.0.0.2 to the cell's FRI
// port every N ms (the cell must drop and count them). --laser-silent and
// --robot-silent make a device go quiet (a stalled scanner, a pulled
// cable); --rearm-after restarts the FRI application after the controller
// dropped commanding. World times count from its start.
//
// --gateway runs the safety controller's Flexi Soft gateway (its emulator,
// drivers/flexisoft_gcan) on the CAN interface IFACE, with the node id and
// the bits of FILE's safety_io (the cell's board): the e-stop and the
// protective stop released, and these faults: the protective-stop bit 0
// from FROM to UNTIL, the gateway silent (no heartbeat, no PDO) from FROM
// to UNTIL, the acknowledge bit 1 for 200 ms at each T, the reduced-speed
// bit 1 from FROM to UNTIL (if the board maps one), and the CAN
// interface itself down from FROM to UNTIL (`ip link set IFACE down`, as
// root: the bus silent for every node). summary.json
// lists each fault with its CLOCK_MONOTONIC time (t_ns), the cell's log
// holds its own t0 there: the end-to-end tests time the cell's reactions
// from them.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include <pty.h>
#include <unistd.h>
#include <zlib.h>

#include "imu_suit.hpp"
#include "kuka_fri/emulator/emulator.hpp"
#include "polhemus_liberty/emulator/emulator.hpp"
#include "flexisoft_gcan/emulator/emulator.hpp"
#include "sidestep/boards/safety_gateway.hpp"
#include "technaid_can/emulator/emulator.hpp"
#include "xsens_xbus/emulator/emulator.hpp"
#include "kuka_kst/emulator/emulator.hpp"
#include "scan_scene.hpp"
#include "scenario.hpp"
#include "sick_tim/emulator/emulator.hpp"
#include "sidestep/boards/cli.hpp"
#include "sidestep/boards/robot_limits.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/udp.hpp"
#include "sim.hpp"

using namespace sidestep;

namespace {

constexpr std::int64_t kMs = 1'000'000;

struct Options {
  std::string scenario = "config3", robot = "fri", framing = "bare", ports_file, out = "world-out";
  int robot_port = 30200, laser_port = 0, foreign_every_ms = 0, quality_window = 32;
  std::vector<double> fri_junk;  ///< from, until (s): a bad datagram every 5 ms
  double duration_s = 30, rate_hz = 0, rearm_after_s = -1;
  std::vector<double> robot_silent;    ///< from, until (s)
  std::vector<double> laser_silent;    ///< from, until (s)
  bool tracker = false;                ///< a Liberty on a pty instead of the scanner
  std::string suit;                    ///< technaid or xbus: an IMU suit beside the scanner
  std::string can = "vcan0";           ///< technaid: the CAN interface
  std::string gateway, gateway_board;  ///< the safety gateway's CAN interface and the cell's board
  std::vector<double> gateway_stop, gateway_silent, gateway_ack, can_down, gateway_reduced;
  double person_period_s = 0;                      ///< > 0: the person's script starts again every this many seconds
  std::vector<double> laser_drop;                  ///< from, until (s): the connection closed, and refused until then
  std::vector<double> laser_garbage, robot_lossy;  ///< from, until (s)
  std::vector<double> imu_silent, imu_corrupt;     ///< which MTi (0-4), from, until (s)
};

/// Bad datagrams for the cell's FRI port: random bytes, or (2.7's framing)
/// a length and a CRC-32 that are right around a random body.
struct FriJunk {
  std::uint64_t state = 0x2545F4914F6CDD1DULL;
  std::uint64_t sent_random = 0, sent_framed = 0;
  std::uint8_t next() {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return static_cast<std::uint8_t>(state >> 32);
  }
  std::vector<std::uint8_t> make(bool framed) {
    const std::size_t n = 1 + next() % 200;
    std::vector<std::uint8_t> body(n);
    for (std::uint8_t& b : body) b = next();
    if (!framed) return body;
    std::vector<std::uint8_t> d(4 + n + 4);
    const auto put = [&](std::size_t at, std::uint32_t v) {
      for (int k = 0; k < 4; ++k) d[at + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(v >> (8 * k));
    };
    put(0, static_cast<std::uint32_t>(n));
    std::copy(body.begin(), body.end(), d.begin() + 4);
    put(4 + n, static_cast<std::uint32_t>(::crc32(::crc32(0L, Z_NULL, 0), body.data(), static_cast<uInt>(n))));
    return d;
  }
};

/// Every fault the world made, with its CLOCK_MONOTONIC time: the
/// end-to-end tests time the cell's reactions from them.
struct FaultLog {
  nlohmann::json list = nlohmann::json::array();
  void add(std::int64_t t_ns, const char* what) { list.push_back({{"fault", what}, {"t_ns", t_ns}}); }
  /// A window's edges: `what` when it opens, `what`_end when it closes.
  void window(bool& state, bool now_in, std::int64_t t_ns, const char* what) {
    if (now_in == state) return;
    state = now_in;
    add(t_ns, now_in ? what : (std::string(what) + "_end").c_str());
  }
};

bool within(const std::vector<double>& w, double t, std::size_t from = 0) {
  return w.size() >= from + 2 && t >= w[from] && t < w[from + 1];
}

/// The safety controller's gateway, device side, and its scripted faults.
struct Gateway {
  std::unique_ptr<hal::SocketCanBus> bus;
  std::unique_ptr<drivers::flexisoft_gcan::GatewayEmulator> emu;
  drivers::flexisoft_gcan::BitMap bits;
  FaultLog* faults = nullptr;
  bool stopped = false, silent = false, down = false, reduced = false;
  std::size_t acks_done = 0;
  bool ack_high = false;
  std::int64_t ack_until = 0;

  /// "" or why it cannot run.
  std::string open(const Options& o, const hal::Clock& clock) {
    std::string error;
    const auto board = boards::load_board(o.gateway_board, error);
    if (!board) return error;
    if (!board->safety_io) return o.gateway_board + ": no safety_io";
    bits = boards::bit_map(*board->safety_io);
    clock_ = &clock;
    bus = std::make_unique<hal::SocketCanBus>(clock);
    if (const hal::IoResult r = bus->open(o.gateway.c_str()); !r.ok()) {
      return "cannot open CAN interface " + o.gateway + " (" + hal::to_string(r.status) + ")";
    }
    drivers::flexisoft_gcan::GatewayEmulatorConfig gc;
    gc.node = static_cast<std::uint8_t>(board->safety_io->gateway_node);
    gc.protective_stop = bits.protective_stop;
    emu = std::make_unique<drivers::flexisoft_gcan::GatewayEmulator>(gc, *bus, clock);
    emu->set_bit(bits.emergency_stop, true);
    emu->set_bit(bits.protective_stop, true);
    return "";
  }
  void fault(std::int64_t now, const char* what) { faults->add(now, what); }
  const hal::Clock* clock_ = nullptr;
  [[nodiscard]] std::int64_t clock_now() const { return clock_->now_ns(); }
  void step(const Options& o, std::int64_t now, double t_world) {
    if (!emu) return;
    if (const bool stop = within(o.gateway_stop, t_world); stop != stopped) {
      stopped = stop;
      emu->set_bit(bits.protective_stop, !stop);
      fault(now, stop ? "protective_stop" : "protective_stop_cleared");
    }
    if (const bool slow = within(o.gateway_reduced, t_world); slow != reduced && bits.has_reduced_speed) {
      reduced = slow;
      emu->set_bit(bits.reduced_speed, slow);
      fault(now, slow ? "reduced_speed" : "reduced_speed_end");
    }
    if (const bool quiet = within(o.gateway_silent, t_world); quiet != silent) {
      silent = quiet;
      emu->set_silent(quiet);
      fault(now, quiet ? "gateway_silent" : "gateway_back");
    }
    if (const bool off = within(o.can_down, t_world); off != down) {
      down = off;
      const std::string cmd = "ip link set " + o.gateway + (off ? " down" : " up");
      const std::int64_t t = clock_now();
      const int rc = std::system(cmd.c_str());
      fault(t, off ? (rc == 0 ? "can_down" : "can_down_failed") : "can_up");
    }
    if (acks_done < o.gateway_ack.size() && t_world >= o.gateway_ack[acks_done]) {
      ++acks_done;
      ack_high = true;
      ack_until = now + 200 * kMs;
      emu->set_bit(bits.acknowledge, true);
      fault(now, "acknowledge");
    }
    if (ack_high && now >= ack_until) {
      ack_high = false;
      emu->set_bit(bits.acknowledge, false);
    }
    emu->poll(0);
  }
  [[nodiscard]] nlohmann::json summary() const {
    if (!emu) return nullptr;
    const auto& st = emu->stats();
    return {{"state", drivers::canopen::to_string(emu->state())},
            {"tpdos", st.tpdos},
            {"tpdos_not_sent", st.tpdos_not_sent},
            {"rpdos", st.rpdos},
            {"syncs", st.syncs},
            {"cable_breaks", st.cable_breaks},
            {"cell_state_byte", emu->received()[0][0]}};
  }
};

/// The suit's IMUs, device side: Tech-IMUs on a CAN bus or MTis on ptys.
struct SuitDevices {
  std::unique_ptr<hal::SocketCanBus> bus;
  std::unique_ptr<drivers::technaid_can::Emulator> technaid;
  std::vector<std::unique_ptr<hal::FdStream>> masters;
  std::vector<std::unique_ptr<drivers::xsens_xbus::Emulator>> mtis;
  std::vector<int> slaves;
  std::string paths;  ///< the MTis' ttys, comma-separated (the cell's address)
  ~SuitDevices() {
    for (const int fd : slaves) ::close(fd);
  }
  void poll() {
    if (technaid) technaid->poll(0);
    for (auto& m : mtis) m->poll(0);
  }
};

/// The suit's five IMUs at person time t: each segment's orientation
/// through its sensor's mounting, in the navigation frame (exact, as the
/// tracker's).
void render_suit(const sim::HumanScript& person, const BodyEstimateConfig<double>& bc, double t, bool calibrating,
                 double heading_rad, SuitDevices& suit) {
  std::array<Vec3<double>, kBodyImus> root;
  std::array<Eigen::Quaterniond, kBodyImus> world;
  sim::segment_frames(person, t, calibrating, bc.calibration_pose, heading_rad, nullptr, root, world);
  const Eigen::Quaterniond to_nav(Eigen::AngleAxisd(-bc.nav_heading_rad, Vec3<double>::UnitZ()));
  for (int i = 0; i < kBodyImus; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Quaterniond q = (to_nav * world[k] * sim::mounting(i).conjugate()).normalized();
    if (suit.technaid) {
      suit.technaid->set_quaternion(k, {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z()),
                                        static_cast<float>(q.w())});
    } else {
      suit.mtis[k]->set_motion({q.w(), q.x(), q.y(), q.z()}, {0.0, 0.0, 9.81}, {0.0, 0.0, 0.0});
    }
  }
}

/// The scripted faults of one MTi (xbus): silent, or every sample corrupt.
void suit_faults(const Options& o, std::int64_t now, double t_world, SuitDevices& suit, FaultLog& faults, bool& quiet,
                 bool& bad) {
  if (suit.mtis.empty()) return;
  const bool q = within(o.imu_silent, t_world, 1), b = within(o.imu_corrupt, t_world, 1);
  if (q != quiet) suit.mtis[static_cast<std::size_t>(o.imu_silent[0]) % kBodyImus]->set_silent(q);
  if (b != bad) suit.mtis[static_cast<std::size_t>(o.imu_corrupt[0]) % kBodyImus]->set_corrupt_every(b ? 1 : 0);
  faults.window(quiet, q, now, "imu_silent");
  faults.window(bad, b, now, "imu_corrupt");
}

/// The suit's devices; "" or why they cannot be opened.
std::string open_suit(const Options& o, const hal::Clock& clock, SuitDevices& suit) {
  if (o.suit == "technaid") {
    suit.bus = std::make_unique<hal::SocketCanBus>(clock);
    if (const hal::IoResult r = suit.bus->open(o.can.c_str()); !r.ok()) {
      return "cannot open CAN interface " + o.can + " (" + hal::to_string(r.status) + ")";
    }
    drivers::technaid_can::EmulatorConfig ec;
    for (int i = 0; i < kBodyImus; ++i) ec.imus[static_cast<std::size_t>(i)].nid = static_cast<std::uint8_t>(i + 1);
    ec.imu_count = kBodyImus;
    suit.technaid = std::make_unique<drivers::technaid_can::Emulator>(ec, *suit.bus, clock);
    return "";
  }
  for (int i = 0; i < kBodyImus; ++i) {
    int master = -1, slave = -1;
    char path[128] = "";
    if (openpty(&master, &slave, path, nullptr, nullptr) != 0) return "cannot open a pty";
    suit.slaves.push_back(slave);
    suit.masters.push_back(std::make_unique<hal::FdStream>(master, clock));
    drivers::xsens_xbus::EmulatorConfig ec;
    ec.device_id = 0x037003F8U + static_cast<std::uint32_t>(i);
    suit.mtis.push_back(std::make_unique<drivers::xsens_xbus::Emulator>(ec, *suit.masters.back(), clock));
    suit.paths += (i > 0 ? "," : "") + std::string(path);
  }
  return "";
}

/// The world's measure of the promise.
struct Measure {
  std::uint64_t periods = 0, below_d_cr = 0;
  double min_distance_m = 1e9;
  bool contact = false;
  double final_tcp_error_m = -1;
  double max_excursion_rad = 0;  ///< the largest |q - q0| of any joint
  double final_speed_radps = 0;  ///< the fastest joint over the last control period
  std::int64_t first_command_ns = -1;
};

/// The Liberty's five records at person time t: each sensor on its
/// segment at its commissioned mount, in the source's frame (exact: the
/// estimator's error model is the simulation's to test).
void render_tracker(const sim::HumanScript& person, const TrackerBodyConfig<double>& tc, double t, bool calibrating,
                    double heading_rad, drivers::polhemus_liberty::Emulator& emu) {
  std::array<Vec3<double>, kBodyImus> root;
  std::array<Eigen::Quaterniond, kBodyImus> world;
  sim::segment_frames(person, t, calibrating, tc.calibration_pose, heading_rad, nullptr, root, world);
  for (int i = 0; i < kBodyImus; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<double> w = root[k] + world[k] * tc.mount_m[k];
    const Vec3<double> p = tc.source_orientation.conjugate() * (w - tc.source_position_m);
    const Eigen::Quaterniond q =
        (tc.source_orientation.conjugate() * world[k] * sim::mounting(i).conjugate()).normalized();
    emu.set_pose(i + 1, {p.x(), p.y(), p.z()}, {q.w(), q.x(), q.y(), q.z()});
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-world: the robot and the person, emulated on real time, for sidestep-cell"};
  Options o;
  app.add_option("--scenario", o.scenario, "a shipped scenario name or a YAML file")->capture_default_str();
  app.add_option("--robot", o.robot, "fri or kst")->check(CLI::IsMember({"fri", "kst"}))->capture_default_str();
  app.add_option("--framing", o.framing, "FRI: bare or crc32")->check(CLI::IsMember({"bare", "crc32"}));
  app.add_option("--robot-port", o.robot_port, "FRI: the cell's port; KST: the port to listen on (0: any)")
      ->capture_default_str();
  app.add_option("--laser-port", o.laser_port, "the scanner emulator's port (0: any)")->capture_default_str();
  app.add_option("--ports-file", o.ports_file, "write the listening ports here as JSON");
  app.add_option("--rate", o.rate_hz, "the robot's rate, Hz (default: the scenario's; FRI: 1000 / N)");
  app.add_option("--duration", o.duration_s, "seconds")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--out", o.out, "the folder of summary.json")->capture_default_str();
  app.add_option("--quality-window", o.quality_window,
                 "FRI: answers over which the controller rates the quality (GOOD: at most 10 % missed)")
      ->capture_default_str()
      ->check(CLI::Range(1, drivers::kuka_fri::kMaxQualityWindow));
  app.add_option("--foreign-every-ms", o.foreign_every_ms, "junk datagrams from 127.0.0.2 to the FRI port");
  app.add_option("--fri-junk", o.fri_junk,
                 "FROM UNTIL: a bad datagram to the FRI port every 5 ms (s), in turn from the controller's own address "
                 "and port and from another port of it: random bytes, and (crc32 framing) a right length and CRC "
                 "around random content")
      ->expected(2);
  app.add_flag("--tracker", o.tracker,
               "the person wears a Polhemus Liberty's five sensors, served on a pty (its path in the ports file's "
               "\"imu\"), instead of the scanner");
  app.add_option("--suit", o.suit,
                 "the person wears an IMU suit as well as being scanned: technaid (Tech-IMUs on --can) or xbus (five "
                 "MTis, each on a pty; their paths in the ports file's \"imu\")")
      ->check(CLI::IsMember({"technaid", "xbus"}));
  app.add_option("--can", o.can, "technaid: the CAN interface the IMUs answer on")->capture_default_str();
  app.add_option("--gateway", o.gateway, "the safety controller's Flexi Soft gateway on this CAN interface");
  app.add_option("--gateway-board", o.gateway_board, "the cell's board file: the gateway's node id and bits");
  app.add_option("--gateway-stop", o.gateway_stop, "FROM UNTIL: the protective-stop bit is 0 (s)")->expected(2);
  app.add_option("--gateway-silent", o.gateway_silent, "FROM UNTIL: the gateway sends nothing (s)")->expected(2);
  app.add_option("--gateway-ack", o.gateway_ack, "T...: the acknowledge button pressed for 200 ms at each T (s)")
      ->expected(1, 16);
  app.add_option("--person-period", o.person_period_s,
                 "S: the person's script starts again every S seconds (a soak: they come and go)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--laser-drop", o.laser_drop,
                 "FROM UNTIL: the scanner closes the connection at FROM and refuses every one until UNTIL (s): a "
                 "pulled cable, put back")
      ->expected(2);
  app.add_option("--laser-garbage", o.laser_garbage,
                 "FROM UNTIL: 16 random bytes in the middle of every scan telegram (s)")
      ->expected(2);
  app.add_option("--imu-silent", o.imu_silent, "K FROM UNTIL: MTi K (0-4, ImuSite order) sends nothing (s)")
      ->expected(3);
  app.add_option("--imu-corrupt", o.imu_corrupt, "K FROM UNTIL: every sample of MTi K has a bad checksum (s)")
      ->expected(3);
  app.add_option("--robot-lossy", o.robot_lossy,
                 "FROM UNTIL: FRI: 30 %% of the monitoring messages lost and 30 %% late, until the controller drops "
                 "commanding (s)")
      ->expected(2);
  app.add_option("--gateway-reduced", o.gateway_reduced, "FROM UNTIL: the reduced-speed bit is 1 (s)")->expected(2);
  app.add_option("--can-down", o.can_down, "FROM UNTIL: the gateway's CAN interface is down (ip link, as root)")
      ->expected(2);
  app.add_option("--laser-silent", o.laser_silent, "FROM UNTIL: the scanner sends nothing from FROM to UNTIL s")
      ->expected(2);
  app.add_option("--robot-silent", o.robot_silent, "FROM UNTIL: the FRI controller sends nothing from FROM to UNTIL s")
      ->expected(2);
  app.add_option("--rearm-after", o.rearm_after_s,
                 "FRI: S seconds after the controller dropped commanding, the robot application asks for it again "
                 "(the operator restarting it on the pendant)");
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;
  std::string error;
  const auto sc = sim::load_scenario(o.scenario, error);
  if (!sc) {
    std::fprintf(stderr, "sidestep-world: %s\n", error.c_str());
    return cli::code(cli::Exit::usage);
  }
  cli::install_stop_signals();
  const hal::Clock& clock = hal::monotonic_clock();
  const auto model = make_iiwa<double>(sc->variant, sc->flange, Frame<double>::translation(sc->tool_m));
  const VecN<double, 7> q0 = sim::settle(model, sc->q0_rad, sc->path.front().start_m);
  std::array<double, 7> q0a{};
  for (int i = 0; i < 7; ++i) q0a[static_cast<std::size_t>(i)] = q0[i];
  const auto lim = boards::joint_limits_of(model);
  const double rate_hz = o.rate_hz > 0 ? o.rate_hz : sc->rate_hz;
  const std::int64_t period_ns = std::llround(1e9 / rate_hz);

  // The robot.
  hal::UdpLink robot_udp(clock), foreign_udp(clock), junk_udp(clock);
  FriJunk junk;
  std::uint64_t junk_own_port = 0, junk_other_port = 0;
  std::unique_ptr<drivers::kuka_fri::Controller> fri;
  std::unique_ptr<drivers::kuka_kst::Server> kst;
  int robot_port = o.robot_port;
  if (o.robot == "fri") {
    hal::UdpConfig u;
    u.local_address = u.peer_address = "127.0.0.1";
    u.peer_port = static_cast<std::uint16_t>(o.robot_port);
    if (!robot_udp.open(u).ok()) return cli::code(cli::Exit::cannot_connect);
    drivers::kuka_fri::ControllerConfig cc;
    cc.framing = o.framing == "crc32" ? drivers::kuka_fri::Framing::crc32 : drivers::kuka_fri::Framing::bare;
    cc.send_period_ms = static_cast<std::uint32_t>(std::lround(1000.0 / rate_hz));
    cc.limits = lim;
    cc.q0_rad = q0a;
    cc.quality_window = o.quality_window;
    fri = std::make_unique<drivers::kuka_fri::Controller>(cc, robot_udp, clock);
    if (!o.fri_junk.empty()) {
      hal::UdpConfig j;
      j.local_address = j.peer_address = "127.0.0.1";  // the controller's address, another port
      j.peer_port = static_cast<std::uint16_t>(o.robot_port);
      if (!junk_udp.open(j).ok()) return cli::code(cli::Exit::cannot_connect);
    }
    if (o.foreign_every_ms > 0) {
      hal::UdpConfig f;
      f.local_address = "127.0.0.2";
      f.peer_address = "127.0.0.1";
      f.peer_port = static_cast<std::uint16_t>(o.robot_port);
      if (!foreign_udp.open(f).ok()) {
        std::fprintf(stderr, "sidestep-world: cannot bind 127.0.0.2 for the foreign datagrams\n");
        return cli::code(cli::Exit::cannot_connect);
      }
    }
  } else {
    drivers::kuka_kst::ServerConfig kc;
    kc.limits = lim;
    kc.q0_rad = q0a;
    kst = std::make_unique<drivers::kuka_kst::Server>(kc, clock);
    if (!kst->listen(static_cast<std::uint16_t>(o.robot_port))) return cli::code(cli::Exit::cannot_connect);
    robot_port = kst->port();
  }
  // The scanner.
  drivers::sick_tim::EmulatorConfig ec;
  ec.manual = true;
  drivers::sick_tim::Emulator laser(ec, clock);
  const std::uint16_t laser_port = laser.start(static_cast<std::uint16_t>(o.laser_port));
  if (laser_port == 0) return cli::code(cli::Exit::cannot_connect);
  // The tracker: the Liberty emulator on a pty's master side; the cell
  // opens the slave by its path. The person stands in the board's
  // calibration pose at its heading until the robot first moves.
  char tty_path[128] = "";
  std::unique_ptr<hal::FdStream> tracker_fd;
  std::unique_ptr<drivers::polhemus_liberty::Emulator> liberty;
  int slave_fd = -1;
  if (o.tracker) {
    int master = -1;
    if (openpty(&master, &slave_fd, tty_path, nullptr, nullptr) != 0) return cli::code(cli::Exit::cannot_connect);
    tracker_fd = std::make_unique<hal::FdStream>(master, clock);
    drivers::polhemus_liberty::EmulatorConfig lc;
    lc.stations = 0x1f;
    liberty = std::make_unique<drivers::polhemus_liberty::Emulator>(lc, *tracker_fd, clock);
  }
  SuitDevices suit;
  if (!o.suit.empty()) {
    if (o.tracker) {
      std::fprintf(stderr, "sidestep-world: --tracker or --suit, not both\n");
      return cli::code(cli::Exit::usage);
    }
    if (const std::string e = open_suit(o, clock, suit); !e.empty()) {
      std::fprintf(stderr, "sidestep-world: %s\n", e.c_str());
      return cli::code(cli::Exit::cannot_connect);
    }
  }
  FaultLog faults;
  Gateway gateway;
  gateway.faults = &faults;
  if (!o.gateway.empty()) {
    if (const std::string e = gateway.open(o, clock); !e.empty()) {
      std::fprintf(stderr, "sidestep-world: the gateway: %s\n", e.c_str());
      return cli::code(cli::Exit::cannot_connect);
    }
  }
  if (!o.ports_file.empty()) {
    const nlohmann::json j = {{"robot", robot_port}, {"laser", laser_port}, {"imu", o.tracker ? tty_path : suit.paths}};
    std::ofstream(o.ports_file + ".tmp") << j.dump() << "\n";
    std::rename((o.ports_file + ".tmp").c_str(), o.ports_file.c_str());
  }
  std::fprintf(stderr, "sidestep-world: robot (%s) port %d, laser port %u\n", o.robot.c_str(), robot_port, laser_port);

  const sim::HumanScript& person = sc->humans.front();
  const double floor = person.keyframes.front().pose.floor_z_m;
  const ScannerMount<double> mount{sc->laser.x_m, sc->laser.y_m, floor + sc->laser.height_above_floor_m,
                                   sc->laser.yaw_rad, false};
  drivers::sick_tim::Scan scan;
  const std::int64_t t0 = clock.now_ns(), end = t0 + std::llround(o.duration_s * 1e9);
  const std::int64_t scan_period = std::llround(1e9 / sc->laser.rate_hz);
  std::int64_t next_scan = t0, next_period = t0, next_foreign = t0, next_measure = t0, next_tracker = t0;
  std::int64_t next_junk = t0;
  const double heading = sc->calibration_heading_rad.value_or(sim::human_pose_at(person, 0.0).yaw_rad);
  std::uint32_t scan_index = 0;
  Measure m;
  VecN<double, 7> q_prev = q0;
  std::uint64_t drops_seen = 0;
  std::vector<std::int64_t> fri_drops_ns;  ///< when the controller dropped commanding (CLOCK_MONOTONIC)
  std::int64_t max_wake_late_ns = 0;       ///< the world's own period, woken late (the host, not the protocol)
  std::int64_t rearm_at = -1;
  std::uint64_t foreign_sent = 0;
  bool robot_quiet = false, robot_lossy = false, laser_quiet = false, laser_garbled = false, laser_dropped = false;
  bool imu_quiet = false, imu_bad = false;
  std::int64_t robot_fault_ns = -1;  ///< a robot fault began: the robot's rest after it is logged
  const auto person_t = [&](std::int64_t now) {
    const double t = m.first_command_ns < 0 ? 0.0 : static_cast<double>(now - m.first_command_ns) * 1e-9;
    return o.person_period_s > 0 ? std::fmod(t, o.person_period_s) : t;
  };
  // The world's own loop, woken late: the host (or the VM's host) did not
  // run it. Each pass is at most a period's wait and a scan's rendering.
  constexpr std::int64_t kLoopStallNs = 30 * kMs;
  std::int64_t last_pass = t0, max_pass_gap = 0;
  nlohmann::json loop_stalls = nlohmann::json::array();  ///< [t_ns, gap_ms], up to 100
  while (!cli::stop_requested() && clock.now_ns() < end) {
    const std::int64_t now = clock.now_ns();
    const double t_world = static_cast<double>(now - t0) * 1e-9;
    max_pass_gap = std::max(max_pass_gap, now - last_pass);
    if (now - last_pass >= kLoopStallNs && loop_stalls.size() < 100) {
      loop_stalls.push_back({now, static_cast<double>(now - last_pass) * 1e-6});
    }
    last_pass = now;
    // The robot's period.
    if (fri) {
      if (now >= next_period) {
        const bool quiet = within(o.robot_silent, t_world), lossy = within(o.robot_lossy, t_world);
        if (quiet != robot_quiet || lossy != robot_lossy) robot_fault_ns = now;
        faults.window(robot_quiet, quiet, now, "robot_silent");
        faults.window(robot_lossy, lossy, now, "robot_lossy");
        fri->set_silent(quiet);
        fri->set_link_faults(lossy ? 0.3 : 0.0, lossy ? 0.3 : 0.0);
        if (fri->stats().drops > drops_seen) {
          drops_seen = fri->stats().drops;
          fri_drops_ns.push_back(now);
          rearm_at = o.rearm_after_s >= 0 ? now + std::llround(o.rearm_after_s * 1e9) : -1;
        }
        if (rearm_at >= 0 && now >= rearm_at) {
          fri->restart_commanding();
          rearm_at = -1;
        }
        max_wake_late_ns = std::max(max_wake_late_ns, now - next_period);
        fri->step(now);
        next_period = std::max(next_period + period_ns, now + period_ns / 2);
      }
      for (std::int64_t left = next_period - clock.now_ns(); left > 0; left = next_period - clock.now_ns()) {
        if (!fri->await_answer(std::min<std::int64_t>(left, kMs))) break;
      }
    } else {
      kst->poll(now, kMs);
    }
    // The person, as the scanner or the tracker sees them.
    const std::int64_t after = clock.now_ns();
    const double tp = person_t(after);
    if (liberty && after >= next_tracker) {
      next_tracker = after + kMs;
      render_tracker(person, sc->tracker, tp, m.first_command_ns < 0, heading, *liberty);
      liberty->poll(0);
    }
    if (!o.suit.empty() && after >= next_tracker) {
      next_tracker = after + kMs;
      render_suit(person, sc->imu_suit, tp, m.first_command_ns < 0, heading, suit);
    }
    suit_faults(o, after, t_world, suit, faults, imu_quiet, imu_bad);
    suit.poll();
    gateway.step(o, after, t_world);
    faults.window(laser_garbled, within(o.laser_garbage, t_world), after, "laser_garbage");
    laser.set_garbage_mid_telegram(laser_garbled);
    if (o.laser_drop.size() == 2 && !laser_dropped && t_world >= o.laser_drop[0]) {
      laser_dropped = true;
      laser.drop_client(std::llround((o.laser_drop[1] - o.laser_drop[0]) * 1e9));
      faults.add(after, "laser_drop");
    }
    if (!liberty && after >= next_scan) {
      next_scan += scan_period;
      const bool silent = within(o.laser_silent, t_world);
      faults.window(laser_quiet, silent, after, "laser_silent");
      if (!silent) {
        sim::Scene scene;
        for (const sim::HumanScript& h : sc->humans) {  // everyone's legs (the suit or tracker: the first's)
          const HumanBodyPose<double> p = sim::human_pose_at(h, tp);
          const HumanBodyPose<double> a = sim::human_pose_at(h, tp - 0.05);
          const double vx = (p.x_m - a.x_m) / 0.05, vy = (p.y_m - a.y_m) / 0.05;
          const double speed = std::hypot(vx, vy);
          const double swing = std::min(0.25, 0.35 * speed) * std::sin(2 * 3.14159265358979323846 * tp / 1.2);
          sim::add_person_legs(scene, p.x_m, p.y_m, speed > 0.05 ? std::atan2(vy, vx) : p.yaw_rad, swing);
        }
        if (sc->laser.table_legs) {
          for (const double sx : {-1.0, 1.0}) {
            for (const double sy : {-1.0, 1.0}) {
              scene.circles.push_back({sx * sc->laser.table_half_x_m, sy * sc->laser.table_half_y_m, 0.025});
            }
          }
        }
        sim::render_scan(scene, mount, sim::ScanGeometry{}, scan, sc->laser.noise_m, ++scan_index);
        (void)laser.publish(scan);
      }
    }
    // The measure, once per control period: the emulated robot against the true person.
    if (after >= next_measure) {
      next_measure += period_ns;
      const std::array<double, 7>& qa = fri ? fri->q_rad() : kst->q_rad();
      const VecN<double, 7> q = Eigen::Map<const VecN<double, 7>>(qa.data());
      KinematicsData<double, 7> kin;
      forward_kinematics(model.chain, q, kin);
      RobotCapsuleSet<double> caps;
      place_robot_capsules(model, kin, caps);
      ObstacleSet<double> human;  // every person, true
      for (std::size_t i = 0; i < sc->humans.size(); ++i) {
        HumanSkeleton<double> hp, hv;
        sim::human_at(sc->humans[i], tp, hp, hv);
        (void)append_human_capsules(hp, hv, HumanDimensions<double>{}, static_cast<int>(i), human);
      }
      SetDistance<double, kMaxRobotCapsules> md;
      if (min_distance(caps, human, md) == DistanceStatus::ok) {
        ++m.periods;
        m.min_distance_m = std::min(m.min_distance_m, md.closest.distance);
        if (md.closest.distance < sc->params.d_cr_m) ++m.below_d_cr;
        if (md.closest.distance <= 0) m.contact = true;
      }
      m.final_tcp_error_m = (kin.tcp.p - sc->path.back().end_m).norm();
      m.final_speed_radps = 0;
      // The person's script starts when the robot first moves (a hold is
      // not a move): until then they stand (in the calibration pose, with
      // the tracker).
      if (m.first_command_ns < 0 && (q - q0).cwiseAbs().maxCoeff() > 1e-5) m.first_command_ns = after;
      for (int i = 0; i < 7; ++i) {
        m.max_excursion_rad = std::max(m.max_excursion_rad, std::abs(q[i] - q0[i]));
        if (m.periods > 1) {
          m.final_speed_radps = std::max(m.final_speed_radps, std::abs(q[i] - q_prev[i]) * 1e9 / period_ns);
        }
      }
      // The robot's own controller stopped it: the first period it stands still after a robot fault.
      if (robot_fault_ns >= 0 && (robot_quiet || robot_lossy || fri->stats().drops > 0) && m.periods > 1 &&
          (q - q_prev).cwiseAbs().maxCoeff() == 0.0 && after > robot_fault_ns) {
        faults.add(after, "robot_rest");
        robot_fault_ns = -1;
      }
      q_prev = q;
    }
    if (fri && within(o.fri_junk, t_world) && after >= next_junk) {
      next_junk = after + 5 * kMs;
      const bool framed = o.framing == "crc32" && (junk.sent_random + junk.sent_framed) % 2 == 1;
      const std::vector<std::uint8_t> d = junk.make(framed);
      ++(framed ? junk.sent_framed : junk.sent_random);
      // In turn: the controller's own socket (its address and port), and another port of its address.
      const bool own = (junk_own_port + junk_other_port) % 2 == 0;
      if ((own ? robot_udp : junk_udp).send(std::span<const std::uint8_t>(d.data(), d.size())).ok()) {
        ++(own ? junk_own_port : junk_other_port);
      }
    }
    if (o.foreign_every_ms > 0 && foreign_udp.is_open() && after >= next_foreign) {
      next_foreign += o.foreign_every_ms * kMs;
      const std::uint8_t bytes[16] = {0xde, 0xad, 0xbe, 0xef};
      if (foreign_udp.send(std::span<const std::uint8_t>(bytes, sizeof bytes)).ok()) ++foreign_sent;
    }
  }
  laser.stop();
  if (slave_fd >= 0) ::close(slave_fd);
  nlohmann::json s = {{"scenario", sc->name},
                      {"robot", o.robot},
                      {"periods", m.periods},
                      {"periods_below_d_cr", m.below_d_cr},
                      {"d_cr_m", sc->params.d_cr_m},
                      {"min_distance_m", m.min_distance_m},
                      {"contact", m.contact},
                      {"final_tcp_error_m", m.final_tcp_error_m},
                      {"max_joint_excursion_rad", m.max_excursion_rad},
                      {"final_joint_speed_radps", m.final_speed_radps},
                      {"commanded", m.first_command_ns >= 0},
                      {"scans_published", scan_index},
                      {"foreign_sent", foreign_sent},
                      {"fri_junk",
                       {{"own_port", junk_own_port},
                        {"other_port", junk_other_port},
                        {"random", junk.sent_random},
                        {"framed", junk.sent_framed}}},
                      {"t0_monotonic_ns", t0},
                      {"max_loop_gap_ms", static_cast<double>(max_pass_gap) * 1e-6},
                      {"loop_stalls", loop_stalls},
                      {"faults", faults.list},
                      {"laser", {{"drops", laser.drops.load()}, {"garbled", laser.garbled_sent.load()}}}};
  if (gateway.emu) s["gateway"] = gateway.summary();
  if (fri) {
    s["fri"] = {{"sent", fri->stats().sent},
                {"answers_on_time", fri->stats().answers_on_time},
                {"missed", fri->stats().missed},
                {"late", fri->stats().late_answers},
                {"refused", fri->stats().refused},
                {"drops", fri->stats().drops},
                {"drops_t_ns", fri_drops_ns},
                {"max_missed_run", fri->stats().max_missed_run},
                {"max_round_trip_ms", static_cast<double>(fri->stats().max_round_trip_ns) * 1e-6},
                {"max_wake_late_ms", static_cast<double>(max_wake_late_ns) * 1e-6},
                {"max_step_ratio", fri->max_step_ratio()}};
  } else {
    s["kst"] = {{"targets", kst->stats().targets},
                {"max_target_step_rad", kst->stats().max_target_step_rad},
                {"malformed", kst->stats().malformed}};
  }
  std::error_code ec2;
  std::filesystem::create_directories(o.out, ec2);
  std::ofstream(o.out + "/summary.json") << s.dump(2) << "\n";
  std::fprintf(stderr, "sidestep-world: %llu periods, %llu below d_cr, closest %.3f m; %s/summary.json\n",
               static_cast<unsigned long long>(m.periods), static_cast<unsigned long long>(m.below_d_cr),
               m.min_distance_m, o.out.c_str());
  return 0;
}
