// sidestep core: the person's body from a six-degree-of-freedom tracker
// (paper, "Setup and Data Acquisition": in configurations 1 and 2 a Polhemus
// Liberty's sensors on the chest, both upper arms and both forearms give
// each body part's position and orientation). The model and its error bound
// are written up in docs/body-estimate.md ("A six-degree-of-freedom
// tracker"); in short:
//
//   Frames. The tracker reports each sensor's position p_i and orientation
//   Q_i in its source's frame; the source's pose in the world (the robot
//   base frame) is commissioned (TrackerBodyConfig::source_*). Segment
//   frames are the IMU estimate's (core/body_estimate.hpp): in the N-pose
//   they equal the body frame, the torso's axis is its +z from the hip, an
//   arm segment's axis its -z from the shoulder or the elbow.
//
//   Mounting. Where each sensor sits on its segment is commissioned when the
//   suit is put on: mount_m, the sensor's position in the segment frame
//   relative to the segment's proximal end (the hip, a shoulder, an elbow).
//   How the sensor is turned on its segment is solved once, in the
//   calibration pose: M_i = (R_src Q_i(cal))^-1 Yaw(psi) C_i.
//
//   Segments. From then on a segment's world orientation is
//   R_i = R_src Q_i M_i and its proximal end is p_src + R_src p_i - R_i mount_i;
//   its distal end is one segment length along its axis. Every segment is
//   placed by its own sensor, so no error accumulates along the arm.
//
//   Bound. A capsule endpoint at lever l from its sensor is wrong by at most
//     position_error + mount_error + min(theta, 2) l,
//     theta = 2 angle_error + calibration_pose_error
//   (the angle error is live and baked into M_i at calibration). With the
//   defaults the forearm's and the upper arm's bound is 2.3 to 2.4 cm, the
//   torso's 3.5 cm.
//
//   Staleness. A sensor without a sample within timeout_ns makes its segment
//   a sphere that holds every place the segment can be: a forearm about the
//   elbow (from its upper arm), an upper arm about the shoulder (from the
//   chest), the torso about the last hip. Whatever rests on the last hip
//   (a stale chest) grows by walking_speed_mps x the chest's age.
//
// Everything is noexcept, allocation-free and deterministic; times are
// integer ns, passed in.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "sidestep/core/body_estimate.hpp"

namespace sidestep {

/// The tracker estimate's configuration. Units in the names; times in ns.
template <typename S>
struct TrackerBodyConfig {
  HumanBodyDims<S> body{};
  HumanDimensions<S> radii{};
  CalibrationPose calibration_pose = CalibrationPose::n_pose;
  /// The tracker's source in the world: its origin (m) and orientation.
  Vec3<S> source_position_m = Vec3<S>::Zero();
  Quat<S> source_orientation = Quat<S>::Identity();
  /// Each sensor in its segment's frame, from the segment's proximal end
  /// (ImuSite order). Defaults: the forearm's and the upper arm's sensor at
  /// the segment's middle on its outer side, the chest's on the sternum.
  std::array<Vec3<S>, kBodyImus> mount_m{Vec3<S>(S(0), S(0.05), S(-0.15)), Vec3<S>(S(0), S(0.04), S(-0.165)),
                                         Vec3<S>(S(0), S(-0.05), S(-0.15)), Vec3<S>(S(0), S(-0.04), S(-0.165)),
                                         Vec3<S>(S(0.12), S(0), S(0.35))};
  /// One sample's position error in the cell (the Liberty's static accuracy
  /// is 0.76 mm RMS in a clean volume; metal near the source degrades it:
  /// measure it in the cell) and orientation error.
  S position_error_m = S(0.005);
  S angle_error_rad = S(0.0087);  ///< 0.5 deg
  /// How far a sensor may sit from its commissioned mount_m.
  S mount_error_m = S(0.01);
  /// How far a segment may be from the nominal calibration pose.
  S calibration_pose_error_rad = S(0.035);
  std::int64_t timeout_ns = 100'000'000;
  S walking_speed_mps = S(1.6);  ///< how far an unseen person walks (ISO 13855)
  /// The share of the bound that the cell adds to d_cr (its
  /// estimate_error_m); beyond it, the bound inflates the radii.
  S error_budget_m = S(0);
};

enum class TrackerConfigField : unsigned char {
  none,
  body,  ///< a length or height not finite, <= 0, or out of order
  radii,
  source,  ///< not finite, out of range, or not a unit quaternion
  mount,   ///< not finite, or farther than 0.5 m from the segment's end
  errors,  ///< an error not finite, < 0, or an angle > 0.5 rad
  timeout,
  walking_speed,
  error_budget,
};

template <typename S>
using TrackerConfigCheck = ConfigCheck<TrackerConfigField, S>;

template <typename S>
[[nodiscard]] TrackerConfigCheck<S> validate(const TrackerBodyConfig<S>& c) noexcept {
  using body_detail::finite_nonneg;
  using F = TrackerConfigField;
  BodyEstimateConfig<S> chain{};
  chain.body = c.body;
  chain.radii = c.radii;
  const BodyConfigCheck<S> b = validate(chain);
  if (b.field == BodyConfigField::body) return {F::body, b.value, b.rule};
  if (b.field == BodyConfigField::radii) return {F::radii, b.value, b.rule};
  if (!all_finite(c.source_position_m) || c.source_position_m.cwiseAbs().maxCoeff() > S(10)) {
    return {F::source, c.source_position_m.cwiseAbs().maxCoeff(), "the source's position must be within 10 m"};
  }
  if (!all_finite(c.source_orientation.coeffs()) || std::abs(c.source_orientation.norm() - S(1)) > S(1e-3)) {
    return {F::source, c.source_orientation.norm(), "the source's orientation must be a unit quaternion"};
  }
  for (const Vec3<S>& m : c.mount_m) {
    if (!all_finite(m) || m.norm() > S(0.5)) return {F::mount, m.norm(), "must be within 0.5 m of the segment's end"};
  }
  for (const S v : {c.position_error_m, c.mount_error_m}) {
    if (!finite_nonneg(v) || v > S(1)) return {F::errors, v, "must be in [0, 1] m"};
  }
  for (const S v : {c.angle_error_rad, c.calibration_pose_error_rad}) {
    if (!finite_nonneg(v) || v > S(0.5)) return {F::errors, v, "must be in [0, 0.5] rad"};
  }
  if (c.timeout_ns <= 0) return {F::timeout, S(c.timeout_ns), "must be > 0"};
  if (!body_detail::finite_pos(c.walking_speed_mps)) return {F::walking_speed, c.walking_speed_mps, "must be > 0"};
  if (!finite_nonneg(c.error_budget_m)) return {F::error_budget, c.error_budget_m, "must be >= 0"};
  return {};
}

/// A fresh, calibrated capsule's bound under `c`: the worse of its ends.
template <typename S>
[[nodiscard]] S tracker_capsule_bound(const TrackerBodyConfig<S>& c, ImuSite site) noexcept {
  const int i = static_cast<int>(site);
  if (i < 0 || i >= kBodyImus) return S(0);
  const S theta = S(2) * c.angle_error_rad + c.calibration_pose_error_rad;
  const bool chest = site == ImuSite::chest;
  const bool fore = site == ImuSite::left_forearm || site == ImuSite::right_forearm;
  const S len = chest  ? c.body.head_top_height_m - c.body.torso_bottom_height_m
                : fore ? c.body.forearm_m
                       : c.body.upper_arm_m;
  const Vec3<S>& m = c.mount_m[std::size_t(i)];
  const Vec3<S> end(S(0), S(0), chest ? len : -len);
  return c.position_error_m + c.mount_error_m + body_detail::chord(theta, std::max(m.norm(), Vec3<S>(end - m).norm()));
}

/// The largest of the four arm capsules' bounds: the tracker's default
/// error budget (the arms keep their radii; the torso's excess inflates it).
template <typename S>
[[nodiscard]] S tracker_arm_bound(const TrackerBodyConfig<S>& c) noexcept {
  return std::max({tracker_capsule_bound(c, ImuSite::left_upper_arm), tracker_capsule_bound(c, ImuSite::left_forearm),
                   tracker_capsule_bound(c, ImuSite::right_upper_arm),
                   tracker_capsule_bound(c, ImuSite::right_forearm)});
}

/// The largest capsule bound: a budget that covers it leaves every radius
/// as configured.
template <typename S>
[[nodiscard]] S tracker_capsule_bound_max(const TrackerBodyConfig<S>& c) noexcept {
  return std::max(tracker_arm_bound(c), tracker_capsule_bound(c, ImuSite::chest));
}

/// One person's body from five tracked sensors. Feed it samples as they
/// arrive (pose()), calibrate() once in the calibration pose, and call
/// estimate() every control cycle.
template <typename S>
class TrackerBodyEstimator {
 public:
  /// Starts from `cfg` if it validates (see validate()), else from the
  /// defaults; ok() says which.
  explicit TrackerBodyEstimator(const TrackerBodyConfig<S>& cfg = {}) noexcept : ok_(validate(cfg).ok()) {
    if (ok_) cfg_ = cfg;
    cfg_.source_orientation.normalize();
  }
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] const TrackerBodyConfig<S>& config() const noexcept { return cfg_; }
  [[nodiscard]] const BodyEstimateCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] bool calibrated() const noexcept { return calibrated_; }

  /// One sensor's pose in the source's frame (position in m, at most
  /// 1000 m on each axis; orientation of any sign), measured at t_ns.
  SampleStatus pose(ImuSite site, const Vec3<S>& p, const Quat<S>& q, std::int64_t t_ns) noexcept {
    const int i = static_cast<int>(site);
    if (i < 0 || i >= kBodyImus) return reject(SampleStatus::bad_site);
    if (!all_finite(p) || p.cwiseAbs().maxCoeff() > S(1000) || !all_finite(q.coeffs()) ||
        std::abs(q.norm() - S(1)) > S(0.05)) {
      return reject(SampleStatus::bad_value);
    }
    Sensor& s = sensors_[std::size_t(i)];
    if (s.have && t_ns < s.t_ns) return reject(SampleStatus::out_of_order);
    Quat<S> n = q.normalized();
    if (s.have && n.dot(s.q) < S(0)) n.coeffs() = -n.coeffs();
    s.prev_p = s.have ? s.p : p;
    s.prev_q = s.have ? s.q : n;
    s.prev_t_ns = s.have ? s.t_ns : t_ns;
    s.p = p;
    s.q = n;
    s.t_ns = t_ns;
    s.have = true;
    if (i == int(ImuSite::chest)) keep_hip();
    ++counters_.samples;
    return SampleStatus::accepted;
  }

  /// The person stands in the configured calibration pose facing
  /// heading_rad (about +z, 0 faces +x). A sensor without a sample within
  /// timeout_ns of t_ns stays uncalibrated (its segment a sphere) until the
  /// next calibration.
  CalibrationStatus calibrate(S heading_rad, std::int64_t t_ns) noexcept {
    last_cal_ = body_detail::calibration_step<S>(cfg_.calibration_pose, heading_rad, t_ns, sensors_,
                                                 [&]() noexcept { return calibrate_sensors(heading_rad, t_ns); });
    return last_cal_.status;
  }
  /// The last calibration's result.
  [[nodiscard]] const CalibrationResult<S>& calibration() const noexcept { return last_cal_; }

 private:
  CalibrationStatus calibrate_sensors(S heading_rad, std::int64_t t_ns) noexcept {
    if (!std::isfinite(heading_rad)) return CalibrationStatus::bad_heading;
    if (!fresh(int(ImuSite::chest), t_ns)) return CalibrationStatus::no_chest;
    const Quat<S> psi = body_detail::yaw<S>(heading_rad);
    for (int i = 0; i < kBodyImus; ++i) {
      Sensor& s = sensors_[std::size_t(i)];
      s.calibrated = fresh(i, t_ns);
      if (!s.calibrated) continue;
      const Quat<S> w = psi * body_detail::calibration_orientation<S>(cfg_.calibration_pose, i);
      s.mount = (cfg_.source_orientation * s.q).conjugate() * w;
      s.mount.normalize();
    }
    calibrated_ = true;
    keep_hip();
    ++counters_.calibrations;
    return CalibrationStatus::ok;
  }

 public:
  /// The body at t_ns. Not valid before a calibration with a chest sample.
  void estimate(std::int64_t t_ns, BodyEstimate<S>& out) const noexcept {
    out = BodyEstimate<S>{};
    const int chest = int(ImuSite::chest);
    if (!have_hip_) return;  // no calibrated chest sample yet
    out.valid = true;
    const TrackerBodyConfig<S>& c = cfg_;
    const HumanBodyDims<S>& d = c.body;
    const HumanDimensions<S>& r = c.radii;
    const S theta = S(2) * c.angle_error_rad + c.calibration_pose_error_rad;
    const S e0 = c.position_error_m + c.mount_error_m;
    const S torso_len = d.head_top_height_m - d.torso_bottom_height_m;
    const S shoulder_z = d.shoulder_height_m - d.torso_bottom_height_m;
    const S shoulder_lever = std::hypot(shoulder_z, d.shoulder_half_width_m);
    auto& pt = out.point;
    auto& pe = out.point_error_m;

    // The torso, from the chest sensor; stale: about the last hip, growing.
    const bool chest_ok = usable(chest, t_ns);
    const Segment torso = chest_ok ? segment(chest, Vec3<S>(S(0), S(0), torso_len), theta, e0) : Segment{};
    const S grow = chest_ok ? S(0) : c.walking_speed_mps * seconds(std::max<std::int64_t>(0, t_ns - last_hip_t_ns_));
    const int ti = int(HumanPart::torso_head);
    const Vec3<S> hip = chest_ok ? torso.a : last_hip_;
    pt[int(BodyPoint::hip)] = hip;
    pe[int(BodyPoint::hip)] = chest_ok ? torso.ea : last_hip_error_m_ + grow;
    if (chest_ok) {
      put(out, ti, torso, r.torso_radius_m, SegmentState::measured);
      pt[int(BodyPoint::head_top)] = torso.b;
      pe[int(BodyPoint::head_top)] = torso.eb;
    } else {
      sphere(out, ti, hip, torso_len + r.torso_radius_m + grow, Vec3<S>::Zero(), last_hip_error_m_, state_of(chest));
      pt[int(BodyPoint::head_top)] = hip;
      pe[int(BodyPoint::head_top)] = last_hip_error_m_ + grow + torso_len;
    }

    for (int side = 0; side < 2; ++side) {
      const S out_y = side == 0 ? S(1) : S(-1);
      const int upper = side == 0 ? int(ImuSite::left_upper_arm) : int(ImuSite::right_upper_arm);
      const int fore = upper + 1;  // the forearm follows its upper arm in both orders
      const int i_sh = side == 0 ? int(BodyPoint::l_shoulder) : int(BodyPoint::r_shoulder);
      // The shoulder from the chest (for the spheres of a stale arm).
      Vec3<S> shoulder = hip, v_sh = Vec3<S>::Zero();
      S e_sh = last_hip_error_m_;
      S sh_reach = shoulder_lever + grow;  // how far the shoulder can be from `shoulder`
      if (chest_ok) {
        const Vec3<S> lever = torso.r * Vec3<S>(S(0), out_y * d.shoulder_half_width_m, shoulder_z);
        shoulder = torso.a + lever;
        v_sh = torso.va + torso.w.cross(lever);
        e_sh = torso.ea + body_detail::chord(theta, shoulder_lever);
        sh_reach = S(0);
      }
      Vec3<S> elbow = shoulder, v_el = v_sh;
      S e_el = e_sh, el_reach = sh_reach + d.upper_arm_m;
      if (usable(upper, t_ns)) {
        const Segment u = segment(upper, Vec3<S>(S(0), S(0), -d.upper_arm_m), theta, e0);
        put(out, upper, u, r.upper_arm_radius_m, SegmentState::measured);
        pt[i_sh] = u.a;
        pe[i_sh] = u.ea;
        elbow = u.b;
        v_el = u.vb;
        e_el = u.eb;
        el_reach = S(0);
      } else {
        sphere(out, upper, shoulder, sh_reach + d.upper_arm_m + r.upper_arm_radius_m, v_sh, e_sh, state_of(upper));
        pt[i_sh] = shoulder;
        pe[i_sh] = e_sh + sh_reach;
      }
      pt[i_sh + 1] = elbow;
      pe[i_sh + 1] = e_el + el_reach;
      if (usable(fore, t_ns)) {
        const Segment f = segment(fore, Vec3<S>(S(0), S(0), -d.forearm_m), theta, e0);
        put(out, fore, f, r.forearm_radius_m, SegmentState::measured);
        pt[i_sh + 2] = f.b;
        pe[i_sh + 2] = f.eb;
      } else {
        sphere(out, fore, elbow, el_reach + d.forearm_m + r.forearm_radius_m, v_el, e_el, state_of(fore));
        pt[i_sh + 2] = elbow;
        pe[i_sh + 2] = e_el + el_reach;
      }
    }
    out.error_bound_m = S(0);
    for (int k = 0; k < kHumanCapsules; ++k) {
      out.error_bound_m = std::max(out.error_bound_m, out.capsule_error_m[std::size_t(k)]);
      out.capsules[std::size_t(k)].radius += std::max(S(0), out.capsule_error_m[std::size_t(k)] - c.error_budget_m);
    }
    out.inflation_m = grow;
    out.base_age_ns = std::max<std::int64_t>(0, t_ns - last_hip_t_ns_);
    out.base_fresh = chest_ok;
    out.stale_sensor_ns = body_detail::stale_for(sensors_, t_ns, c.timeout_ns);
  }

 private:
  struct Sensor {
    Vec3<S> p = Vec3<S>::Zero(), prev_p = Vec3<S>::Zero();  ///< source frame, m
    Quat<S> q = Quat<S>::Identity(), prev_q = Quat<S>::Identity();
    Quat<S> mount = Quat<S>::Identity();  ///< M_i
    std::int64_t t_ns = 0, prev_t_ns = 0;
    bool have = false;
    bool calibrated = false;
  };
  /// One placed segment: ends, their velocities, bounds; its rotation and rate.
  struct Segment {
    Vec3<S> a = Vec3<S>::Zero(), b = Vec3<S>::Zero(), va = Vec3<S>::Zero(), vb = Vec3<S>::Zero();
    Vec3<S> w = Vec3<S>::Zero();
    Quat<S> r = Quat<S>::Identity();
    S ea = S(0), eb = S(0);
  };

  static S seconds(std::int64_t ns) noexcept { return S(ns) / S(1e9); }

  SampleStatus reject(SampleStatus s) noexcept {
    ++counters_.rejected_samples;
    return s;
  }
  [[nodiscard]] bool fresh(int i, std::int64_t t_ns) const noexcept {
    const Sensor& s = sensors_[std::size_t(i)];
    return s.have && t_ns - s.t_ns <= cfg_.timeout_ns;
  }
  [[nodiscard]] bool usable(int i, std::int64_t t_ns) const noexcept {
    return calibrated() && sensors_[std::size_t(i)].calibrated && fresh(i, t_ns);
  }
  [[nodiscard]] SegmentState state_of(int i) const noexcept {
    return sensors_[std::size_t(i)].calibrated ? SegmentState::conservative : SegmentState::uncalibrated;
  }

  /// Segment i from its sensor's latest sample (and, for the velocities,
  /// the one before): proximal end, distal end at `axis` in the segment
  /// frame.
  [[nodiscard]] Segment segment(int i, const Vec3<S>& axis, S theta, S e0) const noexcept {
    const Sensor& s = sensors_[std::size_t(i)];
    const TrackerBodyConfig<S>& c = cfg_;
    const Vec3<S>& m = c.mount_m[std::size_t(i)];
    Segment g;
    g.r = c.source_orientation * s.q * s.mount;
    const Vec3<S> p = c.source_position_m + c.source_orientation * s.p;
    g.a = p - g.r * m;
    g.b = g.a + g.r * axis;
    g.ea = e0 + body_detail::chord(theta, m.norm());
    g.eb = e0 + body_detail::chord(theta, Vec3<S>(axis - m).norm());
    const S dt = seconds(s.t_ns - s.prev_t_ns);
    if (dt > S(0)) {
      const Eigen::AngleAxis<S> turn(s.q * s.prev_q.conjugate());
      g.w = c.source_orientation * (turn.axis() * (turn.angle() / dt));
      const Vec3<S> v = c.source_orientation * Vec3<S>((s.p - s.prev_p) / dt);
      if (!all_finite(g.w) || !all_finite(v)) {
        g.w.setZero();
      } else {
        g.va = v + g.w.cross(Vec3<S>(g.a - p));
        g.vb = v + g.w.cross(Vec3<S>(g.b - p));
      }
    }
    return g;
  }

  /// The hip from the latest chest sample, if calibrated: what a stale
  /// chest holds.
  void keep_hip() noexcept {
    const int chest = int(ImuSite::chest);
    if (!calibrated() || !sensors_[std::size_t(chest)].calibrated) return;
    const Segment g = segment(chest, Vec3<S>::Zero(), S(2) * cfg_.angle_error_rad + cfg_.calibration_pose_error_rad,
                              cfg_.position_error_m + cfg_.mount_error_m);
    last_hip_ = g.a;
    last_hip_error_m_ = g.ea;
    last_hip_t_ns_ = sensors_[std::size_t(chest)].t_ns;
    have_hip_ = true;
  }

  static void put(BodyEstimate<S>& out, int k, const Segment& g, S radius, SegmentState st) noexcept {
    out.capsules[std::size_t(k)] = Capsule<S>{g.a, g.b, radius};
    out.vel_a[std::size_t(k)] = g.va;
    out.vel_b[std::size_t(k)] = g.vb;
    out.state[std::size_t(k)] = st;
    out.capsule_error_m[std::size_t(k)] = std::max(g.ea, g.eb);
  }
  static void sphere(BodyEstimate<S>& out, int k, const Vec3<S>& centre, S radius, const Vec3<S>& v, S error_m,
                     SegmentState st) noexcept {
    out.capsules[std::size_t(k)] = Capsule<S>{centre, centre, radius};
    out.vel_a[std::size_t(k)] = out.vel_b[std::size_t(k)] = v;
    out.state[std::size_t(k)] = st;
    out.capsule_error_m[std::size_t(k)] = error_m;
  }

  TrackerBodyConfig<S> cfg_{};
  bool ok_ = false;
  BodyEstimateCounters counters_{};
  std::array<Sensor, kBodyImus> sensors_{};
  CalibrationResult<S> last_cal_{};
  bool calibrated_ = false;
  Vec3<S> last_hip_ = Vec3<S>::Zero();
  S last_hip_error_m_ = S(0);
  std::int64_t last_hip_t_ns_ = 0;
  bool have_hip_ = false;
};

}  // namespace sidestep
