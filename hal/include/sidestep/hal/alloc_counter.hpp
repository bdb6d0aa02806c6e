// sidestep hal: counts heap allocations made by a thread while counting is
// on. Linking this library replaces the global operator new (all forms) and,
// outside sanitizer builds, malloc/calloc/realloc; under ASan it uses the
// sanitizer's allocation hooks instead. For tests and measurement tools, not
// for deployed controllers.
#pragma once

#include <cstdint>

namespace sidestep::hal {

/// Starts counting the calling thread's allocations from zero.
void alloc_count_start() noexcept;
/// Stops counting and returns how many allocations the thread made.
[[nodiscard]] std::int64_t alloc_count_stop() noexcept;

}  // namespace sidestep::hal
