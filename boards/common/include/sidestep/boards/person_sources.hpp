// boards/common: the person sources a cell wires, the same for the
// simulation (boards/sim) and the industrial-PC cell. Each source turns its
// drivers' samples into bodies in the cell's obstacle set and reports one
// SensorReport by the core's one rule (core/person_policy.hpp, classify):
//   - LaserPeople: the leg tracker's confirmed people (core/legs.hpp) as
//     tagged bodies (core/people.hpp, tracked_bodies), several people;
//   - ImuSuitSource: the five body-worn IMUs (Tech-IMUs over CAN, Xsens
//     MTis over Xbus) on the laser track's base (core/body_estimate.hpp);
//   - TrackerSource: a six-degree-of-freedom tracker's five sensors (the
//     Polhemus Liberty; core/tracker_body.hpp).
// The calibration (the commissioned pose and heading, Board::
// calibration_heading_rad) is an explicit step of each worn source, with
// its result. Times are the cell's (ns); a driver's session clock may run
// ahead of it by `clock_offset_ns` (the simulation's suit starts up before
// its t = 0).
#pragma once

#include <cstdint>
#include <memory>

#include "sidestep/core/body_estimate.hpp"
#include "sidestep/core/people.hpp"
#include "sidestep/core/person_policy.hpp"
#include "sidestep/core/tracker_body.hpp"

namespace sidestep::drivers::technaid_can {
struct Sample;
}
namespace sidestep::drivers::xsens_xbus {
struct Sample;
}
namespace sidestep::drivers::polhemus_liberty {
struct Sample;
}

namespace sidestep::boards {

/// The laser person: every confirmed track as a body (the template's arms).
struct LaserPeople {
  BodyTemplate<double> tmpl{};
  /// `scan_fresh`: the scanner's session is not stale at t_ns. Fills `out`
  /// and returns the report; `dropped` counts the tracks that did not fit.
  template <int MaxTracks>
  [[nodiscard]] SensorReport observe(const TrackerData<double, MaxTracks>& tracks, bool scan_fresh, std::int64_t t_ns,
                                     ObstacleSet<double>& out, int& dropped) const noexcept {
    out.clear();
    dropped = 0;
    const int bodies = scan_fresh ? tracked_bodies(tracks, tmpl, t_ns, out, dropped) : 0;
    return classify(SourceObservation{scan_fresh, bodies, false});
  }
};

/// The IMU suit on the laser track's base.
class ImuSuitSource {
 public:
  explicit ImuSuitSource(const BodyEstimateConfig<double>& cfg);
  [[nodiscard]] bool ok() const noexcept { return estimator_->ok(); }
  /// A Tech-IMU session's sample (its IMU index is the site).
  SampleStatus take(const drivers::technaid_can::Sample& s, std::int64_t clock_offset_ns) noexcept;
  /// An Xbus session's sample; `site`: which segment that MTi is on.
  SampleStatus take(ImuSite site, const drivers::xsens_xbus::Sample& s, std::int64_t clock_offset_ns) noexcept;
  /// The laser track's base (robot base frame) and its error bound.
  SampleStatus base(const Vec2<double>& p, const Vec2<double>& v, double error_m, std::int64_t t_ns) noexcept;
  /// The calibration step: the commissioned heading, in the board's pose.
  CalibrationStatus calibrate(double heading_rad, std::int64_t t_ns) noexcept;
  [[nodiscard]] const CalibrationResult<double>& calibration() const noexcept { return estimator_->calibration(); }
  /// The body at t_ns into `out` (tagged `body`) with its estimate: people
  /// with a fresh base; otherwise no_data (someone wears the suit and
  /// cannot be placed: never empty).
  [[nodiscard]] SensorReport observe(std::int64_t t_ns, int body, ObstacleSet<double>& out,
                                     BodyEstimate<double>& estimate) const noexcept;

 private:
  std::unique_ptr<BodyEstimator<double>> estimator_;
};

/// The body tag of the suit's wearer beside the laser's people (whose
/// tags are their track ids, >= 0): fixed, so that the person policy keeps
/// one body for the wearer even when the laser's track of them changes.
inline constexpr int kWearerBody = 1'000'000;

/// The suit's wearer and everyone else the laser sees, in one observation:
/// the wearer (the laser's track `wearer_track`, the suit's base) from the
/// suit, tagged kWearerBody; every other body of `laser` (LaserPeople's,
/// tagged by track) as the laser placed it. The wearer's own laser body is
/// left out only when the laser sees nobody else: with several people the
/// suit may stand on the wrong one, so each keeps the template's arms too.
/// A laser that saw nothing fresh, or a wearer the suit cannot place, is no
/// data (never empty): the person policy keeps everyone it knew.
/// `dropped`: capsules that did not fit (the cell stops: source_dropped).
[[nodiscard]] SensorReport observe_with_bystanders(const ImuSuitSource& suit, std::int64_t t_ns,
                                                   SensorReport laser_report, const ObstacleSet<double>& laser,
                                                   int wearer_track, ObstacleSet<double>& out,
                                                   BodyEstimate<double>& estimate, int& dropped) noexcept;

/// A six-degree-of-freedom tracker's five sensors (stations 1 to 5).
class TrackerSource {
 public:
  explicit TrackerSource(const TrackerBodyConfig<double>& cfg);
  [[nodiscard]] bool ok() const noexcept { return estimator_->ok(); }
  /// A Liberty session's record (position and orientation; station s is site s - 1).
  SampleStatus take(const drivers::polhemus_liberty::Sample& s, std::int64_t clock_offset_ns) noexcept;
  CalibrationStatus calibrate(double heading_rad, std::int64_t t_ns) noexcept;
  [[nodiscard]] const CalibrationResult<double>& calibration() const noexcept { return estimator_->calibration(); }
  /// As ImuSuitSource::observe: people with a fresh chest, else no_data.
  [[nodiscard]] SensorReport observe(std::int64_t t_ns, int body, ObstacleSet<double>& out,
                                     BodyEstimate<double>& estimate) const noexcept;

 private:
  std::unique_ptr<TrackerBodyEstimator<double>> estimator_;
};

}  // namespace sidestep::boards
