// boards/common: the board's safety_io keys as the gateway driver takes
// them (drivers/flexisoft_gcan), for the cell program and the world.
#pragma once

#include "sidestep/boards/board.hpp"
#include "sidestep/drivers/flexisoft_gcan/session.hpp"

namespace sidestep::boards {

[[nodiscard]] drivers::flexisoft_gcan::BitMap bit_map(const SafetyIoSetup& s) noexcept;
[[nodiscard]] drivers::flexisoft_gcan::MasterConfig master_config(const SafetyIoSetup& s) noexcept;

}  // namespace sidestep::boards
