// The cell, its parts and the leg perception, compiled here so that they are checked
// under the core's flags (users instantiate them implicitly; there is no
// extern declaration). See instantiate_double.cpp.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
template class CellController<double, 7, 16>;
template class CellController<float, 7, 16>;
template class PersonPolicy<double>;
template class PersonPolicy<float>;
template class SupervisorGate<double, 7>;
template class SupervisorGate<float, 7>;
template class WorkingGuard<double>;
template class WorkingGuard<float>;
template class StopRamp<double>;
template class StopRamp<float>;
template void perceive<double, 2048, 8>(const LegModel<double>&, LegData<double, 2048, 8>&, std::span<const double>,
                                        double, double, std::int64_t) noexcept;
template void perceive<float, 2048, 8>(const LegModel<float>&, LegData<float, 2048, 8>&, std::span<const float>, float,
                                       float, std::int64_t) noexcept;
}  // namespace sidestep
