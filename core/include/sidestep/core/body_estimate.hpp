// sidestep core: the person's body from five IMUs and the laser tracker
// (paper, "Human and Robot Representation": one IMU on the chest, one on
// each upper arm and forearm; the base position from the laser at leg
// height). The model, its assumptions and its error bound are written up in
// docs/body-estimate.md; in short:
//
//   Frames. The world is the robot base frame (z up). Each IMU reports its
//   sensor frame's orientation Q_i in a navigation frame N (z up, from
//   gravity). The suit's IMUs share one navigation frame whose heading in
//   the world is g: known at calibration (BodyEstimateConfig::nav_heading_rad:
//   for IMUs with magnetometers the cell's heading of magnetic north, for
//   magnetometer-free ones the heading of the jig they were reset in), then
//   drifting, corrected from the laser track.
//
//   Segments. Each segment has a frame that, in the N-pose, equals the body
//   frame (x forward, y left, z up). The torso's axis is its +z from the hip
//   to the top of the head axis; an arm segment's axis is its -z (shoulder to
//   elbow, elbow to hand centre). The segment lengths and the capsule radii
//   come from the configured body (core/human.hpp, DIN 33402 defaults).
//
//   Calibration. The person holds the calibration pose (N-pose: upright,
//   arms hanging; T-pose: arms horizontal to the sides) facing a known
//   heading psi. Each segment's world orientation is then W_i = Yaw(psi) C_i,
//   and the sensor-to-segment mounting is solved once:
//     M_i = Q_i(cal)^-1 Yaw(g_cal)^-1 W_i.
//   Afterwards R_i(t) = Yaw(g_cal + delta(t)) Q_i(t) M_i, with delta the
//   heading correction.
//
//   Heading drift. While the person walks steadily (speed >= min speed, the
//   direction within a tolerance for walk_window_ns), their chest faces
//   where they walk, within walk_heading_error_rad. When the heading's error
//   bound has grown past what such a reset gives, delta is reset so that
//   the chest faces the walking direction.
//
//   The error bound of a key point is the base error plus, along the chain,
//   min(theta_k, 2) x segment length (the chord of a rotation by theta_k),
//   with theta_k the segment's orientation error bound:
//     2 x imu_angle_error (live, and baked into M_i at calibration)
//     + calibration_pose_error + nav_heading_error (at calibration)
//     + the heading's bound now: its last reference's error + drift since,
//       plus, for the arm sensors, relative_drift_rate x time since
//       calibration (the laser sees the chest's heading only).
//   The cell adds CellConfig::estimate_error_m (the budget) to d_cr; what a
//   capsule's bound exceeds the budget by is added to its radius.
//
//   Staleness. A sensor whose latest sample is older than imu_timeout_ns
//   (or that was absent at calibration) makes its segment conservative: a
//   stale forearm is a sphere about the elbow of the forearm's reach, a
//   stale upper arm makes both of its arm's capsules a sphere about the
//   shoulder of the whole arm's reach, a stale chest makes all five a
//   sphere about the hip of the body's reach. A base older than
//   base_fresh_ns holds its last position and every radius grows by
//   walking_speed x its age. The cell's person policy (core/cell.hpp) still
//   applies on top: the board reports no_data when the base is older than
//   the cell's sensor period allows.
//
// Pure, noexcept, allocation-free, deterministic; time in integer ns.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include "sidestep/core/config_check.hpp"
#include "sidestep/core/geometry.hpp"
#include "sidestep/core/human.hpp"

namespace sidestep {

template <typename S>
using Quat = Eigen::Quaternion<S>;

/// The suit's IMUs, in the order of the capsules they place (HumanPart).
enum class ImuSite : int {
  left_upper_arm = static_cast<int>(HumanPart::left_upper_arm),
  left_forearm = static_cast<int>(HumanPart::left_forearm),
  right_upper_arm = static_cast<int>(HumanPart::right_upper_arm),
  right_forearm = static_cast<int>(HumanPart::right_forearm),
  chest = static_cast<int>(HumanPart::torso_head),  ///< places the torso-and-head capsule
};
inline constexpr int kBodyImus = kHumanCapsules;

enum class CalibrationPose : unsigned char {
  n_pose,  ///< upright, arms hanging at the sides, elbows straight
  t_pose,  ///< upright, arms straight out to the sides, horizontal
};

/// The estimate's configuration. Units in the names; times in ns.
template <typename S>
struct BodyEstimateConfig {
  HumanBodyDims<S> body{};
  HumanDimensions<S> radii{};
  S floor_z_m = S(0);  ///< the floor's height in the robot base frame
  CalibrationPose calibration_pose = CalibrationPose::n_pose;
  /// The navigation frame's heading in the world at calibration, and how
  /// well it is known.
  S nav_heading_rad = S(0);
  S nav_heading_error_rad = S(0.0175);
  /// One sample's orientation error (the paper's Technaid IMUs: 1 deg).
  S imu_angle_error_rad = S(0.0175);
  /// How far a segment may be from the nominal calibration pose.
  S calibration_pose_error_rad = S(0.035);
  /// Heading drift: of the chest's (common to the suit, corrected by the
  /// laser) and of any other sensor relative to the chest (not observed).
  S heading_drift_rate_rad_s = S(0.0005);
  S relative_drift_rate_rad_s = S(0.0002);
  /// The walking-heading reset (see the header comment).
  S walk_min_speed_mps = S(0.4);
  S walk_tolerance_rad = S(0.15);
  std::int64_t walk_window_ns = 1'000'000'000;
  S walk_heading_error_rad = S(0.17);
  /// Staleness.
  std::int64_t imu_timeout_ns = 100'000'000;
  std::int64_t base_fresh_ns = 150'000'000;
  S walking_speed_mps = S(1.6);  ///< how far an unseen person walks (ISO 13855)
  /// The share of the bound that the cell adds to d_cr (its
  /// estimate_error_m); beyond it, the bound inflates the radii.
  S error_budget_m = S(0);
};

enum class BodyConfigField : unsigned char {
  none,
  body,  ///< a length or height not finite, <= 0, or out of order
  radii,
  floor_z,
  nav_heading,
  angle_errors,  ///< an error or drift rate not finite or < 0
  walk,
  timeouts,
  walking_speed,
  error_budget,
};

/// Key points of the chain, in the order of their error bounds.
enum class BodyPoint : int { hip = 0, head_top, l_shoulder, l_elbow, l_hand, r_shoulder, r_elbow, r_hand };
inline constexpr int kBodyPoints = 8;

enum class SampleStatus : unsigned char {
  accepted,
  bad_value,     ///< not finite, out of range, or a quaternion whose norm is not 1 +- 0.05
  out_of_order,  ///< older than the sensor's last accepted sample
  bad_site,
};

enum class CalibrationStatus : unsigned char {
  ok,
  no_chest,     ///< no chest sample within imu_timeout_ns: nothing calibrated
  bad_heading,  ///< not finite
};

/// The calibration as a step of its own, with its result: the pose the
/// person stood in, the heading they faced (the commissioned one, in the
/// robot base frame: the board's imu_suit.calibration_heading_deg; never a
/// measurement), when, and which sensors it calibrated (a sensor without a
/// fresh sample stays uncalibrated: its segment is a reach sphere).
template <typename S>
struct CalibrationResult {
  CalibrationStatus status = CalibrationStatus::no_chest;
  bool done = false;  ///< a calibration was attempted
  CalibrationPose pose = CalibrationPose::n_pose;
  S heading_rad = S(0);
  std::int64_t t_ns = 0;
  int sensors_calibrated = 0;  ///< of kBodyImus
};

/// What a segment is this cycle.
enum class SegmentState : unsigned char {
  measured,      ///< from its IMU (and its chain's)
  conservative,  ///< a reach sphere: its IMU, or one up its chain, is stale
  uncalibrated,  ///< a reach sphere: its IMU was absent at calibration (or none yet)
};

template <typename S>
struct BodyEstimate {
  bool valid = false;                                 ///< false: no base sample yet; no capsules
  std::array<Capsule<S>, kHumanCapsules> capsules{};  ///< HumanPart order, radii inflated
  std::array<Vec3<S>, kHumanCapsules> vel_a{}, vel_b{};
  std::array<SegmentState, kHumanCapsules> state{};
  std::array<S, kHumanCapsules> capsule_error_m{};  ///< the bound at the worse of its endpoints
  std::array<Vec3<S>, kBodyPoints> point{};         ///< key points (a sphere's centre for a stale chain)
  std::array<S, kBodyPoints> point_error_m{};
  S error_bound_m = S(0);  ///< the largest capsule_error_m
  S inflation_m = S(0);    ///< the stale base's growth (walking_speed x age), on every radius
  std::int64_t base_age_ns = 0;
  bool base_fresh = false;
  /// How long the longest-stale calibrated sensor has been past its
  /// timeout (its segment a reach sphere meanwhile); 0: every one fresh.
  /// The cell stops when it outlasts the person policy's timeout
  /// (CellInput::sensor_stale_ns).
  std::int64_t stale_sensor_ns = 0;
  S heading_correction_rad = S(0);  ///< delta
  S heading_error_rad = S(0);       ///< the chest heading's bound now
};

struct BodyEstimateCounters {
  std::uint64_t samples = 0, rejected_samples = 0;
  std::uint64_t base_samples = 0, rejected_base = 0;
  std::uint64_t calibrations = 0, heading_resets = 0;
};

namespace body_detail {

/// The longest any calibrated sensor has been past `timeout_ns` at t_ns (0: none).
template <typename Sensors>
[[nodiscard]] std::int64_t stale_for(const Sensors& sensors, std::int64_t t_ns, std::int64_t timeout_ns) noexcept {
  std::int64_t worst = 0;
  for (const auto& s : sensors) {
    if (s.calibrated) worst = std::max(worst, t_ns - s.t_ns - timeout_ns);
  }
  return worst;
}

template <typename S>
[[nodiscard]] Quat<S> yaw(S a) noexcept {
  return Quat<S>(Eigen::AngleAxis<S>(a, Vec3<S>::UnitZ()));
}

template <typename S>
[[nodiscard]] S wrap(S a) noexcept {
  const S pi = S(3.14159265358979323846);
  a = std::remainder(a, S(2) * pi);
  return a;
}

/// The segment's orientation in the body frame in the calibration pose.
template <typename S>
[[nodiscard]] Quat<S> calibration_orientation(CalibrationPose pose, int site) noexcept {
  if (pose == CalibrationPose::n_pose || site == int(ImuSite::chest)) return Quat<S>::Identity();
  const bool left = site == int(ImuSite::left_upper_arm) || site == int(ImuSite::left_forearm);
  // About +x by +90 deg the arm's -z axis points to +y (left), by -90 to -y.
  const S half_pi = S(1.57079632679489661923);
  return Quat<S>(Eigen::AngleAxis<S>(left ? half_pi : -half_pi, Vec3<S>::UnitX()));
}

template <typename S>
[[nodiscard]] bool finite_pos(S x) noexcept {
  return std::isfinite(x) && x > S(0);
}
template <typename S>
[[nodiscard]] bool finite_nonneg(S x) noexcept {
  return std::isfinite(x) && x >= S(0);
}

/// A calibration step's result around `run` (the sensors' calibration,
/// returning its status) over `sensors` (each with its `calibrated` flag).
template <typename S, typename Sensors, typename Run>
[[nodiscard]] CalibrationResult<S> calibration_step(CalibrationPose pose, S heading_rad, std::int64_t t_ns,
                                                    const Sensors& sensors, Run&& run) noexcept {
  CalibrationResult<S> r;
  r.done = true;
  r.pose = pose;
  r.heading_rad = heading_rad;
  r.t_ns = t_ns;
  r.status = run();
  for (const auto& sensor : sensors) r.sensors_calibrated += sensor.calibrated ? 1 : 0;
  return r;
}

/// The chord of a rotation by theta of a lever of length l: at most 2 l.
template <typename S>
[[nodiscard]] S chord(S theta, S l) noexcept {
  return std::min(theta, S(2)) * l;
}

}  // namespace body_detail

template <typename S>
using BodyConfigCheck = ConfigCheck<BodyConfigField, S>;

template <typename S>
[[nodiscard]] BodyConfigCheck<S> validate(const BodyEstimateConfig<S>& c) noexcept {
  using body_detail::finite_nonneg;
  using body_detail::finite_pos;
  using F = BodyConfigField;
  const HumanBodyDims<S>& b = c.body;
  for (const S v : {b.torso_bottom_height_m, b.upper_arm_m, b.forearm_m, b.shoulder_half_width_m}) {
    if (!finite_pos(v)) return {F::body, v, "lengths must be > 0"};
  }
  for (const S v : {b.shoulder_height_m, b.head_top_height_m}) {
    if (!std::isfinite(v) || !(v > b.torso_bottom_height_m)) return {F::body, v, "must be above the torso's bottom"};
  }
  if (b.head_top_height_m > S(3)) return {F::body, b.head_top_height_m, "the head's top must be <= 3 m"};
  for (const S v : {c.radii.upper_arm_radius_m, c.radii.forearm_radius_m, c.radii.torso_radius_m}) {
    if (!finite_pos(v)) return {F::radii, v, "must be > 0"};
  }
  if (c.radii.torso_radius_m > S(1)) return {F::radii, c.radii.torso_radius_m, "the torso's radius must be <= 1 m"};
  if (!std::isfinite(c.floor_z_m) || std::abs(c.floor_z_m) > S(10))
    return {F::floor_z, c.floor_z_m, "must be in [-10, 10] m"};
  if (!std::isfinite(c.nav_heading_rad)) return {F::nav_heading, c.nav_heading_rad, "must be finite"};
  for (const S v : {c.nav_heading_error_rad, c.imu_angle_error_rad, c.calibration_pose_error_rad,
                    c.heading_drift_rate_rad_s, c.relative_drift_rate_rad_s, c.walk_heading_error_rad}) {
    if (!finite_nonneg(v)) return {F::angle_errors, v, "must be >= 0"};
  }
  for (const S v : {c.walk_min_speed_mps, c.walk_tolerance_rad}) {
    if (!finite_pos(v)) return {F::walk, v, "must be > 0"};
  }
  if (c.walk_window_ns <= 0) return {F::walk, S(c.walk_window_ns), "must be > 0"};
  for (const std::int64_t t : {c.imu_timeout_ns, c.base_fresh_ns}) {
    if (t <= 0) return {F::timeouts, S(t), "must be > 0"};
  }
  if (!finite_pos(c.walking_speed_mps)) return {F::walking_speed, c.walking_speed_mps, "must be > 0"};
  if (!finite_nonneg(c.error_budget_m)) return {F::error_budget, c.error_budget_m, "must be >= 0"};
  return {};
}

/// One person's body from the suit and the laser track. Feed it samples as
/// they arrive (imu(), base()), calibrate() once in the calibration pose,
/// and call estimate() every control cycle.
template <typename S>
class BodyEstimator {
 public:
  /// Starts from `cfg` if it validates (see validate()), else from the
  /// defaults; ok() says which.
  explicit BodyEstimator(const BodyEstimateConfig<S>& cfg = {}) noexcept : ok_(validate(cfg).ok()) {
    if (ok_) cfg_ = cfg;
  }
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] const BodyEstimateConfig<S>& config() const noexcept { return cfg_; }
  [[nodiscard]] const BodyEstimateCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] bool calibrated() const noexcept { return t_cal_ns_ >= 0; }

  /// One IMU's orientation (sensor in the navigation frame, any sign),
  /// measured at t_ns.
  SampleStatus imu(ImuSite site, const Quat<S>& q, std::int64_t t_ns) noexcept {
    const int i = static_cast<int>(site);
    if (i < 0 || i >= kBodyImus) return reject(SampleStatus::bad_site);
    if (!all_finite(q.coeffs()) || std::abs(q.norm() - S(1)) > S(0.05)) return reject(SampleStatus::bad_value);
    Sensor& s = sensors_[i];
    if (s.have && t_ns < s.t_ns) return reject(SampleStatus::out_of_order);
    Quat<S> n = q.normalized();
    if (s.have) {
      // The rotation since the last sample, for the angular velocity; the
      // sign is chosen so that it is the short way round.
      if (n.dot(s.q) < S(0)) n.coeffs() = -n.coeffs();
      const S dt = seconds(t_ns - s.t_ns);
      if (dt > S(0)) {
        const Eigen::AngleAxis<S> d(n * s.q.conjugate());
        s.omega_nav = d.axis() * (d.angle() / dt);
        if (!all_finite(s.omega_nav)) s.omega_nav.setZero();
      }
    }
    s.q = n;
    s.t_ns = t_ns;
    s.have = true;
    ++counters_.samples;
    return SampleStatus::accepted;
  }

  /// The laser track: floor position (m, at most 1000 m on each axis) and
  /// velocity (m/s, at most 100) in the robot base frame, the position's
  /// error bound (m), measured at t_ns.
  SampleStatus base(const Vec2<S>& p, const Vec2<S>& v, S error_m, std::int64_t t_ns) noexcept {
    const S lim = S(1000);  // a cell is metres wide; far beyond, the capsules' own range would be at stake
    if (!all_finite(p) || !all_finite(v) || !body_detail::finite_nonneg(error_m) || p.cwiseAbs().maxCoeff() > lim ||
        v.cwiseAbs().maxCoeff() > S(100) || error_m > S(10)) {
      ++counters_.rejected_base;
      return SampleStatus::bad_value;
    }
    if (have_base_ && t_ns < base_t_ns_) {
      ++counters_.rejected_base;
      return SampleStatus::out_of_order;
    }
    base_p_ = p;
    base_v_ = v;
    base_err_ = error_m;
    base_t_ns_ = t_ns;
    have_base_ = true;
    ++counters_.base_samples;
    walk(t_ns);
    return SampleStatus::accepted;
  }

  /// The person stands in the configured calibration pose facing
  /// heading_rad (about +z, 0 faces +x). Uses each sensor's latest sample;
  /// a sensor without one within imu_timeout_ns of t_ns is uncalibrated
  /// (its segment conservative) until the next calibration. Resets the
  /// heading correction.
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
    const Quat<S> g_inv = body_detail::yaw<S>(-cfg_.nav_heading_rad);
    const Quat<S> psi = body_detail::yaw<S>(heading_rad);
    for (int i = 0; i < kBodyImus; ++i) {
      Sensor& s = sensors_[i];
      s.calibrated = fresh(i, t_ns);
      if (!s.calibrated) continue;
      const Quat<S> w = psi * body_detail::calibration_orientation<S>(cfg_.calibration_pose, i);
      s.mount = s.q.conjugate() * g_inv * w;
      s.mount.normalize();
    }
    t_cal_ns_ = t_ns;
    delta_ = S(0);
    t_ref_ns_ = t_ns;
    heading_ref_err_ = cfg_.nav_heading_error_rad;
    walk_start_ns_ = -1;
    ++counters_.calibrations;
    return CalibrationStatus::ok;
  }

 public:
  /// The body at t_ns (>= the samples' times for meaningful ages).
  void estimate(std::int64_t t_ns, BodyEstimate<S>& out) const noexcept {
    out = BodyEstimate<S>{};
    out.heading_correction_rad = delta_;
    if (!have_base_) return;
    out.valid = true;
    const BodyEstimateConfig<S>& c = cfg_;
    const HumanBodyDims<S>& d = c.body;
    const HumanDimensions<S>& r = c.radii;

    // The base: predicted while fresh, held and inflated when stale.
    const std::int64_t age = std::max<std::int64_t>(0, t_ns - base_t_ns_);
    out.base_age_ns = age;
    out.base_fresh = age <= c.base_fresh_ns;
    out.stale_sensor_ns = body_detail::stale_for(sensors_, t_ns, c.imu_timeout_ns);
    Vec2<S> p = base_p_;
    if (out.base_fresh) {
      p += base_v_ * seconds(age);
    } else {
      out.inflation_m = c.walking_speed_mps * seconds(age);
    }
    const Vec3<S> hip(p.x(), p.y(), c.floor_z_m + d.torso_bottom_height_m);
    const Vec3<S> v_hip(base_v_.x(), base_v_.y(), S(0));
    const S e_base = base_err_;

    // The orientation error bounds.
    const S heading = heading_bound(t_ns);
    out.heading_error_rad = heading;
    const S since_cal = calibrated() ? seconds(std::max<std::int64_t>(0, t_ns - t_cal_ns_)) : S(0);
    const S fixed = S(2) * c.imu_angle_error_rad + c.calibration_pose_error_rad + c.nav_heading_error_rad;
    const S theta_chest = fixed + heading;
    const S theta_arm = theta_chest + c.relative_drift_rate_rad_s * since_cal;

    const S torso_len = d.head_top_height_m - d.torso_bottom_height_m;
    const Vec3<S> head_body(S(0), S(0), torso_len);
    const S shoulder_z = d.shoulder_height_m - d.torso_bottom_height_m;
    const S shoulder_lever = std::hypot(shoulder_z, d.shoulder_half_width_m);
    const S arm_reach = d.upper_arm_m + d.forearm_m;
    const S r_arm = std::max(r.upper_arm_radius_m, r.forearm_radius_m);

    auto& pt = out.point;
    auto& pe = out.point_error_m;
    pt[int(BodyPoint::hip)] = hip;
    pe[int(BodyPoint::hip)] = e_base;

    const int chest = int(ImuSite::chest);
    const bool chest_ok = usable(chest, t_ns);
    if (!chest_ok) {
      // Everything about the hip: any lean, any arm.
      const S reach = std::max(torso_len + r.torso_radius_m, shoulder_lever + arm_reach + r_arm);
      const SegmentState st = sensors_[chest].calibrated ? SegmentState::conservative : SegmentState::uncalibrated;
      for (int k = 0; k < kBodyPoints; ++k) {
        pt[k] = hip;
        pe[k] = e_base;
      }
      for (int k = 0; k < kHumanCapsules; ++k) {
        out.capsules[k] = Capsule<S>{hip, hip, reach};
        out.vel_a[k] = out.vel_b[k] = v_hip;
        out.state[k] = st;
        out.capsule_error_m[k] = e_base;
      }
      finish(out);
      return;
    }
    const Quat<S> rc = world(chest);
    const Vec3<S> w_c = world_rate(chest);
    const Vec3<S> head = hip + rc * head_body;
    pt[int(BodyPoint::head_top)] = head;
    pe[int(BodyPoint::head_top)] = e_base + body_detail::chord(theta_chest, torso_len);
    const int torso = int(HumanPart::torso_head);
    out.capsules[torso] = Capsule<S>{hip, head, r.torso_radius_m};
    out.vel_a[torso] = v_hip;
    out.vel_b[torso] = v_hip + w_c.cross(Vec3<S>(head - hip));
    out.state[torso] = SegmentState::measured;
    out.capsule_error_m[torso] = pe[int(BodyPoint::head_top)];

    ArmFrame f;
    f.hip = hip;
    f.v_hip = v_hip;
    f.rc = rc;
    f.w_c = w_c;
    f.e_base = e_base;
    f.theta_chest = theta_chest;
    f.theta_arm = theta_arm;
    f.shoulder_z = shoulder_z;
    f.shoulder_lever = shoulder_lever;
    f.arm_reach = arm_reach;
    f.r_arm = r_arm;
    for (int side = 0; side < 2; ++side) estimate_arm(side, t_ns, f, out);
    finish(out);
  }

 private:
  /// What the arms hang from: the hip, the chest's rotation and rate, the
  /// base's error and the angle bounds (see estimate()).
  struct ArmFrame {
    Vec3<S> hip = Vec3<S>::Zero(), v_hip = Vec3<S>::Zero(), w_c = Vec3<S>::Zero();
    Quat<S> rc = Quat<S>::Identity();
    S e_base = S(0), theta_chest = S(0), theta_arm = S(0);
    S shoulder_z = S(0), shoulder_lever = S(0), arm_reach = S(0), r_arm = S(0);
  };

  /// One arm (side 0: left): measured segment by segment from the shoulder,
  /// and from the first unusable sensor on, everything it could reach.
  void estimate_arm(int side, std::int64_t t_ns, const ArmFrame& f, BodyEstimate<S>& out) const noexcept {
    const HumanBodyDims<S>& d = cfg_.body;
    const HumanDimensions<S>& r = cfg_.radii;
    auto& pt = out.point;
    auto& pe = out.point_error_m;
    const Vec3<S>& hip = f.hip;
    const Vec3<S>& v_hip = f.v_hip;
    const Quat<S>& rc = f.rc;
    const Vec3<S>& w_c = f.w_c;
    const S e_base = f.e_base, theta_chest = f.theta_chest, theta_arm = f.theta_arm;
    const S shoulder_z = f.shoulder_z, shoulder_lever = f.shoulder_lever, arm_reach = f.arm_reach, r_arm = f.r_arm;
    const S out_y = side == 0 ? S(1) : S(-1);
    const int upper = side == 0 ? int(ImuSite::left_upper_arm) : int(ImuSite::right_upper_arm);
    const int fore = upper + 1;  // the forearm follows its upper arm in both orders
    const int i_sh = side == 0 ? int(BodyPoint::l_shoulder) : int(BodyPoint::r_shoulder);
    const Vec3<S> shoulder = hip + rc * Vec3<S>(S(0), out_y * d.shoulder_half_width_m, shoulder_z);
    const Vec3<S> v_sh = v_hip + w_c.cross(Vec3<S>(shoulder - hip));
    const S e_sh = e_base + body_detail::chord(theta_chest, shoulder_lever);
    pt[i_sh] = shoulder;
    pe[i_sh] = e_sh;
    if (!usable(upper, t_ns)) {
      const SegmentState st = sensors_[upper].calibrated ? SegmentState::conservative : SegmentState::uncalibrated;
      for (int k : {upper, fore}) {
        out.capsules[k] = Capsule<S>{shoulder, shoulder, arm_reach + r_arm};
        out.vel_a[k] = out.vel_b[k] = v_sh;
        out.state[k] = st;
        out.capsule_error_m[k] = e_sh;
      }
      pt[i_sh + 1] = pt[i_sh + 2] = shoulder;
      pe[i_sh + 1] = pe[i_sh + 2] = e_sh;
      return;
    }
    const Quat<S> ru = world(upper);
    const Vec3<S> elbow = shoulder + ru * Vec3<S>(S(0), S(0), -d.upper_arm_m);
    const Vec3<S> v_el = v_sh + world_rate(upper).cross(Vec3<S>(elbow - shoulder));
    const S e_el = e_sh + body_detail::chord(theta_arm, d.upper_arm_m);
    pt[i_sh + 1] = elbow;
    pe[i_sh + 1] = e_el;
    out.capsules[upper] = Capsule<S>{shoulder, elbow, r.upper_arm_radius_m};
    out.vel_a[upper] = v_sh;
    out.vel_b[upper] = v_el;
    out.state[upper] = SegmentState::measured;
    out.capsule_error_m[upper] = e_el;
    if (!usable(fore, t_ns)) {
      out.capsules[fore] = Capsule<S>{elbow, elbow, d.forearm_m + r.forearm_radius_m};
      out.vel_a[fore] = out.vel_b[fore] = v_el;
      out.state[fore] = sensors_[fore].calibrated ? SegmentState::conservative : SegmentState::uncalibrated;
      out.capsule_error_m[fore] = e_el;
      pt[i_sh + 2] = elbow;
      pe[i_sh + 2] = e_el;
      return;
    }
    const Vec3<S> hand = elbow + world(fore) * Vec3<S>(S(0), S(0), -d.forearm_m);
    const S e_hand = e_el + body_detail::chord(theta_arm, d.forearm_m);
    pt[i_sh + 2] = hand;
    pe[i_sh + 2] = e_hand;
    out.capsules[fore] = Capsule<S>{elbow, hand, r.forearm_radius_m};
    out.vel_a[fore] = v_el;
    out.vel_b[fore] = v_el + world_rate(fore).cross(Vec3<S>(hand - elbow));
    out.state[fore] = SegmentState::measured;
    out.capsule_error_m[fore] = e_hand;
  }

  struct Sensor {
    Quat<S> q = Quat<S>::Identity();      ///< latest sample, unit
    Quat<S> mount = Quat<S>::Identity();  ///< M_i
    Vec3<S> omega_nav = Vec3<S>::Zero();  ///< rad/s, navigation frame
    std::int64_t t_ns = 0;
    bool have = false;
    bool calibrated = false;
  };

  static S seconds(std::int64_t ns) noexcept { return S(ns) / S(1e9); }

  SampleStatus reject(SampleStatus s) noexcept {
    ++counters_.rejected_samples;
    return s;
  }
  [[nodiscard]] bool fresh(int i, std::int64_t t_ns) const noexcept {
    const Sensor& s = sensors_[i];
    return s.have && t_ns - s.t_ns <= cfg_.imu_timeout_ns;
  }
  [[nodiscard]] bool usable(int i, std::int64_t t_ns) const noexcept {
    return calibrated() && sensors_[i].calibrated && fresh(i, t_ns);
  }
  [[nodiscard]] Quat<S> nav_to_world() const noexcept { return body_detail::yaw<S>(cfg_.nav_heading_rad + delta_); }
  [[nodiscard]] Quat<S> world(int i) const noexcept { return nav_to_world() * sensors_[i].q * sensors_[i].mount; }
  [[nodiscard]] Vec3<S> world_rate(int i) const noexcept { return nav_to_world() * sensors_[i].omega_nav; }

  /// The chest heading's error bound at t: the last reference's error plus
  /// the drift since.
  [[nodiscard]] S heading_bound(std::int64_t t_ns) const noexcept {
    if (!calibrated()) return S(0);
    return heading_ref_err_ + cfg_.heading_drift_rate_rad_s * seconds(std::max<std::int64_t>(0, t_ns - t_ref_ns_));
  }

  /// The walking-heading reset, on each base sample.
  void walk(std::int64_t t_ns) noexcept {
    const S speed = base_v_.norm();
    const int chest = int(ImuSite::chest);
    if (!calibrated() || speed < cfg_.walk_min_speed_mps || !usable(chest, t_ns)) {
      walk_start_ns_ = -1;
      return;
    }
    const S dir = std::atan2(base_v_.y(), base_v_.x());
    if (walk_start_ns_ < 0 || std::abs(body_detail::wrap(dir - walk_dir_)) > cfg_.walk_tolerance_rad) {
      walk_start_ns_ = t_ns;
      walk_dir_ = dir;
      return;
    }
    if (t_ns - walk_start_ns_ < cfg_.walk_window_ns) return;
    // After a reset the heading is the walking direction's error plus what
    // the chest's orientation itself may be off by (fixed), whose effect on
    // the heading of a forward axis at least 0.5 from vertical (the chest
    // within 25 deg of upright, less the error) is at most doubled.
    const S fixed = S(2) * cfg_.imu_angle_error_rad + cfg_.calibration_pose_error_rad + cfg_.nav_heading_error_rad;
    if (fixed > S(0.4)) return;
    const S after = cfg_.walk_heading_error_rad + S(2) * fixed;
    if (heading_bound(t_ns) <= after) return;
    const Vec3<S> fwd = world(chest) * Vec3<S>::UnitX();
    if (std::hypot(fwd.x(), fwd.y()) < S(0.9)) return;  // not upright: no reset
    delta_ = body_detail::wrap(delta_ + body_detail::wrap(dir - std::atan2(fwd.y(), fwd.x())));
    t_ref_ns_ = t_ns;
    heading_ref_err_ = after;
    walk_start_ns_ = t_ns;
    walk_dir_ = dir;
    ++counters_.heading_resets;
  }

  /// The budget, the inflation and the overall bound.
  void finish(BodyEstimate<S>& out) const noexcept {
    out.error_bound_m = S(0);
    for (int k = 0; k < kHumanCapsules; ++k) {
      out.error_bound_m = std::max(out.error_bound_m, out.capsule_error_m[k]);
      out.capsules[k].radius += std::max(S(0), out.capsule_error_m[k] - cfg_.error_budget_m) + out.inflation_m;
    }
  }

  BodyEstimateConfig<S> cfg_{};
  bool ok_ = false;
  BodyEstimateCounters counters_{};
  std::array<Sensor, kBodyImus> sensors_{};
  CalibrationResult<S> last_cal_{};
  Vec2<S> base_p_ = Vec2<S>::Zero(), base_v_ = Vec2<S>::Zero();
  S base_err_ = S(0);
  std::int64_t base_t_ns_ = 0;
  bool have_base_ = false;
  std::int64_t t_cal_ns_ = -1;
  S delta_ = S(0);
  std::int64_t t_ref_ns_ = 0;
  S heading_ref_err_ = S(0);
  std::int64_t walk_start_ns_ = -1;
  S walk_dir_ = S(0);
};

/// Appends the estimate's five capsules (HumanPart order) with their
/// endpoint velocities, tagged `body`. False, and nothing appended, if the
/// estimate is not valid or `out` cannot hold five more.
template <typename S, int Cap>
[[nodiscard]] bool append_body_estimate(const BodyEstimate<S>& e, int body, CapsuleSet<S, Cap>& out) noexcept {
  if (!e.valid || out.size() + kHumanCapsules > Cap) return false;
  for (int k = 0; k < kHumanCapsules; ++k) (void)out.push(e.capsules[k], e.vel_a[k], e.vel_b[k], body);
  return true;
}

}  // namespace sidestep
