// sidestep core: the cell's static fixtures (the table, the workpiece, a
// jig) and the limit they put on the robot's command.
//
// A fixture is a capsule or an oriented box in the robot base frame (m),
// with its own clearance (m). It is not a person: the person policy, the
// working guard and the supervisor never see it. The cell keeps every
// robot capsule out of each fixture's clearance with a velocity damper:
// the command may close a robot capsule on a fixture at most at
//     (d - clearance) / approach_s        (m/s; 0 at or inside it),
// d the capsule's signed distance to the fixture. With approach_s at least
// one control period, one cycle at that speed never crosses into the
// clearance. The limits are half-spaces of the joint velocities, projected
// onto together with the supervisor's (core/supervisor_gate.hpp), so that
// neither undoes the other; what does not close on a fixture is kept.
//
// A workpiece is the fixture the tool works on: the path may end on its
// surface. For it, the tool's capsule (the robot's last capsule, which
// holds the TCP) is not limited; the TCP itself is, at clearance 0: the
// tool reaches a target on the surface and is never pushed into it. The
// robot's other capsules keep the workpiece's clearance.
//
// The law's quasi-integral term may have grown towards a target the tool
// was pushed away from; on the workpiece's surface its part into the
// workpiece could never be carried out and would hold the tool where it
// touched. The cell removes that part while the TCP is within
// kFixtureContact_m of a workpiece (the rest of the integral is kept).
//
// Why a limit and not a repulsion: a repulsion from the workpiece would
// push the tool off a target on its surface; the damper lets the tool
// come to it and stops only the motion into the fixture.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "sidestep/core/config_check.hpp"
#include "sidestep/core/geometry.hpp"
#include "sidestep/core/kinematics.hpp"
#include "sidestep/core/robot_model.hpp"
#include "sidestep/core/types.hpp"

namespace sidestep {

inline constexpr int kMaxFixtures = 16;

enum class FixtureShape : unsigned char { capsule, box };

template <typename S>
struct Fixture {
  FixtureShape shape = FixtureShape::box;
  Capsule<S> capsule{};                     ///< shape capsule: axis a, b and radius (m)
  Vec3<S> center_m = Vec3<S>::Zero();       ///< shape box: its centre (m)
  Vec3<S> half_extent_m = Vec3<S>::Zero();  ///< shape box: half its size along its own axes (m, > 0)
  Mat3<S> rotation = Mat3<S>::Identity();   ///< shape box: its axes in the base frame (columns)
  S clearance_m = S(0);                     ///< no robot capsule inside this (m, >= 0)
  bool workpiece = false;                   ///< the tool works on it: the TCP may touch it
};

template <typename S>
struct FixtureSet {
  std::array<Fixture<S>, kMaxFixtures> items{};
  int count = 0;
  S approach_s = S(0.1);  ///< the damper's time (s): at least one control period

  bool push(const Fixture<S>& f) noexcept {
    if (count >= kMaxFixtures) return false;
    items[count++] = f;
    return true;
  }
};

enum class FixtureError : unsigned char {
  none,
  non_finite,     ///< a coordinate, size, clearance or the damper's time is not finite
  bad_size,       ///< a box's half extent <= 0, a capsule's radius < 0, beyond kMaxCoordinate_m
  bad_clearance,  ///< clearance < 0
  bad_rotation,   ///< a box's axes are not orthonormal and right-handed (1e-6)
  bad_approach,   ///< approach_s <= 0, or shorter than the control period
};

[[nodiscard]] constexpr const char* to_string(FixtureError e) noexcept {
  switch (e) {
    case FixtureError::none:
      return "none";
    case FixtureError::non_finite:
      return "non_finite";
    case FixtureError::bad_size:
      return "bad_size";
    case FixtureError::bad_clearance:
      return "bad_clearance";
    case FixtureError::bad_rotation:
      return "bad_rotation";
    case FixtureError::bad_approach:
      return "bad_approach";
  }
  return "unknown";
}

/// The first problem with `set` for a control period of dt_s, and the
/// index of the fixture (-1: the set's own approach_s).
template <typename S>
[[nodiscard]] FixtureError validate(const FixtureSet<S>& set, S dt_s, int& index) noexcept {
  index = -1;
  if (!std::isfinite(set.approach_s)) return FixtureError::non_finite;
  if (set.count > 0 && !(set.approach_s > S(0) && set.approach_s >= dt_s)) return FixtureError::bad_approach;
  for (int i = 0; i < set.count; ++i) {
    index = i;
    const Fixture<S>& f = set.items[i];
    if (!std::isfinite(f.clearance_m)) return FixtureError::non_finite;
    if (f.clearance_m < S(0)) return FixtureError::bad_clearance;
    if (f.shape == FixtureShape::capsule) {
      const DistanceStatus st = validate(f.capsule);
      if (st == DistanceStatus::non_finite_input) return FixtureError::non_finite;
      if (st != DistanceStatus::ok) return FixtureError::bad_size;
    } else {
      if (!f.center_m.allFinite() || !f.half_extent_m.allFinite() || !f.rotation.allFinite()) {
        return FixtureError::non_finite;
      }
      if (!(f.half_extent_m.minCoeff() > S(0)) || f.half_extent_m.maxCoeff() > kMaxCoordinate_m<S> ||
          f.center_m.cwiseAbs().maxCoeff() > kMaxCoordinate_m<S>) {
        return FixtureError::bad_size;
      }
      const Mat3<S> e = f.rotation.transpose() * f.rotation - Mat3<S>::Identity();
      if (e.cwiseAbs().maxCoeff() > S(1e-6) || std::abs(f.rotation.determinant() - S(1)) > S(1e-6)) {
        return FixtureError::bad_rotation;
      }
    }
  }
  index = -1;
  return FixtureError::none;
}

/// A point's signed distance to a fixture (m; < 0 inside) and the unit
/// direction from the fixture's nearest surface point towards the point.
template <typename S>
struct FixtureDistance {
  S distance = S(0);
  Vec3<S> normal = Vec3<S>::UnitZ();
  Vec3<S> point = Vec3<S>::Zero();  ///< the point on the segment it was taken at
};

namespace detail {

/// Signed distance from x to the box, and its gradient (unit).
template <typename S>
void box_signed_distance(const Fixture<S>& f, const Vec3<S>& x, S& d, Vec3<S>& n) noexcept {
  const Vec3<S> p = f.rotation.transpose() * (x - f.center_m);
  const Vec3<S> q = p.cwiseAbs() - f.half_extent_m;
  const Vec3<S> out = q.cwiseMax(S(0));
  const S outside = out.norm();
  if (outside > S(0)) {
    d = outside;
    Vec3<S> g;
    for (int k = 0; k < 3; ++k) g[k] = p[k] < S(0) ? -out[k] : out[k];
    n = f.rotation * (g / outside);
    return;
  }
  // Inside (or on the surface): the nearest face.
  int k = 0;
  for (int j = 1; j < 3; ++j) k = q[j] > q[k] ? j : k;
  d = q[k];
  Vec3<S> g = Vec3<S>::Zero();
  g[k] = p[k] < S(0) ? S(-1) : S(1);
  n = f.rotation * g;
}

/// A key that orders points p (in the box's own frame, half extents `half`)
/// as their signed distance does: outside, the distance's square; inside
/// or on the surface, the nearest face's signed distance (<= 0). No root
/// and no normal: the search below takes it 62 times a segment.
template <typename S>
[[nodiscard]] S box_order_key(const Vec3<S>& half, const Vec3<S>& p) noexcept {
  const Vec3<S> q = p.cwiseAbs() - half;
  const S outside2 = q.cwiseMax(S(0)).squaredNorm();
  return outside2 > S(0) ? outside2 : q.maxCoeff();
}

}  // namespace detail

/// Golden-section steps on a segment against a box: the signed distance to
/// a convex set is convex along a line, so the search converges to the
/// segment's nearest point; 60 steps narrow [0, 1] below 1e-12.
inline constexpr int kFixtureSearchSteps = 60;

/// The segment a-b's signed distance to fixture f (the segment's own
/// radius not subtracted).
template <typename S>
[[nodiscard]] FixtureDistance<S> segment_fixture_distance(const Vec3<S>& a, const Vec3<S>& b,
                                                          const Fixture<S>& f) noexcept {
  FixtureDistance<S> r;
  if (f.shape == FixtureShape::box && a == b) {  // a point: the search below would find it 60 times
    detail::box_signed_distance(f, a, r.distance, r.normal);
    r.point = a;
    return r;
  }
  if (f.shape == FixtureShape::capsule) {
    CapsuleDistance<S> cd;
    (void)capsule_distance(Capsule<S>{a, b, S(0)}, f.capsule, cd);
    r.distance = cd.distance;
    r.normal = cd.direction;
    r.point = cd.p1;
    return r;
  }
  auto at = [&](S t, S& d, Vec3<S>& n) noexcept { detail::box_signed_distance(f, Vec3<S>(a + t * (b - a)), d, n); };
  // The search in the box's frame, where the segment is affine in t too, on
  // the order key (the signed distance's order, a fifth of its cost).
  const Vec3<S> pa = f.rotation.transpose() * (a - f.center_m);
  const Vec3<S> dp = f.rotation.transpose() * (b - f.center_m) - pa;
  auto key = [&](S t) noexcept { return detail::box_order_key(f.half_extent_m, Vec3<S>(pa + t * dp)); };
  const S g = S(0.6180339887498949);
  S lo = S(0), hi = S(1);
  S x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  S d1 = key(x1), d2 = key(x2);
  for (int i = 0; i < kFixtureSearchSteps; ++i) {
    if (d1 <= d2) {
      hi = x2;
      x2 = x1;
      d2 = d1;
      x1 = hi - g * (hi - lo);
      d1 = key(x1);
    } else {
      lo = x1;
      x1 = x2;
      d1 = d2;
      x2 = lo + g * (hi - lo);
      d2 = key(x2);
    }
  }
  // The ends: the minimum of a convex function on [0, 1] may be one of them.
  S best_t = d1 <= d2 ? x1 : x2;
  S best = S(0);
  Vec3<S> best_n;
  at(best_t, best, best_n);
  for (const S t : {S(0), S(1)}) {
    S d;
    Vec3<S> n;
    at(t, d, n);
    if (d < best) {
      best = d;
      best_n = n;
      best_t = t;
    }
  }
  r.distance = best;
  r.normal = best_n;
  r.point = a + best_t * (b - a);
  return r;
}

/// One limit on the command: a . qd <= b (rad/s in, m/s out). The
/// projection corrects a command that breaks it along c, or along a itself
/// (the nearest point in joint space) where c is zero.
template <typename S, int N>
struct HalfSpace {
  VecN<S, N> a = VecN<S, N>::Zero();
  S b = S(0);
  VecN<S, N> c = VecN<S, N>::Zero();
};

/// The direction a half-space's correction takes (see HalfSpace::c).
template <typename S, int N>
[[nodiscard]] const VecN<S, N>& correction(const HalfSpace<S, N>& h) noexcept {
  return h.c.squaredNorm() > S(0) ? h.c : h.a;
}

/// The TCP this close to a workpiece (m) touches it (the integral's part
/// into it is removed).
template <typename S>
inline constexpr S kFixtureContact_m = S(1e-3);

/// The most half-spaces the sweeps take (beyond, only the scaling).
inline constexpr int kMaxHalfSpaces = 256;
/// Hildreth's sweeps over a set of half-spaces. The scaling after them
/// makes the result safe whatever they reached.
inline constexpr int kHalfSpaceSweeps = 16;
/// A closing speed this far above its allowance (m/s) is the sweeps'
/// rounding, not motion.
template <typename S>
inline constexpr S kHalfSpaceTolerance_mps = S(1e-6);

/// How fast a pair inside a fixture (b < 0) is asked to open at most (m/s):
/// enough to undo a period's second-order drift, never a new motion.
template <typename S>
inline constexpr S kFixtureOpen_mps = S(0.02);

/// Keeps qd whole where it closes on none of `h[0..n)` by more than
/// kHalfSpaceTolerance_mps; otherwise projects it onto the intersection of
/// `h[0..n)` taken at max(b, 0) (at rest is inside each), the nearest point in joint space (Hildreth's dual
/// coordinate ascent, kHalfSpaceSweeps fixed sweeps: deterministic), then
/// scales it down until each holds exactly. Then each limit with b < 0 (a
/// pair that should open, at most kFixtureOpen_mps) gets the least change
/// that opens it, where that keeps every limit. Returns the share kept,
/// min(1, |result| / |qd|) (1: untouched, or an opening that added
/// motion); a non-finite result is a hold (0).
template <typename S, int N>
[[nodiscard]] S project_half_spaces(const HalfSpace<S, N>* h, int n, VecN<S, N>& qd) noexcept {
  auto bound = [](const HalfSpace<S, N>& x) noexcept { return std::max(x.b, S(0)); };
  bool inside = true, opens = false;
  for (int i = 0; i < n; ++i) {
    // Within the tolerance: a near-zero command's rounding is not a
    // closing motion, and its projection's share would be noise.
    inside = inside && h[i].a.dot(qd) <= h[i].b + kHalfSpaceTolerance_mps<S>;
    opens = opens || h[i].b < S(0);
  }
  if (inside) return S(1);
  const VecN<S, N> qd0 = qd;
  std::array<S, kMaxHalfSpaces> lambda{};
  const int m = n < kMaxHalfSpaces ? n : kMaxHalfSpaces;  // the scaling below holds every one
  for (int sweep = 0; sweep < kHalfSpaceSweeps; ++sweep) {
    for (int i = 0; i < m; ++i) {
      const VecN<S, N>& c = correction(h[i]);
      const S ac = h[i].a.dot(c);
      if (!(ac > S(0))) continue;
      const S next = std::max(S(0), lambda[i] + (h[i].a.dot(qd) - bound(h[i])) / ac);
      qd -= (next - lambda[i]) * c;
      lambda[i] = next;
    }
  }
  S t = S(1);
  for (int i = 0; i < n; ++i) {
    const S c = h[i].a.dot(qd);
    if (c > bound(h[i]) + kHalfSpaceTolerance_mps<S>) t = std::min(t, bound(h[i]) / c);
  }
  qd *= t;
  for (int i = 0; opens && i < n; ++i) {
    const S aa = h[i].a.squaredNorm();
    const S want = std::max(h[i].b, -kFixtureOpen_mps<S>);
    const S c = h[i].a.dot(qd);
    // A pair the joints barely move (|a| < 0.01 m/rad) is not opened: the
    // change would be out of proportion.
    if (!(h[i].b < S(0)) || !(aa > S(1e-4)) || c <= want) continue;
    const VecN<S, N> next = qd - ((c - want) / aa) * h[i].a;
    bool keeps = true;
    for (int j = 0; j < n && keeps; ++j) keeps = h[j].a.dot(next) <= bound(h[j]) + kHalfSpaceTolerance_mps<S>;
    if (keeps) qd = next;
  }
  // A command too large for the arithmetic (far beyond any joint speed
  // limit; the law never gives one): hold.
  const S n0 = qd0.norm();
  if (!qd.allFinite() || !std::isfinite(n0)) {
    qd.setZero();
    return S(0);
  }
  if (!(n0 > S(0))) return S(1);
  return std::min(S(1), qd.norm() / n0);
}

/// The most limits the fixtures put on one cycle: every robot capsule (its
/// nearest point and its axis's two ends) and the TCP (its limit and its
/// shaped transition's) against every fixture, for the iiwa's three
/// capsules.
inline constexpr int kMaxFixtureLimits = kMaxFixtures * 11;

/// What the fixtures' limits saw this cycle.
template <typename S>
struct FixtureReport {
  int limits = 0;                         ///< half-spaces built (pairs within reach)
  S margin_m = S(1e9);                    ///< the smallest distance beyond a clearance (m; < 0: inside one)
  int fixture = -1;                       ///< whose
  int robot_capsule = -1;                 ///< which robot capsule (-1 with a fixture: the TCP)
  S tcp_margin_m = S(1e9);                ///< the TCP's distance to the nearest workpiece (m)
  Vec3<S> tcp_normal = Vec3<S>::UnitZ();  ///< from that workpiece towards the TCP
};

/// What the TCP's second-order drift over one period is taken from: the
/// measured joint positions, the law's command (before the limits) and
/// the period.
template <typename S, int N>
struct FixturePrediction {
  VecN<S, N> q = VecN<S, N>::Zero();
  VecN<S, N> qd = VecN<S, N>::Zero();
  S dt_s = S(0);
};

/// The limit `h` (closing at most h.b, the command before the override)
/// for the shaped motion on its way from `qd_now` to `qd_next` (both after
/// the override), with `g` the pair's opening speed per joint: with each
/// joint anywhere between its present speed and its command, the opening
/// is at least g . qd_now + the sum over the joints whose change closes
/// (g_j (qd_next_j - qd_now_j) < 0) of g_j (override x_j - qd_now_j). Zero
/// normal: no joint closes on the way (the present motion's own closing is
/// in h.b already).
template <typename S, int N>
[[nodiscard]] HalfSpace<S, N> transition_limit(const HalfSpace<S, N>& h, const VecN<S, N>& g, const VecN<S, N>& qd_now,
                                               const VecN<S, N>& qd_next, S override_ratio) noexcept {
  HalfSpace<S, N> t;
  t.a.setZero();
  t.b = h.b;
  for (int j = 0; j < N; ++j) {
    if (g[j] * (qd_next[j] - qd_now[j]) < S(0)) {
      t.a[j] = -g[j] * override_ratio;
    } else {
      t.b += g[j] * qd_now[j];
    }
  }
  return t;
}

/// The joint direction that moves the TCP straight away from a surface of
/// normal n: -(J^T (J J^T + eps I)^-1 n), scaled like a limit's a (by the
/// override); zero (the projection then takes a) where J is singular.
template <typename S, int N>
[[nodiscard]] VecN<S, N> tcp_normal_direction(const Mat3N<S, N>& J, const Vec3<S>& n, S override_ratio) noexcept {
  Mat3<S> JJt = J * J.transpose();
  JJt.diagonal().array() += S(1e-4);
  const Vec3<S> y = JJt.llt().solve(n);
  const VecN<S, N> c = -(J.transpose() * y) * override_ratio;
  return c.allFinite() ? c : VecN<S, N>::Zero();
}

/// A pair farther than this beyond its clearance (m) is not limited: its
/// allowance (at least 1 m / approach_s) binds no command a robot gives.
template <typename S>
inline constexpr S kFixtureHorizon_m = S(1);

/// The fixtures' limits on the law's command (before the override
/// `override_ratio`, which scales the closing speed), each pair's closing
/// speed at most its margin over approach_s (the cell: the set's, or the
/// cycle's period if longer): for each robot
/// capsule (placed in `robot`, on links of `kin`) and each fixture, and the
/// TCP (J_tcp, its positional Jacobian) against each workpiece. With a
/// shaper, qd_now is its present motion and lag_s its lag: the margin is
/// first reduced by the distance that motion closes meanwhile. Writes at
/// most kMaxFixtureLimits half-spaces to `out` and returns their number.
template <typename S, int N>
[[nodiscard]] int fixture_limits(const FixtureSet<S>& set, const RobotModel<S, N>& model,
                                 const KinematicsData<S, N>& kin, const RobotCapsuleSet<S>& robot,
                                 const Mat3N<S, N>& J_tcp, S override_ratio, S approach_s, HalfSpace<S, N>* out,
                                 FixtureReport<S>& report, const VecN<S, N>& qd_now = VecN<S, N>::Zero(),
                                 S lag_s = S(0), const FixturePrediction<S, N>* predict = nullptr) noexcept {
  report = FixtureReport<S>{};
  int n = 0;
  const int tool = robot.size() - 1;  // the capsule that holds the TCP
  auto add = [&](const FixtureDistance<S>& fd, S radius, S clearance, const Mat3N<S, N>& J, int fixture,
                 int capsule) noexcept {
    const S margin = fd.distance - radius - clearance;
    if (margin < report.margin_m) {
      report.margin_m = margin;
      report.fixture = fixture;
      report.robot_capsule = capsule;
    }
    if (margin > kFixtureHorizon_m<S> || n >= kMaxFixtureLimits) return;
    HalfSpace<S, N>& h = out[n++];
    h.a = -(J.transpose() * fd.normal) * override_ratio;
    h.c.setZero();
    // The shaped motion closes at its present speed for up to lag_s after
    // the command changes: that distance is spent before the limit acts.
    const S closing_now = -(J * qd_now).dot(fd.normal);
    // Inside (the second-order drift of a fast tangential motion, or a
    // start there): the pair must open at |margin| / approach_s.
    h.b =
        margin < S(0) ? margin / approach_s : std::max(S(0), margin - std::max(S(0), closing_now) * lag_s) / approach_s;
  };
  Mat3N<S, N> J;
  for (int k = 0; k < set.count; ++k) {
    const Fixture<S>& f = set.items[k];
    for (int c = 0; c < robot.size(); ++c) {
      if (f.workpiece && c == tool) continue;
      const Capsule<S>& rc = robot[c];
      const FixtureDistance<S> fd = segment_fixture_distance(rc.a, rc.b, f);
      if (fd.distance - rc.radius - f.clearance_m > kFixtureHorizon_m<S>) {
        add(fd, rc.radius, f.clearance_m, J, k, c);  // reported, not limited
        continue;
      }
      point_jacobian(kin, model.capsules[c].link, fd.point, J);
      add(fd, rc.radius, f.clearance_m, J, k, c);
      // The axis's ends as well: where the capsule lies along a face, its
      // nearest point is one of many, and a turn brings an end closer.
      for (const Vec3<S>* e : {&rc.a, &rc.b}) {
        const FixtureDistance<S> fe = segment_fixture_distance(*e, *e, f);
        if (fe.distance - rc.radius - f.clearance_m > kFixtureHorizon_m<S>) continue;
        point_jacobian(kin, model.capsules[c].link, *e, J);
        add(fe, rc.radius, f.clearance_m, J, k, c);
      }
    }
    if (f.workpiece) {
      const FixtureDistance<S> fd = segment_fixture_distance(kin.tcp.p, kin.tcp.p, f);
      const int before = n;
      add(fd, S(0), S(0), J_tcp, k, -1);
      // The TCP's own limit is corrected along J_tcp^+ n, which changes the
      // TCP's velocity only along the normal: the projection keeps its
      // slide along the surface (nearest in joint space, along a, the TCP
      // would lose J J^T n's share of it, which is not along n, and stall).
      if (n > before) out[n - 1].c = tcp_normal_direction(J_tcp, fd.normal, override_ratio);
      // Near the surface, the TCP's path over one period bends: a fast
      // motion along the surface dips into it by the second-order part of
      // the step, which the linear limit does not see. It is taken from
      // the pose the command would reach and subtracted from the limit.
      if (predict != nullptr && n > before && fd.distance < kFixtureContact_m<S> * S(10) && predict->dt_s > S(0)) {
        KinematicsData<S, N> next;
        forward_kinematics(model.chain, VecN<S, N>(predict->q + predict->qd * predict->dt_s), next);
        const S reached = segment_fixture_distance(next.tcp.p, next.tcp.p, f).distance;
        const S linear = fd.distance + fd.normal.dot(J_tcp * predict->qd) * predict->dt_s;
        const S drift = reached - linear;
        if (drift < S(0)) out[n - 1].b += drift / predict->dt_s;
      }
      // Where the shaper's jerk bound can act within a period (its lag
      // beyond the period), it takes each joint to the new command at its
      // own pace, so on the way the TCP can close on the surface although
      // neither the present motion nor the command does. The joints whose
      // change closes are bounded as if they arrived first and the others
      // last.
      if (predict != nullptr && n > before && lag_s > predict->dt_s && n < kMaxFixtureLimits) {
        const HalfSpace<S, N> t = transition_limit(out[n - 1], VecN<S, N>(J_tcp.transpose() * fd.normal), qd_now,
                                                   predict->qd, override_ratio);
        if (t.a.squaredNorm() > S(0)) out[n++] = t;
      }
      if (fd.distance < report.tcp_margin_m) {
        report.tcp_margin_m = fd.distance;
        report.tcp_normal = fd.normal;
      }
    }
  }
  report.limits = n;
  return n;
}

/// A goal this close to a workpiece box's face plane lies on that face (m).
template <typename S>
inline constexpr S kOnFace_m = S(1e-3);
/// How far in front of the goal's face a detour aims (m).
template <typename S>
inline constexpr S kDetourStandoff_m = S(0.02);

/// The point the law's attraction aims at this cycle, for the TCP at `tcp`
/// (m, base frame): the goal, unless the straight line to it runs into a
/// workpiece box from beyond an edge. That is when the goal lies on a face
/// of the box (within kOnFace_m of its plane, inside its extent) and the
/// TCP is not in front of that face's plane (by kOnFace_m) but on or beyond
/// another face (and beyond the goal on that face's axis). The TCP's limit
/// stops the part into the box, and what is left of the attraction along
/// the face the TCP rests on is nearly nothing at the edge; on the edge
/// itself, nothing. The detour is the TCP's own position moved along the
/// goal face's normal to kDetourStandoff_m in front of its plane: the tool
/// slides round the edge, and once in front of the plane, where the line
/// to the goal is clear, the goal is the goal again. `detour` tells which
/// fixture it went round (-1: none).
template <typename S>
[[nodiscard]] Vec3<S> attraction_goal(const FixtureSet<S>& fx, const Vec3<S>& tcp, const Vec3<S>& goal,
                                      int& detour) noexcept {
  detour = -1;
  for (int i = 0; i < fx.count; ++i) {
    const Fixture<S>& f = fx.items[i];
    if (!f.workpiece || f.shape != FixtureShape::box) continue;
    const Vec3<S> g = f.rotation.transpose() * (goal - f.center_m);
    const Vec3<S> t = f.rotation.transpose() * (tcp - f.center_m);
    const Vec3<S>& h = f.half_extent_m;
    // The face the goal lies on (the nearest plane within kOnFace_m, inside
    // the face's extent), and whether the TCP is beside the box otherwise.
    if ((g.cwiseAbs() - h).maxCoeff() > kOnFace_m<S>) continue;
    int k = -1;
    S nearest = kOnFace_m<S>;
    for (int a = 0; a < 3; ++a) {
      const S off = std::abs(std::abs(g[a]) - h[a]);
      if (off <= nearest) {
        nearest = off;
        k = a;
      }
    }
    if (k < 0) continue;
    const S side = g[k] < S(0) ? S(-1) : S(1);
    if (side * t[k] >= h[k] + kOnFace_m<S>) continue;  // in front of the face's plane: the line is clear
    bool beside = false;
    for (int a = 0; a < 3; ++a) {
      beside =
          beside || (a != k && std::abs(t[a]) >= h[a] - kOnFace_m<S> && std::abs(t[a]) > std::abs(g[a]) + kOnFace_m<S>);
    }
    if (!beside) continue;
    Vec3<S> w = t;
    w[k] = side * (h[k] + kDetourStandoff_m<S>);
    detour = i;
    return f.center_m + f.rotation * w;
  }
  return goal;
}

}  // namespace sidestep
