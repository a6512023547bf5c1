#include <cmath>
#include <stdexcept>

#include "triton/arm/config.hpp"
#include "triton/arm/kinematics.hpp"

namespace triton::arm {

namespace {
Eigen::Matrix3d Rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d Ry(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rx(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
}  // namespace

Eigen::Isometry3d pose_of(const triton::config::PoseConfig& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Rz(p.yaw_rad()) * Ry(p.pitch_rad()) * Rx(p.roll_rad());
  T.translation() = Eigen::Vector3d(p.x_m(), p.y_m(), p.z_m());
  return T;
}

JointVec joints_of(const google::protobuf::RepeatedField<double>& v, const char* field) {
  if (v.size() != kJoints) {
    throw std::invalid_argument(std::string(field) + ": need 4 joint angles, got " +
                                std::to_string(v.size()));
  }
  return JointVec(v.Get(0), v.Get(1), v.Get(2), v.Get(3));
}

void validate(const triton::config::ArmConfig& cfg) {
  if (cfg.joint_size() != kJoints) {
    throw std::invalid_argument("joint: need 4 joints (slew, shoulder, elbow, wrist), got " +
                                std::to_string(cfg.joint_size()));
  }
  for (int j = 0; j < kJoints; ++j) {
    const auto& jc = cfg.joint(j);
    if (jc.min_rad() >= jc.max_rad()) {
      throw std::invalid_argument("joint[" + std::to_string(j) + "].min_rad: " +
                                  std::to_string(jc.min_rad()) + " is not below max_rad");
    }
  }
  if (cfg.calibration_pose_rad_size() % kJoints != 0) {
    throw std::invalid_argument("calibration_pose_rad: need 4 values per pose, got " +
                                std::to_string(cfg.calibration_pose_rad_size()));
  }
  if (cfg.park_pose_rad_size() != 0) {
    joints_of(cfg.park_pose_rad(), "park_pose_rad");
  }
}

Kinematics with_lengths(triton::config::ArmConfig cfg, const Eigen::Vector3d& dl_m,
                        double dtool_m) {
  cfg.set_shoulder_offset_m(cfg.shoulder_offset_m() + dl_m(0));
  cfg.set_upper_arm_m(cfg.upper_arm_m() + dl_m(1));
  cfg.set_forearm_m(cfg.forearm_m() + dl_m(2));
  cfg.set_tool_m(cfg.tool_m() + dtool_m);
  return Kinematics(cfg);
}

Kinematics::Kinematics(const triton::config::ArmConfig& cfg)
    : T_b_a_(pose_of(cfg.t_b_a())),
      a1_(cfg.shoulder_offset_m()),
      l2_(cfg.upper_arm_m()),
      l3_(cfg.forearm_m()),
      lt_(cfg.tool_m()) {
  validate(cfg);
  for (int j = 0; j < kJoints; ++j) {
    lo_[static_cast<size_t>(j)] = cfg.joint(j).min_rad();
    hi_[static_cast<size_t>(j)] = cfg.joint(j).max_rad();
  }
}

Eigen::Isometry3d Kinematics::fk(const JointVec& q) const {
  const Eigen::Matrix3d R1 = Rz(q(0));
  const Eigen::Matrix3d R12 = R1 * Ry(q(1) + q(2));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = R1 * Eigen::Vector3d(a1_, 0, 0) + R1 * Ry(q(1)) * Eigen::Vector3d(l2_, 0, 0) +
                    R12 * Eigen::Vector3d(l3_ + lt_, 0, 0);
  T.linear() = R12 * Rx(q(3));
  return T;
}

Eigen::Matrix<double, 6, kJoints> Kinematics::jacobian(const JointVec& q) const {
  const Eigen::Matrix3d R1 = Rz(q(0));
  const Eigen::Vector3d s = R1 * Eigen::Vector3d(a1_, 0, 0);
  const Eigen::Vector3d e = s + R1 * Ry(q(1)) * Eigen::Vector3d(l2_, 0, 0);
  const Eigen::Isometry3d T = fk(q);
  const Eigen::Vector3d p = T.translation();
  const Eigen::Vector3d z0 = Eigen::Vector3d::UnitZ(), y1 = R1 * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d xe = T.linear().col(0);
  Eigen::Matrix<double, 6, kJoints> J;
  J.col(0) << z0.cross(p), z0;
  J.col(1) << y1.cross(p - s), y1;
  J.col(2) << y1.cross(p - e), y1;
  J.col(3) << Eigen::Vector3d::Zero(), xe;  // the tip lies on the roll axis
  return J;
}

std::optional<JointVec> Kinematics::ik(const Eigen::Vector3d& p_a, double roll_rad) const {
  const double q0 = std::atan2(p_a.y(), p_a.x());
  const Eigen::Vector3d u = Rz(q0).transpose() * p_a - Eigen::Vector3d(a1_, 0, 0);
  const double x = u.x(), h = -u.z(), L = l3_ + lt_;
  const double D = (x * x + h * h - l2_ * l2_ - L * L) / (2 * l2_ * L);
  if (!(std::abs(D) <= 1.0) || !std::isfinite(q0)) {
    return std::nullopt;
  }
  const double q2 = -std::acos(D);  // elbow down
  const double q1 = std::atan2(h, x) - std::atan2(L * std::sin(q2), l2_ + L * std::cos(q2));
  return JointVec(q0, q1, q2, roll_rad);
}

std::optional<JointVec> Kinematics::ik(const Eigen::Isometry3d& T_a_e) const {
  auto q = ik(Eigen::Vector3d(T_a_e.translation()), 0.0);
  if (!q) {
    return q;
  }
  const Eigen::Matrix3d M = (Rz((*q)(0)) * Ry((*q)(1) + (*q)(2))).transpose() * T_a_e.linear();
  (*q)(3) = std::atan2(M(2, 1), M(1, 1));
  return q;
}

double Kinematics::roll_for(const JointVec& q, const Eigen::Vector3d& y_dir_a, double near_rad,
                            double extra_rad) const {
  const Eigen::Vector3d v = (Rz(q(0)) * Ry(q(1) + q(2))).transpose() * y_dir_a;
  const double base = std::atan2(v.z(), v.y());
  double best = base, best_d = 1e9;
  for (int k = -4; k <= 4; ++k) {
    const double c = base + k * M_PI;
    const double lo = std::min(c, c + extra_rad), hi = std::max(c, c + extra_rad);
    if (lo < lo_[3] || hi > hi_[3]) {
      continue;
    }
    if (std::abs(c - near_rad) < best_d) {
      best_d = std::abs(c - near_rad);
      best = c;
    }
  }
  return best;
}

bool Kinematics::within_limits(const JointVec& q, double margin_rad) const {
  for (int j = 0; j < kJoints; ++j) {
    if (q(j) < lo(j) + margin_rad || q(j) > hi(j) - margin_rad) {
      return false;
    }
  }
  return true;
}

}  // namespace triton::arm
