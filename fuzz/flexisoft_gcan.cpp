// libFuzzer: the cell's Flexi Soft gateway master on arbitrary CAN traffic
// from the gateway's node and anyone else. Each step is a frame from a peer
// (mostly the gateway's ids: TxPDO1-4, heartbeat and boot-up, SDO
// responses, EMCY; or any 11-bit id, any size and data), or time moved by
// 0-255 ms; the master polls after each. Invariants: the word's bits are
// exactly those of the last whole (8-byte) TxPDO of the gateway's node since
// its last boot-up (a shadow image kept here from the same frames); the
// word's data are never from the future; the word is operational only with
// a live heartbeat; counters only grow.
#include <cstdint>

#include "fuzz_input.hpp"
#include "require.hpp"
#include "sidestep/drivers/flexisoft_gcan/session.hpp"

using namespace sidestep;
using namespace sidestep::drivers;
using namespace sidestep::drivers::flexisoft_gcan;

namespace {
constexpr std::int64_t kMs = 1'000'000;
constexpr std::uint8_t kNode = 3;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  hal::ManualClock clock;
  clock.set_ns(1'000'000'000);
  hal::CanLoopback bus(clock, false);
  hal::CanBus& host = *bus.attach();
  hal::CanBus& peer = *bus.attach();
  MasterConfig cfg;
  cfg.gateway_node = kNode;
  cfg.bits.has_reduced_speed = true;
  cfg.bits.reduced_speed = {BitRef{std::uint8_t(1 + in.byte() % 4), std::uint8_t(in.byte() % 8), 7}};
  Master master(cfg, host, clock);
  master.start(clock.now_ns());
  ProcessImage shadow;
  std::uint64_t tpdos = 0, frames = 0;
  for (int steps = 0; steps < 400 && !in.empty(); ++steps) {
    const std::uint8_t op = in.byte();
    if (op % 5 == 4) {
      clock.advance_ns(std::int64_t(in.byte()) * kMs);
    } else {
      hal::CanFrame f;
      const std::uint8_t kind = in.byte();
      static constexpr std::uint32_t kIds[] = {0x180, 0x280, 0x380, 0x480, 0x700, 0x580, 0x080};
      f.id = (kind & 7) < 7 ? kIds[kind & 7] + kNode : ((in.byte() | (in.byte() << 8)) & 0x7FF);
      f.remote = (kind & 0x40) != 0 && (kind & 0x20) != 0;
      f.size = std::uint8_t((kind & 0x80) ? 8 : in.byte() % 9);
      if (f.id == 0x700U + kNode && (kind & 0x18) == 0) f.size = 1;  // boot-ups and heartbeats often
      for (std::size_t k = 0; k < f.size && !f.remote; ++k) f.data[k] = in.byte();
      if (peer.write(f, 0).ok()) {
        ++frames;
        canopen::Message m;
        if (canopen::decode(f, m) == canopen::DecodeError::ok && m.node == kNode) {
          if (m.kind == canopen::Kind::heartbeat && !m.remote && m.state == canopen::NmtState::boot_up) shadow = {};
          if (take_tpdo(m, kNode, clock.now_ns(), shadow) == PdoError::ok) ++tpdos;
        }
      }
    }
    (void)master.poll(0);
    const LinkWord w = master.word();
    const Word expect = read_word(shadow, cfg.bits);
    require(w.word.emergency_stop_ok == expect.emergency_stop_ok);
    require(w.word.protective_stop_ok == expect.protective_stop_ok);
    require(w.word.acknowledge == expect.acknowledge);
    require(w.word.reduced_speed == expect.reduced_speed);
    require(w.word.oldest_ns == expect.oldest_ns);
    require(w.word.oldest_ns <= clock.now_ns());
    require(!w.operational || w.heartbeat_alive);
    const MasterStats& s = master.stats();
    require(s.tpdos == tpdos);
    require(s.tpdos + s.bad_pdos + s.bad_frames + s.foreign <= frames);
  }
  return 0;
}
