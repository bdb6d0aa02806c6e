// The cell's fixtures (core/fixtures.hpp): a segment's signed distance to
// a box against FCL (GJK) and a long-double reference, with degenerate
// cases (a point, a segment along a face, through an edge, inside); the
// limits on the command against finite differences of the distance along
// the gated command; validate()'s errors.
#include <gtest/gtest.h>

#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "sidestep/core/fixtures.hpp"
#include "sidestep/core/robot_model.hpp"

using namespace sidestep;

namespace {

constexpr std::uint64_t kSeed = 20261224;

Fixture<double> random_box(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), h(0.01, 0.4);
  Fixture<double> f;
  f.shape = FixtureShape::box;
  f.center_m = Vec3<double>(u(rng), u(rng), u(rng)) * 0.5;
  f.half_extent_m = Vec3<double>(h(rng), h(rng), h(rng));
  f.rotation = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  return f;
}

/// The signed distance from x to the box in long double, from its own
/// formula: outside, the norm of the clamped excess; inside, minus the
/// distance to the nearest face.
long double box_sd_ld(const Fixture<double>& f, const Vec3<double>& x) {
  long double p[3], q[3];
  for (int k = 0; k < 3; ++k) {
    long double s = 0;
    for (int j = 0; j < 3; ++j) s += (long double)f.rotation(j, k) * ((long double)x[j] - (long double)f.center_m[j]);
    p[k] = s;
    q[k] = std::fabs(p[k]) - (long double)f.half_extent_m[k];
  }
  long double out = 0;
  for (long double v : q) out += v > 0 ? v * v : 0;
  if (out > 0) return std::sqrt(out);
  return std::max({q[0], q[1], q[2]});
}

/// The minimum over the segment by dense sampling and a local refinement
/// (long double; an upper bound of the true minimum within 1e-12).
long double segment_box_ld(const Fixture<double>& f, const Vec3<double>& a, const Vec3<double>& b) {
  auto at = [&](long double t) {
    Vec3<double> x;
    for (int k = 0; k < 3; ++k) x[k] = double((long double)a[k] + t * ((long double)b[k] - (long double)a[k]));
    return box_sd_ld(f, x);
  };
  const int n = 4000;
  int best = 0;
  long double bd = at(0);
  for (int i = 1; i <= n; ++i) {
    const long double d = at((long double)i / n);
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  long double lo = std::max(0, best - 1) / (long double)n, hi = std::min(n, best + 1) / (long double)n;
  for (int i = 0; i < 200; ++i) {
    const long double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (at(m1) <= at(m2)) {
      hi = m2;
    } else {
      lo = m1;
    }
  }
  return std::min(bd, at((lo + hi) / 2));
}

double fcl_distance(const Fixture<double>& f, const Vec3<double>& a, const Vec3<double>& b, double r) {
  auto box = std::make_shared<fcl::Boxd>(2 * f.half_extent_m);
  fcl::Transform3d xb = fcl::Transform3d::Identity();
  xb.linear() = f.rotation;
  xb.translation() = f.center_m;
  const Eigen::Vector3d d = b - a;
  auto cap = std::make_shared<fcl::Capsuled>(r, d.norm());
  fcl::Transform3d xc = fcl::Transform3d::Identity();
  xc.translation() = 0.5 * (a + b);
  if (d.norm() > 0) xc.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d).toRotationMatrix();
  fcl::CollisionObjectd o1(box, xb), o2(cap, xc);
  fcl::DistanceRequestd req;
  req.enable_nearest_points = false;
  req.gjk_solver_type = fcl::GST_LIBCCD;
  req.distance_tolerance = 1e-9;
  fcl::DistanceResultd res;
  fcl::distance(&o1, &o2, req, res);
  return res.min_distance;
}

TEST(FixtureDistance, SegmentToBoxAgreesWithFclAndALongDoubleReference) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst_ref = 0, worst_fcl = 0, worst_normal = 0;
  int separated = 0, inside = 0;
  const int kCases = 4000;
  for (int i = 0; i < kCases; ++i) {
    const Fixture<double> f = random_box(rng);
    Vec3<double> a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
    switch (i % 6) {
      case 1:  // a point
        b = a;
        break;
      case 2: {  // along a face, just outside it, in the box's frame
        const Vec3<double> e = f.half_extent_m;
        const Vec3<double> la(u(rng) * 2 * e[0], u(rng) * 2 * e[1], e[2] + 1e-3 * std::abs(u(rng)));
        const Vec3<double> lb(u(rng) * 2 * e[0], u(rng) * 2 * e[1], la[2]);
        a = f.center_m + f.rotation * la;
        b = f.center_m + f.rotation * lb;
        break;
      }
      case 3: {  // through an edge's line
        const Vec3<double> e = f.half_extent_m;
        const Vec3<double> corner(e[0], e[1], 0);
        a = f.center_m + f.rotation * (corner + Vec3<double>(0.3, -0.3, 0.1));
        b = f.center_m + f.rotation * (corner + Vec3<double>(-0.3, 0.3, -0.1));
        break;
      }
      case 4:  // inside
        a = f.center_m + f.rotation * f.half_extent_m.cwiseProduct(Vec3<double>(u(rng), u(rng), u(rng)) * 0.9);
        b = f.center_m + f.rotation * f.half_extent_m.cwiseProduct(Vec3<double>(u(rng), u(rng), u(rng)) * 0.9);
        break;
      default:
        break;
    }
    const FixtureDistance<double> fd = segment_fixture_distance(a, b, f);
    const long double ref = segment_box_ld(f, a, b);
    worst_ref = std::max(worst_ref, double(std::fabs((long double)fd.distance - ref)));
    ASSERT_NEAR(fd.distance, double(ref), 1e-9) << "case " << i;
    // The point lies on the segment and the normal is unit; stepping along
    // it grows the distance at rate 1 (outside; inside, the face's normal).
    ASSERT_NEAR(fd.normal.norm(), 1.0, 1e-12);
    const double h = 1e-7;
    const double grown = double(box_sd_ld(f, Vec3<double>(fd.point + h * fd.normal)));
    worst_normal = std::max(worst_normal, std::abs((grown - fd.distance) / h - 1));
    if (fd.distance > 1e-6) {
      const double r = 0.02 * std::abs(u(rng));
      const double fcl = fcl_distance(f, a, b, r);
      if (fcl > 1e-6) {
        worst_fcl = std::max(worst_fcl, std::abs(fcl - (fd.distance - r)));
        ASSERT_NEAR(fcl, fd.distance - r, 1e-5) << "case " << i;  // GJK's own tolerance
        ++separated;
      }
    } else {
      ++inside;
    }
  }
  EXPECT_LT(worst_normal, 1e-5);
  EXPECT_GT(separated, kCases / 2);
  EXPECT_GT(inside, kCases / 10);
  std::printf(
      "segment-box: %d cases (%d separated, checked against FCL; %d touching or inside): worst %.2e m "
      "against long double, %.2e m against FCL, normal's rate off by %.2e\n",
      kCases, separated, inside, worst_ref, worst_fcl, worst_normal);
}

TEST(FixtureDistance, ACapsuleFixtureIsTheCapsuleDistance) {
  Fixture<double> f;
  f.shape = FixtureShape::capsule;
  f.capsule = Capsule<double>{Vec3<double>(0, 0, 0), Vec3<double>(1, 0, 0), 0.1};
  const FixtureDistance<double> fd = segment_fixture_distance(Vec3<double>(0.5, 0, 0.5), Vec3<double>(0.5, 0, 1), f);
  EXPECT_NEAR(fd.distance, 0.4, 1e-12);
  EXPECT_NEAR(fd.normal.z(), 1.0, 1e-12);
}

TEST(FixtureSetCheck, ErrorsAreNamed) {
  FixtureSet<double> set;
  int index = 0;
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::none);
  Fixture<double> box;
  box.half_extent_m = Vec3<double>(0.1, 0.1, 0.1);
  ASSERT_TRUE(set.push(box));
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::none);
  set.approach_s = 0.01;
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::bad_approach);
  set.approach_s = 0.1;
  set.items[0].half_extent_m.x() = 0;
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::bad_size);
  EXPECT_EQ(index, 0);
  set.items[0].half_extent_m.x() = 0.1;
  set.items[0].rotation(0, 1) = 0.5;
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::bad_rotation);
  set.items[0].rotation = Mat3<double>::Identity();
  set.items[0].clearance_m = -0.01;
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::bad_clearance);
  set.items[0].clearance_m = std::nan("");
  EXPECT_EQ(validate(set, 0.04, index), FixtureError::non_finite);
}

/// The distance of every limited pair (robot capsule c, or the TCP at
/// c = -1, against fixture k) at joint positions q.
double pair_distance(const RobotModel<double, 7>& model, const FixtureSet<double>& set, const VecN<double, 7>& q, int k,
                     int c) {
  KinematicsData<double, 7> kin;
  forward_kinematics(model.chain, q, kin);
  RobotCapsuleSet<double> caps;
  place_robot_capsules(model, kin, caps);
  const Fixture<double>& f = set.items[k];
  if (c < 0) return segment_fixture_distance(kin.tcp.p, kin.tcp.p, f).distance;
  return segment_fixture_distance(caps[c].a, caps[c].b, f).distance - caps[c].radius - f.clearance_m;
}

TEST(FixtureLimits, NoPairClosesFasterThanItsMarginAllowsAndAFreeCommandIsUntouched) {
  const RobotModel<double, 7> model = make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::media_flange_electric,
                                                        Frame<double>::translation(Vec3<double>(0, 0, 0.1)));
  std::mt19937_64 rng(kSeed + 1);
  std::uniform_real_distribution<double> u(-1, 1);
  const double approach = 0.1;
  int bound = 0, untouched = 0, checked = 0;
  double worst = 0;
  for (int i = 0; i < 3000; ++i) {
    VecN<double, 7> q;
    for (int j = 0; j < 7; ++j) q[j] = u(rng) * 0.9 * model.q_max_rad[j];
    KinematicsData<double, 7> kin;
    forward_kinematics(model.chain, q, kin);
    RobotCapsuleSet<double> caps;
    place_robot_capsules(model, kin, caps);
    Mat3N<double, 7> J_tcp;
    eef_position_jacobian(kin, J_tcp);
    // A box near the TCP (the workpiece) and a table under the robot.
    FixtureSet<double> set;
    set.approach_s = approach;
    Fixture<double> work = random_box(rng);
    work.center_m = kin.tcp.p + Vec3<double>(u(rng), u(rng), u(rng)) * 0.3;
    work.workpiece = i % 2 == 0;
    work.clearance_m = 0.01;
    (void)set.push(work);
    Fixture<double> table;
    table.center_m = Vec3<double>(0.5, 0, -0.3 + 0.2 * u(rng));
    table.half_extent_m = Vec3<double>(0.3, 0.5, 0.05);
    table.clearance_m = 0.02;
    (void)set.push(table);
    std::array<HalfSpace<double, 7>, kMaxFixtureLimits> h{};
    FixtureReport<double> rep;
    const int n = fixture_limits(set, model, kin, caps, J_tcp, 1.0, approach, h.data(), rep);
    VecN<double, 7> qd;
    for (int j = 0; j < 7; ++j) qd[j] = u(rng) * 1.5;
    const VecN<double, 7> qd0 = qd;
    (void)project_half_spaces(h.data(), n, qd);
    if (qd == qd0) ++untouched;
    if (!(qd == qd0)) ++bound;
    // Each pair within reach, by finite differences of its distance along
    // the gated command: its closing rate is within what its margin allows.
    const int tool = caps.size() - 1;
    for (int k = 0; k < set.count; ++k) {
      for (int c = -1; c < caps.size(); ++c) {
        const Fixture<double>& f = set.items[k];
        if ((c < 0 && !f.workpiece) || (c == tool && f.workpiece)) continue;
        const double d = pair_distance(model, set, q, k, c);
        // Beyond the clearance the distance is smooth; inside a box its
        // nearest face may switch (the limit holds the one it found).
        if (d > kFixtureHorizon_m<double> || d < 0) continue;
        const double e = 1e-6;
        const double d2 = pair_distance(model, set, VecN<double, 7>(q + e * qd), k, c);
        const double rate = (d2 - d) / e;  // > 0: opening
        const double allowed = std::max(0.0, d) / approach;
        worst = std::max(worst, -rate - allowed);
        EXPECT_GE(rate, -allowed - 1e-4) << "case " << i << " fixture " << k << " capsule " << c << " d " << d;
        EXPECT_LT(std::abs(rate), 100.0) << "case " << i;  // the projection never blows the command up
        ++checked;
      }
    }
    // The gated command keeps every limit (within the sweeps' rounding); a
    // pair inside (b < 0, asked to open) is at least not closed further.
    for (int j = 0; j < n; ++j) {
      EXPECT_LE(h[j].a.dot(qd), std::max(h[j].b, 0.0) + kHalfSpaceTolerance_mps<double>);
    }
  }
  EXPECT_GT(bound, 100);
  EXPECT_GT(untouched, 100);
  std::printf(
      "fixture limits: 3000 scenes, %d pairs checked, %d commands limited, %d untouched; worst excess %.2e m/s\n",
      checked, bound, untouched, worst);
}

}  // namespace

// The shaped transition's limit: with every joint anywhere between its
// present speed and its command (the shaper takes each at its own pace),
// the limit holds exactly when the worst of the 2^7 corners (each joint
// still at its present speed or already at its command) closes no faster
// than allowed; checked in long double on random speeds, gradients and
// overrides, with commands that close, open and slide.
TEST(FixtureLimits, TheShapedTransitionLimitHoldsExactlyWhenEveryCornerDoes) {
  using Q = VecN<double, 7>;
  std::mt19937_64 rng(20261224);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int held = 0, refused = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Q g, now, x;
    for (int j = 0; j < 7; ++j) {
      g[j] = 0.5 * u(rng);
      now[j] = u(rng);
      x[j] = u(rng);
      if (trial % 5 == 0 && j % 2 == 0) x[j] = now[j];  // joints that do not change
    }
    const double ovr = trial % 3 == 0 ? 1.0 : 0.5 * (u(rng) + 1.0);
    HalfSpace<double, 7> h;
    h.a = -g * ovr;
    h.b = 0.05 * u(rng);  // the pair may close (b > 0) or must open (b < 0)
    const HalfSpace<double, 7> t = transition_limit(h, g, now, Q(x * ovr), ovr);
    long double worst = 0;  // the least opening over the corners
    for (int corner = 0; corner < (1 << 7); ++corner) {
      long double open = 0;
      for (int j = 0; j < 7; ++j) {
        const long double y = (corner >> j) & 1 ? static_cast<long double>(x[j]) * ovr : now[j];
        open += static_cast<long double>(g[j]) * y;
      }
      worst = corner == 0 ? open : std::min(worst, open);
    }
    const bool corners_hold = -worst <= h.b;
    const long double lhs = static_cast<long double>(t.a.dot(x));
    if (std::abs(-worst - h.b) < 1e-12) continue;  // on the boundary: rounding decides
    EXPECT_EQ(lhs <= t.b, corners_hold) << "trial " << trial;
    EXPECT_NEAR(static_cast<double>(lhs - t.b), static_cast<double>(-worst - h.b), 1e-12) << "trial " << trial;
    (corners_hold ? held : refused) += 1;
  }
  EXPECT_GT(held, 200);  // both outcomes are exercised
  EXPECT_GT(refused, 200);
}

// A command that closes by no more than the sweeps' tolerance is kept
// whole, with a share of 1. A near-zero command at rest on a workpiece's
// face (the integral balancing the attraction) closed on the TCP's limit by
// 1e-16 m/s; its projection's share, rounding, read as the supervisor's
// scale below 1 and froze the integral: the tool rested 1.7 mm short of its
// target for good (docs/control-law.md, "The approach profile").
TEST(FixtureLimits, ACommandWithinTheToleranceIsKeptWhole) {
  HalfSpace<double, 7> h;
  h.a = VecN<double, 7>::Unit(0);
  h.b = 0.0;  // the TCP on the face: no closing at all
  for (double closing : {1e-16, 1e-9, 0.9e-6}) {
    VecN<double, 7> qd = VecN<double, 7>::Constant(1e-3);
    qd[0] = closing;
    const VecN<double, 7> before = qd;
    EXPECT_EQ(project_half_spaces(&h, 1, qd), 1.0) << closing;
    EXPECT_EQ(qd, before) << closing;
  }
  // Beyond the tolerance the closing part is removed.
  VecN<double, 7> qd = VecN<double, 7>::Constant(1e-3);
  qd[0] = 2e-6;
  EXPECT_LT(project_half_spaces(&h, 1, qd), 1.0);
  EXPECT_LE(qd[0], 1e-12);
  EXPECT_EQ(qd[1], 1e-3);
}

// A pair inside a fixture is asked to open: the command gains that motion,
// and the share reported (the supervisor's scale in the cell) stays at most 1.
TEST(FixtureLimits, AnOpeningAddsMotionButTheShareKeptIsAtMostOne) {
  HalfSpace<double, 7> h;
  h.a = VecN<double, 7>::Unit(0);
  h.b = -0.01;  // 1 cm/s away from the fixture, along joint 1
  VecN<double, 7> qd = VecN<double, 7>::Unit(1);
  const double share = project_half_spaces(&h, 1, qd);
  EXPECT_DOUBLE_EQ(qd[0], -0.01);  // opened
  EXPECT_EQ(qd[1], 1.0);           // the rest kept
  EXPECT_GT(qd.norm(), 1.0);
  EXPECT_EQ(share, 1.0);
}

// The TCP on a workpiece's face with a command into the face and along it
// (the stall of docs/control-law.md, "Why the tool stalls there"): the
// projection removes the part into the face and keeps the slide along it,
// because the TCP's limit is corrected along J^+ n. The nearest point in
// joint space (the correction along a = -J^T n) is computed beside it: it
// loses much of the slide.
TEST(FixtureLimits, TheToolOnAWorkpieceKeepsItsSlideAlongTheFace) {
  const RobotModel<double, 7> model = make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::media_flange_electric,
                                                        Frame<double>::translation(Vec3<double>(0, 0, 0.1)));
  std::mt19937_64 rng(kSeed + 7);
  std::uniform_real_distribution<double> u(-1, 1);
  int cases = 0, joint_space_loses = 0;
  double worst_slide = 0, worst_into = 0;
  for (int i = 0; i < 500; ++i) {
    VecN<double, 7> q;
    for (int j = 0; j < 7; ++j) q[j] = u(rng) * 0.8 * model.q_max_rad[j];
    KinematicsData<double, 7> kin;
    forward_kinematics(model.chain, q, kin);
    Mat3N<double, 7> J;
    eef_position_jacobian(kin, J);
    const Eigen::JacobiSVD<Mat3N<double, 7>> svd(J);
    if (svd.singularValues()[2] < 0.1) continue;  // away from singular poses
    RobotCapsuleSet<double> caps;
    place_robot_capsules(model, kin, caps);
    // The workpiece in front of the tool, its face through the TCP: the
    // face's outward normal n is minus the tool's axis.
    const Vec3<double> axis = kin.tcp.R.col(2);
    FixtureSet<double> set;
    Fixture<double> work;
    work.half_extent_m = Vec3<double>(0.1, 0.1, 0.05);
    work.rotation = kin.tcp.R;
    work.center_m = kin.tcp.p + 0.05 * axis;
    work.workpiece = true;
    ASSERT_TRUE(set.push(work));
    const Vec3<double> n = -axis;
    // 0.05 m/s into the face and 0.05 m/s along it: no other limit binds.
    Vec3<double> t = Vec3<double>(u(rng), u(rng), u(rng)).cross(n).normalized();
    const Vec3<double> v = 0.05 * t - 0.05 * n;
    const VecN<double, 7> qd_law = J.transpose() * (J * J.transpose()).ldlt().solve(v);
    std::array<HalfSpace<double, 7>, kMaxFixtureLimits> h{};
    FixtureReport<double> rep;
    const int m = fixture_limits(set, model, kin, caps, J, 1.0, 0.1, h.data(), rep);
    ASSERT_GE(m, 1);
    VecN<double, 7> qd = qd_law;
    (void)project_half_spaces(h.data(), m, qd);
    for (int k = 0; k < m; ++k) h[k].c.setZero();  // the nearest point in joint space
    VecN<double, 7> qd_joint = qd_law;
    (void)project_half_spaces(h.data(), m, qd_joint);
    const Vec3<double> got = J * qd;
    const Vec3<double> got_joint = J * qd_joint;
    const Vec3<double> slide = got - got.dot(n) * n;
    const Vec3<double> slide_joint = got_joint - got_joint.dot(n) * n;
    worst_into = std::max(worst_into, -got.dot(n));
    worst_slide = std::max(worst_slide, (slide - 0.05 * t).norm() / 0.05);
    EXPECT_GE(got.dot(n), -1e-6) << "case " << i << ": the TCP goes into the face";
    EXPECT_LT((slide - 0.05 * t).norm(), 0.02 * 0.05) << "case " << i << ": the slide is not kept";
    if ((slide_joint - 0.05 * t).norm() > 0.1 * 0.05) ++joint_space_loses;
    ++cases;
  }
  EXPECT_GT(cases, 200);
  EXPECT_GT(joint_space_loses, cases / 2) << "the scene must show the nearest point's loss";
  std::printf(
      "tool on a workpiece: %d poses, slide kept within %.2e (relative), into the face at most %.1e m/s; "
      "the nearest point in joint space loses more than 10 %% of the slide in %d\n",
      cases, worst_slide, worst_into, joint_space_loses);
}

namespace {
/// A point of `f` in its own coordinates.
Vec3<double> at(const Fixture<double>& f, const Vec3<double>& local) { return f.center_m + f.rotation * local; }
}  // namespace

TEST(FixtureDetour, TheAttractionGoesRoundAnEdgeOnlyWhenTheLineToTheGoalIsBlocked) {
  std::mt19937_64 rng(kSeed + 7);
  std::uniform_real_distribution<double> u(-1, 1), unit(0, 1);
  int detours = 0, kept = 0;
  for (int n = 0; n < 4000; ++n) {
    FixtureSet<double> fx;
    Fixture<double> f = random_box(rng);
    f.workpiece = true;
    ASSERT_TRUE(fx.push(f));
    const Vec3<double>& h = f.half_extent_m;
    // A goal on a random face, inside its extent (up to its edges).
    const int k = n % 3;
    const double side = n % 2 == 0 ? 1 : -1;
    Vec3<double> g(u(rng) * h.x(), u(rng) * h.y(), u(rng) * h.z());
    g[k] = side * h[k];
    // The TCP on or beyond another face, from 20 mm behind the goal face's
    // plane to 20 mm in front of it.
    const int a = (k + 1 + n / 2 % 2) % 3;
    // Within the third axis's extent by 1 mm at least: beside on `a` only.
    Vec3<double> t = (Vec3<double>(u(rng), u(rng), u(rng)).array() * (h.array() - 0.001)).matrix();
    t[a] = (u(rng) < 0 ? -1 : 1) * (h[a] + 0.05 * unit(rng) * unit(rng));
    t[k] = side * (h[k] + 0.02 * u(rng));
    int which = -7;
    const Vec3<double> goal = at(f, g);
    const Vec3<double> aim = attraction_goal(fx, at(f, t), goal, which);
    const bool in_front = side * t[k] >= h[k] + kOnFace_m<double>;
    const bool beyond_goal = std::abs(t[a]) > std::abs(g[a]) + kOnFace_m<double>;
    if (in_front || !beyond_goal) {
      // The line to the goal is clear (in front), or the TCP is at the
      // goal's edge: the goal, to the bit.
      EXPECT_EQ(which, -1) << n;
      EXPECT_TRUE((aim.array() == goal.array()).all()) << n;
      ++kept;
      continue;
    }
    ++detours;
    ASSERT_EQ(which, 0) << n;
    // The TCP moved along the face's normal only, to 20 mm in front of it.
    const Vec3<double> w = f.rotation.transpose() * (aim - f.center_m);
    EXPECT_NEAR(side * w[k] - h[k], kDetourStandoff_m<double>, 1e-9) << n;
    for (int b = 0; b < 3; ++b) {
      if (b != k) EXPECT_NEAR(w[b], t[b], 1e-9) << n;
    }
    // From there the line to the goal stays out of the box.
    for (int i = 0; i <= 100; ++i) {
      const Vec3<double> p = aim + (i / 100.0) * (goal - aim);
      EXPECT_GT(box_sd_ld(f, p), -1e-9L) << n << " at " << i;
    }
  }
  EXPECT_GT(detours, 1000);
  EXPECT_GT(kept, 1000);

  // A goal off every face, a box that is not a workpiece, a capsule: the goal.
  FixtureSet<double> fx;
  Fixture<double> f = random_box(rng);
  f.workpiece = true;
  ASSERT_TRUE(fx.push(f));
  const Vec3<double> h = f.half_extent_m;
  const Vec3<double> tcp = at(f, Vec3<double>(0, -h.y() + 0.005, h.z()));  // on top, behind the -y face
  int which = -7;
  const Vec3<double> off_face = at(f, Vec3<double>(0, -h.y() - 0.01, 0));
  EXPECT_TRUE((attraction_goal(fx, tcp, off_face, which).array() == off_face.array()).all());
  EXPECT_EQ(which, -1);
  const Vec3<double> on_face = at(f, Vec3<double>(0, -h.y(), 0));
  (void)attraction_goal(fx, tcp, on_face, which);
  EXPECT_EQ(which, 0);  // the case itself goes round
  fx.items[0].workpiece = false;
  EXPECT_TRUE((attraction_goal(fx, tcp, on_face, which).array() == on_face.array()).all());
  EXPECT_EQ(which, -1);
  fx.items[0].workpiece = true;
  fx.items[0].shape = FixtureShape::capsule;
  EXPECT_TRUE((attraction_goal(fx, tcp, on_face, which).array() == on_face.array()).all());
  EXPECT_EQ(which, -1);
}
