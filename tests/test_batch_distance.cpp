// The batch distance (structure of arrays, packet kernel) against the scalar
// routine it must reproduce, and against the long-double reference: every
// pair of large random sets with the degenerate kinds mixed in, the set
// minimum with its ties, partial blocks, a full set, and refused capsules.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "sidestep/core/batch_distance.hpp"
#include "sidestep/core/robot_model.hpp"
#include "support/capsule_cases.hpp"

namespace {

using sidestep::Capsule;
using sidestep::CapsuleDistance;
using sidestep::DistanceStatus;
using V = Eigen::Vector3d;

constexpr int kCap = 1024;
using Batch = sidestep::ObstacleArrays<double, kCap>;
using Robot = sidestep::RobotCapsuleSet<double>;
using ScalarSet = sidestep::CapsuleSet<double, kCap>;

/// A random scene: robot capsules and obstacles from the case generator's
/// pairs (each pair's first capsule becomes a robot capsule, its second an
/// obstacle, so every degenerate kind meets every robot capsule's axis at
/// its designed relation for one obstacle and at random for the rest).
struct Scene {
  std::vector<Capsule<double>> robot, obstacles;
};

Scene random_scene(std::uint64_t seed, int n_robot, int n_obstacles) {
  sidestep::testing::CaseGenerator gen(seed);
  Scene s;
  for (int i = 0; i < n_obstacles; ++i) {
    const auto p = gen.next();
    if (static_cast<int>(s.robot.size()) < n_robot) s.robot.push_back(p.c1);
    s.obstacles.push_back(p.c2);
  }
  return s;
}

void fill(const Scene& s, Robot& robot, Batch& batch, ScalarSet& scalar) {
  robot.clear();
  batch.clear();
  scalar.clear();
  for (const auto& c : s.robot) ASSERT_TRUE(robot.push(c));
  for (const auto& c : s.obstacles) {
    bool stored = false;
    ASSERT_EQ(batch.push(c, stored), DistanceStatus::ok);
    ASSERT_TRUE(stored);
    ASSERT_TRUE(scalar.push(c));
  }
}

TEST(BatchDistance, EveryPairMatchesTheScalarRoutineAndTheReference) {
  auto batch = std::make_unique<Batch>();
  auto scalar = std::make_unique<ScalarSet>();
  Robot robot;
  auto out = std::make_unique<std::array<double, kCap>>();
  double worst_scalar = 0, worst_reference = 0;
  long pairs = 0, bit_equal = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene s = random_scene(seed, 3, 1000);
    fill(s, robot, *batch, *scalar);
    for (int i = 0; i < robot.size(); ++i) {
      ASSERT_EQ(sidestep::batch_distances(robot[i], *batch, *out), DistanceStatus::ok);
      for (int j = 0; j < batch->size(); ++j) {
        CapsuleDistance<double> r;
        ASSERT_EQ(sidestep::capsule_distance(robot[i], s.obstacles[j], r), DistanceStatus::ok);
        const double diff = std::abs((*out)[j] - r.distance);
        worst_scalar = std::max(worst_scalar, diff);
        bit_equal += (*out)[j] == r.distance;
        ++pairs;
        ASSERT_LE(diff, 1e-12) << "seed " << seed << " robot " << i << " obstacle " << j;
        if (j % 25 == 0) {  // the golden-section reference is slow
          const double ref = static_cast<double>(sidestep::testing::reference_distance(robot[i], s.obstacles[j]));
          worst_reference = std::max(worst_reference, std::abs((*out)[j] - ref));
        }
      }
    }
  }
  EXPECT_LE(worst_reference, 1e-9);
  std::printf("%ld pairs: worst |batch - scalar| %.3g m, %ld bit-equal; worst |batch - reference| %.3g m\n", pairs,
              worst_scalar, bit_equal, worst_reference);
}

/// The scalar and batch set minima agree: per robot capsule the same value
/// (to 1e-12) from the same obstacle, unless another obstacle is within
/// 1e-12 of it; and the same closest pair with the same CapsuleDistance.
void expect_same_minimum(const Robot& robot, const Batch& batch, const ScalarSet& scalar, const std::string& what) {
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> a, b;
  ASSERT_EQ(sidestep::min_distance(robot, scalar, a), DistanceStatus::ok) << what;
  ASSERT_EQ(sidestep::min_distance(robot, batch, b), DistanceStatus::ok) << what;
  auto pair_distance = [&](int i, int j) {
    CapsuleDistance<double> r;
    (void)sidestep::capsule_distance(robot[i], scalar[j], r);
    return r.distance;
  };
  for (int i = 0; i < robot.size(); ++i) {
    if (scalar.empty()) {
      EXPECT_EQ(b.robot_min_obstacle[i], -1) << what;
      EXPECT_EQ(b.robot_min[i], std::numeric_limits<double>::infinity()) << what;
      continue;
    }
    EXPECT_NEAR(b.robot_min[i], a.robot_min[i], 1e-12) << what << " robot " << i;
    if (b.robot_min_obstacle[i] != a.robot_min_obstacle[i]) {
      EXPECT_NEAR(pair_distance(i, b.robot_min_obstacle[i]), pair_distance(i, a.robot_min_obstacle[i]), 1e-12)
          << what << " robot " << i;
    }
  }
  if (scalar.empty() || robot.empty()) {
    EXPECT_EQ(b.robot_index, -1) << what;
    EXPECT_EQ(b.obstacle_index, -1) << what;
    return;
  }
  EXPECT_NEAR(b.closest.distance, a.closest.distance, 1e-12) << what;
  if (a.robot_index == b.robot_index && a.obstacle_index == b.obstacle_index) {
    EXPECT_NEAR((b.closest.p1 - a.closest.p1).norm(), 0.0, 1e-12) << what;
    EXPECT_NEAR((b.closest.p2 - a.closest.p2).norm(), 0.0, 1e-12) << what;
    EXPECT_NEAR((b.closest.direction - a.closest.direction).norm(), 0.0, 1e-12) << what;
  } else {
    EXPECT_NEAR(pair_distance(b.robot_index, b.obstacle_index), pair_distance(a.robot_index, a.obstacle_index), 1e-12)
        << what;
  }
}

TEST(BatchDistance, SetMinimumMatchesTheScalarSetMinimum) {
  auto batch = std::make_unique<Batch>();
  auto scalar = std::make_unique<ScalarSet>();
  Robot robot;
  // Sizes around the block edges, and a full set.
  for (const int n : {0, 1, 2, 15, 16, 17, 31, 33, 100, 999, 1000, kCap}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const Scene s = random_scene(100 * seed + static_cast<std::uint64_t>(n), 3, n);
      fill(s, robot, *batch, *scalar);
      expect_same_minimum(robot, *batch, *scalar, "n " + std::to_string(n) + " seed " + std::to_string(seed));
    }
  }
}

TEST(BatchDistance, TiesGoToTheFirstObstacleAsInTheScalarRoutine) {
  // The same capsule three times (lanes 3, 20 and 40) and a robot capsule
  // equidistant from two obstacles: the lowest index wins.
  auto batch = std::make_unique<Batch>();
  auto scalar = std::make_unique<ScalarSet>();
  Robot robot;
  ASSERT_TRUE(robot.push({V(0, 0, 0), V(0, 0, 1), 0.1}));
  ASSERT_TRUE(robot.push({V(5, 0, 0), V(5, 0, 1), 0.1}));
  for (int j = 0; j < 50; ++j) {
    const bool twin = j == 3 || j == 20 || j == 40;
    const Capsule<double> c = twin ? Capsule<double>{V(0.5, 0, 0.2), V(0.5, 0, 0.8), 0.05}
                                   : Capsule<double>{V(2.5, 3.0 + j, 0), V(2.5, 3.0 + j, 1), 0.05};
    bool stored = false;
    ASSERT_EQ(batch->push(c, stored), DistanceStatus::ok);
    ASSERT_TRUE(scalar->push(c));
  }
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> a, b;
  ASSERT_EQ(sidestep::min_distance(robot, *scalar, a), DistanceStatus::ok);
  ASSERT_EQ(sidestep::min_distance(robot, *batch, b), DistanceStatus::ok);
  EXPECT_EQ(b.robot_min_obstacle[0], 3);
  EXPECT_EQ(b.robot_min_obstacle[0], a.robot_min_obstacle[0]);
  EXPECT_EQ(b.robot_min_obstacle[1], a.robot_min_obstacle[1]);
  EXPECT_EQ(b.robot_index, a.robot_index);
  EXPECT_EQ(b.obstacle_index, a.obstacle_index);
  EXPECT_DOUBLE_EQ(b.closest.distance, 0.5 - 0.15);
}

TEST(BatchDistance, DenseSceneWhereTheBroadPhaseExcludesNothing) {
  // Every obstacle within 0.2 m of the arm: every block is computed.
  auto batch = std::make_unique<Batch>();
  auto scalar = std::make_unique<ScalarSet>();
  Robot robot;
  sidestep::testing::CaseGenerator gen(77);
  ASSERT_TRUE(robot.push({V(0, 0, 0.3), V(0, 0, 0.7), 0.1}));
  ASSERT_TRUE(robot.push({V(0, 0, 0.7), V(0.3, 0, 1.0), 0.1}));
  ASSERT_TRUE(robot.push({V(0.3, 0, 1.0), V(0.5, 0, 1.0), 0.08}));
  for (int j = 0; j < 1000; ++j) {
    const Capsule<double>& link = robot[j % 3];
    const V a = link.a + gen.uni(0, 1) * (link.b - link.a) + gen.unit() * gen.uni(0.1, 0.3);
    const Capsule<double> c{a, a + gen.unit() * gen.uni(0, 0.1), 0.02};
    bool stored = false;
    ASSERT_EQ(batch->push(c, stored), DistanceStatus::ok);
    ASSERT_TRUE(scalar->push(c));
  }
  expect_same_minimum(robot, *batch, *scalar, "dense");
}

TEST(BatchDistance, InvalidCapsulesAreRefusedAndAFullSetSaysSo) {
  auto batch = std::make_unique<sidestep::ObstacleArrays<double, 32>>();
  bool stored = true;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(batch->push({V(nan, 0, 0), V(0, 0, 0), 0.1}, stored), DistanceStatus::non_finite_input);
  EXPECT_FALSE(stored);
  EXPECT_EQ(batch->push({V(0, 0, 0), V(0, 0, 0), -0.1}, stored), DistanceStatus::out_of_range);
  EXPECT_FALSE(stored);
  EXPECT_EQ(batch->push({V(2e6, 0, 0), V(0, 0, 0), 0.1}, stored), DistanceStatus::out_of_range);
  EXPECT_EQ(batch->size(), 0);
  for (int j = 0; j < 32; ++j) {
    ASSERT_EQ(batch->push({V(j, 0, 0), V(j, 1, 0), 0.1}, stored), DistanceStatus::ok);
    ASSERT_TRUE(stored);
  }
  EXPECT_EQ(batch->push({V(0, 0, 0), V(0, 1, 0), 0.1}, stored), DistanceStatus::ok);
  EXPECT_FALSE(stored);
  EXPECT_EQ(batch->size(), 32);
  EXPECT_EQ(batch->capsule(7).a, V(7, 0, 0));
  EXPECT_EQ(batch->capsule(7).b, V(7, 1, 0));

  // A bad robot capsule is named, as by the scalar routine.
  Robot robot;
  ASSERT_TRUE(robot.push({V(0, 0, 0), V(0, 0, 1), 0.1}));
  ASSERT_TRUE(robot.push({V(0, 0, nan), V(0, 0, 1), 0.1}));
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> out;
  EXPECT_EQ(sidestep::min_distance(robot, *batch, out), DistanceStatus::non_finite_input);
  EXPECT_EQ(out.bad_robot_capsule, 1);
  EXPECT_EQ(out.robot_index, -1);
  std::array<double, 32> d{};
  d.fill(-7);
  EXPECT_EQ(sidestep::batch_distances(robot[1], *batch, d), DistanceStatus::non_finite_input);
  EXPECT_EQ(d[0], -7);  // nothing written
}

TEST(BatchDistance, ClearedSetForgetsEverything) {
  auto batch = std::make_unique<sidestep::ObstacleArrays<double, 32>>();
  bool stored = false;
  for (int j = 0; j < 20; ++j) ASSERT_EQ(batch->push({V(0.3, 0, 0), V(0.3, 0, 1), 0.1}, stored), DistanceStatus::ok);
  batch->clear();
  ASSERT_EQ(batch->push({V(2, 0, 0), V(2, 0, 1), 0.1}, stored), DistanceStatus::ok);
  Robot robot;
  ASSERT_TRUE(robot.push({V(0, 0, 0), V(0, 0, 1), 0.1}));
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> out;
  ASSERT_EQ(sidestep::min_distance(robot, *batch, out), DistanceStatus::ok);
  EXPECT_EQ(out.obstacle_index, 0);
  EXPECT_DOUBLE_EQ(out.robot_min[0], 2.0 - 0.2);  // not the cleared 0.3 m capsules
}

TEST(BatchDistance, FloatMatchesTheScalarFloatRoutine) {
  constexpr int kF = 256;
  auto batch = std::make_unique<sidestep::ObstacleArrays<float, kF>>();
  sidestep::RobotCapsuleSet<float> robot;
  sidestep::CapsuleSet<float, kF> scalar;
  std::array<float, kF> d{};
  float worst = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene s = random_scene(seed, 3, 250);
    robot.clear();
    batch->clear();
    scalar.clear();
    for (const auto& c : s.robot) ASSERT_TRUE(robot.push({c.a.cast<float>(), c.b.cast<float>(), float(c.radius)}));
    for (const auto& c : s.obstacles) {
      const Capsule<float> f{c.a.cast<float>(), c.b.cast<float>(), float(c.radius)};
      bool stored = false;
      ASSERT_EQ(batch->push(f, stored), DistanceStatus::ok);
      ASSERT_TRUE(scalar.push(f));
    }
    for (int i = 0; i < robot.size(); ++i) {
      ASSERT_EQ(sidestep::batch_distances(robot[i], *batch, d), DistanceStatus::ok);
      for (int j = 0; j < scalar.size(); ++j) {
        CapsuleDistance<float> r;
        ASSERT_EQ(sidestep::capsule_distance(robot[i], scalar[j], r), DistanceStatus::ok);
        // Float sums three products in another order than the packet kernel
        // (Eigen's scalar path), so the two differ by a few ulp of the
        // largest coordinate (1e3 m in the large_coordinates kind).
        const float scale = std::max({1.0f, robot[i].a.cwiseAbs().maxCoeff(), robot[i].b.cwiseAbs().maxCoeff(),
                                      scalar[j].a.cwiseAbs().maxCoeff(), scalar[j].b.cwiseAbs().maxCoeff()});
        worst = std::max(worst, std::abs(d[j] - r.distance) / scale);
        ASSERT_LE(std::abs(d[j] - r.distance), 4e-6f * scale) << "seed " << seed << " " << i << " " << j;
      }
    }
    sidestep::SetDistance<float, sidestep::kMaxRobotCapsules> a, b;
    ASSERT_EQ(sidestep::min_distance(robot, scalar, a), DistanceStatus::ok);
    ASSERT_EQ(sidestep::min_distance(robot, *batch, b), DistanceStatus::ok);
    EXPECT_NEAR(b.closest.distance, a.closest.distance, 4e-3);
  }
  std::printf("float: worst |batch - scalar| / max(1 m, largest coordinate) %.3g\n", static_cast<double>(worst));
}

}  // namespace
