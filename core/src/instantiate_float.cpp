// The shipped float configuration of the core (7 joints, 32 obstacle
// capsules). See instantiate_double.cpp.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
SIDESTEP_DECLARE_CONFIG(, float, 7)
}  // namespace sidestep
