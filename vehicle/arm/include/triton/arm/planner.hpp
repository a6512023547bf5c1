// Grasp planning: arm waypoints relative to the detected objects.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "triton/arm/controller.hpp"
#include "triton/arm/kinematics.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// Waypoints relative to the detected objects (poses in A).
class GraspPlanner {
 public:
  GraspPlanner(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // Valve (T_a_v: V at the T cross, y_V along the crossbar): pre-manipulation
  // above the cross, manipulation at the cross, post-manipulation above it
  // (after the turn: roll + valve_turn_rad). Empty if out of reach.
  std::vector<Waypoint> valve(const Eigen::Isometry3d& T_a_v) const;
  // Transition height above an object, keeping the roll.
  Waypoint transition(const Eigen::Vector3d& p_a, double roll_rad) const;
  // Connector (T_a_h: handle, z_H down the socket axis): pre-manipulation
  // above the handle, manipulation at it, unplug (lifted along -z_H).
  std::vector<Waypoint> connector_unplug(const Eigen::Isometry3d& T_a_h) const;
  // Plug: the held stab above the socket (pre), then down to the seat (T_a_h
  // = the handle's seated pose from a fresh detection).
  std::vector<Waypoint> connector_plug(const Eigen::Isometry3d& T_a_h) const;

 private:
  std::optional<Waypoint> at(const std::string& name, const Eigen::Vector3d& p_a,
                             const Eigen::Vector3d& y_dir_a, double extra_rad) const;
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
};

}  // namespace triton::arm
