#include "triton/sim/geometry.hpp"

#include <cmath>

#include "triton/proto_eigen.hpp"

namespace triton::sim {

Mat3 rot_zyx(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_rad, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 euler_zyx(const Mat3& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, wrap_pi(yaw)};
}

double wrap_pi(double a_rad) {
  double a = std::fmod(a_rad + M_PI, 2.0 * M_PI);
  if (a <= 0) {
    a += 2.0 * M_PI;
  }
  return a - M_PI;
}

Vec3 to_vec(const triton::config::SimVec3& v) {
  return {v.x(), v.y(), v.z()};
}

Pose to_pose(const triton::config::SimPose& p) {
  Pose T = Pose::Identity();
  T.linear() = rot_zyx(p.roll(), p.pitch(), p.yaw());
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
