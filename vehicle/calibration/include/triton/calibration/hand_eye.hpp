// The arm against the stereo camera, off line, from a recording of the arm's calibration (the
// ARM_INIT of docs/manipulation.md, or any run where the arm homes and then stops at poses the
// stereo pair sees): homing replayed on the recorded joint readings and currents by the arm's own
// homing component, then each still, unloaded pose's stereo pairs give the gripper marker (its
// orientation from the left image, its centre triangulated in the pair, as on line), and the
// arm's calibration fit (arm::VisualServo) gives T_a_c, the joint offsets beyond homing and the
// link length corrections. No I/O: the caller feeds the messages in the recording's order.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "triton/arm/arm.hpp"
#include "triton/config/arm.pb.h"
#include "triton/config/calibration.pb.h"
#include "triton/config/perception.pb.h"
#include "triton/hw.pb.h"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"

namespace triton::calibration {

struct HandEyeResult {
  Eigen::Isometry3d T_a_c = Eigen::Isometry3d::Identity();        // the left stereo camera in A
  arm::JointVec homing_zero_rad = arm::JointVec::Zero();          // angle = reading + zero, rad
  arm::JointVec joint_offset_rad = arm::JointVec::Zero();         // the fit's, beyond homing, rad
  Eigen::Vector3d length_correction_m = Eigen::Vector3d::Zero();  // a1, upper arm, forearm, m
  bool refined = false;   // the joint/length fit was kept (else T_a_c is the rigid fit alone)
  double rms_m = 0;       // marker-centre residual RMS of the fit, m
  int samples = 0;        // stereo pairs used, count
  int poses = 0;          // distinct still poses among them, count
  double homed_s = 0;     // when homing ended, recording time, s
  double duration_s = 0;  // first to last message, s
};

class HandEyeCalibrator {
 public:
  // Throws std::invalid_argument naming the field when a config is unusable.
  HandEyeCalibrator(const triton::config::HandEyeCalibrationConfig& config,
                    const triton::config::ArmConfig& arm,
                    const triton::config::MarkerDetectorConfig& marker,
                    const triton::perception::StereoModel& stereo);

  void add(const triton::hw::ArmJointState& m);
  void add(const triton::hw::ArmMotorCurrents& m);
  // Whether a stereo pair stamped t_s would be used now (homed, the arm still for settle_s and
  // unloaded, this pose short of max_pairs_per_pose): the caller may skip decoding the others.
  bool wants_pair(double t_s) const;
  // One stereo pair (BGR or grey images), stamped t_s. True when it gave a sample.
  bool add_pair(double t_s, const cv::Mat& left, const cv::Mat& right);

  // The fit. Throws CalibrationError naming what the recording lacks: no arm messages, no
  // homing, a homing that failed, fewer than min_poses poses or calibration_samples samples.
  HandEyeResult calibrate() const;

  // Left and right stamps of one pair differ by at most this, s.
  double pair_skew_s() const { return cfg_.max_pair_skew_s(); }
  int pairs_offered() const { return pairs_offered_; }
  int pairs_without_marker() const { return pairs_without_marker_; }

 private:
  struct Sample {
    arm::JointVec q_internal;
    Eigen::Isometry3d T_c_m;
  };
  triton::config::HandEyeCalibrationConfig cfg_;
  triton::config::ArmConfig arm_cfg_;
  triton::perception::StereoModel stereo_;
  triton::perception::MarkerDetector marker_;
  arm::Kinematics kin_;
  arm::Homing homing_;
  bool homing_started_ = false;
  std::optional<double> first_s_, last_s_;
  arm::JointVec reading_ = arm::JointVec::Zero(), current_ = arm::JointVec::Zero();
  double reading_s_ = 0;
  bool have_reading_ = false, have_current_ = false;
  std::optional<double> still_since_s_;
  int pose_ = -1;                      // index of the present still pose, -1 moving
  std::vector<arm::JointVec> pose_q_;  // each distinct pose's internal joints
  std::vector<int> pose_pairs_;        // samples taken per pose
  std::vector<Sample> samples_;
  double homed_s_ = 0;
  std::string homing_failure_;
  int pairs_offered_ = 0, pairs_without_marker_ = 0;
};

// How far two calibrations put the gripper marker apart in the camera where the arm works: at
// the arm config's calibration poses (homed angles, as ARM_INIT commands them), the marker
// centre each predicts in C with its joint offsets beyond homing, its link lengths and its
// T_a_c. Homing finds the same limits at every power-up, so this compares calibrations across
// days. The parameters alone mislead: the slew's offset and T_a_c's rotation about z_A are one
// motion, and the shoulder's and elbow's offsets trade with T_a_c over the poses' spread.
struct HandEyeAgreement {
  double rms_m = 0, max_m = 0;  // over the poses, m
  int poses = 0;
};
HandEyeAgreement hand_eye_agreement(const HandEyeResult& a, const HandEyeResult& b,
                                    const triton::config::ArmConfig& arm);

// The file's message of a result (date and source left to the caller).
triton::config::HandEyeCalibration hand_eye_message(const HandEyeResult& r);
// The result a file describes (T_a_c, offsets and lengths).
HandEyeResult hand_eye_of(const triton::config::HandEyeCalibration& m);

}  // namespace triton::calibration
