// The shipped configurations of the core, compiled once with the core's flags
// (-fno-exceptions -fno-rtti, -ffp-contract=off). See instantiations.hpp.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
#define SIDESTEP_INSTANTIATE_CONFIG(S, N) SIDESTEP_DECLARE_CONFIG(, S, N)
SIDESTEP_FOR_SHIPPED_CONFIGS(SIDESTEP_INSTANTIATE_CONFIG)
#undef SIDESTEP_INSTANTIATE_CONFIG
}  // namespace sidestep
