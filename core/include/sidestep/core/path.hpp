// sidestep core: the nominal path, defined off line as a sequence of
// segments, and the goal point p_g that moves along it.
//
// Segment types: straight line, and circular arc (from start to end about a
// centre, the shorter way round, in the plane the three points span). Each
// segment has its own speed and says whether collision avoidance is active
// on it (a "CA segment"). Positions in the robot base frame (m).
#pragma once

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
};

/// Moves the goal point along the path by speed * dt unless `hold` (the
/// human is in the safety zone on a CA segment). Crosses into the next
/// segment when one ends; stops at the end of the last.
template <typename S, int Cap>
void advance_goal(const Path<S, Cap>& path, S dt_s, bool hold, GoalPoint<S>& g) noexcept {
  if (path.size() == 0) {
    g.finished = true;
    return;
  }
  if (hold || g.finished) return;
  S remaining_time = dt_s;
  while (remaining_time > S(0) && !g.finished) {
    const PathSegment<S>& seg = path[g.segment];
    const S left = seg.length_m() - g.arc_m;
    const S step = seg.speed_mps * remaining_time;
    if (step < left) {
      g.arc_m += step;
      return;
    }
    remaining_time -= left / seg.speed_mps;
    if (g.segment + 1 < path.size()) {
      ++g.segment;
      g.arc_m = S(0);
    } else {
      g.arc_m = seg.length_m();
      g.finished = true;
    }
  }
}

template <typename S, int Cap>
[[nodiscard]] Vec3<S> goal_position(const Path<S, Cap>& path, const GoalPoint<S>& g) noexcept {
  if (path.size() == 0) return Vec3<S>::Zero();
  return path[g.segment].at(g.arc_m);
}

}  // namespace sidestep
