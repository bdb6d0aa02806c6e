// hal's real-time pieces: the SPSC ring, the latest-value mailbox and the
// periodic loop. The stress tests hand over SIDESTEP_STRESS_HANDOVERS
// records between two threads and check an invariant on every one; the
// same file is built with ThreadSanitizer (test_hal_rt_tsan), whose verdict
// on the handovers is the memory-order check.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "sidestep/hal/clock.hpp"
#include "sidestep/hal/mailbox.hpp"
#include "sidestep/hal/periodic_loop.hpp"
#include "sidestep/hal/spsc_ring.hpp"
#include "sidestep/hal/udp.hpp"

#ifndef SIDESTEP_STRESS_HANDOVERS
#define SIDESTEP_STRESS_HANDOVERS 10000000
#endif

namespace {

using namespace sidestep::hal;
constexpr std::uint64_t kHandovers = SIDESTEP_STRESS_HANDOVERS;

// A record whose every word follows from its sequence number: a torn or
// stale copy shows as a word that does not.
struct Record {
  std::uint64_t seq = 0;
  std::array<std::uint64_t, 7> words{};
  void fill(std::uint64_t s) noexcept {
    seq = s;
    for (std::size_t i = 0; i < words.size(); ++i) words[i] = s * 0x9E3779B97F4A7C15ULL + i;
  }
  [[nodiscard]] bool consistent() const noexcept {
    for (std::size_t i = 0; i < words.size(); ++i) {
      if (words[i] != seq * 0x9E3779B97F4A7C15ULL + i) return false;
    }
    return true;
  }
};

// --- SpscRing ---------------------------------------------------------------

TEST(SpscRing, FifoAndFullIsRefusedAndCounted) {
  SpscRing<int, 4> r;
  int out = -1;
  EXPECT_FALSE(r.pop(out));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(r.push(i));
  EXPECT_FALSE(r.push(99));
  EXPECT_FALSE(r.push(100));
  EXPECT_EQ(r.dropped(), 2u);
  EXPECT_EQ(r.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(r.pop(out));
    EXPECT_EQ(out, i);
  }
  EXPECT_FALSE(r.pop(out));
  EXPECT_EQ(r.pushed(), 4u);
  EXPECT_EQ(r.popped(), 4u);
}

TEST(SpscRing, WrapsAroundManyTimes) {
  SpscRing<std::uint64_t, 3> r;
  std::uint64_t next_in = 0, next_out = 0, out = 0;
  for (int round = 0; round < 10000; ++round) {
    const int n = 1 + round % 3;
    for (int i = 0; i < n; ++i) ASSERT_TRUE(r.push(next_in++));
    for (int i = 0; i < n; ++i) {
      ASSERT_TRUE(r.pop(out));
      ASSERT_EQ(out, next_out++);
    }
  }
  EXPECT_EQ(r.dropped(), 0u);
}

// The producer retries a refused push: every record arrives, once, in order,
// whole.
TEST(SpscRing, StressLosslessHandoverKeepsOrderAndContent) {
  auto ring = std::make_unique<SpscRing<Record, 1024>>();
  std::uint64_t refused = 0;
  std::thread producer([&] {
    Record rec;
    for (std::uint64_t s = 0; s < kHandovers; ++s) {
      rec.fill(s);
      while (!ring->push(rec)) {
        ++refused;
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0, bad = 0;
  Record got;
  while (expected < kHandovers) {
    if (!ring->pop(got)) {
      std::this_thread::yield();
      continue;
    }
    if (got.seq != expected || !got.consistent()) ++bad;
    expected = got.seq + 1;
  }
  producer.join();
  std::printf("ring: %llu records handed over in order, %llu pushes refused while full (retried), %llu bad\n",
              static_cast<unsigned long long>(kHandovers), static_cast<unsigned long long>(refused),
              static_cast<unsigned long long>(bad));
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(ring->dropped(), refused);
  EXPECT_EQ(ring->popped(), kHandovers);
}

// The producer never waits (the RT thread's use): what is not delivered is
// counted, and what is delivered is whole and in order.
TEST(SpscRing, StressLossyHandoverCountsEveryRecord) {
  auto ring = std::make_unique<SpscRing<Record, 64>>();
  std::atomic<bool> done{false};
  std::thread producer([&] {
    Record rec;
    for (std::uint64_t s = 0; s < kHandovers; ++s) {
      rec.fill(s);
      (void)ring->push(rec);
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t received = 0, bad = 0, last = 0;
  bool any = false;
  Record got;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    while (ring->pop(got)) {
      if (!got.consistent() || (any && got.seq <= last)) ++bad;
      last = got.seq;
      any = true;
      ++received;
    }
    if (finished) break;
  }
  producer.join();
  std::printf("ring, lossy: %llu received + %llu dropped of %llu, %llu bad\n",
              static_cast<unsigned long long>(received), static_cast<unsigned long long>(ring->dropped()),
              static_cast<unsigned long long>(kHandovers), static_cast<unsigned long long>(bad));
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(received + ring->dropped(), kHandovers);
}

// --- Mailbox ----------------------------------------------------------------

TEST(Mailbox, EmptyFreshSameAndNewestWins) {
  Mailbox<Record> m;
  EXPECT_EQ(m.take(), MailboxTake::empty);
  EXPECT_EQ(m.front_sequence(), 0u);
  Record r;
  for (std::uint64_t s = 10; s < 13; ++s) {
    r.fill(s);
    m.publish(r);
  }
  EXPECT_EQ(m.take(), MailboxTake::fresh);
  EXPECT_EQ(m.front().seq, 12u);  // the newest of three
  EXPECT_EQ(m.front_sequence(), 3u);
  EXPECT_EQ(m.take(), MailboxTake::same);
  EXPECT_EQ(m.front().seq, 12u);
  m.back().fill(20);  // in place
  m.publish();
  EXPECT_EQ(m.take(), MailboxTake::fresh);
  EXPECT_EQ(m.front().seq, 20u);
  EXPECT_TRUE(m.front().consistent());
  EXPECT_EQ(m.published(), 4u);
  EXPECT_EQ(m.taken(), 2u);
}

// The writer never waits and the reader never retries: every value the
// reader sees is whole, never older than the one before, and the last one
// published is the last one seen.
TEST(Mailbox, StressNeverTornNeverOlder) {
  auto box = std::make_unique<Mailbox<Record>>();
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t s = 1; s <= kHandovers; ++s) {
      box->back().fill(s);
      box->publish();
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t fresh = 0, bad = 0, last = 0;
  for (;;) {
    // Once `done` is seen, a take that finds nothing fresh has seen the last value.
    const bool finished = done.load(std::memory_order_acquire);
    if (box->take() == MailboxTake::fresh) {
      const Record& r = box->front();
      if (!r.consistent() || r.seq <= last || r.seq != box->front_sequence()) ++bad;
      last = r.seq;
      ++fresh;
    } else if (finished) {
      break;
    }
  }
  writer.join();
  std::printf("mailbox: %llu published, %llu fresh takes, %llu bad, last seen %llu\n",
              static_cast<unsigned long long>(kHandovers), static_cast<unsigned long long>(fresh),
              static_cast<unsigned long long>(bad), static_cast<unsigned long long>(last));
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(last, kHandovers);
  EXPECT_GT(fresh, 1u);
}

#ifdef SIDESTEP_TSAN
// The negative control for the ThreadSanitizer build: the same handover
// with the publication relaxed (no release/acquire pair) is reported, so
// the sanitizer's silence on the ring and the mailbox above means
// something. Runs in a child process (a death test) that TSan ends.
void relaxed_handover() {
  static std::array<std::uint64_t, 8> payload{};
  static std::atomic<bool> ready{false};
  std::thread writer([] {
    for (auto& w : payload) w = 42;
    ready.store(true, std::memory_order_relaxed);
  });
  std::uint64_t sum = 0;
  while (!ready.load(std::memory_order_relaxed)) {
  }
  for (const auto w : payload) sum += w;
  writer.join();
  std::printf("sum %llu\n", static_cast<unsigned long long>(sum));
  std::exit(0);
}

TEST(TsanControl, ARelaxedPublicationIsReported) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  setenv("TSAN_OPTIONS", "halt_on_error=1:exitcode=66", 1);
  EXPECT_EXIT(relaxed_handover(), testing::ExitedWithCode(66), "data race");
}
#endif

// --- PeriodicLoop -----------------------------------------------------------

// A clock whose sleep moves its time to the deadline plus a wake-up latency
// the test sets (the work between waits is `work()`).
class SteppingClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return t_; }
  void sleep_until_ns(std::int64_t deadline) const noexcept override {
    if (t_ < deadline) t_ = deadline + latency_;
  }
  void work(std::int64_t dt) noexcept { t_ += dt; }
  void set_latency(std::int64_t l) noexcept { latency_ = l; }

 private:
  mutable std::int64_t t_ = 5'000;
  std::int64_t latency_ = 0;
};

TEST(PeriodicLoop, RefusesABadConfigurationAndAnUnstartedWait) {
  SteppingClock clock;
  PeriodicLoop bad(clock, LoopConfig{0, 0});
  EXPECT_FALSE(bad.start(0));
  EXPECT_EQ(bad.wait().status, TickStatus::error);
  PeriodicLoop not_started(clock, LoopConfig{});
  EXPECT_EQ(not_started.wait().status, TickStatus::error);
  EXPECT_FALSE(not_started.watchdog_expired(1'000'000'000));
}

TEST(PeriodicLoop, AbsoluteDeadlinesDoNotDriftWithLateWakeUps) {
  SteppingClock clock;
  const LoopConfig cfg{1'000'000, 300'000};
  PeriodicLoop loop(clock, cfg);
  ASSERT_TRUE(loop.start(clock.now_ns()));
  const std::int64_t t0 = clock.now_ns();
  for (int k = 1; k <= 100; ++k) {
    clock.set_latency(k % 7 == 0 ? 250'000 : 20'000);
    const Tick t = loop.wait();
    ASSERT_EQ(t.status, TickStatus::on_time) << k;
    ASSERT_EQ(t.deadline_ns, t0 + k * cfg.period_ns) << "the grid moved at cycle " << k;
    ASSERT_EQ(t.lateness_ns, k % 7 == 0 ? 250'000 : 20'000);
    clock.work(400'000);
  }
  EXPECT_EQ(loop.stats().cycles, 100u);
  EXPECT_EQ(loop.stats().overruns, 0u);
  EXPECT_EQ(loop.stats().max_lateness_ns, 250'000);
}

TEST(PeriodicLoop, WatchdogTripsOnALateWakeUp) {
  SteppingClock clock;
  PeriodicLoop loop(clock, LoopConfig{1'000'000, 300'000});
  ASSERT_TRUE(loop.start(clock.now_ns()));
  clock.set_latency(300'000);
  EXPECT_EQ(loop.wait().status, TickStatus::on_time);  // at the limit: not beyond
  clock.set_latency(300'001);
  const Tick t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::watchdog);
  EXPECT_EQ(loop.stats().watchdog_trips, 1u);
}

TEST(PeriodicLoop, AnOverrunSkipsWholePeriodsAndStaysOnTheGrid) {
  SteppingClock clock;
  const std::int64_t p = 1'000'000;
  PeriodicLoop loop(clock, LoopConfig{p, 300'000});
  ASSERT_TRUE(loop.start(0));
  clock.work(-clock.now_ns());  // t = 0
  ASSERT_EQ(loop.wait().deadline_ns, p);
  clock.work(3'500'000);  // the cycle's work took 3.5 periods: now 4.5 ms
  Tick t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::overrun);
  EXPECT_EQ(t.skipped, 2u);         // the deadlines at 2 and 3 ms passed with no cycle
  EXPECT_EQ(t.deadline_ns, 4 * p);  // this cycle is the one due at 4 ms
  EXPECT_EQ(t.lateness_ns, 500'000);
  t = loop.wait();  // and the next is back on the grid
  EXPECT_EQ(t.status, TickStatus::on_time);
  EXPECT_EQ(t.deadline_ns, 5 * p);
  clock.work(p + 100'000);  // past the next deadline but not the one after
  t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::overrun);
  EXPECT_EQ(t.skipped, 0u);
  EXPECT_EQ(t.deadline_ns, 6 * p);
  EXPECT_EQ(loop.stats().overruns, 2u);
  EXPECT_EQ(loop.stats().skipped_periods, 2u);
}

// A host-clocked link's wait: it handles its replies until the deadline
// instead of sleeping (the KST session); here it records the deadlines.
class RecordingWait final : public DeadlineWait {
 public:
  explicit RecordingWait(SteppingClock& c) : clock_(c) {}
  void wait_until(std::int64_t deadline_ns) noexcept override {
    deadlines.push_back(deadline_ns);
    clock_.work(deadline_ns - clock_.now_ns() + 10'000);  // "handled replies" until just past it
  }
  std::vector<std::int64_t> deadlines;

 private:
  SteppingClock& clock_;
};

TEST(PeriodicLoop, ATimerLoopWaitsThroughItsOwnersWaitOnTheSameGrid) {
  SteppingClock clock;
  RecordingWait wait(clock);
  const std::int64_t p = 40'000'000;
  PeriodicLoop loop(clock, LoopConfig{p, p}, wait);
  ASSERT_TRUE(loop.start(0));
  clock.work(-clock.now_ns());
  for (int k = 1; k <= 3; ++k) {
    ASSERT_EQ(loop.next_deadline_ns(), k * p);
    const Tick t = loop.wait();
    EXPECT_EQ(t.status, TickStatus::on_time);
    EXPECT_EQ(t.deadline_ns, k * p);
    EXPECT_EQ(t.lateness_ns, 10'000);
  }
  EXPECT_EQ(wait.deadlines, (std::vector<std::int64_t>{p, 2 * p, 3 * p}));
  // An overrun does not wait: the owner's wait is not called.
  clock.work(2 * p);
  EXPECT_EQ(loop.wait().status, TickStatus::overrun);
  EXPECT_EQ(wait.deadlines.size(), 3u);
}

// A source the test drives: each wait either "arrives" after a delay or
// times out at the deadline.
class ScriptedSource final : public CycleSource {
 public:
  explicit ScriptedSource(SteppingClock& c) : clock_(c) {}
  std::vector<std::int64_t> delays;  // negative: silence until the deadline
  std::size_t next = 0;
  std::int64_t last_deadline = 0;
  [[nodiscard]] CycleEvent wait_cycle(std::int64_t deadline_ns) noexcept override {
    last_deadline = deadline_ns;
    const std::int64_t d = next < delays.size() ? delays[next++] : -1;
    if (d < 0 || clock_.now_ns() + d > deadline_ns) {
      clock_.work(deadline_ns - clock_.now_ns());
      return CycleEvent::timeout;
    }
    clock_.work(d);
    return CycleEvent::arrived;
  }

 private:
  SteppingClock& clock_;
};

TEST(PeriodicLoop, TheSourceClocksTheCycleAndSilenceIsATimeout) {
  SteppingClock clock;
  ScriptedSource src(clock);
  const std::int64_t p = 1'000'000, w = 500'000;
  src.delays = {1'000'000, 1'000'000, 1'200'000, -1, 800'000};
  PeriodicLoop loop(clock, LoopConfig{p, w}, src);
  EXPECT_FALSE(loop.host_clocked());
  const std::int64_t t0 = clock.now_ns();
  ASSERT_TRUE(loop.start(t0));
  Tick t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::on_time);
  EXPECT_EQ(src.last_deadline, t0 + p + w);
  EXPECT_EQ(t.woke_ns, t0 + p);
  t = loop.wait();
  EXPECT_EQ(t.interval_ns, p);
  t = loop.wait();
  EXPECT_EQ(t.lateness_ns, 200'000);  // the robot's datagram 0.2 ms late: within the watchdog
  EXPECT_EQ(t.status, TickStatus::on_time);
  t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::timeout);
  EXPECT_EQ(t.cycle, 3u);  // a timeout is not a cycle
  EXPECT_EQ(clock.now_ns(), t0 + 3'200'000 + p + w);
  t = loop.wait();  // the source speaks again
  EXPECT_EQ(t.status, TickStatus::on_time);
  EXPECT_EQ(t.cycle, 4u);
  EXPECT_EQ(loop.stats().timeouts, 1u);
  EXPECT_EQ(loop.stats().cycles, 4u);
}

TEST(PeriodicLoop, WorkLongerThanTheSourcePeriodIsAnOverrun) {
  SteppingClock clock;
  ScriptedSource src(clock);
  src.delays = {1'000'000, 0};
  PeriodicLoop loop(clock, LoopConfig{1'000'000, 500'000}, src);
  ASSERT_TRUE(loop.start(clock.now_ns()));
  ASSERT_EQ(loop.wait().status, TickStatus::on_time);
  clock.work(1'300'000);  // the datagram for the next cycle was already waiting
  const Tick t = loop.wait();
  EXPECT_EQ(t.status, TickStatus::overrun);
  EXPECT_EQ(loop.stats().overruns, 1u);
}

// On the real clock, in real time: the host-clocked loop's wake-ups, and a
// watcher thread that sees the loop's thread stop.
TEST(PeriodicLoop, RealClockAndAWatcherThread) {
  const MonotonicClock clock;
  PeriodicLoop loop(clock, LoopConfig{2'000'000, 50'000'000});
  ASSERT_TRUE(loop.start(clock.now_ns()));
  std::int64_t previous = 0;
  for (int k = 0; k < 20; ++k) {
    const Tick t = loop.wait();
    ASSERT_NE(t.status, TickStatus::error);
    EXPECT_GE(t.woke_ns, t.deadline_ns);  // never early
    if (previous != 0) {
      EXPECT_EQ(t.deadline_ns - previous, 2'000'000 * static_cast<std::int64_t>(1 + t.skipped));
    }
    previous = t.deadline_ns;
  }
  EXPECT_FALSE(loop.watchdog_expired(clock.now_ns()));
  std::atomic<bool> seen{false};
  std::thread watcher([&] {
    const std::int64_t until = clock.now_ns() + 2'000'000'000;
    while (clock.now_ns() < until && !seen) {
      if (loop.watchdog_expired(clock.now_ns())) seen = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  watcher.join();  // the loop's thread (this one) never came back to wait()
  EXPECT_TRUE(seen);
}

// The robot clocks the cycle over a real UDP socket: each datagram is a
// cycle, and the peer's silence a timeout.
TEST(PeriodicLoop, DatagramSourceOverLoopback) {
  const MonotonicClock clock;
  UdpLink robot(clock), cell(clock);
  ASSERT_TRUE(cell.open({"127.0.0.1", 0, "127.0.0.1", 0}).ok());
  ASSERT_TRUE(robot.open({"127.0.0.1", 0, "127.0.0.1", cell.local_port()}).ok());
  DatagramCycleSource src(cell, clock);
  PeriodicLoop loop(clock, LoopConfig{2'000'000, 200'000'000}, src);
  std::thread sender([&] {
    for (std::uint8_t i = 0; i < 10; ++i) {
      const std::array<std::uint8_t, 3> d{0xAB, i, 0xCD};
      (void)robot.send(d);
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  ASSERT_TRUE(loop.start(clock.now_ns()));
  int cycles = 0;
  for (int i = 0; i < 10; ++i) {
    const Tick t = loop.wait();
    ASSERT_TRUE(t.status == TickStatus::on_time || t.status == TickStatus::overrun) << to_string(t.status);
    ASSERT_EQ(src.datagram().size(), 3u);
    EXPECT_EQ(src.datagram()[1], i);
    ++cycles;
  }
  sender.join();
  const std::int64_t before = clock.now_ns();
  EXPECT_EQ(loop.wait().status, TickStatus::timeout);
  EXPECT_GE(clock.now_ns() - before, 150'000'000);  // waited about period + watchdog, not forever, not at once
  EXPECT_EQ(cycles, 10);
}

}  // namespace
