// sidestep-rt-timing: worst-case timing of the cell step (CellController::step:
// the person policy, the law, the supervisor and the shaper), in the spirit
// of cyclictest. An RT thread (SCHED_FIFO, mlockall, pinned) runs the full
// cell step at a fixed period on hal::PeriodicLoop (absolute deadlines); a load thread
// thrashes memory on another CPU; cyclictest runs at the same time on the RT
// CPU, one priority lower, as the platform's baseline. Reports histograms of
// wake-up latency and of compute time (min, p50, p99, p99.9, max).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <fcntl.h>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <vector>

#include "sidestep/boards/cli.hpp"
#include "sidestep/core/sidestep.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/periodic_loop.hpp"
#include "sidestep/hal/rt_thread.hpp"

extern char** environ;

namespace {

/// Fixed-size histogram (static storage; nothing allocates in the RT loop).
class Histogram {
 public:
  static constexpr int kBins = 20000;
  explicit Histogram(std::int64_t bin_ns) : bin_ns_(bin_ns) {}
  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    const std::int64_t b = ns / bin_ns_;
    if (b < kBins)
      ++bins_[b];
    else
      ++overflow_;
    ++count_;
    min_ = std::min(min_, ns);
    max_ = std::max(max_, ns);
  }
  /// Upper edge of the bin holding the p-quantile (ns); max if it overflowed.
  [[nodiscard]] std::int64_t quantile_ns(double p) const noexcept {
    const auto target = static_cast<std::uint64_t>(std::ceil(p * double(count_)));
    std::uint64_t acc = 0;
    for (int b = 0; b < kBins; ++b) {
      acc += bins_[b];
      if (acc >= target && acc > 0) return std::min<std::int64_t>((b + 1) * bin_ns_, max_);
    }
    return max_;
  }
  [[nodiscard]] nlohmann::json summary_us() const {
    auto us = [](std::int64_t ns) { return double(ns) / 1000.0; };
    return {{"count", count_},
            {"min", us(min_)},
            {"p50", us(quantile_ns(0.5))},
            {"p99", us(quantile_ns(0.99))},
            {"p99_9", us(quantile_ns(0.999))},
            {"max", us(max_)},
            {"overflow", overflow_},
            {"bin_us", us(bin_ns_)}};
  }
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }

 private:
  std::int64_t bin_ns_;
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t overflow_ = 0, count_ = 0;
  std::int64_t min_ = INT64_MAX, max_ = 0;
};

Histogram g_latency(1000);  // 1 us bins up to 20 ms
Histogram g_compute(100);   // 100 ns bins up to 2 ms

struct RtOutcome {
  sidestep::hal::RtResult rt;
  bool counter_works = false;  ///< the allocation counter saw a deliberate allocation
  std::int64_t allocations = 0;
  std::int64_t cycles = 0;
  std::int64_t missed_periods = 0;
  std::int64_t step_errors = 0;
  bool bookkeeping_ok = false;
};

/// The cell of the measured step: iiwa 7 on a back-and-forth path (16
/// segments of 0.3 m at 0.15 m/s, avoidance on), the five-capsule human
/// reaching towards the TCP, the hand moving back and forth so that every
/// branch of the law runs. The whole cell step is timed: the person policy,
/// the goal point, the law, the supervisor and the shaper
/// (CellController::step), as a cell runs it.
struct Cell {
  sidestep::RobotModel<double, 7> model =
      sidestep::make_iiwa<double>(sidestep::IiwaVariant::lbr_iiwa_7_r800, sidestep::IiwaFlange::media_flange_electric,
                                  sidestep::Frame<double>::translation({0, 0, 0.10}));
  std::unique_ptr<sidestep::CellController<double, 7, 16>> cell =
      std::make_unique<sidestep::CellController<double, 7, 16>>();  // built once, before the loop
  sidestep::ObstacleSet<double> obstacles{};
  sidestep::CellInput<double, 7> in{};
  sidestep::CellOutput<double, 7> out{};
  sidestep::HumanSkeleton<double> pose{}, vel{};
  Eigen::Vector3d tcp0;
  bool ready = false;

  explicit Cell(std::int64_t dt_ns) {
    in.q_rad << -0.3, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0;
    in.dt_ns = dt_ns;
    sidestep::KinematicsData<double, 7> kin;
    sidestep::forward_kinematics(model.chain, in.q_rad, kin);
    tcp0 = kin.tcp.p;
    using V = Eigen::Vector3d;
    sidestep::Path<double, 16> path;
    for (int i = 0; i < 16; ++i) {
      const V a = tcp0 + V(0, i % 2 == 0 ? 0.0 : 0.3, 0), b = tcp0 + V(0, i % 2 == 0 ? 0.3 : 0.0, 0);
      if (path.push({a, b, 0.15, true}) != sidestep::PathStatus::ok) return;
    }
    ready = cell->make(model, sidestep::AvoidanceParams<double>{}, sidestep::CellConfig<double>{}, path).ok();
    const V base(1.0, 0, 0);
    pose.torso_bottom = base + V(0, 0, 0.9);
    pose.head_top = base + V(0, 0, 1.65);
    pose.shoulder = {V(base + V(0, 0.2, 1.45)), V(base + V(0, -0.2, 1.45))};
    pose.elbow = {V(base + V(0, 0.25, 1.15)), V(base + V(-0.25, -0.2, 1.3))};
    pose.hand = {V(base + V(0, 0.25, 0.9)), V(base + V(-0.5, -0.2, 1.2))};
  }
  /// One cycle at time t_ns: the right hand oscillates 0.25 m at 0.5 Hz.
  sidestep::StepStatus step(std::int64_t t_ns) noexcept {
    if (!ready) return sidestep::StepStatus::invalid_model;
    const double t = double(t_ns) * 1e-9;
    const double phase = 3.14159265358979 * t;
    sidestep::HumanSkeleton<double> p = pose;
    p.hand[1] = Eigen::Vector3d(tcp0.x() + 0.2 + 0.25 * std::sin(phase), tcp0.y(), tcp0.z());
    vel.hand[1] = Eigen::Vector3d(0.25 * 3.14159265358979 * std::cos(phase), 0, 0);
    (void)sidestep::human_capsules(p, vel, sidestep::HumanDimensions<double>{}, obstacles);
    in.t_ns = t_ns;
    in.report = sidestep::SensorReport::people;
    const auto st = cell->step(in, obstacles, out);
    in.q_rad += out.qd_cmd * sidestep::seconds<double>(in.dt_ns);
    in.qd_radps = out.qd_cmd;
    return st;
  }
};

void rt_loop(const sidestep::hal::RtConfig& cfg, std::int64_t period_ns, std::int64_t cycles, RtOutcome& o) {
  o.rt = sidestep::hal::make_current_thread_rt(cfg);
  // The zero below proves nothing unless the counter can see an allocation.
  sidestep::hal::alloc_count_start();
  {
    int* probe = new (std::nothrow) int(1);
    asm volatile("" : : "g"(probe) : "memory");  // must not be optimised away
    delete probe;
  }
  o.counter_works = sidestep::hal::alloc_count_stop() >= 1;
  Cell cell(period_ns);
  (void)cell.step(0);  // warm up caches and the state before measuring
  const sidestep::hal::MonotonicClock clock;
  // hal's loop: absolute deadlines t0 + k period; an overrun skips the
  // whole periods it passed (counted), never a burst of catch-up cycles.
  sidestep::hal::PeriodicLoop loop(clock, sidestep::hal::LoopConfig{period_ns, period_ns});
  const std::int64_t t0 = clock.now_ns() + 10 * period_ns;
  if (!loop.start(t0 - period_ns)) return;
  std::int64_t last_deadline = t0;
  sidestep::hal::alloc_count_start();
  for (std::int64_t k = 0; k < cycles; ++k) {
    const sidestep::hal::Tick tick = loop.wait();
    g_latency.add(tick.lateness_ns);
    if (cell.step(tick.deadline_ns - t0) != sidestep::StepStatus::ok) ++o.step_errors;
    const std::int64_t done = clock.now_ns();
    g_compute.add(done - tick.woke_ns);
    ++o.cycles;
    o.missed_periods += static_cast<std::int64_t>(tick.skipped);
    last_deadline = tick.deadline_ns;
  }
  o.allocations = sidestep::hal::alloc_count_stop();
  // Every period is either a measured cycle or a skipped one, exactly.
  o.bookkeeping_ok = (last_deadline - t0) == (o.cycles - 1 + o.missed_periods) * period_ns &&
                     std::int64_t(g_latency.count()) == o.cycles && std::int64_t(g_compute.count()) == o.cycles &&
                     std::int64_t(loop.stats().skipped_periods) == o.missed_periods;
}

void load_loop(int cpu, std::atomic<bool>& stop, std::vector<char>& a, std::vector<char>& b) {
  if (cpu >= 0) (void)sidestep::hal::pin_current_thread(cpu);
  while (!stop.load(std::memory_order_relaxed)) {
    std::memcpy(b.data(), a.data(), a.size());
    std::swap(a, b);
  }
}

/// Parses `cyclictest -q -h N` output: histogram lines, then "# Min/Avg/Max".
nlohmann::json parse_cyclictest(const std::string& path) {
  std::ifstream f(path);
  std::vector<std::pair<long, long>> hist;
  long min_us = -1, max_us = -1, overflow = 0, total = 0;
  std::string line;
  while (std::getline(f, line)) {
    long bucket = 0, count = 0;
    if (std::sscanf(line.c_str(), "%ld %ld", &bucket, &count) == 2 && !line.empty() && line[0] != '#') {
      hist.emplace_back(bucket, count);
      total += count;
    } else if (line.rfind("# Min Latencies:", 0) == 0) {
      min_us = std::strtol(line.c_str() + 16, nullptr, 10);
    } else if (line.rfind("# Max Latencies:", 0) == 0) {
      max_us = std::strtol(line.c_str() + 16, nullptr, 10);
    } else if (line.rfind("# Histogram Overflows:", 0) == 0) {
      overflow = std::strtol(line.c_str() + 22, nullptr, 10);
    }
  }
  if (total == 0) return {{"ran", false}};
  auto q = [&](double p) {
    const long target = long(std::ceil(p * double(total + overflow)));
    long acc = 0;
    for (auto [b, c] : hist) {
      acc += c;
      if (acc >= target) return double(b + 1);
    }
    return double(max_us);
  };
  return {{"ran", true},       {"count", total + overflow}, {"min", double(min_us)}, {"p50", q(0.5)}, {"p99", q(0.99)},
          {"p99_9", q(0.999)}, {"max", double(max_us)},     {"overflow", overflow},  {"bin_us", 1.0}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sidestep-rt-timing: worst-case timing of the sidestep cell step"};
  double seconds = 20;
  int period_us = 1000, cpu = 1, load_cpu = 0, priority = 80;
  std::string json_path, cyclictest = "cyclictest";
  bool no_load = false, no_cyclictest = false, check = false;
  app.add_option("--seconds", seconds, "measured duration (s)")->check(CLI::PositiveNumber);
  app.add_option("--period-us", period_us, "control period (us)")->check(CLI::Range(100, 100000));
  app.add_option("--cpu", cpu, "CPU of the RT thread");
  app.add_option("--load-cpu", load_cpu, "CPU of the load thread");
  app.add_option("--priority", priority, "SCHED_FIFO priority of the RT thread")->check(CLI::Range(1, 99));
  app.add_option("--json", json_path, "write the results as JSON to this file");
  app.add_option("--cyclictest", cyclictest, "cyclictest binary (rt-tests)");
  app.add_flag("--no-load", no_load, "do not run the load thread");
  app.add_flag("--no-cyclictest", no_cyclictest, "do not run cyclictest");
  app.add_flag("--check", check,
               "exit 5 (failed) unless: zero allocations (counter verified), exact bookkeeping, no step error, compute "
               "p99 < period/10");
  if (const auto rc = sidestep::cli::parse(app, argc, argv)) return *rc;

  const std::int64_t period_ns = std::int64_t(period_us) * 1000;
  const auto cycles = static_cast<std::int64_t>(seconds * 1e6 / period_us);
  std::printf("sidestep-rt-timing: %" PRId64 " cycles at %d us, RT thread on CPU %d (SCHED_FIFO %d), load on %s\n",
              cycles, period_us, cpu, priority, no_load ? "none" : std::to_string(load_cpu).c_str());

  // cyclictest on the same CPU, one priority below, for the same duration.
  pid_t ct_pid = -1;
  const std::string ct_out = (json_path.empty() ? std::string("rt-timing") : json_path) + ".cyclictest.txt";
  if (!no_cyclictest) {
    std::vector<std::string> args = {cyclictest,
                                     "-m",
                                     "-q",
                                     "-t",
                                     "1",
                                     "-a",
                                     std::to_string(cpu),
                                     "-p",
                                     std::to_string(priority - 1),
                                     "-i",
                                     std::to_string(period_us),
                                     "-l",
                                     std::to_string(cycles),
                                     "-h",
                                     "20000"};
    std::vector<char*> cargs;
    cargs.reserve(args.size() + 1);
    for (auto& s : args) cargs.push_back(s.data());
    cargs.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, ct_out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (posix_spawnp(&ct_pid, cyclictest.c_str(), &fa, nullptr, cargs.data(), environ) != 0) {
      std::printf("warning: could not start %s; no baseline\n", cyclictest.c_str());
      ct_pid = -1;
    }
    posix_spawn_file_actions_destroy(&fa);
  }

  std::atomic<bool> stop{false};
  std::vector<char> buf_a(32 << 20, 1), buf_b(32 << 20, 2);
  std::thread load;
  if (!no_load) load = std::thread(load_loop, load_cpu, std::ref(stop), std::ref(buf_a), std::ref(buf_b));

  sidestep::hal::RtConfig cfg;
  cfg.cpu = cpu;
  cfg.priority = priority;
  RtOutcome o;
  std::thread rt(rt_loop, cfg, period_ns, cycles, std::ref(o));
  rt.join();
  stop = true;
  if (load.joinable()) load.join();
  nlohmann::json ct = {{"ran", false}};
  if (ct_pid > 0) {
    int status = 0;
    waitpid(ct_pid, &status, 0);
    ct = parse_cyclictest(ct_out);
  }

  if (!o.rt.ok()) {
    std::printf("warning: %s failed (%s): timings are not real-time\n", sidestep::hal::to_string(o.rt.failed),
                std::strerror(o.rt.error));
  }
  const nlohmann::json lat = g_latency.summary_us(), comp = g_compute.summary_us();
  auto row = [](const char* name, const nlohmann::json& j) {
    if (!j.value("ran", true)) {
      std::printf("  %-30s not run\n", name);
      return;
    }
    std::printf("  %-30s min %8.1f  p50 %8.1f  p99 %8.1f  p99.9 %8.1f  max %8.1f us\n", name, j["min"].get<double>(),
                j["p50"].get<double>(), j["p99"].get<double>(), j["p99_9"].get<double>(), j["max"].get<double>());
  };
  row("controller wake-up latency", lat);
  row("cyclictest latency (same CPU)", ct);
  row("cell step compute time", comp);
  std::printf("  cycles %" PRId64 ", missed periods %" PRId64 ", step errors %" PRId64
              ", allocations in the loop %" PRId64 ", bookkeeping %s\n",
              o.cycles, o.missed_periods, o.step_errors, o.allocations, o.bookkeeping_ok ? "exact" : "INCONSISTENT");

  if (!o.counter_works) std::printf("error: the allocation counter did not see a test allocation\n");
  const bool passed = o.counter_works && o.allocations == 0 && o.bookkeeping_ok && o.step_errors == 0 &&
                      comp["p99"].get<double>() < period_us / 10.0;
  if (!json_path.empty()) {
    nlohmann::json j = {
        {"config",
         {{"period_us", period_us},
          {"cycles", cycles},
          {"cpu", cpu},
          {"priority", priority},
          {"load_cpu", no_load ? -1 : load_cpu}}},
        {"rt", {{"ok", o.rt.ok()}, {"failed_step", sidestep::hal::to_string(o.rt.failed)}, {"errno", o.rt.error}}},
        {"controller",
         {{"wakeup_latency_us", lat},
          {"compute_us", comp},
          {"cycles", o.cycles},
          {"missed_periods", o.missed_periods},
          {"step_errors", o.step_errors},
          {"allocations", o.allocations},
          {"allocation_counter_verified", o.counter_works},
          {"bookkeeping_ok", o.bookkeeping_ok}}},
        {"cyclictest_latency_us", ct},
        {"check_passed", passed}};
    std::ofstream(json_path) << j.dump(2) << "\n";
    std::printf("sidestep-rt-timing: results in %s\n", json_path.c_str());
  }
  if (check) {
    std::printf("check: %s\n", passed ? "PASS" : "FAIL");
    return sidestep::cli::code(passed ? sidestep::cli::Exit::ok : sidestep::cli::Exit::failed);
  }
  return sidestep::cli::code(sidestep::cli::Exit::ok);
}
