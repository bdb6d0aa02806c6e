// The CANopen master services against an emulated node on the CAN
// loopback, on a manual clock: SDO expedited and segmented uploads, an
// expedited download that changes the node's heartbeat, aborts from the
// server (no object, read only, a wrong toggle), a silent server (the
// client times out and sends its own abort), the segment encoders against
// CiA 301's byte layout, and the heartbeat consumer (boot-up, state
// changes through NMT, lost, missing, returned), with no heap.
#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "canopen/emulator/emulator.hpp"
#include "sidestep/drivers/canopen/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"

using namespace sidestep;
using namespace sidestep::drivers::canopen;

namespace {

constexpr std::int64_t kMs = 1'000'000;

struct Rig {
  hal::ManualClock clock;
  hal::CanLoopback bus{clock, false};
  hal::CanLoopback::Node* host = bus.attach();
  hal::CanLoopback::Node* dev = bus.attach();
  NodeEmulator emu;
  SdoClient sdo{*host, clock, 100 * kMs};
  HeartbeatConsumer hb;
  int boot_ups = 0, changes = 0, lost = 0, missing = 0, returned = 0;

  explicit Rig(const NodeEmulatorConfig& cfg = {}) : emu(cfg, *dev, clock) { clock.set_ns(1'000'000'000); }

  /// One ms: the node, then the master reads every frame and gives it to both services.
  SdoResult step() {
    clock.advance_ns(kMs);
    emu.poll(0);
    SdoResult r = sdo.busy() ? SdoResult::pending : SdoResult::idle;
    hal::CanFrame f;
    while (host->read(f, 0).ok()) {
      Message m;
      if (decode(f, m) != DecodeError::ok) continue;
      count(hb.observe(m, clock.now_ns()));
      if (r == SdoResult::pending) r = sdo.observe(m);
    }
    count(hb.check(clock.now_ns()));
    if (r == SdoResult::pending) r = sdo.check(clock.now_ns());
    return r;
  }
  void count(HeartbeatEvent e) {
    boot_ups += e == HeartbeatEvent::boot_up;
    changes += e == HeartbeatEvent::state_changed;
    lost += e == HeartbeatEvent::lost;
    missing += e == HeartbeatEvent::missing;
    returned += e == HeartbeatEvent::returned;
  }
  SdoResult run(SdoResult started) {
    if (started != SdoResult::pending) return started;
    for (int i = 0; i < 1000; ++i) {
      const SdoResult r = step();
      if (r != SdoResult::pending) return r;
    }
    return SdoResult::pending;
  }
  void idle(int ms) {
    for (int i = 0; i < ms; ++i) (void)step();
  }
};

}  // namespace

TEST(CanopenSegments, EncodersFollowCia301) {
  // Initiate upload response, segmented, size indicated: scs 2, e 0, s 1 = 0x41.
  const hal::CanFrame init = encode_sdo_upload_response_segmented(5, 0x1008, 0, 18);
  EXPECT_EQ(init.id, 0x585U);
  const std::uint8_t want_init[8] = {0x41, 0x08, 0x10, 0x00, 18, 0, 0, 0};
  EXPECT_EQ(std::memcmp(init.data.data(), want_init, 8), 0);
  // Upload segment request: ccs 3 = 0x60, toggle 0x10.
  EXPECT_EQ(encode_sdo_upload_segment_request(5, false).data[0], 0x60);
  EXPECT_EQ(encode_sdo_upload_segment_request(5, true).data[0], 0x70);
  EXPECT_EQ(encode_sdo_upload_segment_request(5, true).id, 0x605U);
  // Upload segment: 7 bytes, not last = 0x00; 4 bytes, last, toggle = 0x10 | (3 << 1) | 1 = 0x17.
  const std::uint8_t text[7] = {'s', 'i', 'd', 'e', 's', 't', 'e'};
  EXPECT_EQ(encode_sdo_upload_segment(5, false, text, 7, false).data[0], 0x00);
  const hal::CanFrame last = encode_sdo_upload_segment(5, true, text, 4, true);
  EXPECT_EQ(last.data[0], 0x17);
  EXPECT_EQ(std::memcmp(last.data.data() + 1, text, 4), 0);
  // And the decoder reads them back.
  Message m;
  ASSERT_EQ(decode(last, m), DecodeError::ok);
  EXPECT_EQ(m.sdo.service, SdoService::upload_segment);
  EXPECT_TRUE(m.sdo.toggle);
  EXPECT_TRUE(m.sdo.last);
  EXPECT_EQ(m.sdo.segment_size, 4);
  ASSERT_EQ(decode(init, m), DecodeError::ok);
  EXPECT_EQ(m.sdo.service, SdoService::initiate_upload);
  EXPECT_FALSE(m.sdo.expedited);
  EXPECT_EQ(m.sdo.size, 18U);
}

TEST(CanopenSdo, UploadsDownloadsAndAborts) {
  Rig rig;
  // Expedited: the device type.
  ASSERT_EQ(rig.run(rig.sdo.start_upload(5, 0x1000, 0)), SdoResult::done);
  EXPECT_EQ(rig.sdo.value(), 0x00020192U);
  EXPECT_EQ(rig.sdo.size(), 4U);
  // Segmented: the 18-byte device name in three segments.
  ASSERT_EQ(rig.run(rig.sdo.start_upload(5, 0x1008, 0)), SdoResult::done);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(rig.sdo.data()), rig.sdo.size()), "sidestep test node");
  EXPECT_EQ(rig.sdo.stats().segments, 3U);
  // A download: the producer heartbeat time, read back.
  ASSERT_EQ(rig.run(rig.sdo.start_download(5, 0x1017, 0, 250, 2)), SdoResult::done);
  EXPECT_EQ(rig.emu.heartbeat_ms(), 250);
  ASSERT_EQ(rig.run(rig.sdo.start_upload(5, 0x1017, 0)), SdoResult::done);
  EXPECT_EQ(rig.sdo.value(), 250U);
  // Aborts from the server.
  EXPECT_EQ(rig.run(rig.sdo.start_upload(5, 0x2000, 3)), SdoResult::aborted);
  EXPECT_EQ(rig.sdo.abort_code(), abort_code::no_object);
  EXPECT_EQ(rig.run(rig.sdo.start_download(5, 0x1000, 0, 1, 4)), SdoResult::aborted);
  EXPECT_EQ(rig.sdo.abort_code(), abort_code::read_only);
  // Bad arguments never reach the bus.
  EXPECT_EQ(rig.sdo.start_upload(0, 0x1000, 0), SdoResult::protocol);
  EXPECT_EQ(rig.sdo.start_download(5, 0x1017, 0, 1, 5), SdoResult::protocol);
  EXPECT_EQ(rig.sdo.stats().done, 4U);
  EXPECT_EQ(rig.sdo.stats().aborted, 2U);

  // No heap for a whole segmented transfer.
  hal::alloc_count_start();
  const SdoResult r = rig.run(rig.sdo.start_upload(5, 0x1008, 0));
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  EXPECT_EQ(r, SdoResult::done);
}

TEST(CanopenSdo, WrongToggleAndSilentServer) {
  NodeEmulatorConfig cfg;
  cfg.wrong_toggle_segment = 1;
  Rig rig(cfg);
  EXPECT_EQ(rig.run(rig.sdo.start_upload(5, 0x1008, 0)), SdoResult::protocol);
  EXPECT_EQ(rig.sdo.abort_code(), abort_code::toggle_not_alternated);
  rig.idle(2);
  EXPECT_EQ(rig.emu.stats().sdo_aborts_received, 1U) << "the client's abort reached the node";

  NodeEmulatorConfig quiet;
  quiet.silent_sdo = true;
  Rig silent(quiet);
  const std::int64_t t0 = silent.clock.now_ns();
  EXPECT_EQ(silent.run(silent.sdo.start_upload(5, 0x1000, 0)), SdoResult::timeout);
  EXPECT_GE(silent.clock.now_ns() - t0, 100 * kMs);
  EXPECT_LE(silent.clock.now_ns() - t0, 102 * kMs);
  EXPECT_EQ(silent.sdo.abort_code(), abort_code::timed_out);
  EXPECT_EQ(silent.sdo.stats().timeouts, 1U);
  silent.idle(2);
  EXPECT_EQ(silent.emu.stats().sdo_requests, 2U) << "the upload request, then the client's abort";
}

TEST(CanopenHeartbeat, BootUpStatesLossAndReturn) {
  Rig rig;
  const ConsumedNode nodes[2] = {{5, 150 * kMs}, {9, 150 * kMs}};
  ASSERT_TRUE(rig.hb.configure(nodes, 2, 500 * kMs));
  rig.hb.start(rig.clock.now_ns());
  rig.idle(450);
  EXPECT_EQ(rig.boot_ups, 1);
  const NodeStatus* s5 = rig.hb.status(5);
  ASSERT_NE(s5, nullptr);
  EXPECT_TRUE(s5->alive);
  EXPECT_EQ(s5->state, NmtState::preoperational);
  EXPECT_GE(s5->heartbeats, 4U);
  EXPECT_EQ(rig.changes, 1);  // boot-up, then pre-operational
  EXPECT_FALSE(rig.hb.all_operational());
  // NMT start: the next heartbeat says operational.
  ASSERT_TRUE(rig.host->write(encode_nmt(NmtCommand::start, 5), 0).ok());
  rig.idle(120);
  EXPECT_EQ(rig.changes, 2);
  EXPECT_EQ(s5->state, NmtState::operational);
  // Node 9 never answers: missing once, after the grace.
  EXPECT_EQ(rig.missing, 1);
  EXPECT_FALSE(rig.hb.all_operational());
  // Node 5's heartbeat stops: lost once, after its consumer time.
  rig.emu.set_heartbeat(false);
  rig.idle(300);
  EXPECT_EQ(rig.lost, 1);
  EXPECT_FALSE(s5->alive);
  rig.emu.set_heartbeat(true);
  rig.idle(120);
  EXPECT_EQ(rig.returned, 1);
  EXPECT_TRUE(s5->alive);
  // A reset: boot-up again, then pre-operational.
  ASSERT_TRUE(rig.host->write(encode_nmt(NmtCommand::reset_node, 5), 0).ok());
  rig.idle(120);
  EXPECT_EQ(rig.boot_ups, 2);
  EXPECT_EQ(s5->state, NmtState::preoperational);
  EXPECT_EQ(rig.lost, 1);
  EXPECT_EQ(rig.missing, 1);
  // Only node 5 watched, operational: all_operational.
  HeartbeatConsumer one;
  ASSERT_TRUE(one.configure(nodes, 1, 500 * kMs));
  one.start(0);
  Message m;
  ASSERT_EQ(decode(encode_heartbeat(5, NmtState::operational), m), DecodeError::ok);
  (void)one.observe(m, 10 * kMs);
  EXPECT_TRUE(one.all_operational());
  EXPECT_EQ(one.check(200 * kMs), HeartbeatEvent::lost);
  EXPECT_FALSE(one.all_operational());
}

TEST(CanopenHeartbeat, RefusesABadNodeList) {
  HeartbeatConsumer hb;
  const ConsumedNode twice[2] = {{5, kMs}, {5, kMs}};
  EXPECT_FALSE(hb.configure(twice, 2, 0));
  const ConsumedNode zero[1] = {{0, kMs}};
  EXPECT_FALSE(hb.configure(zero, 1, 0));
  const ConsumedNode no_time[1] = {{5, 0}};
  EXPECT_FALSE(hb.configure(no_time, 1, 0));
  ConsumedNode many[kMaxConsumedNodes + 1];
  for (std::size_t i = 0; i < kMaxConsumedNodes + 1; ++i) many[i] = {std::uint8_t(i + 1), kMs};
  EXPECT_FALSE(hb.configure(many, kMaxConsumedNodes + 1, 0));
  EXPECT_TRUE(hb.configure(many, kMaxConsumedNodes, 0));
}
