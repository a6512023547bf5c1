#include "triton/calibration/hand_eye.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/geometry.hpp"
#include "triton/perception/panel_detector.hpp"

namespace triton::calibration {

namespace {

void check(bool ok, const char* field, double value) {
  if (!ok)
    throw std::invalid_argument(std::string("HandEyeCalibrationConfig.") + field + ": " +
                                std::to_string(value) + " is out of range");
}

const triton::config::HandEyeCalibrationConfig& validated(
    const triton::config::HandEyeCalibrationConfig& c) {
  check(c.still_speed_radps() > 0, "still_speed_radps (must be > 0)", c.still_speed_radps());
  check(c.settle_s() >= 0, "settle_s", c.settle_s());
  check(c.max_current_a() > 0, "max_current_a (must be > 0)", c.max_current_a());
  check(c.max_pairs_per_pose() >= 1, "max_pairs_per_pose", c.max_pairs_per_pose());
  check(c.min_poses() >= 3, "min_poses (a rigid fit needs 3)", c.min_poses());
  check(c.max_pair_skew_s() >= 0, "max_pair_skew_s", c.max_pair_skew_s());
  check(c.same_pose_rad() > 0, "same_pose_rad (must be > 0)", c.same_pose_rad());
  return c;
}

}  // namespace

HandEyeCalibrator::HandEyeCalibrator(const triton::config::HandEyeCalibrationConfig& config,
                                     const triton::config::ArmConfig& arm,
                                     const triton::config::MarkerDetectorConfig& marker,
                                     const triton::perception::StereoModel& stereo)
    : cfg_(validated(config)),
      arm_cfg_(arm),
      stereo_(stereo),
      marker_(marker, stereo.left),
      kin_(arm),
      homing_(arm) {}

void HandEyeCalibrator::add(const triton::hw::ArmJointState& m) {
  if (m.position_rad_size() < arm::kJoints)
    return;
  const double t = m.header().stamp_s();
  if (!std::isfinite(t))
    return;
  first_s_ = first_s_ ? std::min(*first_s_, t) : t;
  last_s_ = last_s_ ? std::max(*last_s_, t) : t;
  arm::JointVec reading, rate = arm::JointVec::Zero();
  for (int j = 0; j < arm::kJoints; ++j)
    reading(j) = m.position_rad(j);
  if (m.velocity_radps_size() >= arm::kJoints) {
    for (int j = 0; j < arm::kJoints; ++j)
      rate(j) = m.velocity_radps(j);
  } else if (have_reading_) {
    rate = (reading - reading_) / std::max(1e-3, t - reading_s_);
  }
  const bool still = rate.cwiseAbs().maxCoeff() < cfg_.still_speed_radps();
  reading_ = reading;
  reading_s_ = t;
  have_reading_ = true;
  // Homing begins with the arm's first motion; it is fed what the arm reported, as on line.
  if (!homing_started_ && !still) {
    homing_.start(t);
    homing_started_ = true;
  }
  if (homing_.state() == arm::Homing::State::kRunning) {
    const auto h = homing_.update(reading_, have_current_ ? current_ : arm::JointVec::Zero(), t);
    if (h.state == arm::Homing::State::kDone)
      homed_s_ = t;
    else if (h.state == arm::Homing::State::kFailed)
      homing_failure_ = h.detail;
  }
  if (!still) {
    still_since_s_.reset();
    pose_ = -1;
    return;
  }
  if (!still_since_s_)
    still_since_s_ = t;
  if (homing_.state() != arm::Homing::State::kDone || pose_ >= 0)
    return;
  // A new still: one of the poses seen before, or a new one.
  const arm::JointVec q = reading_ + homing_.zero();
  for (size_t i = 0; i < pose_q_.size(); ++i)
    if ((pose_q_[i] - q).head<3>().cwiseAbs().maxCoeff() < cfg_.same_pose_rad())
      pose_ = static_cast<int>(i);
  if (pose_ < 0) {
    pose_q_.push_back(q);
    pose_pairs_.push_back(0);
    pose_ = static_cast<int>(pose_q_.size()) - 1;
  }
}

void HandEyeCalibrator::add(const triton::hw::ArmMotorCurrents& m) {
  if (m.current_a_size() < arm::kJoints)
    return;
  for (int j = 0; j < arm::kJoints; ++j)
    current_(j) = m.current_a(j);
  have_current_ = true;
}

bool HandEyeCalibrator::wants_pair(double t_s) const {
  if (homing_.state() != arm::Homing::State::kDone || pose_ < 0 || !still_since_s_)
    return false;
  if (t_s - *still_since_s_ < cfg_.settle_s())
    return false;
  if (have_current_ && current_.head<3>().cwiseAbs().maxCoeff() >= cfg_.max_current_a())
    return false;
  return pose_pairs_[static_cast<size_t>(pose_)] < static_cast<int>(cfg_.max_pairs_per_pose());
}

bool HandEyeCalibrator::add_pair(double t_s, const cv::Mat& left, const cv::Mat& right) {
  if (!wants_pair(t_s) || left.empty() || right.empty())
    return false;
  ++pairs_offered_;
  const auto g = marker_.gripper(marker_.detect_configured(left));
  const auto gr = g ? marker_.gripper(marker_.detect_configured(right)) : std::nullopt;
  if (!g || !gr) {
    ++pairs_without_marker_;
    return false;
  }
  Sample s;
  s.q_internal = reading_ + homing_.zero();
  s.T_c_m = g->T_c_m;
  s.T_c_m.translation() = triton::perception::MarkerDetector::triangulate_centre(stereo_, *g, *gr);
  samples_.push_back(s);
  ++pose_pairs_[static_cast<size_t>(pose_)];
  return true;
}

HandEyeResult HandEyeCalibrator::calibrate() const {
  if (!first_s_)
    throw CalibrationError("the recording has no arm joint readings (hw.arm_joints)");
  if (!homing_started_)
    throw CalibrationError("the arm never moves in the recording: no homing to replay");
  if (!homing_failure_.empty())
    throw CalibrationError("the recording's homing does not finish: " + homing_failure_);
  if (homing_.state() != arm::Homing::State::kDone)
    throw CalibrationError(
        "the recording's homing does not finish: a joint never reached its limit current "
        "(hw.arm_currents " +
        std::string(have_current_ ? "present" : "missing") + ")");
  int poses = 0;
  for (const int n : pose_pairs_)
    poses += n > 0 ? 1 : 0;
  if (poses < static_cast<int>(cfg_.min_poses()))
    throw CalibrationError(
        "the recording has " + std::to_string(poses) +
        " still poses with the gripper marker seen in both stereo images after homing (" +
        std::to_string(pose_q_.size()) + " still poses, " + std::to_string(pairs_offered_) +
        " stereo pairs at them, " + std::to_string(pairs_without_marker_) +
        " without the marker in both); min_poses is " + std::to_string(cfg_.min_poses()));
  arm::VisualServo servo(arm_cfg_, kin_);
  for (const auto& s : samples_)
    servo.add_calibration(s.q_internal, s.T_c_m);
  if (!servo.finish_calibration())
    throw CalibrationError("the recording gives " + std::to_string(samples_.size()) +
                           " gripper-marker samples; the arm's calibration_samples is " +
                           std::to_string(arm_cfg_.calibration_samples()));
  HandEyeResult r;
  r.T_a_c = servo.T_a_c();
  r.homing_zero_rad = homing_.zero();
  r.joint_offset_rad = servo.offset();
  r.length_correction_m = servo.length_corrections_m();
  r.refined = !servo.offset().isZero() || !servo.length_corrections_m().isZero();
  r.rms_m = servo.calibration_rms_m();
  r.samples = static_cast<int>(samples_.size());
  r.poses = poses;
  r.homed_s = homed_s_;
  r.duration_s = *last_s_ - *first_s_;
  return r;
}

HandEyeAgreement hand_eye_agreement(const HandEyeResult& a, const HandEyeResult& b,
                                    const triton::config::ArmConfig& arm) {
  const arm::Kinematics ka = arm::with_lengths(arm, a.length_correction_m),
                        kb = arm::with_lengths(arm, b.length_correction_m);
  const Eigen::Vector3d p_e_m = arm::pose_of(arm.t_e_m()).translation();
  HandEyeAgreement g;
  double sum = 0;
  const auto& poses = arm.calibration_pose_rad();
  for (int k = 0; k + arm::kJoints <= poses.size(); k += arm::kJoints) {
    const arm::JointVec q(poses.Get(k), poses.Get(k + 1), poses.Get(k + 2), poses.Get(k + 3));
    const Eigen::Vector3d pa = a.T_a_c.inverse() * (ka.fk(q + a.joint_offset_rad) * p_e_m);
    const Eigen::Vector3d pb = b.T_a_c.inverse() * (kb.fk(q + b.joint_offset_rad) * p_e_m);
    const double e = (pa - pb).norm();
    sum += e * e;
    g.max_m = std::max(g.max_m, e);
    ++g.poses;
  }
  g.rms_m = g.poses > 0 ? std::sqrt(sum / g.poses) : 0;
  return g;
}

triton::config::HandEyeCalibration hand_eye_message(const HandEyeResult& r) {
  triton::config::HandEyeCalibration m;
  auto* p = m.mutable_t_a_c();
  p->set_x_m(r.T_a_c.translation().x());
  p->set_y_m(r.T_a_c.translation().y());
  p->set_z_m(r.T_a_c.translation().z());
  const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(r.T_a_c.linear());
  p->set_roll_rad(rpy(0));
  p->set_pitch_rad(rpy(1));
  p->set_yaw_rad(rpy(2));
  for (int j = 0; j < arm::kJoints; ++j) {
    m.add_homing_zero_rad(r.homing_zero_rad(j));
    m.add_joint_offset_rad(r.joint_offset_rad(j));
  }
  for (int k = 0; k < 3; ++k)
    m.add_length_correction_m(r.length_correction_m(k));
  m.set_rms_m(r.rms_m);
  m.set_samples(static_cast<std::uint32_t>(r.samples));
  m.set_poses(static_cast<std::uint32_t>(r.poses));
  m.set_duration_s(r.duration_s);
  return m;
}

HandEyeResult hand_eye_of(const triton::config::HandEyeCalibration& m) {
  HandEyeResult r;
  r.T_a_c = triton::perception::to_isometry(m.t_a_c());
  for (int j = 0; j < arm::kJoints && j < m.homing_zero_rad_size(); ++j)
    r.homing_zero_rad(j) = m.homing_zero_rad(j);
  for (int j = 0; j < arm::kJoints && j < m.joint_offset_rad_size(); ++j)
    r.joint_offset_rad(j) = m.joint_offset_rad(j);
  for (int k = 0; k < 3 && k < m.length_correction_m_size(); ++k)
    r.length_correction_m(k) = m.length_correction_m(k);
  r.rms_m = m.rms_m();
  r.samples = static_cast<int>(m.samples());
  r.poses = static_cast<int>(m.poses());
  r.duration_s = m.duration_s();
  return r;
}

}  // namespace triton::calibration
