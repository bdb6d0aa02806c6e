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
template void perceive<double, 2048, 8>(const LegModel<double>&, LegData<double, 2048, 8>&, std::span<const double>,
                                        double, double, std::int64_t) noexcept;
template void perceive<float, 2048, 8>(const LegModel<float>&, LegData<float, 2048, 8>&, std::span<const float>, float,
                                       float, std::int64_t) noexcept;
template class CellController<double, 7, 16>;
template class CellController<float, 7, 16>;
}  // namespace sidestep
