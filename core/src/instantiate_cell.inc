// The cell, its parts and the leg perception in one scalar,
// SIDESTEP_CELL_SCALAR, compiled so that they are checked under the core's
// flags (users instantiate them implicitly; there is no extern
// declaration). Included by instantiate_cell_double.cpp and
// instantiate_cell_float.cpp: the largest translation units of the core,
// one per scalar so that a parallel build compiles them side by side.
#define SIDESTEP_INSTANTIATING
#include "sidestep/core/sidestep.hpp"

namespace sidestep {
template class CellController<SIDESTEP_CELL_SCALAR, 7, 16>;
template class PersonPolicy<SIDESTEP_CELL_SCALAR>;
template class SupervisorGate<SIDESTEP_CELL_SCALAR, 7>;
template class WorkingGuard<SIDESTEP_CELL_SCALAR>;
template class StopRamp<SIDESTEP_CELL_SCALAR>;
template void perceive<SIDESTEP_CELL_SCALAR, 2048, 8>(const LegModel<SIDESTEP_CELL_SCALAR>&,
                                                      LegData<SIDESTEP_CELL_SCALAR, 2048, 8>&,
                                                      std::span<const SIDESTEP_CELL_SCALAR>, SIDESTEP_CELL_SCALAR,
                                                      SIDESTEP_CELL_SCALAR, std::int64_t) noexcept;
}  // namespace sidestep
