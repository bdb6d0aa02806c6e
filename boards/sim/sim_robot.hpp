// boards/sim: the simulated LBR iiwa behind the robot seam. It takes joint
// position targets, as DirectServo and FRI do, and moves towards each one
// within a cycle at no more than its joint speed limits (a position-
// controlled robot with ideal tracking). Non-finite targets are refused and
// counted, like a real link would. Host-clocked: its owner (the simulation,
// a test) moves it a cycle at a time with advance(); start() enters
// commanding (a new command epoch, holding where it is), stop() leaves it.
#pragma once

#include <algorithm>
#include <cmath>

#include "sidestep/core/robot_model.hpp"
#include "sidestep/hal/robot_link.hpp"

namespace sidestep::sim {

class SimulatedIiwa final : public hal::RobotLink<7> {
 public:
  SimulatedIiwa(const RobotModel<double, 7>& model, const VecN<double, 7>& q0, std::int64_t period_ns) noexcept
      : model_(model), period_ns_(period_ns) {
    for (int i = 0; i < 7; ++i) state_.q_rad[i] = state_.q_cmd_rad[i] = q0[i];
  }

  [[nodiscard]] bool start() noexcept override {
    if (period_ns_ <= 0) return false;
    if (running_) return false;
    running_ = true;
    stop_ = hal::LinkStop::none;
    have_target_ = false;  // hold where it is until the new epoch's first command
    ++state_.command_epoch;
    ++stats_.epochs;
    return true;
  }
  [[nodiscard]] hal::CycleStatus wait_cycle(std::int64_t) noexcept override {
    return running_ ? hal::CycleStatus::cycle : hal::CycleStatus::stopped;
  }
  void stop() noexcept override {
    if (running_ && stop_ == hal::LinkStop::none) stop_ = hal::LinkStop::requested;
    running_ = false;
    have_target_ = false;  // the robot holds
  }
  [[nodiscard]] hal::LinkStop link_stop() const noexcept override { return stop_; }
  [[nodiscard]] const char* last_error() const noexcept override {
    return stop_ == hal::LinkStop::requested ? "stop requested" : "none";
  }
  [[nodiscard]] hal::CycleClock cycle_clock() const noexcept override { return hal::CycleClock::host; }
  [[nodiscard]] std::int64_t period_ns() const noexcept override { return period_ns_; }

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
    if (!running_) return hal::RobotLinkStatus::not_ready;
    if (cmd.epoch != state_.command_epoch) {
      ++stats_.stale_targets;
      return hal::RobotLinkStatus::stale_target;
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

  /// Where the robot is (rad).
  [[nodiscard]] const std::array<double, 7>& q_rad() const noexcept { return state_.q_rad; }
  /// The joint speeds of the last advance (what the robot really did).
  [[nodiscard]] VecN<double, 7> joint_speeds() const noexcept {
    return Eigen::Map<const VecN<double, 7>>(state_.qd_radps.data());
  }

  hal::RobotLinkState state() const noexcept override {
    return running_ ? hal::RobotLinkState::commanding : hal::RobotLinkState::ready;
  }
  const hal::RobotLinkStats& stats() const noexcept override { return stats_; }

 private:
  RobotModel<double, 7> model_;
  std::int64_t period_ns_;
  bool running_ = false;
  hal::LinkStop stop_ = hal::LinkStop::none;
  hal::RobotState<7> state_{};
  hal::JointCommand<7> target_{};
  bool have_target_ = false;
  std::uint64_t last_read_ = 0;
  hal::RobotLinkStats stats_{};
};

}  // namespace sidestep::sim
