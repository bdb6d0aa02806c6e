// sidestep hal: bringing a robot link up to commanding through the seam
// alone. The one start-up sequence of every board: the simulation (its
// lockstep worlds), the commissioning tool and the cell program.
//
//   start() -> wait_cycle() ... until state() == commanding
//
// While a link is not yet commanding it answers the robot by itself (FRI:
// the monitoring states' answers; KST: its start-up lines and their
// replies), so start_link() only waits. It returns on the first
// commanding cycle with that cycle still open: the caller reads the state
// (a new command epoch, the measured position) and answers it itself, with
// a hold (q = RobotState::q_cmd_rad) or a first command computed from that
// state. Nothing here moves the robot.
//
// Every limit is on the clock the caller gives (the link's own clock): a
// real cell's monotonic clock, or the simulation's ManualClock, which only
// the `between` hook moves.
#pragma once

#include <cstdint>

#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::hal {

enum class LinkStartResult : std::uint8_t {
  commanding,      ///< commanding; this cycle waits for the caller's send()
  cannot_start,    ///< start() refused (bad configuration, cannot connect): last_error()
  stopped,         ///< a stop latched during start-up (refused, lost): link_stop(), last_error()
  no_cycle,        ///< no cycle before the give-up time (robot-clocked: the controller never spoke)
  not_commanding,  ///< cycles came, commanding did not, before the give-up time
  interrupted,     ///< the caller's hook ended it (a stop signal; a lockstep world that gave up)
};

[[nodiscard]] const char* to_string(LinkStartResult r) noexcept;

struct LinkStartLimits {
  std::int64_t give_up_after_ns = 10'000'000'000;  ///< from start(), on the caller's clock
  std::int64_t cycle_timeout_ns = 100'000'000;     ///< each wait_cycle()
};

/// How far a start-up came.
struct LinkStart {
  LinkStartResult result = LinkStartResult::not_commanding;
  std::uint64_t waits = 0;                  ///< wait_cycle() calls
  std::uint64_t cycles = 0;                 ///< of those, returning `cycle`
  CycleStatus last = CycleStatus::timeout;  ///< the last wait's status (before the first: timeout)
};

/// Starts `link` and waits on it until it commands, a stop latches, the
/// give-up time passes on `clock`, or `between` returns false.
/// `between(const LinkStart& so_far)` runs before every wait (so_far.waits
/// is 0 before the first): a real board checks its stop request there, a
/// lockstep simulation lets the emulated robot's time pass.
template <int N, typename Between>
[[nodiscard]] LinkStart start_link(RobotLink<N>& link, const Clock& clock, const LinkStartLimits& limits,
                                   Between&& between) noexcept {
  LinkStart s;
  if (!link.start()) {
    s.result = LinkStartResult::cannot_start;
    return s;
  }
  const std::int64_t give_up_ns = clock.now_ns() + limits.give_up_after_ns;
  while (clock.now_ns() < give_up_ns) {
    if (!between(static_cast<const LinkStart&>(s))) {
      s.result = LinkStartResult::interrupted;
      return s;
    }
    s.last = link.wait_cycle(limits.cycle_timeout_ns);
    ++s.waits;
    if (s.last == CycleStatus::stopped || link.link_stop() != LinkStop::none) {
      s.result = LinkStartResult::stopped;
      return s;
    }
    if (s.last != CycleStatus::cycle) continue;
    ++s.cycles;
    if (link.state() == RobotLinkState::commanding) {
      s.result = LinkStartResult::commanding;
      return s;
    }
  }
  s.result = s.cycles == 0 ? LinkStartResult::no_cycle : LinkStartResult::not_commanding;
  return s;
}

}  // namespace sidestep::hal
