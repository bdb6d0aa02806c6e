// hal CAN without a kernel CAN stack: frame checks, filters, the bus state
// from error frames, the in-process CanLoopback (delivery, its ring, FD,
// faults, deadlines on a manual and the real clock, a reader woken from
// another thread), candump log lines against hand-written can-utils lines,
// the log reader and writer through real files, and no heap per frame.
// The SocketCAN implementation is tested in test_socketcan.cpp, on a real
// kernel inside a VM (tests/vm/).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <thread>

#include "sidestep/hal/alloc_counter.hpp"
#include "sidestep/hal/can_bus.hpp"
#include "sidestep/hal/can_log.hpp"
#include "support/can_frames.hpp"

using namespace sidestep::hal;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();

constexpr std::int64_t kMs = 1'000'000;

CanFrame data_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool extended = false) {
  return sidestep::test::can_frame(id, bytes, extended);
}

CanFrame error_frame(std::uint32_t classes, std::uint8_t controller = 0) {
  CanFrame f;
  f.error = true;
  f.id = classes;
  f.size = 8;
  f.data[1] = controller;
  return f;
}

std::string temp_path(const char* name) { return ::testing::TempDir() + name + std::to_string(::getpid()); }

std::string line_of(const CanFrame& f, const char* iface = "can0") {
  CanLogRecord rec{f, {}};
  std::snprintf(rec.interface_name.data(), rec.interface_name.size(), "%s", iface);
  std::array<char, kCanLogLineMax> buf{};
  const std::size_t n = format_candump_line(rec, buf);
  return {buf.data(), n};
}

}  // namespace

TEST(CanFrameCheck, SizesIdsAndKinds) {
  EXPECT_TRUE(valid_can_frame(data_frame(0x7FF, {1, 2, 3})));
  EXPECT_FALSE(valid_can_frame(data_frame(0x800, {})));  // 12 bits without `extended`
  EXPECT_TRUE(valid_can_frame(data_frame(0x1FFFFFFF, {}, true)));
  EXPECT_FALSE(valid_can_frame(data_frame(0x20000000, {}, true)));
  CanFrame f = data_frame(0x123, {});
  f.size = 9;
  EXPECT_FALSE(valid_can_frame(f));  // CAN 2.0 carries at most 8
  f.fd = true;
  EXPECT_FALSE(valid_can_frame(f));  // 9 is no CAN FD length either
  for (std::uint8_t s : {12, 16, 20, 24, 32, 48, 64}) {
    f.size = s;
    EXPECT_TRUE(valid_can_frame(f)) << int(s);
  }
  f.size = 65;
  EXPECT_FALSE(valid_can_frame(f));
  CanFrame r = data_frame(0x123, {});
  r.remote = true;
  r.size = 4;
  EXPECT_TRUE(valid_can_frame(r));
  r.fd = true;
  EXPECT_FALSE(valid_can_frame(r));  // CAN FD has no remote frames
  CanFrame brs = data_frame(0x123, {1});
  brs.brs = true;
  EXPECT_FALSE(valid_can_frame(brs));  // a bit-rate switch is CAN FD only
  EXPECT_TRUE(valid_can_frame(error_frame(can_err::bus_off)));
}

TEST(CanFilterPass, MasksFormatsInversionAndErrorFrames) {
  const CanFilter node4_sdo[] = {{0x584, 0x7FF, false, false}, {0x704, 0x7FF, false, false}};
  EXPECT_TRUE(can_filter_pass(node4_sdo, data_frame(0x584, {})));
  EXPECT_TRUE(can_filter_pass(node4_sdo, data_frame(0x704, {0})));
  EXPECT_FALSE(can_filter_pass(node4_sdo, data_frame(0x585, {})));
  EXPECT_FALSE(can_filter_pass(node4_sdo, data_frame(0x584, {}, true)));  // same number, 29-bit
  const CanFilter range[] = {{0x180, 0x780, false, false}};               // 0x180..0x1FF
  EXPECT_TRUE(can_filter_pass(range, data_frame(0x1FF, {})));
  EXPECT_FALSE(can_filter_pass(range, data_frame(0x200, {})));
  const CanFilter not_sync[] = {{0x080, 0x7FF, false, true}};
  EXPECT_FALSE(can_filter_pass(not_sync, data_frame(0x080, {})));
  EXPECT_TRUE(can_filter_pass(not_sync, data_frame(0x081, {})));
  EXPECT_TRUE(can_filter_pass(node4_sdo, error_frame(can_err::bus_off)));  // never filtered away
  EXPECT_TRUE(can_filter_pass({}, data_frame(0x001, {})));
}

TEST(CanBusState, FromErrorFrames) {
  BusState s = BusState::active;
  s = next_bus_state(s, error_frame(can_err::controller, can_err::controller_tx_warning));
  EXPECT_EQ(s, BusState::warning);
  s = next_bus_state(s, error_frame(can_err::controller, can_err::controller_rx_passive));
  EXPECT_EQ(s, BusState::passive);
  s = next_bus_state(s, error_frame(can_err::protocol));  // a protocol error alone changes nothing
  EXPECT_EQ(s, BusState::passive);
  s = next_bus_state(s, error_frame(can_err::bus_off));
  EXPECT_EQ(s, BusState::bus_off);
  s = next_bus_state(s, data_frame(0x123, {}));
  EXPECT_EQ(s, BusState::bus_off);
  s = next_bus_state(s, error_frame(can_err::restarted));
  EXPECT_EQ(s, BusState::active);
  EXPECT_STREQ(to_string(BusState::bus_off), "bus-off");
}

TEST(CanLoopback, DeliversToOthersNotTheWriter) {
  ManualClock clock;
  clock.set_ns(5 * kMs);
  CanLoopback bus(clock, true);
  CanLoopback::Node* a = bus.attach();
  CanLoopback::Node* b = bus.attach();
  CanLoopback::Node* c = bus.attach();
  ASSERT_TRUE(a && b && c);
  ASSERT_TRUE(a->write(data_frame(0x604, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 0).ok());
  CanFrame got;
  for (CanLoopback::Node* n : {b, c}) {
    ASSERT_TRUE(n->read(got, 0).ok());
    EXPECT_EQ(got.id, 0x604U);
    EXPECT_EQ(got.size, 8);
    EXPECT_EQ(got.data[0], 0x40);
    EXPECT_EQ(got.t_ns, 5 * kMs);
  }
  EXPECT_EQ(a->read(got, 10 * kMs).status, IoStatus::timeout);  // not its own frame; no wait on a manual clock
  EXPECT_EQ(a->stats().sent, 1U);
  EXPECT_EQ(b->stats().received, 1U);
  for (std::size_t i = 3; i < CanLoopback::kMaxNodes; ++i) EXPECT_NE(bus.attach(), nullptr);
  EXPECT_EQ(bus.attach(), nullptr);
}

TEST(CanLoopback, FiltersFullRingFdAndBadFrames) {
  ManualClock clock;
  CanLoopback classic(clock, false);
  CanLoopback::Node* tx = classic.attach();
  CanLoopback::Node* rx = classic.attach();
  const CanFilter only_584[] = {{0x584, 0x7FF, false, false}};
  ASSERT_TRUE(rx->set_filters(only_584).ok());
  std::array<CanFilter, kMaxCanFilters + 1> too_many{};
  EXPECT_EQ(rx->set_filters(too_many).status, IoStatus::error);
  ASSERT_TRUE(tx->write(data_frame(0x185, {1}), 0).ok());
  ASSERT_TRUE(tx->write(data_frame(0x584, {2}), 0).ok());
  CanFrame got;
  ASSERT_TRUE(rx->read(got, 0).ok());
  EXPECT_EQ(got.id, 0x584U);
  EXPECT_EQ(rx->read(got, 0).status, IoStatus::timeout);
  EXPECT_EQ(rx->stats().filtered, 1U);

  CanFrame fd = data_frame(0x123, {});
  fd.fd = true;
  fd.size = 12;
  EXPECT_FALSE(classic.attach()->fd_enabled());
  const IoResult r = tx->write(fd, 0);
  EXPECT_EQ(r.status, IoStatus::error);
  EXPECT_EQ(r.sys_errno, EINVAL);
  CanFrame bad = data_frame(0x900, {});
  EXPECT_EQ(tx->write(bad, 0).status, IoStatus::error);
  EXPECT_EQ(tx->write(error_frame(can_err::bus_off), 0).status, IoStatus::error);  // only the controller makes those
  EXPECT_EQ(tx->stats().rejected, 3U);

  ASSERT_TRUE(rx->set_filters({}).ok());
  for (std::size_t i = 0; i < CanLoopback::kRingFrames + 5; ++i) {
    ASSERT_TRUE(tx->write(data_frame(0x100 + (i % 256), {static_cast<std::uint8_t>(i)}), 0).ok());
  }
  EXPECT_EQ(rx->stats().dropped, 5U);
  for (std::size_t i = 0; i < CanLoopback::kRingFrames; ++i) {
    ASSERT_TRUE(rx->read(got, 0).ok());
    ASSERT_EQ(got.data[0], static_cast<std::uint8_t>(i));  // in order, the oldest kept
  }
  EXPECT_EQ(rx->read(got, 0).status, IoStatus::timeout);

  CanLoopback with_fd(clock, true);
  CanLoopback::Node* ftx = with_fd.attach();
  CanLoopback::Node* frx = with_fd.attach();
  fd.data[11] = 0xAB;
  ASSERT_TRUE(ftx->write(fd, 0).ok());
  ASSERT_TRUE(frx->read(got, 0).ok());
  EXPECT_TRUE(got.fd);
  EXPECT_EQ(got.size, 12);
  EXPECT_EQ(got.data[11], 0xAB);
}

TEST(CanLoopback, ErrorFramesDriveTheBusState) {
  ManualClock clock;
  CanLoopback bus(clock, true);
  CanLoopback::Node* n = bus.attach();
  bus.inject_error(error_frame(can_err::controller, can_err::controller_tx_passive));
  bus.inject_error(error_frame(can_err::bus_off));
  CanFrame got;
  ASSERT_TRUE(n->read(got, 0).ok());
  EXPECT_TRUE(got.error);
  EXPECT_EQ(n->state(), BusState::passive);
  ASSERT_TRUE(n->read(got, 0).ok());
  EXPECT_EQ(n->state(), BusState::bus_off);
  EXPECT_EQ(n->stats().bus_off, 1U);
  EXPECT_EQ(n->stats().error_frames, 2U);
  EXPECT_EQ(n->stats().received, 0U);
  bus.inject_error(error_frame(can_err::restarted));
  ASSERT_TRUE(n->read(got, 0).ok());
  EXPECT_EQ(n->state(), BusState::active);
}

TEST(CanLoopback, RealClockTimeoutAndWakeUpFromAnotherThread) {
  CanLoopback bus{kRealClock};
  CanLoopback::Node* rx = bus.attach();
  CanLoopback::Node* tx = bus.attach();
  CanFrame got;
  const std::int64_t t0 = monotonic_clock().now_ns();
  EXPECT_EQ(rx->read(got, 20 * kMs).status, IoStatus::timeout);
  EXPECT_GE(monotonic_clock().now_ns() - t0, 20 * kMs);
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    (void)tx->write(data_frame(0x701, {0x05}), 0);
  });
  const IoResult r = rx->read(got, 5000 * kMs);
  writer.join();
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(got.id, 0x701U);
  EXPECT_LT(monotonic_clock().now_ns() - t0, 4000 * kMs);  // woken, not timed out
}

TEST(CandumpLine, ParsesCanUtilsLines) {
  CanLogRecord rec;
  ASSERT_EQ(parse_candump_line("(1436509052.249713) vcan0 044#2A366C2BBA", rec), CanLogError::ok);
  EXPECT_EQ(rec.frame.t_ns, 1436509052249713000LL);
  EXPECT_STREQ(rec.interface_name.data(), "vcan0");
  EXPECT_EQ(rec.frame.id, 0x044U);
  EXPECT_FALSE(rec.frame.extended);
  ASSERT_EQ(rec.frame.size, 5);
  EXPECT_EQ(rec.frame.data[0], 0x2A);
  EXPECT_EQ(rec.frame.data[4], 0xBA);

  ASSERT_EQ(parse_candump_line("(0.000000) can0 12345678#de.ad.be.ef", rec), CanLogError::ok);
  EXPECT_TRUE(rec.frame.extended);
  EXPECT_EQ(rec.frame.id, 0x12345678U);
  EXPECT_EQ(rec.frame.size, 4);
  EXPECT_EQ(rec.frame.data[3], 0xEF);

  ASSERT_EQ(parse_candump_line("(1.000001) can1 704#R1", rec), CanLogError::ok);
  EXPECT_TRUE(rec.frame.remote);
  EXPECT_EQ(rec.frame.size, 1);
  ASSERT_EQ(parse_candump_line("(1.000001) can1 704#R", rec), CanLogError::ok);
  EXPECT_EQ(rec.frame.size, 0);

  ASSERT_EQ(parse_candump_line("(2.5) can0 123#00", rec), CanLogError::bad_timestamp);
  ASSERT_EQ(parse_candump_line("(2.500000) can0 123##3001122334455667788990011\r", rec), CanLogError::ok);
  EXPECT_TRUE(rec.frame.fd);
  EXPECT_TRUE(rec.frame.brs);
  EXPECT_TRUE(rec.frame.esi);
  EXPECT_EQ(rec.frame.size, 12);
  ASSERT_EQ(parse_candump_line("(2.500000) can0 20000044#0004000000000000", rec), CanLogError::ok);
  EXPECT_TRUE(rec.frame.error);
  EXPECT_EQ(rec.frame.id, can_err::bus_off | can_err::controller);

  struct Bad {
    std::string_view line;
    CanLogError error;
  };
  for (const Bad& b :
       {Bad{"", CanLogError::no_timestamp},
        Bad{"1.000000 can0 123#", CanLogError::no_timestamp},
        Bad{"(12345678901.000000) can0 123#", CanLogError::bad_timestamp},
        Bad{"(9436509052.249713) can0 123#", CanLogError::bad_timestamp},  // ns overflow (found by the fuzzer)
        Bad{"(1.000000)can0 123#", CanLogError::bad_timestamp},
        Bad{"(1.000000) 0123456789abcdefg 123#", CanLogError::no_interface},
        Bad{"(1.000000) can0", CanLogError::no_interface},
        Bad{std::string_view("(1.000000) ca\0n0 123#", 21), CanLogError::no_interface},
        Bad{"(1.000000) can\t0 123#", CanLogError::no_interface},
        Bad{"(1.000000) can0 12#00", CanLogError::bad_id},
        Bad{"(1.000000) can0 800#00", CanLogError::bad_id},
        Bad{"(1.000000) can0 7FFFFFFF#00", CanLogError::bad_id},
        Bad{"(1.000000) can0 123:00", CanLogError::bad_separator},
        Bad{"(1.000000) can0 123#0", CanLogError::bad_data},
        Bad{"(1.000000) can0 123#0g", CanLogError::bad_data},
        Bad{"(1.000000) can0 123#00 T", CanLogError::bad_data},
        Bad{"(1.000000) can0 123#001122334455667788", CanLogError::too_long},
        Bad{"(1.000000) can0 123##0001122334455667788", CanLogError::too_long},  // 9: no FD length
        Bad{"(1.000000) can0 123##", CanLogError::bad_flags},
        Bad{"(1.000000) can0 123#R9", CanLogError::bad_dlc},
        Bad{"(1.000000) can0 20000040#00", CanLogError::bad_data}}) {
    EXPECT_EQ(parse_candump_line(b.line, rec), b.error) << b.line;
  }
}

TEST(CandumpLine, WritesWhatCandumpWrites) {
  // The lines as can-utils' candump -l prints these frames (10-digit
  // seconds, 3 or 8 upper-case hex digits, no separators).
  CanFrame f = data_frame(0x44, {0x2A, 0x36, 0x6C, 0x2B, 0xBA});
  f.t_ns = 1436509052249713000LL;
  EXPECT_EQ(line_of(f, "vcan0"), "(1436509052.249713) vcan0 044#2A366C2BBA\n");
  f = data_frame(0xABCDE, {}, true);
  f.t_ns = 7'000'001'000;
  EXPECT_EQ(line_of(f), "(0000000007.000001) can0 000ABCDE#\n");
  f = data_frame(0x704, {});
  f.remote = true;
  f.size = 1;
  EXPECT_EQ(line_of(f), "(0000000000.000000) can0 704#R1\n");
  f = data_frame(0x123, {0xDE, 0xAD});
  f.fd = true;
  f.brs = true;
  EXPECT_EQ(line_of(f), "(0000000000.000000) can0 123##5DEAD\n");
  EXPECT_EQ(line_of(error_frame(can_err::bus_off)), "(0000000000.000000) can0 20000040#0000000000000000\n");
  EXPECT_EQ(line_of(data_frame(0x800, {})), "");  // not a frame a bus could carry
  CanLogRecord rec{data_frame(0x1, {}), {}};
  std::array<char, 8> small{};
  EXPECT_EQ(format_candump_line(rec, small), 0U);  // no interface name, and too small
}

TEST(CandumpLine, RandomFramesRoundTrip) {
  std::mt19937 rng(42);
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    const int kind = static_cast<int>(rng() % 5);
    f.extended = kind == 1;
    f.id = rng() & (f.extended ? kCanEffMask : kCanSffMask);
    if (kind == 2) {
      f.remote = true;
      f.size = static_cast<std::uint8_t>(rng() % 9);
    } else if (kind == 3) {
      static constexpr std::uint8_t kFd[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
      f.fd = true;
      f.brs = (rng() & 1) != 0;
      f.esi = (rng() & 1) != 0;
      f.size = kFd[rng() % std::size(kFd)];
    } else if (kind == 4) {
      f.error = true;
      f.id = rng() & kCanErrMask;
      f.size = 8;
    } else {
      f.size = static_cast<std::uint8_t>(rng() % 9);
    }
    if (!f.remote)
      for (std::size_t k = 0; k < f.size; ++k) f.data[k] = static_cast<std::uint8_t>(rng());
    f.t_ns = static_cast<std::int64_t>(rng() % 2'000'000'000U) * 1'000'000'000 + (rng() % 1'000'000) * 1000;
    const std::string line = line_of(f, "can3");
    ASSERT_FALSE(line.empty());
    CanLogRecord back;
    ASSERT_EQ(parse_candump_line(std::string_view(line).substr(0, line.size() - 1), back), CanLogError::ok) << line;
    const CanFrame& g = back.frame;
    ASSERT_EQ(g.id, f.id);
    ASSERT_EQ(g.extended, f.extended);
    ASSERT_EQ(g.remote, f.remote);
    ASSERT_EQ(g.error, f.error);
    ASSERT_EQ(g.fd, f.fd);
    ASSERT_EQ(g.brs, f.brs);
    ASSERT_EQ(g.esi, f.esi);
    ASSERT_EQ(g.size, f.size);
    ASSERT_EQ(g.t_ns, f.t_ns);
    if (!f.remote) {
      ASSERT_TRUE(std::equal(f.data.begin(), f.data.begin() + f.size, g.data.begin()));
    }
  }
}

TEST(CanLog, ReaderSkipsBadLinesAndFilters) {
  const std::string path = temp_path("can-log-reader");
  {
    std::ofstream out(path);
    out << "(1.000000) can0 704#7F\n"
        << "not a frame\n"
        << "\n"
        << "(1.001000) can0 584#4300100091010F00\r\n"
        << "(1.002000) can0 " << std::string(5000, 'A') << "\n"  // longer than the reader's buffer
        << "(1.003000) can0 20000040#0000000000000000\n"
        << "(1.004000) can0 185#01";  // no newline at the end
  }
  CanLogReader log;
  EXPECT_EQ(log.open("/nonexistent/can.log").status, IoStatus::unreachable);
  ASSERT_TRUE(log.open(path.c_str()).ok());
  CanFrame f;
  ASSERT_TRUE(log.read(f, 0).ok());
  EXPECT_EQ(f.id, 0x704U);
  EXPECT_EQ(f.t_ns, 1'000'000'000);
  EXPECT_STREQ(log.interface_name(), "can0");
  ASSERT_TRUE(log.read(f, 0).ok());
  EXPECT_EQ(f.id, 0x584U);
  EXPECT_EQ(log.line(), 4U);
  EXPECT_EQ(log.bad_lines(), 1U);
  ASSERT_TRUE(log.read(f, 0).ok());
  EXPECT_TRUE(f.error);
  EXPECT_EQ(log.state(), BusState::bus_off);
  EXPECT_EQ(log.bad_lines(), 2U);  // the over-long line
  ASSERT_TRUE(log.read(f, 0).ok());
  EXPECT_EQ(f.id, 0x185U);
  EXPECT_EQ(f.data[0], 0x01);
  EXPECT_EQ(log.read(f, 0).status, IoStatus::closed);
  EXPECT_EQ(log.write(f, 0).status, IoStatus::not_open);

  ASSERT_TRUE(log.open(path.c_str()).ok());
  const CanFilter heartbeat_only[] = {{0x700, 0x780, false, false}};
  ASSERT_TRUE(log.set_filters(heartbeat_only).ok());
  int frames = 0;
  while (log.read(f, 0).ok()) ++frames;
  EXPECT_EQ(frames, 2);  // the heartbeat and the error frame
  EXPECT_EQ(log.stats().filtered, 2U);
  std::remove(path.c_str());
}

TEST(CanLog, WriterThenReaderGivesTheSameFramesWithoutHeap) {
  const std::string path = temp_path("can-log-writer");
  ManualClock clock;
  clock.set_ns(1'700'000'000'123'456'000LL);
  CanLogWriter writer(clock);
  EXPECT_EQ(writer.open(path.c_str(), "has space").status, IoStatus::error);
  ASSERT_TRUE(writer.open(path.c_str(), "vcan0").ok());
  std::vector<CanFrame> frames;
  for (int i = 0; i < 300; ++i) {
    CanFrame f = data_frame(0x180 + (i % 8), {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)});
    if (i % 2 == 0) f.t_ns = 1'000'000 * (i + 1);  // stamped: kept; unstamped: the writer's clock
    frames.push_back(f);
  }
  alloc_count_start();
  for (const CanFrame& f : frames) ASSERT_TRUE(writer.write(f, 0).ok());
  EXPECT_EQ(alloc_count_stop(), 0);
  EXPECT_EQ(writer.write(data_frame(0x900, {}), 0).status, IoStatus::error);
  writer.close();

  CanLogReader reader;
  ASSERT_TRUE(reader.open(path.c_str()).ok());
  CanFrame got;
  alloc_count_start();
  std::size_t n = 0;
  std::int64_t t_bad = 0;
  while (reader.read(got, 0).ok()) {
    if (n >= frames.size() || got.id != frames[n].id || got.data[0] != frames[n].data[0]) break;
    const std::int64_t want = n % 2 == 0 ? frames[n].t_ns : clock.now_ns();
    if (got.t_ns != want) t_bad = got.t_ns;
    ++n;
  }
  EXPECT_EQ(alloc_count_stop(), 0);
  EXPECT_EQ(n, frames.size());
  EXPECT_EQ(t_bad, 0);
  EXPECT_EQ(reader.bad_lines(), 0U);
  std::remove(path.c_str());
}
