// Leg detection and person tracking on synthetic scans of known scenes
// (rendered by the emulator's scene code: exact ray casting, 1 mm
// quantisation as on the wire) and on the recorded TiM781S session.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "sick_tim/emulator/emulator.hpp"
#include "scan_scene.hpp"
#include "sidestep/core/legs.hpp"
#include "sidestep/core/people.hpp"
#include "sidestep/hal/alloc_counter.hpp"

using namespace sidestep;
using namespace sidestep::drivers::sick_tim;
using namespace sidestep::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Seconds to the perception's integer nanoseconds.
std::int64_t ns(double t_s) { return std::llround(t_s * 1e9); }

/// The perception's model, its data (built once, on the heap: large) and a
/// scan buffer.
template <typename S = double>
struct Pipeline {
  LegModel<S> model;
  std::unique_ptr<LegData<S>> data = std::make_unique<LegData<S>>();
  std::unique_ptr<Scan> scan = std::make_unique<Scan>();
  std::vector<S> ranges = std::vector<S>(kMaxPoints);
  explicit Pipeline(const ScannerMount<S>& m = {}) { model.mount = m; }

  void feed(const Scan& s, double t_s) {
    const Channel* d = s.distance();
    ASSERT_NE(d, nullptr);
    const std::size_t n = ranges_m(*d, std::span<S>(ranges));
    perceive(model, *data, std::span<const S>(ranges.data(), n), S(d->start_angle_1e4deg / 1e4),
             S(d->step_1e4deg / 1e4), ns(t_s));
  }
  void feed_scene(const Scene& sc, double t_s, const ScanGeometry& g = {}) {
    const ScannerMount<S>& mm = model.mount;
    ScannerMount<double> m{double(mm.x_m), double(mm.y_m), double(mm.z_m), double(mm.yaw_rad), mm.upside_down};
    render_scan(sc, m, g, *scan);
    feed(*scan, t_s);
  }
  int confirmed() const {
    int n = 0;
    for (const auto& k : data->tracker.tracks) n += k.state == TrackState::confirmed;
    return n;
  }
  const Track<S>* person() const { return nearest_person(data->tracker, Vec2<S>(Vec2<S>::Zero())); }
};

Scene person_at(double x, double y, double yaw = 0.0, double swing = 0.0) {
  Scene s;
  add_person_legs(s, x, y, yaw, swing);
  return s;
}

}  // namespace

TEST(Legs, StandingPersonAtRangesAndBearings) {
  for (const double r : {0.6, 1.0, 2.0, 3.5, 5.0}) {
    for (const double bearing_deg : {-110.0, -60.0, 0.0, 30.0, 90.0, 110.0}) {
      SCOPED_TRACE("range " + std::to_string(r) + " bearing " + std::to_string(bearing_deg));
      const double b = bearing_deg * kPi / 180;
      const double x = r * std::cos(b), y = r * std::sin(b);
      Pipeline<> p;
      // Facing the scanner, and at 45 deg to it: both legs visible.
      const Scene s = person_at(x, y, b + (r < 3 ? kPi : 0.75 * kPi));
      for (int k = 0; k < 6; ++k) p.feed_scene(s, k / 15.0);
      ASSERT_EQ(p.confirmed(), 1);
      const auto* t = p.person();
      ASSERT_NE(t, nullptr);
      EXPECT_LT((t->p - Vec2<double>(x, y)).norm(), 0.03);
      EXPECT_LT(t->v.norm(), 0.05);
      EXPECT_GT(t->confidence, 0.5);
    }
  }
}

TEST(Legs, WalkingPersonIsTrackedWithVelocity) {
  // Across the scanner's view at 1.2 m/s, legs swinging +/-0.2 m at 1 Hz.
  Pipeline<> p;
  const double v = 1.2;
  double err2 = 0, verr2 = 0, worst = 0;
  int n = 0;
  for (int k = 0; k < 45; ++k) {  // 3 s at 15 Hz
    const double t = k / 15.0;
    const double x = 1.5, y = -1.8 + v * t;
    p.feed_scene(person_at(x, y, kPi / 2, 0.2 * std::sin(2 * kPi * 1.0 * t)), t);
    if (k >= 10) {
      const auto* tr = p.person();
      ASSERT_NE(tr, nullptr) << "lost at scan " << k;
      const double e = (tr->p - Vec2<double>(x, y)).norm();
      err2 += e * e;
      worst = std::max(worst, e);
      verr2 += (tr->v - Vec2<double>(0, v)).squaredNorm();
      ++n;
    }
  }
  const double rms = std::sqrt(err2 / n), vrms = std::sqrt(verr2 / n);
  EXPECT_LT(rms, 0.08);
  EXPECT_LT(worst, 0.15);
  EXPECT_LT(vrms, 0.4);
  EXPECT_EQ(p.confirmed(), 1);
  RecordProperty("position_rms_m", std::to_string(rms));
  RecordProperty("velocity_rms_mps", std::to_string(vrms));
}

TEST(Legs, OneLegHiddenBehindTheOther) {
  Pipeline<> p;
  // Confirmed while both legs show...
  for (int k = 0; k < 6; ++k) p.feed_scene(person_at(2.0, 0.0, kPi), k / 15.0);
  ASSERT_EQ(p.confirmed(), 1);
  // ... then the person turns sideways to the scanner: the legs line up
  // along the beam and the far one is hidden. The track holds on one leg.
  for (int k = 6; k < 30; ++k) p.feed_scene(person_at(2.0, 0.0, kPi / 2), k / 15.0);
  const auto* t = p.person();
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->state, TrackState::confirmed);
  // One leg is seen: the near one, 0.1 m in front of the feet centre.
  EXPECT_LT((t->p - Vec2<double>(2.0, 0.0)).norm(), 0.15);
  // A lone leg never starts a track on its own.
  Pipeline<> q;
  for (int k = 0; k < 20; ++k) q.feed_scene(person_at(2.0, 0.0, kPi / 2), k / 15.0);
  EXPECT_EQ(q.confirmed(), 0);
}

TEST(Legs, ClutterIsNotAPerson) {
  Scene s;
  // A table: four round legs of 4 cm, 0.6 x 1.0 m.
  for (const double dx : {0.0, 1.0}) {
    for (const double dy : {0.0, 0.6}) s.circles.push_back({1.2 + dx, -0.3 + dy, 0.02});
  }
  // A wall behind, a square pillar (four segments) and a thick pole (30 cm).
  s.segments.push_back({4.0, -4.0, 4.0, 4.0});
  for (const auto& e : std::vector<sidestep::sim::Segment>{
           {-1.0, 1.0, -0.9, 1.0}, {-0.9, 1.0, -0.9, 1.1}, {-0.9, 1.1, -1.0, 1.1}, {-1.0, 1.1, -1.0, 1.0}}) {
    s.segments.push_back(e);
  }
  s.circles.push_back({-1.5, -1.5, 0.15});
  Pipeline<> p;
  for (int k = 0; k < 30; ++k) p.feed_scene(s, k / 15.0);
  EXPECT_EQ(p.confirmed(), 0);
  EXPECT_EQ(p.person(), nullptr);
  // The same clutter with a person in it: exactly one person, in the right place.
  Scene with = s;
  add_person_legs(with, 2.5, 1.5, 0.3);
  Pipeline<> q;
  for (int k = 0; k < 10; ++k) q.feed_scene(with, k / 15.0);
  EXPECT_EQ(q.confirmed(), 1);
  ASSERT_NE(q.person(), nullptr);
  EXPECT_LT((q.person()->p - Vec2<double>(2.5, 1.5)).norm(), 0.03);
}

TEST(Legs, EmptyScanNoPerson) {
  Pipeline<> p;
  for (int k = 0; k < 20; ++k) p.feed_scene(Scene{}, k / 15.0);
  EXPECT_EQ(p.person(), nullptr);
  for (const auto& k : p.data->tracker.tracks) EXPECT_EQ(k.state, TrackState::free);
}

TEST(Legs, PersonLeavingGoesStaleThenLost) {
  Pipeline<> p;
  int k = 0;
  for (; k < 8; ++k) p.feed_scene(person_at(1.5, 0.5), k / 15.0);
  ASSERT_EQ(p.confirmed(), 1);
  const double left_at = (k - 1) / 15.0;
  bool saw_stale = false;
  double lost_at = -1;
  for (; k < 40; ++k) {
    const double t = k / 15.0;
    p.feed_scene(Scene{}, t);
    const auto* tr = p.person();
    if (tr && tr->state == TrackState::stale) {
      saw_stale = true;
      EXPECT_GT(t - left_at, 0.3 - 1e-9);
    }
    if (!tr && lost_at < 0) lost_at = t;
  }
  EXPECT_TRUE(saw_stale);
  ASSERT_GT(lost_at, 0);
  EXPECT_NEAR(lost_at - left_at, 1.0, 1.5 / 15.0);
}

TEST(Legs, MountingPoseIsApplied) {
  // Scanner at (1.0, -0.5) in the base frame, turned 90 deg, and upside down.
  for (const bool flipped : {false, true}) {
    ScannerMount<double> m{1.0, -0.5, 0.3, kPi / 2, flipped};
    Pipeline<> p(m);
    // Base frame; facing the scanner, so that it sees both legs.
    const Scene s = person_at(0.2, 1.2, std::atan2(m.y_m - 1.2, m.x_m - 0.2));
    for (int k = 0; k < 6; ++k) p.feed_scene(s, k / 15.0);
    ASSERT_EQ(p.confirmed(), 1) << flipped;
    EXPECT_LT((p.person()->p - Vec2<double>(0.2, 1.2)).norm(), 0.03) << flipped;
  }
  // Direct check of the conversion: wire 90 deg is the scanner's forward.
  ScanPoints<double, 4> pts;
  const double r[3] = {2.0, 2.0, std::nan("")};
  ScannerMount<double> m{1.0, -0.5, 0.0, kPi / 2, false};
  ASSERT_EQ(scan_to_points(std::span<const double>(r, 3), 90.0, 90.0, m, 0.05, 10.0, pts), 3);
  EXPECT_NEAR(pts.p[0].x(), 1.0, 1e-12);  // forward = base +y
  EXPECT_NEAR(pts.p[0].y(), 1.5, 1e-12);
  EXPECT_NEAR(pts.p[1].x(), -1.0, 1e-12);  // wire 180 deg = scanner left = base -x
  EXPECT_NEAR(pts.p[1].y(), -0.5, 1e-12);
  EXPECT_FALSE(pts.valid[2]);
}

TEST(Legs, TiM55xResolution) {
  // 1 deg steps: fewer points on each leg (4.4 cm apart at 2.5 m). The
  // documented reach with a TiM55x is 2.2 m; beyond, a leg has too few
  // points for the circle test and nobody is reported.
  for (const double r : {0.8, 1.0, 1.2, 1.5, 1.8, 2.0, 2.2, 3.0}) {
    Pipeline<> p;
    for (int k = 0; k < 6; ++k) p.feed_scene(person_at(r, 0.3, kPi), k / 15.0, tim55x_geometry());
    EXPECT_EQ(p.confirmed(), r <= 2.2 ? 1 : 0) << r;
  }
}

TEST(Legs, FloatMatchesDouble) {
  Pipeline<float> pf;
  Pipeline<double> pd;
  for (int k = 0; k < 20; ++k) {
    const Scene s = person_at(1.0 + 0.05 * k, 0.4, kPi / 2, 0.1 * std::sin(k * 0.4));
    pf.feed_scene(s, k / 15.0);
    pd.feed_scene(s, k / 15.0);
  }
  ASSERT_NE(pf.person(), nullptr);
  ASSERT_NE(pd.person(), nullptr);
  EXPECT_LT((pf.person()->p.cast<double>() - pd.person()->p).norm(), 1e-3);
}

TEST(Legs, ProcessAllocatesNothingAndIsDeterministic) {
  Pipeline<> a, b;
  Scene s = person_at(1.3, -0.4, 1.0, 0.1);
  s.segments.push_back({3, -3, 3, 3});
  render_scan(s, ScannerMount<double>{}, ScanGeometry{}, *a.scan);
  const Channel* d = a.scan->distance();
  ASSERT_EQ(ranges_m(*d, std::span<double>(a.ranges)), std::size_t(d->count));
  hal::alloc_count_start();
  const std::span<const double> r(a.ranges.data(), d->count);
  for (int k = 0; k < 50; ++k) perceive(a.model, *a.data, r, -45.0, 0.3333, ns(k / 15.0));
  EXPECT_EQ(hal::alloc_count_stop(), 0);
  for (int k = 0; k < 50; ++k) perceive(b.model, *b.data, r, -45.0, 0.3333, ns(k / 15.0));
  const auto* ta = a.person();
  const auto* tb = b.person();
  ASSERT_TRUE(ta && tb);
  EXPECT_EQ(ta->p.x(), tb->p.x());
  EXPECT_EQ(ta->p.y(), tb->p.y());
  EXPECT_EQ(ta->confidence, tb->confidence);
}

TEST(Legs, RecordedTim781sSession) {
  // The recorded scene: nobody walks through it in the 140 scans, but a
  // surface seen at a grazing angle (x ~ 1 m, y 1.3..2.8 m) scatters into
  // leg-sized clusters, and one leg-sized object stands at (-0.9, -1.1).
  // Documented result: a few lone leg candidates, no pair, no person.
  const auto scans = load_recorded_scans(SIDESTEP_TEST_DATA_DIR "/sick/tim781s-2021-01-25/scanner-to-host.bin");
  ASSERT_EQ(scans.size(), 140u);
  Pipeline<> p;
  int max_confirmed = 0, max_legs = 0, pairs = 0;
  for (std::size_t k = 0; k < scans.size(); ++k) {
    p.feed(scans[k], double(scans[k].time_since_startup_us) * 1e-6);
    max_confirmed = std::max(max_confirmed, p.confirmed());
    max_legs = std::max(max_legs, p.data->n_legs);
    for (int i = 0; i < p.data->n_observations; ++i) pairs += p.data->observations[i].both_legs;
  }
  EXPECT_LE(max_legs, 2);
  EXPECT_EQ(pairs, 0);
  RecordProperty("max_leg_candidates", max_legs);
  EXPECT_EQ(max_confirmed, 0);
}

// The tracker's people become bodies of the obstacle set: two people's
// legs in the same scans give two bodies, each tagged with its track's id,
// standing where the person is; one who leaves the scanner's view drops out
// of the observation once their track is older than max_age_ns (the cell
// then keeps them: core/cell.hpp).
TEST(Legs, TrackedPeopleBecomeTaggedBodies) {
  Pipeline<double> pipe;
  const Vec2<double> a(1.2, 0.6), b(1.6, -0.7);
  Scene both = person_at(a.x(), a.y());
  add_person_legs(both, b.x(), b.y(), 0.0, 0.0);
  double t = 0;
  for (int k = 0; k < 6; ++k, t += 1.0 / 15) pipe.feed_scene(both, t);
  ASSERT_EQ(pipe.confirmed(), 2);
  BodyTemplate<double> tmpl;
  tmpl.floor_z_m = -0.8;
  ObstacleSet<double> set;
  int dropped = -1;
  const std::int64_t now = ns(t - 1.0 / 15);
  ASSERT_EQ(tracked_bodies(pipe.data->tracker, tmpl, now, set, dropped), 2);
  EXPECT_EQ(dropped, 0);
  ASSERT_EQ(set.size(), 2 * kHumanCapsules);
  EXPECT_NE(set.body(0), set.body(kHumanCapsules));
  for (int body = 0; body < 2; ++body) {
    const int first = body * kHumanCapsules;
    for (int c = 1; c < kHumanCapsules; ++c) EXPECT_EQ(set.body(first + c), set.body(first));
    const Capsule<double>& torso = set[first + int(HumanPart::torso_head)];
    const Vec2<double> at(torso.a.x(), torso.a.y());
    EXPECT_LT(std::min((at - a).norm(), (at - b).norm()), 0.1) << "body " << body << " stands where a person is";
    EXPECT_NEAR(torso.a.z(), tmpl.floor_z_m + tmpl.body.torso_bottom_height_m, 1e-12);
    EXPECT_NEAR(torso.b.z(), tmpl.floor_z_m + tmpl.body.head_top_height_m, 1e-12);
    EXPECT_EQ(torso.radius, tmpl.radii.torso_radius_m);
  }
  // Room for one body only: the other is counted, not silently lost.
  CapsuleSet<double, 8> small;
  EXPECT_EQ(tracked_bodies(pipe.data->tracker, tmpl, now, small, dropped), 1);
  EXPECT_EQ(dropped, 1);
  // Person a leaves the view; 0.2 s later their track is too old to count.
  const Scene only_b = person_at(b.x(), b.y());
  for (int k = 0; k < 3; ++k, t += 1.0 / 15) pipe.feed_scene(only_b, t);
  set.clear();
  ASSERT_EQ(tracked_bodies(pipe.data->tracker, tmpl, ns(t - 1.0 / 15), set, dropped), 1);
  EXPECT_LT((Vec2<double>(set[4].a.x(), set[4].a.y()) - b).norm(), 0.1);
}
