#include "laser.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "sick_tim/emulator/emulator.hpp"
#include "scan_scene.hpp"
#include "sidestep/drivers/sick_tim/session.hpp"
#include "sidestep/hal/byte_stream.hpp"

namespace sidestep::sim {

namespace st = drivers::sick_tim;

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

LaserHuman::LaserHuman(const Scenario& s)
    : setup_(s.laser),
      floor_z_m_(s.humans.empty() || s.humans.front().keyframes.empty()
                     ? 0.0
                     : s.humans.front().keyframes.front().pose.floor_z_m),
      clock_(std::make_unique<hal::ManualClock>()),
      // The stream on the real clock, explicitly: its connect waits in real
      // time for the emulator thread; the session reads the simulation's clock.
      link_(std::make_unique<hal::TcpClient>(hal::monotonic_clock())),
      scan_(std::make_unique<st::Scan>()),
      people_(std::make_unique<LegData<double>>()),
      ranges_(st::kMaxPoints) {
  perception_.mount = {setup_.x_m, setup_.y_m, floor_z_m_ + setup_.height_above_floor_m, setup_.yaw_rad, false};
}

LaserHuman::~LaserHuman() {
  if (session_) session_->stop();
  if (emu_) emu_->stop();
}

std::string LaserHuman::start() {
  st::EmulatorConfig ec;
  ec.manual = true;
  emu_ = std::make_unique<st::Emulator>(ec, wall_);  // its own thread, on the wall clock (lockstep below)
  const std::uint16_t port = emu_->start();
  if (port == 0) return "laser: cannot start the scanner emulator on 127.0.0.1";
  st::SessionConfig sc;
  link_->set_target("127.0.0.1", port);
  sc.cola = setup_.cola_a ? st::Cola::a : st::Cola::b;
  // The driver runs on simulated time (a ManualClock the simulation sets):
  // its stale and reconnect deadlines are the real defaults, in sim time.
  // The link's own I/O waits are real (connecting to the emulator).
  session_ = std::make_unique<st::Session>(sc, *link_, *clock_);
  const std::int64_t end = wall_.now_ns() + 5000 * kMs;
  while (session_->state() != st::State::streaming && wall_.now_ns() < end) {
    const st::Event e = session_->poll(0);
    if (e == st::Event::rejected || e == st::Event::connect_failed) {
      return std::string("laser: the driver could not start: ") + session_->last_error();
    }
    if (e == st::Event::none) std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  if (session_->state() != st::State::streaming || !emu_->wait_streaming(2.0)) {
    return "laser: the driver did not reach streaming within 5 s";
  }
  return {};
}

void LaserHuman::update(double t, const HumanBodyPose<double>& truth, const Vec2<double>& truth_velocity) {
  clock_->set_ns(std::llround(t * 1e9));
  const double speed = truth_velocity.norm();
  walked_m_ += speed * std::max(0.0, t - last_t_);
  last_t_ = t;
  if (t + 1e-9 < next_scan_t_) return;
  next_scan_t_ += 1.0 / setup_.rate_hz;
  // The scene: the person's legs (swinging while walking, about 1.4 m per
  // gait cycle) and the robot table's legs.
  Scene scene;
  const double swing = std::min(0.25, 0.35 * speed) * std::sin(2 * 3.14159265358979323846 * walked_m_ / 1.4);
  const double heading = speed > 0.05 ? std::atan2(truth_velocity.y(), truth_velocity.x()) : truth.yaw_rad;
  const bool occluded = t >= setup_.occluded_from_s && t < setup_.occluded_until_s;
  if (!occluded) add_person_legs(scene, truth.x_m, truth.y_m, heading, swing);
  if (setup_.table_legs) {
    for (const double sx : {-1.0, 1.0}) {
      for (const double sy : {-1.0, 1.0}) {
        scene.circles.push_back({sx * setup_.table_half_x_m, sy * setup_.table_half_y_m, 0.025});
      }
    }
  }
  const ScannerMount<double> mount = perception_.mount;
  render_scan(scene, mount, ScanGeometry{}, *scan_, setup_.noise_m, ++scan_index_);
  if (!emu_->publish(*scan_)) {
    ++stats_.scans_lost;
    return;
  }
  // Lockstep: wait (in wall time, sim time standing still) for this scan
  // to come through the driver.
  const std::uint64_t before = session_->stats().scans;
  const std::int64_t end = wall_.now_ns() + 1000 * kMs;
  while (session_->stats().scans == before && wall_.now_ns() < end) {
    if (session_->poll(0) == st::Event::none) std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  if (session_->stats().scans == before) {
    ++stats_.scans_lost;
    return;
  }
  const st::Channel* d = session_->scan().distance();
  if (!d) {
    ++stats_.scans_lost;
    return;
  }
  const std::size_t n = st::ranges_m(*d, std::span<double>(ranges_));
  perceive(perception_, *people_, std::span<const double>(ranges_.data(), n), d->start_angle_1e4deg / 1e4,
           d->step_1e4deg / 1e4, clock_->now_ns());
  last_scan_t_ = t;
  ++stats_.scans;
}

bool LaserHuman::fresh() const { return session_ && !session_->stale(clock_->now_ns()); }

bool LaserHuman::estimate(double t, Vec2<double>& p, Vec2<double>& v) const {
  const Track<double>* k = nearest_person(people_->tracker, Vec2<double>(Vec2<double>::Zero()));
  if (!k) return false;
  const double dt = last_scan_t_ >= 0 ? t - last_scan_t_ : 0.0;
  p = k->p + k->v * dt;
  v = k->v;
  return true;
}

}  // namespace sidestep::sim
