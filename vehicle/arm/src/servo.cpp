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
  cal_a_.clear();
  cal_c_.clear();
  qs_.clear();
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
  qs_.push_back(q_internal);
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
  JointVec dq = JointVec::Zero();
  if (ev(1) > 0.03 * 0.03 && fit.ok) {
    T_a_c_ = fit.T;
    cal_rms_m_ = fit.rms_m;

    if (cal_a_.size() >= 6) {
      // Refine T_a_c together with offsets of slew, shoulder and elbow (what homing left:
      // the limits' own miscalibration): Gauss-Newton on the marker centres,
      // r_i = T_a_c p_c_i - fk(q_i + dq) p_e_m, numerical Jacobian.
      const Eigen::Vector3d p_e_m = T_e_m_.translation();
      auto residual = [&](const Eigen::Matrix<double, 9, 1>& x) {
        Eigen::Isometry3d T = T_a_c_;
        const Eigen::Vector3d w = x.head<3>();
        if (w.norm() > 0)
          T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T.linear();
        T.translation() += x.segment<3>(3);
        Eigen::VectorXd r(3 * static_cast<Eigen::Index>(cal_a_.size()));
        for (size_t i = 0; i < cal_a_.size(); ++i) {
          JointVec q = qs_[i];
          q.head<3>() += x.tail<3>();
          r.segment<3>(3 * static_cast<Eigen::Index>(i)) = T * cal_c_[i] - kin_->fk(q) * p_e_m;
        }
        return r;
      };
      Eigen::Matrix<double, 9, 1> x = Eigen::Matrix<double, 9, 1>::Zero();
      for (int it = 0; it < 10; ++it) {
        const Eigen::VectorXd r0 = residual(x);
        Eigen::MatrixXd J(r0.size(), 9);
        for (int k = 0; k < 9; ++k) {
          Eigen::Matrix<double, 9, 1> xk = x;
          xk(k) += 1e-6;
          J.col(k) = (residual(xk) - r0) / 1e-6;
        }
        const Eigen::Matrix<double, 9, 1> step =
            (J.transpose() * J + 1e-9 * Eigen::Matrix<double, 9, 9>::Identity())
                .ldlt()
                .solve(-J.transpose() * r0);
        x += step;
        if (step.norm() < 1e-9)
          break;
      }
      cal_rms_m_ = std::sqrt(residual(x).squaredNorm() / static_cast<double>(cal_a_.size()));
      if (x.tail<3>().cwiseAbs().maxCoeff() < cfg_.max_offset_rad()) {
        const Eigen::Vector3d w = x.head<3>();
        if (w.norm() > 0)
          T_a_c_.linear() =
              Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T_a_c_.linear();
        T_a_c_.translation() += x.segment<3>(3);
        dq.head<3>() = x.tail<3>();
      }
    }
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
  qs_.clear();
  offset_ = dq;
  return true;
}

bool VisualServo::update(const JointVec& q_internal,
                         const std::optional<Eigen::Isometry3d>& T_c_m) {
  if (!calibrated_ || !T_c_m) {
    return false;  // offset held while the marker is unseen
  }
  // The marker centre: damped Gauss-Newton over slew, shoulder and elbow.
  const Eigen::Vector3d target = T_a_c_ * T_c_m->translation();
  const Eigen::Vector3d p_e_m = T_e_m_.translation();
  auto res = [&](const JointVec& qq) { return Eigen::Vector3d(kin_->fk(qq) * p_e_m - target); };
  JointVec q = q_internal + offset_;
  for (int it = 0; it < 8; ++it) {
    const Eigen::Vector3d r0 = res(q);
    Eigen::Matrix3d J;
    for (int j = 0; j < 3; ++j) {
      JointVec qj = q;
      qj(j) += 1e-6;
      J.col(j) = (res(qj) - r0) / 1e-6;
    }
    const Eigen::Vector3d dq =
        (J.transpose() * J + 1e-6 * Eigen::Matrix3d::Identity()).ldlt().solve(-J.transpose() * r0);
    q.head<3>() += dq;
    if (dq.norm() < 1e-9) {
      break;
    }
  }
  if (res(q).norm() > 0.005) {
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
