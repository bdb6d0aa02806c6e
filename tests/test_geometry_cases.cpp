// Capsule distance: hand-made cases with answers worked out on paper, the
// direction fallbacks, the error results, and the set minimum.
#include <gtest/gtest.h>

#include <limits>

#include "sidestep/core/sidestep.hpp"
#include "support/capsule_cases.hpp"

namespace {

using sidestep::Capsule;
using sidestep::CapsuleDistance;
using sidestep::DirectionSource;
using sidestep::DistanceStatus;
using V = Eigen::Vector3d;

CapsuleDistance<double> dist(const Capsule<double>& a, const Capsule<double>& b) {
  CapsuleDistance<double> r;
  EXPECT_EQ(sidestep::capsule_distance(a, b, r), DistanceStatus::ok);
  return r;
}

TEST(CapsuleDistanceCases, ExactlyParallelVerticalTorsoBesideVerticalLink) {
  // The case where a QR-based method divides by zero: both axes along z.
  const Capsule<double> link{V(0, 0, 0.3), V(0, 0, 0.9), 0.1};
  const Capsule<double> torso{V(0.6, 0, 0.0), V(0.6, 0, 1.6), 0.2};
  const auto r = dist(link, torso);
  EXPECT_NEAR(r.distance, 0.6 - 0.3, 1e-15);
  EXPECT_NEAR(r.p1.x(), 0.0, 1e-15);
  EXPECT_NEAR(r.p2.x(), 0.6, 1e-15);
  EXPECT_NEAR(r.p1.z(), r.p2.z(), 1e-15);
  EXPECT_TRUE(r.direction.isApprox(V(-1, 0, 0), 1e-15));
  EXPECT_EQ(r.direction_source, DirectionSource::closest_points);
}

TEST(CapsuleDistanceCases, AntiParallelDisjointEndsGiveEndToEndDistance) {
  const Capsule<double> a{V(0, 0, 0), V(1, 0, 0), 0.05};
  const Capsule<double> b{V(3, 1, 0), V(2, 1, 0), 0.05};  // anti-parallel, beyond a's end
  const auto r = dist(a, b);
  EXPECT_NEAR(r.distance, std::sqrt(2.0) - 0.1, 1e-15);
  EXPECT_DOUBLE_EQ(r.s, 1.0);
  EXPECT_DOUBLE_EQ(r.t, 1.0);
}

TEST(CapsuleDistanceCases, PenetrationIsNegative) {
  const Capsule<double> a{V(0, 0, 0), V(1, 0, 0), 0.1};
  const Capsule<double> b{V(0.5, -1, 0.05), V(0.5, 1, 0.05), 0.1};
  const auto r = dist(a, b);
  EXPECT_NEAR(r.distance, 0.05 - 0.2, 1e-15);
  EXPECT_TRUE(r.direction.isApprox(V(0, 0, -1), 1e-15));
}

TEST(CapsuleDistanceCases, TouchingSurfacesGiveZero) {
  const Capsule<double> a{V(0, 0, 0), V(1, 0, 0), 0.1};
  const Capsule<double> b{V(0.25, 0.3, 0), V(0.25, 0.3, 0), 0.2};
  EXPECT_NEAR(dist(a, b).distance, 0.0, 1e-15);
}

TEST(CapsuleDistanceCases, IntersectingAxesFallBackToTheCommonNormal) {
  const Capsule<double> robot{V(-1, 0, 0), V(1, 0, 0), 0.1};
  const Capsule<double> arm{V(0.2, -1, 0), V(0.2, 1, 0), 0.05};
  const auto r = dist(robot, arm);
  EXPECT_NEAR(r.distance, -0.15, 1e-15);
  EXPECT_EQ(r.direction_source, DirectionSource::axes_normal);
  EXPECT_NEAR(std::abs(r.direction.z()), 1.0, 1e-15);
  EXPECT_NEAR(r.direction.norm(), 1.0, 1e-15);
  // Centres are at the same height: the sign rule makes the largest component positive.
  EXPECT_GT(r.direction.z(), 0.0);
  // With capsule 1 lifted a hair (still within kAxesTouch) the sign follows the centres.
  const Capsule<double> lifted{V(-1, 0, 1e-13), V(1, 0, 1e-13), 0.1};
  EXPECT_GT(dist(lifted, arm).direction.z(), 0.0);
  const Capsule<double> lowered{V(-1, 0, -1e-13), V(1, 0, -1e-13), 0.1};
  EXPECT_LT(dist(lowered, arm).direction.z(), 0.0);
}

TEST(CapsuleDistanceCases, CollinearOverlapFallsBackToAnAxisNormal) {
  const Capsule<double> a{V(0, 0, 0), V(0, 0, 1), 0.1};
  const Capsule<double> b{V(0, 0, 0.5), V(0, 0, 2), 0.1};
  const auto r = dist(a, b);
  EXPECT_NEAR(r.distance, -0.2, 1e-15);
  EXPECT_EQ(r.direction_source, DirectionSource::axis_perpendicular);
  EXPECT_NEAR(r.direction.norm(), 1.0, 1e-15);
  EXPECT_NEAR(r.direction.dot(V(0, 0, 1)), 0.0, 1e-15);
}

TEST(CapsuleDistanceCases, CoincidentSpheresPointUp) {
  const Capsule<double> a{V(1, 2, 3), V(1, 2, 3), 0.1};
  const auto r = dist(a, a);
  EXPECT_NEAR(r.distance, -0.2, 1e-15);
  EXPECT_EQ(r.direction_source, DirectionSource::world_up);
  EXPECT_EQ(r.direction, V(0, 0, 1));
}

TEST(CapsuleDistanceCases, SphereToSegmentInterior) {
  const Capsule<double> a{V(0, 0, 0), V(2, 0, 0), 0.0};
  const Capsule<double> s{V(0.7, 0.3, 0.4), V(0.7, 0.3, 0.4), 0.1};
  const auto r = dist(a, s);
  EXPECT_NEAR(r.distance, 0.5 - 0.1, 1e-15);
  EXPECT_NEAR(r.s, 0.35, 1e-15);
}

TEST(CapsuleDistanceCases, NonFiniteAndOutOfRangeInputGiveTheErrorResult) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Capsule<double> good{V(0, 0, 0), V(1, 0, 0), 0.1};
  CapsuleDistance<double> r;
  r.distance = 42;
  EXPECT_EQ(sidestep::capsule_distance(good, Capsule<double>{V(nan, 0, 0), V(1, 1, 1), 0.1}, r),
            DistanceStatus::non_finite_input);
  EXPECT_EQ(r.distance, 0.0);
  EXPECT_EQ(r.direction, V(0, 0, 1));
  EXPECT_EQ(sidestep::capsule_distance(Capsule<double>{V(0, 0, 0), V(0, inf, 0), 0.1}, good, r),
            DistanceStatus::non_finite_input);
  EXPECT_EQ(sidestep::capsule_distance(good, Capsule<double>{V(0, 0, 0), V(1, 0, 0), nan}, r),
            DistanceStatus::non_finite_input);
  EXPECT_EQ(sidestep::capsule_distance(good, Capsule<double>{V(2e6, 0, 0), V(1, 0, 0), 0.1}, r),
            DistanceStatus::out_of_range);
  EXPECT_EQ(sidestep::capsule_distance(good, Capsule<double>{V(0, 0, 0), V(1, 0, 0), -0.1}, r),
            DistanceStatus::out_of_range);
  EXPECT_EQ(r.distance, 0.0);
}

TEST(CapsuleSetMinimum, MatchesAllPairsAndReportsPerRobotMinima) {
  sidestep::testing::CaseGenerator gen(77);
  for (int trial = 0; trial < 2000; ++trial) {
    sidestep::CapsuleSet<double, 8> robot;
    sidestep::CapsuleSet<double, 64> obstacles;
    const int nr = 1 + trial % 4, no = 1 + trial % 61;
    for (int i = 0; i < nr; ++i) ASSERT_TRUE(robot.push(gen.next().c1));
    for (int j = 0; j < no; ++j) ASSERT_TRUE(obstacles.push(gen.next().c2));
    sidestep::SetDistance<double, 8> md;
    ASSERT_EQ(sidestep::min_distance(robot, obstacles, md), DistanceStatus::ok);
    // All pairs, in (obstacle, robot) order, without any broad phase.
    double best = std::numeric_limits<double>::infinity();
    int bi = -1, bj = -1;
    std::array<double, 8> row;
    std::array<int, 8> rj;
    row.fill(std::numeric_limits<double>::infinity());
    rj.fill(-1);
    for (int j = 0; j < no; ++j) {
      for (int i = 0; i < nr; ++i) {
        const double d = dist(robot[i], obstacles[j]).distance;
        if (d < row[i]) {
          row[i] = d;
          rj[i] = j;
        }
        if (d < best) {
          best = d;
          bi = i;
          bj = j;
        }
      }
    }
    for (int i = 0; i < nr; ++i) {
      EXPECT_EQ(md.robot_min[i], row[i]);
      EXPECT_EQ(md.robot_min_obstacle[i], rj[i]);
    }
    EXPECT_EQ(md.robot_index, bi);
    EXPECT_EQ(md.obstacle_index, bj);
    EXPECT_EQ(md.closest.distance, best);
  }
}

TEST(CapsuleSetMinimum, EmptyObstaclesAndBadObstacle) {
  sidestep::CapsuleSet<double, 8> robot;
  ASSERT_TRUE(robot.push({V(0, 0, 0), V(0, 0, 1), 0.1}));
  sidestep::CapsuleSet<double, 4> obstacles;
  sidestep::SetDistance<double, 8> md;
  ASSERT_EQ(sidestep::min_distance(robot, obstacles, md), DistanceStatus::ok);
  EXPECT_EQ(md.robot_index, -1);
  EXPECT_EQ(md.robot_min[0], std::numeric_limits<double>::infinity());
  ASSERT_TRUE(obstacles.push({V(1, 0, 0), V(1, 0, 1), 0.1}));
  ASSERT_TRUE(obstacles.push({V(1, 0, std::nan("")), V(1, 0, 1), 0.1}));
  EXPECT_EQ(sidestep::min_distance(robot, obstacles, md), DistanceStatus::non_finite_input);
  EXPECT_EQ(md.bad_obstacle, 1);
  EXPECT_EQ(md.bad_robot_capsule, -1);
}

TEST(CapsuleSet, CapacityIsEnforced) {
  sidestep::CapsuleSet<float, 2> set;
  EXPECT_TRUE(set.push({}));
  EXPECT_TRUE(set.push({}));
  EXPECT_FALSE(set.push({}));
  EXPECT_EQ(set.size(), 2);
}

}  // namespace

namespace {

// Found by fuzz/capsule_distance: float axes so short (subnormal) that their
// squares underflow must still give a unit direction.
TEST(CapsuleDistanceCases, SubnormalFloatAxesStillGiveAUnitDirection) {
  using F = Eigen::Vector3f;
  const sidestep::Capsule<float> tiny{F(1.79366e-43f, 0, 8.96831e-44f), F(0, 0, 0), 0};
  const sidestep::Capsule<float> point{F(0, 0, 0), F(0, 0, 0), 0};
  sidestep::CapsuleDistance<float> r;
  ASSERT_EQ(sidestep::capsule_distance(tiny, point, r), DistanceStatus::ok);
  EXPECT_TRUE(std::isfinite(r.distance));
  EXPECT_NEAR(r.direction.norm(), 1.0f, 1e-6f);
}

// Found by fuzz/capsule_distance: the error status must not depend on the
// order of the arguments.
TEST(CapsuleDistanceCases, ErrorStatusDoesNotDependOnOrder) {
  const Capsule<double> nan_capsule{V(std::nan(""), 0, 0), V(0, 0, 0), 0.1};
  const Capsule<double> far_capsule{V(5e6, 0, 0), V(0, 0, 0), 0.1};
  CapsuleDistance<double> r;
  EXPECT_EQ(sidestep::capsule_distance(nan_capsule, far_capsule, r), DistanceStatus::non_finite_input);
  EXPECT_EQ(sidestep::capsule_distance(far_capsule, nan_capsule, r), DistanceStatus::non_finite_input);
}

}  // namespace

namespace {

// Found by fuzz/capsule_distance: float axes whose squared length underflows
// to 0 while their cross product does not must not reach a division by it.
TEST(CapsuleDistanceCases, FloatUnderflowingAxisLengthStaysFinite) {
  using F = Eigen::Vector3f;
  const sidestep::Capsule<float> a{F(3.6805945e-40f, 5.8958389e-38f, 6.6048089e-37f),
                                   F(20568.f, 4.6635213e-41f, 7.9580786e-13f), 0.f};
  const sidestep::Capsule<float> b{F(2.2651776e-35f, 2.1746645e-34f, 2.0297497e-33f),
                                   F(3.8663044e-32f, 2.6469376e-24f, 2.6469376e-24f), 1.4653322e-39f};
  sidestep::CapsuleDistance<float> r;
  ASSERT_EQ(sidestep::capsule_distance(a, b, r), DistanceStatus::ok);
  EXPECT_TRUE(std::isfinite(r.distance));
  EXPECT_NEAR(r.distance, 0.0f, 1e-30f);
  EXPECT_NEAR(r.direction.norm(), 1.0f, 1e-6f);
}

TEST(Clamp01, MapsNaNToZero) {
  EXPECT_EQ(sidestep::clamp01(std::nan("")), 0.0);
  EXPECT_EQ(sidestep::clamp01(-1.0), 0.0);
  EXPECT_EQ(sidestep::clamp01(2.0), 1.0);
  EXPECT_EQ(sidestep::clamp01(0.25), 0.25);
}

}  // namespace
