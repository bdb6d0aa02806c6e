#include "imu_suit.hpp"

#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "polhemus_liberty/emulator/emulator.hpp"
#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/drivers/xsens_xbus/session.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sim.hpp"
#include "technaid_can/emulator/emulator.hpp"
#include "xsens_xbus/emulator/emulator.hpp"

namespace sidestep::sim {

namespace {

namespace tc = drivers::technaid_can;
namespace xb = drivers::xsens_xbus;
namespace lib = drivers::polhemus_liberty;
using Qd = Eigen::Quaterniond;

constexpr std::int64_t kMs = 1'000'000;
/// The bus clock at t = 0: the suit's check (100 ms), settle (100 ms) and
/// calibration (6.5 s) are over by then.
constexpr std::int64_t kStartupNs = 7'000'000'000;
/// The suit's navigation frame: its heading in the robot base frame (the
/// estimator is told it to within the board's nav_heading_error_deg).
constexpr double kNavHeadingRad = 0.4;

/// Seeded uniform numbers in [0, 1).
double uniform(std::uint64_t& state) {
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return double(state >> 11) / double(1ULL << 53);
}

/// The slow part of an IMU's orientation error at t: a filtered AHRS errs
/// at low frequencies (bias, the filter's lag), so the error's axis wanders
/// and its angle swings between 0 and `max_rad` at rates of 0.2 to 1.5
/// rad/s, fixed per sensor.
Qd slow_error(const SensorErrorPath& e, double max_rad, double t) {
  const double az = e.az0 + e.az_rate * t;
  const double el = e.el_amp * std::sin(e.el_rate * t);
  const V3 axis(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  return Qd(Eigen::AngleAxisd(max_rad * 0.5 * (1.0 + std::sin(e.mag_rate * t + e.mag_phase)), axis));
}

/// A sensor's error path: its rates and phases, seeded.
SensorErrorPath random_error_path(std::uint64_t& state) {
  constexpr double kTwoPi = 6.28318530717958647692;
  SensorErrorPath e;
  e.az0 = kTwoPi * uniform(state);
  e.az_rate = 0.2 + 0.8 * uniform(state);
  e.el_amp = 1.2 * uniform(state);
  e.el_rate = 0.2 + 0.8 * uniform(state);
  e.mag_rate = 0.3 + 1.2 * uniform(state);
  e.mag_phase = kTwoPi * uniform(state);
  return e;
}

/// A rotation by at most `max_rad` (uniform) about a random axis.
Qd random_rotation(std::uint64_t& state, double max_rad) {
  const double x = uniform(state) - 0.5, y = uniform(state) - 0.5, z = uniform(state) - 0.5;
  return Qd(Eigen::AngleAxisd(max_rad * uniform(state), V3(x, y, z).normalized()));
}

Qd yaw(double a) { return Qd(Eigen::AngleAxisd(a, V3::UnitZ())); }

/// An arm segment's orientation in the world: its -z axis along `dir`, no
/// twist relative to the body (yaw `psi`).
Qd arm_orientation(double psi, const V3& dir) {
  const V3 local = yaw(-psi) * dir;
  return yaw(psi) * Qd::FromTwoVectors(V3(0, 0, -1), local);
}

/// A stream that counts the bytes through it: the lockstep barrier
/// compares what one end of a pty wrote with what the other end read.
class CountingStream final : public hal::ByteStream {
 public:
  explicit CountingStream(hal::FdStream& inner) noexcept : inner_(inner) {}
  [[nodiscard]] hal::IoResult read_some(std::span<std::uint8_t> buf, std::int64_t timeout_ns) noexcept override {
    const hal::IoResult r = inner_.read_some(buf, timeout_ns);
    if (r.ok()) read += r.bytes;
    return r;
  }
  [[nodiscard]] hal::IoResult write_all(std::span<const std::uint8_t> data, std::int64_t timeout_ns) noexcept override {
    const hal::IoResult r = inner_.write_all(data, timeout_ns);
    written += r.ok() ? data.size() : r.bytes;
    return r;
  }
  [[nodiscard]] bool is_open() const noexcept override { return inner_.is_open(); }
  void close() noexcept override { inner_.close(); }
  [[nodiscard]] hal::IoResult reopen(std::int64_t timeout_ns) noexcept override { return inner_.reopen(timeout_ns); }
  [[nodiscard]] int fd() const noexcept { return inner_.fd(); }
  std::uint64_t read = 0, written = 0;

 private:
  hal::FdStream& inner_;
};

/// Waits (real time) up to 50 ms for `fd` to have bytes.
bool wait_readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 50) > 0;
}

}  // namespace

/// A device of the suit on its own pty: the emulator on the master side,
/// the driver's session on the slave (opened by path, as /dev/rfcommN or
/// /dev/ttyUSB0), both ends counted for the lockstep. The Xbus suit has
/// one per MTi; the Liberty one tracker for all five sensors.
struct PtyDevice {
  char path[128]{};
  std::unique_ptr<hal::FdStream> device_fd;
  std::unique_ptr<hal::SerialStream> host_fd;
  std::unique_ptr<CountingStream> device, host;
  std::unique_ptr<xb::Emulator> xbus_emu;
  std::unique_ptr<xb::Session> xbus;
  std::unique_ptr<lib::Emulator> liberty_emu;
  std::unique_ptr<lib::Session> liberty;

  /// Opens the pty and both ends; "" or what failed.
  std::string open(const hal::Clock& clock, int baud) {
    int master = -1, slave = -1;
    if (openpty(&master, &slave, path, nullptr, nullptr) != 0) return "sensors: cannot open a pty for the IMU suit";
    device_fd = std::make_unique<hal::FdStream>(master, clock);
    host_fd = std::make_unique<hal::SerialStream>(clock);
    const bool opened = host_fd->open(path, baud).ok();
    ::close(slave);
    if (!opened) return std::string("sensors: cannot open ") + path;
    device = std::make_unique<CountingStream>(*device_fd);
    host = std::make_unique<CountingStream>(*host_fd);
    return "";
  }
  void poll_device() {
    if (xbus_emu) xbus_emu->poll(0);
    if (liberty_emu) liberty_emu->poll(0);
  }
};

Qd mounting(int site) {
  const V3 axis = V3(1.0, 0.3 * site - 0.5, 0.7).normalized();
  return Qd(Eigen::AngleAxisd(0.6 + 0.45 * site, axis));
}

void segment_frames(const HumanScript& person, double t, bool calibrating, CalibrationPose pose_kind,
                    double heading_rad, const std::array<Qd, kBodyImus>* posture_error,
                    std::array<Vec3<double>, kBodyImus>& root, std::array<Qd, kBodyImus>& world) {
  const HumanBodyPose<double> pose = human_pose_at(person, calibrating ? 0.0 : t);
  const HumanSkeleton<double> k = skeleton_from_pose(person.dims, pose);
  // Each segment's proximal end: where the tracker's sensors hang from.
  root[int(ImuSite::chest)] = k.torso_bottom;
  for (int side = 0; side < 2; ++side) {
    const std::size_t upper = side == 0 ? std::size_t(ImuSite::left_upper_arm) : std::size_t(ImuSite::right_upper_arm);
    root[upper] = k.shoulder[side];
    root[upper + 1] = k.elbow[side];
  }
  if (calibrating) {
    // The calibration pose facing the commissioned heading, each segment
    // off by its posture error.
    for (int i = 0; i < kBodyImus; ++i) {
      const Qd off = posture_error != nullptr ? (*posture_error)[std::size_t(i)] : Qd::Identity();
      world[std::size_t(i)] = off * yaw(heading_rad) * body_detail::calibration_orientation<double>(pose_kind, i);
    }
    return;
  }
  world[int(ImuSite::chest)] = yaw(pose.yaw_rad);  // the model's torso is upright
  for (int side = 0; side < 2; ++side) {
    const std::size_t upper = side == 0 ? std::size_t(ImuSite::left_upper_arm) : std::size_t(ImuSite::right_upper_arm);
    world[upper] = arm_orientation(pose.yaw_rad, (k.elbow[side] - k.shoulder[side]).normalized());
    world[upper + 1] = arm_orientation(pose.yaw_rad, (k.hand[side] - k.elbow[side]).normalized());
  }
}

ImuHuman::ImuHuman(const Scenario& s, double error_budget_m, ImuLink link)
    : person_(s.humans.front()),
      error_budget_m_(error_budget_m),
      laser_error_m_(s.laser.error_bound_m),
      clock_(std::make_unique<hal::ManualClock>()) {
  if (link == ImuLink::xbus_pty) {
    for (int i = 0; i < kBodyImus && setup_error_.empty(); ++i) {
      auto m = std::make_unique<PtyDevice>();
      setup_error_ = m->open(*clock_, 921600);
      if (!setup_error_.empty()) break;
      xb::EmulatorConfig ec;
      ec.device_id = 0x037003F8U + std::uint32_t(i);
      m->xbus_emu = std::make_unique<xb::Emulator>(ec, *m->device, *clock_);
      xb::SessionConfig sc;
      sc.rate_hz = 100;
      m->xbus = std::make_unique<xb::Session>(sc, *m->host, *clock_);
      ptys_.push_back(std::move(m));
    }
  } else if (link == ImuLink::liberty_pty) {
    // One Liberty, its five sensors on stations 1..5 (ImuSite order),
    // continuous at 240 Hz; the source where the board's tracker says.
    auto m = std::make_unique<PtyDevice>();
    setup_error_ = m->open(*clock_, 115200);
    if (setup_error_.empty()) {
      lib::EmulatorConfig ec;
      ec.stations = (1U << kBodyImus) - 1U;
      m->liberty_emu = std::make_unique<lib::Emulator>(ec, *m->device, *clock_);
      lib::SessionConfig sc;
      sc.stations = ec.stations;
      m->liberty = std::make_unique<lib::Session>(sc, *m->host, *clock_);
      ptys_.push_back(std::move(m));
    }
  }
  if (link == ImuLink::technaid_can) {
    // Five Tech-IMUs, NID 1..5 (ImuSite order), on an in-process bus.
    bus_ = std::make_unique<hal::CanLoopback>(*clock_, false);
    tc::SessionConfig sc;
    tc::EmulatorConfig ec;
    for (int i = 0; i < kBodyImus; ++i) {
      sc.imus[std::size_t(i)] = tc::ImuConfig{std::uint8_t(i + 1), tc::Code::quaternion};
      ec.imus[std::size_t(i)].nid = std::uint8_t(i + 1);
    }
    sc.imu_count = ec.imu_count = kBodyImus;
    emu_ = std::make_unique<tc::Emulator>(ec, *bus_->attach(), *clock_);
    session_ = std::make_unique<tc::Session>(sc, *bus_->attach(), *clock_);
  }
  // The board's error model (imu_suit keys), and the errors it allows,
  // rendered: each sample's (render), the person's posture in the
  // calibration pose, a fixed deviation per segment, and the navigation
  // heading the estimator is told.
  BodyEstimateConfig<double> bc = s.imu_suit;
  bc.body = person_.dims;
  bc.floor_z_m = person_.keyframes.empty() ? 0.0 : person_.keyframes.front().pose.floor_z_m;
  bc.error_budget_m = error_budget_m_;
  calibration_pose_ = bc.calibration_pose;
  calibration_heading_rad_ = s.calibration_heading_rad.value_or(human_pose_at(person_, 0.0).yaw_rad);
  sample_error_rad_ = bc.imu_angle_error_rad;
  std::uint64_t setup_state = 0xca1b;
  for (Qd& q : posture_error_) q = random_rotation(setup_state, bc.calibration_pose_error_rad);
  bc.nav_heading_rad = kNavHeadingRad + (2.0 * uniform(setup_state) - 1.0) * bc.nav_heading_error_rad;
  for (SensorErrorPath& e : sensor_error_) e = random_error_path(setup_state);
  suit_ = std::make_unique<boards::ImuSuitSource>(bc);
  if (link != ImuLink::liberty_pty) return;
  // The tracker: the board's source pose and error model; rendered, each
  // sensor off its commissioned place by a fixed offset, each segment off
  // the calibration pose by a fixed rotation, each record's position and
  // orientation off by a slowly wandering error (as the IMUs').
  TrackerBodyConfig<double> tc = s.tracker;
  tc.body = person_.dims;
  calibration_pose_ = tc.calibration_pose;
  sample_error_rad_ = tc.angle_error_rad;
  position_error_m_ = tc.position_error_m;
  source_q_ = tc.source_orientation;
  source_p_ = tc.source_position_m;
  std::uint64_t tracker_state = 0x7ac4;
  for (Qd& q : posture_error_) q = random_rotation(tracker_state, tc.calibration_pose_error_rad);
  for (int i = 0; i < kBodyImus; ++i) {
    const Qd dir = random_rotation(tracker_state, 3.14159265358979323846);
    mount_true_[std::size_t(i)] =
        tc.mount_m[std::size_t(i)] + dir * V3::UnitX() * (tc.mount_error_m * uniform(tracker_state));
  }
  for (SensorErrorPath& e : position_error_) e = random_error_path(tracker_state);
  tracker_ = std::make_unique<boards::TrackerSource>(tc);
  if (!tracker_->ok()) setup_error_ = "sensors: the board's tracker model is invalid";
}

ImuHuman::~ImuHuman() = default;

void ImuHuman::render(double t) {
  std::array<V3, kBodyImus> root;
  std::array<Qd, kBodyImus> world;
  segment_frames(person_, t, calibrating_, calibration_pose_, calibration_heading_rad_, &posture_error_, root, world);
  for (int i = 0; i < kBodyImus; ++i) {
    // The board's angle_error_deg at most: 95 % of it slow (slow_error),
    // 5 % white (seeded, a random axis per sample). A white error of the
    // whole degree would differentiate into hand speeds of metres per
    // second (the estimator's rates come from successive orientations).
    const Qd err = slow_error(sensor_error_[std::size_t(i)], 0.95 * sample_error_rad_, t) *
                   random_rotation(noise_state_, 0.05 * sample_error_rad_);
    if (tracker_) {
      // The sensor at its true place on the segment, in the source's
      // frame, its position off by up to position_error_m (slow, as the
      // orientation's).
      const V3 w = root[std::size_t(i)] + world[i] * mount_true_[std::size_t(i)];
      const V3 off = slow_error(position_error_[std::size_t(i)], 3.0, t) * V3::UnitX() * 0.5 *
                     (1.0 + std::sin(position_error_[std::size_t(i)].mag_rate * 1.3 * t));
      const V3 p = source_q_.conjugate() * (w - source_p_) + position_error_m_ * off;
      const Qd q = (err * source_q_.conjugate() * world[i] * mounting(i).conjugate()).normalized();
      ptys_.front()->liberty_emu->set_pose(i + 1, {p.x(), p.y(), p.z()}, {q.w(), q.x(), q.y(), q.z()});
      continue;
    }
    const Qd q = (err * yaw(-kNavHeadingRad) * world[i] * mounting(i).conjugate()).normalized();
    if (!ptys_.empty()) {
      // The MTi's ENU frame is the suit's navigation frame here.
      ptys_[std::size_t(i)]->xbus_emu->set_motion({q.w(), q.x(), q.y(), q.z()}, {0.0, 0.0, 9.81}, {0.0, 0.0, 0.0});
      continue;
    }
    emu_->set_quaternion(std::size_t(i), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  }
}

void ImuHuman::drain() {
  for (;;) {
    const tc::Event e = session_->poll(0);
    if (e == tc::Event::none) return;
    if (e != tc::Event::sample) continue;
    const tc::Sample& s = session_->sample();
    if (dropped(s.t_ns)) continue;
    if (suit_->take(s, t0_ns_) == SampleStatus::accepted) ++stats_.samples;
  }
}

void ImuHuman::drain_pty(std::size_t i) {
  PtyDevice& m = *ptys_[i];
  if (m.liberty) {
    for (;;) {
      const lib::Event e = m.liberty->poll(0);
      if (e == lib::Event::none) return;
      if (e != lib::Event::sample) continue;
      if (dropped(m.liberty->sample().t_ns)) continue;
      if (tracker_ && tracker_->take(m.liberty->sample(), t0_ns_) == SampleStatus::accepted) ++stats_.samples;
    }
  }
  for (;;) {
    const xb::Event e = m.xbus->poll(0);
    if (e == xb::Event::none) return;
    if (e != xb::Event::sample) continue;
    if (dropped(m.xbus->sample().t_ns)) continue;
    if (suit_->take(static_cast<ImuSite>(i), m.xbus->sample(), t0_ns_) == SampleStatus::accepted) ++stats_.samples;
  }
}

void ImuHuman::step_ptys() {
  clock_->advance_ns(kMs);
  render(double(clock_->now_ns() - t0_ns_) / 1e9);
  // The host's requests, then every byte of them read by the device, the
  // device's answers and samples, then every byte of those read by the
  // host: each pty is empty at the end of the step, whatever the kernel's
  // timing, so the run is deterministic.
  for (std::size_t i = 0; i < ptys_.size(); ++i) drain_pty(i);
  for (auto& m : ptys_) {
    for (int waits = 0; m->device->read < m->host->written; ++waits) {
      if (waits == 20) {
        ++stats_.lockstep_timeouts;
        break;
      }
      if (m->device->read < m->host->written && !wait_readable(m->device->fd())) continue;
      m->poll_device();
    }
    m->poll_device();
  }
  for (std::size_t i = 0; i < ptys_.size(); ++i) {
    PtyDevice& m = *ptys_[i];
    drain_pty(i);
    for (int waits = 0; m.host->read < m.device->written; ++waits) {
      if (waits == 20) {
        ++stats_.lockstep_timeouts;
        break;
      }
      (void)wait_readable(m.host->fd());
      drain_pty(i);
    }
  }
}

bool ImuHuman::streaming() const {
  if (ptys_.empty()) return session_->state() == tc::State::streaming;
  return std::all_of(ptys_.begin(), ptys_.end(), [](const auto& m) {
    return m->liberty ? m->liberty->state() == lib::State::streaming : m->xbus->state() == xb::State::streaming;
  });
}

void ImuHuman::step_bus() {
  if (!ptys_.empty()) {
    step_ptys();
    return;
  }
  clock_->advance_ns(kMs);
  render(double(clock_->now_ns() - t0_ns_) / 1e9);
  drain();  // the poll goes out
  emu_->poll(0);
  drain();  // the replies come in
}

std::string ImuHuman::start() {
  if (!setup_error_.empty()) return setup_error_;
  t0_ns_ = kStartupNs;
  calibrating_ = true;
  // The tracker calibrates 0.2 s before t = 0 and the person then takes
  // the script's first pose, so that its first estimate is of that pose.
  // (The IMU suit's estimate waits for the laser's first base anyway.)
  const std::int64_t cal_ns = tracker_ ? kStartupNs - 200 * kMs : kStartupNs;
  while (clock_->now_ns() < cal_ns) step_bus();
  if (!streaming()) {
    if (!ptys_.empty()) {
      return ptys_.front()->liberty ? "sensors: the Liberty did not start within 7 s"
                                    : "sensors: the Xbus suit did not start within 7 s";
    }
    return std::string("sensors: the IMU suit did not start within 7 s (state ") + tc::to_string(session_->state()) +
           ")";
  }
  // The calibration step: the commissioned pose and heading, not a measured yaw.
  const CalibrationStatus cal = tracker_ ? tracker_->calibrate(calibration_heading_rad_, cal_ns - t0_ns_)
                                         : suit_->calibrate(calibration_heading_rad_, 0);
  if (cal != CalibrationStatus::ok) return "sensors: the calibration failed";
  calibrating_ = false;
  while (clock_->now_ns() < kStartupNs) step_bus();
  stats_.startup_s = double(kStartupNs) / 1e9;
  return "";
}

void ImuHuman::update(double t) {
  const std::int64_t target = t0_ns_ + std::llround(t * 1e9);
  while (clock_->now_ns() + kMs <= target) step_bus();
  if (!ptys_.empty()) {
    stats_.missed = stats_.checksum_errors = stats_.implausible = 0;
    for (const auto& m : ptys_) {
      if (m->liberty) {
        // The Liberty's records carry no checksum: its framing errors count here.
        const lib::SessionStats& st = m->liberty->stats();
        stats_.missed += st.missed;
        stats_.implausible += st.implausible + st.parse_errors + st.other_stations + st.device_errors;
        stats_.checksum_errors += m->liberty->framing().header_errors + m->liberty->framing().garbage_bytes;
        continue;
      }
      stats_.missed += m->xbus->stats().missed;
      stats_.implausible += m->xbus->stats().parse_errors;
      stats_.checksum_errors += m->xbus->framing().checksum_errors;
    }
    return;
  }
  const tc::SessionStats& st = session_->stats();
  stats_.polls = st.polls_sent;
  stats_.no_reply = st.no_reply;
  stats_.incomplete = st.incomplete + st.misaligned;  // a round short of its sample, or with a frame too many
  stats_.implausible = st.bad_values;
}

void ImuHuman::base(double t, const Vec2<double>& p, const Vec2<double>& v) {
  if (!tracker_) (void)suit_->base(p, v, laser_error_m_, std::llround(t * 1e9));  // the tracker needs no laser
}

const CalibrationResult<double>& ImuHuman::calibration() const {
  return tracker_ ? tracker_->calibration() : suit_->calibration();
}

SensorReport ImuHuman::observe(double t, int body, ObstacleSet<double>& out, BodyEstimate<double>& e) const {
  const std::int64_t t_ns = std::llround(t * 1e9);
  return tracker_ ? tracker_->observe(t_ns, body, out, e) : suit_->observe(t_ns, body, out, e);
}

void ImuHuman::score(const BodyEstimate<double>& e, const ObstacleSet<double>& truth, int first) {
  ++stats_.steps_estimated;
  const V3 hip_e = e.point[int(BodyPoint::hip)];
  const V3 hip_t = truth[first + int(HumanPart::torso_head)].a;
  // The tracker has no base: its endpoints count against the whole bound.
  const double base_err = tracker_ ? 0.0 : e.point_error_m[int(BodyPoint::hip)];
  bool conservative = false;
  for (int k = 0; k < kHumanCapsules; ++k) {
    if (e.state[k] != SegmentState::measured) {
      conservative = true;
      continue;
    }
    const Capsule<double>& c = truth[first + k];
    const double err = std::max((e.capsules[k].a - c.a).norm(), (e.capsules[k].b - c.b).norm());
    const double chain = tracker_ ? err
                                  : std::max(((e.capsules[k].a - hip_e) - (c.a - hip_t)).norm(),
                                             ((e.capsules[k].b - hip_e) - (c.b - hip_t)).norm());
    stats_.endpoint_errors_m.push_back(err);
    stats_.bounds_m.push_back(e.capsule_error_m[k]);
    if (err > e.capsule_error_m[k]) ++stats_.bound_exceeded;
    if (chain > e.capsule_error_m[k] - base_err + 1e-9) ++stats_.chain_bound_exceeded;
  }
  if (conservative) ++stats_.steps_conservative;
}

}  // namespace sidestep::sim
