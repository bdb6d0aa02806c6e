// sidestep core: the nominal path, defined off line as a sequence of
// segments, and the goal point p_g that moves along it.
//
// Segment types: straight line, and circular arc (from start to end about a
// centre, the shorter way round, in the plane the three points span). Each
// segment has its own speed and says whether collision avoidance is active
// on it (a "CA segment"). Positions in the robot base frame (m).
#pragma once

#include <algorithm>

#include "sidestep/core/types.hpp"

namespace sidestep {

enum class SegmentType : unsigned char { line, arc };

template <typename S>
struct PathSegment {
  Vec3<S> start_m = Vec3<S>::Zero();
  Vec3<S> end_m = Vec3<S>::Zero();
  S speed_mps = S(0);             ///< nominal speed of the goal point, > 0
  bool avoidance_enabled = true;  ///< collision avoidance active on this segment
  SegmentType type = SegmentType::line;
  Vec3<S> centre_m = Vec3<S>::Zero();  ///< arc only: |start - centre| = |end - centre|

  [[nodiscard]] S length_m() const noexcept {
    if (type == SegmentType::line) return (end_m - start_m).norm();
    return (start_m - centre_m).norm() * arc_angle_rad();
  }
  /// Angle swept by an arc (rad), in (0, pi).
  [[nodiscard]] S arc_angle_rad() const noexcept {
    const Vec3<S> a = start_m - centre_m, b = end_m - centre_m;
    return std::atan2(a.cross(b).norm(), a.dot(b));
  }
  /// The point at arc length `arc_m` from the start (clamped to the segment).
  [[nodiscard]] Vec3<S> at(S arc_m) const noexcept {
    const S L = length_m();
    if (!(L > S(0))) return start_m;
    const S f = clamp01(arc_m / L);
    if (type == SegmentType::line) return start_m + f * (end_m - start_m);
    // Rotate (start - centre) about the arc's normal by f * angle.
    const Vec3<S> a = start_m - centre_m, b = end_m - centre_m;
    const Vec3<S> n = a.cross(b).normalized();
    const S phi = f * arc_angle_rad();
    return centre_m + a * std::cos(phi) + n.cross(a) * std::sin(phi);
  }
  /// The unit direction of travel at arc length `arc_m` (clamped); zero for
  /// a segment of no length.
  [[nodiscard]] Vec3<S> tangent(S arc_m) const noexcept {
    const S L = length_m();
    if (!(L > S(0))) return Vec3<S>::Zero();
    if (type == SegmentType::line) return (end_m - start_m) / L;
    const Vec3<S> a = start_m - centre_m, b = end_m - centre_m;
    const Vec3<S> n = a.cross(b).normalized();
    const S phi = clamp01(arc_m / L) * arc_angle_rad();
    // d/dphi of the point in at(), normalised: |a| cancels.
    return (n.cross(a) * std::cos(phi) - a * std::sin(phi)) / a.norm();
  }
};

enum class PathStatus : unsigned char { ok = 0, full, invalid_segment };

template <typename S, int Capacity>
class Path {
  static_assert(Capacity > 0, "a path needs a positive capacity");

 public:
  /// Appends a segment. Returns invalid_segment for non-finite points, a
  /// non-positive or non-finite speed, and full when there is no room.
  [[nodiscard]] PathStatus push(const PathSegment<S>& seg) noexcept {
    if (!all_finite(seg.start_m) || !all_finite(seg.end_m) || !std::isfinite(seg.speed_mps) ||
        !(seg.speed_mps > S(0))) {
      return PathStatus::invalid_segment;
    }
    if (seg.type == SegmentType::arc) {
      // Both ends on one circle (to 1 mm), and a defined plane: not a full
      // or half turn, nor a zero one.
      const S ra = (seg.start_m - seg.centre_m).norm(), rb = (seg.end_m - seg.centre_m).norm();
      const S angle = seg.arc_angle_rad();
      if (!all_finite(seg.centre_m) || !(ra > S(1e-3)) || std::abs(ra - rb) > S(1e-3) || !(angle > S(1e-3)) ||
          !(angle < S(3.14159265358979323846) - S(1e-3))) {
        return PathStatus::invalid_segment;
      }
    }
    if (size_ >= Capacity) return PathStatus::full;
    seg_[size_++] = seg;
    return PathStatus::ok;
  }
  [[nodiscard]] int size() const noexcept { return size_; }
  [[nodiscard]] const PathSegment<S>& operator[](int i) const noexcept { return seg_[i]; }

 private:
  std::array<PathSegment<S>, Capacity> seg_{};
  int size_ = 0;
};

/// The goal point: which segment, and how far along it (m).
template <typename S>
struct GoalPoint {
  int segment = 0;
  S arc_m = S(0);
  bool finished = false;  ///< reached the end of the last segment
  S speed_mps = S(0);     ///< its speed along the path in the last advance (m/s)
};

/// How the goal point may move in one cycle (advance_goal).
template <typename S>
struct GoalDrive {
  /// Fraction of the segment's nominal speed wanted, [0, 1]; 0 holds the
  /// goal. Reached at accel_mps2 (a hold brakes).
  S rate = S(1);
  /// A further fraction, [0, 1], applied at once: the speed override and
  /// the supervisor's scaling, which scale the robot's command at once too,
  /// so that the goal and the robot stop and restart together.
  S scale = S(1);
  /// The goal's speed changes by at most this much per second, towards the
  /// rate's speed, and it brakes in time for each later segment's speed,
  /// to stop at the path's end and, with stop_before_working, to stop at
  /// the start of the next CA-off segment (m/s^2). <= 0: the speed changes
  /// at once (the paper's goal point).
  S accel_mps2 = S(0);
  /// The goal may not enter a CA-off segment from a CA-on one this cycle:
  /// it waits at the boundary.
  bool stop_before_working = false;
};

/// The fastest the goal may move in a cycle of dt_s and still brake, at
/// `accel_mps2`, to each later segment's speed (x rate) by its start, to a
/// stop at the path's end and, with stop_before_working, to a stop at the
/// start of the next CA-off segment. For each such point k at s_k with
/// speed v_k, the braking curve from where this cycle ends:
/// v^2 <= v_k^2 + 2 a (s_k - v dt), so v <= -a dt + sqrt((a dt)^2 + v_k^2 + 2 a s_k),
/// which makes the speed fall by a dt per cycle, to the last.
template <typename S, int Cap>
[[nodiscard]] S goal_speed_cap(const Path<S, Cap>& path, const GoalPoint<S>& g, S accel_mps2, S dt_s, S rate,
                               bool stop_before_working) noexcept {
  const S a_dt = accel_mps2 * dt_s;
  S cap = std::numeric_limits<S>::infinity();
  S s = path[g.segment].length_m() - g.arc_m;
  for (int k = g.segment + 1; k <= path.size(); ++k) {
    const bool end = k == path.size();
    const bool wait = !end && stop_before_working && path[k - 1].avoidance_enabled && !path[k].avoidance_enabled;
    const S v_k = end || wait ? S(0) : path[k].speed_mps * rate;
    cap = std::min(cap, -a_dt + std::sqrt(a_dt * a_dt + v_k * v_k + S(2) * accel_mps2 * std::max(S(0), s)));
    if (end || wait) break;
    s += path[k].length_m();
  }
  return cap;
}

/// Moves the goal point along the path for dt_s: at the segment's nominal
/// speed times drive.rate, with the speed changing at most by
/// drive.accel_mps2 and braking to the next stop point (see GoalDrive).
/// Crosses into the next segment when one ends; stops at the end of the last.
template <typename S, int Cap>
void advance_goal(const Path<S, Cap>& path, S dt_s, const GoalDrive<S>& drive, GoalPoint<S>& g) noexcept {
  if (path.size() == 0) {
    g.finished = true;
    g.speed_mps = S(0);
    return;
  }
  const S rate = clamp01(drive.rate);
  const S scale = clamp01(drive.scale);
  const bool bounded = drive.accel_mps2 > S(0);
  if (g.finished || (!bounded && !(rate * scale > S(0)))) {
    g.speed_mps = S(0);
    return;
  }
  S v = path[g.segment].speed_mps * rate;
  if (bounded) {
    // Towards the rate's speed by at most a dt either way, and never faster
    // than it can brake to what comes (a hold too is a braking, over
    // v / a: the law, not the goal, keeps the robot off the person).
    const S a = drive.accel_mps2;
    v = std::max(v, g.speed_mps - a * dt_s);
    v = std::min({v, g.speed_mps + a * dt_s, goal_speed_cap(path, g, a, dt_s, rate, drive.stop_before_working)});
    v = std::min(v, path[g.segment].speed_mps * scale);
  }
  v = std::max(v, S(0));  // at rest it still passes segments of no length, and finishes at the end
  g.speed_mps = v;
  S remaining_time = dt_s;
  while (remaining_time > S(0) && !g.finished) {
    const PathSegment<S>& seg = path[g.segment];
    const S left = seg.length_m() - g.arc_m;
    // With an acceleration bound the goal keeps its speed into the next
    // segment (the cap braked it for a slower one; it speeds up for a
    // faster one from the next cycle). Without, each segment's own speed.
    const S speed = bounded ? v : seg.speed_mps * (rate * scale);
    const S step = speed * remaining_time;
    if (step < left) {
      g.arc_m += step;
      return;
    }
    const bool waits = drive.stop_before_working && g.segment + 1 < path.size() && seg.avoidance_enabled &&
                       !path[g.segment + 1].avoidance_enabled;
    if (g.segment + 1 < path.size() && !waits) {
      remaining_time -= speed > S(0) ? left / speed : S(0);  // a segment of no length costs no time
      ++g.segment;
      g.arc_m = S(0);
    } else {
      g.arc_m = seg.length_m();
      if (waits) return;
      g.finished = true;
      g.speed_mps = S(0);
    }
  }
}

/// The paper's goal point: moves along the path by speed * dt unless `hold`
/// (the human is in the safety zone on a CA segment).
template <typename S, int Cap>
void advance_goal(const Path<S, Cap>& path, S dt_s, bool hold, GoalPoint<S>& g) noexcept {
  GoalDrive<S> d;
  d.rate = hold ? S(0) : S(1);
  advance_goal(path, dt_s, d, g);
}

template <typename S, int Cap>
[[nodiscard]] Vec3<S> goal_position(const Path<S, Cap>& path, const GoalPoint<S>& g) noexcept {
  if (path.size() == 0) return Vec3<S>::Zero();
  return path[g.segment].at(g.arc_m);
}

/// The goal point's velocity over the coming cycle (m/s): where `drive`
/// would take it in dt_s, less where it is, over dt_s. This, not its speed
/// in the last cycle, is what the robot must move at to be at the goal a
/// cycle later (a cycle's lag would put it ahead of a braking goal).
template <typename S, int Cap>
[[nodiscard]] Vec3<S> goal_velocity(const Path<S, Cap>& path, const GoalPoint<S>& g, S dt_s,
                                    const GoalDrive<S>& drive) noexcept {
  if (path.size() == 0 || !(dt_s > S(0))) return Vec3<S>::Zero();
  GoalPoint<S> next = g;
  advance_goal(path, dt_s, drive, next);
  return (goal_position(path, next) - goal_position(path, g)) / dt_s;
}

}  // namespace sidestep
