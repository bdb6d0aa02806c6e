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

/// Writes the five capsules, in HumanPart order, with their endpoint
/// velocities, into `out` (cleared first). Returns false if `out` cannot
/// hold five more capsules.
template <typename S, int Cap>
[[nodiscard]] bool human_capsules(const HumanSkeleton<S>& pose, const HumanSkeleton<S>& velocity,
                                  const HumanDimensions<S>& dims, CapsuleSet<S, Cap>& out) noexcept {
  static_assert(Cap >= kHumanCapsules, "a human needs five capsules");
  out.clear();
  bool ok = true;
  for (int side = 0; side < 2; ++side) {
    ok = ok && out.push({pose.shoulder[side], pose.elbow[side], dims.upper_arm_radius_m},
                        velocity.shoulder[side], velocity.elbow[side]);
    ok = ok && out.push({pose.elbow[side], pose.hand[side], dims.forearm_radius_m},
                        velocity.elbow[side], velocity.hand[side]);
  }
  ok = ok && out.push({pose.torso_bottom, pose.head_top, dims.torso_radius_m},
                      velocity.torso_bottom, velocity.head_top);
  return ok;
}

}  // namespace sidestep
