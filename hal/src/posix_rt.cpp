#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

#include "sidestep/hal/rt_thread.hpp"

namespace sidestep::hal {

namespace {
// Touches the stack so that its pages are mapped (and locked) before the
// first real-time cycle, not during it.
__attribute__((noinline)) void prefault_stack(int bytes) noexcept {
  if (bytes <= 0) return;
  volatile unsigned char* p = static_cast<unsigned char*>(__builtin_alloca(bytes));
  for (int i = 0; i < bytes; i += 4096) p[i] = 0;
}
}  // namespace

int pin_current_thread(int cpu) noexcept {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

RtResult make_current_thread_rt(const RtConfig& c) noexcept {
  if (c.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) return {RtStep::lock_memory, errno};
  prefault_stack(c.prefault_stack_bytes);
  if (c.cpu >= 0) {
    if (const int rc = pin_current_thread(c.cpu); rc != 0) return {RtStep::affinity, rc};
  }
  if (c.priority > 0) {
    sched_param sp{};
    sp.sched_priority = c.priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0) {
      return {RtStep::scheduler, rc};
    }
  }
  return {};
}

const char* to_string(RtStep step) noexcept {
  switch (step) {
    case RtStep::none:
      return "none";
    case RtStep::lock_memory:
      return "mlockall";
    case RtStep::affinity:
      return "CPU affinity";
    case RtStep::scheduler:
      return "SCHED_FIFO";
  }
  return "?";
}

}  // namespace sidestep::hal
