// boards/sim: the laser path in the loop (--human-source laser). The
// simulated person's legs are rendered as SICK TiM781S scans, encoded as
// LMDscandata telegrams and served by the scanner emulator on loopback; the
// real driver (hal TCP, CoLa deframer, parser, session) receives them and
// the core's leg perception turns them into the person's floor position,
// which replaces the ground-truth base position given to the controller.
// The simulation waits for each scan (lockstep), so runs stay
// deterministic.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "scenario.hpp"
#include "sidestep/core/legs.hpp"

namespace sidestep::drivers::sick_tim {
class Emulator;
class Session;
struct Scan;
}  // namespace sidestep::drivers::sick_tim
#include "sidestep/hal/clock.hpp"

namespace sidestep::hal {
class TcpClient;
}  // namespace sidestep::hal

namespace sidestep::sim {

struct LaserStats {
  int scans = 0;            ///< scans that went through the driver and perception
  int scans_lost = 0;       ///< published but not received within the timeout
  int steps_estimated = 0;  ///< control steps that had a laser estimate
  int steps_without = 0;    ///< control steps with the person within 2.5 m of the base but no estimate
  double first_estimate_t_s = -1;
  std::vector<double> errors_m;  ///< |estimate - truth| of the base position, per estimated step
};

class LaserHuman {
 public:
  LaserHuman(const Scenario& s);
  ~LaserHuman();
  LaserHuman(const LaserHuman&) = delete;
  LaserHuman& operator=(const LaserHuman&) = delete;

  /// Starts the emulator and connects the driver; "" or an error message.
  [[nodiscard]] std::string start();
  /// Advances to time t: publishes and processes a scan when one is due.
  void update(double t, const HumanBodyPose<double>& truth, const Vec2<double>& truth_velocity);
  /// The person's base position and velocity at t (the nearest confirmed or
  /// stale track to the robot base, predicted to t). False if none.
  [[nodiscard]] bool estimate(double t, Vec2<double>& p, Vec2<double>& v) const;
  [[nodiscard]] LaserStats& stats() { return stats_; }
  /// The scanner's data is fresh at the simulated time (the driver's stale
  /// rule: a scan within its stale_after_ns).
  [[nodiscard]] bool fresh() const;

 private:
  LaserSetup setup_;
  double floor_z_m_;
  std::unique_ptr<drivers::sick_tim::Emulator> emu_;
  std::unique_ptr<hal::ManualClock> clock_;  ///< the driver's clock: simulated time
  hal::MonotonicClock wall_;                 ///< only for the lockstep's give-up bounds
  std::unique_ptr<hal::TcpClient> link_;
  std::unique_ptr<drivers::sick_tim::Session> session_;
  std::unique_ptr<drivers::sick_tim::Scan> scan_;
  std::unique_ptr<LegData<double>> people_;  ///< the perception's data (large: on the heap, built once)
  LegModel<double> perception_;
  std::vector<double> ranges_;
  double next_scan_t_ = 0, last_scan_t_ = -1, walked_m_ = 0, last_t_ = 0;
  std::uint32_t scan_index_ = 0;
  LaserStats stats_;
};

}  // namespace sidestep::sim
