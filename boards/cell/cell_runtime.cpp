#include "cell_runtime.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "sidestep/boards/cli.hpp"
#include "sidestep/boards/devices.hpp"
#include "sidestep/boards/person_sources.hpp"
#include "sidestep/boards/robot_limits.hpp"
#include "sidestep/boards/safety_gateway.hpp"
#include "sidestep/core/legs.hpp"
#include "sidestep/core/sidestep.hpp"
#include "sidestep/drivers/kuka_fri/client.hpp"
#include "sidestep/drivers/kuka_kst/session.hpp"
#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"
#include "sidestep/drivers/sick_tim/session.hpp"
#include "sidestep/drivers/technaid_can/session.hpp"
#include "sidestep/drivers/xsens_xbus/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/byte_stream.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/joint_target.hpp"
#include "sidestep/hal/link_start.hpp"
#include "sidestep/hal/mailbox.hpp"
#include "sidestep/hal/rt_thread.hpp"
#include "sidestep/hal/spsc_ring.hpp"
#include "sidestep/hal/udp.hpp"

namespace sidestep::cell {

namespace {

using boards::Device;
using boards::DeviceType;
constexpr std::int64_t kMs = 1'000'000;

// --- what the threads hand over -------------------------------------------

/// A person source's newest observation (its I/O thread to the RT thread).
struct PersonSnapshot {
  std::int64_t t_ns = 0;                        ///< when its scan was perceived (0: never)
  SensorReport report = SensorReport::no_data;  ///< the source's own report (the core's rule, classify)
  int dropped = 0;                              ///< tracks that did not fit
  std::int64_t sensor_stale_ns = 0;             ///< a worn sensor stale this long (BodyEstimate::stale_sensor_ns)
  ObstacleSet<double> obstacles{};
  PersonSnapshot() = default;
  PersonSnapshot(const PersonSnapshot&) = default;
  // Fixed-size members only: copying cannot throw (the mailbox's requirement).
  PersonSnapshot& operator=(const PersonSnapshot&) noexcept = default;
};

/// The laser track's base for a worn suit (the laser's I/O thread to the
/// suit's): the confirmed person nearest the robot base, robot base frame.
struct BaseSnapshot {
  std::int64_t t_ns = 0;           ///< the scan's time
  bool have = false;               ///< a fresh scan with a confirmed person
  int track = -1;                  ///< that person's track id (their body tag in the laser's observation)
  std::array<double, 2> p{}, v{};  ///< position (m), velocity (m/s)
};

/// One line of events.jsonl. `source` and `what` are static strings.
struct EventRecord {
  std::int64_t t_ns = 0;
  const char* source = "";
  const char* what = "";
  std::array<char, 120> detail{};
};

/// One row of trace.csv.
struct TraceRecord {
  std::int64_t t_ns = 0;
  std::array<double, 7> q{}, qd_cmd{};
  std::array<double, 3> ee{}, goal{};
  double d_min = 0, d_cr_eff = 0, override_ratio = 0, scale = 0, gamma = 0, ee_speed = 0;
  int segment = 0;
  bool goal_held = false;
  const char* mode = "";
  const char* report = "";
  const char* stop = "";
  std::int64_t step_ns = 0, turnaround_ns = 0;
};

/// The scene as the cell saw it in one cycle (capsules.csv, the replay's):
/// the robot's capsules and the obstacles the law was given.
struct SceneRecord {
  std::int64_t t_ns = 0;
  int n_robot = 0, n_people = 0;
  std::array<Capsule<double>, kMaxRobotCapsules> robot{};
  std::array<Capsule<double>, kMaxObstacles> people{};
  std::array<int, kMaxObstacles> body{};
  SceneRecord() = default;
  SceneRecord(const SceneRecord&) = default;
  // Fixed-size members only: copying cannot throw (the ring's requirement).
  SceneRecord& operator=(const SceneRecord&) noexcept = default;
};

template <typename T, std::size_t N>
using Ring = hal::SpscRing<T, N>;
using EventRing = Ring<EventRecord, 1024>;

void put_event(EventRing& ring, std::int64_t t_ns, const char* source, const char* what, const char* detail = "") {
  EventRecord e;
  e.t_ns = t_ns;
  e.source = source;
  e.what = what;
  std::snprintf(e.detail.data(), e.detail.size(), "%s", detail);
  (void)ring.push(e);
}

/// A latency histogram without allocation: 5 us bins up to 100 ms (a 25 Hz
/// cycle's waits fit), beyond that counted and the maximum kept.
struct Histogram {
  static constexpr std::int64_t kBinNs = 5'000;
  std::array<std::uint32_t, 20000> bins{};
  std::uint64_t n = 0, over = 0;
  std::int64_t max_ns = 0;
  void add(std::int64_t ns) noexcept {
    ++n;
    max_ns = std::max(max_ns, ns);
    const std::int64_t b = std::max<std::int64_t>(0, ns) / kBinNs;
    if (b >= static_cast<std::int64_t>(bins.size())) {
      ++over;
    } else {
      ++bins[static_cast<std::size_t>(b)];
    }
  }
  /// The upper edge of the bin holding percentile p (0..1), ms (the
  /// maximum if it lies beyond the bins).
  [[nodiscard]] double percentile_ms(double p) const {
    if (n == 0) return 0;
    const auto want = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(n)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < bins.size(); ++i) {
      seen += bins[i];
      if (seen >= std::max<std::uint64_t>(want, 1)) return static_cast<double>((i + 1) * kBinNs) * 1e-6;
    }
    return static_cast<double>(max_ns) * 1e-6;  // in the overflow: the maximum bounds it
  }
  [[nodiscard]] nlohmann::json json() const {
    return {{"samples", n},
            {"p50_ms", percentile_ms(0.5)},
            {"p99_ms", percentile_ms(0.99)},
            {"p99_9_ms", percentile_ms(0.999)},
            {"p99_99_ms", percentile_ms(0.9999)},
            {"max_ms", static_cast<double>(max_ns) * 1e-6},
            {"over_100ms", over}};
  }
};

// --- the person sources ----------------------------------------------------

/// An I/O thread of the cell: its device's session, a mailbox for the RT
/// thread, and its link events in a ring for the log.
class IoThread {
 public:
  explicit IoThread(const Device& dev) : name_(dev.name), stale_ns_(std::llround(dev.stale_after_s * 1e9)) {}
  virtual ~IoThread() = default;
  IoThread(const IoThread&) = delete;
  IoThread& operator=(const IoThread&) = delete;
  void start(int cpu, const std::atomic<bool>& stop) {
    thread_ = std::thread([this, cpu, &stop] {
      if (cpu >= 0) (void)hal::pin_current_thread(cpu);
      loop(stop);
    });
  }
  void join() {
    if (thread_.joinable()) thread_.join();
    stop_device();
  }
  EventRing& events() { return events_; }
  /// The board's age limit: an input older than this is no data.
  [[nodiscard]] std::int64_t stale_ns() const { return stale_ns_; }
  [[nodiscard]] virtual nlohmann::json stats() const = 0;

 protected:
  virtual void loop(const std::atomic<bool>& stop) = 0;
  virtual void stop_device() = 0;
  void event(std::int64_t t, const char* what, const char* detail) {
    put_event(events_, t, name_.c_str(), what, detail);
  }

 private:
  std::string name_;
  std::int64_t stale_ns_;
  EventRing events_;
  std::thread thread_;
};

/// A person source's I/O thread: the board's person source
/// (boards/common/person_sources.hpp) and the newest observation in its
/// mailbox.
class SourceThread : public IoThread {
 public:
  using IoThread::IoThread;
  hal::Mailbox<PersonSnapshot>& mailbox() { return box_; }
  /// The operator's word that the wearer stands in the calibration pose.
  void request_calibration() { calibrate_.store(true); }
  [[nodiscard]] virtual boards::PersonSensor sensor() const = 0;

 protected:
  hal::Mailbox<PersonSnapshot> box_;
  std::atomic<bool> calibrate_{false};
};

/// A CAN interface, (re)opened once a second until it is there, each
/// attempt's failure logged.
class CanOpener {
 public:
  CanOpener(const hal::Clock& clock, std::string iface) : bus_(clock), iface_(std::move(iface)) {}
  template <typename Log>
  bool ready(std::int64_t now, Log&& log) {
    if (bus_.is_open()) return true;
    if (now < next_open_ns_) return false;
    next_open_ns_ = now + 1000 * kMs;
    const hal::IoResult r = bus_.open(iface_.c_str());
    if (r.ok()) {
      log(now, "bus_open", iface_.c_str());
      return true;
    }
    ++failures_;
    char d[96];
    std::snprintf(d, sizeof d, "%s: %s (errno %d); again in 1 s", iface_.c_str(), hal::to_string(r.status),
                  r.sys_errno);
    log(now, "cannot_open", d);
    return false;
  }
  hal::SocketCanBus& bus() { return bus_; }
  [[nodiscard]] std::uint64_t failures() const { return failures_; }

 private:
  hal::SocketCanBus bus_;
  std::string iface_;
  std::int64_t next_open_ns_ = 0;
  std::uint64_t failures_ = 0;
};

/// The laser person: the SICK session on the board's address, the core's
/// leg perception, LaserPeople (several people, template arms).
class LaserThread final : public SourceThread {
 public:
  LaserThread(const boards::Board& b, const Device& dev, const hal::Clock& clock)
      : SourceThread(dev),
        clock_(clock),
        tcp_(clock),
        legs_(std::make_unique<LegData<double>>()),
        ranges_(drivers::sick_tim::kMaxPoints) {
    tcp_.set_target(dev.address.c_str(), dev.port);
    drivers::sick_tim::SessionConfig sc;
    sc.cola = b.laser.cola_a ? drivers::sick_tim::Cola::a : drivers::sick_tim::Cola::b;
    sc.stale_after_ns = stale_ns();
    session_ = std::make_unique<drivers::sick_tim::Session>(sc, tcp_, clock_);
    const double floor = b.floor_z_m.value_or(0.0);
    perception_.mount = {b.laser.x_m, b.laser.y_m, floor + b.laser.height_above_floor_m, b.laser.yaw_rad, false};
    people_.tmpl.floor_z_m = floor;
    people_.tmpl.left = people_.tmpl.right = b.laser.person_arms;
  }
  [[nodiscard]] nlohmann::json stats() const override {
    return {{"scans", session_->stats().scans}, {"stale_events", session_->stats().stale_events}};
  }
  [[nodiscard]] boards::PersonSensor sensor() const override { return boards::PersonSensor::laser; }
  /// The nearest person's base, per scan (read by a worn suit's thread).
  hal::Mailbox<BaseSnapshot>& base() { return base_; }

 private:
  void stop_device() override { session_->stop(); }
  void loop(const std::atomic<bool>& stop) override {
    while (!stop.load(std::memory_order_relaxed)) {
      const drivers::sick_tim::Event e = session_->poll(20 * kMs);
      const std::int64_t now = clock_.now_ns();
      if (e != drivers::sick_tim::Event::none && e != drivers::sick_tim::Event::sample) {
        event(now, to_string(e), session_->last_error());
      }
      if (e != drivers::sick_tim::Event::sample) continue;
      const drivers::sick_tim::Channel* d = session_->scan().distance();
      if (d == nullptr) continue;
      const std::size_t n = drivers::sick_tim::ranges_m(*d, std::span<double>(ranges_));
      perceive(perception_, *legs_, std::span<const double>(ranges_.data(), n), d->start_angle_1e4deg / 1e4,
               d->step_1e4deg / 1e4, now);
      PersonSnapshot& s = box_.back();
      s.t_ns = now;
      s.report = people_.observe(legs_->tracker, !session_->stale(now), now, s.obstacles, s.dropped);
      box_.publish();
      BaseSnapshot& b = base_.back();
      const Track<double>* k = nearest_person(legs_->tracker, Vec2<double>(Vec2<double>::Zero()));
      b.t_ns = now;
      b.have = k != nullptr && !session_->stale(now);
      b.track = k != nullptr ? k->id : -1;
      if (k != nullptr) {
        b.p = {k->p.x(), k->p.y()};
        b.v = {k->v.x(), k->v.y()};
      }
      base_.publish();
    }
  }

  const hal::Clock& clock_;
  hal::TcpClient tcp_;
  std::unique_ptr<drivers::sick_tim::Session> session_;
  LegModel<double> perception_;
  std::unique_ptr<LegData<double>> legs_;
  std::vector<double> ranges_;
  boards::LaserPeople people_;
  hal::Mailbox<BaseSnapshot> base_;
};

/// A worn source's calibration and observations, after each poll of its
/// sessions: the calibration on the operator's word, once the sensors have
/// reported for kSettleNs (before that the word waits, logged), then at
/// most one observation per ms into the mailbox. Until it has calibrated,
/// it publishes nothing: the cell has no data and holds.
class WornCalibration {
 public:
  static constexpr std::int64_t kSettleNs = 500 * kMs;
  explicit WornCalibration(double heading_rad) : heading_rad_(heading_rad) {}
  /// `reporting`: the sensors' samples have started; `refused`: why a
  /// calibration can fail, for the log; `event(now, what, detail)` logs.
  /// `observe(t, obstacles, estimate, dropped)`: the source's report.
  template <typename Source, typename Observe, typename Log>
  void step(Source& source, std::int64_t now, bool reporting, std::atomic<bool>& request,
            hal::Mailbox<PersonSnapshot>& box, const char* refused, Observe&& observe, Log&& event) {
    if (reporting && first_ns_ < 0) first_ns_ = now;
    if (!calibrated_) {
      if (!request.load()) return;
      if (first_ns_ < 0 || now - first_ns_ < kSettleNs) {
        if (now - last_attempt_ns_ > 200 * kMs) event(now, "calibration_waits", "the sensors are settling");
        last_attempt_ns_ = now;
        return;
      }
      request.store(false);
      calibrated_ = source.calibrate(heading_rad_, now) == CalibrationStatus::ok;
      char d[112];
      std::snprintf(d, sizeof d, "heading %.1f deg: %s, %d sensors", heading_deg(), calibrated_ ? "ok" : refused,
                    source.calibration().sensors_calibrated);
      event(now, calibrated_ ? "calibrated" : "calibration_refused", d);
      return;
    }
    if (now - last_observe_ns_ < kMs) return;
    last_observe_ns_ = now;
    PersonSnapshot& s = box.back();
    s.t_ns = now;
    s.report = observe(now, s.obstacles, estimate_, s.dropped);
    s.sensor_stale_ns = estimate_.valid ? estimate_.stale_sensor_ns : 0;
    box.publish();
  }
  [[nodiscard]] bool calibrated() const { return calibrated_; }
  [[nodiscard]] double heading_deg() const { return heading_rad_ * 180.0 / 3.14159265358979323846; }

 private:
  double heading_rad_;
  bool calibrated_ = false;
  std::int64_t first_ns_ = -1, last_attempt_ns_ = -1000 * kMs, last_observe_ns_ = -1;
  BodyEstimate<double> estimate_;
};

/// The six-degree-of-freedom tracker (a Polhemus Liberty, stations 1 to 5,
/// continuous at 240 Hz) on the board's tty: the TrackerSource, after its
/// calibration step. The calibration is the operator's word: a line
/// `calibrate` on stdin once the wearer stands in the board's calibration
/// pose (imu_suit.calibration_pose) facing imu_suit.calibration_heading_deg
/// (the source cannot tell a wrong pose, and a wrong one misplaces the
/// arms). It is refused until every station has reported for
/// WornCalibration::kSettleNs;
/// the result is logged. Until then the source reports nothing: the cell
/// has no data and holds.
class TrackerThread final : public SourceThread {
 public:
  static constexpr std::uint16_t kStations = 0x1f;
  TrackerThread(const boards::Board& b, const Device& dev, const hal::Clock& clock)
      : SourceThread(dev), clock_(clock), tty_(clock), source_(b.tracker), worn_(*b.calibration_heading_rad) {
    (void)tty_.open(dev.address.c_str(), 115200);  // a failure is the session's: it reopens on its back-off
    drivers::polhemus_liberty::SessionConfig sc;
    sc.stations = kStations;
    sc.stale_after_ns = stale_ns();
    session_ = std::make_unique<drivers::polhemus_liberty::Session>(sc, tty_, clock_);
  }
  [[nodiscard]] nlohmann::json stats() const override {
    const CalibrationResult<double>& c = source_.calibration();
    return {{"samples", samples_},
            {"calibrated", worn_.calibrated()},
            {"calibration_heading_deg", c.heading_rad * 180.0 / 3.14159265358979323846},
            {"missed", session_->stats().missed}};
  }
  [[nodiscard]] boards::PersonSensor sensor() const override { return boards::PersonSensor::tracker; }

 private:
  void stop_device() override { tty_.close(); }
  void loop(const std::atomic<bool>& stop) override {
    while (!stop.load(std::memory_order_relaxed)) {
      const drivers::polhemus_liberty::Event e = session_->poll(10 * kMs);
      const std::int64_t now = clock_.now_ns();
      if (e != drivers::polhemus_liberty::Event::none && e != drivers::polhemus_liberty::Event::sample) {
        char d[64];
        std::snprintf(d, sizeof d, "station %d", session_->event_station());
        event(now, to_string(e), d);
      }
      if (e != drivers::polhemus_liberty::Event::sample) continue;
      if (source_.take(session_->sample(), 0) == SampleStatus::accepted) ++samples_;
      worn_.step(
          source_, now, true, calibrate_, box_, "refused (not every station fresh and steady)",
          [this](std::int64_t t, ObstacleSet<double>& out, BodyEstimate<double>& est, int& dropped) {
            dropped = 0;
            return source_.observe(t, 0, out, est);
          },
          [this](std::int64_t t, const char* what, const char* d) { event(t, what, d); });
    }
  }

  const hal::Clock& clock_;
  hal::SerialStream tty_;
  std::unique_ptr<drivers::polhemus_liberty::Session> session_;
  boards::TrackerSource source_;
  WornCalibration worn_;
  std::uint64_t samples_ = 0;
};

/// The IMU suit on the laser track's base (the paper's configuration 3):
/// five Tech-IMUs (NID 1 to 5, in ImuSite order) on the board's CAN bus,
/// or five Xsens MTis over Xbus on five ttys; the laser thread's nearest
/// person as the base; the ImuSuitSource. Everyone else the laser sees goes
/// to the cell beside the wearer (boards::observe_with_bystanders). As the tracker's, the
/// calibration is the operator's `calibrate` once the wearer stands in the
/// calibration pose facing imu_suit.calibration_heading_deg; until then,
/// and without a fresh base, the source reports no data (never empty).
class SuitThread final : public SourceThread {
 public:
  SuitThread(const boards::Board& b, const Device& dev, const hal::Clock& clock, LaserThread& laser)
      : SourceThread(dev),
        clock_(clock),
        laser_(laser),
        source_(suit_config(b)),
        worn_(*b.calibration_heading_rad),
        base_error_m_(b.laser.error_bound_m),
        technaid_(dev.type == DeviceType::technaid) {
    if (technaid_) {
      bus_ = std::make_unique<CanOpener>(clock_, dev.address);
      drivers::technaid_can::SessionConfig sc;
      for (int i = 0; i < kBodyImus; ++i) {
        sc.imus[static_cast<std::size_t>(i)] = {static_cast<std::uint8_t>(i + 1),
                                                drivers::technaid_can::Code::quaternion};
      }
      sc.imu_count = kBodyImus;
      sc.stale_after_ns = stale_ns();
      can_ = std::make_unique<drivers::technaid_can::Session>(sc, bus_->bus(), clock_);
      return;
    }
    const std::vector<std::string> ttys = boards::xbus_ttys(dev.address);
    for (std::size_t i = 0; i < ttys.size() && i < mti_.size(); ++i) {
      Mti& m = mti_[i];
      m.path = ttys[i];
      m.tty = std::make_unique<hal::SerialStream>(clock_);
      (void)m.tty->open(m.path.c_str(), 115200);  // a failure is the session's: it reopens on its back-off
      drivers::xsens_xbus::SessionConfig sc;
      sc.stale_after_ns = stale_ns();
      m.session = std::make_unique<drivers::xsens_xbus::Session>(sc, *m.tty, clock_);
    }
  }
  [[nodiscard]] nlohmann::json stats() const override {
    nlohmann::json j = {{"link", technaid_ ? "technaid" : "xbus"},
                        {"samples", samples_},
                        {"base_updates", base_updates_},
                        {"calibrated", worn_.calibrated()},
                        {"calibration_heading_deg", worn_.heading_deg()}};
    if (technaid_) {
      const drivers::technaid_can::SessionStats& st = can_->stats();
      j["polls"] = st.polls_sent;
      j["no_reply"] = st.no_reply;
      j["bad_values"] = st.bad_values;
      j["bus_off"] = st.bus_off;
      j["other_frames"] = st.other_frames;  // frames on ids that are no IMU's reply: dropped, counted
      j["late_frames"] = st.late_frames;
      j["incomplete"] = st.incomplete;
      j["misaligned"] = st.misaligned;  // samples whose round held another round's frame: dropped
      j["bus_open_failures"] = bus_->failures();
    } else {
      std::uint64_t missed = 0, checksum = 0, other = 0;
      for (const Mti& m : mti_) {
        missed += m.session->stats().missed;
        checksum += m.session->framing().checksum_errors;
        other += m.session->stats().other_frames;
      }
      j["missed"] = missed;
      j["checksum_errors"] = checksum;
      j["other_frames"] = other;
    }
    return j;
  }
  [[nodiscard]] boards::PersonSensor sensor() const override { return boards::PersonSensor::imu_suit; }

 private:
  struct Mti {
    std::string path;
    std::unique_ptr<hal::SerialStream> tty;
    std::unique_ptr<drivers::xsens_xbus::Session> session;
  };
  static BodyEstimateConfig<double> suit_config(const boards::Board& b) {
    BodyEstimateConfig<double> c = b.imu_suit;
    c.floor_z_m = b.floor_z_m.value_or(0.0);
    return c;
  }
  void stop_device() override {
    if (bus_) bus_->bus().close();
    for (Mti& m : mti_) {
      if (m.tty) m.tty->close();
    }
  }
  /// The sessions' samples into the source, for up to ~2 ms.
  void pump(std::int64_t now) {
    if (technaid_) {
      if (!bus_->ready(now, [this](std::int64_t t, const char* w, const char* d) { event(t, w, d); })) {
        clock_.sleep_until_ns(now + 10 * kMs);
        return;
      }
      for (drivers::technaid_can::Event e = can_->poll(2 * kMs); e != drivers::technaid_can::Event::none;
           e = can_->poll(0)) {
        if (e == drivers::technaid_can::Event::sample) {
          if (source_.take(can_->sample(), 0) == SampleStatus::accepted) ++samples_;
          continue;
        }
        char d[64];
        std::snprintf(d, sizeof d, "imu %zu", can_->event_index() + 1);
        event(clock_.now_ns(), to_string(e), d);
      }
      return;
    }
    std::array<pollfd, kBodyImus> fds{};
    for (std::size_t i = 0; i < mti_.size(); ++i) {
      Mti& m = mti_[i];
      for (drivers::xsens_xbus::Event e = m.session->poll(0); e != drivers::xsens_xbus::Event::none;
           e = m.session->poll(0)) {
        if (e == drivers::xsens_xbus::Event::sample) {
          if (source_.take(static_cast<ImuSite>(i), m.session->sample(), 0) == SampleStatus::accepted) ++samples_;
          continue;
        }
        event(clock_.now_ns(), to_string(e), m.path.c_str());
      }
      fds[i] = {m.tty->fd(), POLLIN, 0};
    }
    (void)::poll(fds.data(), fds.size(), 2);  // a closed tty's -1 is skipped
  }
  void loop(const std::atomic<bool>& stop) override {
    while (!stop.load(std::memory_order_relaxed)) {
      pump(clock_.now_ns());
      const std::int64_t now = clock_.now_ns();
      if (laser_.base().take() == hal::MailboxTake::fresh && laser_.base().front().have) {
        const BaseSnapshot& b = laser_.base().front();
        const Vec2<double> p(b.p[0], b.p[1]), v(b.v[0], b.v[1]);
        if (source_.base(p, v, base_error_m_, b.t_ns) == SampleStatus::accepted) ++base_updates_;
        wearer_track_ = b.track;
      }
      (void)laser_.mailbox().take();  // the laser's people: the wearer's bystanders
      worn_.step(
          source_, now, samples_ > 0, calibrate_, box_, "refused (no fresh chest sensor)",
          [this](std::int64_t t, ObstacleSet<double>& out, BodyEstimate<double>& est, int& dropped) {
            // Everyone the laser sees besides the wearer, as the laser
            // sees them; its age limit is the RT thread's rule for both.
            const PersonSnapshot& l = laser_.mailbox().front();
            const bool fresh = l.t_ns > 0 && t - l.t_ns <= laser_.stale_ns();
            return boards::observe_with_bystanders(source_, t, fresh ? l.report : SensorReport::no_data, l.obstacles,
                                                   wearer_track_, out, est, dropped);
          },
          [this](std::int64_t t, const char* what, const char* d) { event(t, what, d); });
    }
  }

  const hal::Clock& clock_;
  LaserThread& laser_;
  boards::ImuSuitSource source_;
  WornCalibration worn_;
  double base_error_m_;
  bool technaid_;
  std::unique_ptr<CanOpener> bus_;  ///< technaid: the CAN interface
  std::unique_ptr<drivers::technaid_can::Session> can_;
  std::array<Mti, kBodyImus> mti_{};
  std::uint64_t samples_ = 0, base_updates_ = 0;
  int wearer_track_ = -1;  ///< the laser's track the suit stands on (its newest base)
};

// --- the safety controller -------------------------------------------------

/// The gateway's word as the safety thread last read it.
struct SafetySnapshot {
  drivers::flexisoft_gcan::LinkWord word{};
};

/// The safety controller's gateway (drivers/flexisoft_gcan): the cell as
/// its CANopen master on the board's CAN interface. The RT thread reads the
/// word and its age; what they mean is the core's (core/safety_io.hpp).
class SafetyThread final : public IoThread {
 public:
  SafetyThread(const boards::Board& b, const Device& dev, const hal::Clock& clock)
      : IoThread(dev),
        clock_(clock),
        can_(clock, dev.address),
        master_(boards::master_config(*b.safety_io), can_.bus(), clock) {}
  hal::Mailbox<SafetySnapshot>& mailbox() { return box_; }
  /// The cell's state for the safety logic, sent as RxPDO1 byte 0 after
  /// every SYNC: bit 0 the cell calls for no stop, bit 1 a stop is latched.
  void set_cell_state(std::uint8_t bits) { cell_state_.store(bits, std::memory_order_relaxed); }
  [[nodiscard]] nlohmann::json stats() const override {
    const drivers::flexisoft_gcan::MasterStats& st = master_.stats();
    return {{"state", to_string(master_.state())},
            {"tpdos", st.tpdos},
            {"bad_pdos", st.bad_pdos},
            {"bad_frames", st.bad_frames},
            {"foreign_frames", st.foreign},
            {"syncs", st.syncs},
            {"rpdos", st.rpdos},
            {"heartbeats_sent", st.heartbeats_sent},
            {"heartbeat_losses", st.heartbeat_losses},
            {"configurations", st.configurations},
            {"sdo_failures", st.sdo_failures},
            {"reboots", st.reboots},
            {"emergencies", st.emergencies},
            {"nmt_resets", st.nmt_resets},
            {"write_errors", st.write_errors},
            {"bus_open_failures", can_.failures()}};
  }

 private:
  void stop_device() override { can_.bus().close(); }
  void loop(const std::atomic<bool>& stop) override {
    const auto log = [this](std::int64_t t, const char* w, const char* d) { event(t, w, d); };
    bool started = false;
    while (!stop.load(std::memory_order_relaxed)) {
      const std::int64_t now = clock_.now_ns();
      if (!can_.ready(now, log)) {
        clock_.sleep_until_ns(now + 10 * kMs);
        continue;
      }
      if (!started) {
        master_.start(now);
        started = true;
      }
      master_.set_outputs({cell_state_.load(std::memory_order_relaxed), 0, 0, 0, 0, 0, 0, 0});
      const std::uint64_t refused = master_.stats().write_errors;
      const drivers::flexisoft_gcan::MasterEvent e = master_.poll(kMs);
      box_.back().word = master_.word();
      box_.publish();
      report(e);
      // A bus that is down fails at once instead of waiting: do not spin.
      if (master_.stats().write_errors > refused) clock_.sleep_until_ns(clock_.now_ns() + kMs);
    }
  }
  /// An event for the log; the same one again only after a second (a bus
  /// that is down refuses every write).
  void report(drivers::flexisoft_gcan::MasterEvent e) {
    using drivers::flexisoft_gcan::MasterEvent;
    if (e == MasterEvent::none) return;
    const std::int64_t now = clock_.now_ns();
    if (e == last_ && now - last_ns_ < 1000 * kMs) return;
    last_ = e;
    last_ns_ = now;
    char d[96];
    if (e == MasterEvent::emergency) {
      std::snprintf(d, sizeof d, "EMCY 0x%04X", master_.emcy_code());
    } else if (e == MasterEvent::sdo_failed) {
      std::snprintf(d, sizeof d, "%s; again in 1 s", drivers::canopen::to_string(master_.sdo_result()));
    } else {
      std::snprintf(d, sizeof d, "%s", to_string(master_.state()));
    }
    event(now, to_string(e), d);
  }

  const hal::Clock& clock_;
  CanOpener can_;
  drivers::flexisoft_gcan::Master master_;
  hal::Mailbox<SafetySnapshot> box_;
  std::atomic<std::uint8_t> cell_state_{0};
  drivers::flexisoft_gcan::MasterEvent last_ = drivers::flexisoft_gcan::MasterEvent::none;
  std::int64_t last_ns_ = 0;
};

// --- the robot -------------------------------------------------------------

/// The robot link of the board's `robot` device, with its transport.
struct RobotSide {
  std::unique_ptr<hal::UdpLink> udp;
  std::unique_ptr<hal::TcpClient> tcp;
  std::unique_ptr<drivers::kuka_fri::Client> fri;
  std::unique_ptr<drivers::kuka_kst::Session> kst;
  hal::RobotLink<7>* link = nullptr;
  std::string error;
};

RobotSide make_robot(const boards::Board& b, const Device& dev, const RobotModel<double, 7>& model,
                     const hal::Clock& clock) {
  RobotSide r;
  const auto lim = boards::joint_limits_of(model);
  if (dev.type == DeviceType::fri) {
    r.udp = std::make_unique<hal::UdpLink>(clock);
    hal::UdpConfig u;
    u.local_port = dev.port;
    u.peer_address = dev.address.c_str();  // datagrams from anyone else are dropped and counted
    if (const hal::IoResult io = r.udp->open(u); !io.ok()) {
      r.error = "devices.robot: cannot bind UDP port " + std::to_string(dev.port) + " for " + dev.address;
      return r;
    }
    drivers::kuka_fri::ClientConfig kc;
    kc.limits = lim;
    kc.framing = dev.crc32 ? drivers::kuka_fri::Framing::crc32 : drivers::kuka_fri::Framing::bare;
    r.fri = std::make_unique<drivers::kuka_fri::Client>(kc, *r.udp, clock);
    r.link = r.fri.get();
  } else {
    r.tcp = std::make_unique<hal::TcpClient>(clock);
    r.tcp->set_target(dev.address.c_str(), dev.port);
    drivers::kuka_kst::SessionConfig kc;
    kc.limits = lim;
    kc.period_ns = std::llround(1e9 / b.rate_hz);
    r.kst = std::make_unique<drivers::kuka_kst::Session>(kc, *r.tcp, clock);
    r.link = r.kst.get();
  }
  return r;
}

// --- the log ---------------------------------------------------------------

class Log {
 public:
  bool open(const std::string& dir, std::string& error) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      error = "cannot create " + dir + ": " + ec.message();
      return false;
    }
    trace_ = std::fopen((dir + "/trace.csv").c_str(), "w");
    events_ = std::fopen((dir + "/events.jsonl").c_str(), "w");
    scene_ = std::fopen((dir + "/capsules.csv").c_str(), "w");
    if (trace_ == nullptr || events_ == nullptr || scene_ == nullptr) {
      error = "cannot write in " + dir;
      return false;
    }
    std::fprintf(trace_, "t_s");
    for (int i = 1; i <= 7; ++i) std::fprintf(trace_, ",q%d_rad", i);
    for (int i = 1; i <= 7; ++i) std::fprintf(trace_, ",qd%d_cmd_radps", i);
    std::fprintf(trace_,
                 ",ee_x_m,ee_y_m,ee_z_m,ee_speed_mps,goal_x_m,goal_y_m,goal_z_m,d_min_m,segment,mode,gamma,goal_held,"
                 "d_cr_eff_m,supervisor_scale,override,report,stop_reason,step_us,turnaround_us\n");
    std::fprintf(scene_, "t_s,body,index,ax_m,ay_m,az_m,bx_m,by_m,bz_m,radius_m\n");
    return true;
  }
  ~Log() {
    if (trace_ != nullptr) std::fclose(trace_);
    if (events_ != nullptr) std::fclose(events_);
    if (scene_ != nullptr) std::fclose(scene_);
  }
  void write(const TraceRecord& r, std::int64_t t0) {
    ++rows_;
    std::fprintf(trace_, "%.6f", static_cast<double>(r.t_ns - t0) * 1e-9);
    for (const double v : r.q) std::fprintf(trace_, ",%.9g", v);
    for (const double v : r.qd_cmd) std::fprintf(trace_, ",%.9g", v);
    for (const double v : r.ee) std::fprintf(trace_, ",%.9g", v);
    std::fprintf(trace_, ",%.6g", r.ee_speed);
    for (const double v : r.goal) std::fprintf(trace_, ",%.9g", v);
    std::fprintf(trace_, ",%.9g,%d,%s,%.6g,%d,%.6g,%.6g,%.6g,%s,%s,%.3f,%.3f\n", r.d_min, r.segment, r.mode, r.gamma,
                 r.goal_held ? 1 : 0, r.d_cr_eff, r.scale, r.override_ratio, r.report, r.stop,
                 static_cast<double>(r.step_ns) * 1e-3, static_cast<double>(r.turnaround_ns) * 1e-3);
  }
  void write(const EventRecord& e, std::int64_t t0) {
    ++events_written_;
    const nlohmann::json j = {{"t_s", static_cast<double>(e.t_ns - t0) * 1e-9},
                              {"source", e.source},
                              {"event", e.what},
                              {"detail", std::string(e.detail.data())}};
    std::fprintf(events_, "%s\n", j.dump().c_str());
    std::fflush(events_);
  }
  /// The same t_s as the trace's row of that cycle (the replay matches them).
  void write(const SceneRecord& r, std::int64_t t0) {
    const double t = static_cast<double>(r.t_ns - t0) * 1e-9;
    const auto line = [&](const char* body, int tag, int index, const Capsule<double>& c) {
      std::fprintf(scene_, "%.6f,%s%s,%d,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f\n", t, body,
                   tag >= 0 ? std::to_string(tag + 1).c_str() : "", index, c.a.x(), c.a.y(), c.a.z(), c.b.x(), c.b.y(),
                   c.b.z(), c.radius);
    };
    for (int i = 0; i < r.n_robot; ++i) line("robot", -1, i, r.robot[static_cast<std::size_t>(i)]);
    for (int i = 0; i < r.n_people; ++i) {
      const auto k = static_cast<std::size_t>(i);
      line("person", std::max(0, r.body[k]), i, r.people[k]);
    }
  }
  void flush() {
    std::fflush(trace_);
    std::fflush(scene_);
  }
  [[nodiscard]] std::uint64_t rows() const { return rows_; }
  [[nodiscard]] std::uint64_t events() const { return events_written_; }

 private:
  std::FILE* trace_ = nullptr;
  std::FILE* events_ = nullptr;
  std::FILE* scene_ = nullptr;
  std::uint64_t rows_ = 0, events_written_ = 0;
};

// --- the real-time loop ----------------------------------------------------

/// What the RT thread counts (read by the main thread after it is joined).
struct RtFigures {
  std::uint64_t cycles = 0, timeouts = 0, overruns = 0, rt_allocations = 0, sends_refused = 0, link_losses = 0;
  std::uint64_t acks_restarted = 0, acks_refused = 0, restarts = 0;
  std::uint64_t task_cycles = 0;                              ///< --repeat: the path completed and started again
  std::array<std::uint64_t, kStopReasonCount> stop_cycles{};  ///< cycles per StopReason
  Histogram step, turnaround, interval;
  Histogram wake_jitter;        ///< |cycle interval - the link's period|: the RT thread's wake-up jitter
  Histogram sensor_to_command;  ///< a person sample's bytes in to the first command computed from it
  std::string end = "running";
  int exit_code = 0;
  std::uint64_t foreign_datagrams = 0;
  double min_d_min_m = 1e9;             ///< the closest approach the cell saw (its estimate)
  std::uint64_t cycles_below_d_cr = 0;  ///< cycles the cell saw d_min below d_cr
};

class RtLoop {
 public:
  RtLoop(const RunOptions& o, RobotSide& robot, SourceThread* source, SafetyThread* safety, const hal::Clock& clock,
         std::atomic<bool>& ack, std::atomic<bool>& end)
      : o_(o), robot_(robot), source_(source), safety_(safety), clock_(clock), ack_(ack), end_(end) {}

  std::string make() {
    model_ = make_iiwa<double>(o_.board.variant, o_.board.flange, Frame<double>::translation(o_.board.tool_m));
    for (const auto& seg : o_.board.path) (void)path_.push(seg);
    CellConfig<double> cc = o_.board.cell;
    cc.latch_stops = true;
    cc.estimate = boards::estimate_bounds(o_.board, source_->sensor());
    ctl_ = std::make_unique<CellController<double, 7, 16>>();
    if (!ctl_->make(model_, o_.board.params, cc, path_).ok()) return "the cell's configuration is refused by the core";
    return "";
  }
  void run(std::int64_t t0) {
    t0_ = t0;
    rt_thread_setup();
    if (!bring_up("start")) return;
    bool open_cycle = true;  // start_link left the first commanding cycle to us
    std::int64_t last_cycle = -1;
    for (;;) {
      const bool ending = end_.load(std::memory_order_relaxed);
      hal::alloc_count_start();
      const hal::CycleStatus cs = open_cycle ? hal::CycleStatus::cycle : robot_.link->wait_cycle(cycle_timeout());
      open_cycle = false;
      const std::int64_t now = clock_.now_ns();
      if (cs == hal::CycleStatus::stopped) {
        fig_.rt_allocations += static_cast<std::uint64_t>(hal::alloc_count_stop());
        // The robot's controller stopped it: the cell holds at rest, latched.
        ctl_->hold(StopReason::robot_link);
        if (last_stop_ != StopReason::robot_link) {
          put_event(events_, now, "cell", "stop", to_string(StopReason::robot_link));
          last_stop_ = StopReason::robot_link;
        }
        if (!link_down()) return;
        open_cycle = true;
        last_cycle = -1;
        continue;
      }
      if (cs == hal::CycleStatus::timeout) {
        ++fig_.timeouts;
        fig_.rt_allocations += static_cast<std::uint64_t>(hal::alloc_count_stop());
        continue;
      }
      if (last_cycle >= 0) {
        const std::int64_t dt = now - last_cycle;
        fig_.interval.add(dt);
        fig_.wake_jitter.add(std::abs(dt - robot_.link->period_ns()));
        if (dt > robot_.link->period_ns() * 3 / 2) ++fig_.overruns;
      }
      last_cycle = now;
      const bool done = cycle(now, ending);
      fig_.rt_allocations += static_cast<std::uint64_t>(hal::alloc_count_stop());
      if (done) break;
    }
    finish("ended as asked", 0);
  }
  RtFigures& figures() { return fig_; }
  [[nodiscard]] double stopping_budget_s() const { return ctl_->stop_budget_s(); }
  [[nodiscard]] const EstimateBounds<double>& estimate() const { return ctl_->config().estimate; }
  EventRing& events() { return events_; }
  Ring<TraceRecord, 4096>& trace() { return trace_; }
  Ring<SceneRecord, 256>& scene() { return scene_; }
  /// The obstacles the law had at the closest approach (read after the RT thread ended).
  [[nodiscard]] const ObstacleSet<double>& closest() const { return closest_; }

 private:
  void rt_thread_setup() {
    hal::RtConfig rt;
    rt.cpu = o_.board.devices.layout.rt_cpu;
    rt.priority = o_.board.devices.layout.rt_priority;
    const hal::RtResult r = make_current_thread_rt(rt);
    if (!r.ok()) {
      char d[96];
      std::snprintf(d, sizeof d, "step %d failed (errno %d): timing is best effort", static_cast<int>(r.failed),
                    r.error);
      put_event(events_, clock_.now_ns(), "rt", "no_realtime", d);
    }
  }
  [[nodiscard]] std::int64_t cycle_timeout() const {
    const std::int64_t p = robot_.link->period_ns();
    return p > 0 ? 2 * p : 100 * kMs;
  }
  /// The seam's start-up; false (and the exit code set) if it failed.
  bool bring_up(const char* why) {
    const hal::LinkStartResult r = start_robot(why);
    if (r == hal::LinkStartResult::commanding) return true;
    const bool unreachable = r == hal::LinkStartResult::no_cycle || r == hal::LinkStartResult::cannot_start ||
                             robot_.link->link_stop() == hal::LinkStop::connect_failed;
    finish(std::string("robot start-up: ") + hal::to_string(r), r == hal::LinkStartResult::interrupted
                                                                    ? cli::code(cli::Exit::ok)
                                                                : unreachable ? cli::code(cli::Exit::cannot_connect)
                                                                              : cli::code(cli::Exit::refused));
    return false;
  }
  hal::LinkStartResult start_robot(const char* why) {
    put_event(events_, clock_.now_ns(), "robot", "connecting", why);
    hal::LinkStartLimits lim;
    lim.cycle_timeout_ns = robot_.kst ? std::llround(2e9 / o_.board.rate_hz) : 100 * kMs;
    const hal::LinkStart s =
        hal::start_link(*robot_.link, clock_, lim, [this](const hal::LinkStart&) { return !end_.load(); });
    put_event(events_, clock_.now_ns(), "robot", hal::to_string(s.result),
              s.result == hal::LinkStartResult::commanding ? hal::to_string(robot_.link->cycle_clock())
                                                           : robot_.link->last_error());
    return s.result;
  }
  /// The link stopped: the robot's controller holds it. The cell holds too,
  /// until the operator's word brings the link up again; false to end.
  bool link_down() {
    ++fig_.link_losses;
    put_event(events_, clock_.now_ns(), "robot", "link_stopped", robot_.link->last_error());
    for (;;) {
      if (end_.load()) {
        finish("the robot link was lost", cli::code(cli::Exit::lost));
        return false;
      }
      if (ack_.exchange(false)) {
        put_event(events_, clock_.now_ns(), "operator", "ack", "restarting the robot link");
        robot_.link->stop();
        if (start_robot("restart") == hal::LinkStartResult::commanding) {
          ++fig_.restarts;
          ack_.store(true);  // the same word restarts the cell once its inputs are fresh (from rest, ramped)
          return true;
        }
      }
      clock_.sleep_until_ns(clock_.now_ns() + 10 * kMs);
    }
  }
  /// One control cycle; true when a requested end has brought the robot to rest.
  bool cycle(std::int64_t now, bool ending) {
    ++fig_.cycles;
    (void)robot_.link->read_state(rs_);
    CellInput<double, 7> ci;
    ci.t_ns = now - t0_;
    ci.dt_ns = robot_.link->period_ns();
    ci.q_rad = Eigen::Map<const VecN<double, 7>>(rs_.q_rad.data());
    ci.qd_radps = Eigen::Map<const VecN<double, 7>>(rs_.qd_radps.data());
    const ObstacleSet<double>* observed = &none_;
    std::int64_t sample_in_ns = -1;
    ci.report = SensorReport::no_data;
    if (source_ != nullptr) {
      const bool fresh_sample = source_->mailbox().take() == hal::MailboxTake::fresh;
      const PersonSnapshot& p = source_->mailbox().front();
      if (fresh_sample) sample_in_ns = p.t_ns;
      // The source's report while it is younger than the board's age limit;
      // older, it is no data (never empty): the person policy keeps whoever
      // it knew, inflated, and stops after its timeout.
      if (p.t_ns > 0 && now - p.t_ns <= source_->stale_ns()) {
        ci.report = p.report;
        ci.observed_age_ns = now - p.t_ns;  // beyond one sample period the core grows the people it holds
        if (p.sensor_stale_ns > 0) ci.sensor_stale_ns = p.sensor_stale_ns + (now - p.t_ns);
      }
      observed = &p.obstacles;
      ci.source_dropped = p.dropped;  // people the source could not hold: the core stops
    }
    if (safety_ != nullptr) read_safety(now, ci.safety);
    ci.stop_request = ending ? StopReason::requested : StopReason::none;
    if (ack_.exchange(false)) {
      const RestartAck a = ctl_->acknowledge();
      a == RestartAck::restarted ? ++fig_.acks_restarted : ++fig_.acks_refused;
      put_event(events_, now, "operator", "ack", to_string(a));
    }
    const std::int64_t t_step = clock_.now_ns();
    (void)ctl_->step(ci, *observed, out_);
    std::array<double, 7> qd{};
    for (int i = 0; i < 7; ++i) qd[static_cast<std::size_t>(i)] = out_.qd_cmd[i];
    hal::JointCommand<7> cmd;
    const bool have = integrate_.next(rs_, qd, ci.dt_ns, cmd) != hal::JointTargetIntegrator<7>::Step::refused;
    cmd.t_ns = now;
    if (!have || robot_.link->send(cmd) != hal::RobotLinkStatus::ok) ++fig_.sends_refused;
    const std::int64_t t_sent = clock_.now_ns();
    fig_.step.add(t_sent - t_step);
    if (sample_in_ns > 0) fig_.sensor_to_command.add(t_sent - sample_in_ns);
    const std::int64_t turnaround = robot_.fri ? robot_.fri->client_stats().last_turnaround_ns : t_sent - now;
    fig_.turnaround.add(turnaround);
    const auto reason = static_cast<std::size_t>(out_.stop_reason);
    if (reason < fig_.stop_cycles.size()) ++fig_.stop_cycles[reason];
    if (out_.law.d_min_m < fig_.min_d_min_m) closest_ = ctl_->obstacles();  // the people at the closest approach
    fig_.min_d_min_m = std::min(fig_.min_d_min_m, out_.law.d_min_m);
    if (out_.law.d_min_m < o_.board.params.d_cr_m) ++fig_.cycles_below_d_cr;
    report_changes(now, ci.report);
    if (safety_ != nullptr) report_safety(now);
    if (o_.repeat && ctl_->goal().finished && ctl_->data().kinematics_valid &&
        (ctl_->data().kin.tcp.p - o_.board.path.back().end_m).norm() <= o_.repeat_tolerance_m && ctl_->restart_path()) {
      ++fig_.task_cycles;
      char d[32];
      std::snprintf(d, sizeof d, "%llu", static_cast<unsigned long long>(fig_.task_cycles));
      put_event(events_, now, "cell", "task_done", d);
    }
    record(now, ci.report, t_sent - t_step, turnaround);
    // A requested end: done once the ramp and the shaper have the robot at rest.
    return ending && out_.override_ratio == 0.0 && out_.qd_cmd.norm() == 0.0;
  }
  /// The gateway's newest word and its age (the core decides what it means).
  void read_safety(std::int64_t now, SafetyIoInput& in) {
    (void)safety_->mailbox().take();
    const drivers::flexisoft_gcan::LinkWord& w = safety_->mailbox().front().word;
    in.configured = true;
    in.received = w.word.oldest_ns > 0;
    in.age_ns = now - w.word.oldest_ns;
    in.heartbeat_alive = w.heartbeat_alive;
    in.operational = w.operational;
    in.emergency_stop_ok = w.word.emergency_stop_ok;
    in.protective_stop_ok = w.word.protective_stop_ok;
    in.acknowledge = w.word.acknowledge;
    in.reduced_speed = w.word.reduced_speed;
  }
  /// The safety verdict's changes and the acknowledge button, for the log;
  /// the cell's state back to the safety logic.
  void report_safety(std::int64_t now) {
    const SafetyIoVerdict<double>& v = out_.safety;
    if (v.stop != last_safety_.stop || v.link != last_safety_.link || v.speed_limit != last_safety_.speed_limit) {
      char d[64];
      std::snprintf(d, sizeof d, "link %s, speed limit %.2f", to_string(v.link), v.speed_limit);
      put_event(events_, now, "safety", v.stop == StopReason::none ? "clear" : to_string(v.stop), d);
      last_safety_ = v;
    }
    if (v.acknowledged) {
      out_.safety_ack == RestartAck::restarted ? ++fig_.acks_restarted : ++fig_.acks_refused;
      put_event(events_, now, "safety", "ack", to_string(out_.safety_ack));
    }
    const bool running = out_.stop_reason == StopReason::none;
    const bool latched = ctl_->latched() != StopReason::none;
    safety_->set_cell_state(static_cast<std::uint8_t>((running ? 1U : 0U) | (latched ? 2U : 0U)));
  }
  void report_changes(std::int64_t now, SensorReport report) {
    if (out_.stop_reason != last_stop_) {
      put_event(events_, now, "cell", out_.stop_reason == StopReason::none ? "running" : "stop",
                to_string(out_.stop_reason));
      last_stop_ = out_.stop_reason;
    }
    if (report != last_report_) {
      put_event(events_, now, "person", to_string(report));
      last_report_ = report;
    }
  }
  void record(std::int64_t now, SensorReport report, std::int64_t step_ns, std::int64_t turnaround_ns) {
    TraceRecord r;
    r.t_ns = now;
    r.q = rs_.q_rad;
    for (int i = 0; i < 7; ++i) r.qd_cmd[static_cast<std::size_t>(i)] = out_.qd_cmd[i];
    const ControllerData<double, 7>& data = ctl_->data();
    for (int i = 0; i < 3; ++i) {
      r.ee[static_cast<std::size_t>(i)] = data.kinematics_valid ? data.kin.tcp.p[i] : 0.0;
      r.goal[static_cast<std::size_t>(i)] = out_.goal_m[i];
    }
    if (data.kinematics_valid) {
      r.ee_speed = (data.J_e_pos * Eigen::Map<const VecN<double, 7>>(rs_.qd_radps.data())).norm();
    }
    r.d_min = out_.law.d_min_m;
    r.d_cr_eff = out_.law.d_cr_eff_m;
    r.gamma = out_.law.gamma;
    r.segment = out_.segment;
    r.goal_held = out_.goal_held;
    r.mode = to_string(out_.mode);
    r.override_ratio = out_.override_ratio;
    r.scale = out_.supervisor_scale;
    r.report = to_string(report);
    r.stop = to_string(out_.stop_reason);
    r.step_ns = step_ns;
    r.turnaround_ns = turnaround_ns;
    if (fig_.cycles % static_cast<std::uint64_t>(o_.trace_every) == 0 || o_.trace_every <= 1) (void)trace_.push(r);
    // The scene for the replay, 25 times a second.
    if (now < next_scene_ns_ || !data.kinematics_valid) return;
    next_scene_ns_ = now + 40 * kMs;
    SceneRecord& sr = scene_work_;
    sr.t_ns = now;
    sr.n_robot = std::min<int>(data.robot.size(), kMaxRobotCapsules);
    for (int i = 0; i < sr.n_robot; ++i) sr.robot[static_cast<std::size_t>(i)] = data.robot[i];
    const ObstacleSet<double>& obs = ctl_->obstacles();
    sr.n_people = std::min<int>(obs.size(), kMaxObstacles);
    for (int i = 0; i < sr.n_people; ++i) {
      sr.people[static_cast<std::size_t>(i)] = obs[i];
      sr.body[static_cast<std::size_t>(i)] = obs.body(i);
    }
    (void)scene_.push(sr);
  }
  void finish(const std::string& end, int code) {
    fig_.end = end;
    fig_.exit_code = code;
    robot_.link->stop();
    // KST: its stop sequence (stopDirectServoJoints and its done).
    for (int i = 0; i < 200 && robot_.link->wait_cycle(10 * kMs) != hal::CycleStatus::stopped; ++i) {
    }
    if (robot_.udp) fig_.foreign_datagrams = robot_.udp->stats().wrong_source;
    put_event(events_, clock_.now_ns(), "cell", "end", end.c_str());
  }

  const RunOptions& o_;
  RobotSide& robot_;
  SourceThread* source_;  ///< the person source
  SafetyThread* safety_;  ///< the safety controller's gateway, if the board has one
  const hal::Clock& clock_;
  std::atomic<bool>& ack_;
  std::atomic<bool>& end_;
  RobotModel<double, 7> model_;
  Path<double, 16> path_;
  std::unique_ptr<CellController<double, 7, 16>> ctl_;
  CellOutput<double, 7> out_;
  hal::RobotState<7> rs_;
  hal::JointTargetIntegrator<7> integrate_;
  ObstacleSet<double> none_;
  std::int64_t t0_ = 0;
  StopReason last_stop_ = StopReason::none;
  SafetyIoVerdict<double> last_safety_{};
  SensorReport last_report_ = SensorReport::no_data;
  RtFigures fig_;
  EventRing events_;
  Ring<TraceRecord, 4096> trace_;
  Ring<SceneRecord, 256> scene_;
  SceneRecord scene_work_;
  ObstacleSet<double> closest_;
  std::int64_t next_scene_ns_ = 0;
};

/// The operator's lines on stdin and on the operator's pipe, without
/// waiting longer than `timeout_ms`: `ack` (restart after a stop),
/// `calibrate` (the wearer stands in the calibration pose). Anything else
/// is ignored (and logged by the caller).
struct Commands {
  bool ack = false, calibrate = false;
  int unknown = 0;
};
class OperatorLines {
 public:
  /// `stdin_too`: read stdin; `fifo`: a named pipe as well (made if
  /// missing). False and a message if the pipe cannot be opened.
  bool open(bool stdin_too, const std::string& fifo, std::string& error) {
    if (stdin_too) inputs_.push_back({STDIN_FILENO, {}});
    if (fifo.empty()) return true;
    if (::mkfifo(fifo.c_str(), 0620) != 0 && errno != EEXIST) {
      error = "cannot make the operator's pipe " + fifo + ": " + std::strerror(errno);
      return false;
    }
    struct stat st {};
    // Read and write: the pipe always has a writer (us), so poll waits for
    // the operator's lines instead of reporting the end of each one's echo.
    const int fd = ::open(fifo.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISFIFO(st.st_mode)) {
      if (fd >= 0) ::close(fd);
      error = "the operator's pipe " + fifo + " is not a named pipe, or cannot be opened";
      return false;
    }
    fifo_fd_ = fd;
    inputs_.push_back({fd, {}});
    return true;
  }
  ~OperatorLines() {
    if (fifo_fd_ >= 0) ::close(fifo_fd_);
  }
  OperatorLines() = default;
  OperatorLines(const OperatorLines&) = delete;
  OperatorLines& operator=(const OperatorLines&) = delete;
  [[nodiscard]] bool any() const { return !inputs_.empty(); }
  Commands read(int timeout_ms) {
    Commands c;
    std::array<pollfd, 2> p{};
    for (std::size_t i = 0; i < inputs_.size(); ++i) p[i] = {inputs_[i].fd, POLLIN, 0};
    if (::poll(p.data(), inputs_.size(), timeout_ms) <= 0) return c;
    for (std::size_t i = 0; i < inputs_.size(); ++i) {
      if ((p[i].revents & (POLLIN | POLLHUP)) == 0) continue;
      char buf[256];
      const ssize_t n = ::read(inputs_[i].fd, buf, sizeof buf);
      if (n <= 0) {
        if (inputs_[i].fd == STDIN_FILENO) inputs_[i].fd = -1;  // stdin closed: poll skips it from now on
        continue;
      }
      std::string& pending = inputs_[i].pending;
      pending.append(buf, static_cast<std::size_t>(n));
      for (auto nl = pending.find('\n'); nl != std::string::npos; nl = pending.find('\n')) {
        const std::string line = pending.substr(0, nl);
        pending.erase(0, nl + 1);
        if (line == "ack") {
          c.ack = true;
        } else if (line == "calibrate") {
          c.calibrate = true;
        } else if (!line.empty()) {
          ++c.unknown;
        }
      }
      if (pending.size() > 4096) pending.clear();  // no line that long is the operator's
    }
    return c;
  }

 private:
  struct Input {
    int fd;
    std::string pending;
  };
  std::vector<Input> inputs_;
  int fifo_fd_ = -1;
};

std::uint64_t events_dropped(RtLoop& rt, const std::vector<IoThread*>& threads) {
  std::uint64_t n = rt.events().dropped();
  for (IoThread* t : threads) n += t->events().dropped();
  return n;
}

/// The simulation's name of a person source (summary.json's human_source).
const char* human_source_name(boards::PersonSensor s) {
  switch (s) {
    case boards::PersonSensor::laser:
      return "laser";
    case boards::PersonSensor::imu_suit:
      return "sensors";
    case boards::PersonSensor::tracker:
      return "tracker";
    case boards::PersonSensor::truth:
      break;
  }
  return "truth";
}

/// The whole run's latency histograms, the bins any of them holds:
/// latency_histogram.csv (the bin's upper edge in us, then the counts).
void write_histograms(const std::string& path, const RtFigures& f) {
  std::ofstream out(path);
  out << "bin_upper_us,step,turnaround,cycle_interval,wake_jitter,sensor_to_command\n";
  const Histogram* h[] = {&f.step, &f.turnaround, &f.interval, &f.wake_jitter, &f.sensor_to_command};
  for (std::size_t i = 0; i < f.step.bins.size(); ++i) {
    bool any = false;
    for (const Histogram* x : h) any = any || x->bins[i] > 0;
    if (!any) continue;
    out << (i + 1) * Histogram::kBinNs / 1000;
    for (const Histogram* x : h) out << ',' << x->bins[i];
    out << '\n';
  }
  out << "over_100ms";
  for (const Histogram* x : h) out << ',' << x->over;
  out << '\n';
}

/// The process's resident memory (kB), from /proc/self/statm; -1 if unreadable.
long resident_kb() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = -1;
  if (!(statm >> pages >> resident)) return -1;
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

/// What the FRI client refused or clamped (every refusal counted).
nlohmann::json fri_stats(const drivers::kuka_fri::ClientStats& st) {
  return {{"monitoring", st.monitoring},
          {"decode_errors", st.decode_errors},
          {"bad_crc", st.bad_crc},
          {"out_of_order", st.out_of_order},
          {"sequence_gaps", st.sequence_gaps},
          {"late_answers", st.late_answers},
          {"position_clamped", st.position_clamped},
          {"step_clamped", st.step_clamped}};
}

nlohmann::json stop_reasons(const RtFigures& f) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t i = 0; i < f.stop_cycles.size(); ++i) {
    if (f.stop_cycles[i] > 0) j[to_string(static_cast<StopReason>(i))] = f.stop_cycles[i];
  }
  return j;
}

}  // namespace

std::string check_board(const boards::Board& b) {
  const Device* r = b.devices.find("robot");
  if (r == nullptr) return "devices.robot: required (the device that drives the robot: fri or kst)";
  if (r->type == DeviceType::fri) {
    const double ms = 1000.0 / b.rate_hz;
    if (std::fabs(ms - std::round(ms)) > 1e-9 || ms < 1 || ms > 10) {
      return "rate_hz: FRI runs at 1000 / N Hz, N = 1 to 10 ms (the controller's send period)";
    }
  } else if (b.rate_hz > 100) {
    return "rate_hz: KST DirectServo streams at 1 to 100 Hz";
  }
  const auto calibration = [&]() -> std::string {
    if (b.calibration_heading_rad) return "";
    return "imu_suit.calibration_heading_deg: required by the cell (the heading the person faces in the "
           "calibration pose)";
  };
  bool laser = false, tracker = false, suit = false;
  for (const Device& d : b.devices.list) {
    if (d.name == "robot") continue;
    if (d.type == DeviceType::flexisoft_gcan) {
      if (d.name != "safety") return "devices." + d.name + ": the safety controller's gateway is named safety";
      continue;
    }
    if (d.type == DeviceType::sick_tim) {
      if (d.name != "laser") return "devices." + d.name + ": the laser scanner is named laser";
      if (!b.floor_z_m) return "floor_z_m: required with a laser (the floor in the robot base frame)";
      laser = true;
      continue;
    }
    if (d.name != "imu") return "devices." + d.name + ": the worn sensor is named imu";
    const std::string type = to_string(d.type);
    if (b.imu_link != type) return "devices.imu: the imu is " + type + ", but imu_suit.link is " + b.imu_link;
    if (std::string e = calibration(); !e.empty()) return e;
    (d.type == DeviceType::liberty ? tracker : suit) = true;
  }
  if (suit && !laser) {
    return "devices.imu: an IMU suit needs the laser (devices.laser) to place the wearer (the suit gives the "
           "posture, the scanner the base)";
  }
  if (laser && tracker) return "devices: the laser or the Liberty tracker in this version, not both";
  if (!laser && !tracker) {
    return "devices: no person sensor (a cell that sees nobody has not proven that nobody is there)";
  }
  return "";
}

int run(const RunOptions& o) {
  const hal::Clock& clock = hal::monotonic_clock();
  Log log;
  std::string error;
  if (!log.open(o.log_dir, error)) {
    std::fprintf(stderr, "sidestep-cell: %s\n", error.c_str());
    return cli::code(cli::Exit::failed);
  }
  OperatorLines operator_lines;
  if (!operator_lines.open(o.read_stdin, o.operator_fifo, error)) {
    std::fprintf(stderr, "sidestep-cell: %s\n", error.c_str());
    return cli::code(cli::Exit::failed);
  }
  {
    // What the replay page (sidestep-replay) and plot.py read beside the trace.
    std::ofstream nom(o.log_dir + "/nominal_path.csv");
    nom << "x_m,y_m,z_m\n";
    for (const auto& seg : o.board.path) {
      for (int k = 0; k <= 20; ++k) {
        const Vec3<double> p = seg.at(seg.length_m() * k / 20.0);
        nom << p.x() << ',' << p.y() << ',' << p.z() << '\n';
      }
    }
    const nlohmann::json scene = {{"floor_z_m", o.board.floor_z_m ? nlohmann::json(*o.board.floor_z_m) : nullptr}};
    std::ofstream(o.log_dir + "/scene.json") << scene.dump() << "\n";
  }
  const RobotModel<double, 7> model =
      make_iiwa<double>(o.board.variant, o.board.flange, Frame<double>::translation(o.board.tool_m));
  RobotSide robot = make_robot(o.board, *o.board.devices.find("robot"), model, clock);
  if (robot.link == nullptr) {
    std::fprintf(stderr, "sidestep-cell: %s\n", robot.error.c_str());
    return cli::code(cli::Exit::cannot_connect);
  }
  // The person source the RT thread reads (check_board): the laser, the
  // tracker, or the suit on the laser's base (the laser then runs as its input).
  std::unique_ptr<LaserThread> laser;
  std::unique_ptr<SourceThread> worn;
  if (const Device* d = o.board.devices.find("laser")) laser = std::make_unique<LaserThread>(o.board, *d, clock);
  if (const Device* d = o.board.devices.find("imu")) {
    if (d->type == DeviceType::liberty) {
      worn = std::make_unique<TrackerThread>(o.board, *d, clock);
    } else {
      worn = std::make_unique<SuitThread>(o.board, *d, clock, *laser);
    }
  }
  SourceThread* source = worn ? worn.get() : laser.get();
  std::unique_ptr<SafetyThread> safety;
  if (const Device* d = o.board.devices.find("safety")) safety = std::make_unique<SafetyThread>(o.board, *d, clock);
  std::vector<IoThread*> threads;
  for (IoThread* t : {static_cast<IoThread*>(laser.get()), static_cast<IoThread*>(worn.get()),
                      static_cast<IoThread*>(safety.get())}) {
    if (t != nullptr) threads.push_back(t);
  }
  std::atomic<bool> ack{false}, end{false}, io_stop{false}, rt_done{false};
  auto rt = std::make_unique<RtLoop>(o, robot, source, safety.get(), clock, ack, end);
  if (const std::string e = rt->make(); !e.empty()) {
    std::fprintf(stderr, "sidestep-cell: %s\n", e.c_str());
    return cli::code(cli::Exit::usage);
  }
  const std::int64_t t0 = clock.now_ns();
  for (IoThread* t : threads) t->start(o.board.devices.layout.io_cpu, io_stop);
  std::thread rt_thread([&] {
    rt->run(t0);
    rt_done = true;
  });
  // The main thread: the end conditions, the operator's word, the log.
  EventRing main_events;  // the operator's lines
  TraceRecord tr;
  EventRecord ev;
  auto sc = std::make_unique<SceneRecord>();
  std::vector<EventRecord> batch;  // the main thread's: events of all threads, in time order
  batch.reserve(2048);
  const auto drain = [&] {
    while (rt->events().pop(ev)) batch.push_back(ev);
    while (main_events.pop(ev)) batch.push_back(ev);
    for (IoThread* t : threads) {
      while (t->events().pop(ev)) batch.push_back(ev);
    }
    std::stable_sort(batch.begin(), batch.end(),
                     [](const EventRecord& a, const EventRecord& b) { return a.t_ns < b.t_ns; });
    for (const EventRecord& e : batch) log.write(e, t0);
    batch.clear();
    while (rt->trace().pop(tr)) log.write(tr, t0);
    while (rt->scene().pop(*sc)) log.write(*sc, t0);
    log.flush();
  };
  // Resident memory once a second (memory.csv): a soak's memory stays flat.
  std::vector<std::pair<double, long>> rss;
  rss.reserve(8192);
  std::int64_t next_rss = t0;
  while (!rt_done.load()) {
    if (const std::int64_t now = clock.now_ns(); now >= next_rss) {
      next_rss += 1000 * kMs;
      if (rss.size() < rss.capacity()) rss.emplace_back(static_cast<double>(now - t0) * 1e-9, resident_kb());
    }
    if (cli::stop_requested() || (o.duration_s > 0 && clock.now_ns() - t0 > std::llround(o.duration_s * 1e9))) {
      end = true;
    }
    if (operator_lines.any()) {
      const Commands c = operator_lines.read(20);
      if (c.ack) ack = true;
      if (c.calibrate && source) {
        put_event(main_events, clock.now_ns(), "operator", "calibrate", "");
        source->request_calibration();
      }
      if (c.unknown > 0)
        put_event(main_events, clock.now_ns(), "operator", "unknown_line", "neither ack nor calibrate");
    } else {
      clock.sleep_until_ns(clock.now_ns() + 20 * kMs);
    }
    drain();
  }
  rt_thread.join();
  io_stop = true;
  for (IoThread* t : threads) t->join();
  drain();
  const RtFigures& f = rt->figures();
  nlohmann::json s = {
      {"board", o.board.board_name},
      {"end", f.end},
      {"exit_code", f.exit_code},
      {"t0_monotonic_ns", t0},  // the log's times count from here (CLOCK_MONOTONIC)
      // The stopping time the supervisor's S_p assumes (the stop ramp, the
      // shaper's braking) and the shaper's lag: every stop must bring the
      // command to rest within it (CellController::stop_budget_s).
      {"stopping_budget_s", rt->stopping_budget_s()},
      // What the cell assumes about a person it cannot see (core/person_policy.hpp).
      {"person_policy",
       {{"timeout_s", double(o.board.cell.person.timeout_ns) * 1e-9},
        {"sensor_timeout_s", double(o.board.cell.person.sensor_timeout_ns) * 1e-9},
        {"speed_mps", o.board.cell.person.speed_mps}}},
      // The person estimate's bounds the cell adds to d_cr (boards::estimate_bounds).
      {"estimate",
       {{"error_m", rt->estimate().error_m},
        {"latency_s", double(rt->estimate().latency_ns) * 1e-9},
        // A worn sensor's own timeout (its segment a reach sphere after it; a stop after person_policy.timeout_s more).
        {"sensor_timeout_s",
         double(source->sensor() == boards::PersonSensor::tracker ? o.board.tracker.timeout_ns
                                                                  : o.board.imu_suit.imu_timeout_ns) *
             1e-9}}},
      {"robot",
       {{"link", to_string(o.board.devices.find("robot")->type)},
        {"commands_sent", robot.link->stats().commands_sent},
        {"commands_rejected", robot.link->stats().commands_rejected},
        {"stale_targets", robot.link->stats().stale_targets},
        {"epochs", robot.link->stats().epochs},
        {"link_losses", f.link_losses},
        {"restarts", f.restarts}}},
      {"cycles", f.cycles},
      {"cycle_timeouts", f.timeouts},
      {"overruns", f.overruns},
      {"rt_allocations", f.rt_allocations},
      {"sends_refused", f.sends_refused},
      {"acks", {{"restarted", f.acks_restarted}, {"refused", f.acks_refused}}},
      {"stop_reasons", stop_reasons(f)},
      {"latency",
       {{"step", f.step.json()},
        {"turnaround", f.turnaround.json()},
        {"cycle_interval", f.interval.json()},
        {"wake_jitter", f.wake_jitter.json()},
        {"sensor_to_command", f.sensor_to_command.json()}}},
      {"records",
       {{"trace_rows", log.rows()},
        {"events", log.events()},
        {"trace_dropped", rt->trace().dropped()},
        {"scene_dropped", rt->scene().dropped()},
        {"events_dropped", events_dropped(*rt, threads)}}},
      {"foreign_datagrams", f.foreign_datagrams},
      {"fri", robot.fri == nullptr ? nlohmann::json(nullptr) : fri_stats(robot.fri->client_stats())},
      // The simulation's names, for plot.py and the replay page: the
      // distances are the cell's own estimate (the world's truth is not
      // the cell's to know).
      {"scenario", o.board.board_name},
      {"strategy", "avoid"},
      {"rate_hz", o.board.rate_hz},
      {"human_source", human_source_name(source->sensor())},
      {"critical_distance_m", o.board.params.d_cr_m},
      {"min_distance_m", f.min_d_min_m},
      {"steps_below_critical", f.cycles_below_d_cr},
      {"passed", f.exit_code == 0},
  };
  {
    std::ofstream mem(o.log_dir + "/memory.csv");
    mem << "t_s,rss_kb\n";
    long rss_max = -1;
    for (const auto& [t, kb] : rss) {
      mem << t << ',' << kb << '\n';
      rss_max = std::max(rss_max, kb);
    }
    s["memory"] = {{"samples", rss.size()},
                   {"rss_kb_first", rss.empty() ? -1 : rss.front().second},
                   {"rss_kb_last", rss.empty() ? -1 : rss.back().second},
                   {"rss_kb_max", rss_max}};
  }
  write_histograms(o.log_dir + "/latency_histogram.csv", f);
  s["task_cycles"] = f.task_cycles;
  s["trace_every"] = o.trace_every;
  s["person_source"] = source->stats();
  if (worn && laser) s["laser"] = laser->stats();
  if (safety) s["safety"] = safety->stats();
  std::ofstream(o.log_dir + "/summary.json") << s.dump(2) << "\n";
  std::ofstream caps(o.log_dir + "/human_at_closest.csv");
  caps << "ax_m,ay_m,az_m,bx_m,by_m,bz_m,radius_m\n";
  for (int i = 0; i < rt->closest().size(); ++i) {
    const Capsule<double>& c = rt->closest()[i];
    caps << c.a.x() << ',' << c.a.y() << ',' << c.a.z() << ',' << c.b.x() << ',' << c.b.y() << ',' << c.b.z() << ','
         << c.radius << '\n';
  }
  std::fprintf(stderr, "sidestep-cell: %s after %llu cycles; log in %s (trace.csv, events.jsonl, summary.json)\n",
               f.end.c_str(), static_cast<unsigned long long>(f.cycles), o.log_dir.c_str());
  return f.exit_code;
}

}  // namespace sidestep::cell
