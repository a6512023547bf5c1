#include <cmath>

#include "triton/arm/arm.hpp"
#include "triton/perception/valve_detector.hpp"

namespace triton::arm {

VisualServo::VisualServo(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin), T_e_m_(pose_of(cfg.t_e_m())) {
  validate(cfg_);
}

void VisualServo::reset() {
  samples_.clear();
  calibrated_ = false;
  offset_.setZero();
  accepted_ = rejected_ = 0;
}

void VisualServo::add_calibration(const JointVec& q_internal, const Eigen::Isometry3d& T_c_m) {
  // T_a_c = T_a_e * (T_c_m * T_m_e)^-1 = T_a_e * T_e_m * T_c_m^-1.
  const Eigen::Isometry3d T_a_m = kin_->fk(q_internal) * T_e_m_;
  samples_.push_back(T_a_m * T_c_m.inverse());
  cal_a_.push_back(T_a_m.translation());
  cal_c_.push_back(T_c_m.translation());
}

bool VisualServo::finish_calibration() {
  if (samples_.size() < cfg_.calibration_samples()) {
    return false;
  }
  // Enough spread of the marker centres for a rigid fit (3 poses 5 cm apart)?
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : cal_a_) {
    mean += p / static_cast<double>(cal_a_.size());
  }
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& p : cal_a_) {
    S += (p - mean) * (p - mean).transpose() / static_cast<double>(cal_a_.size());
  }
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(S).eigenvalues();
  const auto fit = triton::perception::fit_rigid(cal_c_, cal_a_);
  if (ev(1) > 0.03 * 0.03 && fit.ok) {
    T_a_c_ = fit.T;
  } else {
    // One pose: mean translation; mean rotation by the normalised sum of sign-aligned quaternions.
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    Eigen::Vector4d qs = Eigen::Vector4d::Zero();
    const Eigen::Quaterniond q_ref(samples_.front().linear());
    for (const auto& s : samples_) {
      t += s.translation();
      Eigen::Quaterniond q(s.linear());
      if (q.dot(q_ref) < 0) {
        q.coeffs() = -q.coeffs();
      }
      qs += q.coeffs();
    }
    T_a_c_ = Eigen::Isometry3d::Identity();
    T_a_c_.translation() = t / static_cast<double>(samples_.size());
    T_a_c_.linear() = Eigen::Quaterniond(qs.normalized()).toRotationMatrix();
  }
  calibrated_ = true;
  samples_.clear();
  cal_a_.clear();
  cal_c_.clear();
  offset_.setZero();
  return true;
}

bool VisualServo::update(const JointVec& q_internal,
                         const std::optional<Eigen::Isometry3d>& T_c_m) {
  if (!calibrated_ || !T_c_m) {
    return false;  // offset held while the marker is unseen
  }
  // Gauss-Newton on the marker centre over the first three joints.
  const Eigen::Vector3d target = T_a_c_ * T_c_m->translation();
  const Eigen::Vector3d p_e_m = T_e_m_.translation();
  JointVec q = q_internal + offset_;
  for (int it = 0; it < 8; ++it) {
    const Eigen::Isometry3d T = kin_->fk(q);
    const Eigen::Vector3d pm = T * p_e_m;
    const Eigen::Vector3d r = target - pm;
    const auto J = kin_->jacobian(q);
    Eigen::Matrix3d Jm;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Vector3d w = J.col(j).tail<3>();
      Jm.col(j) = J.col(j).head<3>() + w.cross(pm - T.translation());
    }
    const Eigen::Vector3d dq =
        (Jm.transpose() * Jm + 1e-8 * Eigen::Matrix3d::Identity()).ldlt().solve(Jm.transpose() * r);
    q.head<3>() += dq;
    if (dq.norm() < 1e-9) {
      break;
    }
  }
  if ((target - kin_->fk(q) * p_e_m).norm() > 0.005) {
    ++rejected_;  // no joint solution reaches the detected marker
    return false;
  }
  JointVec delta = q - q_internal;
  delta(3) = 0.0;  // the roll does not move the tip; its reading stands
  if (delta.cwiseAbs().maxCoeff() > cfg_.max_offset_rad()) {
    ++rejected_;
    return false;
  }
  offset_ += cfg_.offset_gain() * (delta - offset_);
  ++accepted_;
  return true;
}

}  // namespace triton::arm
