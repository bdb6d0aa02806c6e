// One full control cycle on fixed inputs, instrumented for valgrind
// callgrind: only the measured cycle is counted (the set-up and a warm-up
// cycle run with instrumentation off).
//   valgrind --tool=callgrind --instr-atstart=no ./cycle_once SCENE [N [REPULSION]]
// SCENE: all_far | near_human | many_within_d0 | degenerate_parallel, or
// people1 | people3 | people6 (that many co-workers, fixture.hpp's
// people_scene; N is then ignored); N obstacle capsules (default 32, the
// shipped capacity); REPULSION
// all_pairs (the default) or closest_pair.
#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fixture.hpp"

using namespace sidestep::bench;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: cycle_once all_far|near_human|many_within_d0|degenerate_parallel [N]\n");
    return 2;
  }
  const char* names[] = {"near_human", "all_far", "many_within_d0", "degenerate_parallel"};
  int kind = -1;
  for (int i = 0; i < 4; ++i) {
    if (std::strcmp(argv[1], names[i]) == 0) kind = i;
  }
  int people = 0;
  for (const int p : {1, 3, 6}) {
    if (std::strcmp(argv[1], p == 1 ? "people1" : p == 3 ? "people3" : "people6") == 0) people = p;
  }
  int n = argc > 2 ? std::atoi(argv[2]) : sidestep::kMaxObstacles;
  if (people > 0) {
    kind = 0;
    n = 5 * people;
  }
  if (kind < 0 || n < 5 || n > sidestep::kMaxObstacles) {
    std::fprintf(stderr, "unknown scene or N outside [5, %d]\n", sidestep::kMaxObstacles);
    return 2;
  }
  const bool closest = argc > 3 && std::strcmp(argv[3], "closest_pair") == 0;
  const auto cm =
      controller_model(closest ? sidestep::RepulsionMode::closest_pair : sidestep::RepulsionMode::all_pairs);
  sidestep::ControllerData<double, 7> data;
  sidestep::ObstacleSet<double> obstacles;
  if (people > 0) {
    people_scene(people, obstacles);
  } else {
    scene(static_cast<Scene>(kind), n, obstacles);
  }
  const auto in = cycle_input();
  sidestep::StepOutput<double, 7> out;
  sidestep::ControllerState<double> st;
  st.initialized = true;
  st.avoidance_enabled = true;
  sidestep::ControllerState<double> warm = st;
  if (sidestep::control_step(cm, warm, data, in, obstacles, out) != sidestep::StepStatus::ok) return 1;
  CALLGRIND_START_INSTRUMENTATION;
  const auto status = sidestep::control_step(cm, st, data, in, obstacles, out);
  CALLGRIND_STOP_INSTRUMENTATION;
  std::printf("%s: %d obstacles, %s, status %d, d_min %.4f m, in safety zone %d, %d pairs\n", argv[1], n,
              closest ? "closest_pair" : "all_pairs", static_cast<int>(status), out.d_min_m, int(out.in_safety_zone),
              out.n_pairs);
  return status == sidestep::StepStatus::ok ? 0 : 1;
}
