// sidestep core: the human body as five capsules (paper, "Human and Robot
// Representation"): left and right upper arm, left and right forearm, and
// one capsule from the torso up to the head.
#pragma once

#include "sidestep/core/geometry.hpp"

namespace sidestep {

/// Index of each human capsule in the set built by human_capsules().
enum class HumanPart : int {
  left_upper_arm = 0,
  left_forearm = 1,
  right_upper_arm = 2,
  right_forearm = 3,
  torso_head = 4,
};
inline constexpr int kHumanCapsules = 5;

/// Capsule radii (m): half the DIN 33402-2 95th-percentile diameters.
/// The forearm capsule runs to the hand's centre and takes the hand's
/// radius, the larger of the two, so the hand is covered.
template <typename S>
struct HumanDimensions {
  S upper_arm_radius_m = S(0.100);  ///< 0.20 m diameter
  S forearm_radius_m = S(0.103);    ///< hand 0.206 m diameter (forearm 0.132)
  S torso_radius_m = S(0.217);      ///< 0.434 m diameter; the head (0.25) fits inside
};

/// Key points of the body in the world frame (m), or their velocities (m/s).
template <typename S>
struct HumanSkeleton {
  Vec3<S> torso_bottom = Vec3<S>::Zero();  ///< torso axis, lower end
  Vec3<S> head_top = Vec3<S>::Zero();      ///< torso axis, upper end (top of head minus radius)
  // Eigen vectors are not zeroed by default construction: say so explicitly.
  std::array<Vec3<S>, 2> shoulder{Vec3<S>::Zero(), Vec3<S>::Zero()};  ///< [0] left, [1] right
  std::array<Vec3<S>, 2> elbow{Vec3<S>::Zero(), Vec3<S>::Zero()};
  std::array<Vec3<S>, 2> hand{Vec3<S>::Zero(), Vec3<S>::Zero()};  ///< wrist / hand centre
};

/// Appends the five capsules of one body, in HumanPart order, with their
/// endpoint velocities and the body's tag (a tracker id >= 0, or kNoBody).
/// Returns false, and appends nothing, if `out` cannot hold five more.
template <typename S, int Cap>
[[nodiscard]] bool append_human_capsules(const HumanSkeleton<S>& pose, const HumanSkeleton<S>& velocity,
                                         const HumanDimensions<S>& dims, int body, CapsuleSet<S, Cap>& out) noexcept {
  static_assert(Cap >= kHumanCapsules, "a human needs five capsules");
  if (out.size() + kHumanCapsules > Cap) return false;
  for (int side = 0; side < 2; ++side) {
    (void)out.push({pose.shoulder[side], pose.elbow[side], dims.upper_arm_radius_m}, velocity.shoulder[side],
                   velocity.elbow[side], body);
    (void)out.push({pose.elbow[side], pose.hand[side], dims.forearm_radius_m}, velocity.elbow[side],
                   velocity.hand[side], body);
  }
  (void)out.push({pose.torso_bottom, pose.head_top, dims.torso_radius_m}, velocity.torso_bottom, velocity.head_top,
                 body);
  return true;
}

/// One body into `out` (cleared first), tagged body 0. Returns false if
/// `out` cannot hold five capsules.
template <typename S, int Cap>
[[nodiscard]] bool human_capsules(const HumanSkeleton<S>& pose, const HumanSkeleton<S>& velocity,
                                  const HumanDimensions<S>& dims, CapsuleSet<S, Cap>& out) noexcept {
  out.clear();
  return append_human_capsules(pose, velocity, dims, 0, out);
}

/// Segment lengths and heights of the body (m). Defaults: an adult of
/// about 1.80 m; the torso axis ends where the torso capsule's cap covers
/// the head.
template <typename S>
struct HumanBodyDims {
  S torso_bottom_height_m = S(0.90);  ///< hip
  S head_top_height_m = S(1.62);      ///< torso axis top (capsule reaches 1.84 m)
  S shoulder_height_m = S(1.45);
  S shoulder_half_width_m = S(0.20);
  S upper_arm_m = S(0.30);
  S forearm_m = S(0.33);  ///< elbow to hand centre
};

/// One arm's joint angles (rad).
template <typename S>
struct ArmAngles {
  S elevation = S(0);  ///< 0: hanging down, pi/2: horizontal, pi: straight up
  S azimuth = S(0);    ///< direction of the raise: 0 forward, + towards the arm's own side
  S elbow = S(0);      ///< flexion: 0 straight; bends the forearm forward / up
};

/// The body's pose: where it stands and how its arms are held.
template <typename S>
struct HumanBodyPose {
  S x_m = S(0), y_m = S(0);  ///< base position on the floor, robot base frame
  S floor_z_m = S(0);        ///< floor height in the robot base frame (robot on a table: < 0)
  S yaw_rad = S(0);          ///< facing direction, about +z; 0 faces +x
  ArmAngles<S> left{}, right{};
};

/// Key points of the body for a pose (the body frame: x forward, y left, z up).
template <typename S>
[[nodiscard]] HumanSkeleton<S> skeleton_from_pose(const HumanBodyDims<S>& d, const HumanBodyPose<S>& p) noexcept {
  const S cy = std::cos(p.yaw_rad), sy = std::sin(p.yaw_rad);
  auto world = [&](const Vec3<S>& b) noexcept {
    return Vec3<S>(p.x_m + cy * b.x() - sy * b.y(), p.y_m + sy * b.x() + cy * b.y(), p.floor_z_m + b.z());
  };
  HumanSkeleton<S> k;
  k.torso_bottom = world(Vec3<S>(S(0), S(0), d.torso_bottom_height_m));
  k.head_top = world(Vec3<S>(S(0), S(0), d.head_top_height_m));
  for (int side = 0; side < 2; ++side) {
    const S out = side == 0 ? S(1) : S(-1);  // the left arm's outside is +y
    const ArmAngles<S>& a = side == 0 ? p.left : p.right;
    const Vec3<S> shoulder(S(0), out * d.shoulder_half_width_m, d.shoulder_height_m);
    const Vec3<S> u(std::sin(a.elevation) * std::cos(a.azimuth), out * std::sin(a.elevation) * std::sin(a.azimuth),
                    -std::cos(a.elevation));
    // The elbow bends about the horizontal axis across the upper arm (u x z);
    // for a vertical upper arm, about the body's -y.
    Vec3<S> axis = u.cross(Vec3<S>::UnitZ());
    const S an = axis.norm();
    axis = an > S(1e-9) ? Vec3<S>(axis / an) : Vec3<S>(S(0), S(-1), S(0));
    const Vec3<S> f = u * std::cos(a.elbow) + axis.cross(u) * std::sin(a.elbow);
    const Vec3<S> elbow = shoulder + d.upper_arm_m * u;
    k.shoulder[side] = world(shoulder);
    k.elbow[side] = world(elbow);
    k.hand[side] = world(Vec3<S>(elbow + d.forearm_m * f));
  }
  return k;
}

}  // namespace sidestep
