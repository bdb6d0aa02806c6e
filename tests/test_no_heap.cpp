// One full control step (FK, distances, Jacobians, the law, the limits),
// the cell cycle, the batch distance and the body estimators allocate
// nothing, in double (support/no_heap_checks.hpp).
#define EIGEN_RUNTIME_NO_MALLOC
#define SIDESTEP_NO_EXTERN_TEMPLATES
#include "support/no_heap_checks.hpp"

namespace {

TEST(NoHeap, TheCountersSeeAnAllocation) {
  // The trap itself must work, or the zero below proves nothing.
  sidestep::hal::alloc_count_start();
  void* p = std::malloc(64);
  int* q = new int(3);
  // Let both pointers escape, or the optimiser may remove each pair whole.
  asm volatile("" : : "g"(p), "g"(q) : "memory");
  const auto n = sidestep::hal::alloc_count_stop();
  std::free(p);
  delete q;
  EXPECT_GE(n, 2);
}

TEST(NoHeap, CellStepDouble) { sidestep::test::cell_step_allocates_nothing<double>(); }
TEST(NoHeap, BatchDistanceDouble) { sidestep::test::batch_allocates_nothing<double>(); }
TEST(NoHeap, BodyEstimateDouble) { sidestep::test::body_estimate_allocates_nothing<double>(); }
TEST(NoHeap, TrackerEstimateDouble) { sidestep::test::tracker_estimate_allocates_nothing<double>(); }
TEST(NoHeap, FullControlStepDouble) { sidestep::test::full_step_allocates_nothing<double>(); }

}  // namespace
