// libFuzzer: the FRI monitoring-message decoder on one datagram. The first
// byte picks the framing (even: bare, FRI 1.x-2.5; odd: 2.7 length + CRC).
// Invariants: no crash, no sanitizer report; an accepted message holds only
// finite joint values and in-range enums, and re-encoding what was decoded
// and decoding it again gives the same values bit for bit.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "sidestep/drivers/kuka_fri/codec.hpp"

using namespace sidestep::drivers::kuka_fri;

namespace {
void require(bool c) {
  if (!c) std::abort();
}
bool same(const Joints& a, const Joints& b) {
  return a.present == b.present && (!a.present || std::memcmp(a.v.data(), b.v.data(), sizeof a.v) == 0);
}
void check_finite(const Joints& j) {
  for (const double v : j.v) require(!j.present || std::isfinite(v));
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const Framing f = (data[0] & 1) ? Framing::crc32 : Framing::bare;
  Monitoring m;
  if (decode_monitoring(std::span<const std::uint8_t>(data + 1, size - 1), f, m) != CodecError::ok) return 0;
  for (const Joints* j : {&m.measured_q_rad, &m.measured_torque_nm, &m.commanded_q_rad, &m.commanded_torque_nm,
                          &m.external_torque_nm, &m.ipo_q_rad}) {
    check_finite(*j);
  }
  require(static_cast<int>(m.session_state) <= 4 && static_cast<int>(m.quality) <= 3);
  require(m.drive_count <= kJoints);
  std::uint8_t buf[kMaxDatagram];
  std::size_t n = 0;
  require(encode_monitoring(m, f, buf, n) == CodecError::ok);
  Monitoring again;
  require(decode_monitoring(std::span<const std::uint8_t>(buf, n), f, again) == CodecError::ok);
  require(again.sequence == m.sequence && again.reflected_sequence == m.reflected_sequence);
  require(again.session_state == m.session_state && again.quality == m.quality);
  require(same(again.measured_q_rad, m.measured_q_rad) && same(again.ipo_q_rad, m.ipo_q_rad));
  require(same(again.measured_torque_nm, m.measured_torque_nm) && same(again.external_torque_nm, m.external_torque_nm));
  return 0;
}
