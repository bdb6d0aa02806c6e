// libFuzzer target: the person's body from sensors (core/body_estimate.hpp,
// the IMUs on the laser's base, and core/tracker_body.hpp, the six-degree-
// of-freedom tracker). The first bytes choose the calibration pose and the
// error budget; the rest is a script of up to 300 steps. A step's first
// byte is its kind (low 3 bits: an IMU sample, a laser base sample, a
// tracker pose, a calibration, else time moved by -5 to 250 ms) and the
// number mode of its values (the high bits: raw IEEE bits, possibly NaN,
// inf or huge; a 2.5 cm grid; scaled mantissas; quaternions normalised or
// not); its second the site (any, valid or not). Both estimators estimate
// after each step.
// Invariants, every step, for both:
//   - a valid estimate's capsules are finite and pass validate(), its
//     velocities and bounds finite, bounds >= 0;
//   - a measured capsule is its segment, never stretched: its axis is the
//     configured segment length (to 1e-9 relative) and its radius the
//     configured one plus the bound's excess over the budget (the IMU
//     estimate: plus its stale base's inflation); a reach sphere has no
//     axis and a radius of at least the segment's length;
//   - a refused sample changes nothing: the estimate after it is bitwise
//     the estimate before;
//   - the counters account for every sample (accepted + refused = given).
#include <cmath>
#include <cstdint>
#include <cstring>

#include "fuzz_input.hpp"
#include "require.hpp"
#include "sidestep/core/body_estimate.hpp"
#include "sidestep/core/tracker_body.hpp"

namespace {

using S = double;
using sidestep::BodyEstimate;
using sidestep::SegmentState;

/// The segment length (m) and configured radius of capsule k.
struct Part {
  double length, radius;
};
Part part(const sidestep::HumanBodyDims<S>& d, const sidestep::HumanDimensions<S>& r, int k) {
  switch (static_cast<sidestep::HumanPart>(k)) {
    case sidestep::HumanPart::left_upper_arm:
    case sidestep::HumanPart::right_upper_arm:
      return {d.upper_arm_m, r.upper_arm_radius_m};
    case sidestep::HumanPart::left_forearm:
    case sidestep::HumanPart::right_forearm:
      return {d.forearm_m, r.forearm_radius_m};
    default:
      return {d.head_top_height_m - d.torso_bottom_height_m, r.torso_radius_m};
  }
}

void check_estimate(const BodyEstimate<S>& e, S budget, S inflation) {
  if (!e.valid) return;
  const sidestep::HumanBodyDims<S> d{};
  const sidestep::HumanDimensions<S> r{};
  for (int k = 0; k < sidestep::kHumanCapsules; ++k) {
    const sidestep::Capsule<S>& c = e.capsules[std::size_t(k)];
    const S bound = e.capsule_error_m[std::size_t(k)];
    require(sidestep::validate(c) == sidestep::DistanceStatus::ok);
    require(sidestep::all_finite(e.vel_a[std::size_t(k)]) && sidestep::all_finite(e.vel_b[std::size_t(k)]));
    require(std::isfinite(bound) && bound >= 0);
    const Part p = part(d, r, k);
    if (e.state[std::size_t(k)] == SegmentState::measured) {
      require(std::abs((c.b - c.a).norm() - p.length) <= 1e-9 * (1 + c.a.cwiseAbs().maxCoeff()));
      const S want = p.radius + std::max(S(0), bound - budget) + inflation;
      require(std::abs(c.radius - want) <= 1e-12 * (1 + want));
    } else {
      require(c.a == c.b && c.radius >= p.length);
    }
  }
}

bool same(const BodyEstimate<S>& a, const BodyEstimate<S>& b) {
  for (int k = 0; k < sidestep::kHumanCapsules; ++k) {
    const auto& x = a.capsules[std::size_t(k)];
    const auto& y = b.capsules[std::size_t(k)];
    if (std::memcmp(x.a.data(), y.a.data(), sizeof(S) * 3) != 0 ||
        std::memcmp(x.b.data(), y.b.data(), sizeof(S) * 3) != 0 || std::memcmp(&x.radius, &y.radius, sizeof(S)) != 0) {
      return false;
    }
  }
  return a.valid == b.valid;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  sidestep::fuzz::Input in(data, size);
  const int flags = in.byte();
  const S budget = 0.01 * (in.byte() % 32);
  sidestep::BodyEstimateConfig<S> bc;
  bc.calibration_pose = (flags & 1) ? sidestep::CalibrationPose::t_pose : sidestep::CalibrationPose::n_pose;
  bc.error_budget_m = budget;
  sidestep::TrackerBodyConfig<S> tc;
  tc.calibration_pose = bc.calibration_pose;
  tc.error_budget_m = budget;
  tc.source_position_m = sidestep::Vec3<S>(0.5, -0.5, 0.0);
  sidestep::BodyEstimator<S> imus(bc);
  sidestep::TrackerBodyEstimator<S> tracker(tc);
  require(imus.ok() && tracker.ok());
  std::int64_t t = 0;
  std::uint64_t given_imu = 0, given_pose = 0, given_base = 0;
  BodyEstimate<S> e_imu, e_tracker, before;
  for (int step = 0; step < 300 && !in.empty(); ++step) {
    const int op = in.byte();
    const int mode = op >> 3;
    const auto site = static_cast<sidestep::ImuSite>(static_cast<std::int8_t>(in.byte()) % 6);
    switch (op & 7) {  // 4 to 7: time moves
      case 0: {        // an IMU sample
        sidestep::Quat<S> q(in.number(mode), in.number(mode), in.number(mode), in.number(mode));
        if (mode & 1) q.normalize();
        imus.estimate(t, before);
        ++given_imu;
        if (imus.imu(site, q, t) != sidestep::SampleStatus::accepted) {
          imus.estimate(t, e_imu);
          require(same(before, e_imu));
        }
        break;
      }
      case 1: {  // a laser base sample
        const sidestep::Vec2<S> p(in.number(mode), in.number(mode));
        const sidestep::Vec2<S> v(in.number(mode), in.number(mode));
        const S err = std::abs(0.01 * (in.byte() % 16));
        imus.estimate(t, before);
        ++given_base;
        if (imus.base(p, v, err, t) != sidestep::SampleStatus::accepted) {
          imus.estimate(t, e_imu);
          require(same(before, e_imu));
        }
        break;
      }
      case 2: {  // a tracker pose
        const sidestep::Vec3<S> p(in.number(mode), in.number(mode), in.number(mode));
        sidestep::Quat<S> q(in.number(mode), in.number(mode), in.number(mode), in.number(mode));
        if (mode & 1) q.normalize();
        tracker.estimate(t, before);
        ++given_pose;
        if (tracker.pose(site, p, q, t) != sidestep::SampleStatus::accepted) {
          tracker.estimate(t, e_tracker);
          require(same(before, e_tracker));
        }
        break;
      }
      case 3: {  // a calibration
        const S heading = in.number(mode);
        (void)imus.calibrate(heading, t);
        (void)tracker.calibrate(heading, t);
        break;
      }
      default:  // time moves
        t += (std::int64_t(in.byte()) - 5) * 1'000'000;
    }
    imus.estimate(t, e_imu);
    tracker.estimate(t, e_tracker);
    check_estimate(e_imu, budget, e_imu.inflation_m);
    check_estimate(e_tracker, budget, 0);
  }
  const sidestep::BodyEstimateCounters& ci = imus.counters();
  const sidestep::BodyEstimateCounters& ct = tracker.counters();
  require(ci.samples + ci.rejected_samples == given_imu);
  require(ci.base_samples + ci.rejected_base == given_base);
  require(ct.samples + ct.rejected_samples == given_pose);
  return 0;
}
