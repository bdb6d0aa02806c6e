// libFuzzer: the LMDscandata parser on one payload. The first byte picks the
// encoding (even: CoLa B, odd: CoLa A). Invariants in sick_fuzz_common.hpp:
// capacities hold, raw 0 is NaN, CoLa B round-trips byte for byte.
#include <cstddef>
#include <cstdint>

#include "sick_fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sidestep::fuzz;
  if (size < 1) return 0;
  const Cola c = (data[0] & 1) ? Cola::a : Cola::b;
  check_parse(c, std::span<const std::uint8_t>(data + 1, size - 1));
  return 0;
}
