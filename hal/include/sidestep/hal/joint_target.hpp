// sidestep hal: joint speeds into position targets, beside the robot seam,
// in one place for every board and tool.
//
// A position-controlled robot (KST, FRI, the simulated iiwa) takes one
// target per command period and moves to it within that period. So the
// next target is the robot's last commanded position (its echo,
// RobotState::q_cmd_rad: what it took, after its own and the link's
// limiting) plus the commanded speed times the robot's own command period
// (RobotLink::period_ns(): FRI's send period x its receive multiplier),
// whatever the host's wall time did: a late wake-up never makes a longer
// step (the robot held the last target over the cycles it was not given a
// new one, and the next step starts there).
//
// On a new command epoch (the first entry into commanding, and every
// re-entry after a drop, a stop or a quality fall) the step starts from the
// measured position instead: a stale target is never resumed, and the
// speeds should restart from rest (the caller's shaper restarts from the
// measured speeds; see core/shaping.hpp).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "sidestep/hal/robot_link.hpp"

namespace sidestep::hal {

template <int N>
class JointTargetIntegrator {
 public:
  /// What next() did.
  enum class Step : std::uint8_t {
    advanced,  ///< the target is the robot's echo moved by qd x period
    seeded,    ///< a new epoch: the step starts from the measured position
    refused,   ///< no commanding state (epoch 0), no period, or a non-finite speed: nothing to send
  };

  /// The command for the cycle whose state is `s`, at joint speeds `qd`
  /// (rad/s), over `period_ns` (the link's period_ns()).
  [[nodiscard]] Step next(const RobotState<N>& s, const std::array<double, N>& qd, std::int64_t period_ns,
                          JointCommand<N>& out) noexcept {
    if (s.command_epoch == 0 || period_ns <= 0) return Step::refused;
    for (const double v : qd) {
      if (!std::isfinite(v)) return Step::refused;
    }
    Step step = Step::advanced;
    const std::array<double, N>* base = &s.q_cmd_rad;
    if (s.command_epoch != epoch_) {
      epoch_ = s.command_epoch;
      base = &s.q_rad;
      step = Step::seeded;
    }
    const double dt = static_cast<double>(period_ns) * 1e-9;
    for (int i = 0; i < N; ++i) target_[i] = (*base)[i] + qd[i] * dt;
    out.t_ns = s.t_ns;
    out.q_rad = target_;
    out.qd_radps = qd;
    out.epoch = epoch_;
    return step;
  }

  /// The last target (rad).
  [[nodiscard]] const std::array<double, N>& target() const noexcept { return target_; }
  [[nodiscard]] std::uint64_t epoch() const noexcept { return epoch_; }

 private:
  std::uint64_t epoch_ = 0;
  std::array<double, N> target_{};
};

}  // namespace sidestep::hal
