// The robot model's joint limits as the robot-link drivers take them (the
// drivers do not include the core; a board hands them the numbers).
#pragma once

#include <cstddef>

#include "sidestep/core/robot_model.hpp"
#include "sidestep/drivers/joint_limits.hpp"

namespace sidestep::boards {

template <int N>
[[nodiscard]] drivers::JointLimits<static_cast<std::size_t>(N)> joint_limits_of(const RobotModel<double, N>& m,
                                                                                double margin_rad = 0.0175) noexcept {
  drivers::JointLimits<static_cast<std::size_t>(N)> l;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    l.q_min_rad[k] = m.q_min_rad[i];
    l.q_max_rad[k] = m.q_max_rad[i];
    l.qd_max_radps[k] = m.qd_max_radps[i];
  }
  l.margin_rad = margin_rad;
  return l;
}

}  // namespace sidestep::boards
