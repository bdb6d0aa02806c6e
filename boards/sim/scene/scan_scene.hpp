// boards/sim: synthetic scans. A 2-D scene on the scan plane (circles for
// legs and poles, segments for walls and table edges) rendered as a SICK
// scanner would see it, into the driver's Scan with a DIST1 channel in
// millimetres (and an RSSI1 channel), for the emulator to serve. Used by
// the simulation's laser path and by the perception and tool tests. It
// lives with the simulation, not in drivers/: it needs the core's scanner
// mount, and drivers never include the core. Angles follow the wire convention (see
// core/legs.hpp: a wire angle a points along a - 90 deg of the scanner's x).
#pragma once

#include <cstdint>
#include <vector>

#include "sidestep/core/legs.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"

namespace sidestep::sim {

using drivers::sick_tim::Scan;

struct Circle {
  double x_m, y_m, r_m;
};
struct Segment {
  double x0_m, y0_m, x1_m, y1_m;
};

struct Scene {
  std::vector<Circle> circles;    ///< base frame
  std::vector<Segment> segments;  ///< base frame
};

struct ScanGeometry {
  std::int32_t start_angle_1e4deg = -450000;  ///< TiM781: -45 deg .. 225 deg
  std::uint16_t step_1e4deg = 3333;           ///< 0.3333 deg
  std::uint16_t count = 811;
  double max_range_m = 25.0;  ///< beyond: no echo (raw 0)
  std::uint32_t scan_frequency_centihz = 1500;
};

/// TiM55x: 271 points at 1 deg.
inline ScanGeometry tim55x_geometry() { return ScanGeometry{-450000, 10000, 271, 8.0, 1500}; }

/// Renders `scene` seen from `mount` into `out` (header fields set to
/// those of a TiM781S-like device; counters left to the caller). Ranges
/// are quantised to 1 mm as on the wire; `noise_m` > 0 adds seeded,
/// deterministic uniform noise of that half-width.
void render_scan(const Scene& scene, const ScannerMount<double>& mount, const ScanGeometry& g, Scan& out,
                 double noise_m = 0.0, std::uint32_t seed = 1);

/// A standing or walking person's two legs as circles: feet centre (x, y),
/// facing yaw, legs `half_gap_m` either side, each swung along the facing
/// direction by +/- `swing_m` (walking: swing = stride amplitude x
/// sin(phase)).
void add_person_legs(Scene& scene, double x_m, double y_m, double yaw_rad, double swing_m = 0.0,
                     double leg_radius_m = 0.06, double half_gap_m = 0.10);

}  // namespace sidestep::sim
