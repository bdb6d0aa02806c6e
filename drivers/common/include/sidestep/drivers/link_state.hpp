// sidestep drivers: the state and the events of a device session over a
// byte stream that connects, configures its device and then streams (the
// SICK scanner, the Xsens Xbus and the Polhemus Liberty sessions share
// them, and their strings, which the tools print).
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

/// What one poll() of a stream session reports.
enum class LinkEvent : std::uint8_t {
  none,
  connected,
  configured,      ///< the device is configured: samples follow
  sample,          ///< a new sample (a scan, a record) is in the session's sample()
  stale,           ///< no sample for the stale limit (once per gap; the source is stale before its first sample too)
  reply_timeout,   ///< a configuration request went unanswered (what follows is the session's: README)
  rejected,        ///< the device answered a configuration request with an error
  disconnected,    ///< the link dropped or was dropped (a stall, an error): reconnecting
  connect_failed,  ///< an attempt failed: the session's last I/O error says why
};

[[nodiscard]] constexpr const char* to_string(LinkEvent e) noexcept {
  switch (e) {
    case LinkEvent::none:
      return "none";
    case LinkEvent::connected:
      return "connected";
    case LinkEvent::configured:
      return "configured";
    case LinkEvent::sample:
      return "sample";
    case LinkEvent::stale:
      return "stale";
    case LinkEvent::reply_timeout:
      return "reply timeout";
    case LinkEvent::rejected:
      return "rejected";
    case LinkEvent::disconnected:
      return "disconnected";
    case LinkEvent::connect_failed:
      return "connect failed";
  }
  return "?";
}

}  // namespace sidestep::drivers
