// sidestep core: the distance from the robot's capsules to many obstacle
// capsules at once (depth-camera point capsules, a dense static cell).
//
// The obstacles are stored as a structure of arrays in blocks of
// kBatchLanes: each block holds one Eigen array per coordinate, and the
// kernels run on them with Eigen's packet operations (SSE2 to SSE4.2 on
// x86-64, NEON on aarch64). The distance kernel is the scalar
// capsule_distance's general case, operation for operation; lanes that need
// its other case (nearly parallel axes, a zero-length axis) are recomputed
// by the scalar kernel. Only IEEE add, sub, mul, div, sqrt, min and max are
// used, with no contraction (the core is built with -ffp-contract=off), so
// the batch is as deterministic as the scalar routine; the tests require
// agreement within 1e-12 m in double (on x86-64 and aarch64 every test
// pair agrees bit for bit: Eigen sums a Vector3d's products in the same
// order).
//
// The set minimum filters first with the capsules' boxes, kept in float
// (rounded outwards, four lanes per packet), and visits the obstacle with
// the smallest box gap first, so the bound is tight from the start.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <limits>

#include "sidestep/core/geometry.hpp"

namespace sidestep {

/// Obstacles per block of the batch layout.
inline constexpr int kBatchLanes = 16;

/// One block of kBatchLanes obstacles: the axis endpoints a and b, the axis
/// vector v = b - a and v.v (as the scalar kernel computes them), the radius,
/// and the axis-aligned box of the capsule (lo, hi) in float, rounded
/// outwards: the box test is a filter, and float packets hold twice the
/// lanes of double ones.
template <typename S>
struct BatchBlock {
  using Lanes = Eigen::Array<S, kBatchLanes, 1>;
  using BoxLanes = Eigen::Array<float, kBatchLanes, 1>;
  Lanes ax, ay, az, bx, by, bz, vx, vy, vz, vv, r;
  BoxLanes lox, loy, loz, hix, hiy, hiz;
};

namespace detail {
/// x rounded to a float no greater (down) or no smaller (up) than x.
template <typename S>
[[nodiscard]] float float_down(S x) noexcept {
  const float f = static_cast<float>(x);
  return static_cast<S>(f) > x ? std::nextafter(f, -std::numeric_limits<float>::infinity()) : f;
}
template <typename S>
[[nodiscard]] float float_up(S x) noexcept {
  const float f = static_cast<float>(x);
  return static_cast<S>(f) < x ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}
}  // namespace detail

/// Obstacle capsules as a structure of arrays, in blocks of kBatchLanes.
/// Capacity (a multiple of kBatchLanes) is a compile-time bound; the storage
/// is inline (Capacity x (11 scalars + 6 floats)), so a large set belongs
/// in static or long-lived storage, not on a real-time thread's stack.
template <typename S, int Capacity>
class ObstacleArrays {
  static_assert(Capacity > 0 && Capacity % kBatchLanes == 0, "capacity must be a positive multiple of kBatchLanes");

 public:
  using Block = BatchBlock<S>;
  using Lanes = typename Block::Lanes;
  /// One value per obstacle slot (see batch_distances).
  using Distances = std::array<S, Capacity>;
  static constexpr int capacity = Capacity;
  static constexpr int blocks = Capacity / kBatchLanes;

  /// Empty, with every lane defined: unused lanes are zero-length capsules
  /// at the origin whose boxes are empty (lo = +inf, hi = -inf), so they never
  /// pass the broad phase unless nothing is known yet.
  ObstacleArrays() noexcept {
    for (Block& b : blocks_) clear_block(b);
  }

  /// Appends a capsule after validating it (see validate): returns ok, or
  /// the capsule's error and changes nothing. Returns false in `stored` when
  /// the set is full (status ok, nothing stored).
  [[nodiscard]] DistanceStatus push(const Capsule<S>& c, bool& stored) noexcept {
    stored = false;
    const DistanceStatus st = validate(c);
    if (st != DistanceStatus::ok) return st;
    if (size_ >= Capacity) return DistanceStatus::ok;
    Block& b = blocks_[size_ / kBatchLanes];
    const int k = size_ % kBatchLanes;
    const Vec3<S> v = c.b - c.a;
    const Vec3<S> rr = Vec3<S>::Constant(c.radius);
    const Vec3<S> lo = c.a.cwiseMin(c.b) - rr;
    const Vec3<S> hi = c.a.cwiseMax(c.b) + rr;
    b.ax[k] = c.a.x();
    b.ay[k] = c.a.y();
    b.az[k] = c.a.z();
    b.bx[k] = c.b.x();
    b.by[k] = c.b.y();
    b.bz[k] = c.b.z();
    b.vx[k] = v.x();
    b.vy[k] = v.y();
    b.vz[k] = v.z();
    b.vv[k] = v.dot(v);
    b.r[k] = c.radius;
    b.lox[k] = detail::float_down(lo.x());
    b.loy[k] = detail::float_down(lo.y());
    b.loz[k] = detail::float_down(lo.z());
    b.hix[k] = detail::float_up(hi.x());
    b.hiy[k] = detail::float_up(hi.y());
    b.hiz[k] = detail::float_up(hi.z());
    ++size_;
    stored = true;
    return DistanceStatus::ok;
  }

  void clear() noexcept {
    const int used = (size_ + kBatchLanes - 1) / kBatchLanes;
    for (int i = 0; i < used; ++i) clear_block(blocks_[i]);
    size_ = 0;
  }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] const Block& block(int i) const noexcept { return blocks_[i]; }

  /// Obstacle i as it was pushed.
  [[nodiscard]] Capsule<S> capsule(int i) const noexcept {
    const Block& b = blocks_[i / kBatchLanes];
    const int k = i % kBatchLanes;
    return {Vec3<S>(b.ax[k], b.ay[k], b.az[k]), Vec3<S>(b.bx[k], b.by[k], b.bz[k]), b.r[k]};
  }

 private:
  static void clear_block(Block& b) noexcept {
    constexpr float inf = std::numeric_limits<float>::infinity();
    b.ax.setZero();
    b.ay.setZero();
    b.az.setZero();
    b.bx.setZero();
    b.by.setZero();
    b.bz.setZero();
    b.vx.setZero();
    b.vy.setZero();
    b.vz.setZero();
    b.vv.setZero();
    b.r.setZero();
    b.lox.setConstant(inf);
    b.loy.setConstant(inf);
    b.loz.setConstant(inf);
    b.hix.setConstant(-inf);
    b.hiy.setConstant(-inf);
    b.hiz.setConstant(-inf);
  }

  std::array<Block, blocks> blocks_;
  int size_ = 0;
};

/// Obstacle capacity of the shipped batch configuration (its min_distance
/// and batch_distances are compiled into the core library).
inline constexpr int kMaxBatchObstacles = 1024;
template <typename S>
using ObstacleBatch = ObstacleArrays<S, kMaxBatchObstacles>;

namespace detail {

/// A robot capsule prepared for the block kernel.
template <typename S>
struct BatchAxis {
  Vec3<S> a, u;  ///< axis start, axis vector b - a
  S uu, radius;
  Eigen::Vector3f lo, hi;  ///< the capsule's box, rounded outwards to float
};

template <typename S>
[[nodiscard]] BatchAxis<S> batch_axis(const Capsule<S>& c) noexcept {
  const Vec3<S> u = c.b - c.a;
  const Aabb<S> box = aabb(c);
  const Eigen::Vector3f lo(float_down(box.lo.x()), float_down(box.lo.y()), float_down(box.lo.z()));
  const Eigen::Vector3f hi(float_up(box.hi.x()), float_up(box.hi.y()), float_up(box.hi.z()));
  return {c.a, u, u.dot(u), c.radius, lo, hi};
}

/// Lanes per 128-bit register (SSE, NEON).
template <typename S>
inline constexpr int kChunkLanes = static_cast<int>(16 / sizeof(S));

/// Signed distances from one robot capsule to the lanes of a block, with
/// the general case of capsule_distance_valid (the clamped common
/// perpendicular, re-projected once). `general` marks the lanes where that
/// case applies; the others must be recomputed by the scalar kernel.
template <typename S>
void block_distances(const BatchAxis<S>& c, const BatchBlock<S>& b, typename BatchBlock<S>::Lanes& d,
                     Eigen::Array<bool, kBatchLanes, 1>& general) noexcept {
  // Four registers' worth of lanes at a time: the three divides and the
  // square root are latency-bound, and four independent chains hide that
  // latency without spilling (BM_AllDistances_batch, 3 x 1000 pairs on the
  // development VM's SSE2: 35, 29, 26 and 30 us with 1, 2, 4 and 8
  // registers' worth).
  constexpr int P = 4 * kChunkLanes<S>;
  static_assert(kBatchLanes % P == 0);
  using L = Eigen::Array<S, P, 1>;
  using In = Eigen::Map<const L, Eigen::Aligned16>;  // P lanes start on 16 bytes
  const bool robot_has_axis = c.uu > S(0);           // as tested first by the scalar kernel
  // Local copies (the outputs could alias c): a1, u, u.u, 1e-8 u.u, r1.
  const L a1x = L::Constant(c.a.x()), a1y = L::Constant(c.a.y()), a1z = L::Constant(c.a.z());
  const L ux = L::Constant(c.u.x()), uy = L::Constant(c.u.y()), uz = L::Constant(c.u.z());
  const L uu = L::Constant(c.uu), uu_tol = L::Constant(S(1e-8) * c.uu), r1 = L::Constant(c.radius);
  for (int k = 0; k < kBatchLanes; k += P) {
    const In ax(b.ax.data() + k), ay(b.ay.data() + k), az(b.az.data() + k);
    const In vx(b.vx.data() + k), vy(b.vy.data() + k), vz(b.vz.data() + k);
    const In vv(b.vv.data() + k), r(b.r.data() + k);
    // n = u x v and n.n
    const L nx = uy * vz - uz * vy;
    const L ny = uz * vx - ux * vz;
    const L nz = ux * vy - uy * vx;
    const L nn = nx * nx + ny * ny + nz * nz;
    // g = a2 - a1; s = clamp((g x v).n / n.n)
    const L gx = ax - a1x;
    const L gy = ay - a1y;
    const L gz = az - a1z;
    const L s0 =
        (((gy * vz - gz * vy) * nx + (gz * vx - gx * vz) * ny + (gx * vy - gy * vx) * nz) / nn).max(S(0)).min(S(1));
    // t = clamp((a1 + s u - a2).v / v.v)
    const L t_raw = ((((a1x + s0 * ux) - ax) * vx + ((a1y + s0 * uy) - ay) * vy) + ((a1z + s0 * uz) - az) * vz) / vv;
    const L t = t_raw.max(S(0)).min(S(1));
    // if t was clamped: s = clamp((a2 + t v - a1).u / u.u)
    const L qx = ax + t * vx;
    const L qy = ay + t * vy;
    const L qz = az + t * vz;
    const L s_re = ((((qx - a1x) * ux + (qy - a1y) * uy) + (qz - a1z) * uz) / uu).max(S(0)).min(S(1));
    const L s = (t != t_raw).select(s_re, s0);
    // |p1 - p2| - r1 - r2
    const L px = (a1x + s * ux) - qx;
    const L py = (a1y + s * uy) - qy;
    const L pz = (a1z + s * uz) - qz;
    d.template segment<P>(k) = (px * px + py * py + pz * pz).sqrt() - r1 - r;
    general.template segment<P>(k) = (vv > S(0)) && (nn > uu_tol * vv);
  }
  if (!robot_has_axis) general.setConstant(false);
}

/// Squared gap between a robot capsule's box and each lane's box, in float:
/// within a few float roundings of a lower bound of the squared distance
/// when the capsules are apart (gap_limit allows for them), exactly 0 when
/// the boxes overlap, +inf for an unused lane.
template <typename S>
void block_box_gaps(const BatchAxis<S>& c, const BatchBlock<S>& b, typename BatchBlock<S>::BoxLanes& g2) noexcept {
  constexpr int P = kChunkLanes<float>;
  using L = Eigen::Array<float, P, 1>;
  using In = Eigen::Map<const L, Eigen::Aligned16>;  // P lanes start on 16 bytes
  // Local copies: the output could alias c, which would reload them per chunk.
  const L lo_x = L::Constant(c.lo.x()), lo_y = L::Constant(c.lo.y()), lo_z = L::Constant(c.lo.z());
  const L hi_x = L::Constant(c.hi.x()), hi_y = L::Constant(c.hi.y()), hi_z = L::Constant(c.hi.z());
  for (int k = 0; k < kBatchLanes; k += P) {
    const L gx = (In(b.lox.data() + k) - hi_x).max(lo_x - In(b.hix.data() + k)).max(0.0f);
    const L gy = (In(b.loy.data() + k) - hi_y).max(lo_y - In(b.hiy.data() + k)).max(0.0f);
    const L gz = (In(b.loz.data() + k) - hi_z).max(lo_z - In(b.hiz.data() + k)).max(0.0f);
    g2.template segment<P>(k) = gx * gx + gy * gy + gz * gz;
  }
}

/// The largest float squared box gap a pair can have and still be closer
/// than `bound` (m): bound^2 widened by 1e-5 relative and rounded up (the
/// float gap is within 5 roundings of 2^-24 of the true gap of the float
/// boxes, which contain the capsules), or 0 for a negative bound (only
/// overlapping boxes can hold a penetration, and a float gap is 0 exactly
/// when the boxes overlap).
template <typename S>
[[nodiscard]] float gap_limit(S bound) noexcept {
  if (bound < S(0)) return 0.0f;
  return float_up(bound * bound * S(1.00001));
}

/// Lanes of a block that pass the box test before the packet kernel is run
/// on the whole block rather than the scalar kernel on each.
inline constexpr int kPacketKernelLanes = 4;

}  // namespace detail

/// Signed distance from `robot_capsule` to every obstacle: out[j] for j <
/// obstacles.size() (the rest is left untouched). Each value is the one
/// capsule_distance gives for the pair, to rounding (the tests bound the
/// difference by 1e-12 m in double). The robot capsule is validated like
/// any capsule; on error nothing is written.
template <typename S, int OC>
[[nodiscard]] DistanceStatus batch_distances(const Capsule<S>& robot_capsule, const ObstacleArrays<S, OC>& obstacles,
                                             typename ObstacleArrays<S, OC>::Distances& out) noexcept {
  const DistanceStatus st = validate(robot_capsule);
  if (st != DistanceStatus::ok) return st;
  const detail::BatchAxis<S> c = detail::batch_axis(robot_capsule);
  typename ObstacleArrays<S, OC>::Lanes d;
  Eigen::Array<bool, kBatchLanes, 1> general;
  CapsuleDistance<S> r;
  for (int blk = 0; blk * kBatchLanes < obstacles.size(); ++blk) {
    detail::block_distances(c, obstacles.block(blk), d, general);
    const int n = std::min(kBatchLanes, obstacles.size() - blk * kBatchLanes);
    for (int k = 0; k < n; ++k) {
      const int j = blk * kBatchLanes + k;
      if (general[k]) {
        out[j] = d[k];
      } else {
        detail::capsule_distance_valid(robot_capsule, obstacles.capsule(j), r);
        out[j] = r.distance;
      }
    }
  }
  return DistanceStatus::ok;
}

/// min_distance over a batch of obstacles: the same result as the scalar
/// min_distance over the same capsules in the same order (per robot capsule
/// minimum and its obstacle, the closest pair with its full CapsuleDistance,
/// ties to the lowest obstacle index, then the lowest robot capsule), to
/// rounding. Obstacles were validated when they were pushed, so an error
/// names a robot capsule only.
///
/// Per robot capsule, best first:
///  1. the squared box gap to every obstacle (packet kernel), and the
///     obstacle with the smallest gap;
///  2. that obstacle's exact distance, an upper bound of the minimum;
///  3. every obstacle whose box gap is within the minimum so far: exactly,
///     lane by lane with the scalar kernel, or the whole block with the
///     packet kernel when kPacketKernelLanes or more of its lanes pass.
/// The box gap is a lower bound of the distance, so no skipped obstacle can
/// be closer. Stack: OC + OC / kBatchLanes floats of box gaps.
template <typename S, int RC, int OC>
[[nodiscard]] DistanceStatus min_distance(const CapsuleSet<S, RC>& robot, const ObstacleArrays<S, OC>& obstacles,
                                          SetDistance<S, RC>& out) noexcept {
  out = SetDistance<S, RC>{};
  for (int i = 0; i < robot.size(); ++i) {
    const DistanceStatus st = validate(robot[i]);
    if (st != DistanceStatus::ok) {
      out.bad_robot_capsule = i;
      return st;
    }
  }
  using Lanes = typename BatchBlock<S>::Lanes;
  const int n = obstacles.size();
  const int used_blocks = (n + kBatchLanes - 1) / kBatchLanes;
  std::array<typename BatchBlock<S>::BoxLanes, ObstacleArrays<S, OC>::blocks> gaps;
  std::array<float, ObstacleArrays<S, OC>::blocks> block_gap;  // the smallest gap per block
  Lanes d;
  Eigen::Array<bool, kBatchLanes, 1> general;
  CapsuleDistance<S> r;
  for (int i = 0; i < robot.size() && n > 0; ++i) {
    const detail::BatchAxis<S> c = detail::batch_axis(robot[i]);
    S& best = out.robot_min[i];
    int& best_j = out.robot_min_obstacle[i];
    float limit = std::numeric_limits<float>::infinity();  // gap_limit(best)
    auto consider = [&](S dist, int j) noexcept {
      if (dist < best || (dist == best && j < best_j)) {
        best = dist;
        best_j = j;
        limit = detail::gap_limit(best);
      }
    };
    // 1. Box gaps, and the block holding the smallest.
    int first_blk = 0;
    float first_gap = std::numeric_limits<float>::infinity();
    for (int blk = 0; blk < used_blocks; ++blk) {
      detail::block_box_gaps(c, obstacles.block(blk), gaps[blk]);
      block_gap[blk] = gaps[blk].minCoeff();
      if (block_gap[blk] < first_gap) {
        first_gap = block_gap[blk];
        first_blk = blk;
      }
    }
    // 2. The obstacle with the smallest gap (unused lanes are +inf).
    int first_k = 0;
    for (int k = 1; k < kBatchLanes; ++k) {
      if (gaps[first_blk][k] < gaps[first_blk][first_k]) first_k = k;
    }
    const int first_j = first_blk * kBatchLanes + first_k;
    detail::capsule_distance_valid(robot[i], obstacles.capsule(first_j), r);
    consider(r.distance, first_j);
    // 3. Everything the box test cannot exclude.
    for (int blk = 0; blk < used_blocks; ++blk) {
      if (block_gap[blk] > limit) continue;
      const int lanes = std::min(kBatchLanes, n - blk * kBatchLanes);
      const auto& g = gaps[blk];
      int count = 0;
      for (int k = 0; k < lanes; ++k) count += g[k] <= limit ? 1 : 0;
      if (count >= detail::kPacketKernelLanes) {
        detail::block_distances(c, obstacles.block(blk), d, general);
        for (int k = 0; k < lanes; ++k) {
          const int j = blk * kBatchLanes + k;
          if (general[k]) {
            consider(d[k], j);
          } else {
            detail::capsule_distance_valid(robot[i], obstacles.capsule(j), r);
            consider(r.distance, j);
          }
        }
        continue;
      }
      for (int k = 0; k < lanes; ++k) {
        const int j = blk * kBatchLanes + k;
        if (g[k] > limit || j == first_j) continue;
        detail::capsule_distance_valid(robot[i], obstacles.capsule(j), r);
        consider(r.distance, j);
      }
    }
  }
  // The closest pair: the smallest minimum, ties to the lower obstacle, then
  // the lower robot capsule (the scalar routine's (obstacle, robot) order).
  for (int i = 0; i < robot.size(); ++i) {
    const int j = out.robot_min_obstacle[i];
    if (j < 0) continue;
    if (out.robot_index < 0 || out.robot_min[i] < out.robot_min[out.robot_index] ||
        (out.robot_min[i] == out.robot_min[out.robot_index] && j < out.obstacle_index)) {
      out.robot_index = i;
      out.obstacle_index = j;
    }
  }
  if (out.robot_index >= 0) {
    detail::capsule_distance_valid(robot[out.robot_index], obstacles.capsule(out.obstacle_index), out.closest);
  }
  return DistanceStatus::ok;
}

}  // namespace sidestep
