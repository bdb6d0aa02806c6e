#include "sidestep/hal/robot_link.hpp"

#include "sidestep/hal/link_start.hpp"

namespace sidestep::hal {

const char* to_string(RobotLinkStatus s) noexcept {
  switch (s) {
    case RobotLinkStatus::ok:
      return "ok";
    case RobotLinkStatus::not_ready:
      return "not_ready";
    case RobotLinkStatus::stale:
      return "stale";
    case RobotLinkStatus::rejected:
      return "rejected";
    case RobotLinkStatus::io_error:
      return "io_error";
    case RobotLinkStatus::stale_target:
      return "stale_target";
  }
  return "?";
}

const char* to_string(CycleClock c) noexcept { return c == CycleClock::robot ? "robot" : "host"; }

const char* to_string(CycleStatus c) noexcept {
  switch (c) {
    case CycleStatus::cycle:
      return "cycle";
    case CycleStatus::timeout:
      return "timeout";
    case CycleStatus::stopped:
      return "stopped";
  }
  return "?";
}

const char* to_string(LinkStop s) noexcept {
  switch (s) {
    case LinkStop::none:
      return "none";
    case LinkStop::requested:
      return "requested";
    case LinkStop::connect_failed:
      return "connect_failed";
    case LinkStop::link_lost:
      return "link_lost";
    case LinkStop::session_dropped:
      return "session_dropped";
    case LinkStop::robot_refused:
      return "robot_refused";
    case LinkStop::measured_fault:
      return "measured_fault";
    case LinkStop::command_fault:
      return "command_fault";
    case LinkStop::bad_config:
      return "bad_config";
  }
  return "?";
}

const char* to_string(LinkStartResult r) noexcept {
  switch (r) {
    case LinkStartResult::commanding:
      return "commanding";
    case LinkStartResult::cannot_start:
      return "cannot_start";
    case LinkStartResult::stopped:
      return "stopped";
    case LinkStartResult::no_cycle:
      return "no_cycle";
    case LinkStartResult::not_commanding:
      return "not_commanding";
    case LinkStartResult::interrupted:
      return "interrupted";
  }
  return "?";
}

}  // namespace sidestep::hal
