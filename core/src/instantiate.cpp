// The shipped configurations of the core, compiled once with the core's flags
// (-fno-exceptions -fno-rtti, -ffp-contract=off). See instantiations.hpp.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
#define SIDESTEP_INSTANTIATE_CONFIG(S, N) SIDESTEP_DECLARE_CONFIG(, S, N)
SIDESTEP_FOR_SHIPPED_CONFIGS(SIDESTEP_INSTANTIATE_CONFIG)
#undef SIDESTEP_INSTANTIATE_CONFIG
}  // namespace sidestep

// The leg perception, compiled here too so that it is checked under the
// core's flags (users instantiate it implicitly; no extern declaration).
namespace sidestep {
template class PersonTracker<double, 8>;
template class PersonTracker<float, 8>;
template class LegPerception<double>;
template class LegPerception<float>;
template class CellController<double, 7, 16>;
template class CellController<float, 7, 16>;
}  // namespace sidestep
