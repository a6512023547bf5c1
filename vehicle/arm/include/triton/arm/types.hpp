// Joint vectors of the ECA ARM5E.
#pragma once

#include <Eigen/Core>

namespace triton::arm {

constexpr int kJoints = 4;  // slew, shoulder, elbow, wrist roll
using JointVec = Eigen::Vector4d;

}  // namespace triton::arm
