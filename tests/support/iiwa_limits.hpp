// The joint limits the robot-link tests stream against: the LBR iiwa 7
// R800's, from the same model the boards use.
#pragma once

#include "sidestep/boards/robot_limits.hpp"

namespace sidestep::test {

inline drivers::JointLimits<7> iiwa_limits() {
  return boards::joint_limits_of(make_iiwa<double>(IiwaVariant::lbr_iiwa_7_r800, IiwaFlange::none));
}

}  // namespace sidestep::test
