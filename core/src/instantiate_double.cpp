// The shipped double configuration of the core (7 joints, 32 obstacle
// capsules), compiled once with the core's flags (-fno-exceptions -fno-rtti,
// -ffp-contract=off). See instantiations.hpp. One translation unit per
// scalar and per piece, so that a parallel build compiles them side by side.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
SIDESTEP_DECLARE_CONFIG(, double, 7)
}  // namespace sidestep
