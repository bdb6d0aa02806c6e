// sidestep hal: making the calling thread a real-time thread (POSIX).
#pragma once

namespace sidestep::hal {

struct RtConfig {
  int cpu = 1;                            ///< pin to this CPU; -1: leave the affinity alone
  int priority = 80;                      ///< SCHED_FIFO priority, 1..99; 0: stay SCHED_OTHER
  bool lock_memory = true;                ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  int prefault_stack_bytes = 256 * 1024;  ///< touch this much stack up front
};

enum class RtStep : unsigned char { none, lock_memory, affinity, scheduler };

/// What was applied. On failure `failed` names the step and `error` its
/// errno; the steps before it stay applied, the ones after are not tried.
struct RtResult {
  RtStep failed = RtStep::none;
  int error = 0;
  [[nodiscard]] bool ok() const noexcept { return failed == RtStep::none; }
};

[[nodiscard]] RtResult make_current_thread_rt(const RtConfig& config) noexcept;

/// Pins the calling thread to one CPU. Returns 0 or an errno.
[[nodiscard]] int pin_current_thread(int cpu) noexcept;

[[nodiscard]] const char* to_string(RtStep step) noexcept;

}  // namespace sidestep::hal
