// libFuzzer: the CoLa A or B deframer (chosen at build time by
// SIDESTEP_FUZZ_COLA) fed the input in chunks whose sizes come from the
// input, then every frame parsed as LMDscandata. Invariants: frames obey
// their framing, counters add up, nothing crashes or reads out of bounds.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "sick_fuzz_common.hpp"

using namespace sidestep::fuzz;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr Cola kCola = SIDESTEP_FUZZ_COLA;
  if (size < 1) return 0;
  // The first byte sets the chunk size (1..256), the rest is the stream.
  const std::size_t chunk = std::size_t(data[0]) + 1;
  data += 1;
  size -= 1;
  static auto d = std::make_unique<Deframer>(kCola, 8192);
  d->set_cola(kCola);
  const auto before = d->stats();
  std::size_t off = 0, frames = 0, framed = 0;
  std::span<const std::uint8_t> p;
  while (off < size) {
    const std::size_t n = chunk < size - off ? chunk : size - off;
    std::size_t taken = 0;
    while (taken < n) {
      taken += d->push(std::span<const std::uint8_t>(data + off + taken, n - taken));
      while (d->next(p)) {
        ++frames;
        framed += p.size() + (kCola == Cola::a ? 2 : 9);
        fuzz_check(!p.empty() && p.size() <= 8192, "payload size within the limit");
        if (kCola == Cola::a) {
          for (const auto b : p) fuzz_check(b >= 0x20 && b <= 0x7e, "CoLa A payload is printable");
        } else {
          // The checksum byte sits right after the payload inside the buffer.
          fuzz_check(xor_checksum(p) == p.data()[p.size()], "CoLa B checksum holds");
        }
        check_parse(kCola, p);
      }
    }
    off += n;
  }
  const auto& after = d->stats();
  fuzz_check(after.frames - before.frames == frames, "frame counter counts delivered frames");
  // Every input byte is in a delivered frame, counted as garbage, or still
  // buffered: exactly once.
  fuzz_check(after.garbage_bytes - before.garbage_bytes + framed + d->buffered() == size, "byte accounting");
  d->reset();
  return 0;
}
