// Eigen values into the wire contract's geometry messages (triton.common.Vector3 / Pose), in
// the frames and units of the field they fill. Header-only: the caller brings Eigen.
#pragma once

#include <Eigen/Geometry>

#include "triton/common.pb.h"

namespace triton {

inline void set_vector3(common::Vector3* out, const Eigen::Vector3d& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

inline void set_pose(common::Pose* out, const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  set_vector3(out->mutable_p_m(), p);
  out->mutable_q()->set_w(q.w());
  out->mutable_q()->set_x(q.x());
  out->mutable_q()->set_y(q.y());
  out->mutable_q()->set_z(q.z());
}

inline void set_pose(common::Pose* out, const Eigen::Isometry3d& T) {
  set_pose(out, T.translation(), Eigen::Quaterniond(T.linear()));
}

}  // namespace triton
