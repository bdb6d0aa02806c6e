// drivers/common's FreshnessWatch: the one meaning of "stale" every device
// session uses (the SICK scanner, Xbus, the MTi-600's CAN output, each
// Tech-IMU, each Liberty station).
#include <gtest/gtest.h>

#include "sidestep/drivers/freshness.hpp"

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

}  // namespace
