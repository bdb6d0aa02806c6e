// libFuzzer: the Polhemus Liberty deframer, record parser and the device's
// command reader on arbitrary bytes. The first byte sets a chunk size
// (1-256); the rest is a byte stream pushed in those chunks, and also fed
// to a CommandReader. Invariants: no crash, no sanitizer report; exact
// byte accounting (record bytes + garbage + still buffered = input); every
// record has a station in 1..16 and a size within 0..992; a record that
// parses by the default list re-encodes to the same bytes (the reserved
// byte aside, which the encoder writes as 0, and NaN floats, whose payload
// bits need not survive); every command's output list fits its capacity
// and a valid list re-encodes to a command that parses to the same list.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sidestep/drivers/polhemus_liberty/liberty.hpp"
#include "require.hpp"

using namespace sidestep::drivers::polhemus_liberty;

namespace {

bool nan_at(const std::uint8_t* p) {
  float v;
  std::memcpy(&v, p, sizeof v);
  return std::isnan(v);
}

void check_record(const Frame& f) {
  require(f.header.station >= 1 && f.header.station <= kMaxStations);
  require(f.header.size >= 0 && static_cast<std::size_t>(f.header.size) <= kMaxPayload);
  const OutputList list = default_output_list();
  Record r;
  const ParseError e = parse_record(f, list, r);
  if (e != ParseError::ok) {
    require(!r.has_position && !r.has_quaternion);
    return;
  }
  static std::array<std::uint8_t, kMaxRecord> out;
  const std::size_t n = encode_record(r, list, out);
  require(n == kHeaderSize + static_cast<std::size_t>(f.header.size));
  require(out[0] == 'L' && out[1] == 'Y' && out[2] == f.header.station && out[4] == f.header.error);
  require(out[3] == static_cast<std::uint8_t>(f.header.command));
  // Position (12), quaternion (16): float32; timestamp, frame count: u32.
  for (std::size_t k = 0; k < 28; k += 4) {
    if (nan_at(f.payload.data() + k)) continue;
    require(std::memcmp(out.data() + kHeaderSize + k, f.payload.data() + k, 4) == 0);
  }
  require(std::memcmp(out.data() + kHeaderSize + 28, f.payload.data() + 28, 8) == 0);
}

void check_command(const Command& c) {
  require(c.list.count <= kMaxItems);
  if (c.kind != Command::Kind::output_list || !c.valid || c.list.payload_size() == 0) return;
  std::array<std::uint8_t, 128> out{};
  const std::size_t n = encode_output_list(c.station, c.list, out);
  require(n > 1 && out[n - 1] == '\r');
  const Command back = parse_command({reinterpret_cast<const char*>(out.data()), n - 1});
  require(back.valid && back.station == c.station && back.list.count == c.list.count);
  for (std::size_t k = 0; k < c.list.count; ++k) require(back.list.items[k] == c.list.items[k]);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0];
  ++data;
  --size;
  static Deframer d;
  d = Deframer{};
  static Frame f;
  for (std::size_t i = 0; i < size; i += chunk) {
    const std::size_t n = std::min(chunk, size - i);
    std::size_t taken = 0;
    while (taken < n) {
      taken += d.push({data + i + taken, n - taken});
      while (d.next(f)) check_record(f);
    }
  }
  const DeframerStats& s = d.stats();
  require(s.overflow_bytes == 0);
  require(s.frame_bytes + s.garbage_bytes + d.buffered() == size);
  CommandReader reader;
  Command c;
  for (std::size_t i = 0; i < size; ++i) {
    if (reader.push(data[i], c)) check_command(c);
  }
  return 0;
}
