// sidestep core: segments, capsules and their minimum distance.
//
// A capsule is the set of points within `radius` of the segment [a, b]
// (its axis). a == b gives a sphere. Distances are signed: the distance
// between the two axes minus both radii, so a negative value is a
// penetration depth and is reported as such.
#pragma once

#include "sidestep/core/types.hpp"

namespace sidestep {

template <typename S>
struct Segment {
  Vec3<S> a = Vec3<S>::Zero();
  Vec3<S> b = Vec3<S>::Zero();
};

template <typename S>
struct Capsule {
  Vec3<S> a = Vec3<S>::Zero();  ///< axis start (m)
  Vec3<S> b = Vec3<S>::Zero();  ///< axis end (m)
  S radius = S(0);              ///< m, >= 0
};

enum class DistanceStatus : unsigned char {
  ok = 0,
  non_finite_input,  ///< a coordinate or radius is NaN or inf
  out_of_range,      ///< |coordinate| or radius > kMaxCoordinate_m, or radius < 0
};

/// How the separation direction was obtained.
enum class DirectionSource : unsigned char {
  closest_points = 0,  ///< (p1 - p2) / |p1 - p2|
  axes_normal,         ///< axes intersect: normal of the plane both axes span
  axis_perpendicular,  ///< axes intersect and are parallel: a normal of axis 1
  world_up,            ///< both capsules are coincident spheres: +z
};

template <typename S>
struct CapsuleDistance {
  S distance = S(0);             ///< signed surface distance (m); < 0: penetration
  S axis_distance = S(0);        ///< distance between the two axes (m), >= 0
  S s = S(0);                    ///< parameter of p1 on capsule 1's axis, in [0, 1]
  S t = S(0);                    ///< parameter of p2 on capsule 2's axis, in [0, 1]
  Vec3<S> p1 = Vec3<S>::Zero();  ///< closest point on capsule 1's axis
  Vec3<S> p2 = Vec3<S>::Zero();  ///< closest point on capsule 2's axis
  /// Unit separation direction from capsule 2 towards capsule 1 ("robot point
  /// minus obstacle point" when capsule 1 is the robot's). Always unit length
  /// when the status is ok; see DirectionSource for the fallbacks.
  Vec3<S> direction = Vec3<S>::UnitZ();
  DirectionSource direction_source = DirectionSource::closest_points;

  /// Closest point on capsule 1's surface (m).
  [[nodiscard]] Vec3<S> surface1(S r1) const noexcept { return p1 - r1 * direction; }
  /// Closest point on capsule 2's surface (m).
  [[nodiscard]] Vec3<S> surface2(S r2) const noexcept { return p2 + r2 * direction; }
};

/// Axis distance below which the two axes are considered to intersect and
/// the direction falls back (m). It is far below any physical tolerance and
/// far above the rounding of coordinates of cell size.
template <typename S>
inline constexpr S kAxesTouch_m = std::is_same_v<S, float> ? S(1e-6) : S(1e-12);

template <typename S>
[[nodiscard]] DistanceStatus validate(const Capsule<S>& c) noexcept {
  // One comparison per number: |x| <= bound is false for NaN and inf too.
  constexpr S kMax = kMaxCoordinate_m<S>;
  bool in_range = c.radius >= S(0) && c.radius <= kMax;
  for (int i = 0; i < 3; ++i) {
    in_range = in_range && std::abs(c.a[i]) <= kMax && std::abs(c.b[i]) <= kMax;
  }
  if (in_range) return DistanceStatus::ok;
  const bool finite = all_finite(c.a) && all_finite(c.b) && std::isfinite(c.radius);
  return finite ? DistanceStatus::out_of_range : DistanceStatus::non_finite_input;
}

namespace detail {

/// Parameter in [0, 1] of the point of segment (o, o + dir) closest to x,
/// where dd = dir.dot(dir). A zero-length segment gives 0.
template <typename S>
[[nodiscard]] S project_param(const Vec3<S>& x, const Vec3<S>& o, const Vec3<S>& dir, S dd) noexcept {
  if (!(dd > S(0))) return S(0);
  return clamp01((x - o).dot(dir) / dd);
}

/// v / |v| for any non-zero finite v, however short: it is first divided by
/// its largest component, so no square underflows and no divisor is
/// subnormal.
template <typename S>
[[nodiscard]] Vec3<S> unit_of(const Vec3<S>& v) noexcept {
  const Vec3<S> y = v / v.cwiseAbs().maxCoeff();
  return y / y.norm();
}

/// A unit vector orthogonal to u (u != 0): u x e_k with e_k the basis axis
/// least aligned with u; ties go to the lowest index.
template <typename S>
[[nodiscard]] Vec3<S> any_perpendicular(const Vec3<S>& u) noexcept {
  int k = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs(u[i]) < std::abs(u[k])) k = i;
  }
  const Vec3<S> n = u.cross(Vec3<S>::Unit(k));
  return unit_of(n);  // scale-free: u may be so short its square underflows
}

/// Deterministic sign for a fallback direction: point from capsule 2's
/// centre towards capsule 1's, else make the largest component positive.
template <typename S>
[[nodiscard]] Vec3<S> orient(const Vec3<S>& n, const Vec3<S>& centre_gap) noexcept {
  const S dot = n.dot(centre_gap);
  if (dot > S(0)) return n;
  if (dot < S(0)) return -n;
  int k = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs(n[i]) > std::abs(n[k])) k = i;
  }
  return n[k] < S(0) ? Vec3<S>(-n) : n;
}

}  // namespace detail

/// Minimum distance between capsule 1 and capsule 2.
///
/// Method: the squared axis distance is a convex quadratic over the square
/// (s, t) in [0, 1]^2.
///  - Axes more than ~1e-4 rad from parallel: the lines' common perpendicular
///    foot s* (solved with cross products, which keeps its relative accuracy
///    for nearly parallel axes) is clamped to [0, 1], t is the exact clamped
///    projection of that point, and if t had to be clamped, s is re-projected
///    from the clamped t. For a convex quadratic on a box this reaches the
///    minimiser.
///  - Nearly parallel, parallel, collinear or zero-length axes: the minimiser
///    lies on an edge of the square (or the lines' foot, if inside); all five
///    candidates are evaluated with the true point distance and the smallest
///    wins (first in order on ties), so no special case is needed.
///
/// Fallbacks for the direction when the axes touch (axis_distance <=
/// kAxesTouch_m): the normal of the plane spanned by both axes; if they are
/// parallel (or one is a point), a normal of capsule 1's axis (of capsule 2's
/// if capsule 1 is a sphere); for two coincident spheres, +z. A fallback
/// normal is signed to point from capsule 2's centre to capsule 1's, else to
/// make its largest component positive.
///
/// Errors: non-finite or out-of-range input returns that status and leaves
/// the documented error result in `out`: distance 0 (contact), direction +z,
/// points and parameters zero. Callers must treat it as contact and stop.
namespace detail {
/// The distance kernel for capsules already validated.
template <typename S>
void capsule_distance_valid(const Capsule<S>& c1, const Capsule<S>& c2, CapsuleDistance<S>& out) noexcept {
  const Vec3<S> u = c1.b - c1.a;
  const Vec3<S> v = c2.b - c2.a;
  const S uu = u.dot(u);
  const S vv = v.dot(v);
  const Vec3<S> n = u.cross(v);
  const S nn = n.dot(n);

  S best_s = S(0);
  S best_t = S(0);
  // sin^2 of the angle between the axes above 1e-8 (about 1e-4 rad), and
  // both squared lengths representable (in float they can underflow to 0
  // while the cross product does not).
  if (uu > S(0) && vv > S(0) && nn > S(1e-8) * uu * vv) {
    const Vec3<S> g = c2.a - c1.a;
    best_s = clamp01(g.cross(v).dot(n) / nn);
    const S t_raw = (c1.a + best_s * u - c2.a).dot(v) / vv;
    best_t = clamp01(t_raw);
    if (best_t != t_raw) best_s = project_param(Vec3<S>(c2.a + best_t * v), c1.a, u, uu);
  } else {
    S best_d2 = std::numeric_limits<S>::infinity();
    auto consider = [&](S s, S t) noexcept {
      const Vec3<S> w = (c1.a + s * u) - (c2.a + t * v);
      const S d2 = w.dot(w);
      if (d2 < best_d2) {
        best_d2 = d2;
        best_s = s;
        best_t = t;
      }
    };
    if (nn > S(0)) {
      const Vec3<S> g = c2.a - c1.a;
      const S s = g.cross(v).dot(n) / nn;
      const S t = g.cross(u).dot(n) / nn;
      if (s >= S(0) && s <= S(1) && t >= S(0) && t <= S(1)) consider(s, t);
    }
    consider(S(0), project_param(c1.a, c2.a, v, vv));
    consider(S(1), project_param(Vec3<S>(c1.b), c2.a, v, vv));
    consider(project_param(c2.a, c1.a, u, uu), S(0));
    consider(project_param(Vec3<S>(c2.b), c1.a, u, uu), S(1));
  }

  out.s = best_s;
  out.t = best_t;
  out.p1 = c1.a + best_s * u;
  out.p2 = c2.a + best_t * v;
  const Vec3<S> w = out.p1 - out.p2;
  out.axis_distance = w.norm();
  out.distance = out.axis_distance - c1.radius - c2.radius;

  if (out.axis_distance > kAxesTouch_m<S>) {
    out.direction = w / out.axis_distance;
    out.direction_source = DirectionSource::closest_points;
    return;
  }
  // Fallbacks work on unit directions (unit_of scales before it squares), so
  // axes too short for their squares to be representable still give a unit
  // vector.
  const Vec3<S> centre_gap = S(0.5) * ((c1.a + c1.b) - (c2.a + c2.b));
  const bool has_u = u.cwiseAbs().maxCoeff() > S(0);
  const bool has_v = v.cwiseAbs().maxCoeff() > S(0);
  const Vec3<S> n_unit = has_u && has_v ? Vec3<S>(detail::unit_of(u).cross(detail::unit_of(v))) : Vec3<S>::Zero();
  // The axes span a plane only if their cross product is not lost in rounding.
  if (n_unit.norm() > S(64) * std::numeric_limits<S>::epsilon()) {
    out.direction = detail::orient(detail::unit_of(n_unit), centre_gap);
    out.direction_source = DirectionSource::axes_normal;
  } else if (has_u || has_v) {
    out.direction = detail::orient(detail::any_perpendicular(has_u ? u : v), centre_gap);
    out.direction_source = DirectionSource::axis_perpendicular;
  } else {
    out.direction = Vec3<S>::UnitZ();
    out.direction_source = DirectionSource::world_up;
  }
}
}  // namespace detail

template <typename S>
[[nodiscard]] DistanceStatus capsule_distance(const Capsule<S>& c1, const Capsule<S>& c2,
                                              CapsuleDistance<S>& out) noexcept {
  const DistanceStatus v1 = validate(c1);
  const DistanceStatus v2 = validate(c2);
  if (v1 != DistanceStatus::ok || v2 != DistanceStatus::ok) {
    out = CapsuleDistance<S>{};
    // Non-finite outranks out-of-range, so the status does not depend on order.
    if (v1 == DistanceStatus::non_finite_input || v2 == DistanceStatus::non_finite_input) {
      return DistanceStatus::non_finite_input;
    }
    return DistanceStatus::out_of_range;
  }
  detail::capsule_distance_valid(c1, c2, out);
  return DistanceStatus::ok;
}

/// The body tag of a capsule that belongs to no tracked body (a fixture, or
/// a sensor that does not tell people apart).
inline constexpr int kNoBody = -1;

/// A fixed-capacity set of capsules, with the velocity of each axis endpoint
/// (m/s; zero for static obstacles) and the body each belongs to (a
/// tracker's person id >= 0, or kNoBody). Capacity is a compile-time bound;
/// size() is the number in use.
template <typename S, int Capacity>
class CapsuleSet {
  static_assert(Capacity > 0, "CapsuleSet needs a positive capacity");

 public:
  static constexpr int capacity = Capacity;

  /// Empty, with every slot defined (Eigen leaves a vector's value
  /// undefined): a set copies whole, as the cell copies its obstacles.
  CapsuleSet() noexcept {
    vel_a_.fill(Vec3<S>::Zero());
    vel_b_.fill(Vec3<S>::Zero());
    body_.fill(kNoBody);
  }

  /// Appends a capsule; returns false (and changes nothing) when full.
  [[nodiscard]] bool push(const Capsule<S>& c, const Vec3<S>& vel_a = Vec3<S>::Zero(),
                          const Vec3<S>& vel_b = Vec3<S>::Zero(), int body = kNoBody) noexcept {
    if (size_ >= Capacity) return false;
    items_[size_] = c;
    vel_a_[size_] = vel_a;
    vel_b_[size_] = vel_b;
    body_[size_] = body;
    ++size_;
    return true;
  }
  void clear() noexcept { size_ = 0; }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] const Capsule<S>& operator[](int i) const noexcept { return items_[i]; }
  [[nodiscard]] Capsule<S>& operator[](int i) noexcept { return items_[i]; }
  [[nodiscard]] const Vec3<S>& vel_a(int i) const noexcept { return vel_a_[i]; }
  [[nodiscard]] const Vec3<S>& vel_b(int i) const noexcept { return vel_b_[i]; }
  [[nodiscard]] int body(int i) const noexcept { return body_[i]; }
  /// Velocity of the axis point at parameter t (linear interpolation).
  [[nodiscard]] Vec3<S> point_velocity(int i, S t) const noexcept { return (S(1) - t) * vel_a_[i] + t * vel_b_[i]; }

 private:
  std::array<Capsule<S>, Capacity> items_{};
  std::array<Vec3<S>, Capacity> vel_a_{};
  std::array<Vec3<S>, Capacity> vel_b_{};
  std::array<int, Capacity> body_{};
  int size_ = 0;
};

/// Obstacle capacity of the shipped configurations: a human is 5 capsules,
/// so this holds several people plus static fixtures (4 people and 12
/// fixture capsules, or 6 people and 2).
inline constexpr int kMaxObstacles = 32;
template <typename S>
using ObstacleSet = CapsuleSet<S, kMaxObstacles>;

/// Result of the minimum over a robot set x obstacle set.
template <typename S, int RobotCapacity>
struct SetDistance {
  int robot_index = -1;          ///< closest robot capsule, -1 if either set is empty
  int obstacle_index = -1;       ///< closest obstacle capsule
  CapsuleDistance<S> closest{};  ///< the pair result (capsule 1 = robot)
  /// Per robot capsule: its minimum distance over all obstacles (+inf if no
  /// obstacle) and which obstacle gives it.
  std::array<S, RobotCapacity> robot_min = filled(std::numeric_limits<S>::infinity());
  std::array<int, RobotCapacity> robot_min_obstacle = filled(-1);
  /// On error, the capsule that failed validation: exactly one of these is
  /// >= 0 (the other stays -1).
  int bad_robot_capsule = -1;
  int bad_obstacle = -1;

 private:
  template <typename T>
  static constexpr std::array<T, RobotCapacity> filled(T v) noexcept {
    std::array<T, RobotCapacity> a{};
    for (T& x : a) x = v;
    return a;
  }
};

namespace detail {
/// Axis-aligned box around a capsule.
template <typename S>
struct Aabb {
  Vec3<S> lo, hi;
};
template <typename S>
[[nodiscard]] Aabb<S> aabb(const Capsule<S>& c) noexcept {
  const Vec3<S> r = Vec3<S>::Constant(c.radius);
  return {c.a.cwiseMin(c.b) - r, c.a.cwiseMax(c.b) + r};
}
/// True if the boxes are provably farther apart than `bound` (m), so no pair
/// of points inside them is closer: the box gap is a lower bound of the
/// capsule distance.
template <typename S>
[[nodiscard]] bool farther_than(const Aabb<S>& x, const Aabb<S>& y, S bound) noexcept {
  const Vec3<S> gap = (y.lo - x.hi).cwiseMax(x.lo - y.hi).cwiseMax(Vec3<S>::Zero());
  const S g2 = gap.dot(gap);
  return bound < S(0) ? g2 > S(0) : g2 > bound * bound;
}
}  // namespace detail

/// Resets `out` and validates every capsule of both sets: the first
/// invalid one's status, named in out.bad_robot_capsule or out.bad_obstacle.
template <typename S, int RC, int OC>
[[nodiscard]] DistanceStatus validate_sets(const CapsuleSet<S, RC>& robot, const CapsuleSet<S, OC>& obstacles,
                                           SetDistance<S, RC>& out) noexcept {
  out = SetDistance<S, RC>{};
  for (int i = 0; i < robot.size(); ++i) {
    const DistanceStatus st = validate(robot[i]);
    if (st != DistanceStatus::ok) {
      out.bad_robot_capsule = i;
      return st;
    }
  }
  for (int j = 0; j < obstacles.size(); ++j) {
    const DistanceStatus st = validate(obstacles[j]);
    if (st != DistanceStatus::ok) {
      out.bad_obstacle = j;
      return st;
    }
  }
  return DistanceStatus::ok;
}

/// Minimum distance between every robot capsule and every obstacle capsule.
/// Ties keep the first pair in (obstacle, robot) order. An invalid capsule
/// anywhere aborts with its status (see capsule_distance) and names the capsule
/// (bad_robot_capsule or bad_obstacle).
///
/// Broad phase: a pair is skipped when the gap between the two capsules'
/// axis-aligned boxes already exceeds that robot capsule's minimum so far.
/// The gap is a lower bound of the distance, so the results equal the
/// all-pairs computation; the cost stays linear in the number of obstacles
/// with a small constant when most of them are far.
template <typename S, int RC, int OC>
[[nodiscard]] DistanceStatus min_distance(const CapsuleSet<S, RC>& robot, const CapsuleSet<S, OC>& obstacles,
                                          SetDistance<S, RC>& out) noexcept {
  if (const DistanceStatus st = validate_sets(robot, obstacles, out); st != DistanceStatus::ok) return st;
  std::array<detail::Aabb<S>, RC> robot_box;
  for (int i = 0; i < robot.size(); ++i) robot_box[i] = detail::aabb(robot[i]);
  S best = std::numeric_limits<S>::infinity();
  CapsuleDistance<S> r;
  for (int j = 0; j < obstacles.size(); ++j) {
    const detail::Aabb<S> box = detail::aabb(obstacles[j]);
    for (int i = 0; i < robot.size(); ++i) {
      if (detail::farther_than(robot_box[i], box, out.robot_min[i])) continue;
      detail::capsule_distance_valid(robot[i], obstacles[j], r);
      if (r.distance < out.robot_min[i]) {
        out.robot_min[i] = r.distance;
        out.robot_min_obstacle[i] = j;
      }
      if (r.distance < best) {
        best = r.distance;
        out.robot_index = i;
        out.obstacle_index = j;
        out.closest = r;
      }
    }
  }
  return DistanceStatus::ok;
}

}  // namespace sidestep
