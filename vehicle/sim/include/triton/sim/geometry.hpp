// Small geometry helpers for the simulator: poses from config, Euler angles,
// conversions to the wire types.
#pragma once

#include <Eigen/Geometry>

#include "triton/common.pb.h"
#include "triton/config/sim.pb.h"

namespace triton::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Pose = Eigen::Isometry3d;

Vec3 to_vec(const triton::config::SimVec3& v);
Pose to_pose(const triton::config::SimPose& p);

void fill(const Vec3& v, triton::common::Vector3* out);
void fill(const Pose& T, triton::common::Pose* out);

}  // namespace triton::sim
