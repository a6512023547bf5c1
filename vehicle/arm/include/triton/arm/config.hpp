// The arm's config: its validation, and poses and joint vectors read from its
// fields (implemented in kinematics.cpp).
#pragma once

#include <Eigen/Geometry>

#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// Validates the config (throws std::invalid_argument naming the field).
void validate(const triton::config::ArmConfig& cfg);

// Pose from config (R = Rz Ry Rx).
Eigen::Isometry3d pose_of(const triton::config::PoseConfig& p);
JointVec joints_of(const google::protobuf::RepeatedField<double>& v, const char* field);

}  // namespace triton::arm
