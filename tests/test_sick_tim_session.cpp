// The real driver (hal TCP + deframer + parser + session state machine)
// against the scanner emulator on loopback, through real sockets, with the
// emulator's fault injection.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "sick_tim/emulator/emulator.hpp"
#include "sidestep/drivers/sick_tim/session.hpp"
#include "sidestep/hal/alloc_counter.hpp"

using namespace sidestep::drivers::sick_tim;
namespace hal = sidestep::hal;

namespace {
// The real clock, named: every hal object takes its clock explicitly.
const sidestep::hal::Clock& kRealClock = sidestep::hal::monotonic_clock();

constexpr std::int64_t kMs = 1'000'000;
const std::string kRecording = SIDESTEP_TEST_DATA_DIR "/sick/tim781s-2021-01-25/scanner-to-host.bin";

const std::vector<Scan>& recorded() {
  static const std::vector<Scan> scans = load_recorded_scans(kRecording);
  return scans;
}

/// The driver side: a session, its link and a clock, with the config the
/// tests use (short timeouts, so faults show quickly).
struct Driver {
  hal::MonotonicClock clock;
  hal::TcpClient link{kRealClock};
  std::unique_ptr<Session> session;
  Driver(std::uint16_t port, Cola c, bool stream = true) {
    SessionConfig cfg;
    link.set_target("127.0.0.1", port);
    cfg.cola = c;
    cfg.reply_timeout_ns = 300 * kMs;
    cfg.stale_after_ns = 200 * kMs;
    cfg.reconnect_after_ns = 3000 * kMs;
    cfg.backoff_initial_ns = 20 * kMs;
    cfg.backoff_max_ns = 200 * kMs;
    cfg.stream = stream;
    session = std::make_unique<Session>(cfg, link, clock);
  }
  /// Polls until `n` scans arrived or `timeout_ms` passed; records events.
  std::vector<Event> run_until_scans(std::uint64_t n, int timeout_ms, std::vector<std::uint16_t>* counters = nullptr) {
    std::vector<Event> events;
    const auto end = clock.now_ns() + timeout_ms * kMs;
    while (session->stats().scans < n && clock.now_ns() < end) {
      const Event e = session->poll(20 * kMs);
      if (e != Event::none) events.push_back(e);
      if (e == Event::sample && counters) counters->push_back(session->scan().scan_counter);
    }
    return events;
  }
};

int count(const std::vector<Event>& ev, Event e) { return int(std::count(ev.begin(), ev.end(), e)); }

EmulatorConfig fast_recorded(double rate_hz = 150) {
  EmulatorConfig c;
  c.rate_hz = rate_hz;
  c.scans = recorded();
  c.renumber = false;
  return c;
}

}  // namespace

TEST(SickSession, RecordingHasAllScans) { ASSERT_EQ(recorded().size(), 140u); }

class SickSessionCola : public ::testing::TestWithParam<Cola> {};

TEST_P(SickSessionCola, EveryRecordedScanArrivesInOrder) {
  Emulator emu(fast_recorded(), kRealClock);
  const auto port = emu.start();
  ASSERT_NE(port, 0);
  Driver d(port, GetParam());
  std::vector<std::uint16_t> counters;
  const auto ev = d.run_until_scans(140, 20000, &counters);
  ASSERT_EQ(d.session->stats().scans, 140u);
  EXPECT_EQ(count(ev, Event::connected), 1);
  EXPECT_EQ(count(ev, Event::configured), 1);
  EXPECT_EQ(d.session->state(), State::streaming);
  // Exactly the recorded scans, in order, none missed, none malformed.
  for (std::size_t i = 0; i < counters.size(); ++i) EXPECT_EQ(counters[i], recorded()[i].scan_counter) << i;
  EXPECT_EQ(d.session->stats().scans_missed, 0u);
  EXPECT_EQ(d.session->stats().parse_errors, 0u);
  EXPECT_EQ(d.session->framing().errors(), 0u);
  EXPECT_EQ(d.session->stats().reply_timeouts, 0u);
  // The last scan's ranges are the recording's.
  const Channel* got = d.session->scan().distance();
  const Channel* want = recorded()[139].distance();
  ASSERT_TRUE(got && want);
  ASSERT_EQ(got->count, want->count);
  EXPECT_TRUE(std::equal(got->values.begin(), got->values.begin() + got->count, want->values.begin()));
  d.session->stop();
  emu.stop();
  // The start-up sequence as the emulator saw it, then the stop.
  const auto req = emu.requests();
  const std::vector<std::string> want_req = {"sMN SetAccessMode", "sWN EIHstCola",   "sMN LMCstartmeas",
                                             "sMN Run",           "sEN LMDscandata", "sEN LMDscandata"};
  EXPECT_EQ(req, want_req);
}

INSTANTIATE_TEST_SUITE_P(BothEncodings, SickSessionCola, ::testing::Values(Cola::a, Cola::b),
                         [](const auto& i) { return i.param == Cola::a ? std::string("A") : std::string("B"); });

TEST(SickSession, ReconnectsAfterADrop) {
  auto cfg = fast_recorded();
  cfg.faults.drop_after_scans = 20;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  const auto ev = d.run_until_scans(60, 20000);
  EXPECT_EQ(d.session->stats().scans, 60u);
  EXPECT_EQ(count(ev, Event::disconnected), 1);
  EXPECT_EQ(count(ev, Event::connected), 2);
  EXPECT_EQ(count(ev, Event::configured), 2);
  EXPECT_EQ(d.session->stats().connects, 2u);
  EXPECT_EQ(emu.connections.load(), 2);
  EXPECT_STREQ(d.session->last_error(), "the scanner closed the connection");
}

TEST(SickSession, StallGivesStaleWithinABoundedTime) {
  auto cfg = fast_recorded(15);  // the real rate
  cfg.faults.stall_after_scans = 5;
  cfg.faults.stall_s = 1.0;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  (void)d.run_until_scans(5, 5000);
  ASSERT_EQ(d.session->stats().scans, 5u);
  const auto last = d.session->last_scan_ns();
  // Poll until the stale event.
  std::int64_t stale_at = -1;
  while (d.clock.now_ns() - last < 1000 * kMs) {
    const Event e = d.session->poll(10 * kMs);
    if (e == Event::stale) {
      stale_at = d.clock.now_ns();
      break;
    }
    ASSERT_NE(e, Event::sample) << "a scan during the stall";
  }
  ASSERT_GT(stale_at, 0) << "no stale event during a 1 s stall";
  EXPECT_TRUE(d.session->stale(d.clock.now_ns()));
  const double after_ms = double(stale_at - last) / 1e6;
  RecordProperty("stale_after_ms", std::to_string(after_ms));
  EXPECT_GE(after_ms, 200.0);  // not before stale_after
  EXPECT_LT(after_ms, 300.0);  // and within stale_after + 100 ms
  // The stream resumes; the flag clears with the next scan.
  (void)d.run_until_scans(8, 5000);
  EXPECT_EQ(d.session->stats().scans, 8u);
  EXPECT_FALSE(d.session->stale(d.clock.now_ns()));
  EXPECT_EQ(d.session->stats().stale_events, 1u);
  EXPECT_EQ(d.session->stats().connects, 1u);  // a stall under reconnect_after keeps the link
}

TEST(SickSession, LongStallReconnects) {
  auto cfg = fast_recorded(50);
  cfg.faults.stall_after_scans = 3;
  cfg.faults.stall_s = 60;  // longer than the test; the driver must give up on this connection
  Emulator emu(cfg, kRealClock);
  hal::MonotonicClock clock;
  hal::TcpClient link{kRealClock};
  SessionConfig sc;
  link.set_target("127.0.0.1", emu.start());
  sc.stale_after_ns = 100 * kMs;
  sc.reconnect_after_ns = 400 * kMs;
  sc.backoff_initial_ns = 20 * kMs;
  auto s = std::make_unique<Session>(sc, link, clock);
  const auto end = clock.now_ns() + 5000 * kMs;
  while (s->stats().stall_reconnects == 0 && clock.now_ns() < end) (void)s->poll(20 * kMs);
  EXPECT_EQ(s->stats().stall_reconnects, 1u);
  EXPECT_EQ(s->stats().stale_events, 1u);
  // Reconnected, and the emulator streams again on the new connection.
  while (s->stats().scans < 6 && clock.now_ns() < end) (void)s->poll(20 * kMs);
  EXPECT_GE(s->stats().scans, 6u);
  EXPECT_EQ(s->stats().connects, 2u);
  emu.stop();
}

TEST(SickSession, CorruptionIsCountedAndSurvivedB) {
  auto cfg = fast_recorded();
  cfg.faults.corrupt_every = 5;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  (void)d.run_until_scans(80, 20000);
  EXPECT_EQ(d.session->stats().scans, 80u);
  const auto corrupted = d.session->framing().checksum_errors;
  EXPECT_GE(corrupted, 19u);                              // 100 sent, every fifth bad
  EXPECT_EQ(d.session->stats().scans_missed, corrupted);  // each one is a gap in the scan counter
  RecordProperty("checksum_errors", std::to_string(corrupted));
  RecordProperty("corrupted_sent", std::to_string(emu.corrupted_sent.load()));
  EXPECT_EQ(d.session->stats().parse_errors, 0u);
}

TEST(SickSession, CorruptionIsCountedAndSurvivedA) {
  auto cfg = fast_recorded();
  cfg.faults.corrupt_every = 4;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::a);
  (void)d.run_until_scans(60, 20000);
  EXPECT_EQ(d.session->stats().scans, 60u);
  // CoLa A has no checksum: the damaged token is found by the parser.
  EXPECT_GE(d.session->stats().parse_errors, 14u);
  EXPECT_EQ(d.session->last_parse_error(), ParseError::bad_token);
  EXPECT_EQ(d.session->stats().scans_missed, d.session->stats().parse_errors);
}

TEST(SickSession, SplitFramesAndGarbage) {
  auto cfg = fast_recorded(100);
  cfg.faults.split_chunk = 97;
  cfg.faults.garbage_every = 3;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  (void)d.run_until_scans(30, 20000);
  EXPECT_EQ(d.session->stats().scans, 30u);
  EXPECT_EQ(d.session->stats().scans_missed, 0u);
  EXPECT_GE(d.session->framing().garbage_bytes, 7u * 9);
}

TEST(SickSession, UnansweredRequestTimesOutAndStreamingStillWorks) {
  auto cfg = fast_recorded();
  cfg.faults.ignore = {"LMCstartmeas", "LMDscandata"};
  cfg.faults.stream_on_connect = true;  // the scanner streams anyway
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  // Scans flow while the start-up requests time out one after the other.
  auto ev = d.run_until_scans(20, 20000);
  EXPECT_EQ(d.session->stats().scans, 20u);
  EXPECT_EQ(count(ev, Event::configured), 0);
  const auto more = d.run_until_scans(150, 20000);
  ev.insert(ev.end(), more.begin(), more.end());
  EXPECT_EQ(count(ev, Event::reply_timeout), 2);
  EXPECT_EQ(count(ev, Event::configured), 1);
  EXPECT_EQ(d.session->stats().scans, 150u);
  EXPECT_EQ(d.session->stats().reply_timeouts, 2u);
  EXPECT_EQ(d.session->state(), State::streaming);
}

TEST(SickSession, RejectedLoginIsReportedAndRetried) {
  auto cfg = fast_recorded();
  cfg.faults.reject_login = true;
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  std::vector<Event> ev;
  const auto end = d.clock.now_ns() + 2000 * kMs;
  while (count(ev, Event::rejected) < 2 && d.clock.now_ns() < end) {
    const Event e = d.session->poll(20 * kMs);
    if (e != Event::none) ev.push_back(e);
  }
  EXPECT_EQ(count(ev, Event::rejected), 2);
  EXPECT_EQ(d.session->stats().scans, 0u);
  EXPECT_NE(std::string(d.session->last_error()).find("SetAccessMode"), std::string::npos);
  EXPECT_TRUE(d.session->stale(d.clock.now_ns()));
}

TEST(SickSession, NobodyListeningBacksOff) {
  std::uint16_t port;
  {
    hal::TcpListener l{kRealClock};
    ASSERT_TRUE(l.listen("127.0.0.1", 0).ok());
    port = l.port();
  }
  Driver d(port, Cola::b);
  std::vector<std::int64_t> attempts;
  const auto end = d.clock.now_ns() + 700 * kMs;
  while (d.clock.now_ns() < end) {
    if (d.session->poll(50 * kMs) == Event::connect_failed) attempts.push_back(d.clock.now_ns());
  }
  // Attempts at about 0, 20, 60, 140, 300, 500 ms: the gaps grow to the bound.
  ASSERT_GE(attempts.size(), 4u);
  ASSERT_LE(attempts.size(), 8u);
  for (std::size_t i = 2; i < attempts.size(); ++i) {
    EXPECT_GE(attempts[i] - attempts[i - 1], (attempts[i - 1] - attempts[i - 2]) * 9 / 10 - 2 * kMs);
  }
  EXPECT_EQ(d.session->last_io().status, hal::IoStatus::refused);
  EXPECT_EQ(d.session->stats().connects, 0u);
}

TEST(SickSession, PolledScans) {
  auto cfg = fast_recorded();
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::a, /*stream=*/false);
  const auto end = d.clock.now_ns() + 3000 * kMs;
  while (d.session->state() != State::streaming && d.clock.now_ns() < end) (void)d.session->poll(20 * kMs);
  ASSERT_EQ(d.session->state(), State::streaming);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(d.session->request_scan());
    Event e = Event::none;
    while (e != Event::sample && d.clock.now_ns() < end) e = d.session->poll(20 * kMs);
    ASSERT_EQ(e, Event::sample);
    EXPECT_TRUE(d.session->scan().polled);
  }
  EXPECT_EQ(d.session->stats().scans, 3u);
  emu.stop();
  const auto req = emu.requests();
  EXPECT_EQ(std::count(req.begin(), req.end(), std::string("sRN LMDscandata")), 3);
  EXPECT_EQ(std::count(req.begin(), req.end(), std::string("sEN LMDscandata")), 0);
}

TEST(SickSession, StreamingAllocatesNothing) {
  auto cfg = fast_recorded(200);
  Emulator emu(cfg, kRealClock);
  Driver d(emu.start(), Cola::b);
  (void)d.run_until_scans(5, 5000);
  ASSERT_EQ(d.session->state(), State::streaming);
  // The driver thread from here on: poll, read, deframe, parse, counters.
  const auto end = d.clock.now_ns() + 5000 * kMs;
  sidestep::hal::alloc_count_start();
  while (d.session->stats().scans < 40 && d.clock.now_ns() < end) (void)d.session->poll(20 * kMs);
  const auto n = sidestep::hal::alloc_count_stop();
  EXPECT_EQ(d.session->stats().scans, 40u);
  EXPECT_EQ(n, 0);
}

TEST(SickSession, EmulatorRepliesMatchTheRealScanner) {
  // The replies a real TiM781S sent (the recording) to requests the
  // emulator answers, compared byte for byte.
  std::ifstream f(kRecording, std::ios::binary);
  const std::vector<std::uint8_t> all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<std::vector<std::uint8_t>> recorded_replies;
  for (std::size_t i = 0; i + 8 < all.size() && recorded_replies.size() < 80;) {
    const std::uint32_t len = (std::uint32_t(all[i + 4]) << 24) | (std::uint32_t(all[i + 5]) << 16) |
                              (std::uint32_t(all[i + 6]) << 8) | all[i + 7];
    recorded_replies.emplace_back(all.begin() + long(i), all.begin() + long(i + 9 + len));
    i += 9 + len;
  }
  auto recorded_reply = [&](const std::string& head) -> std::vector<std::uint8_t> {
    for (const auto& r : recorded_replies) {
      if (std::string(r.begin() + 8, r.begin() + 8 + long(std::min(head.size(), r.size() - 9))) == head) return r;
    }
    return {};
  };
  EmulatorConfig cfg = fast_recorded();
  Emulator emu(cfg, kRealClock);
  hal::TcpClient c{kRealClock};
  ASSERT_TRUE(c.connect("127.0.0.1", emu.start(), 1000 * kMs).ok());
  struct Case {
    const char* request;
    std::vector<Arg> args;
    const char* reply_head;
  };
  const std::vector<Case> cases = {{"sWN EIHstCola", {{1, 1}}, "sWA EIHstCola"},
                                   {"sRN SCdevicestate", {}, "sRA SCdevicestate"},
                                   {"sMN LMCstartmeas", {}, "sAN LMCstartmeas"},
                                   {"sMN Run", {}, "sAN Run"},
                                   {"sEN LMDscandata", {{1, 1}}, "sEA LMDscandata"}};
  auto d = std::make_unique<Deframer>(Cola::b);
  int compared = 0;
  for (const auto& k : cases) {
    const auto want = recorded_reply(k.reply_head);
    ASSERT_FALSE(want.empty()) << k.reply_head << " is not in the recording";
    std::vector<std::uint8_t> req(64);
    req.resize(encode_command(Cola::b, k.request, k.args, req));
    ASSERT_TRUE(c.write_all(req, 100 * kMs).ok());
    // Read until the reply (scans may follow the last one).
    std::span<const std::uint8_t> p;
    bool got = false;
    const auto end = hal::MonotonicClock{}.now_ns() + 1000 * kMs;
    std::uint8_t buf[4096];
    while (!got && hal::MonotonicClock{}.now_ns() < end) {
      const auto r = c.read_some(buf, 50 * kMs);
      if (!r.ok()) continue;
      (void)d->push(std::span<const std::uint8_t>(buf, r.bytes));
      while (d->next(p)) {
        if (std::string(p.begin(), p.begin() + long(std::min(p.size(), std::strlen(k.reply_head)))) == k.reply_head) {
          std::vector<std::uint8_t> framed(p.size() + 9);
          framed.resize(frame_payload(Cola::b, p, framed));
          EXPECT_EQ(framed, want) << k.reply_head;
          got = true;
          ++compared;
          break;
        }
      }
    }
    EXPECT_TRUE(got) << "no reply to " << k.request;
  }
  EXPECT_EQ(compared, 5);
  emu.stop();
}

namespace {

/// Polls without blocking (the session's clock is a ManualClock) until `done`
/// or a wall-clock guard of 3 s; returns the events seen.
template <typename F>
std::vector<Event> pump(Session& s, F done) {
  std::vector<Event> events;
  const hal::MonotonicClock wall;
  const std::int64_t end = wall.now_ns() + 3000 * kMs;
  while (!done() && wall.now_ns() < end) {
    const Event e = s.poll(0);
    if (e != Event::none)
      events.push_back(e);
    else
      std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return events;
}

}  // namespace

TEST(SickSession, EveryDeadlineIsOnTheInjectedClock) {
  // The session runs on a ManualClock: the stale and reconnect deadlines are
  // the real defaults (250 ms, 2 s), met to the nanosecond of that clock,
  // whatever the wall clock does. The link's own I/O waits are real.
  EmulatorConfig ec = fast_recorded();
  ec.manual = true;
  Emulator emu(ec, kRealClock);
  hal::ManualClock clock;
  clock.set_ns(1'000'000'000);
  hal::TcpClient link{kRealClock};
  link.set_target("127.0.0.1", emu.start());
  SessionConfig sc;  // defaults: stale after 250 ms, reconnect after 2 s, reply timeout 1 s
  Session s(sc, link, clock);
  (void)pump(s, [&] { return s.state() == State::streaming; });
  ASSERT_EQ(s.state(), State::streaming);
  ASSERT_TRUE(emu.wait_streaming(2.0));
  // A scan at t = 1 s.
  ASSERT_TRUE(emu.publish(recorded()[0]));
  (void)pump(s, [&] { return s.stats().scans == 1; });
  ASSERT_EQ(s.stats().scans, 1u);
  EXPECT_EQ(s.last_scan_ns(), 1'000'000'000);
  EXPECT_FALSE(s.stale(clock.now_ns()));
  // 250 ms later to the nanosecond: not yet stale; one more nanosecond: stale.
  clock.set_ns(1'250'000'000);
  EXPECT_EQ(s.poll(100 * kMs), Event::none);
  EXPECT_FALSE(s.stale(clock.now_ns()));
  clock.advance_ns(1);
  EXPECT_EQ(s.poll(100 * kMs), Event::stale);
  EXPECT_TRUE(s.stale(clock.now_ns()));
  // 2 s after the scan: still on this connection; one nanosecond more: it
  // gives up on the stalled link, and reconnects when the back-off allows.
  clock.set_ns(3'000'000'000);
  EXPECT_EQ(s.poll(0), Event::none);
  EXPECT_EQ(s.stats().stall_reconnects, 0u);
  clock.advance_ns(1);
  EXPECT_EQ(s.poll(0), Event::disconnected);
  EXPECT_EQ(s.stats().stall_reconnects, 1u);
  EXPECT_EQ(s.poll(0), Event::none) << "the back-off (100 ms) has not passed on the session's clock";
  clock.advance_ns(100 * kMs);
  const auto events = pump(s, [&] { return s.state() == State::streaming; });
  EXPECT_EQ(s.state(), State::streaming);
  EXPECT_EQ(count(events, Event::connected), 1);
  EXPECT_EQ(s.stats().connects, 2u);
  emu.stop();
}

// The emulator on an injected clock, stepped by poll() in the test's own
// thread: the driver and the scanner share one manual clock, so the scan
// rate, the stall and the stale limit are exact in that clock's time (no
// thread, no sleep decides the outcome).
TEST(SickSession, LockstepOnOneManualClockScanRateAndStallAreExact) {
  hal::ManualClock clock;
  EmulatorConfig ec = fast_recorded(15);  // the real rate: one scan every 66.67 ms
  ec.faults.stall_after_scans = 10;
  ec.faults.stall_s = 1.0;
  Emulator emu(ec, clock);
  const std::uint16_t port = emu.listen();
  ASSERT_NE(port, 0);
  hal::TcpClient link{clock};
  link.set_target("127.0.0.1", port);
  SessionConfig sc;
  sc.stale_after_ns = 200 * kMs;
  Session session(sc, link, clock);
  std::vector<Event> events;
  std::vector<std::int64_t> scan_times;
  std::int64_t stale_at = -1;
  // 1 ms steps: the emulator, then the driver, each without waiting (a
  // manual clock never blocks); a few spins per step let the loopback
  // socket carry the bytes.
  for (int ms = 0; ms < 2500; ++ms) {
    for (int spin = 0; spin < 4; ++spin) {
      emu.poll(0);
      for (Event e = session.poll(0); e != Event::none; e = session.poll(0)) {
        events.push_back(e);
        if (e == Event::sample) scan_times.push_back(clock.now_ns());
        if (e == Event::stale) stale_at = clock.now_ns();
      }
    }
    clock.advance_ns(kMs);
  }
  session.stop();
  ASSERT_EQ(count(events, Event::configured), 1);
  // Ten scans at 15 Hz, the stall of 1 s, then the stream again.
  ASSERT_GT(scan_times.size(), 20u);
  for (std::size_t i = 1; i < 10; ++i) {
    const std::int64_t gap = scan_times[i] - scan_times[i - 1];
    EXPECT_GE(gap, 66 * kMs) << i;  // the emulator's period, in the manual clock's time
    EXPECT_LE(gap, 68 * kMs) << i;
  }
  const std::int64_t stall_gap = scan_times[10] - scan_times[9];
  EXPECT_GE(stall_gap, 1000 * kMs);
  EXPECT_LE(stall_gap, 1070 * kMs);
  // The stale event came once, 200 ms (+ one step) after the tenth scan.
  EXPECT_EQ(count(events, Event::stale), 1);
  EXPECT_GT(stale_at - scan_times[9], 200 * kMs);
  EXPECT_LE(stale_at - scan_times[9], 202 * kMs);
  EXPECT_EQ(count(events, Event::disconnected), 0);  // a stall below reconnect_after is not a drop
  EXPECT_EQ(session.stats().scans_missed, 0u);
}
