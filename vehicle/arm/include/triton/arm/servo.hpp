// Visual servoing with the gripper marker: the T_a_c calibration and the joint
// offsets from the marker's detections.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <vector>

#include "triton/arm/kinematics.hpp"
#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// Visual servoing: T_a_c = T_a_e(q) * (T_c_m * T_m_e)^-1 at the calibration
// poses. With samples from one pose, the mean of those poses; with samples
// from three or more poses, the SVD rigid fit of the marker centres predicted
// by forward kinematics (A) to the detected ones (C), which does not depend
// on the marker's orientation estimate (the least accurate part of a small
// marker's pose); with six or more samples refined together with offsets of
// slew, shoulder and elbow (what homing leaves: the limits' miscalibration),
// which become the initial joint offsets; with calibrate_lengths also with
// corrections of the shoulder offset, upper arm and forearm + tool lengths, a
// least-squares fit with priors (the arm's tolerances, config) over all the
// poses' marker centres. Thereafter each gripper-marker detection gives the marker
// centre in A = T_a_c * p_c_m; the joint estimate is the IK of that point on the
// calibrated arm (Gauss-Newton over slew, shoulder and elbow from the internal
// estimate; the wrist roll does not move the tip and keeps its reading), and the
// offset = estimated - internal (low-pass), held while the marker is unseen.
// corrected() gives the joints of the nominal arm whose tip is the calibrated
// arm's tip, so the planner and controller (nominal kinematics) put the
// calibrated tip on their targets.
class VisualServo {
 public:
  VisualServo(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // One calibration sample (any number of poses).
  void add_calibration(const JointVec& q_internal, const Eigen::Isometry3d& T_c_m);
  // Compute T_a_c from the samples; false if there are fewer than calibration_samples.
  bool finish_calibration();
  int calibration_size() const { return static_cast<int>(samples_.size()); }
  bool calibrated() const { return calibrated_; }
  const Eigen::Isometry3d& T_a_c() const { return T_a_c_; }
  // RMS residual of the marker centres after the calibration fit, m (0 for one pose).
  double calibration_rms_m() const { return cal_rms_m_; }
  // A frame: internal joint estimate and the gripper marker if seen. Returns
  // whether the offset was updated.
  bool update(const JointVec& q_internal, const std::optional<Eigen::Isometry3d>& T_c_m);
  const JointVec& offset() const { return offset_; }
  // Joint estimate in the nominal arm's joints (see above), rad.
  JointVec corrected(const JointVec& q_internal) const;
  // The calibrated arm (nominal until a length fit) and its length corrections:
  // shoulder offset, upper arm, forearm + tool, m.
  const Kinematics& calibrated_kinematics() const { return cal_kin_; }
  const Eigen::Vector3d& length_corrections_m() const { return dl_m_; }
  // The tool beyond the gripper marker, which the marker cannot see: a correction of the
  // tool length along x_E (the touch-off's), m. The marker stays where it is on the wrist;
  // only the tip moves. Cleared by reset() and by a new calibration.
  void set_tool_correction(double dtool_m);
  double tool_correction_m() const { return dtool_m_; }
  int accepted() const { return accepted_; }
  int rejected() const { return rejected_; }
  void reset();

 private:
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
  Kinematics cal_kin_;
  Eigen::Vector3d dl_m_ = Eigen::Vector3d::Zero();
  double dtool_m_ = 0;
  Eigen::Isometry3d T_e_m_, T_a_c_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> samples_;      // T_a_c per sample
  std::vector<Eigen::Vector3d> cal_a_, cal_c_;  // marker centre in A (FK), in C
  std::vector<JointVec> qs_;                    // joints of each calibration sample
  bool calibrated_ = false;
  double cal_rms_m_ = 0;
  JointVec offset_ = JointVec::Zero();
  int accepted_ = 0, rejected_ = 0;
};

}  // namespace triton::arm
