// libFuzzer target: the batch distance against the scalar routine. Every
// input decodes into 1 to 3 robot capsules and up to 80 obstacle capsules
// (fresh, copies of an earlier one for ties, parallel to a robot capsule,
// meeting a robot axis, or far away), so blocks fill partly or wholly and
// the broad phase both excludes and passes. Invariants, or the run aborts:
//   - push() accepts exactly what validate() accepts, and stores it as given;
//   - a bad robot capsule gives the scalar routine's status and index;
//   - every batch distance equals capsule_distance within 1e-12 x scale;
//   - the set minimum: per robot capsule the same value (and an obstacle at
//     that value), the same closest distance, within the same tolerance;
//   - float: finite, and within a float tolerance of the scalar float routine.
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "fuzz_input.hpp"
#include "sidestep/core/sidestep.hpp"

namespace {

constexpr int kCap = 80;

void check(bool ok, const char* what, double a = 0, double b = 0) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s (%.17g, %.17g)\n", what, a, b);
    std::abort();
  }
}

template <typename S>
S max_abs(const sidestep::Capsule<S>& c) {
  return std::max({c.a.cwiseAbs().maxCoeff(), c.b.cwiseAbs().maxCoeff(), std::abs(c.radius)});
}

sidestep::Capsule<double> decode(sidestep::fuzz::Input& in, int mode) {
  sidestep::Capsule<double> k;
  for (int i = 0; i < 3; ++i) k.a[i] = in.number(mode);
  const int shape = in.byte();
  for (int i = 0; i < 3; ++i) k.b[i] = in.number(mode);
  if (shape % 4 == 1) k.b = k.a;  // sphere
  k.radius = std::abs(in.number(mode)) * ((shape / 4) % 2 ? 1.0 : 0.05);
  return k;
}

template <typename S>
sidestep::Capsule<S> as(const sidestep::Capsule<double>& c) {
  return {c.a.cast<S>(), c.b.cast<S>(), static_cast<S>(c.radius)};
}

/// Batch against scalar for scalar type S; tol_rel scales with the largest
/// coordinate of the pair (1 m at least).
template <typename S>
void compare(const std::vector<sidestep::Capsule<double>>& robot_d,
             const std::vector<sidestep::Capsule<double>>& obstacles_d, double tol_rel) {
  sidestep::RobotCapsuleSet<S> robot;
  for (const auto& c : robot_d) (void)robot.push(as<S>(c));
  auto batch = std::make_unique<sidestep::ObstacleArrays<S, kCap>>();
  sidestep::CapsuleSet<S, kCap> scalar;
  std::vector<sidestep::Capsule<S>> kept;
  for (const auto& cd : obstacles_d) {
    const sidestep::Capsule<S> c = as<S>(cd);
    bool stored = false;
    const auto st = batch->push(c, stored);
    check(st == sidestep::validate(c), "push status is validate's");
    if (st != sidestep::DistanceStatus::ok) {
      check(!stored, "refused capsule not stored");
      continue;
    }
    check(stored, "valid capsule stored below capacity");
    const auto back = batch->capsule(batch->size() - 1);
    check(back.a == c.a && back.b == c.b && back.radius == c.radius, "stored as given");
    (void)scalar.push(c);
    kept.push_back(c);
  }
  sidestep::SetDistance<S, sidestep::kMaxRobotCapsules> a, b;
  const auto sa = sidestep::min_distance(robot, scalar, a);
  const auto sb = sidestep::min_distance(robot, *batch, b);
  check(sa == sb, "status");
  if (sa != sidestep::DistanceStatus::ok) {
    check(a.bad_robot_capsule == b.bad_robot_capsule && b.bad_obstacle == -1, "bad capsule named");
    return;
  }
  auto scale_of = [&](int i, int j) {
    return std::max(1.0, static_cast<double>(std::max(max_abs(robot[i]), max_abs(kept[j]))));
  };
  auto d = std::make_unique<typename sidestep::ObstacleArrays<S, kCap>::Distances>();
  for (int i = 0; i < robot.size(); ++i) {
    check(sidestep::batch_distances(robot[i], *batch, *d) == sidestep::DistanceStatus::ok, "batch status");
    for (int j = 0; j < scalar.size(); ++j) {
      sidestep::CapsuleDistance<S> r;
      check(sidestep::capsule_distance(robot[i], kept[j], r) == sidestep::DistanceStatus::ok, "scalar status");
      check(std::isfinite((*d)[j]), "finite", static_cast<double>((*d)[j]));
      check(std::abs(static_cast<double>((*d)[j] - r.distance)) <= tol_rel * scale_of(i, j), "pair",
            static_cast<double>((*d)[j]), static_cast<double>(r.distance));
    }
    if (scalar.empty()) {
      check(b.robot_min_obstacle[i] == -1, "empty set: no obstacle");
      continue;
    }
    const int ja = a.robot_min_obstacle[i], jb = b.robot_min_obstacle[i];
    check(jb >= 0 && jb < scalar.size(), "obstacle index");
    const double tol = tol_rel * std::max(scale_of(i, ja), scale_of(i, jb));
    check(std::abs(static_cast<double>(a.robot_min[i] - b.robot_min[i])) <= tol, "robot minimum",
          static_cast<double>(a.robot_min[i]), static_cast<double>(b.robot_min[i]));
    check(std::abs(static_cast<double>((*d)[jb] - b.robot_min[i])) <= tol, "minimum is its obstacle's distance");
  }
  if (!scalar.empty() && !robot.empty()) {
    check(b.robot_index >= 0 && b.obstacle_index >= 0, "closest pair named");
    const double tol =
        tol_rel * std::max(scale_of(a.robot_index, a.obstacle_index), scale_of(b.robot_index, b.obstacle_index));
    check(std::abs(static_cast<double>(a.closest.distance - b.closest.distance)) <= tol, "closest",
          static_cast<double>(a.closest.distance), static_cast<double>(b.closest.distance));
    check(std::abs(b.closest.direction.norm() - S(1)) <= S(1e-5), "unit direction");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sidestep::fuzz::Input in(data, size);
  const int mode = in.byte();
  std::vector<sidestep::Capsule<double>> robot(1 + in.byte() % 3);
  for (auto& c : robot) c = decode(in, mode);
  const int n = in.byte() % (kCap + 1);
  std::vector<sidestep::Capsule<double>> obstacles;
  for (int j = 0; j < n; ++j) {
    const int kind = in.byte() % 6;
    const auto& link = robot[static_cast<std::size_t>(j) % robot.size()];
    sidestep::Capsule<double> c;
    if (kind == 1 && !obstacles.empty()) {
      c = obstacles[in.byte() % obstacles.size()];  // a tie
    } else if (kind == 2) {
      c = decode(in, mode);  // parallel to a robot capsule
      c.b = c.a + (link.b - link.a) * (in.byte() % 2 ? 1.0 : -0.5);
    } else if (kind == 3) {
      c = decode(in, mode);  // meets the robot's axis
      c.a = 0.5 * (link.a + link.b);
    } else if (kind == 4) {
      c = decode(in, mode);  // far away: the broad phase excludes it
      c.a.x() += 500.0;
      c.b.x() += 500.0;
    } else {
      c = decode(in, mode);
    }
    obstacles.push_back(c);
  }
  compare<double>(robot, obstacles, 1e-12);
  // Float: the scalar routine sums in another order, so a few float ulps.
  compare<float>(robot, obstacles, 1e-5);
  return 0;
}
