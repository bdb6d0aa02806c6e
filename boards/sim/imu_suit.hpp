// boards/sim: the IMU suit in the loop (--human-source sensors). The laser
// path gives the person's base (as --human-source laser); the simulated
// person's five segment orientations are rendered into what five Tech-IMUs
// report (each through its own mounting rotation, in a navigation frame
// whose heading is not the robot's, with the errors the board's imu_suit
// model allows), served by the Tech-IMU emulator on an in-process CAN bus,
// polled at 100 Hz by the real driver session, and turned with the laser
// track into the five capsules by the core's BodyEstimator. With
// ImuLink::xbus_pty the five sensors are Xsens MTis instead, each served by
// the Xbus emulator on the master side of its own pty and read by the Xbus
// session on the slave side (as five MTis on /dev/rfcomm0..4); with
// ImuLink::liberty_pty they are a Polhemus Liberty's stations 1 to 5 on one
// pty, and the core's TrackerBodyEstimator places every segment from its
// sensor's position and orientation (no laser; the paper's configurations
// 1 and 2), with the position, mounting and orientation errors the board's
// tracker model allows rendered into the records. On a pty every 1 ms step waits until each pty has delivered what was
// written to it, so the run stays in lockstep. Before t = 0 the suit starts
// up (check, mode, the IMUs' 6.5 s calibration) with the person standing
// in the board's calibration pose where their script starts, and the
// estimator calibrates there. The bus runs on simulated time in 1 ms steps
// (lockstep): runs stay deterministic.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "scenario.hpp"
#include "sidestep/core/body_estimate.hpp"
#include "sidestep/boards/person_sources.hpp"
#include "sidestep/core/tracker_body.hpp"

namespace sidestep::drivers::technaid_can {
class Emulator;
class Session;
}  // namespace sidestep::drivers::technaid_can
namespace sidestep::hal {
class CanLoopback;
class ManualClock;
}  // namespace sidestep::hal

namespace sidestep::sim {

enum class ImuLink;
struct PtyDevice;

/// How each sensor sits on its segment (segment to sensor): fixed,
/// different for every one, as a real suit's straps leave them.
[[nodiscard]] Eigen::Quaterniond mounting(int site);
/// The person's five segments at t (ImuSite order): each one's proximal
/// end (robot base frame) and orientation. `calibrating`: the board's
/// calibration pose at `heading_rad`, each segment off by its
/// `posture_error` (nullptr: none), where the script starts.
void segment_frames(const HumanScript& person, double t, bool calibrating, CalibrationPose pose_kind,
                    double heading_rad, const std::array<Eigen::Quaterniond, kBodyImus>* posture_error,
                    std::array<Vec3<double>, kBodyImus>& root, std::array<Eigen::Quaterniond, kBodyImus>& world);

/// One IMU's slowly wandering orientation error (imu_suit.cpp,
/// slow_error): the axis's azimuth and elevation, the angle's swing.
struct SensorErrorPath {
  double az0 = 0, az_rate = 0, el_amp = 0, el_rate = 0, mag_rate = 0, mag_phase = 0;
};

struct ImuSuitStats {
  std::uint64_t samples = 0;  ///< IMU samples through the driver into the estimator
  std::uint64_t polls = 0, no_reply = 0, incomplete = 0,
                implausible = 0;                  ///< Tech-IMU; implausible: also Xbus parse errors
  std::uint64_t missed = 0, checksum_errors = 0;  ///< Xbus: counter gaps, bad checksums
  std::uint64_t lockstep_timeouts = 0;  ///< Xbus: a pty did not deliver within 1 s (the run is then not lockstep)
  std::uint64_t dropped = 0;            ///< samples lost in the dropout (set_dropout)
  double startup_s = 0;                 ///< the suit's start-up before t = 0 (check, mode, calibration)
  int steps_estimated = 0;
  /// Per step and measured capsule: the worse endpoint's distance to the
  /// truth, and the estimate's bound for it.
  std::vector<double> endpoint_errors_m, bounds_m;
  /// Endpoint errors above their bound. The bound holds the laser's error
  /// bound, a p95 (LaserSetup::error_bound_m), so `bound_exceeded` counts
  /// the laser's tail too; `chain_bound_exceeded` takes the base error out
  /// (the endpoint relative to the hip against the bound less the base's)
  /// and must stay 0. With the tracker (no base) both count the endpoint
  /// against its whole bound.
  int bound_exceeded = 0, chain_bound_exceeded = 0;
  int steps_conservative = 0;  ///< steps with a segment a reach sphere
};

class ImuHuman {
 public:
  /// `error_budget_m`: what the cell adds to d_cr for the estimate (its
  /// estimate_error_m); the estimator inflates the capsules beyond it.
  ImuHuman(const Scenario& s, double error_budget_m, ImuLink link);
  ~ImuHuman();
  ImuHuman(const ImuHuman&) = delete;
  ImuHuman& operator=(const ImuHuman&) = delete;

  /// The suit's start-up and the calibration; "" or an error message.
  [[nodiscard]] std::string start();
  /// The suit's samples are lost on their way to the estimator from `from`
  /// to `until` (simulated s): the link drops out, the sensors go stale.
  void set_dropout(double from, double until) {
    dropout_from_ns_ = std::llround(from * 1e9);
    dropout_until_ns_ = std::llround(until * 1e9);
  }
  /// Advances the bus to t: the IMUs report the truth at each ms, the
  /// session polls them, the estimator takes every sample.
  void update(double t);
  /// The laser track's base at t (position, velocity: robot base frame).
  void base(double t, const Vec2<double>& p, const Vec2<double>& v);
  /// The body at t into `out` (tagged `body`) and its estimate, and the
  /// source's report (people, or no_data: never empty).
  [[nodiscard]] SensorReport observe(double t, int body, ObstacleSet<double>& out, BodyEstimate<double>& e) const;
  /// Compares an estimate with the true capsules (HumanPart order).
  void score(const BodyEstimate<double>& e, const ObstacleSet<double>& truth, int first);
  [[nodiscard]] ImuSuitStats& stats() { return stats_; }
  /// The calibration step's result (start()).
  [[nodiscard]] const CalibrationResult<double>& calibration() const;

 private:
  void step_bus();
  void step_ptys();
  void render(double t);
  void drain();
  void drain_pty(std::size_t i);
  [[nodiscard]] bool streaming() const;

  const HumanScript& person_;
  double error_budget_m_;
  double laser_error_m_;  ///< the base's error bound (LaserSetup::error_bound_m)
  std::unique_ptr<hal::ManualClock> clock_;
  std::unique_ptr<hal::CanLoopback> bus_;
  std::unique_ptr<drivers::technaid_can::Emulator> emu_;
  std::unique_ptr<drivers::technaid_can::Session> session_;
  std::vector<std::unique_ptr<PtyDevice>> ptys_;  ///< five MTis on five ptys, or one Liberty (empty: Tech-IMUs)
  std::string setup_error_;
  /// The person sources (boards/common/person_sources.hpp): the suit's, or
  /// the Liberty's (then suit_ is unused).
  std::unique_ptr<boards::ImuSuitSource> suit_;
  std::unique_ptr<boards::TrackerSource> tracker_;
  Eigen::Quaterniond source_q_ = Eigen::Quaterniond::Identity();  ///< the tracker's source in the world
  Vec3<double> source_p_ = Vec3<double>::Zero();
  double position_error_m_ = 0;                       ///< the tracker's per-sample position error, at most
  std::array<Vec3<double>, kBodyImus> mount_true_{};  ///< where each sensor really sits (segment frame)
  std::array<SensorErrorPath, kBodyImus> position_error_{};
  std::int64_t t0_ns_ = 0;                                     ///< the bus clock at simulated t = 0
  std::int64_t dropout_from_ns_ = -1, dropout_until_ns_ = -1;  ///< simulated time
  /// True (and counted) if a sample at bus time t_ns is lost in the dropout.
  [[nodiscard]] bool dropped(std::int64_t t_ns) {
    const std::int64_t t = t_ns - t0_ns_;
    const bool lost = dropout_from_ns_ >= 0 && t >= dropout_from_ns_ && t < dropout_until_ns_;
    if (lost) ++stats_.dropped;
    return lost;
  }
  bool calibrating_ = true;  ///< render the calibration pose (before t = 0)
  CalibrationPose calibration_pose_ = CalibrationPose::n_pose;
  /// The commissioned heading the person faces while calibrating (the
  /// board's imu_suit.calibration_heading_deg, else the script's first).
  double calibration_heading_rad_ = 0;
  double sample_error_rad_ = 0;                              ///< each sample's error, at most (the board's)
  std::array<Eigen::Quaterniond, kBodyImus> posture_error_;  ///< each segment's in the calibration pose
  std::array<SensorErrorPath, kBodyImus> sensor_error_{};
  std::uint64_t noise_state_ = 0x5eed;
  ImuSuitStats stats_;
};

}  // namespace sidestep::sim
