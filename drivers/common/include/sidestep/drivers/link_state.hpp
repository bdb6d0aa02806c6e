// sidestep drivers: the state of a serial device session that configures
// its device and then streams (the Xsens Xbus and Polhemus Liberty
// sessions share it).
#pragma once

#include <cstdint>

namespace sidestep::drivers {

enum class LinkState : std::uint8_t {
  disconnected,  ///< not open, or waiting for the next reconnect attempt
  configuring,   ///< open, the configuration is being sent
  streaming,     ///< configured: samples arrive
};

[[nodiscard]] constexpr const char* to_string(LinkState s) noexcept {
  switch (s) {
    case LinkState::disconnected:
      return "disconnected";
    case LinkState::configuring:
      return "configuring";
    case LinkState::streaming:
      return "streaming";
  }
  return "?";
}

}  // namespace sidestep::drivers
