// sidestep core: the tracker's people as bodies. Each confirmed track of the
// leg tracker (core/legs.hpp) becomes one five-capsule body (core/human.hpp)
// in the obstacle set, tagged with the track's id, so that the cell's person
// policy (core/cell.hpp) keeps each person apart: one who is lost is
// remembered, inflated, while the others stay fresh.
//
// A 2D scan gives where a person stands and how fast they walk, not how
// they hold their arms. The arms come from another sensor (the paper's IMU
// suits) or from a template; every key point of a body moves with the
// track's velocity.
#pragma once

#include <cstdint>

#include "sidestep/core/human.hpp"
#include "sidestep/core/legs.hpp"

namespace sidestep {

/// How a track becomes a body: its dimensions, the floor height in the
/// robot base frame (m), the arm pose, and how old a track's last
/// measurement may be (ns) for the body to count as fresh.
template <typename S>
struct BodyTemplate {
  HumanBodyDims<S> body{};
  HumanDimensions<S> radii{};
  S floor_z_m = S(0);
  ArmAngles<S> left{}, right{};
  /// A track not updated for longer is left out of the observation: the
  /// cell then keeps the person as last given and inflates them at
  /// person_speed_mps (a tracker's prediction is not a measurement).
  std::int64_t max_age_ns = 100'000'000;
};

/// Appends one body per confirmed track updated within tmpl.max_age_ns of
/// t_ns: the position predicted to t_ns, facing the robot base (the
/// origin), tagged with the track's id. Returns the number of bodies
/// appended; `dropped` counts the tracks that did not fit in `out`.
template <typename S, int MaxTracks, int Cap>
int tracked_bodies(const TrackerData<S, MaxTracks>& data, const BodyTemplate<S>& tmpl, std::int64_t t_ns,
                   CapsuleSet<S, Cap>& out, int& dropped) noexcept {
  int added = 0;
  dropped = 0;
  for (const Track<S>& k : data.tracks) {
    if (k.state != TrackState::confirmed || t_ns - k.last_seen_ns > tmpl.max_age_ns) continue;
    const S dt = S(t_ns - k.last_t_ns) / S(1e9);
    const Vec2<S> p = dt > S(0) ? Vec2<S>(k.p + k.v * dt) : k.p;
    HumanBodyPose<S> pose;
    pose.x_m = p.x();
    pose.y_m = p.y();
    pose.floor_z_m = tmpl.floor_z_m;
    pose.yaw_rad = std::atan2(-p.y(), -p.x());
    pose.left = tmpl.left;
    pose.right = tmpl.right;
    const HumanSkeleton<S> at = skeleton_from_pose(tmpl.body, pose);
    const Vec3<S> v(k.v.x(), k.v.y(), S(0));
    HumanSkeleton<S> vel;
    vel.torso_bottom = vel.head_top = v;
    vel.shoulder = vel.elbow = vel.hand = {v, v};
    if (append_human_capsules(at, vel, tmpl.radii, k.id, out)) {
      ++added;
    } else {
      ++dropped;
    }
  }
  return added;
}

}  // namespace sidestep
