#include <cmath>

#include "triton/arm/config.hpp"
#include "triton/arm/servo.hpp"
#include "triton/perception/valve_detector.hpp"

namespace triton::arm {

namespace {

Eigen::Matrix3d rotvec(const Eigen::Vector3d& w) {
  return w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix()
                      : Eigen::Matrix3d::Identity();
}

}  // namespace

VisualServo::VisualServo(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin), cal_kin_(cfg), T_e_m_(pose_of(cfg.t_e_m())) {
  validate(cfg_);
}

JointVec VisualServo::corrected(const JointVec& q_internal) const {
  JointVec qc = q_internal + offset_;
  if (dl_m_.isZero() && dtool_m_ == 0) {
    return qc;
  }
  // The nominal arm's joints near qc that put its tip where the calibrated arm's tip is:
  // Gauss-Newton from qc (the closed-form IK takes a tip behind the slew axis, as at the
  // folded calibration poses, for one on the other side: slew off by pi).
  const Eigen::Vector3d p = cal_kin_.fk(qc).translation();
  JointVec q = qc;
  for (int it = 0; it < 6; ++it) {
    const Eigen::Vector3d r = p - kin_->fk(q).translation();
    if (r.norm() < 1e-9) {
      break;
    }
    const Eigen::Matrix3d J = kin_->jacobian(q).topLeftCorner<3, 3>();
    q.head<3>() +=
        (J.transpose() * J + 1e-9 * Eigen::Matrix3d::Identity()).ldlt().solve(J.transpose() * r);
  }
  return (kin_->fk(q).translation() - p).norm() < 1e-6 ? q : qc;
}

void VisualServo::reset() {
  samples_.clear();
  cal_a_.clear();
  cal_c_.clear();
  qs_.clear();
  calibrated_ = false;
  offset_.setZero();
  dl_m_.setZero();
  dtool_m_ = 0;
  cal_kin_ = Kinematics(cfg_);
  accepted_ = rejected_ = 0;
}

void VisualServo::set_tool_correction(double dtool_m) {
  dtool_m_ = dtool_m;
  cal_kin_ = with_lengths(cfg_, dl_m_, dtool_m_);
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
  set_tool_correction(0);  // the fit below is of the nominal tool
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
      // the limits' own miscalibration) and, with calibrate_lengths, corrections of the
      // three link lengths the marker sees: least squares on the marker centres,
      // r_i = (T_a_c p_c_i - fk(q_i + dq; l + dl) p_e_m) / sigma_marker, with the priors
      // dq / sigma_zero and dl / sigma_length (the slew offset and T_a_c's yaw about z_A are
      // one and the same motion: the prior settles it). Gauss-Newton, numerical Jacobian.
      const Eigen::Vector3d p_e_m = T_e_m_.translation();
      const bool lengths = cfg_.calibrate_lengths();
      const int np = lengths ? 12 : 9;
      const double sm = cfg_.calibration_marker_sigma_m();
      auto residual = [&](const Eigen::VectorXd& x) {
        Eigen::Isometry3d T = T_a_c_;
        T.linear() = rotvec(x.head<3>()) * T.linear();
        T.translation() += x.segment<3>(3);
        const Eigen::Vector3d dl =
            lengths ? Eigen::Vector3d(x.segment<3>(9)) : Eigen::Vector3d::Zero();
        const Kinematics k = with_lengths(cfg_, dl);
        const auto n = static_cast<Eigen::Index>(cal_a_.size());
        Eigen::VectorXd r(3 * n + np - 6);
        for (Eigen::Index i = 0; i < n; ++i) {
          const auto u = static_cast<size_t>(i);
          JointVec q = qs_[u];
          q.head<3>() += x.segment<3>(6);
          r.segment<3>(3 * i) = (T * cal_c_[u] - k.fk(q) * p_e_m) / sm;
        }
        r.segment<3>(3 * n) = x.segment<3>(6) / cfg_.calibration_zero_sigma_rad();
        if (lengths) {
          r.segment<3>(3 * n + 3) = dl / cfg_.calibration_length_sigma_m();
        }
        return r;
      };
      Eigen::VectorXd x = Eigen::VectorXd::Zero(np);
      for (int it = 0; it < 15; ++it) {
        const Eigen::VectorXd r0 = residual(x);
        Eigen::MatrixXd J(r0.size(), np);
        for (int k = 0; k < np; ++k) {
          Eigen::VectorXd xk = x;
          xk(k) += 1e-6;
          J.col(k) = (residual(xk) - r0) / 1e-6;
        }
        const Eigen::VectorXd step = (J.transpose() * J + 1e-9 * Eigen::MatrixXd::Identity(np, np))
                                         .ldlt()
                                         .solve(-J.transpose() * r0);
        x += step;
        if (step.norm() < 1e-10)
          break;
      }
      // Marker-centre RMS of the fit, m (the priors' terms left out).
      const Eigen::VectorXd rf = residual(x);
      const auto n3 = static_cast<Eigen::Index>(3 * cal_a_.size());
      cal_rms_m_ = sm * std::sqrt(rf.head(n3).squaredNorm() / static_cast<double>(cal_a_.size()));
      const bool dl_ok =
          !lengths || x.segment<3>(9).cwiseAbs().maxCoeff() < 5 * cfg_.calibration_length_sigma_m();
      if (x.segment<3>(6).cwiseAbs().maxCoeff() < cfg_.max_offset_rad() && dl_ok) {
        T_a_c_.linear() = rotvec(x.head<3>()) * T_a_c_.linear();
        T_a_c_.translation() += x.segment<3>(3);
        dq.head<3>() = x.segment<3>(6);
        if (lengths) {
          dl_m_ = x.segment<3>(9);
          cal_kin_ = with_lengths(cfg_, dl_m_);
        }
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
  // The marker stays on the wrist: with a longer tool it is further behind the tip.
  const Eigen::Vector3d p_e_m = T_e_m_.translation() - Eigen::Vector3d(dtool_m_, 0, 0);
  auto res = [&](const JointVec& qq) { return Eigen::Vector3d(cal_kin_.fk(qq) * p_e_m - target); };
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
