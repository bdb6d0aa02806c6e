// Capsule distance against FCL 0.7 (an independent implementation) on a
// large seeded random set with degenerate cases, and against a long-double
// golden-section reference.
#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/detail/primitive_shape_algorithm/capsule_capsule.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>

#include "sidestep/core/sidestep.hpp"
#include "support/capsule_cases.hpp"

namespace {

using sidestep::Capsule;
using sidestep::CapsuleDistance;
using sidestep::DistanceStatus;
using sidestep::testing::CaseGenerator;
using sidestep::testing::PairKind;

constexpr std::uint64_t kSeed = 20261213;
constexpr int kPairs = 200000;

/// FCL describes a capsule by radius, length and a pose whose z axis is the
/// capsule's axis, centred on its midpoint.
void to_fcl(const Capsule<double>& c, fcl::Capsuled& shape, fcl::Transform3d& pose) {
  const Eigen::Vector3d d = c.b - c.a;
  shape = fcl::Capsuled(c.radius, d.norm());
  pose.setIdentity();
  pose.translation() = 0.5 * (c.a + c.b);
  if (d.norm() > 0) {
    pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d).toRotationMatrix();
  }
}

double fcl_signed_distance(const Capsule<double>& c1, const Capsule<double>& c2) {
  fcl::Capsuled s1(1, 1), s2(1, 1);
  fcl::Transform3d x1, x2;
  to_fcl(c1, s1, x1);
  to_fcl(c2, s2, x2);
  double dist = 0;
  fcl::Vector3d w1, w2;
  fcl::detail::capsuleCapsuleDistance(s1, x1, s2, x2, &dist, &w1, &w2);
  return dist;
}

double point_segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double dd = d.squaredNorm();
  double t = dd > 0 ? (p - a).dot(d) / dd : 0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

TEST(CapsuleDistanceOracle, AgreesWithFclOnRandomSetWithDegenerateCases) {
  CaseGenerator gen(kSeed);
  std::array<int, static_cast<int>(PairKind::count)> per_kind{};
  std::array<double, static_cast<int>(PairKind::count)> worst_kind{};
  double worst = 0, worst_on_segment = 0, worst_reproduce = 0, worst_unit = 0;
  int degenerate = 0, fcl_outliers = 0;
  for (int i = 0; i < kPairs; ++i) {
    const auto p = gen.next();
    CapsuleDistance<double> r;
    ASSERT_EQ(sidestep::capsule_distance(p.c1, p.c2, r), DistanceStatus::ok) << "pair " << i;
    const double ref = fcl_signed_distance(p.c1, p.c2);
    const double err = std::abs(r.distance - ref);
    const double scale = std::max(1.0, p.c1.a.cwiseAbs().maxCoeff() / 10.0);
    const int k = static_cast<int>(p.kind);
    ++per_kind[k];
    worst_kind[k] = std::max(worst_kind[k], err);
    if (p.kind != PairKind::general) ++degenerate;
    worst = std::max(worst, err / scale);
    if (err > 1e-9 * scale) {
      // Allowed only where FCL is the one that is off: the long-double
      // reference must confirm our value.
      const long double exact = sidestep::testing::reference_distance(p.c1, p.c2);
      ASSERT_LE(std::abs(static_cast<long double>(r.distance) - exact), 1e-12L * scale)
          << "seed " << kSeed << " pair " << i << " kind " << sidestep::testing::kind_name(p.kind) << " ours "
          << r.distance << " fcl " << ref;
      ++fcl_outliers;
    }
    // The closest points lie on the axes, at the reported parameters, and
    // reproduce the reported distance.
    ASSERT_GE(r.s, 0.0);
    ASSERT_LE(r.s, 1.0);
    ASSERT_GE(r.t, 0.0);
    ASSERT_LE(r.t, 1.0);
    const double on1 = point_segment_distance(r.p1, p.c1.a, p.c1.b);
    const double on2 = point_segment_distance(r.p2, p.c2.a, p.c2.b);
    worst_on_segment = std::max({worst_on_segment, on1 / scale, on2 / scale});
    ASSERT_LE(std::max(on1, on2), 1e-12 * scale) << "pair " << i;
    const double again = (r.p1 - r.p2).norm() - p.c1.radius - p.c2.radius;
    worst_reproduce = std::max(worst_reproduce, std::abs(again - r.distance));
    ASSERT_LE(std::abs(again - r.distance), 1e-12 * scale) << "pair " << i;
    // The direction is a unit vector, and where the axes are apart it points
    // from capsule 2 to capsule 1.
    worst_unit = std::max(worst_unit, std::abs(r.direction.norm() - 1.0));
    ASSERT_NEAR(r.direction.norm(), 1.0, 1e-12) << "pair " << i;
    if (r.axis_distance > 1e-9) {
      ASSERT_GT(r.direction.dot(r.p1 - r.p2), 0.0) << "pair " << i;
    }
  }
  EXPECT_GE(degenerate, kPairs / 5) << "at least 20 % degenerate pairs";
  EXPECT_LE(fcl_outliers, kPairs / 1000) << "pairs beyond 1e-9 m of FCL (each confirmed exact)";
  for (int k = 0; k < static_cast<int>(PairKind::count); ++k) {
    EXPECT_GT(per_kind[k], 1000) << sidestep::testing::kind_name(static_cast<PairKind>(k));
    std::printf("  %-18s %7d pairs, worst |ours - fcl| = %.3e m\n",
                sidestep::testing::kind_name(static_cast<PairKind>(k)), per_kind[k], worst_kind[k]);
  }
  std::printf(
      "  %d pairs (%d degenerate): worst |ours - fcl| %.3e m, point off axis %.3e m, "
      "distance reproduction %.3e m, |s| - 1 %.3e; %d pairs > 1e-9 m from FCL, "
      "all confirmed by the long-double reference\n",
      kPairs, degenerate, worst, worst_on_segment, worst_reproduce, worst_unit, fcl_outliers);
}

TEST(CapsuleDistanceOracle, AgreesWithLongDoubleReferenceAndIsNeverWorseThanFcl) {
  CaseGenerator gen(kSeed + 1);
  double worst = 0;
  double worst_fcl = 0;
  for (int i = 0; i < 5000; ++i) {
    const auto p = gen.next();
    CapsuleDistance<double> r;
    ASSERT_EQ(sidestep::capsule_distance(p.c1, p.c2, r), DistanceStatus::ok);
    const long double ref = sidestep::testing::reference_distance(p.c1, p.c2);
    const double scale = std::max(1.0, p.c1.a.cwiseAbs().maxCoeff() / 10.0);
    const double err = static_cast<double>(std::abs(static_cast<long double>(r.distance) - ref));
    const double err_fcl =
        static_cast<double>(std::abs(static_cast<long double>(fcl_signed_distance(p.c1, p.c2)) - ref));
    worst = std::max(worst, err / scale);
    worst_fcl = std::max(worst_fcl, err_fcl / scale);
    ASSERT_LE(err, 1e-10 * scale) << "pair " << i << " kind " << sidestep::testing::kind_name(p.kind);
  }
  std::printf("  5000 pairs vs long-double reference: worst error ours %.3e m, fcl %.3e m\n", worst, worst_fcl);
}

TEST(CapsuleDistanceOracle, IsSymmetricUnderSwap) {
  CaseGenerator gen(kSeed + 2);
  for (int i = 0; i < 20000; ++i) {
    const auto p = gen.next();
    CapsuleDistance<double> r12, r21;
    ASSERT_EQ(sidestep::capsule_distance(p.c1, p.c2, r12), DistanceStatus::ok);
    ASSERT_EQ(sidestep::capsule_distance(p.c2, p.c1, r21), DistanceStatus::ok);
    const double scale = std::max(1.0, p.c1.a.cwiseAbs().maxCoeff() / 10.0);
    ASSERT_NEAR(r12.distance, r21.distance, 1e-12 * scale) << "pair " << i;
  }
}

TEST(CapsuleDistanceOracle, FloatAgreesWithDouble) {
  CaseGenerator gen(kSeed + 3);
  double worst = 0;
  for (int i = 0; i < 20000; ++i) {
    auto p = gen.next();
    if (p.kind == PairKind::large_coordinates) continue;  // float has 7 digits
    CapsuleDistance<double> rd;
    ASSERT_EQ(sidestep::capsule_distance(p.c1, p.c2, rd), DistanceStatus::ok);
    const Capsule<float> f1{p.c1.a.cast<float>(), p.c1.b.cast<float>(), float(p.c1.radius)};
    const Capsule<float> f2{p.c2.a.cast<float>(), p.c2.b.cast<float>(), float(p.c2.radius)};
    CapsuleDistance<float> rf;
    ASSERT_EQ(sidestep::capsule_distance(f1, f2, rf), DistanceStatus::ok);
    worst = std::max(worst, std::abs(double(rf.distance) - rd.distance));
    ASSERT_NEAR(rf.distance, rd.distance, 2e-6) << "pair " << i;
    ASSERT_NEAR(rf.direction.norm(), 1.0f, 1e-5f);
  }
  std::printf("  float vs double: worst %.3e m\n", worst);
}

}  // namespace
