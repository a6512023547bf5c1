// The ECA ARM5E on the vehicle: nominal kinematics (FK, Jacobian,
// IK), homing against the joint limits by motor current, visual servoing with
// the gripper marker (T_a_c calibration, then joint offsets held while the
// marker is unseen), grasp planning relative to the detected objects, and the
// J+ joint-velocity controller with the Jacobian's orientation rows zeroed.
// Frames: A = arm base (axes of B), E = end-effector (x_E = approach axis,
// y_E = the V notch / jaw direction), C = stereo left camera. No I/O.
// One header per component; this one includes them all.
#pragma once

#include "triton/arm/centre.hpp"
#include "triton/arm/config.hpp"
#include "triton/arm/controller.hpp"
#include "triton/arm/homing.hpp"
#include "triton/arm/kinematics.hpp"
#include "triton/arm/planner.hpp"
#include "triton/arm/servo.hpp"
#include "triton/arm/settle.hpp"
#include "triton/arm/touch.hpp"
#include "triton/arm/types.hpp"
