// drivers/common: FreshnessWatch, the one meaning of "stale" every device
// session uses (the SICK scanner, Xbus, the MTi-600's CAN output, each
// Tech-IMU, each Liberty station); CounterGap, the one meaning of "missed"
// (SICK, Xbus, Liberty, FRI); ByteWindow, the buffer under the three stream
// deframers (CoLa, Xbus, Liberty).
#include <gtest/gtest.h>

#include <numeric>
#include <vector>

#include "sidestep/drivers/byte_window.hpp"
#include "sidestep/drivers/counter_gap.hpp"
#include "sidestep/drivers/freshness.hpp"
#include "sidestep/drivers/stream_session.hpp"
#include "sidestep/hal/clock.hpp"

namespace {

using sidestep::drivers::FreshnessWatch;

TEST(FreshnessWatch, StaleBeforeTheFirstSampleButNoEvent) {
  FreshnessWatch w(50);
  EXPECT_TRUE(w.stale(0));
  EXPECT_TRUE(w.stale(1'000'000));
  EXPECT_FALSE(w.became_stale(1'000'000));  // never spoke: not "gone" stale
  EXPECT_EQ(w.until_stale_ns(0), -1);
  EXPECT_EQ(w.last_ns(), -1);
}

TEST(FreshnessWatch, TheLimitToTheNanosecondAndOneEventPerGap) {
  FreshnessWatch w(50);
  w.sample(1000);
  EXPECT_FALSE(w.stale(1050));  // at the limit: fresh
  EXPECT_EQ(w.until_stale_ns(1000), 51);
  EXPECT_FALSE(w.became_stale(1050));
  EXPECT_TRUE(w.stale(1051));
  EXPECT_TRUE(w.became_stale(1051));
  EXPECT_FALSE(w.became_stale(1052));  // once per gap
  EXPECT_FALSE(w.became_stale(9999));
  EXPECT_EQ(w.until_stale_ns(2000), -1);
  w.sample(2000);  // fresh again: the next gap is reported anew
  EXPECT_FALSE(w.stale(2000));
  EXPECT_TRUE(w.became_stale(2051));
}

TEST(FreshnessWatch, ResetForgetsAndExpectFromCountsAGapWithoutASample) {
  FreshnessWatch w(50);
  w.sample(100);
  w.reset();
  EXPECT_TRUE(w.stale(101));
  EXPECT_FALSE(w.became_stale(10'000));
  // Expected from t = 500 (a calibration's end): stale until the first
  // sample, and silent past the limit is a gap reported once.
  w.expect_from(500);
  EXPECT_TRUE(w.stale(520));
  EXPECT_EQ(w.since_ns(), 500);
  EXPECT_FALSE(w.became_stale(550));
  EXPECT_TRUE(w.became_stale(551));
  EXPECT_FALSE(w.became_stale(600));
  w.sample(700);
  EXPECT_EQ(w.since_ns(), 700);
  EXPECT_FALSE(w.stale(750));
}

using sidestep::drivers::ByteWindow;
using sidestep::drivers::CounterGap;
using sidestep::drivers::sequence_step;

TEST(CounterGap, MissedValuesAcrossTheWrapAndNothingOnTheFirst) {
  CounterGap<std::uint16_t> c;
  EXPECT_EQ(c.next(65530), 0u);  // the first value
  EXPECT_EQ(c.next(65531), 0u);
  EXPECT_EQ(c.next(2), 6u);  // 65532..65535, 0, 1 missed
  EXPECT_EQ(c.next(3), 0u);
}

TEST(CounterGap, ARepeatAJumpBackOrBeyondTheLimitIsARestartNotAGap) {
  CounterGap<std::uint16_t> c;
  (void)c.next(100);
  EXPECT_EQ(c.next(100), 0u);            // a repeat (it used to count 65535 in the Xbus session)
  EXPECT_EQ(c.next(90), 0u);             // backwards: a restart
  EXPECT_EQ(c.next(92), 1u);             // counting goes on from the new value
  CounterGap<std::uint16_t> sick(1000);  // the SICK session's limit
  (void)sick.next(0);
  EXPECT_EQ(sick.next(1000), 999u);
  EXPECT_EQ(sick.next(2001), 0u);  // 1001 scans at once: a restart
  CounterGap<std::uint32_t> liberty;
  (void)liberty.next(0);
  EXPECT_EQ(liberty.next(0x7FFFFFFFU), 0x7FFFFFFEu);  // the largest forward step
  EXPECT_EQ(liberty.next(0xFFFFFFFFU), 0u);           // 2^31: backwards
  c.reset();
  EXPECT_FALSE(c.started());
  EXPECT_EQ(c.next(5000), 0u);  // after a reconnection: a new stream
}

TEST(CounterGap, TheStepIsTakenTheShortWayRound) {
  EXPECT_EQ(sequence_step<std::uint32_t>(1, 0xFFFFFFFFU), 2);
  EXPECT_EQ(sequence_step<std::uint32_t>(0xFFFFFFFFU, 1), -2);
  EXPECT_EQ(sequence_step<std::uint32_t>(0x80000000U, 0), -2147483648LL);
  EXPECT_EQ(sequence_step<std::uint16_t>(0, 65535), 1);
}

TEST(ByteWindow, TakesWhatFitsAndKeepsTheUnconsumedBytesInOrder) {
  ByteWindow<8> w;
  std::vector<std::uint8_t> bytes(12);
  std::iota(bytes.begin(), bytes.end(), std::uint8_t{0});
  EXPECT_EQ(w.push(bytes), 8u);  // full: the rest is the caller's
  EXPECT_TRUE(w.full());
  EXPECT_EQ(w.push(std::span(bytes).subspan(8)), 0u);
  w.consume(5);
  EXPECT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0], 5);
  // The next push moves the three unconsumed bytes to the front.
  EXPECT_EQ(w.push(std::span(bytes).subspan(8)), 4u);
  ASSERT_EQ(w.size(), 7u);
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_EQ(w[i], 5 + i) << i;
  const auto v = w.view(2, 3);
  EXPECT_EQ(v[0], 7);
  EXPECT_EQ(v.size(), 3u);
  w.consume(7);
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(w.push(bytes), 8u);  // empty again: the whole capacity
  w.clear();
  EXPECT_EQ(w.size(), 0u);
}

using sidestep::drivers::LinkEvent;
using sidestep::drivers::PumpEnd;

/// A session that plays a script of events, one per poll, each poll
/// taking 10 ms of the manual clock; then `none` for ever.
struct ScriptedSession {
  sidestep::hal::ManualClock& clock;
  std::vector<LinkEvent> script;
  std::size_t at = 0;
  LinkEvent poll(std::int64_t) {
    clock.advance_ns(10'000'000);
    return at < script.size() ? script[at++] : LinkEvent::none;
  }
};

sidestep::drivers::PumpResult run(std::vector<LinkEvent> script, int count, std::vector<LinkEvent>* warnings = nullptr,
                                  int* samples_seen = nullptr) {
  sidestep::hal::ManualClock clock;
  ScriptedSession s{clock, std::move(script)};
  sidestep::drivers::PumpLimits lim;
  lim.count = count;
  lim.no_sample_configured_ns = 100'000'000;
  lim.no_sample_configuring_ns = 300'000'000;
  int seen = 0;
  const auto r = sidestep::drivers::pump_stream(
      s, clock, lim, [&] { ++seen; },
      [&](LinkEvent e) {
        if (warnings != nullptr) warnings->push_back(e);
      },
      [] { return false; });
  if (samples_seen != nullptr) *samples_seen = seen;
  return r;
}

TEST(StreamPump, TakesTheCountAndPassesTheWarningsOn) {
  std::vector<LinkEvent> warnings;
  int seen = 0;
  const auto r =
      run({LinkEvent::connected, LinkEvent::configured, LinkEvent::sample, LinkEvent::stale, LinkEvent::disconnected,
           LinkEvent::connected, LinkEvent::sample, LinkEvent::reply_timeout, LinkEvent::sample, LinkEvent::sample},
          3, &warnings, &seen);
  EXPECT_EQ(r.end, PumpEnd::count_reached);
  EXPECT_EQ(r.samples, 3);
  EXPECT_EQ(seen, 3);
  EXPECT_EQ(r.configured_at_ns, 20'000'000);
  EXPECT_EQ(warnings, (std::vector<LinkEvent>{LinkEvent::stale, LinkEvent::disconnected, LinkEvent::reply_timeout}));
}

TEST(StreamPump, EndsOnARefusalAFailedConnectionOrSilence) {
  EXPECT_EQ(run({LinkEvent::connected, LinkEvent::rejected, LinkEvent::sample}, 0).end, PumpEnd::refused);
  EXPECT_EQ(run({LinkEvent::connect_failed}, 0).end, PumpEnd::cannot_connect);
  // Configured at 10 ms, nothing after: no sample 100 ms later.
  auto r = run({LinkEvent::configured}, 0);
  EXPECT_EQ(r.end, PumpEnd::no_sample);
  EXPECT_EQ(r.samples, 0);
  // Never configured: the longer limit from the start.
  r = run({LinkEvent::connected}, 0);
  EXPECT_EQ(r.end, PumpEnd::no_sample);
  EXPECT_EQ(r.configured_at_ns, -1);
}

}  // namespace
