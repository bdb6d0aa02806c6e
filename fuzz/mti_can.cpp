// libFuzzer: the MTi-600 CAN output's decoder, assembler and session on
// arbitrary CAN traffic. Each step of the input is a frame (an MTi id or
// any 11-bit id, any size and flags, any data) from a peer node, or time
// moved by 0-255 ms, each followed by the session's polls.
// Invariants: a frame decodes to a message or an error value, and a
// message re-encodes to the same id and bytes; the session accounts for
// every frame it read (decoded, a decode error, another id); every sample
// it hands out is finite, its quaternion (where it has one) of norm
// 1 +- 0.05; `stale` only after a sample.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz_input.hpp"
#include "sidestep/drivers/xsens_mti_can/mti_can.hpp"
#include "require.hpp"

using namespace sidestep;
using namespace sidestep::drivers::xsens_mti_can;

namespace {

constexpr std::uint32_t kIds[] = {0x005, 0x006, 0x011, 0x021, 0x022, 0x032, 0x034, 0x041, 0x051};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  hal::ManualClock clock;
  hal::CanLoopback bus(clock, false);
  hal::CanBus& host = *bus.attach();
  hal::CanBus& peer = *bus.attach();
  SessionConfig cfg;
  cfg.period_us = 1000U * (1U + in.byte() % 20U);
  Session session(cfg, host, clock);
  std::uint64_t written = 0;
  bool had_sample = false;
  for (int steps = 0; steps < 600 && !in.empty(); ++steps) {
    const std::uint8_t op = in.byte();
    if (op % 5 == 4) {
      clock.advance_ns(std::int64_t(in.byte()) * 1'000'000);
    } else {
      hal::CanFrame f;
      const std::uint8_t kind = in.byte();
      f.id = (kind & 1) ? kIds[in.byte() % 9] : ((in.byte() | (in.byte() << 8)) & 0x7FF);
      f.size = std::uint8_t(in.byte() % 9);
      f.remote = (kind & 0x30) == 0x30;
      f.extended = (kind & 0xC0) == 0xC0;
      if (!f.remote) {
        for (std::size_t k = 0; k < f.size; ++k) f.data[k] = in.byte();
      }
      Message m;
      const DecodeError e = decode(f, m);
      (void)to_string(e);
      if (e == DecodeError::ok) {
        const hal::CanFrame back = encode(m);
        require(back.id == f.id && back.size == f.size);
        require(std::memcmp(back.data.data(), f.data.data(), f.size) == 0);
      }
      if (hal::valid_can_frame(f) && peer.write(f, 0).ok()) ++written;
    }
    for (int k = 0; k < 64; ++k) {
      const Event ev = session.poll(0);
      (void)to_string(ev);
      if (ev == Event::none) break;
      if (ev == Event::stale) require(had_sample);
      if (ev == Event::sample) {
        had_sample = true;
        const Sample& s = session.sample();
        double n2 = 0;
        for (const double v : s.quaternion_wxyz) {
          require(std::isfinite(v));
          n2 += v * v;
        }
        if (s.has_quaternion) require(std::abs(std::sqrt(n2) - 1.0) <= 0.05);
        for (const double v : s.rate_of_turn_radps) require(std::isfinite(v));
        for (const double v : s.acceleration_mps2) require(std::isfinite(v));
      }
    }
  }
  const SessionStats& st = session.stats();
  require(st.frames == written);
  return 0;
}
