// libFuzzer: the CANopen master's services on arbitrary CAN traffic. The
// input starts a transfer (an upload or a download of node 1-127), then
// each step is a frame from a peer (an SDO response or a heartbeat of the
// transfer's node, or any 11-bit id, any size and data), time moved by
// 0-255 ms, or a new transfer; a master loop hands every decoded frame to
// the heartbeat consumer and the SDO client and calls their checks.
// Invariants: a transfer ends in exactly one result and then stays idle
// until the next starts; an upload's data never exceed kMaxSdoData; a
// transfer past its timeout is over; the consumer's counts only grow and
// a node is alive only if heard.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz_input.hpp"
#include "sidestep/drivers/canopen/session.hpp"
#include "require.hpp"

using namespace sidestep;
using namespace sidestep::drivers::canopen;

namespace {

constexpr std::int64_t kMs = 1'000'000;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fuzz::Input in(data, size);
  hal::ManualClock clock;
  hal::CanLoopback bus(clock, false);
  hal::CanBus& host = *bus.attach();
  hal::CanBus& peer = *bus.attach();
  SdoClient sdo(host, clock, 100 * kMs);
  HeartbeatConsumer hb;
  const std::uint8_t node = std::uint8_t(1 + in.byte() % 127);
  const ConsumedNode watched[2] = {{node, 150 * kMs}, {std::uint8_t(node % 127 + 1), 150 * kMs}};
  require(hb.configure(watched, 2, 300 * kMs));
  hb.start(0);
  std::int64_t started_ns = 0;
  bool busy = false;
  const auto start = [&] {
    const std::uint8_t op = in.byte();
    const std::uint16_t index = std::uint16_t(in.byte() | (in.byte() << 8));
    const std::uint8_t sub = in.byte();
    const SdoResult r = (op & 1) ? sdo.start_download(node, index, sub, 0x12345678U, std::uint8_t(1 + op % 4))
                                 : sdo.start_upload(node, index, sub);
    require(r == SdoResult::pending || r == SdoResult::bus_error);
    busy = r == SdoResult::pending;
    started_ns = clock.now_ns();
  };
  start();
  std::uint64_t heartbeats = 0;
  for (int steps = 0; steps < 400 && !in.empty(); ++steps) {
    const std::uint8_t op = in.byte();
    if (op % 7 == 6) {
      clock.advance_ns(std::int64_t(in.byte()) * kMs);
    } else if (op % 7 == 5) {
      if (!busy) start();
    } else {
      hal::CanFrame f;
      const std::uint8_t kind = in.byte();
      f.id = (kind & 3) == 0   ? 0x580U + node
             : (kind & 3) == 1 ? 0x700U + node
                               : ((in.byte() | (in.byte() << 8)) & 0x7FF);
      f.size = std::uint8_t((kind & 0x80) ? 8 : in.byte() % 9);
      for (std::size_t k = 0; k < f.size; ++k) f.data[k] = in.byte();
      (void)peer.write(f, 0);
    }
    hal::CanFrame f;
    while (host.read(f, 0).ok()) {
      Message m;
      if (decode(f, m) != DecodeError::ok) continue;
      (void)hb.observe(m, clock.now_ns());
      if (busy) {
        const SdoResult r = sdo.observe(m);
        require(r != SdoResult::idle);
        if (r != SdoResult::pending) busy = false;
      }
    }
    while (hb.check(clock.now_ns()) != HeartbeatEvent::none) {
    }
    if (busy) {
      const SdoResult r = sdo.check(clock.now_ns());
      if (r != SdoResult::pending) {
        busy = false;
        require(r == SdoResult::timeout && clock.now_ns() - started_ns >= 100 * kMs);
      }
    }
    require(busy == sdo.busy());
    require(sdo.size() <= kMaxSdoData);
    for (const ConsumedNode& w : watched) {
      const NodeStatus* s = hb.status(w.node);
      require(s != nullptr);
      require(!s->alive || s->heard);
      if (w.node == node) {
        require(s->heartbeats + s->boot_ups >= heartbeats);
        heartbeats = s->heartbeats + s->boot_ups;
      }
    }
  }
  return 0;
}
