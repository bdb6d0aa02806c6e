// sidestep core: the shipped configurations (float and double, 7 joints, the
// default obstacle capacity) are compiled once, in core/src/instantiate_*.cpp,
// with the core's own flags. Define SIDESTEP_NO_EXTERN_TEMPLATES to compile
// them in the including translation unit instead (the no-heap test does, so
// that its allocation traps see every line of the core).
#pragma once

#include "sidestep/core/batch_distance.hpp"
#include "sidestep/core/control_law.hpp"
#include "sidestep/core/geometry.hpp"
#include "sidestep/core/kinematics.hpp"

#ifdef SIDESTEP_CORE_NO_FLOAT  // a build without the float configuration (CMake: SIDESTEP_CORE_FLOAT=OFF)
#define SIDESTEP_FOR_SHIPPED_CONFIGS(X) X(double, 7)
#else
#define SIDESTEP_FOR_SHIPPED_CONFIGS(X) \
  X(double, 7)                          \
  X(float, 7)
#endif

#define SIDESTEP_DECLARE_CONFIG(EXTERN, S, N)                                                           \
  EXTERN template DistanceStatus capsule_distance<S>(const Capsule<S>&, const Capsule<S>&,              \
                                                     CapsuleDistance<S>&) noexcept;                     \
  EXTERN template DistanceStatus min_distance<S, kMaxRobotCapsules, kMaxObstacles>(                     \
      const CapsuleSet<S, kMaxRobotCapsules>&, const CapsuleSet<S, kMaxObstacles>&,                     \
      SetDistance<S, kMaxRobotCapsules>&) noexcept;                                                     \
  EXTERN template DistanceStatus min_distance<S, kMaxRobotCapsules, kMaxBatchObstacles>(                \
      const CapsuleSet<S, kMaxRobotCapsules>&, const ObstacleArrays<S, kMaxBatchObstacles>&,            \
      SetDistance<S, kMaxRobotCapsules>&) noexcept;                                                     \
  EXTERN template DistanceStatus batch_distances<S, kMaxBatchObstacles>(                                \
      const Capsule<S>&, const ObstacleArrays<S, kMaxBatchObstacles>&,                                  \
      ObstacleArrays<S, kMaxBatchObstacles>::Distances&) noexcept;                                      \
  EXTERN template void forward_kinematics<S, N>(const ChainModel<S, N>&, const VecN<S, N>&,             \
                                                KinematicsData<S, N>&) noexcept;                        \
  EXTERN template StepStatus control_step<S, N, kMaxObstacles>(                                         \
      const ControllerModel<S, N>&, ControllerState<S>&, ControllerData<S, N>&, const StepInput<S, N>&, \
      const CapsuleSet<S, kMaxObstacles>&, StepOutput<S, N>&) noexcept;

#if !defined(SIDESTEP_NO_EXTERN_TEMPLATES) && !defined(SIDESTEP_INSTANTIATING)
namespace sidestep {
#define SIDESTEP_EXTERN_CONFIG(S, N) SIDESTEP_DECLARE_CONFIG(extern, S, N)
SIDESTEP_FOR_SHIPPED_CONFIGS(SIDESTEP_EXTERN_CONFIG)
#undef SIDESTEP_EXTERN_CONFIG
}  // namespace sidestep
#endif
