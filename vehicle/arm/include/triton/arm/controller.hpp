// Arm waypoints and the J+ joint-velocity controller that servoes the tip to
// them (implemented in planner.cpp).
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "triton/arm/kinematics.hpp"
#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

struct Waypoint {
  std::string name;
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();  // tip target in A, m
  double roll_rad = 0;                            // wrist roll target, rad
  double tolerance_m = 0.002;                     // tip tolerance, m
};

// qdot = J+ x_e with the orientation rows of J zeroed (the tip position is
// servoed; the wrist roll is servoed in joint space), joint limits respected.
class Controller {
 public:
  struct Output {
    JointVec qdot_radps = JointVec::Zero();
    bool reached = false;
    double error_m = 0;  // tip position error, m
    double roll_error_rad = 0;
  };
  Controller(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  Output update(const JointVec& q, const Waypoint& w) const;
  // Joint-space move (park, calibration pose): P control, speed-limited.
  Output joint_move(const JointVec& q, const JointVec& target, double tolerance_rad) const;

 private:
  JointVec limit_speeds(JointVec qdot) const;
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
};

}  // namespace triton::arm
