// libFuzzer: the Xbus deframer and message parsers on arbitrary bytes.
// The first byte sets a chunk size (1-256); the rest is a byte stream
// pushed in those chunks. Invariants: no crash, no sanitizer report; exact
// byte accounting (frame bytes + garbage + still buffered = input); every
// frame re-encodes to a frame whose checksum holds;
// every parser returns an error value or a result within its capacities; a
// parsed MTData2 re-encodes (in its own formats) to a frame that parses to
// the same numbers, bit for bit, unless a value was out of a fixed-point
// format's range or not finite.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "sidestep/drivers/xsens_xbus/xbus.hpp"
#include "require.hpp"

using namespace sidestep::drivers::xsens_xbus;

namespace {

template <std::size_t N>
bool same_field(const Field<N>& a, const Field<N>& b) {
  if (a.present != b.present || a.format != b.format || a.frame != b.frame) return false;
  for (std::size_t i = 0; i < N; ++i) {
    if (std::isnan(a.value[i]) && std::isnan(b.value[i])) continue;
    if (std::memcmp(&a.value[i], &b.value[i], sizeof(double)) != 0) return false;
  }
  return true;
}

void check_frame(const Frame& f) {
  std::array<std::uint8_t, kMaxFrame> out{};
  const std::size_t n = encode_frame(f.mid, f.data(), out);
  require(n == f.size + 5U + (f.size >= 255 ? 2U : 0U));  // our encoder: extended only where needed
  unsigned sum = 0;
  for (std::size_t i = 1; i < n; ++i) sum += out[i];
  require((sum & 0xFF) == 0);

  MtData2 m;
  if (parse_mtdata2(f, m) == ParseError::ok) {
    const std::size_t k = encode_mtdata2(m, out);
    require(k > 0);
    Deframer d;
    require(d.push({out.data(), k}) == k);
    Frame g;
    require(d.next(g));
    MtData2 back;
    require(parse_mtdata2(g, back) == ParseError::ok);
    require(back.packet_counter == m.packet_counter && back.sample_time_fine == m.sample_time_fine &&
            back.status_word == m.status_word && back.baro_pressure == m.baro_pressure);
    // float32 and float64 carry any value; the fixed formats hold what they decoded.
    require(same_field(back.quaternion, m.quaternion));
    require(same_field(back.rotation_matrix, m.rotation_matrix));
    require(same_field(back.euler_angles, m.euler_angles));
    require(same_field(back.acceleration, m.acceleration));
    require(same_field(back.rate_of_turn, m.rate_of_turn));
    require(same_field(back.delta_q, m.delta_q));
    require(same_field(back.magnetic_field, m.magnetic_field));
    require(same_field(back.temperature, m.temperature));
  }
  OutputConfiguration c;
  if (parse_output_configuration(f, c) == ParseError::ok) require(c.count <= kMaxOutputConfig);
  FilterProfiles p;
  if (parse_filter_profiles(f, p) == ParseError::ok) {
    require(p.count <= kMaxFilterProfiles);
    for (std::size_t i = 0; i < p.count; ++i) require(p.profiles[i].label[20] == 0);
  }
  FirmwareRev r;
  (void)parse_firmware_rev(f, r);
  Configuration cf;
  (void)parse_configuration(f, cf);
  std::uint32_t id = 0;
  (void)parse_device_id(f, id);
  std::uint8_t code = 0;
  (void)parse_error(f, code);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0];
  ++data;
  --size;
  static Deframer d;  // static: its 4 KiB buffer is not rebuilt per input
  d = Deframer{};
  static Frame f;
  for (std::size_t i = 0; i < size; i += chunk) {
    const std::size_t n = std::min(chunk, size - i);
    std::size_t taken = 0;
    while (taken < n) {
      taken += d.push({data + i + taken, n - taken});
      while (d.next(f)) check_frame(f);
    }
  }
  const DeframerStats& s = d.stats();
  require(s.overflow_bytes == 0);
  require(s.frame_bytes + s.garbage_bytes + d.buffered() == size);
  return 0;
}
