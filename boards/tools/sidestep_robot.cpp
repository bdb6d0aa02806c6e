// sidestep-robot: the commissioning check of the robot link.
//
//   sidestep-robot HOST[:PORT] --link kst|fri [--read] [--jog JOINT DEG] [--speed DEG_S]
//                  [--count N] [--json] [--rate HZ] [--framing bare|crc32] [--emulate]
//
// KST: connects to the Sunrise Toolbox server (TCP, port 30001 by default),
// starts DirectServo and streams jpJP_ targets at --rate (25 Hz). FRI: binds
// UDP port PORT (30200 by default) and answers the controller at HOST at its
// own send period. --read (the default) prints the measured joint positions
// and the link state, one line per cycle for N cycles (KST holds the
// position it found: the target is the first measurement). With --json each
// line is an object: t_s, state, q_rad (7 numbers) and, for FRI, quality and
// sequence. --jog moves one joint (1-7) by DEG (at most 10) at --speed
// (default 5 deg/s) and back, and refuses a move that would come within 5
// deg of a limit. A last line (stderr, or a JSON object with "summary")
// gives commands sent, acknowledged and lost, the round trip (KST: target
// to reply; FRI: receive to send) p50 / p99 / max and the heap allocations
// while streaming. --emulate runs the device's emulator in-process on
// loopback instead of a robot (HOST is ignored): the loopback runs of the
// driver documentation, and the tool's tests.
//
// Exit status: 0 ok, 1 usage, 2 cannot connect, 3 rejected (nak, start-up
// refused, or no COMMANDING_ACTIVE), 4 link lost (or any other stop while
// streaming).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "sidestep/boards/cli.hpp"
#include "kuka_fri/emulator/emulator.hpp"
#include "kuka_kst/emulator/emulator.hpp"
#include "sidestep/boards/robot_limits.hpp"
#include "sidestep/core/robot_model.hpp"
#include "sidestep/hal/joint_target.hpp"
#include "sidestep/hal/link_start.hpp"
#include "sidestep/core/shaping.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/rt_thread.hpp"
#include "sidestep/hal/spsc_ring.hpp"
#include "sidestep/hal/udp.hpp"

using namespace sidestep;

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Options {
  std::string host;
  std::uint16_t port = 0;
  std::string link;
  bool read = false, json = false, emulate = false;
  std::vector<double> jog;  // joint (1-7), degrees
  double speed_deg_s = 5;
  int count = 50;
  double rate_hz = 25;
  std::string framing = "bare";
  int emulate_window = 32;  // the FRI emulator's quality window (answers)
};

/// SCHED_FIFO for the calling thread where the system allows it (a cell's
/// loop runs so; as an ordinary user the tool runs on without it).
bool try_realtime() {
  hal::RtConfig rt;
  rt.cpu = -1;
  rt.priority = 60;
  rt.lock_memory = false;
  return hal::make_current_thread_rt(rt).ok();
}

/// The jog as joint speeds, like every other command: out to home + dq and
/// back, each leg at most `speed` and on its braking curve, shaped by the
/// core's shaper with the model's acceleration and jerk bounds (a start
/// and a reversal ramp, never a step), and turned into position targets by
/// the seam's integrator over the robot's own period (never the host's wall
/// time: a late wake-up makes no longer step). A new command epoch (an
/// entry into commanding) restarts it from the measured position and rest.
class Jog {
 public:
  Jog(const RobotModel<double, 7>& m, int joint, double dq_rad, double speed_radps, const std::array<double, 7>& home)
      : j_(static_cast<std::size_t>(joint - 1)), speed_(speed_radps), home_(home) {
    bounds_.qd_max_radps = m.qd_max_radps;
    bounds_.qdd_max_radps2 = m.qdd_max_radps2;
    bounds_.qddd_max_radps3 = m.qddd_max_radps3;
    goal_ = home_[j_] + dq_rad;
    brake_radps2_ = 0.5 * m.qdd_max_radps2[static_cast<int>(j_)];
  }
  /// The command for the cycle of `st` over `period_ns`; false: nothing to send.
  bool next(const hal::RobotState<7>& st, std::int64_t period_ns, hal::JointCommand<7>& out) {
    if (period_ns <= 0 || st.command_epoch == 0) return false;
    if (st.command_epoch != integrate_.epoch()) shaper_ = {};  // from rest, at the measured speeds
    const double at = st.command_epoch != integrate_.epoch() ? st.q_rad[j_] : st.q_cmd_rad[j_];
    const double e = goal_ - at;
    const double v = std::min({speed_, std::sqrt(2 * brake_radps2_ * std::fabs(e)), 4.0 * std::fabs(e)});
    VecN<double, 7> want = VecN<double, 7>::Zero();
    want[static_cast<int>(j_)] = e >= 0 ? v : -v;
    const VecN<double, 7> measured = Eigen::Map<const VecN<double, 7>>(st.qd_radps.data());
    (void)shape_command(bounds_, static_cast<double>(period_ns) * 1e-9, want, measured, shaper_);
    std::array<double, 7> qd{};
    for (int i = 0; i < 7; ++i) qd[static_cast<std::size_t>(i)] = shaper_.qd_radps[i];
    const bool at_rest = std::fabs(qd[j_]) < 1e-4;
    if (std::fabs(e) < 2e-5 && at_rest) {
      if (goal_ != home_[j_]) {
        goal_ = home_[j_];  // out: now back
      } else {
        done_ = true;
      }
    }
    return integrate_.next(st, qd, period_ns, out) != hal::JointTargetIntegrator<7>::Step::refused;
  }
  [[nodiscard]] bool done() const { return done_; }

 private:
  std::size_t j_;
  double speed_, goal_ = 0, brake_radps2_ = 1;
  std::array<double, 7> home_;
  MotionBounds<double, 7> bounds_;
  ShaperState<double, 7> shaper_;
  hal::JointTargetIntegrator<7> integrate_;
  bool done_ = false;
};

struct Timing {
  std::vector<double> samples_ms;
  void add(std::int64_t ns) { samples_ms.push_back(static_cast<double>(ns) * 1e-6); }
  double pct(double p) {
    if (samples_ms.empty()) return 0;
    std::vector<double> v = samples_ms;
    const auto k = static_cast<std::size_t>(
        std::clamp(p * static_cast<double>(v.size() - 1), 0.0, static_cast<double>(v.size() - 1)));
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  }
  double max() const { return samples_ms.empty() ? 0 : *std::max_element(samples_ms.begin(), samples_ms.end()); }
};

/// One cycle's line, as the streaming loop hands it to the printer.
struct Line {
  double t = 0;
  const char* state = "";  // a static string (to_string of a state)
  std::array<double, 7> q{};
  int quality = -1;
  long long sequence = 0;
};

void print_line(const Options& o, double t, const char* state, const std::array<double, 7>& q, int quality,
                long long sequence);

/// The streaming loop never writes to stdout itself (a write to a pipe or a
/// terminal can block for milliseconds, longer than an FRI period): it puts
/// each line into hal's SPSC ring (full: the line is dropped and counted),
/// and a printer thread writes them.
class LinePrinter {
 public:
  explicit LinePrinter(const Options& o) : o_(o), thread_([this] { drain(); }) {}
  ~LinePrinter() { finish(); }
  void push(const Line& l) noexcept { (void)ring_.push(l); }
  void finish() {
    if (!thread_.joinable()) return;
    done_ = true;
    thread_.join();
    if (ring_.dropped() > 0) {
      std::fprintf(stderr, "sidestep-robot: %llu lines not printed (output too slow)\n",
                   static_cast<unsigned long long>(ring_.dropped()));
    }
  }

 private:
  void drain() {
    Line l;
    for (;;) {
      const bool last = done_.load(std::memory_order_acquire);
      while (ring_.pop(l)) print_line(o_, l.t, l.state, l.q, l.quality, l.sequence);
      if (last) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  const Options& o_;
  hal::SpscRing<Line, 8192> ring_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

void print_line(const Options& o, double t, const char* state, const std::array<double, 7>& q, int quality,
                long long sequence) {
  if (o.json) {
    nlohmann::json j = {{"t_s", t}, {"state", state}, {"q_rad", q}};
    if (quality >= 0) {
      j["quality"] = quality;
      j["sequence"] = sequence;
    }
    cli::write_json_line(stdout, j);
  } else {
    std::printf("%8.3f s  %-12s q [rad]", t, state);
    for (const double v : q) std::printf(" %+.5f", v);
    if (quality >= 0) std::printf("  quality %d  seq %lld", quality, sequence);
    std::printf("\n");
  }
}

void print_summary(const Options& o, unsigned long long sent, unsigned long long acked, unsigned long long lost,
                   Timing& rt, long long allocs, const char* stop) {
  if (o.json) {
    const nlohmann::json j = {{"summary",
                               {{"link", o.link},
                                {"commands_sent", sent},
                                {"acknowledged", acked},
                                {"lost", lost},
                                {"round_trip_p50_ms", rt.pct(0.5)},
                                {"round_trip_p99_ms", rt.pct(0.99)},
                                {"round_trip_max_ms", rt.max()},
                                {"allocations_while_streaming", allocs},
                                {"stop_reason", stop}}}};
    cli::write_json_line(stdout, j);
  } else {
    std::fprintf(stderr,
                 "sidestep-robot: %s: %llu commands sent, %llu acknowledged, %llu lost; %s p50 %.3f ms, p99 %.3f ms, "
                 "max %.3f ms; %lld allocations while streaming; stop: %s\n",
                 o.link.c_str(), sent, acked, lost, o.link == "kst" ? "round trip" : "receive to send", rt.pct(0.5),
                 rt.pct(0.99), rt.max(), allocs, stop);
  }
}

/// Refuses a jog beyond 10 degrees or within 5 degrees of a limit. "" if fine.
std::string check_jog(const Options& o, const drivers::JointLimits<7>& lim, const std::array<double, 7>& q) {
  if (o.jog.empty()) return "";
  const int j = static_cast<int>(o.jog[0]);
  if (j < 1 || j > 7 || o.jog[0] != j) return "--jog: the joint is 1 to 7";
  if (std::fabs(o.jog[1]) > 10) return "--jog: at most 10 degrees";
  if (!(o.speed_deg_s > 0 && o.speed_deg_s <= 20)) return "--speed: 0 to 20 deg/s";
  const auto k = static_cast<std::size_t>(j - 1);
  const double to = q[k] + o.jog[1] * kDeg;
  if (to > lim.q_max_rad[k] - 5 * kDeg || to < lim.q_min_rad[k] + 5 * kDeg) return "--jog: too near a limit";
  return "";
}

/// The seam's start-up (hal::start_link) on the real clock, up to 10 s; a
/// SIGINT or SIGTERM ends it. On the first commanding cycle the robot is
/// answered with a hold (its own commanded position) and `st` holds the
/// measured state the motion starts from. -1 when commanding, otherwise the
/// exit code, after saying why.
int bring_up(hal::RobotLink<7>& link, const char* peer, std::int64_t cycle_timeout_ns, hal::RobotState<7>& st) {
  hal::LinkStartLimits lim;
  lim.cycle_timeout_ns = cycle_timeout_ns;
  const hal::LinkStart s =
      hal::start_link(link, hal::monotonic_clock(), lim, [](const hal::LinkStart&) { return !cli::stop_requested(); });
  switch (s.result) {
    case hal::LinkStartResult::commanding: {
      (void)link.read_state(st);
      hal::JointCommand<7> hold;
      hold.q_rad = st.q_cmd_rad;
      hold.epoch = st.command_epoch;
      (void)link.send(hold);
      return -1;
    }
    case hal::LinkStartResult::cannot_start:
      std::fprintf(stderr, "sidestep-robot: cannot start the link to %s: %s\n", peer, link.last_error());
      return cli::code(link.link_stop() == hal::LinkStop::bad_config ? cli::Exit::usage : cli::Exit::cannot_connect);
    case hal::LinkStartResult::no_cycle:
      std::fprintf(stderr, "sidestep-robot: %s: no cycle within 10 s (FRI: no monitoring message)\n", peer);
      return cli::code(cli::Exit::cannot_connect);
    case hal::LinkStartResult::not_commanding:
      std::fprintf(stderr, "sidestep-robot: %s: not commanding within 10 s (FRI: no COMMANDING_ACTIVE)\n", peer);
      return cli::code(cli::Exit::refused);
    case hal::LinkStartResult::stopped:
      std::fprintf(stderr, "sidestep-robot: %s: start-up refused: %s\n", peer, link.last_error());
      return cli::code(link.link_stop() == hal::LinkStop::connect_failed ? cli::Exit::cannot_connect
                                                                         : cli::Exit::refused);
    case hal::LinkStartResult::interrupted:
      std::fprintf(stderr, "sidestep-robot: %s: start-up interrupted\n", peer);
      return cli::code(cli::Exit::ok);
  }
  return cli::code(cli::Exit::refused);
}

int run_kst(const Options& o, const RobotModel<double, 7>& model, const drivers::JointLimits<7>& lim) {
  std::unique_ptr<drivers::kuka_kst::Server> emulator;
  std::atomic<bool> stop_emulator{false};
  std::thread emulator_thread;
  std::string host = o.host;
  std::uint16_t port = o.port ? o.port : drivers::kuka_kst::kDefaultPort;
  if (o.emulate) {
    drivers::kuka_kst::ServerConfig sc;
    sc.limits = lim;
    sc.q0_rad = {0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0};
    emulator = std::make_unique<drivers::kuka_kst::Server>(sc, hal::monotonic_clock());
    if (!emulator->listen()) return cli::code(cli::Exit::cannot_connect);
    host = "127.0.0.1";
    port = emulator->port();
    emulator_thread = std::thread([&] {
      (void)try_realtime();
      emulator->run(24LL * 3600 * 1'000'000'000, stop_emulator);
    });
  }
  const auto finish = [&](int rc) {
    stop_emulator = true;
    if (emulator_thread.joinable()) emulator_thread.join();
    return rc;
  };
  hal::TcpClient tcp(hal::monotonic_clock());
  tcp.set_target(host.c_str(), port);
  drivers::kuka_kst::SessionConfig cfg;
  cfg.limits = lim;
  cfg.period_ns = std::llround(1e9 / o.rate_hz);
  drivers::kuka_kst::Session s(cfg, tcp, hal::monotonic_clock());
  const std::string peer = host + ":" + std::to_string(port);
  hal::RobotState<7> st;
  if (const int rc = bring_up(s, peer.c_str(), 2 * cfg.period_ns, st); rc >= 0) return finish(rc);
  const std::uint64_t targets0 = s.session_stats().targets_sent;
  const std::array<double, 7> home = st.q_rad;
  if (const std::string e = check_jog(o, lim, home); !e.empty()) {
    std::fprintf(stderr, "sidestep-robot: %s\n", e.c_str());
    s.stop();
    for (int i = 0; i < 100 && s.session_state() == drivers::kuka_kst::State::stopping; ++i) (void)s.poll(10 * kMs);
    return finish(cli::code(cli::Exit::usage));
  }
  Timing rt;
  rt.samples_ms.reserve(static_cast<std::size_t>(o.count) + 1000);
  LinePrinter printer(o);
  const std::int64_t t0 = hal::monotonic_clock().now_ns();
  long long allocs = 0;
  int rc = 0;
  std::unique_ptr<Jog> jog;
  if (!o.jog.empty())
    jog = std::make_unique<Jog>(model, static_cast<int>(o.jog[0]), o.jog[1] * kDeg, o.speed_deg_s * kDeg, home);
  std::uint64_t measurements = s.session_stats().measurements;
  // The host clocks KST: the seam's wait_cycle sleeps to the next period and
  // takes the replies meanwhile. With a jog, the run lasts until it is done.
  for (int k = 0; (k < o.count || (jog && !jog->done())) && !cli::stop_requested(); ++k) {
    hal::alloc_count_start();
    const hal::CycleStatus cs = s.wait_cycle(2 * cfg.period_ns);
    const double t = static_cast<double>(hal::monotonic_clock().now_ns() - t0) * 1e-9;
    if (cs == hal::CycleStatus::stopped) {
      allocs += hal::alloc_count_stop();
      rc = s.stop_reason() == drivers::kuka_kst::StopReason::nak ? cli::code(cli::Exit::refused)
                                                                 : cli::code(cli::Exit::lost);
      break;
    }
    if (s.session_stats().measurements != measurements) {
      measurements = s.session_stats().measurements;
      rt.add(s.session_stats().last_round_trip_ns);
    }
    (void)s.read_state(st);
    hal::JointCommand<7> c;
    c.q_rad = st.q_cmd_rad;  // --read: hold the last target
    c.epoch = st.command_epoch;
    if (jog) (void)jog->next(st, s.period_ns(), c);
    (void)s.send(c);
    allocs += hal::alloc_count_stop();
    if (s.stop_reason() != drivers::kuka_kst::StopReason::none) {
      rc = s.stop_reason() == drivers::kuka_kst::StopReason::nak ? cli::code(cli::Exit::refused)
                                                                 : cli::code(cli::Exit::lost);
      break;
    }
    printer.push({t, to_string(s.session_state()), st.q_rad, -1, 0});
  }
  (void)s.wait_cycle(2 * cfg.period_ns);  // the last reply
  printer.finish();
  const auto& ss = s.session_stats();
  const char* reason = to_string(s.stop_reason());
  if (rc == 0) s.stop();
  for (int i = 0; i < 200 && s.session_state() == drivers::kuka_kst::State::stopping; ++i) (void)s.poll(10 * kMs);
  // Sent: the targets while streaming (not the start-up's hold). Lost: every
  // target without its reply (the first measurement is the start-up's).
  const unsigned long long sent = ss.targets_sent - targets0;
  const unsigned long long lost = ss.targets_sent - (ss.measurements - 1);
  print_summary(o, sent, sent >= lost ? sent - lost : 0, lost, rt, allocs, reason);
  return finish(rc);
}

int run_fri(const Options& o, const RobotModel<double, 7>& model, const drivers::JointLimits<7>& lim) {
  const drivers::kuka_fri::Framing framing =
      o.framing == "crc32" ? drivers::kuka_fri::Framing::crc32 : drivers::kuka_fri::Framing::bare;
  hal::UdpLink udp(hal::monotonic_clock());
  hal::UdpConfig uc;
  uc.local_port = o.port ? o.port : drivers::kuka_fri::kDefaultPort;
  uc.peer_address = o.host.c_str();
  std::unique_ptr<hal::UdpLink> robot_udp;
  std::unique_ptr<drivers::kuka_fri::Controller> emulator;
  std::atomic<bool> stop_emulator{false};
  std::thread emulator_thread;
  if (o.emulate) {
    uc.local_address = uc.peer_address = "127.0.0.1";
    uc.local_port = 0;
  }
  if (!udp.open(uc).ok()) {
    std::fprintf(stderr, "sidestep-robot: cannot bind UDP %s:%u\n", uc.local_address, uc.local_port);
    return cli::code(cli::Exit::cannot_connect);
  }
  if (o.emulate) {
    robot_udp = std::make_unique<hal::UdpLink>(hal::monotonic_clock());
    hal::UdpConfig rc;
    rc.local_address = rc.peer_address = "127.0.0.1";
    rc.peer_port = udp.local_port();
    if (!robot_udp->open(rc).ok()) return cli::code(cli::Exit::cannot_connect);
    drivers::kuka_fri::ControllerConfig cc;
    cc.framing = framing;
    cc.send_period_ms = static_cast<std::uint32_t>(std::lround(1000.0 / o.rate_hz));
    cc.limits = lim;
    cc.q0_rad = {0.0, 0.35, 0.0, -1.22, 0.0, 1.57, 0.0};
    cc.quality_window = o.emulate_window;
    emulator = std::make_unique<drivers::kuka_fri::Controller>(cc, *robot_udp, hal::monotonic_clock());
  }
  const auto finish = [&](int rc) {
    stop_emulator = true;
    if (emulator_thread.joinable()) emulator_thread.join();
    return rc;
  };
  drivers::kuka_fri::ClientConfig kc;
  kc.limits = lim;
  kc.framing = framing;
  drivers::kuka_fri::Client c(kc, udp, hal::monotonic_clock());
  // The emulated controller sends from now on; the client takes its
  // messages once the start-up waits for them.
  if (emulator) {
    emulator_thread = std::thread([&] {
      (void)try_realtime();
      emulator->run(24LL * 3600 * 1'000'000'000, stop_emulator);
    });
  }
  // Until COMMANDING_ACTIVE (the robot application starts the overlay); its
  // first message is answered with a hold where the robot is.
  hal::RobotState<7> st;
  if (const int rc = bring_up(c, o.host.c_str(), 100 * kMs, st); rc >= 0) return finish(rc);
  const std::array<double, 7> home = st.q_rad;
  if (const std::string e = check_jog(o, lim, home); !e.empty()) {
    std::fprintf(stderr, "sidestep-robot: %s\n", e.c_str());
    return finish(cli::code(cli::Exit::usage));
  }
  // The emulator's counters before streaming (read across threads: an
  // estimate until the thread is joined; the final figures are read after).
  const unsigned long long emulator_lost0 = emulator ? emulator->stats().missed + emulator->stats().late_answers : 0;
  Timing rt;
  rt.samples_ms.reserve(static_cast<std::size_t>(o.count) + 1000);
  LinePrinter printer(o);
  long long allocs = 0;
  int rc = 0;
  const std::uint64_t commanded0 = c.client_stats().commanded, gaps0 = c.client_stats().sequence_gaps;
  const std::int64_t t0 = hal::monotonic_clock().now_ns();
  std::unique_ptr<Jog> jog;
  if (!o.jog.empty())
    jog = std::make_unique<Jog>(model, static_cast<int>(o.jog[0]), o.jog[1] * kDeg, o.speed_deg_s * kDeg, home);
  int printed = 0;
  // The robot clocks FRI: each cycle is its monitoring message.
  while ((printed < o.count || (jog && !jog->done())) && !cli::stop_requested()) {
    hal::alloc_count_start();
    const hal::CycleStatus cs = c.wait_cycle(50 * kMs);
    if (cs == hal::CycleStatus::cycle && c.answer_pending()) {
      (void)c.read_state(st);
      const double t = static_cast<double>(hal::monotonic_clock().now_ns() - t0) * 1e-9;
      hal::JointCommand<7> cmd;
      cmd.q_rad = st.q_cmd_rad;  // --read: hold the robot's commanded position
      cmd.epoch = st.command_epoch;
      if (jog) (void)jog->next(st, c.period_ns(), cmd);
      (void)c.send(cmd);
      allocs += hal::alloc_count_stop();
      rt.add(c.client_stats().last_turnaround_ns);
      printer.push({t, drivers::kuka_fri::to_string(c.session_state()), st.q_rad, static_cast<int>(c.quality()),
                    static_cast<long long>(c.last_monitoring().sequence)});
      ++printed;
    } else {
      allocs += hal::alloc_count_stop();
    }
    if (c.stop_reason() != drivers::kuka_fri::StopReason::none) {
      rc = cli::code(cli::Exit::lost);
      break;
    }
  }
  // Sent: the answers with joint positions while streaming. Acknowledged:
  // FRI has no acknowledge; with --emulate, the answers the controller took
  // in time; on a robot, the monitoring messages that followed without a
  // gap. Lost: answers the controller missed or got late (--emulate), or
  // monitoring messages missed by their counters.
  printer.finish();
  const auto& cs = c.client_stats();
  const unsigned long long sent = cs.commanded - commanded0;
  stop_emulator = true;
  if (emulator_thread.joinable()) emulator_thread.join();
  unsigned long long lost = cs.sequence_gaps - gaps0;
  if (emulator) lost = emulator->stats().missed + emulator->stats().late_answers - emulator_lost0;
  print_summary(o, sent, sent >= lost ? sent - lost : 0, lost, rt, allocs, to_string(c.stop_reason()));
  if (emulator) {
    // The round trip as the controller sees it: message sent to answer received.
    const nlohmann::json j = {
        {"emulator",
         {{"round_trip_p50_ms", 1e-6 * static_cast<double>(emulator->round_trip_percentile_ns(0.5))},
          {"round_trip_p99_ms", 1e-6 * static_cast<double>(emulator->round_trip_percentile_ns(0.99))},
          {"round_trip_max_ms", 1e-6 * static_cast<double>(emulator->stats().max_round_trip_ns)},
          {"monitoring_sent", emulator->stats().sent},
          {"woke_late", emulator->stats().overruns},
          {"session_drops", emulator->stats().drops}}}};
    cli::write_json_line(o.json ? stdout : stderr, j);
  }
  return finish(rc);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-robot: check the robot link (KUKA DirectServo or FRI)"};
  Options o;
  std::string target;
  app.add_option("target", target, "HOST[:PORT] of the robot controller")->required();
  app.add_option("--link", o.link, "kst (Sunrise Toolbox DirectServo, TCP) or fri (FRI, UDP)")
      ->required()
      ->check(CLI::IsMember({"kst", "fri"}));
  app.add_flag("--read", o.read, "print the measured joint positions and the link state (the default)");
  app.add_option("--jog", o.jog, "JOINT DEG: move one joint (1-7) by DEG (at most 10) and back")->expected(2);
  app.add_option("--speed", o.speed_deg_s, "jog speed, deg/s")->capture_default_str();
  app.add_option("--count", o.count, "cycles to print")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_flag("--json", o.json, "one JSON object per line");
  app.add_option("--rate", o.rate_hz, "KST: the streaming rate, Hz; with --emulate and FRI: 1000 / send period")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--framing", o.framing, "FRI: bare (1.x-2.5) or crc32 (2.7)")
      ->check(CLI::IsMember({"bare", "crc32"}))
      ->capture_default_str();
  app.add_flag("--emulate", o.emulate, "talk to the device emulator on loopback instead of a robot");
  app.add_option("--emulate-window", o.emulate_window,
                 "FRI --emulate: answers over which the emulator rates the quality (GOOD: at most 10 % missed)")
      ->capture_default_str()
      ->check(CLI::Range(1, drivers::kuka_fri::kMaxQualityWindow));
  if (const auto rc = cli::parse(app, argc, argv)) return *rc;
  std::string bad;
  const auto hp = cli::parse_host_port(target, 0, bad);  // 0: the link's default port
  if (!hp) {
    std::fprintf(stderr, "sidestep-robot: %s\n", bad.c_str());
    return cli::code(cli::Exit::usage);
  }
  o.host = hp->host;
  o.port = hp->port;
  if (!o.jog.empty() && (std::fabs(o.jog[1]) > 10 || o.jog[0] < 1 || o.jog[0] > 7)) {
    std::fprintf(stderr, "sidestep-robot: --jog JOINT DEG: joint 1-7, at most 10 degrees\n");
    return cli::code(cli::Exit::usage);
  }
  if (o.link == "kst" && o.rate_hz > 100) {
    std::fprintf(stderr, "sidestep-robot: KST streams at 1 to 100 Hz\n");
    return cli::code(cli::Exit::usage);
  }
  if (!try_realtime()) std::fprintf(stderr, "sidestep-robot: no SCHED_FIFO (not permitted): timing is best effort\n");
  cli::install_stop_signals();
  const auto model = make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none);
  const auto lim = boards::joint_limits_of(model);
  return o.link == "kst" ? run_kst(o, model, lim) : run_fri(o, model, lim);
}
