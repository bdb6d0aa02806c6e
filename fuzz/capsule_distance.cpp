// libFuzzer target: the capsule distance. Every input decodes into two
// capsules; the invariants below must hold for each, or the run aborts.
//   - non-finite input -> non_finite_input and the error result (0, +z);
//     out-of-range input -> out_of_range with the same error result;
//   - otherwise: finite, symmetric under swapping the capsules,
//     >= -(r1 + r2), <= the distance of any sampled pair of axis points
//     minus the radii, closest points on the axes reproducing the distance,
//     a unit direction, and agreement with a long-double reference within a
//     tolerance scaled to the coordinates; float gives a finite result too.
#include <cstdio>
#include <cstdlib>

#include "fuzz_input.hpp"
#include "sidestep/core/sidestep.hpp"
#include "support/capsule_cases.hpp"

namespace {

void check(bool ok, const char* what, double a = 0, double b = 0) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s (%.17g, %.17g)\n", what, a, b);
    std::abort();
  }
}

double max_abs(const sidestep::Capsule<double>& c) {
  return std::max({c.a.cwiseAbs().maxCoeff(), c.b.cwiseAbs().maxCoeff(), std::abs(c.radius)});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sidestep::fuzz::Input in(data, size);
  const int mode = in.byte();
  sidestep::Capsule<double> c[2];
  for (auto& k : c) {
    for (int i = 0; i < 3; ++i) k.a[i] = in.number(mode);
    const int shape = in.byte();
    for (int i = 0; i < 3; ++i) k.b[i] = in.number(mode);
    if (shape % 4 == 1) k.b = k.a;  // sphere
    k.radius = std::abs(in.number(mode)) * ((shape / 4) % 2 ? 1.0 : 0.05);
  }
  const int relation = in.byte() % 4;
  if (relation == 1) c[1].b = c[1].a + (c[0].b - c[0].a) * 0.5;  // parallel
  if (relation == 2) c[1].b = c[1].a - (c[0].b - c[0].a);        // anti-parallel
  if (relation == 3) c[1].a = 0.5 * (c[0].a + c[0].b);           // axes meet

  sidestep::CapsuleDistance<double> r12, r21;
  const auto s12 = sidestep::capsule_distance(c[0], c[1], r12);
  const auto s21 = sidestep::capsule_distance(c[1], c[0], r21);
  check(s12 == s21, "status symmetric");
  const bool finite = sidestep::all_finite(c[0].a) && sidestep::all_finite(c[0].b) && sidestep::all_finite(c[1].a) &&
                      sidestep::all_finite(c[1].b) && std::isfinite(c[0].radius) && std::isfinite(c[1].radius);
  if (!finite) {
    check(s12 == sidestep::DistanceStatus::non_finite_input, "non-finite input reported");
  }
  if (s12 != sidestep::DistanceStatus::ok) {
    check(r12.distance == 0.0 && r12.direction == Eigen::Vector3d::UnitZ(), "error result");
    check(finite || s12 == sidestep::DistanceStatus::non_finite_input, "status kind");
    return 0;
  }
  const double scale = 1.0 + std::max(max_abs(c[0]), max_abs(c[1]));
  const double tol = 1e-12 * scale;
  const double d = r12.distance;
  check(std::isfinite(d), "finite distance", d);
  check(std::abs(d - r21.distance) <= tol, "symmetric", d, r21.distance);
  check(d >= -(c[0].radius + c[1].radius) - tol, "bounded below", d);
  check(r12.s >= 0 && r12.s <= 1 && r12.t >= 0 && r12.t <= 1, "parameters in [0, 1]", r12.s, r12.t);
  check(std::abs((r12.p1 - r12.p2).norm() - c[0].radius - c[1].radius - d) <= tol, "reproduces", d);
  check((r12.p1 - (c[0].a + r12.s * (c[0].b - c[0].a))).norm() <= tol, "p1 on axis 1");
  check((r12.p2 - (c[1].a + r12.t * (c[1].b - c[1].a))).norm() <= tol, "p2 on axis 2");
  check(std::abs(r12.direction.norm() - 1.0) <= 1e-12, "unit direction", r12.direction.norm());
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      const Eigen::Vector3d p = c[0].a + (i / 8.0) * (c[0].b - c[0].a);
      const Eigen::Vector3d q = c[1].a + (j / 8.0) * (c[1].b - c[1].a);
      check(d <= (p - q).norm() - c[0].radius - c[1].radius + tol, "<= sampled pairs", d);
    }
  }
  const long double ref = sidestep::testing::reference_distance(c[0], c[1]);
  check(std::abs(static_cast<long double>(d) - ref) <= 1e-12L * static_cast<long double>(scale),
        "long-double reference", d, static_cast<double>(ref));

  sidestep::CapsuleDistance<float> rf;
  const sidestep::Capsule<float> f0{c[0].a.cast<float>(), c[0].b.cast<float>(), float(c[0].radius)};
  const sidestep::Capsule<float> f1{c[1].a.cast<float>(), c[1].b.cast<float>(), float(c[1].radius)};
  if (sidestep::capsule_distance(f0, f1, rf) == sidestep::DistanceStatus::ok) {
    check(std::isfinite(rf.distance) && std::abs(rf.direction.norm() - 1.0f) < 1e-4f, "float finite",
          double(rf.distance), double(rf.direction.norm()));
  }
  return 0;
}
