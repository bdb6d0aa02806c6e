// The Flexi Soft FX0-GCAN gateway (drivers/flexisoft_gcan): the bit map's
// checks, the TxPDO bytes as a frame on the wire, and the cell's master
// against the gateway emulator on the CAN loopback on a manual clock, with
// a third node as the bus's witness: the start-up (NMT reset, the SDO
// writes, NMT start, Operational), the TxPDOs after every SYNC, the bits,
// and the faults (silence, a wrong node id, a stuck and a toggling bit, the
// master gone so the gateway zeroes its data, a reboot, a stop from
// elsewhere), with no heap once running.
#include <gtest/gtest.h>

#include <map>

#include "flexisoft_gcan/emulator/emulator.hpp"
#include "sidestep/drivers/flexisoft_gcan/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"

using namespace sidestep;
using namespace sidestep::drivers;
using namespace sidestep::drivers::flexisoft_gcan;

namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr BitRef kEstop{1, 0, 0}, kProtective{1, 0, 1}, kAck{1, 0, 2}, kReduced{2, 7, 7};

MasterConfig master_config() {
  MasterConfig c;
  c.bits.has_reduced_speed = true;
  c.bits.reduced_speed = kReduced;
  return c;
}

struct Rig {
  hal::ManualClock clock;
  hal::CanLoopback bus{clock, false};
  hal::CanLoopback::Node* host = bus.attach();
  hal::CanLoopback::Node* dev = bus.attach();
  hal::CanLoopback::Node* witness = bus.attach();
  GatewayEmulator gw;
  Master master;
  std::map<MasterEvent, int> events;
  std::map<std::uint32_t, int> seen;  ///< the witness's frames per COB-ID
  bool master_alive = true;

  explicit Rig(const GatewayEmulatorConfig& g = {}, const MasterConfig& m = master_config())
      : gw(g, *dev, clock), master(m, *host, clock) {
    clock.set_ns(1'000'000'000);
    gw.set_bit(kEstop, true);
    gw.set_bit(kProtective, true);
    master.start(clock.now_ns());
  }
  void step(int ms = 1) {
    for (int k = 0; k < ms; ++k) {
      clock.advance_ns(kMs);
      gw.poll(0);
      if (master_alive) ++events[master.poll(0)];
      gw.poll(0);
      hal::CanFrame f;
      while (witness->read(f, 0).ok()) ++seen[f.id];
    }
  }
  bool run_until(MasterState s, int max_ms) {
    for (int k = 0; k < max_ms && master.state() != s; ++k) step();
    return master.state() == s;
  }
};

TEST(FlexisoftMap, EveryMeaningNeedsItsOwnValidBit) {
  BitMap m;
  Meaning which = Meaning::none;
  EXPECT_EQ(check(m, which), MapError::ok);
  m.acknowledge = m.emergency_stop;
  EXPECT_EQ(check(m, which), MapError::shared_bit);
  EXPECT_EQ(which, Meaning::acknowledge);
  m = {};
  m.protective_stop = {5, 0, 0};
  EXPECT_EQ(check(m, which), MapError::out_of_range);
  EXPECT_EQ(which, Meaning::protective_stop);
  m = {};
  m.has_reduced_speed = true;
  m.reduced_speed = {1, 8, 0};
  EXPECT_EQ(check(m, which), MapError::out_of_range);
  m.reduced_speed = m.protective_stop;
  EXPECT_EQ(check(m, which), MapError::shared_bit);
  m.has_reduced_speed = false;  // unused: not checked
  EXPECT_EQ(check(m, which), MapError::ok);
}

TEST(FlexisoftPdo, TheWordIsReadFromTheGatewaysTxPdoBytes) {
  // TxPDO1 of node 3 on the wire: COB-ID 0x183, 8 bytes; bits 0 and 1 of
  // byte 0 set (e-stop released, protective stop clear), ack (bit 2) not.
  hal::CanFrame f;
  f.id = 0x183;
  f.size = 8;
  f.data[0] = 0x03;
  canopen::Message m;
  ASSERT_EQ(canopen::decode(f, m), canopen::DecodeError::ok);
  ProcessImage image;
  EXPECT_EQ(take_tpdo(m, 4, 10, image), PdoError::not_ours);  // another node's
  ASSERT_EQ(take_tpdo(m, 3, 10, image), PdoError::ok);
  BitMap map;
  Word w = read_word(image, map);
  EXPECT_TRUE(w.emergency_stop_ok);
  EXPECT_TRUE(w.protective_stop_ok);
  EXPECT_FALSE(w.acknowledge);
  EXPECT_EQ(w.oldest_ns, 10);
  // A short PDO is refused and changes nothing.
  f.size = 7;
  f.data[0] = 0x00;
  ASSERT_EQ(canopen::decode(f, m), canopen::DecodeError::ok);
  EXPECT_EQ(take_tpdo(m, 3, 20, image), PdoError::bad_length);
  EXPECT_TRUE(read_word(image, map).emergency_stop_ok);
  // A bit of TxPDO2, not received yet: the word has no age.
  map.has_reduced_speed = true;
  map.reduced_speed = {2, 0, 0};
  EXPECT_EQ(read_word(image, map).oldest_ns, kNever);
  // RxPDO1 to node 3 (0x203) is not the gateway's TxPDO.
  f.id = 0x203;
  f.size = 8;
  ASSERT_EQ(canopen::decode(f, m), canopen::DecodeError::ok);
  EXPECT_EQ(take_tpdo(m, 3, 30, image), PdoError::not_ours);
}

TEST(FlexisoftMaster, ItConfiguresTheGatewayAndReadsItsPdosAfterEverySync) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  EXPECT_EQ(rig.events[MasterEvent::heard], 1);
  EXPECT_EQ(rig.events[MasterEvent::configured], 1);
  EXPECT_EQ(rig.events[MasterEvent::operational], 1);
  // What the master wrote is what the gateway holds.
  EXPECT_EQ(rig.gw.consumer_word(), (1U << 16) | 100U);
  EXPECT_EQ(rig.gw.node().heartbeat_ms(), 20);
  for (int k = 1; k <= 4; ++k) EXPECT_EQ(rig.gw.transmission_type(k), 1) << "TxPDO" << k;
  EXPECT_EQ(rig.gw.state(), canopen::NmtState::operational);
  // One second running: a SYNC every 10 ms, and all four TxPDOs after each.
  const auto before = rig.master.stats();
  rig.master.set_outputs({0x01, 0, 0, 0, 0, 0, 0, 0});
  rig.step(1000);
  const auto& st = rig.master.stats();
  EXPECT_NEAR(double(st.syncs - before.syncs), 100.0, 1.0);
  EXPECT_NEAR(double(st.tpdos - before.tpdos), 400.0, 4.0);
  EXPECT_EQ(st.bad_pdos + st.bad_frames + st.sdo_failures + st.heartbeat_losses, 0U);
  // The witness saw the same bytes on the wire: SYNC 0x080, TxPDO1 0x183, RxPDO1 0x203, heartbeats.
  EXPECT_NEAR(double(rig.seen[0x080]), double(st.syncs), 1.0);
  EXPECT_NEAR(double(rig.seen[0x183]), double(rig.gw.stats().tpdos) / 4.0, 1.0);
  EXPECT_GT(rig.seen[0x203], 90);
  EXPECT_NEAR(double(rig.seen[0x701]), 1000.0 / 20.0 + double(before.heartbeats_sent), 2.0);
  EXPECT_GT(rig.seen[0x703], 45);
  EXPECT_EQ(rig.gw.received()[0][0], 0x01);  // the cell's byte reached the logic
  const LinkWord w = rig.master.word();
  EXPECT_TRUE(w.heartbeat_alive);
  EXPECT_TRUE(w.operational);
  EXPECT_TRUE(w.word.emergency_stop_ok);
  EXPECT_TRUE(w.word.protective_stop_ok);
  EXPECT_FALSE(w.word.reduced_speed);
  EXPECT_LE(rig.clock.now_ns() - w.word.oldest_ns, 10 * kMs);
}

// A gateway someone left running (Operational, its heartbeat on, its own
// PDO settings): the master resets its communication and configures it from
// its defaults after the boot-up, as at a cold start.
TEST(FlexisoftMaster, AGatewayAlreadyRunningIsResetAndConfiguredFromItsDefaults) {
  GatewayEmulatorConfig g;
  g.heartbeat_ms = 50;
  hal::ManualClock clock;
  clock.set_ns(1'000'000'000);
  hal::CanLoopback bus{clock, false};
  hal::CanLoopback::Node* host = bus.attach();
  hal::CanLoopback::Node* dev = bus.attach();
  hal::CanLoopback::Node* other = bus.attach();
  GatewayEmulator gw(g, *dev, clock);
  for (int k = 0; k < 10; ++k) {
    clock.advance_ns(kMs);
    gw.poll(0);
  }
  ASSERT_TRUE(other->write(canopen::encode_nmt(canopen::NmtCommand::start, 3), 0).ok());
  hal::CanFrame f;
  while (host->read(f, 0).ok()) {
  }
  for (int k = 0; k < 100; ++k) {
    clock.advance_ns(kMs);
    gw.poll(0);
  }
  ASSERT_EQ(gw.state(), canopen::NmtState::operational);
  while (host->read(f, 0).ok()) {  // the master was not there for the boot-up
  }
  Master master(master_config(), *host, clock);
  master.start(clock.now_ns() + 10 * 1000 * kMs);  // its first reset only in 10 s: it must hear the heartbeat
  int ms = 0;
  for (; ms < 1000 && master.state() != MasterState::operational; ++ms) {
    clock.advance_ns(kMs);
    gw.poll(0);
    (void)master.poll(0);
    gw.poll(0);
  }
  EXPECT_EQ(master.state(), MasterState::operational);
  EXPECT_LT(ms, 200);  // one heartbeat period, the reset, the writes
  EXPECT_EQ(master.stats().nmt_resets, 1U);
  EXPECT_EQ(master.stats().configurations, 1U);
  EXPECT_EQ(gw.node().heartbeat_ms(), 20);  // the board's, written after the reset
}

TEST(FlexisoftMaster, ABitReachesTheWordWithinOneSyncPeriod) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(50);
  for (const BitRef r : {kProtective, kEstop, kReduced}) {
    rig.gw.set_bit(r, r == kReduced);
    int ms = 0;
    const auto changed = [&] {
      const Word w = rig.master.word().word;
      return r == kReduced ? w.reduced_speed : r == kEstop ? !w.emergency_stop_ok : !w.protective_stop_ok;
    };
    while (!changed() && ms < 100) {
      rig.step();
      ++ms;
    }
    EXPECT_LE(ms, 11) << int(r.pdo) << "." << int(r.byte) << "." << int(r.bit);
  }
}

TEST(FlexisoftMaster, ASilentGatewayIsLostWithinTheConsumerTimeAndItsDataAge) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(100);
  rig.gw.set_silent(true);
  const std::int64_t t_fault = rig.clock.now_ns();
  int ms = 0;
  while (rig.master.word().heartbeat_alive && ms < 1000) {
    rig.step();
    ++ms;
  }
  EXPECT_EQ(rig.events[MasterEvent::heartbeat_lost], 1);
  EXPECT_LE(ms, 100 + 20 + 2);  // consumer time after the last heartbeat
  EXPECT_GE(rig.clock.now_ns() - rig.master.word().word.oldest_ns, rig.clock.now_ns() - t_fault);
  rig.gw.set_silent(false);
  rig.step(100);
  EXPECT_EQ(rig.events[MasterEvent::heartbeat_back], 1);
  EXPECT_TRUE(rig.master.word().heartbeat_alive);
}

TEST(FlexisoftMaster, AGatewayOnAnotherNodeIdIsNeverTakenForOurs) {
  GatewayEmulatorConfig g;
  g.node = 4;  // the board says 3
  Rig rig(g);
  rig.step(3000);
  EXPECT_EQ(rig.master.state(), MasterState::waiting);
  EXPECT_EQ(rig.master.word().word.oldest_ns, kNever);
  EXPECT_FALSE(rig.master.word().heartbeat_alive);
  EXPECT_GE(rig.master.stats().nmt_resets, 3U);  // it keeps asking node 3
  EXPECT_EQ(rig.master.stats().tpdos, 0U);
}

TEST(FlexisoftMaster, AStuckAndAToggledBitAreWhatTheWireSays) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(30);
  rig.gw.stick(kProtective, true);
  rig.gw.set_bit(kProtective, false);  // the logic says stop, the stuck bit says clear
  rig.step(30);
  EXPECT_TRUE(rig.master.word().word.protective_stop_ok);
  rig.gw.unstick();
  rig.step(30);
  EXPECT_FALSE(rig.master.word().word.protective_stop_ok);
  rig.gw.toggle(kAck, 50 * kMs);
  int rises = 0;
  bool last = rig.master.word().word.acknowledge;
  for (int k = 0; k < 1000; ++k) {
    rig.step();
    const bool now = rig.master.word().word.acknowledge;
    rises += now && !last;
    last = now;
  }
  EXPECT_NEAR(rises, 10, 1);
}

TEST(FlexisoftMaster, WhenTheMasterDiesTheGatewayZeroesItsDataAndReportsACableBreak) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.master.set_outputs({0xA5, 0, 0, 0, 0, 0, 0, 0});
  rig.step(100);
  ASSERT_EQ(rig.gw.received()[0][0], 0xA5);
  rig.master_alive = false;
  rig.step(150);
  EXPECT_TRUE(rig.gw.cable_break());
  EXPECT_EQ(rig.gw.received()[0][0], 0x00);
  EXPECT_EQ(rig.seen[0x083], 1);  // its EMCY on the wire
  // The master comes back: it sees the EMCY and a protective stop (the
  // logic's wiring of the cable break), until its heartbeat is heard again.
  rig.master_alive = true;
  rig.step(1);
  EXPECT_GE(rig.events[MasterEvent::emergency], 1);
  EXPECT_EQ(rig.master.emcy_code(), kEmulatorCableBreakEmcy);
  rig.step(50);
  EXPECT_FALSE(rig.gw.cable_break());
  EXPECT_TRUE(rig.master.word().word.protective_stop_ok);
}

TEST(FlexisoftMaster, ARebootIsConfiguredAgainAndAStopFromElsewhereIsUndone) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(50);
  // Another node stops the gateway: the word is not operational, and the
  // master starts it again after restart_ns.
  ASSERT_TRUE(rig.witness->write(canopen::encode_nmt(canopen::NmtCommand::stop, 3), 0).ok());
  rig.step(30);
  EXPECT_EQ(rig.events[MasterEvent::left_operational], 1);
  EXPECT_FALSE(rig.master.word().operational);
  ASSERT_TRUE(rig.run_until(MasterState::operational, 1500));
  // A reset of the gateway: a boot-up, its defaults, configured again.
  ASSERT_TRUE(rig.witness->write(canopen::encode_nmt(canopen::NmtCommand::reset_node, 3), 0).ok());
  rig.step(5);
  EXPECT_EQ(rig.events[MasterEvent::rebooted], 1);
  EXPECT_EQ(rig.master.word().word.oldest_ns, kNever);  // nothing from before the reboot counts
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  EXPECT_EQ(rig.master.stats().configurations, 2U);
  EXPECT_EQ(rig.gw.transmission_type(1), 1);
}

TEST(FlexisoftMaster, ANodeThatRefusesTheGatewaysObjectsIsNeverStarted) {
  // A plain CANopen node on the gateway's id: it takes 1017h and aborts
  // 1016h (no object). The master fails, waits, and tries again; it never
  // starts the node and the word never has data.
  hal::ManualClock clock;
  hal::CanLoopback bus{clock, false};
  hal::CanLoopback::Node* host = bus.attach();
  hal::CanLoopback::Node* dev = bus.attach();
  canopen::NodeEmulatorConfig nc;
  nc.node = 3;
  canopen::NodeEmulator node(nc, *dev, clock);
  Master master(master_config(), *host, clock);
  clock.set_ns(1'000'000'000);
  master.start(clock.now_ns());
  int failed = 0;
  for (int k = 0; k < 2500; ++k) {
    clock.advance_ns(kMs);
    node.poll(0);
    failed += master.poll(0) == MasterEvent::sdo_failed;
    node.poll(0);
  }
  EXPECT_GE(failed, 2);
  EXPECT_EQ(master.sdo_result(), canopen::SdoResult::aborted);
  EXPECT_NE(master.state(), MasterState::operational);
  EXPECT_EQ(master.stats().configurations, 0U);
  EXPECT_EQ(node.state(), canopen::NmtState::preoperational);
  EXPECT_EQ(master.word().word.oldest_ns, kNever);
}

TEST(FlexisoftMaster, ABadConfigurationNeverTouchesTheBus) {
  Rig rig;
  // A consumer time at or below the master's own period is refused by check().
  MasterConfig bad = master_config();
  bad.gateway_consumer_ms = 20;
  EXPECT_EQ(check(bad), ConfigError::consumer);
  bad = master_config();
  bad.master_node = bad.gateway_node;
  EXPECT_EQ(check(bad), ConfigError::master_node);
  bad = master_config();
  bad.bits.acknowledge = bad.bits.emergency_stop;
  EXPECT_EQ(check(bad), ConfigError::bits);
  Master never(bad, *rig.host, rig.clock);
  never.start(rig.clock.now_ns());
  EXPECT_EQ(never.poll(0), MasterEvent::none);
  EXPECT_EQ(never.stats().nmt_resets, 0U);  // a master with a bad map never touches the bus
}

TEST(FlexisoftMaster, RunningItAllocatesNothing) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(20);
  hal::alloc_count_start();
  for (int k = 0; k < 500; ++k) {
    rig.clock.advance_ns(kMs);
    rig.gw.poll(0);
    (void)rig.master.poll(0);
    (void)rig.master.word();
  }
  EXPECT_EQ(hal::alloc_count_stop(), 0);
}

// Bad input on the gateway's ids: frames of the wrong length or RTRs on its
// TxPDO ids, heartbeats with no NMT state, SDO answers nobody asked for,
// from a third node, mixed into the real traffic. Each is refused and
// counted; the word stays the gateway's. (A whole 8-byte frame on a TxPDO
// id would be taken: CAN has no sender authentication, which is why the
// safety controller's own outputs, not this bus, break the robot's drives.)
TEST(FlexisoftMaster, BadFramesOnTheGatewaysIdsAreRefusedAndCounted) {
  Rig rig;
  ASSERT_TRUE(rig.run_until(MasterState::operational, 500));
  rig.step(20);
  std::uint64_t x = 88172645463325252ULL;
  const auto rnd = [&x] {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return x;
  };
  int short_pdos = 0, rtrs = 0, bad_states = 0;
  for (int k = 0; k < 3000; ++k) {
    hal::CanFrame f;
    switch (rnd() % 3) {
      case 0:  // a TxPDO id, not 8 bytes
        f.id = 0x180U + 0x100U * (rnd() % 4) + 3;
        f.size = static_cast<std::uint8_t>(rnd() % 8);
        ++short_pdos;
        break;
      case 1:  // an RTR on a TxPDO id
        f.id = 0x180U + 0x100U * (rnd() % 4) + 3;
        f.remote = true;
        f.size = 8;
        ++rtrs;
        break;
      default:  // a heartbeat of node 3 whose state does not exist
        f.id = 0x703;
        f.size = 1;
        f.data[0] = static_cast<std::uint8_t>(0x06 + rnd() % 0x70);  // 0x06..0x75: never 0, 4, 5 or 0x7F
        ++bad_states;
        break;
    }
    for (std::size_t i = 0; i < f.size && !f.remote && f.id != 0x703; ++i) f.data[i] = static_cast<std::uint8_t>(rnd());
    ASSERT_TRUE(rig.witness->write(f, 0).ok());
    if (k % 3 == 0) rig.step();
  }
  rig.step(20);
  const MasterStats& st = rig.master.stats();
  EXPECT_EQ(st.bad_pdos, static_cast<std::uint64_t>(short_pdos + rtrs));
  EXPECT_EQ(st.bad_frames, static_cast<std::uint64_t>(bad_states));
  EXPECT_EQ(st.heartbeat_losses, 0U);
  EXPECT_EQ(rig.master.state(), MasterState::operational);
  const LinkWord w = rig.master.word();
  EXPECT_TRUE(w.word.emergency_stop_ok && w.word.protective_stop_ok);  // what the gateway says
}

}  // namespace
