// Angles and rotations used across the project: an angle wrapped to (-pi, pi],
// the ZYX (yaw-pitch-roll) rotation and its Euler angles, the skew matrix.
// Header-only; needs Eigen alone (the triton_geometry target).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace triton::geometry {

constexpr double kPi = 3.14159265358979323846;

// a_rad wrapped to (-pi, pi]. std::remainder is exact, so an angle already in
// the interval comes back unchanged. A non-finite angle comes back as it is.
inline double wrap_pi(double a_rad) {
  if (!std::isfinite(a_rad)) {
    return a_rad;
  }
  double a = std::remainder(a_rad, 2.0 * kPi);  // in [-pi, pi]
  if (a <= -kPi) {
    a += 2.0 * kPi;
  }
  return a;
}

// R = Rz(yaw) Ry(pitch) Rx(roll): a frame's attitude from its ZYX Euler angles.
inline Eigen::Matrix3d rot_zyx(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// The ZYX Euler angles (roll, pitch, yaw) of R, rad: pitch in [-pi/2, pi/2],
// roll in [-pi, pi], yaw in (-pi, pi]. The inverse of rot_zyx away from
// pitch = +-pi/2.
inline Eigen::Vector3d rpy_zyx(const Eigen::Matrix3d& R) {
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  const double roll = std::atan2(R(2, 1), R(2, 2));
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return {roll, pitch, wrap_pi(yaw)};
}

// [v]x: skew(v) * w = v.cross(w).
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

}  // namespace triton::geometry
