// boards/common's person sources (person_sources.hpp): each source's
// bodies and its report by the core's one rule. The simulation runs the
// suit and the tracker through the real drivers (ctest sim.*.sensors*);
// here each source alone, on samples and tracks made by hand.
#include <gtest/gtest.h>

#include "sidestep/boards/person_sources.hpp"
#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/drivers/technaid_can/session.hpp"

namespace {

using sidestep::SensorReport;
namespace sb = sidestep::boards;
constexpr std::int64_t kMs = 1'000'000;

sidestep::Track<double> confirmed(int id, double x, double y, std::int64_t seen_ns) {
  sidestep::Track<double> k;
  k.id = id;
  k.state = sidestep::TrackState::confirmed;
  k.p = {x, y};
  k.last_seen_ns = k.last_t_ns = seen_ns;
  return k;
}

TEST(PersonSources, TheLaserGivesEveryConfirmedPersonAsATaggedBody) {
  sb::LaserPeople laser;
  sidestep::TrackerData<double, 8> tracks;
  tracks.tracks[0] = confirmed(4, 1.5, 0.5, 0);
  tracks.tracks[1] = confirmed(9, -1.0, 1.2, 0);
  sidestep::ObstacleSet<double> out;
  int dropped = -1;
  EXPECT_EQ(laser.observe(tracks, true, 10 * kMs, out, dropped), SensorReport::people);
  EXPECT_EQ(out.size(), 2 * sidestep::kHumanCapsules);
  EXPECT_EQ(out.body(0), 4);
  EXPECT_EQ(out.body(sidestep::kHumanCapsules), 9);
  EXPECT_EQ(dropped, 0);
  // A track older than the template's age limit is left out: nobody seen.
  EXPECT_EQ(laser.observe(tracks, true, 500 * kMs, out, dropped), SensorReport::empty);
  EXPECT_EQ(out.size(), 0);
  // A stale scanner says nothing, whatever its tracks hold.
  EXPECT_EQ(laser.observe(tracks, false, 10 * kMs, out, dropped), SensorReport::no_data);
  EXPECT_EQ(out.size(), 0);
}

TEST(PersonSources, AWornSuitWithoutItsBaseIsUnknownNeverEmpty) {
  sb::ImuSuitSource suit(sidestep::BodyEstimateConfig<double>{});
  ASSERT_TRUE(suit.ok());
  // Chest samples, calibrated, but no laser base yet: someone wears the
  // suit and cannot be placed.
  sidestep::drivers::technaid_can::Sample s;
  s.index = static_cast<std::size_t>(sidestep::ImuSite::chest);
  s.m.quaternion_xyzw = {0.0F, 0.0F, 0.0F, 1.0F};
  s.t_ns = 5 * kMs;
  EXPECT_EQ(suit.take(s, 0), sidestep::SampleStatus::accepted);
  EXPECT_EQ(suit.calibrate(3.14159, 5 * kMs), sidestep::CalibrationStatus::ok);
  EXPECT_EQ(suit.calibration().heading_rad, 3.14159);   // the commissioned heading, as given
  EXPECT_EQ(suit.calibration().sensors_calibrated, 1);  // the limbs had no sample: reach spheres
  sidestep::ObstacleSet<double> out;
  sidestep::BodyEstimate<double> e;
  EXPECT_EQ(suit.observe(6 * kMs, 0, out, e), SensorReport::no_data);
  EXPECT_EQ(out.size(), 0);
  // With the base: the body, tagged.
  EXPECT_EQ(suit.base({1.0, 0.5}, {0.0, 0.0}, 0.06, 6 * kMs), sidestep::SampleStatus::accepted);
  EXPECT_EQ(suit.observe(7 * kMs, 3, out, e), SensorReport::people);
  ASSERT_EQ(out.size(), sidestep::kHumanCapsules);
  EXPECT_EQ(out.body(0), 3);
}

TEST(PersonSources, ATrackerRecordWithoutAPoseIsRefused) {
  sb::TrackerSource tracker(sidestep::TrackerBodyConfig<double>{});
  ASSERT_TRUE(tracker.ok());
  sidestep::drivers::polhemus_liberty::Sample s;
  s.record.station = static_cast<std::uint8_t>(int(sidestep::ImuSite::chest) + 1);  // station k is site k - 1
  s.record.has_quaternion = true;                                                   // no position
  s.record.quaternion_wxyz = {1.0, 0.0, 0.0, 0.0};
  EXPECT_EQ(tracker.take(s, 0), sidestep::SampleStatus::bad_value);
  sidestep::ObstacleSet<double> out;
  sidestep::BodyEstimate<double> e;
  EXPECT_EQ(tracker.observe(0, 0, out, e), SensorReport::no_data);  // nothing calibrated, nothing placed
  s.record.has_position = true;
  s.record.position_m = {0.5, 0.0, 1.0};
  EXPECT_EQ(tracker.take(s, 0), sidestep::SampleStatus::accepted);
}

}  // namespace
