// One set minimum (or every distance) from the iiwa's three capsules to N
// obstacle capsules, scalar or batch, instrumented for valgrind callgrind:
// only the measured call is counted.
//   valgrind --tool=callgrind --instr-atstart=no ./distance_once ROUTINE SCENE N
// ROUTINE: min_scalar | min_batch | all_scalar | all_batch; SCENE:
// near_human | many_within_d0; N in [5, 1024].
#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "fixture.hpp"

using namespace sidestep::bench;

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr,
                 "usage: distance_once min_scalar|min_batch|all_scalar|all_batch near_human|many_within_d0 N\n");
    return 2;
  }
  const std::string routine = argv[1];
  const bool dense = std::strcmp(argv[2], "many_within_d0") == 0;
  const int n = std::atoi(argv[3]);
  if ((!dense && std::strcmp(argv[2], "near_human") != 0) || n < 5 || n > kLargeCapacity) {
    std::fprintf(stderr, "unknown scene or N outside [5, %d]\n", kLargeCapacity);
    return 2;
  }
  sidestep::RobotCapsuleSet<double> robot;
  robot_in_work_pose(robot);
  auto scalar = std::make_unique<LargeSet>();
  auto batch = std::make_unique<LargeBatch>();
  scene(dense ? Scene::many_within_d0 : Scene::near_human, n, *scalar);
  to_batch(*scalar, *batch);
  auto d = std::make_unique<LargeBatch::Distances>();
  sidestep::SetDistance<double, sidestep::kMaxRobotCapsules> r;
  sidestep::CapsuleDistance<double> pair;
  auto run = [&] {
    if (routine == "min_scalar") return sidestep::min_distance(robot, *scalar, r) == sidestep::DistanceStatus::ok;
    if (routine == "min_batch") return sidestep::min_distance(robot, *batch, r) == sidestep::DistanceStatus::ok;
    for (int i = 0; i < robot.size(); ++i) {
      if (routine == "all_batch") {
        if (sidestep::batch_distances(robot[i], *batch, *d) != sidestep::DistanceStatus::ok) return false;
      } else if (routine == "all_scalar") {
        for (int j = 0; j < scalar->size(); ++j) {
          if (sidestep::capsule_distance(robot[i], (*scalar)[j], pair) != sidestep::DistanceStatus::ok) return false;
          (*d)[j] = pair.distance;
        }
      } else {
        return false;
      }
    }
    return true;
  };
  if (!run()) {
    std::fprintf(stderr, "unknown routine or distance error\n");
    return 2;
  }
  CALLGRIND_START_INSTRUMENTATION;
  const bool ok = run();
  CALLGRIND_STOP_INSTRUMENTATION;
  std::printf("%s %s %d: d_min %.6f m\n", argv[1], argv[2], n,
              routine.rfind("min", 0) == 0 ? r.closest.distance : (*d)[0]);
  return ok ? 0 : 1;
}
