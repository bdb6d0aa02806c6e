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

// With the suit, everyone else the laser sees stays in the cell's view:
// the wearer from the suit (one fixed tag), the bystanders as the laser
// placed them, and no data whenever the laser or the suit has none.
TEST(PersonSources, TheSuitsWearerComesWithEveryoneElseTheLaserSees) {
  sb::LaserPeople laser;
  sidestep::TrackerData<double, 8> tracks;
  tracks.tracks[0] = confirmed(4, 1.0, 0.5, 0);   // the wearer
  tracks.tracks[1] = confirmed(9, -1.0, 1.2, 0);  // a bystander
  sidestep::ObstacleSet<double> seen;
  int dropped = -1;
  ASSERT_EQ(laser.observe(tracks, true, 10 * kMs, seen, dropped), SensorReport::people);

  sb::ImuSuitSource suit(sidestep::BodyEstimateConfig<double>{});
  sidestep::drivers::technaid_can::Sample s;
  s.index = static_cast<std::size_t>(sidestep::ImuSite::chest);
  s.m.quaternion_xyzw = {0.0F, 0.0F, 0.0F, 1.0F};
  s.t_ns = 5 * kMs;
  ASSERT_EQ(suit.take(s, 0), sidestep::SampleStatus::accepted);
  ASSERT_EQ(suit.calibrate(3.14159, 5 * kMs), sidestep::CalibrationStatus::ok);
  sidestep::ObstacleSet<double> out;
  sidestep::BodyEstimate<double> e;
  // No base yet: the wearer cannot be placed, so no data, with the
  // laser's people kept in the set all the same.
  EXPECT_EQ(sb::observe_with_bystanders(suit, 10 * kMs, SensorReport::people, seen, 4, out, e, dropped),
            SensorReport::no_data);
  ASSERT_EQ(out.size(), 2 * sidestep::kHumanCapsules);
  EXPECT_EQ(out.body(0), 4);
  EXPECT_EQ(out.body(sidestep::kHumanCapsules), 9);
  ASSERT_EQ(suit.base({1.0, 0.5}, {0.0, 0.0}, 0.06, 10 * kMs), sidestep::SampleStatus::accepted);
  EXPECT_EQ(sb::observe_with_bystanders(suit, 11 * kMs, SensorReport::people, seen, 4, out, e, dropped),
            SensorReport::people);
  // With a bystander about, the wearer's own track keeps its laser body
  // too: the suit may stand on the wrong person.
  ASSERT_EQ(out.size(), 3 * sidestep::kHumanCapsules);
  int wearer = 0, bystander = 0, track4 = 0, other = 0;
  for (int i = 0; i < out.size(); ++i) {
    const int b = out.body(i);
    (b == sb::kWearerBody ? wearer : b == 9 ? bystander : b == 4 ? track4 : other) += 1;
  }
  EXPECT_EQ(wearer, sidestep::kHumanCapsules);
  EXPECT_EQ(bystander, sidestep::kHumanCapsules);
  EXPECT_EQ(track4, sidestep::kHumanCapsules);
  EXPECT_EQ(other, 0);
  EXPECT_EQ(dropped, 0);
  // The wearer alone: only the suit's body (the laser's track 4 left out).
  sidestep::TrackerData<double, 8> one;
  one.tracks[0] = confirmed(4, 1.0, 0.5, 0);
  sidestep::ObstacleSet<double> alone;
  ASSERT_EQ(laser.observe(one, true, 10 * kMs, alone, dropped), SensorReport::people);
  EXPECT_EQ(sb::observe_with_bystanders(suit, 11 * kMs, SensorReport::people, alone, 4, out, e, dropped),
            SensorReport::people);
  ASSERT_EQ(out.size(), sidestep::kHumanCapsules);
  EXPECT_EQ(out.body(0), sb::kWearerBody);
  // A laser without fresh data makes the whole observation unknown.
  EXPECT_EQ(sb::observe_with_bystanders(suit, 11 * kMs, SensorReport::no_data, seen, 4, out, e, dropped),
            SensorReport::no_data);
  // More people than the set holds: counted, never silently lost.
  sidestep::ObstacleSet<double> crowd;
  for (int k = 0; k < 7; ++k) {
    tracks.tracks[static_cast<std::size_t>(k)] = confirmed(10 + k, -1.0 - 0.6 * k, 1.2, 0);
  }
  ASSERT_EQ(laser.observe(tracks, true, 10 * kMs, crowd, dropped), SensorReport::people);
  EXPECT_EQ(sb::observe_with_bystanders(suit, 11 * kMs, SensorReport::people, crowd, 4, out, e, dropped),
            SensorReport::people);
  EXPECT_EQ(out.size() + dropped, sidestep::kHumanCapsules + crowd.size());
  EXPECT_GT(dropped, 0);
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
