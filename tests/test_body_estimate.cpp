// The body from five IMUs and the laser (core/body_estimate.hpp). The
// ground truth is a simulated person: segment orientations in the world,
// turned into what each IMU reports (its sensor frame in the suit's
// navigation frame, through an unknown mounting and heading), with the
// errors the configuration allows. The key points are checked against
// skeleton_from_pose (core/human.hpp, an independent parametrisation) and
// against a long-double chain; the error bound must cover every error, and
// a stale segment's sphere must contain every pose the segment could take.
#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <vector>
#include <random>

#include "sidestep/core/body_estimate.hpp"
#include "sidestep/core/tracker_body.hpp"

namespace {

using namespace sidestep;
using Qd = Eigen::Quaterniond;
using V3 = Eigen::Vector3d;

constexpr std::int64_t kMs = 1'000'000;

struct Rng {
  std::mt19937_64 g;
  explicit Rng(std::uint64_t seed) : g(seed) {}
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
  Qd rotation() {
    std::normal_distribution<double> n;
    Qd q(n(g), n(g), n(g), n(g));
    return q.normalized();
  }
  V3 unit() {
    std::normal_distribution<double> n;
    return V3(n(g), n(g), n(g)).normalized();
  }
  /// A rotation by at most `max_angle` about a random axis.
  Qd small(double max_angle) { return Qd(Eigen::AngleAxisd(uni(0, max_angle), unit())); }
};

Qd yaw(double a) { return Qd(Eigen::AngleAxisd(a, V3::UnitZ())); }

/// A person's true segment orientations (world) and base.
struct Truth {
  Qd chest = Qd::Identity();
  std::array<Qd, 2> upper{Qd::Identity(), Qd::Identity()}, fore{Qd::Identity(), Qd::Identity()};
  Eigen::Vector2d base = Eigen::Vector2d::Zero();
  [[nodiscard]] const Qd& at(int site) const {
    switch (site) {
      case 0:
        return upper[0];
      case 1:
        return fore[0];
      case 2:
        return upper[1];
      case 3:
        return fore[1];
      default:
        return chest;
    }
  }
};

/// The key points of a truth, in long double (BodyPoint order).
std::array<V3, kBodyPoints> truth_points(const HumanBodyDims<double>& d, double floor_z, const Truth& t) {
  using L = long double;
  using VL = Eigen::Matrix<L, 3, 1>;
  auto rot = [](const Qd& q, const VL& v) { return VL(q.cast<L>().toRotationMatrix() * v); };
  const VL hip(L(t.base.x()), L(t.base.y()), L(floor_z) + L(d.torso_bottom_height_m));
  std::array<VL, kBodyPoints> p;
  p[0] = hip;
  p[1] = hip + rot(t.chest, VL(0, 0, L(d.head_top_height_m) - L(d.torso_bottom_height_m)));
  for (int side = 0; side < 2; ++side) {
    const L y = side == 0 ? L(d.shoulder_half_width_m) : -L(d.shoulder_half_width_m);
    const VL sh = hip + rot(t.chest, VL(0, y, L(d.shoulder_height_m) - L(d.torso_bottom_height_m)));
    const VL el = sh + rot(t.upper[side], VL(0, 0, -L(d.upper_arm_m)));
    const VL ha = el + rot(t.fore[side], VL(0, 0, -L(d.forearm_m)));
    p[2 + 3 * side] = sh;
    p[3 + 3 * side] = el;
    p[4 + 3 * side] = ha;
  }
  std::array<V3, kBodyPoints> out;
  for (int k = 0; k < kBodyPoints; ++k) out[k] = p[k].cast<double>();
  return out;
}

/// A truth from skeleton_from_pose's parametrisation (upright torso facing
/// yaw), each segment given a random twist about its own axis.
Truth truth_from_pose(const HumanBodyDims<double>& d, const HumanBodyPose<double>& pose, Rng& rng,
                      HumanSkeleton<double>& k) {
  k = skeleton_from_pose(d, pose);
  Truth t;
  t.base = Eigen::Vector2d(pose.x_m, pose.y_m);
  t.chest = yaw(pose.yaw_rad);
  auto along = [&](const V3& dir) {
    return Qd(Qd::FromTwoVectors(V3(0, 0, -1), dir) * Qd(Eigen::AngleAxisd(rng.uni(-3.1, 3.1), V3::UnitZ())));
  };
  for (int s = 0; s < 2; ++s) {
    t.upper[s] = along((k.elbow[s] - k.shoulder[s]).normalized());
    t.fore[s] = along((k.hand[s] - k.elbow[s]).normalized());
  }
  return t;
}

/// The suit: how each IMU is mounted and where its navigation frame points.
struct Suit {
  std::array<Qd, kBodyImus> mount_inv;  ///< segment-to-sensor (M^-1)
  double nav_heading = 0;               ///< true heading of the navigation frame
  double imu_error = 0;                 ///< each sample's orientation error (max)
  Rng* rng = nullptr;
  /// What IMU `site` reports for a segment in world orientation `r`, with
  /// q and -q alternating (a quaternion's sign carries no meaning).
  [[nodiscard]] Qd report(int site, const Qd& r, bool flip) const {
    Qd q = rng->small(imu_error) * yaw(-nav_heading) * r * mount_inv[site];
    if (flip) q.coeffs() = -q.coeffs();
    return q;
  }
};

Suit random_suit(Rng& rng, double nav_heading, double imu_error) {
  Suit s;
  for (auto& m : s.mount_inv) m = rng.rotation();
  s.nav_heading = nav_heading;
  s.imu_error = imu_error;
  s.rng = &rng;
  return s;
}

template <typename S>
Quat<S> qs(const Qd& q) {
  return q.cast<S>();
}

template <typename S>
void feed(BodyEstimator<S>& est, const Suit& suit, const Truth& t, std::int64_t t_ns, const Eigen::Vector2d& v,
          double base_err, bool flip = false, int skip = -1) {
  for (int i = 0; i < kBodyImus; ++i) {
    if (i == skip) continue;
    ASSERT_EQ(est.imu(ImuSite(i), qs<S>(suit.report(i, t.at(i), flip)), t_ns), SampleStatus::accepted);
  }
  ASSERT_EQ(est.base(t.base.cast<S>(), v.cast<S>(), S(base_err), t_ns), SampleStatus::accepted);
}

/// The calibration pose's true orientations, each segment off by up to
/// pose_error.
Truth calibration_truth(CalibrationPose pose, double heading, double pose_error, Rng& rng) {
  Truth t;
  for (int i = 0; i < kBodyImus; ++i) {
    const Qd c = body_detail::calibration_orientation<double>(pose, i);
    const Qd w = yaw(heading) * c * rng.small(pose_error);
    switch (i) {
      case 0:
        t.upper[0] = w;
        break;
      case 1:
        t.fore[0] = w;
        break;
      case 2:
        t.upper[1] = w;
        break;
      case 3:
        t.fore[1] = w;
        break;
      default:
        t.chest = w;
    }
  }
  return t;
}

template <typename S>
void calibrate(BodyEstimator<S>& est, const Suit& suit, CalibrationPose pose, double heading, double pose_error,
               Rng& rng, int skip = -1) {
  Truth t = calibration_truth(pose, heading, pose_error, rng);
  t.base = Eigen::Vector2d(1.2, -0.4);
  feed(est, suit, t, 0, Eigen::Vector2d::Zero(), 0.0, false, skip);
  ASSERT_EQ(est.calibrate(S(heading), 0), CalibrationStatus::ok);
}

template <typename S>
double tolerance() {
  return std::is_same_v<S, float> ? 2e-5 : 1e-11;
}

template <typename S>
void exact_data_gives_the_pose(CalibrationPose cal_pose) {
  Rng rng(11);
  BodyEstimateConfig<S> cfg;
  cfg.calibration_pose = cal_pose;
  cfg.nav_heading_rad = S(0.7);
  const HumanBodyDims<double> d{};
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Suit suit = random_suit(rng, double(cfg.nav_heading_rad), 0.0);
    BodyEstimator<S> est(cfg);
    ASSERT_TRUE(est.ok());
    calibrate(est, suit, cal_pose, rng.uni(-3, 3), 0.0, rng);
    HumanBodyPose<double> pose;
    pose.x_m = rng.uni(-2, 2);
    pose.y_m = rng.uni(-2, 2);
    pose.yaw_rad = rng.uni(-3.1, 3.1);
    for (ArmAngles<double>* a : {&pose.left, &pose.right}) {
      a->elevation = rng.uni(0, 3.0);
      a->azimuth = rng.uni(-1.5, 1.5);
      a->elbow = rng.uni(0, 2.4);
    }
    HumanSkeleton<double> k;
    const Truth t = truth_from_pose(d, pose, rng, k);
    feed(est, suit, t, 20 * kMs, Eigen::Vector2d::Zero(), 0.0, trial % 2 == 1);
    BodyEstimate<S> e;
    est.estimate(20 * kMs, e);
    ASSERT_TRUE(e.valid);
    const std::array<V3, kBodyPoints> want = {k.torso_bottom, k.head_top,    k.shoulder[0], k.elbow[0],
                                              k.hand[0],      k.shoulder[1], k.elbow[1],    k.hand[1]};
    for (int p = 0; p < kBodyPoints; ++p) {
      worst = std::max(worst, (e.point[p].template cast<double>() - want[p]).norm());
    }
    for (int c = 0; c < kHumanCapsules; ++c) EXPECT_EQ(e.state[c], SegmentState::measured);
    // The capsules are the skeleton's, HumanPart order.
    EXPECT_LT((e.capsules[int(HumanPart::right_forearm)].b.template cast<double>() - k.hand[1]).norm(),
              100 * tolerance<S>());
    EXPECT_LT((e.capsules[int(HumanPart::torso_head)].b.template cast<double>() - k.head_top).norm(),
              100 * tolerance<S>());
  }
  EXPECT_LT(worst, 100 * tolerance<S>());
  std::printf("exact data, %s, %s: worst key-point error %.3g m over 300 poses\n",
              std::is_same_v<S, float> ? "float" : "double", cal_pose == CalibrationPose::n_pose ? "N-pose" : "T-pose",
              worst);
}

TEST(BodyEstimate, ExactDataGivesThePoseNPoseDouble) { exact_data_gives_the_pose<double>(CalibrationPose::n_pose); }
TEST(BodyEstimate, ExactDataGivesThePoseTPoseDouble) { exact_data_gives_the_pose<double>(CalibrationPose::t_pose); }
TEST(BodyEstimate, ExactDataGivesThePoseFloat) { exact_data_gives_the_pose<float>(CalibrationPose::n_pose); }

/// Any orientation of every segment, the torso leaning up to 60 deg.
Truth random_truth(Rng& rng) {
  Truth t;
  t.chest = yaw(rng.uni(-3.1, 3.1)) * Qd(Eigen::AngleAxisd(rng.uni(0, 1.05), rng.unit()));
  for (int s = 0; s < 2; ++s) {
    t.upper[s] = rng.rotation();
    t.fore[s] = rng.rotation();
  }
  t.base = Eigen::Vector2d(rng.uni(-3, 3), rng.uni(-3, 3));
  return t;
}

/// Every error the configuration allows, at once, random within its bound.
TEST(BodyEstimate, TheErrorBoundCoversEveryKeyPointUnderTheConfiguredErrors) {
  Rng rng(5);
  BodyEstimateConfig<double> cfg;
  cfg.nav_heading_rad = -0.3;
  const HumanBodyDims<double> d = cfg.body;
  double worst_ratio = 0, worst_error = 0, bound_hand = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double g_true = cfg.nav_heading_rad + rng.uni(-1, 1) * cfg.nav_heading_error_rad;
    const Suit suit = random_suit(rng, g_true, cfg.imu_angle_error_rad);
    const CalibrationPose cp = trial % 2 ? CalibrationPose::t_pose : CalibrationPose::n_pose;
    BodyEstimateConfig<double> c2 = cfg;
    c2.calibration_pose = cp;
    BodyEstimator<double> est(c2);
    calibrate(est, suit, cp, rng.uni(-3, 3), cfg.calibration_pose_error_rad, rng);
    const Truth t = random_truth(rng);
    const double base_err = 0.05;
    // The laser's base is off by up to its error bound.
    Truth seen = t;
    seen.base += base_err * rng.uni(0, 1) * Eigen::Vector2d(std::cos(trial), std::sin(trial));
    const std::int64_t now = 40 * kMs;
    feed(est, suit, seen, now, Eigen::Vector2d::Zero(), base_err);
    BodyEstimate<double> e;
    est.estimate(now, e);
    const std::array<V3, kBodyPoints> want = truth_points(d, cfg.floor_z_m, t);
    for (int p = 0; p < kBodyPoints; ++p) {
      const double err = (e.point[p] - want[p]).norm();
      ASSERT_LE(err, e.point_error_m[p]) << "trial " << trial << " point " << p;
      if (p != int(BodyPoint::hip)) worst_ratio = std::max(worst_ratio, err / e.point_error_m[p]);
      worst_error = std::max(worst_error, err);
    }
    bound_hand = e.point_error_m[int(BodyPoint::r_hand)];
    // With no budget, each capsule's radius carries its whole bound: the
    // true capsule lies inside the estimated one.
    EXPECT_NEAR(e.capsules[int(HumanPart::left_forearm)].radius, cfg.radii.forearm_radius_m + e.capsule_error_m[1],
                1e-12);
  }
  // Each error is drawn uniformly within its bound and they rarely line up:
  // the bound is approached, not reached (the hip, the base error alone, is
  // left out of the ratio).
  EXPECT_GT(worst_ratio, 0.3);
  std::printf(
      "configured errors, 2000 poses: worst key-point error %.4f m, worst error / bound %.3f, hand bound "
      "%.4f m\n",
      worst_error, worst_ratio, bound_hand);
}

/// The errors lined up: the live sample, the calibration sample and the
/// calibration pose all tilt the chest the same way about the body's x axis.
/// The head is then off by the chord of 2 x imu + pose error, which the bound
/// must hold, and which is two thirds of it with the defaults (the heading
/// terms, the rest, act through tilts away from the calibration pose).
TEST(BodyEstimate, LinedUpErrorsComeCloseToTheBound) {
  BodyEstimateConfig<double> cfg;
  const double ti = cfg.imu_angle_error_rad, tp = cfg.calibration_pose_error_rad;
  Rng rng(4);
  Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est(cfg);
  const Qd rx_cal = Qd(Eigen::AngleAxisd(-ti, V3::UnitX()));
  const Qd pose_off = Qd(Eigen::AngleAxisd(-tp, V3::UnitX()));
  const int chest = int(ImuSite::chest);
  // At calibration the chest is really at pose_off (the nominal N-pose is
  // identity), and its sample is off by rx_cal.
  for (int i = 0; i < kBodyImus; ++i) {
    const Qd truth = i == chest ? pose_off : Qd::Identity();
    const Qd q = (i == chest ? rx_cal : Qd::Identity()) * truth * suit.mount_inv[i];
    ASSERT_EQ(est.imu(ImuSite(i), q, 0), SampleStatus::accepted);
  }
  ASSERT_EQ(est.base(Eigen::Vector2d(1, 0), Eigen::Vector2d::Zero(), 0.0, 0), SampleStatus::accepted);
  ASSERT_EQ(est.calibrate(0.0, 0), CalibrationStatus::ok);
  // Live: the chest upright, its sample off by +ti about x.
  for (int i = 0; i < kBodyImus; ++i) {
    const Qd q = (i == chest ? Qd(Eigen::AngleAxisd(ti, V3::UnitX())) : Qd::Identity()) * suit.mount_inv[i];
    ASSERT_EQ(est.imu(ImuSite(i), q, kMs), SampleStatus::accepted);
  }
  BodyEstimate<double> e;
  est.estimate(kMs, e);
  const double torso = cfg.body.head_top_height_m - cfg.body.torso_bottom_height_m;
  const V3 head_true(1, 0, cfg.body.head_top_height_m);
  const double err = (e.point[int(BodyPoint::head_top)] - head_true).norm();
  EXPECT_NEAR(err, 2 * std::sin((2 * ti + tp) / 2) * torso, 1e-12);
  EXPECT_LE(err, e.point_error_m[int(BodyPoint::head_top)]);
  EXPECT_GT(err, 0.6 * e.point_error_m[int(BodyPoint::head_top)]);
  std::printf("lined-up chest errors: head off by %.4f m, bound %.4f m\n", err,
              e.point_error_m[int(BodyPoint::head_top)]);
}

TEST(BodyEstimate, TheBudgetIsLeftToTheCellAndOnlyTheExcessInflatesTheRadii) {
  Rng rng(6);
  BodyEstimateConfig<double> cfg;
  const Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est(cfg);
  calibrate(est, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  feed(est, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 10 * kMs, Eigen::Vector2d::Zero(), 0.02);
  BodyEstimate<double> e;
  est.estimate(10 * kMs, e);
  const double hand_err = e.capsule_error_m[int(HumanPart::left_forearm)];
  const double head_err = e.capsule_error_m[int(HumanPart::torso_head)];
  ASSERT_GT(hand_err, head_err);
  cfg.error_budget_m = head_err;
  BodyEstimator<double> est2(cfg);
  calibrate(est2, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  feed(est2, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 10 * kMs, Eigen::Vector2d::Zero(), 0.02);
  est2.estimate(10 * kMs, e);
  EXPECT_DOUBLE_EQ(e.capsules[int(HumanPart::torso_head)].radius, cfg.radii.torso_radius_m);
  EXPECT_NEAR(e.capsules[int(HumanPart::left_forearm)].radius, cfg.radii.forearm_radius_m + hand_err - head_err, 1e-15);
  EXPECT_DOUBLE_EQ(e.error_bound_m, hand_err);
}

/// A stale sensor's segment is a sphere that holds every pose it could be in.
TEST(BodyEstimate, AStaleSegmentIsASphereHoldingEveryPoseItCouldTake) {
  Rng rng(7);
  BodyEstimateConfig<double> cfg;
  const HumanBodyDims<double> d = cfg.body;
  const HumanDimensions<double> r = cfg.radii;
  int checked = 0;
  for (int stale : {int(ImuSite::right_forearm), int(ImuSite::left_upper_arm), int(ImuSite::chest)}) {
    const Suit suit = random_suit(rng, 0.0, 0.0);
    BodyEstimator<double> est(cfg);
    calibrate(est, suit, CalibrationPose::n_pose, 0.4, 0.0, rng);
    Truth t = calibration_truth(CalibrationPose::n_pose, 0.4, 0.0, rng);
    t.base = Eigen::Vector2d(1.0, 0.5);
    // The stale sensor's last sample is at 0; the others keep coming.
    const std::int64_t now = cfg.imu_timeout_ns + 10 * kMs;
    feed(est, suit, t, now, Eigen::Vector2d::Zero(), 0.0, false, stale);
    BodyEstimate<double> e;
    est.estimate(now, e);
    // How long it has been past its timeout: the cell's sensor_lost clock.
    EXPECT_EQ(e.stale_sensor_ns, now - cfg.imu_timeout_ns);
    BodyEstimate<double> fresh;
    est.estimate(cfg.imu_timeout_ns, fresh);
    EXPECT_EQ(fresh.stale_sensor_ns, 0) << "at its timeout a sensor is not stale yet";
    std::vector<int> caps;
    if (stale == int(ImuSite::right_forearm)) caps = {int(HumanPart::right_forearm)};
    if (stale == int(ImuSite::left_upper_arm)) caps = {int(HumanPart::left_upper_arm), int(HumanPart::left_forearm)};
    if (stale == int(ImuSite::chest)) caps = {0, 1, 2, 3, 4};
    for (int c = 0; c < kHumanCapsules; ++c) {
      const bool in = std::find(caps.begin(), caps.end(), c) != caps.end();
      EXPECT_EQ(e.state[c], in ? SegmentState::conservative : SegmentState::measured) << "stale " << stale;
      if (in) {
        EXPECT_EQ(e.capsules[c].a, e.capsules[c].b);
      }
    }
    // Whatever the stale segment (and, for the chest, the whole upper body)
    // does, every true capsule is inside the sphere: both axis ends within
    // the sphere's radius less the true capsule's.
    for (int trial = 0; trial < 500; ++trial) {
      Truth u = t;
      if (stale == int(ImuSite::right_forearm)) u.fore[1] = rng.rotation();
      if (stale == int(ImuSite::left_upper_arm)) {
        u.upper[0] = rng.rotation();
        u.fore[0] = rng.rotation();
      }
      if (stale == int(ImuSite::chest)) {
        u.chest = rng.rotation();
        for (int s = 0; s < 2; ++s) {
          u.upper[s] = rng.rotation();
          u.fore[s] = rng.rotation();
        }
      }
      const std::array<V3, kBodyPoints> p = truth_points(d, cfg.floor_z_m, u);
      const std::array<std::array<int, 2>, kHumanCapsules> ends = {{{2, 3}, {3, 4}, {5, 6}, {6, 7}, {0, 1}}};
      const std::array<double, kHumanCapsules> radius = {r.upper_arm_radius_m, r.forearm_radius_m, r.upper_arm_radius_m,
                                                         r.forearm_radius_m, r.torso_radius_m};
      for (int c : caps) {
        for (int end : ends[c]) {
          ASSERT_LE((p[end] - e.capsules[c].a).norm() + radius[c], e.capsules[c].radius + 1e-12)
              << "stale " << stale << " capsule " << c;
        }
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 500 * (1 + 2 + 5));
}

TEST(BodyEstimate, ASensorAbsentAtCalibrationStaysUncalibratedAndNoChestNoCalibration) {
  Rng rng(8);
  const Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est;
  // Nothing calibrated: the whole body is one sphere.
  feed(est, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 0, Eigen::Vector2d::Zero(), 0.0);
  BodyEstimate<double> e;
  est.estimate(0, e);
  ASSERT_TRUE(e.valid);
  for (int c = 0; c < kHumanCapsules; ++c) EXPECT_EQ(e.state[c], SegmentState::uncalibrated);
  EXPECT_GT(e.capsules[0].radius, 1.2);

  BodyEstimator<double> no_chest;
  feed(no_chest, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 0, Eigen::Vector2d::Zero(), 0.0, false,
       int(ImuSite::chest));
  EXPECT_EQ(no_chest.calibrate(0.0, 0), CalibrationStatus::no_chest);
  EXPECT_FALSE(no_chest.calibrated());
  EXPECT_EQ(no_chest.calibrate(std::nan(""), 0), CalibrationStatus::bad_heading);

  BodyEstimator<double> partial;
  calibrate(partial, suit, CalibrationPose::n_pose, 0.0, 0.0, rng, int(ImuSite::left_forearm));
  feed(partial, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 10 * kMs, Eigen::Vector2d::Zero(), 0.0);
  partial.estimate(10 * kMs, e);
  EXPECT_EQ(e.state[int(HumanPart::left_forearm)], SegmentState::uncalibrated);
  EXPECT_EQ(e.state[int(HumanPart::left_upper_arm)], SegmentState::measured);
  EXPECT_EQ(e.state[int(HumanPart::right_forearm)], SegmentState::measured);
}

TEST(BodyEstimate, AStaleBaseHoldsItsPositionAndGrowsAtWalkingSpeed) {
  Rng rng(9);
  BodyEstimateConfig<double> cfg;
  cfg.heading_drift_rate_rad_s = cfg.relative_drift_rate_rad_s = 0;  // the bound stays the same over time
  const Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est(cfg);
  calibrate(est, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  Truth t = calibration_truth(CalibrationPose::n_pose, 0, 0, rng);
  t.base = Eigen::Vector2d(1.5, 0.0);
  const Eigen::Vector2d v(-0.8, 0.0);
  feed(est, suit, t, 100 * kMs, v, 0.0);
  BodyEstimate<double> fresh, stale;
  // Fresh: predicted along the track's velocity.
  est.estimate(200 * kMs, fresh);
  EXPECT_TRUE(fresh.base_fresh);
  EXPECT_NEAR(fresh.point[0].x(), 1.5 - 0.8 * 0.1, 1e-12);
  EXPECT_EQ(fresh.inflation_m, 0.0);
  // Stale (the IMUs keep coming): held at the last position, every radius
  // grown by 1.6 m/s x the base's age.
  for (int k = 1; k <= 8; ++k) {
    for (int i = 0; i < kBodyImus; ++i) (void)est.imu(ImuSite(i), suit.report(i, t.at(i), false), (100 + 50 * k) * kMs);
  }
  est.estimate(500 * kMs, stale);
  EXPECT_FALSE(stale.base_fresh);
  EXPECT_EQ(stale.base_age_ns, 400 * kMs);
  EXPECT_NEAR(stale.point[0].x(), 1.5, 1e-12);
  EXPECT_NEAR(stale.inflation_m, 1.6 * 0.4, 1e-12);
  for (int c = 0; c < kHumanCapsules; ++c) {
    EXPECT_NEAR(stale.capsules[c].radius - fresh.capsules[c].radius, 1.6 * 0.4, 1e-12) << c;
  }
  // No base ever: no body.
  BodyEstimator<double> none;
  BodyEstimate<double> e;
  none.estimate(0, e);
  EXPECT_FALSE(e.valid);
  CapsuleSet<double, 8> set;
  EXPECT_FALSE(append_body_estimate(e, 3, set));
  EXPECT_TRUE(append_body_estimate(stale, 3, set));
  EXPECT_EQ(set.size(), 5);
  EXPECT_EQ(set.body(4), 3);
  EXPECT_FALSE(append_body_estimate(stale, 3, set));  // 10 > 8
}

/// The navigation heading drifts; walking resets it; the bound holds all along.
TEST(BodyEstimate, HeadingDriftIsBoundedAndCorrectedWhileWalking) {
  Rng rng(10);
  BodyEstimateConfig<double> cfg;
  cfg.heading_drift_rate_rad_s = 0.01;  // fast, for a short test
  cfg.relative_drift_rate_rad_s = 0.0;
  cfg.imu_angle_error_rad = 0.0;
  cfg.calibration_pose_error_rad = 0.0;
  cfg.nav_heading_error_rad = 0.0;
  cfg.walk_heading_error_rad = 0.05;
  const HumanBodyDims<double> d = cfg.body;
  Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est(cfg);
  calibrate(est, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  const double drift = 0.009;  // rad/s, within the configured rate
  double worst_before = 0, worst_after = 0, worst_ratio = 0;
  int resets_seen_at = -1;
  Eigen::Vector2d p(0.0, 0.0);
  for (int k = 1; k <= 6000; ++k) {  // 60 s at 100 Hz
    const std::int64_t now = k * 10 * kMs;
    const double ts = double(now) * 1e-9;
    suit.nav_heading = drift * ts;
    // Standing for 20 s, then walking in a square, facing the way within 0.04 rad.
    Eigen::Vector2d v = Eigen::Vector2d::Zero();
    if (ts > 20) {
      const double dir = 1.5707963 * std::floor((ts - 20) / 8);
      v = 1.0 * Eigen::Vector2d(std::cos(dir), std::sin(dir));
    }
    p += v * 0.01;
    Truth t = calibration_truth(CalibrationPose::n_pose, 0, 0, rng);
    const double facing = v.norm() > 0 ? std::atan2(v.y(), v.x()) + 0.04 * std::sin(ts) : 0.0;
    t.chest = yaw(facing);
    t.upper[0] = t.fore[0] = t.upper[1] = t.fore[1] = yaw(facing);
    t.base = p;
    feed(est, suit, t, now, v, 0.0);
    BodyEstimate<double> e;
    est.estimate(now, e);
    const std::array<V3, kBodyPoints> want = truth_points(d, cfg.floor_z_m, t);
    for (int q = 0; q < kBodyPoints; ++q) {
      const double err = (e.point[q] - want[q]).norm();
      ASSERT_LE(err, e.point_error_m[q] + 1e-12) << "t " << ts << " point " << q;
      if (e.point_error_m[q] > 0) worst_ratio = std::max(worst_ratio, err / e.point_error_m[q]);
      double& worst = est.counters().heading_resets == 0 ? worst_before : worst_after;
      worst = std::max(worst, err);
    }
    if (resets_seen_at < 0 && est.counters().heading_resets > 0) resets_seen_at = k;
  }
  // The bound passes walk_heading_error (0.05) at 5 s; the first walk of a
  // whole second starts at 20 s.
  ASSERT_GT(resets_seen_at, 0);
  EXPECT_GE(resets_seen_at * 10, 21000);
  EXPECT_LE(resets_seen_at * 10, 21500);
  EXPECT_GE(est.counters().heading_resets, 3u);
  EXPECT_LT(worst_after, worst_before);
  std::printf(
      "heading drift 0.009 rad/s: %llu resets, first at %.2f s; worst hand error before %.3f m, after %.3f m; "
      "worst error / bound %.3f\n",
      static_cast<unsigned long long>(est.counters().heading_resets), resets_seen_at * 0.01, worst_before, worst_after,
      worst_ratio);
}

TEST(BodyEstimate, EndpointVelocitiesMatchTheMotion) {
  Rng rng(12);
  BodyEstimateConfig<double> cfg;
  cfg.nav_heading_rad = 0.2;
  const HumanBodyDims<double> d = cfg.body;
  const Suit suit = random_suit(rng, 0.2, 0.0);
  BodyEstimator<double> est(cfg);
  calibrate(est, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  // The right arm swings forward about the shoulder at 2 rad/s, the forearm
  // bends at a further 1 rad/s, the chest turns at 0.5 rad/s; the base walks.
  auto truth_at = [&](double ts) {
    Truth t = calibration_truth(CalibrationPose::n_pose, 0, 0, rng);
    t.chest = yaw(0.5 * ts);
    t.upper[1] = t.chest * Qd(Eigen::AngleAxisd(-2.0 * ts, V3::UnitY()));
    t.fore[1] = t.upper[1] * Qd(Eigen::AngleAxisd(-1.0 * ts, V3::UnitY()));
    t.upper[0] = t.fore[0] = t.chest;
    t.base = Eigen::Vector2d(0.3 * ts, 1.0);
    return t;
  };
  const double h = 1e-3;
  for (int k = 10; k < 15; ++k) {
    const double ts = 0.1 * k;
    const auto t_ns = [](double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); };
    feed(est, suit, truth_at(ts - h), t_ns(ts - h), Eigen::Vector2d(0.3, 0), 0.0);
    feed(est, suit, truth_at(ts), t_ns(ts), Eigen::Vector2d(0.3, 0), 0.0);
    BodyEstimate<double> e;
    est.estimate(t_ns(ts), e);
    // Central differences of the true key points.
    const auto a = truth_points(d, 0, truth_at(ts - h)), b = truth_points(d, 0, truth_at(ts + h));
    const V3 v_hand = (b[int(BodyPoint::r_hand)] - a[int(BodyPoint::r_hand)]) / (2 * h);
    const V3 v_head = (b[int(BodyPoint::head_top)] - a[int(BodyPoint::head_top)]) / (2 * h);
    EXPECT_LT((e.vel_b[int(HumanPart::right_forearm)] - v_hand).norm(), 0.01 * v_hand.norm()) << ts;
    EXPECT_LT((e.vel_b[int(HumanPart::torso_head)] - v_head).norm(), 0.01 * v_head.norm() + 1e-6) << ts;
    EXPECT_GT(v_hand.norm(), 0.9);
  }
}

TEST(BodyEstimate, BadSamplesAreRejectedCountedAndChangeNothing) {
  Rng rng(13);
  const Suit suit = random_suit(rng, 0.0, 0.0);
  BodyEstimator<double> est;
  calibrate(est, suit, CalibrationPose::n_pose, 0.0, 0.0, rng);
  feed(est, suit, calibration_truth(CalibrationPose::n_pose, 0, 0, rng), 10 * kMs, Eigen::Vector2d(0.1, 0), 0.01);
  BodyEstimate<double> before, after;
  est.estimate(20 * kMs, before);
  const double nan = std::nan("");
  const double inf = INFINITY;
  EXPECT_EQ(est.imu(ImuSite::chest, Quat<double>(nan, 0, 0, 0), 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.imu(ImuSite::chest, Quat<double>(inf, 0, 0, 0), 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.imu(ImuSite::chest, Quat<double>(0.5, 0, 0, 0), 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.imu(ImuSite::chest, Quat<double>(0, 0, 0, 0), 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.imu(ImuSite::chest, Quat<double>(1, 0, 0, 0), 5 * kMs), SampleStatus::out_of_order);
  EXPECT_EQ(est.imu(ImuSite(7), Quat<double>(1, 0, 0, 0), 15 * kMs), SampleStatus::bad_site);
  EXPECT_EQ(est.imu(ImuSite(-1), Quat<double>(1, 0, 0, 0), 15 * kMs), SampleStatus::bad_site);
  EXPECT_EQ(est.base(Eigen::Vector2d(nan, 0), Eigen::Vector2d::Zero(), 0.0, 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.base(Eigen::Vector2d(0, 0), Eigen::Vector2d(0, inf), 0.0, 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.base(Eigen::Vector2d(2e6, 0), Eigen::Vector2d::Zero(), 0.0, 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.base(Eigen::Vector2d(0, 0), Eigen::Vector2d::Zero(), -0.1, 15 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.base(Eigen::Vector2d(0, 0), Eigen::Vector2d::Zero(), 0.0, 5 * kMs), SampleStatus::out_of_order);
  EXPECT_EQ(est.counters().rejected_samples, 7u);
  EXPECT_EQ(est.counters().rejected_base, 5u);
  est.estimate(20 * kMs, after);
  for (int p = 0; p < kBodyPoints; ++p) EXPECT_EQ(before.point[p], after.point[p]);
  for (int c = 0; c < kHumanCapsules; ++c) EXPECT_EQ(before.capsules[c].radius, after.capsules[c].radius);
}

TEST(BodyEstimate, ArbitraryInputNeverGivesANonFiniteCapsule) {
  std::mt19937_64 g(14);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  BodyEstimator<float> est;
  std::int64_t t = 0;
  int accepted = 0;
  for (int k = 0; k < 20000; ++k) {
    t += std::uniform_int_distribution<std::int64_t>(-2 * kMs, 30 * kMs)(g);
    const int what = pick(g);
    const float scale = what == 5 ? 1e30f : 1.0f;  // 4 and 5: not normalised, 5 far from it
    if (what < 6) {
      Quat<float> q(float(u(g)) * scale, float(u(g)), float(u(g)), float(u(g)));
      if (what < 4) q.normalize();
      accepted += est.imu(ImuSite(what % 5), q, t) == SampleStatus::accepted;
    } else if (what < 8) {
      accepted += est.base(Vec2<float>(float(u(g)) * 5, float(u(g)) * 5), Vec2<float>(float(u(g)), float(u(g))), 0.05f,
                           t) == SampleStatus::accepted;
    } else {
      (void)est.calibrate(float(u(g)) * 4, t);
    }
    BodyEstimate<float> e;
    est.estimate(t, e);
    if (!e.valid) continue;
    for (const Capsule<float>& c : e.capsules) {
      ASSERT_TRUE(all_finite(c.a) && all_finite(c.b) && std::isfinite(c.radius)) << k;
      ASSERT_EQ(validate(c), DistanceStatus::ok);
    }
    for (int c = 0; c < kHumanCapsules; ++c) ASSERT_TRUE(all_finite(e.vel_a[c]) && all_finite(e.vel_b[c]));
  }
  EXPECT_GT(accepted, 5000);
}

TEST(BodyEstimate, TwoEstimatorsFedTheSameAreBitwiseEqual) {
  auto run = [](std::array<double, 64>& out) {
    Rng rng(15);
    const Suit suit = random_suit(rng, 0.3, 0.01);
    BodyEstimator<double> est;
    calibrate(est, suit, CalibrationPose::t_pose, 1.0, 0.02, rng);
    BodyEstimate<double> e;
    for (int k = 1; k < 200; ++k) {
      Truth t;
      t.chest = rng.rotation();
      for (int s = 0; s < 2; ++s) t.upper[s] = t.fore[s] = rng.rotation();
      t.base = Eigen::Vector2d(rng.uni(-1, 1), rng.uni(-1, 1));
      feed(est, suit, t, k * 10 * kMs, Eigen::Vector2d(0.5, 0.5), 0.03);
      est.estimate(k * 10 * kMs + 3 * kMs, e);
    }
    int n = 0;
    for (int p = 0; p < kBodyPoints; ++p)
      for (int i = 0; i < 3; ++i) out[n++] = e.point[p][i];
    for (int c = 0; c < kHumanCapsules; ++c) out[n++] = e.capsules[c].radius;
    for (int c = 0; c < kHumanCapsules; ++c) out[n++] = e.vel_b[c].x();
    out[n++] = e.error_bound_m;
  };
  std::array<double, 64> a{}, b{};
  run(a);
  run(b);
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof a), 0);
}

/// validate() of a default configuration after `change`.
template <typename Config, typename Change>
auto validate_changed(Change change) {
  Config c;
  change(c);
  return validate(c).field;
}

TEST(BodyEstimate, ConfigurationErrorsNameTheirField) {
  using F = BodyConfigField;
  auto with = [](auto change) { return validate_changed<BodyEstimateConfig<double>>(change); };
  EXPECT_TRUE(validate(BodyEstimateConfig<double>{}).ok());
  EXPECT_EQ(with([](auto& c) { c.body.upper_arm_m = 0; }), F::body);
  EXPECT_EQ(with([](auto& c) { c.body.shoulder_height_m = 0.5; }), F::body);
  EXPECT_EQ(with([](auto& c) { c.body.head_top_height_m = std::nan(""); }), F::body);
  EXPECT_EQ(with([](auto& c) { c.radii.forearm_radius_m = -0.1; }), F::radii);
  EXPECT_EQ(with([](auto& c) { c.floor_z_m = INFINITY; }), F::floor_z);
  EXPECT_EQ(with([](auto& c) { c.nav_heading_rad = std::nan(""); }), F::nav_heading);
  EXPECT_EQ(with([](auto& c) { c.imu_angle_error_rad = -1; }), F::angle_errors);
  EXPECT_EQ(with([](auto& c) { c.heading_drift_rate_rad_s = std::nan(""); }), F::angle_errors);
  EXPECT_EQ(with([](auto& c) { c.walk_window_ns = 0; }), F::walk);
  EXPECT_EQ(with([](auto& c) { c.imu_timeout_ns = -5; }), F::timeouts);
  EXPECT_EQ(with([](auto& c) { c.walking_speed_mps = 0; }), F::walking_speed);
  EXPECT_EQ(with([](auto& c) { c.error_budget_m = -0.01; }), F::error_budget);
  BodyEstimateConfig<double> bad;
  bad.walking_speed_mps = 0;
  const BodyEstimator<double> est(bad);
  EXPECT_FALSE(est.ok());
  EXPECT_EQ(est.config().walking_speed_mps, 1.6);  // the defaults, not the bad value
}

// ---- A six-degree-of-freedom tracker (core/tracker_body.hpp) --------------
// The same truths, reported as a Polhemus-style tracker would: each sensor's
// position and orientation in the source's frame, the sensor strapped on
// its segment through an unknown rotation and up to mount_error_m from its
// commissioned place.

/// The key points each segment runs between (BodyPoint), by ImuSite.
constexpr std::array<int, kBodyImus> kProximal = {2, 3, 5, 6, 0};
constexpr std::array<int, kBodyImus> kDistal = {3, 4, 6, 7, 1};

struct TrackerRig {
  Qd src_q = Qd::Identity();
  V3 src_p = V3::Zero();
  std::array<Qd, kBodyImus> turn_inv;  ///< segment-to-sensor (M^-1)
  std::array<V3, kBodyImus> mount;     ///< the sensor's true place in the segment frame
  double pos_error = 0, angle_error = 0;
  Rng* rng = nullptr;
  void report(int site, const Truth& t, const std::array<V3, kBodyPoints>& pts, V3& p, Qd& q) const {
    const Qd& r = t.at(site);
    const V3 world = pts[kProximal[site]] + r * mount[site];
    p = src_q.conjugate() * (world - src_p) + rng->unit() * rng->uni(0, pos_error);
    q = rng->small(angle_error) * src_q.conjugate() * r * turn_inv[site];
  }
};

/// A rig whose errors are `scale` times what cfg allows (its source and
/// commissioned mounts are copied into cfg).
TrackerRig random_rig(Rng& rng, TrackerBodyConfig<double>& cfg, double scale) {
  TrackerRig g;
  g.src_q = rng.rotation();
  g.src_p = V3(rng.uni(-2, 2), rng.uni(-2, 2), rng.uni(-1, 1));
  cfg.source_orientation = g.src_q;
  cfg.source_position_m = g.src_p;
  for (int i = 0; i < kBodyImus; ++i) {
    g.turn_inv[i] = rng.rotation();
    g.mount[i] = cfg.mount_m[i] + rng.unit() * rng.uni(0, scale * cfg.mount_error_m);
  }
  g.pos_error = scale * cfg.position_error_m;
  g.angle_error = scale * cfg.angle_error_rad;
  g.rng = &rng;
  return g;
}

template <typename S>
void feed_tracker(TrackerBodyEstimator<S>& est, const TrackerRig& g, const Truth& t, double floor_z, std::int64_t t_ns,
                  bool flip = false, unsigned skip_mask = 0) {
  const std::array<V3, kBodyPoints> pts = truth_points(HumanBodyDims<double>{}, floor_z, t);
  for (int i = 0; i < kBodyImus; ++i) {
    if ((skip_mask >> i) & 1u) continue;
    V3 p;
    Qd q;
    g.report(i, t, pts, p, q);
    if (flip) q.coeffs() = -q.coeffs();
    ASSERT_EQ(est.pose(ImuSite(i), p.cast<S>(), q.cast<S>(), t_ns), SampleStatus::accepted);
  }
}

template <typename S>
void calibrate_tracker(TrackerBodyEstimator<S>& est, const TrackerRig& g, CalibrationPose pose, double heading,
                       double pose_error, Rng& rng, int skip = -1) {
  Truth t = calibration_truth(pose, heading, pose_error, rng);
  t.base = Eigen::Vector2d(rng.uni(-2, 2), rng.uni(-2, 2));
  feed_tracker(est, g, t, -0.65, 0, false, skip < 0 ? 0u : 1u << skip);
  ASSERT_EQ(est.calibrate(S(heading), 0), CalibrationStatus::ok);
}

template <typename S>
void tracker_exact_data_gives_the_pose(CalibrationPose cal_pose) {
  Rng rng(23);
  double worst = 0;
  for (int trial = 0; trial < 300; ++trial) {
    TrackerBodyConfig<double> cd;
    cd.calibration_pose = cal_pose;
    const TrackerRig g = random_rig(rng, cd, 0.0);
    TrackerBodyConfig<S> cfg;
    cfg.calibration_pose = cal_pose;
    cfg.source_orientation = cd.source_orientation.template cast<S>();
    cfg.source_position_m = cd.source_position_m.template cast<S>();
    TrackerBodyEstimator<S> est(cfg);
    ASSERT_TRUE(est.ok());
    calibrate_tracker(est, g, cal_pose, rng.uni(-3, 3), 0.0, rng);
    const Truth t = random_truth(rng);
    feed_tracker(est, g, t, -0.65, 20 * kMs, trial % 2 == 1);
    BodyEstimate<S> e;
    est.estimate(20 * kMs, e);
    ASSERT_TRUE(e.valid);
    const std::array<V3, kBodyPoints> want = truth_points(HumanBodyDims<double>{}, -0.65, t);
    for (int i = 0; i < kBodyImus; ++i) {
      EXPECT_EQ(e.state[i], SegmentState::measured);
      worst = std::max(worst, (e.capsules[i].a.template cast<double>() - want[kProximal[i]]).norm());
      worst = std::max(worst, (e.capsules[i].b.template cast<double>() - want[kDistal[i]]).norm());
    }
    for (int p = 0; p < kBodyPoints; ++p) {
      worst = std::max(worst, (e.point[p].template cast<double>() - want[p]).norm());
    }
  }
  EXPECT_LT(worst, 100 * tolerance<S>());
  std::printf("tracker, exact data, %s, %s: worst endpoint error %.3g m over 300 poses\n",
              std::is_same_v<S, float> ? "float" : "double", cal_pose == CalibrationPose::n_pose ? "N-pose" : "T-pose",
              worst);
}

TEST(TrackerBody, ExactDataGivesThePoseNPoseDouble) {
  tracker_exact_data_gives_the_pose<double>(CalibrationPose::n_pose);
}
TEST(TrackerBody, ExactDataGivesThePoseTPoseDouble) {
  tracker_exact_data_gives_the_pose<double>(CalibrationPose::t_pose);
}
TEST(TrackerBody, ExactDataGivesThePoseFloat) { tracker_exact_data_gives_the_pose<float>(CalibrationPose::n_pose); }

/// Runs 2000 random trials with errors `scale` times the model's; returns
/// the endpoints beyond their bound and the worst error / bound.
std::pair<int, double> tracker_trials(double scale, std::uint64_t seed) {
  Rng rng(seed);
  int beyond = 0;
  double worst_ratio = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    TrackerBodyConfig<double> cfg;
    const TrackerRig g = random_rig(rng, cfg, scale);
    const CalibrationPose cp = trial % 2 ? CalibrationPose::t_pose : CalibrationPose::n_pose;
    cfg.calibration_pose = cp;
    TrackerBodyEstimator<double> est(cfg);
    EXPECT_TRUE(est.ok());
    calibrate_tracker(est, g, cp, rng.uni(-3, 3), scale * cfg.calibration_pose_error_rad, rng);
    const Truth t = random_truth(rng);
    feed_tracker(est, g, t, -0.65, 30 * kMs);
    BodyEstimate<double> e;
    est.estimate(30 * kMs, e);
    const std::array<V3, kBodyPoints> want = truth_points(cfg.body, -0.65, t);
    for (int i = 0; i < kBodyImus; ++i) {
      const double err =
          std::max((e.capsules[i].a - want[kProximal[i]]).norm(), (e.capsules[i].b - want[kDistal[i]]).norm());
      if (err > e.capsule_error_m[i] + 1e-12) ++beyond;
      worst_ratio = std::max(worst_ratio, err / e.capsule_error_m[i]);
    }
  }
  return {beyond, worst_ratio};
}

TEST(TrackerBody, TheBoundCoversEveryEndpointUnderTheConfiguredErrors) {
  const auto [beyond, ratio] = tracker_trials(1.0, 5);
  EXPECT_EQ(beyond, 0);
  EXPECT_GT(ratio, 0.3);  // the bound is not vacuous
  // The check can fail: three times the model's errors break the bound.
  const auto [beyond3, ratio3] = tracker_trials(3.0, 5);
  EXPECT_GT(beyond3, 0);
  const TrackerBodyConfig<double> c;
  std::printf(
      "tracker bound: worst error / bound %.3f within the model (0 of 10000 endpoints beyond); at 3x the "
      "errors %d beyond (worst %.2f); largest capsule bound %.4f m\n",
      ratio, beyond3, ratio3, tracker_capsule_bound_max(c));
}

TEST(TrackerBody, TheBoundIsTheDocumentedFormulaAndOnlyItsExcessInflates) {
  Rng rng(8);
  TrackerBodyConfig<double> cfg;
  cfg.error_budget_m = 0.02;
  const TrackerRig g = random_rig(rng, cfg, 0.0);
  TrackerBodyEstimator<double> est(cfg);
  calibrate_tracker(est, g, CalibrationPose::n_pose, 0.4, 0.0, rng);
  feed_tracker(est, g, random_truth(rng), -0.65, 10 * kMs);
  BodyEstimate<double> e;
  est.estimate(10 * kMs, e);
  const double theta = 2 * cfg.angle_error_rad + cfg.calibration_pose_error_rad;
  const double e0 = cfg.position_error_m + cfg.mount_error_m;
  const HumanBodyDims<double> d = cfg.body;
  const std::array<double, kBodyImus> len = {d.upper_arm_m, d.forearm_m, d.upper_arm_m, d.forearm_m,
                                             d.head_top_height_m - d.torso_bottom_height_m};
  const HumanDimensions<double> r{};
  const std::array<double, kBodyImus> radius = {r.upper_arm_radius_m, r.forearm_radius_m, r.upper_arm_radius_m,
                                                r.forearm_radius_m, r.torso_radius_m};
  double largest = 0;
  for (int i = 0; i < kBodyImus; ++i) {
    const V3 m = cfg.mount_m[i];
    const V3 end(0, 0, i == int(ImuSite::chest) ? len[i] : -len[i]);
    const double want = e0 + theta * std::max(m.norm(), (end - m).norm());
    EXPECT_NEAR(e.capsule_error_m[i], want, 1e-15);
    EXPECT_NEAR(e.capsules[i].radius, radius[i] + std::max(0.0, want - 0.02), 1e-15);
    largest = std::max(largest, want);
  }
  EXPECT_NEAR(tracker_capsule_bound_max(cfg), largest, 1e-15);
  EXPECT_NEAR(e.error_bound_m, largest, 1e-15);
  // The forearm and the upper arm at about 2.3 cm, the torso at 3.5 cm (the header's figures).
  EXPECT_NEAR(e.capsule_error_m[int(ImuSite::right_forearm)], 0.023, 0.001);
  EXPECT_NEAR(e.capsule_error_m[int(ImuSite::chest)], 0.035, 0.001);
}

/// The farthest a capsule reaches from `c`.
double reach_from(const Capsule<double>& k, const V3& c) {
  return std::max((k.a - c).norm(), (k.b - c).norm()) + k.radius;
}

TEST(TrackerBody, AStaleSegmentIsASphereHoldingEveryPlaceItCouldBe) {
  Rng rng(17);
  TrackerBodyConfig<double> cfg;
  const HumanDimensions<double> r{};
  const std::array<double, kBodyImus> radius = {r.upper_arm_radius_m, r.forearm_radius_m, r.upper_arm_radius_m,
                                                r.forearm_radius_m, r.torso_radius_m};
  int checked = 0;
  for (int trial = 0; trial < 500; ++trial) {
    const TrackerRig g = random_rig(rng, cfg, 1.0);
    TrackerBodyEstimator<double> est(cfg);
    calibrate_tracker(est, g, CalibrationPose::n_pose, rng.uni(-3, 3), cfg.calibration_pose_error_rad, rng);
    Truth t = random_truth(rng);
    feed_tracker(est, g, t, -0.65, 10 * kMs);
    // Then the person moves and only some sensors report: the others go
    // stale. The stale segments may be anywhere now; the hip may have
    // walked up to walking speed x the chest's age.
    const int stale = trial % 4;  // 0: the right forearm, 1: the right upper arm, 2: both, 3: the chest
    const unsigned fa = 1u << int(ImuSite::right_forearm), ua = 1u << int(ImuSite::right_upper_arm);
    const unsigned mask = stale == 0 ? fa : stale == 1 ? ua : stale == 2 ? fa | ua : 1u << int(ImuSite::chest);
    const std::int64_t t1 = 10 * kMs + 2 * cfg.timeout_ns;
    Truth moved = t;
    if (mask & fa) moved.fore[1] = rng.rotation();
    if (mask & ua) moved.upper[1] = rng.rotation();
    if (stale == 3) {
      moved.chest = yaw(rng.uni(-3.1, 3.1)) * Qd(Eigen::AngleAxisd(rng.uni(0, 1.05), rng.unit()));
      const double walk = rng.uni(0, 0.99) * cfg.walking_speed_mps * 1e-9 * double(t1 - 10 * kMs);
      const double dir = rng.uni(-3.1, 3.1);
      moved.base += walk * Eigen::Vector2d(std::cos(dir), std::sin(dir));
    }
    feed_tracker(est, g, moved, -0.65, t1, false, mask);
    BodyEstimate<double> e;
    est.estimate(t1, e);
    ASSERT_TRUE(e.valid);
    EXPECT_EQ(e.stale_sensor_ns, t1 - 10 * kMs - cfg.timeout_ns);  // the cell's sensor_lost clock
    const std::array<V3, kBodyPoints> want = truth_points(cfg.body, -0.65, moved);
    for (int i = 0; i < kBodyImus; ++i) {
      if (e.state[i] == SegmentState::measured) continue;
      EXPECT_EQ(e.state[i], SegmentState::conservative);
      const Capsule<double> truth{want[kProximal[i]], want[kDistal[i]], radius[i]};
      EXPECT_LE(reach_from(truth, e.capsules[i].a), e.capsules[i].radius + 1e-12) << "trial " << trial << " site " << i;
      ++checked;
    }
  }
  EXPECT_GE(checked, 500);
}

TEST(TrackerBody, NotValidBeforeACalibrationWithTheChestAndAbsentSensorsStayUncalibrated) {
  Rng rng(3);
  TrackerBodyConfig<double> cfg;
  const TrackerRig g = random_rig(rng, cfg, 0.0);
  TrackerBodyEstimator<double> est(cfg);
  BodyEstimate<double> e;
  est.estimate(0, e);
  EXPECT_FALSE(e.valid);
  Truth t = calibration_truth(CalibrationPose::n_pose, 0.0, 0.0, rng);
  feed_tracker(est, g, t, -0.65, 0, false, 1u << int(ImuSite::chest));
  EXPECT_EQ(est.calibrate(0.0, 0), CalibrationStatus::no_chest);
  EXPECT_EQ(est.calibrate(std::nan(""), 0), CalibrationStatus::bad_heading);
  est.estimate(0, e);
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(est.counters().calibrations, 0u);
  // A fresh estimator calibrated without the left forearm: that segment is
  // a sphere until the next calibration, however it reports after.
  TrackerBodyEstimator<double> est2(cfg);
  calibrate_tracker(est2, g, CalibrationPose::n_pose, 0.0, 0.0, rng, int(ImuSite::left_forearm));
  feed_tracker(est2, g, t, -0.65, 10 * kMs);
  est2.estimate(10 * kMs, e);
  ASSERT_TRUE(e.valid);
  EXPECT_EQ(e.state[int(HumanPart::left_forearm)], SegmentState::uncalibrated);
  EXPECT_EQ(e.state[int(HumanPart::left_upper_arm)], SegmentState::measured);
  EXPECT_EQ(est2.counters().calibrations, 1u);
}

TEST(TrackerBody, BadSamplesAreRejectedCountedAndChangeNothing) {
  Rng rng(4);
  TrackerBodyConfig<double> cfg;
  const TrackerRig g = random_rig(rng, cfg, 0.0);
  TrackerBodyEstimator<double> est(cfg);
  calibrate_tracker(est, g, CalibrationPose::n_pose, 0.2, 0.0, rng);
  feed_tracker(est, g, random_truth(rng), -0.65, 10 * kMs);
  BodyEstimate<double> before, after;
  est.estimate(15 * kMs, before);
  const std::uint64_t accepted = est.counters().samples;
  const V3 ok_p(0.1, 0.2, 0.3);
  const Qd ok_q = Qd::Identity();
  EXPECT_EQ(est.pose(ImuSite::chest, V3(std::nan(""), 0, 0), ok_q, 20 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.pose(ImuSite::chest, V3(1e9, 0, 0), ok_q, 20 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.pose(ImuSite::chest, ok_p, Qd(2, 0, 0, 0), 20 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.pose(ImuSite::chest, ok_p, Qd(INFINITY, 0, 0, 0), 20 * kMs), SampleStatus::bad_value);
  EXPECT_EQ(est.pose(ImuSite::chest, ok_p, ok_q, 5 * kMs), SampleStatus::out_of_order);
  EXPECT_EQ(est.pose(ImuSite(7), ok_p, ok_q, 20 * kMs), SampleStatus::bad_site);
  EXPECT_EQ(est.pose(ImuSite(-1), ok_p, ok_q, 20 * kMs), SampleStatus::bad_site);
  EXPECT_EQ(est.counters().rejected_samples, 7u);
  EXPECT_EQ(est.counters().samples, accepted);
  est.estimate(15 * kMs, after);
  for (int k = 0; k < kHumanCapsules; ++k) {
    EXPECT_EQ(std::memcmp(&before.capsules[k], &after.capsules[k], sizeof(Capsule<double>)), 0);
  }
}

TEST(TrackerBody, EndpointVelocitiesMatchTheMotion) {
  Rng rng(9);
  TrackerBodyConfig<double> cfg;
  const TrackerRig g = random_rig(rng, cfg, 0.0);
  TrackerBodyEstimator<double> est(cfg);
  calibrate_tracker(est, g, CalibrationPose::n_pose, 0.0, 0.0, rng);
  // Every segment turning at its own rate, the body walking.
  const Truth t0 = random_truth(rng);
  std::array<V3, kBodyImus> w;
  for (V3& x : w) x = rng.unit() * rng.uni(0.5, 3.0);
  const Eigen::Vector2d v(0.8, -0.4);
  auto at = [&](double s) {
    Truth t = t0;
    t.upper[0] = Qd(Eigen::AngleAxisd(w[0].norm() * s, w[0].normalized())) * t0.upper[0];
    t.fore[0] = Qd(Eigen::AngleAxisd(w[1].norm() * s, w[1].normalized())) * t0.fore[0];
    t.upper[1] = Qd(Eigen::AngleAxisd(w[2].norm() * s, w[2].normalized())) * t0.upper[1];
    t.fore[1] = Qd(Eigen::AngleAxisd(w[3].norm() * s, w[3].normalized())) * t0.fore[1];
    t.chest = Qd(Eigen::AngleAxisd(w[4].norm() * s, w[4].normalized())) * t0.chest;
    t.base = t0.base + v * s;
    return t;
  };
  const double h = 0.001;
  feed_tracker(est, g, at(0.0), -0.65, 100 * kMs);
  feed_tracker(est, g, at(h), -0.65, 101 * kMs);
  BodyEstimate<double> e;
  est.estimate(101 * kMs, e);
  const auto p0 = truth_points(cfg.body, -0.65, at(h - 1e-6));
  const auto p1 = truth_points(cfg.body, -0.65, at(h + 1e-6));
  double worst = 0;
  for (int i = 0; i < kBodyImus; ++i) {
    const V3 va = (p1[kProximal[i]] - p0[kProximal[i]]) / 2e-6;
    const V3 vb = (p1[kDistal[i]] - p0[kDistal[i]]) / 2e-6;
    worst = std::max({worst, (e.vel_a[i] - va).norm() / std::max(1.0, va.norm()),
                      (e.vel_b[i] - vb).norm() / std::max(1.0, vb.norm())});
  }
  // One 1 ms step of a rotation at up to 3 rad/s: the chord's velocity is
  // the mid-step one, within a few per cent of the end's.
  EXPECT_LT(worst, 0.01);
}

TEST(TrackerBody, ArbitraryInputNeverGivesANonFiniteCapsule) {
  std::mt19937_64 g(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  TrackerBodyEstimator<float> est;
  std::int64_t t = 0;
  int accepted = 0, valid = 0;
  for (int k = 0; k < 20000; ++k) {
    t += std::uniform_int_distribution<std::int64_t>(-2 * kMs, 30 * kMs)(g);
    const int what = pick(g);
    if (what < 8) {
      // 0..3 unit quaternions near the origin, 4 not normalised, 5 far from
      // it, 6 a position at the accepted limit, 7 beyond it.
      const float scale = what == 5 ? 1e30f : 1.0f;
      const float reach = what == 6 ? 1000.0f : what == 7 ? 1e7f : 3.0f;
      Quat<float> q(float(u(g)) * scale, float(u(g)), float(u(g)), float(u(g)));
      if (what < 4 || what > 5) q.normalize();
      const Vec3<float> p(float(u(g)) * reach, float(u(g)) * reach, float(u(g)) * reach);
      accepted += est.pose(ImuSite(k % 5), p, q, t) == SampleStatus::accepted;
    } else {
      (void)est.calibrate(float(u(g)) * 4, t);
    }
    BodyEstimate<float> e;
    est.estimate(t, e);
    if (!e.valid) continue;
    ++valid;
    for (const Capsule<float>& c : e.capsules) {
      ASSERT_TRUE(all_finite(c.a) && all_finite(c.b) && std::isfinite(c.radius)) << k;
      ASSERT_EQ(validate(c), DistanceStatus::ok);
    }
    for (int c = 0; c < kHumanCapsules; ++c) ASSERT_TRUE(all_finite(e.vel_a[c]) && all_finite(e.vel_b[c]));
  }
  EXPECT_GT(accepted, 5000);
  EXPECT_GT(valid, 5000);
}

TEST(TrackerBody, TwoEstimatorsFedTheSameAreBitwiseEqual) {
  TrackerBodyConfig<double> cfg;
  BodyEstimate<double> a, b;
  for (int run = 0; run < 2; ++run) {
    Rng rng(31);
    TrackerBodyConfig<double> c = cfg;
    const TrackerRig g = random_rig(rng, c, 1.0);
    TrackerBodyEstimator<double> est(c);
    calibrate_tracker(est, g, CalibrationPose::t_pose, 1.0, c.calibration_pose_error_rad, rng);
    for (int k = 1; k < 20; ++k) feed_tracker(est, g, random_truth(rng), -0.65, k * 10 * kMs);
    est.estimate(200 * kMs, run == 0 ? a : b);
  }
  for (int k = 0; k < kHumanCapsules; ++k) {
    EXPECT_EQ(std::memcmp(&a.capsules[k], &b.capsules[k], sizeof(Capsule<double>)), 0);
    EXPECT_EQ(std::memcmp(&a.vel_b[k], &b.vel_b[k], sizeof(V3)), 0);
  }
}

TEST(TrackerBody, ConfigurationErrorsNameTheirField) {
  using F = TrackerConfigField;
  auto with = [](auto change) { return validate_changed<TrackerBodyConfig<double>>(change); };
  EXPECT_TRUE(validate(TrackerBodyConfig<double>{}).ok());
  EXPECT_EQ(with([](auto& c) { c.body.forearm_m = 0; }), F::body);
  EXPECT_EQ(with([](auto& c) { c.radii.torso_radius_m = -1; }), F::radii);
  EXPECT_EQ(with([](auto& c) { c.source_position_m.x() = std::nan(""); }), F::source);
  EXPECT_EQ(with([](auto& c) { c.source_orientation = Qd(2, 0, 0, 0); }), F::source);
  EXPECT_EQ(with([](auto& c) { c.mount_m[1] = V3(0, 0, -0.8); }), F::mount);
  EXPECT_EQ(with([](auto& c) { c.position_error_m = -0.001; }), F::errors);
  EXPECT_EQ(with([](auto& c) { c.angle_error_rad = 0.7; }), F::errors);
  EXPECT_EQ(with([](auto& c) { c.mount_error_m = INFINITY; }), F::errors);
  EXPECT_EQ(with([](auto& c) { c.timeout_ns = 0; }), F::timeout);
  EXPECT_EQ(with([](auto& c) { c.walking_speed_mps = 0; }), F::walking_speed);
  EXPECT_EQ(with([](auto& c) { c.error_budget_m = -1; }), F::error_budget);
  TrackerBodyConfig<double> bad;
  bad.timeout_ns = 0;
  const TrackerBodyEstimator<double> est(bad);
  EXPECT_FALSE(est.ok());
  EXPECT_EQ(est.config().timeout_ns, 100'000'000);
}

}  // namespace
