// sidestep core: everything in one include.
#pragma once

#include "sidestep/core/batch_distance.hpp"
#include "sidestep/core/body_estimate.hpp"
#include "sidestep/core/cell.hpp"
#include "sidestep/core/control_law.hpp"
#include "sidestep/core/geometry.hpp"
#include "sidestep/core/human.hpp"
#include "sidestep/core/kinematics.hpp"
#include "sidestep/core/legs.hpp"
#include "sidestep/core/params.hpp"
#include "sidestep/core/path.hpp"
#include "sidestep/core/people.hpp"
#include "sidestep/core/robot_model.hpp"
#include "sidestep/core/shaping.hpp"
#include "sidestep/core/supervisor.hpp"
#include "sidestep/core/types.hpp"
#include "sidestep/core/instantiations.hpp"
