#include "imu_suit.hpp"

#include <algorithm>
#include <cmath>

#include "sidestep/hal/can_bus.hpp"
#include "sim.hpp"
#include "technaid_can/emulator/emulator.hpp"

namespace sidestep::sim {

namespace {

namespace tc = drivers::technaid_can;
using Qd = Eigen::Quaterniond;

constexpr std::int64_t kMs = 1'000'000;
/// The bus clock at t = 0: the suit's check (100 ms), settle (100 ms) and
/// calibration (6.5 s) are over by then.
constexpr std::int64_t kStartupNs = 7'000'000'000;
/// The suit's navigation frame: its heading in the robot base frame (known
/// at calibration to within nav_heading_error_rad).
constexpr double kNavHeadingRad = 0.4;
/// Each sample's orientation error, at most (uniform, random axis): the
/// Tech-IMU's 1 deg of the reference, as the estimator is configured.
constexpr double kImuErrorRad = 0.0175;

Qd yaw(double a) { return Qd(Eigen::AngleAxisd(a, V3::UnitZ())); }

/// How each IMU sits on its segment: fixed, different for every sensor
/// (segment to sensor).
Qd mounting(int site) {
  const V3 axis = V3(1.0, 0.3 * site - 0.5, 0.7).normalized();
  return Qd(Eigen::AngleAxisd(0.6 + 0.45 * site, axis));
}

/// An arm segment's orientation in the world: its -z axis along `dir`, no
/// twist relative to the body (yaw `psi`).
Qd arm_orientation(double psi, const V3& dir) {
  const V3 local = yaw(-psi) * dir;
  return yaw(psi) * Qd::FromTwoVectors(V3(0, 0, -1), local);
}

}  // namespace

ImuHuman::ImuHuman(const Scenario& s, double error_budget_m)
    : person_(s.humans.front()),
      error_budget_m_(error_budget_m),
      laser_error_m_(s.laser.error_bound_m),
      clock_(std::make_unique<hal::ManualClock>()) {
  bus_ = std::make_unique<hal::CanLoopback>(false, *clock_);
  tc::SessionConfig sc;
  tc::EmulatorConfig ec;
  for (int i = 0; i < kBodyImus; ++i) {
    sc.imus[std::size_t(i)] = tc::ImuConfig{std::uint8_t(i + 1), tc::Code::quaternion};
    ec.imus[std::size_t(i)].nid = std::uint8_t(i + 1);
  }
  sc.imu_count = ec.imu_count = kBodyImus;
  emu_ = std::make_unique<tc::Emulator>(ec, *bus_->attach(), *clock_);
  session_ = std::make_unique<tc::Session>(sc, *bus_->attach(), *clock_);
  BodyEstimateConfig<double> bc;
  bc.body = person_.dims;
  bc.floor_z_m = person_.keyframes.empty() ? 0.0 : person_.keyframes.front().pose.floor_z_m;
  bc.calibration_pose = CalibrationPose::n_pose;
  bc.nav_heading_rad = kNavHeadingRad;
  bc.imu_angle_error_rad = kImuErrorRad;
  bc.error_budget_m = error_budget_m_;
  estimator_ = std::make_unique<BodyEstimator<double>>(bc);
}

ImuHuman::~ImuHuman() = default;

void ImuHuman::render(double t) {
  HumanBodyPose<double> pose = human_pose_at(person_, n_pose_ ? 0.0 : t);
  if (n_pose_) pose.left = pose.right = ArmAngles<double>{};  // arms hanging, elbows straight
  const HumanSkeleton<double> k = skeleton_from_pose(person_.dims, pose);
  std::array<Qd, kBodyImus> world;
  world[int(ImuSite::chest)] = yaw(pose.yaw_rad);  // the model's torso is upright
  for (int side = 0; side < 2; ++side) {
    const int upper = side == 0 ? int(ImuSite::left_upper_arm) : int(ImuSite::right_upper_arm);
    world[upper] = arm_orientation(pose.yaw_rad, (k.elbow[side] - k.shoulder[side]).normalized());
    world[upper + 1] = arm_orientation(pose.yaw_rad, (k.hand[side] - k.elbow[side]).normalized());
  }
  for (int i = 0; i < kBodyImus; ++i) {
    // A seeded error of at most kImuErrorRad about a random axis.
    auto next = [&] {
      noise_state_ = noise_state_ * 6364136223846793005ULL + 1442695040888963407ULL;
      return double(noise_state_ >> 11) / double(1ULL << 53);
    };
    const V3 axis = V3(next() - 0.5, next() - 0.5, next() - 0.5).normalized();
    const Qd err(Eigen::AngleAxisd(kImuErrorRad * next(), axis));
    const Qd q = (err * yaw(-kNavHeadingRad) * world[i] * mounting(i).conjugate()).normalized();
    emu_->set_quaternion(std::size_t(i), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  }
}

void ImuHuman::drain() {
  for (;;) {
    const tc::Event e = session_->poll(0);
    if (e == tc::Event::none) return;
    if (e != tc::Event::sample) continue;
    const tc::Sample& s = session_->sample();
    const auto& q = s.m.quaternion_xyzw;
    const Quat<double> qd{double(q[3]), double(q[0]), double(q[1]), double(q[2])};
    if (estimator_->imu(static_cast<ImuSite>(s.index), qd, s.t_ns - t0_ns_) == SampleStatus::accepted) {
      ++stats_.samples;
    }
  }
}

void ImuHuman::step_bus() {
  clock_->advance_ns(kMs);
  render(double(clock_->now_ns() - t0_ns_) / 1e9);
  drain();  // the poll goes out
  emu_->poll(0);
  drain();  // the replies come in
}

std::string ImuHuman::start() {
  t0_ns_ = kStartupNs;
  n_pose_ = true;
  while (clock_->now_ns() < kStartupNs) step_bus();
  if (session_->state() != tc::State::streaming) {
    return std::string("sensors: the IMU suit did not start within 7 s (state ") + tc::to_string(session_->state()) +
           ")";
  }
  const HumanBodyPose<double> p0 = human_pose_at(person_, 0.0);
  if (estimator_->calibrate(p0.yaw_rad, 0) != CalibrationStatus::ok) return "sensors: the calibration failed";
  n_pose_ = false;
  stats_.startup_s = double(kStartupNs) / 1e9;
  return "";
}

void ImuHuman::update(double t) {
  const std::int64_t target = t0_ns_ + std::llround(t * 1e9);
  while (clock_->now_ns() + kMs <= target) step_bus();
  const tc::SessionStats& st = session_->stats();
  stats_.polls = st.polls_sent;
  stats_.no_reply = st.no_reply;
  stats_.incomplete = st.incomplete;
  stats_.implausible = st.bad_values;
}

void ImuHuman::base(double t, const Vec2<double>& p, const Vec2<double>& v) {
  (void)estimator_->base(p, v, laser_error_m_, std::llround(t * 1e9));
}

bool ImuHuman::estimate(double t, BodyEstimate<double>& out) const {
  estimator_->estimate(std::llround(t * 1e9), out);
  return out.valid;
}

void ImuHuman::score(const BodyEstimate<double>& e, const ObstacleSet<double>& truth, int first) {
  ++stats_.steps_estimated;
  const V3 hip_e = e.point[int(BodyPoint::hip)];
  const V3 hip_t = truth[first + int(HumanPart::torso_head)].a;
  const double base_err = e.point_error_m[int(BodyPoint::hip)];
  bool conservative = false;
  for (int k = 0; k < kHumanCapsules; ++k) {
    if (e.state[k] != SegmentState::measured) {
      conservative = true;
      continue;
    }
    const Capsule<double>& c = truth[first + k];
    const double err = std::max((e.capsules[k].a - c.a).norm(), (e.capsules[k].b - c.b).norm());
    const double chain = std::max(((e.capsules[k].a - hip_e) - (c.a - hip_t)).norm(),
                                  ((e.capsules[k].b - hip_e) - (c.b - hip_t)).norm());
    stats_.endpoint_errors_m.push_back(err);
    stats_.bounds_m.push_back(e.capsule_error_m[k]);
    if (err > e.capsule_error_m[k]) ++stats_.bound_exceeded;
    if (chain > e.capsule_error_m[k] - base_err + 1e-9) ++stats_.chain_bound_exceeded;
  }
  if (conservative) ++stats_.steps_conservative;
}

}  // namespace sidestep::sim
