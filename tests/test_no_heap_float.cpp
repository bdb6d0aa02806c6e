// One full control step (FK, distances, Jacobians, the law, the limits),
// the cell cycle, the batch distance and the body estimators allocate
// nothing, in float (support/no_heap_checks.hpp).
#define EIGEN_RUNTIME_NO_MALLOC
#define SIDESTEP_NO_EXTERN_TEMPLATES
#include "support/no_heap_checks.hpp"

namespace {

TEST(NoHeap, CellStepFloat) { sidestep::test::cell_step_allocates_nothing<float>(); }
TEST(NoHeap, BatchDistanceFloat) { sidestep::test::batch_allocates_nothing<float>(); }
TEST(NoHeap, BodyEstimateFloat) { sidestep::test::body_estimate_allocates_nothing<float>(); }
TEST(NoHeap, TrackerEstimateFloat) { sidestep::test::tracker_estimate_allocates_nothing<float>(); }
TEST(NoHeap, FullControlStepFloat) { sidestep::test::full_step_allocates_nothing<float>(); }

}  // namespace
