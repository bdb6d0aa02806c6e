// Seeded random capsule pairs, with a fixed share of degenerate cases, and an
// independent long-double reference distance. Shared by the oracle tests
// (and later the benchmarks and the fuzzer's seed corpus).
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <random>

#include "sidestep/core/geometry.hpp"

namespace sidestep::testing {

enum class PairKind : int {
  general = 0,
  parallel,  ///< same direction, offset
  anti_parallel,
  nearly_parallel,  ///< 1e-9 rad apart
  intersecting,     ///< axes cross at an interior point
  collinear_overlap,
  zero_length_one,  ///< capsule 2 is a sphere
  zero_length_both,
  large_coordinates,  ///< whole pair shifted 1e3 m away
  touching,           ///< surfaces exactly in contact (distance 0)
  count
};

inline const char* kind_name(PairKind k) {
  static const char* names[] = {"general",           "parallel",          "anti_parallel",   "nearly_parallel",
                                "intersecting",      "collinear_overlap", "zero_length_one", "zero_length_both",
                                "large_coordinates", "touching"};
  return names[static_cast<int>(k)];
}

struct CasePair {
  Capsule<double> c1, c2;
  PairKind kind;
};

class CaseGenerator {
 public:
  explicit CaseGenerator(std::uint64_t seed) : rng_(seed) {}

  /// 70 % general pairs, the rest spread over the degenerate kinds.
  CasePair next() {
    const double u = uni(0, 1);
    if (u < 0.7) return make(PairKind::general);
    const int k = 1 + static_cast<int>(uni(0, 1) * (static_cast<int>(PairKind::count) - 1));
    return make(static_cast<PairKind>(std::min(k, static_cast<int>(PairKind::count) - 1)));
  }

  CasePair make(PairKind kind) {
    CasePair p{};
    p.kind = kind;
    const Eigen::Vector3d a1 = point(1.0);
    const Eigen::Vector3d d1 = unit() * uni(0.05, 1.0);
    p.c1 = {a1, a1 + d1, uni(0.0, 0.2)};
    const double r2 = uni(0.0, 0.2);
    switch (kind) {
      case PairKind::general: {
        const Eigen::Vector3d a2 = point(1.0);
        p.c2 = {a2, a2 + unit() * uni(0.0, 1.0), r2};
        break;
      }
      case PairKind::parallel:
      case PairKind::anti_parallel: {
        const Eigen::Vector3d off = point(0.5);
        const double len = uni(0.05, 1.0) / d1.norm();
        const Eigen::Vector3d dir = kind == PairKind::parallel ? d1 : Eigen::Vector3d(-d1);
        const Eigen::Vector3d a2 = a1 + off + d1 * uni(-1.0, 1.0);
        p.c2 = {a2, a2 + dir * len, r2};
        break;
      }
      case PairKind::nearly_parallel: {
        const Eigen::Vector3d axis = d1.unitOrthogonal();
        const Eigen::Vector3d dir = Eigen::AngleAxisd(1e-9, axis) * d1;
        const Eigen::Vector3d a2 = a1 + point(0.3) * (uni(0, 1) < 0.3 ? 0.0 : 1.0) + d1 * uni(-0.5, 0.5);
        p.c2 = {a2, a2 + dir * uni(0.2, 1.5), r2};
        break;
      }
      case PairKind::intersecting: {
        const Eigen::Vector3d x = a1 + d1 * uni(0.0, 1.0);
        const Eigen::Vector3d dir = unit() * uni(0.05, 1.0);
        const double f = uni(0.0, 1.0);
        p.c2 = {x - f * dir, x + (1.0 - f) * dir, r2};
        break;
      }
      case PairKind::collinear_overlap: {
        const Eigen::Vector3d a2 = a1 + d1 * uni(-0.5, 0.8);
        p.c2 = {a2, a2 + d1 * uni(0.2, 1.2) * (uni(0, 1) < 0.5 ? 1.0 : -1.0), r2};
        break;
      }
      case PairKind::zero_length_one: {
        const Eigen::Vector3d a2 = point(1.0);
        p.c2 = {a2, a2, r2};
        break;
      }
      case PairKind::zero_length_both: {
        p.c1.b = p.c1.a;
        const Eigen::Vector3d a2 = uni(0, 1) < 0.1 ? a1 : Eigen::Vector3d(point(1.0));
        p.c2 = {a2, a2, r2};
        break;
      }
      case PairKind::large_coordinates: {
        const Eigen::Vector3d shift = unit() * 1e3;
        const Eigen::Vector3d a2 = point(1.0);
        p.c1.a += shift;
        p.c1.b += shift;
        p.c2 = {a2 + shift, a2 + shift + unit() * uni(0.0, 1.0), r2};
        break;
      }
      case PairKind::touching: {
        // Capsule 2 is a sphere whose surface touches capsule 1 at its middle,
        // along a direction perpendicular to the axis.
        const Eigen::Vector3d n = d1.unitOrthogonal();
        const Eigen::Vector3d c = a1 + 0.5 * d1 + n * (p.c1.radius + r2);
        p.c2 = {c, c, r2};
        break;
      }
      case PairKind::count:
        break;
    }
    if (uni(0, 1) < 0.5) std::swap(p.c1.a, p.c1.b);  // endpoint order must not matter
    return p;
  }

  double uni(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  Eigen::Vector3d point(double half) { return {uni(-half, half), uni(-half, half), uni(-half, half)}; }
  Eigen::Vector3d unit() {
    Eigen::Vector3d v;
    do {
      v = point(1.0);
    } while (v.norm() < 1e-3 || v.norm() > 1.0);
    return v.normalized();
  }
  std::mt19937_64& rng() { return rng_; }

 private:
  std::mt19937_64 rng_;
};

/// Independent long-double reference: golden-section search over s of
/// g(s) = min_t |P1(s) - P2(t)| with t the exact clamped projection. g is
/// convex (a partial minimum of a jointly convex function), so the search
/// converges to the global minimum. Returns the signed capsule distance.
inline long double reference_distance(const Capsule<double>& c1, const Capsule<double>& c2) {
  using LD = long double;
  using V = Eigen::Matrix<LD, 3, 1>;
  const V a1 = c1.a.cast<LD>(), u = (c1.b.cast<LD>() - a1);
  const V a2 = c2.a.cast<LD>(), v = (c2.b.cast<LD>() - a2);
  const LD vv = v.dot(v);
  auto g = [&](LD s) {
    const V p = a1 + s * u;
    LD t = vv > 0 ? (p - a2).dot(v) / vv : 0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return (p - (a2 + t * v)).norm();
  };
  LD lo = 0, hi = 1;
  const LD phi = (std::sqrt(5.0L) - 1) / 2;
  LD x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
  LD f1 = g(x1), f2 = g(x2);
  for (int i = 0; i < 200; ++i) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - phi * (hi - lo);
      f1 = g(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + phi * (hi - lo);
      f2 = g(x2);
    }
  }
  LD best = std::min({g(0), g(1), g((lo + hi) / 2)});
  return best - LD(c1.radius) - LD(c2.radius);
}

}  // namespace sidestep::testing
