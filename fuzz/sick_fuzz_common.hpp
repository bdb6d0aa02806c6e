// Shared checks of the SICK fuzz targets: a deframed payload obeys its
// framing, and a payload that parses re-encodes to the same bytes (CoLa B)
// within the Scan's capacities.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "sidestep/drivers/sick_tim/cola.hpp"
#include "sidestep/drivers/sick_tim/lmdscandata.hpp"

namespace sidestep::fuzz {

using namespace sidestep::drivers::sick_tim;

inline void fuzz_check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "invariant violated: %s\n", what);
    std::abort();
  }
}

/// Parses `p` and checks what a successful parse promises.
inline void check_parse(Cola c, std::span<const std::uint8_t> p) {
  static Scan s;  // 40 kB: not on the fuzzer's stack
  const ParseError e = parse_lmdscandata(c, p, s);
  fuzz_check(std::strcmp(to_string(e), "?") != 0, "error value out of range");
  if (e != ParseError::ok) return;
  fuzz_check(s.channels16 <= kMaxChannels16 && s.channels8 <= kMaxChannels8, "channel count within capacity");
  fuzz_check(s.encoder_count <= kMaxEncoders, "encoder count within capacity");
  for (int i = 0; i < s.channels16; ++i) fuzz_check(s.ch16[i].count <= kMaxPoints, "point count within capacity");
  for (int i = 0; i < s.channels8; ++i) {
    fuzz_check(s.ch8[i].count <= kMaxPoints, "point count within capacity");
    for (int k = 0; k < s.ch8[i].count; ++k) fuzz_check(s.ch8[i].values[k] <= 0xff, "8-bit value fits");
  }
  const Channel* d = s.distance();
  if (d) {
    for (int i = 0; i < d->count; ++i) {
      const double r = range_m(*d, i);
      fuzz_check(d->values[i] == 0 ? r != r : true, "raw 0 is no echo (NaN), never 0 m");
    }
  }
  // Binary has one encoding per value, so what parsed must re-encode to
  // the same bytes. Texts are kept as C strings cut at kMaxText, so the
  // check skips telegrams with a name or comment block.
  if (c == Cola::b && !s.has_name && !s.has_comment) {
    static std::vector<std::uint8_t> out(1 << 16);
    const std::size_t n = encode_lmdscandata(Cola::b, s, out);
    fuzz_check(n == p.size() && std::memcmp(out.data(), p.data(), n) == 0, "CoLa B parse/encode round trip");
  }
}

}  // namespace sidestep::fuzz
