// boards/sim: the simulated LBR iiwa behind the robot seam. It takes joint
// position targets, as DirectServo and FRI do, and moves towards each one
// within a cycle at no more than its joint speed limits (a position-
// controlled robot with ideal tracking). Non-finite targets are refused and
// counted, like a real link would.
#pragma once

#include <algorithm>
#include <cmath>

#include "sidestep/core/robot_model.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::sim {

class SimulatedIiwa final : public hal::RobotLink<7> {
 public:
  SimulatedIiwa(const RobotModel<double, 7>& model, const VecN<double, 7>& q0) noexcept : model_(model) {
    for (int i = 0; i < 7; ++i) state_.q_rad[i] = state_.q_cmd_rad[i] = q0[i];
  }

  hal::RobotLinkStatus read_state(hal::RobotState<7>& out) noexcept override {
    ++stats_.states_read;
    out = state_;
    if (state_.sequence == last_read_) {
      ++stats_.stale_reads;
      return hal::RobotLinkStatus::stale;
    }
    last_read_ = state_.sequence;
    return hal::RobotLinkStatus::ok;
  }

  hal::RobotLinkStatus send(const hal::JointCommand<7>& cmd) noexcept override {
    for (int i = 0; i < 7; ++i) {
      if (!std::isfinite(cmd.q_rad[i])) {
        ++stats_.commands_rejected;
        return hal::RobotLinkStatus::rejected;
      }
    }
    target_ = cmd;
    have_target_ = true;
    ++stats_.commands_sent;
    return hal::RobotLinkStatus::ok;
  }

  /// The robot's own cycle: dt_s of motion towards the last target, at most
  /// qd_max per joint, then a new measurement stamped t_ns.
  void advance(std::int64_t t_ns, double dt_s) noexcept {
    for (int i = 0; i < 7; ++i) {
      double qd = 0;
      if (have_target_) {
        qd = std::clamp((target_.q_rad[i] - state_.q_rad[i]) / dt_s, -model_.qd_max_radps[i], model_.qd_max_radps[i]);
        state_.q_cmd_rad[i] = target_.q_rad[i];
      }
      state_.qd_radps[i] = qd;
      state_.q_rad[i] += qd * dt_s;
    }
    state_.t_ns = t_ns;
    ++state_.sequence;
  }

  /// The joint speeds of the last advance (what the robot really did).
  [[nodiscard]] VecN<double, 7> joint_speeds() const noexcept {
    return Eigen::Map<const VecN<double, 7>>(state_.qd_radps.data());
  }

  hal::RobotLinkState state() const noexcept override { return hal::RobotLinkState::commanding; }
  const hal::RobotLinkStats& stats() const noexcept override { return stats_; }

 private:
  RobotModel<double, 7> model_;
  hal::RobotState<7> state_{};
  hal::JointCommand<7> target_{};
  bool have_target_ = false;
  std::uint64_t last_read_ = 0;
  hal::RobotLinkStats stats_{};
};

}  // namespace sidestep::sim
