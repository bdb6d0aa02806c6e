#include "sidestep/boards/person_sources.hpp"

#include "sidestep/drivers/polhemus_liberty/session.hpp"
#include "sidestep/drivers/technaid_can/session.hpp"
#include "sidestep/drivers/xsens_xbus/session.hpp"

namespace sidestep::boards {

namespace {
/// The estimate at t_ns into `out`: a placed body is people; none, with
/// someone wearing the sensors, is unknown (classify).
template <typename Estimator>
SensorReport worn_report(const Estimator& est, std::int64_t t_ns, int body, ObstacleSet<double>& out,
                         BodyEstimate<double>& e) noexcept {
  est.estimate(t_ns, e);
  out.clear();
  const bool placed = e.valid && e.base_fresh && append_body_estimate(e, body, out);
  return classify(SourceObservation{true, placed ? 1 : 0, !placed});
}
}  // namespace

ImuSuitSource::ImuSuitSource(const BodyEstimateConfig<double>& cfg)
    : estimator_(std::make_unique<BodyEstimator<double>>(cfg)) {}

SampleStatus ImuSuitSource::take(const drivers::technaid_can::Sample& s, std::int64_t clock_offset_ns) noexcept {
  const auto& q = s.m.quaternion_xyzw;
  const Quat<double> qd{double(q[3]), double(q[0]), double(q[1]), double(q[2])};
  return estimator_->imu(static_cast<ImuSite>(s.index), qd, s.t_ns - clock_offset_ns);
}

SampleStatus ImuSuitSource::take(ImuSite site, const drivers::xsens_xbus::Sample& s,
                                 std::int64_t clock_offset_ns) noexcept {
  const auto& q = s.data.quaternion.value;  // w, x, y, z
  return estimator_->imu(site, Quat<double>{q[0], q[1], q[2], q[3]}, s.t_ns - clock_offset_ns);
}

SampleStatus ImuSuitSource::base(const Vec2<double>& p, const Vec2<double>& v, double error_m,
                                 std::int64_t t_ns) noexcept {
  return estimator_->base(p, v, error_m, t_ns);
}

CalibrationStatus ImuSuitSource::calibrate(double heading_rad, std::int64_t t_ns) noexcept {
  return estimator_->calibrate(heading_rad, t_ns);
}

SensorReport ImuSuitSource::observe(std::int64_t t_ns, int body, ObstacleSet<double>& out,
                                    BodyEstimate<double>& estimate) const noexcept {
  return worn_report(*estimator_, t_ns, body, out, estimate);
}

SensorReport observe_with_bystanders(const ImuSuitSource& suit, std::int64_t t_ns, SensorReport laser_report,
                                     const ObstacleSet<double>& laser, int wearer_track, ObstacleSet<double>& out,
                                     BodyEstimate<double>& estimate, int& dropped) noexcept {
  dropped = 0;
  SensorReport r = suit.observe(t_ns, kWearerBody, out, estimate);
  // The suit stands on the laser's nearest person. Only when that is the
  // one person the laser sees is the association certain; with others
  // about, the suit's posture may be someone else's, so every track keeps
  // its laser body (the template's arms) as well.
  bool alone = true;
  for (int i = 0; i < laser.size(); ++i) alone = alone && laser.body(i) == wearer_track;
  for (int i = 0; i < laser.size(); ++i) {
    if (alone && laser.body(i) == wearer_track) continue;
    if (!out.push(laser[i], laser.vel_a(i), laser.vel_b(i), laser.body(i))) ++dropped;
  }
  if (laser_report == SensorReport::no_data) r = SensorReport::no_data;
  return r;
}

TrackerSource::TrackerSource(const TrackerBodyConfig<double>& cfg)
    : estimator_(std::make_unique<TrackerBodyEstimator<double>>(cfg)) {}

SampleStatus TrackerSource::take(const drivers::polhemus_liberty::Sample& s, std::int64_t clock_offset_ns) noexcept {
  const drivers::polhemus_liberty::Record& r = s.record;
  if (!r.has_quaternion || !r.has_position)
    return SampleStatus::bad_value;  // a record without position or orientation: no pose
  const auto& q = r.quaternion_wxyz;
  const auto& p = r.position_m;
  return estimator_->pose(static_cast<ImuSite>(int(r.station) - 1), Vec3<double>(p[0], p[1], p[2]),
                          Quat<double>{q[0], q[1], q[2], q[3]}, s.t_ns - clock_offset_ns);
}

CalibrationStatus TrackerSource::calibrate(double heading_rad, std::int64_t t_ns) noexcept {
  return estimator_->calibrate(heading_rad, t_ns);
}

SensorReport TrackerSource::observe(std::int64_t t_ns, int body, ObstacleSet<double>& out,
                                    BodyEstimate<double>& estimate) const noexcept {
  return worn_report(*estimator_, t_ns, body, out, estimate);
}

}  // namespace sidestep::boards
