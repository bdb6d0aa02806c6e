// Shared fixture of the benchmarks and the instruction-count driver: the
// iiwa model, a seeded set of capsule pairs, joint configurations and
// obstacle scenes. sidestep and the references read the same data.
#pragma once

#include <cstdlib>

#include <random>
#include <vector>

#include "sidestep/core/batch_distance.hpp"
#include "sidestep/core/sidestep.hpp"
#include "support/capsule_cases.hpp"

namespace sidestep::bench {

using Model = RobotModel<double, 7>;
using Q = VecN<double, 7>;
using V = Eigen::Vector3d;

inline constexpr std::uint64_t kSeed = 20261213;
inline constexpr int kLargeCapacity = 1024;
using LargeSet = CapsuleSet<double, kLargeCapacity>;
using LargeBatch = ObstacleBatch<double>;  // kMaxBatchObstacles == kLargeCapacity

inline Model model() {
  return make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::media_flange_electric,
                           Frame<double>::translation({0, 0, 0.10}));
}

inline std::vector<testing::CasePair> capsule_pairs(int n) {
  testing::CaseGenerator gen(kSeed);
  std::vector<testing::CasePair> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) out.push_back(gen.next());
  return out;
}

inline std::vector<Q> configurations(const Model& m, int n) {
  std::mt19937_64 rng(kSeed);
  std::vector<Q> out(n);
  for (auto& q : out) {
    for (int i = 0; i < 7; ++i) {
      q[i] = std::uniform_real_distribution<double>(0.8 * m.q_min_rad[i], 0.8 * m.q_max_rad[i])(rng);
    }
  }
  return out;
}

/// The working pose of the cycle benchmarks: TCP in front of the robot.
inline Q work_pose() {
  Q q;
  q << -0.3, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0;
  return q;
}

/// The robot's capsules in the work pose (and the kinematics, if asked).
inline void robot_in_work_pose(RobotCapsuleSet<double>& robot, KinematicsData<double, 7>* kin_out = nullptr) {
  const Model m = model();
  KinematicsData<double, 7> kin;
  forward_kinematics(m.chain, work_pose(), kin);
  place_robot_capsules(m, kin, robot);
  if (kin_out) *kin_out = kin;
}

/// The same capsules, in the same order, in the batch layout.
template <int Cap>
void to_batch(const CapsuleSet<double, Cap>& in, ObstacleArrays<double, Cap>& out) {
  out.clear();
  for (int j = 0; j < in.size(); ++j) {
    bool stored = false;
    if (out.push(in[j], stored) != DistanceStatus::ok || !stored) std::abort();
  }
}

enum class Scene { near_human, all_far, many_within_d0, degenerate_parallel };

/// A human standing in front of the robot, reaching towards the TCP with the
/// right hand (5 capsules), plus `extra` further capsules: random clutter
/// 0.6 to 2 m away (near_human), everything 3+ m away (all_far), clutter
/// within 0.15 m of the arm (many_within_d0), or capsules exactly parallel to
/// the robot's links (degenerate_parallel).
template <int Cap>
void scene(Scene kind, int total, CapsuleSet<double, Cap>& out) {
  out.clear();
  KinematicsData<double, 7> kin;
  RobotCapsuleSet<double> robot;
  robot_in_work_pose(robot, &kin);
  HumanSkeleton<double> pose, vel;
  const V base = kind == Scene::all_far ? V(4.0, 0, 0) : V(1.0, 0, 0);
  pose.torso_bottom = base + V(0, 0, 0.9);
  pose.head_top = base + V(0, 0, 1.65);
  pose.shoulder = {V(base + V(0, 0.2, 1.45)), V(base + V(0, -0.2, 1.45))};
  pose.elbow = {V(base + V(0, 0.25, 1.15)), V(base + V(-0.25, -0.2, 1.3))};
  pose.hand = {V(base + V(0, 0.25, 0.9)),
               V(kind == Scene::all_far ? V(base + V(-0.5, -0.2, 1.2)) : V(kin.tcp.p + V(0.1, 0, 0)))};
  vel.hand[1] = V(-0.5, 0, 0);
  (void)human_capsules(pose, vel, HumanDimensions<double>{}, out);
  std::mt19937_64 rng(kSeed + static_cast<int>(kind));
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = out.size(); k < total; ++k) {
    const Capsule<double>& link = robot[k % robot.size()];
    V a = V::Zero(), b = V::Zero();
    switch (kind) {
      case Scene::near_human:
      case Scene::all_far: {
        const double r = kind == Scene::all_far ? 3.0 + u(rng) : 1.3 + 0.7 * u(rng);
        const V dir = V(u(rng), u(rng), 0.3 * u(rng)).normalized();
        a = V(0, 0, 0.8) + r * dir;
        b = a + 0.3 * V(u(rng), u(rng), u(rng));
        break;
      }
      case Scene::many_within_d0: {
        const V off = link.radius * 1.0 * V(u(rng), u(rng), u(rng)).normalized();
        a = link.a + 0.5 * (u(rng) + 1) * (link.b - link.a) + off * 2.2;
        b = a + 0.2 * V(u(rng), u(rng), u(rng));
        break;
      }
      case Scene::degenerate_parallel: {
        const V n = (link.b - link.a).unitOrthogonal();
        a = link.a + n * (0.3 + 0.1 * (u(rng) + 1));
        b = a + (link.b - link.a);  // exactly parallel to the link
        break;
      }
    }
    (void)out.push({a, b, 0.05});
  }
}

/// `people` co-workers around the robot (1 to 6), five capsules each,
/// tagged body 0, 1, ...: the first is the near_human scene's person
/// reaching to the TCP; the others stand on an arc 1.0 to 1.4 m from the
/// base, facing it, right arm raised towards it, each walking at its own
/// velocity.
inline void people_scene(int people, ObstacleSet<double>& out) {
  scene(Scene::near_human, 5, out);
  for (int i = 1; i < people; ++i) {
    HumanBodyPose<double> p;
    const double theta = -1.2 + 0.48 * (i - 1);  // -69 deg to +41 deg about +z
    const double r = 1.0 + 0.1 * (i - 1);
    p.x_m = r * std::cos(theta);
    p.y_m = r * std::sin(theta);
    p.floor_z_m = -0.2;
    p.yaw_rad = theta + 3.14159265358979323846;
    p.right = {1.2, 0.0, 0.3};
    p.left = {0.1, 0.0, 0.3};
    const HumanSkeleton<double> at = skeleton_from_pose(HumanBodyDims<double>{}, p);
    HumanSkeleton<double> v;
    const V walk(-0.3 * std::cos(theta), 0.2 * i, 0.0);
    v.torso_bottom = v.head_top = walk;
    v.shoulder = v.elbow = v.hand = {walk, walk};
    (void)append_human_capsules(at, v, HumanDimensions<double>{}, i, out);
  }
}

/// The benchmark robot with the default gains, validated once.
inline ControllerModel<double, 7> controller_model(RepulsionMode repulsion = RepulsionMode::all_pairs) {
  ControllerModel<double, 7> cm;
  AvoidanceParams<double> p{};
  p.repulsion = repulsion;
  if (!ControllerModel<double, 7>::make(model(), p, cm).ok()) std::abort();
  return cm;
}

inline StepInput<double, 7> cycle_input() {
  StepInput<double, 7> in;
  in.q_rad = work_pose();
  in.qd_radps.setConstant(0.2);
  in.dt_ns = 1'000'000;
  in.t_ns = 1'000'000'000;
  KinematicsData<double, 7> kin;
  forward_kinematics(model().chain, in.q_rad, kin);
  in.goal_m = kin.tcp.p + V(0, 0.01, 0);
  return in;
}

}  // namespace sidestep::bench
