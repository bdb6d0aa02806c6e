#include "scan_scene.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace sidestep::sim {

using drivers::sick_tim::Channel;

namespace {
constexpr double kPi = 3.14159265358979323846;

/// Distance along the unit ray (ox, oy) + t (dx, dy) to a circle, or inf.
double ray_circle(double ox, double oy, double dx, double dy, const Circle& c) {
  const double fx = ox - c.x_m, fy = oy - c.y_m;
  const double b = fx * dx + fy * dy;
  const double cc = fx * fx + fy * fy - c.r_m * c.r_m;
  const double disc = b * b - cc;
  if (disc < 0) return std::numeric_limits<double>::infinity();
  const double t = -b - std::sqrt(disc);
  return t > 1e-9 ? t : std::numeric_limits<double>::infinity();
}

double ray_segment(double ox, double oy, double dx, double dy, const Segment& s) {
  const double ex = s.x1_m - s.x0_m, ey = s.y1_m - s.y0_m;
  const double den = dx * ey - dy * ex;
  if (std::fabs(den) < 1e-12) return std::numeric_limits<double>::infinity();
  const double wx = s.x0_m - ox, wy = s.y0_m - oy;
  const double t = (wx * ey - wy * ex) / den;
  const double u = (wx * dy - wy * dx) / den;
  return (t > 1e-9 && u >= 0 && u <= 1) ? t : std::numeric_limits<double>::infinity();
}
}  // namespace

void render_scan(const Scene& scene, const ScannerMount<double>& mount, const ScanGeometry& g, Scan& out,
                 double noise_m, std::uint32_t seed) {
  out.version = 1;
  out.device_number = 1;
  out.serial = 18480390;
  out.scan_frequency_centihz = g.scan_frequency_centihz;
  out.measurement_frequency = 162;
  out.encoder_count = 0;
  out.channels16 = 2;
  out.channels8 = 0;
  out.has_time = false;
  Channel& d = out.ch16[0];
  Channel& r = out.ch16[1];
  std::memcpy(d.name.data(), "DIST1", 6);
  std::memcpy(r.name.data(), "RSSI1", 6);
  for (Channel* c : {&d, &r}) {
    c->bits = 16;
    c->scale = 1.0f;
    c->offset = 0.0f;
    c->start_angle_1e4deg = g.start_angle_1e4deg;
    c->step_1e4deg = g.step_1e4deg;
    c->count = g.count;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double flip = mount.upside_down ? -1.0 : 1.0;
  for (int i = 0; i < g.count; ++i) {
    const double a_s = ((g.start_angle_1e4deg + double(i) * g.step_1e4deg) / 1e4 - 90.0) * kPi / 180.0;
    // The beam in the base frame.
    const double xs = std::cos(a_s), ys = flip * std::sin(a_s);
    const double dx = std::cos(mount.yaw_rad) * xs - std::sin(mount.yaw_rad) * ys;
    const double dy = std::sin(mount.yaw_rad) * xs + std::cos(mount.yaw_rad) * ys;
    double t = std::numeric_limits<double>::infinity();
    for (const Circle& c : scene.circles) t = std::min(t, ray_circle(mount.x_m, mount.y_m, dx, dy, c));
    for (const Segment& s : scene.segments) t = std::min(t, ray_segment(mount.x_m, mount.y_m, dx, dy, s));
    if (noise_m > 0 && std::isfinite(t)) t += noise_m * u(rng);
    if (!(t <= g.max_range_m) || t < 0.001) {
      d.values[i] = 0;
      r.values[i] = 0;
      continue;
    }
    const long mm = std::lround(t * 1000.0);
    d.values[i] = static_cast<std::uint16_t>(mm > 65535 ? 65535 : mm);
    r.values[i] = static_cast<std::uint16_t>(std::lround(12000.0 / (1.0 + t)));
  }
}

void add_person_legs(Scene& scene, double x_m, double y_m, double yaw_rad, double swing_m, double leg_radius_m,
                     double half_gap_m) {
  const double fx = std::cos(yaw_rad), fy = std::sin(yaw_rad);  // facing
  const double lx = -fy, ly = fx;                               // left
  for (int side = -1; side <= 1; side += 2) {
    const double sw = side * swing_m;  // one forward, the other back
    scene.circles.push_back(
        {x_m + side * half_gap_m * lx + sw * fx, y_m + side * half_gap_m * ly + sw * fy, leg_radius_m});
  }
}

}  // namespace sidestep::sim
