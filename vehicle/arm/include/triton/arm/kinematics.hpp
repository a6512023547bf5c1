// Nominal kinematics of the ECA ARM5E (FK, Jacobian, IK) and the arm with
// corrected link lengths.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>

#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

class Kinematics {
 public:
  explicit Kinematics(const triton::config::ArmConfig& cfg);
  // Tip pose in A.
  Eigen::Isometry3d fk(const JointVec& q) const;
  // Geometric Jacobian in A: rows 0-2 tip velocity, 3-5 angular velocity.
  Eigen::Matrix<double, 6, kJoints> jacobian(const JointVec& q) const;
  // Tip at p_a with the elbow down (q2 <= 0) and the given wrist roll; nullopt if out of reach.
  std::optional<JointVec> ik(const Eigen::Vector3d& p_a, double roll_rad) const;
  // Joints of a measured tip pose (position -> q0..q2, orientation -> roll).
  std::optional<JointVec> ik(const Eigen::Isometry3d& T_a_e) const;
  // Wrist roll laying y_E along +-y_dir_a (mod pi) at joints q, the candidate
  // closest to near_rad whose [roll, roll + extra_rad] stays inside the limits.
  double roll_for(const JointVec& q, const Eigen::Vector3d& y_dir_a, double near_rad,
                  double extra_rad = 0) const;
  double lo(int j) const { return lo_[static_cast<size_t>(j)]; }
  double hi(int j) const { return hi_[static_cast<size_t>(j)]; }
  bool within_limits(const JointVec& q, double margin_rad = 0) const;
  const Eigen::Isometry3d& T_b_a() const { return T_b_a_; }

 private:
  Eigen::Isometry3d T_b_a_;
  double a1_, l2_, l3_, lt_;
  std::array<double, kJoints> lo_{}, hi_{};
};

// The arm with its link lengths corrected by dl_m (shoulder offset, upper arm, forearm + tool,
// as VisualServo::length_corrections_m) and its tool beyond the gripper marker by dtool_m.
Kinematics with_lengths(triton::config::ArmConfig cfg, const Eigen::Vector3d& dl_m,
                        double dtool_m = 0);

}  // namespace triton::arm
