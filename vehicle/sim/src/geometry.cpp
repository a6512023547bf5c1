#include "triton/sim/geometry.hpp"

#include <cmath>

#include "triton/geometry.hpp"
#include "triton/proto_eigen.hpp"

namespace triton::sim {

Vec3 to_vec(const triton::config::SimVec3& v) {
  return {v.x(), v.y(), v.z()};
}

Pose to_pose(const triton::config::SimPose& p) {
  Pose T = Pose::Identity();
  T.linear() = triton::geometry::rot_zyx(p.roll(), p.pitch(), p.yaw());
  T.translation() = Vec3(p.x(), p.y(), p.z());
  return T;
}

void fill(const Vec3& v, triton::common::Vector3* out) {
  triton::set_vector3(out, v);
}

void fill(const Pose& T, triton::common::Pose* out) {
  triton::set_pose(out, T);
}

}  // namespace triton::sim
