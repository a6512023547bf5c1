#include "triton/control/allocation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "triton/config/control.pb.h"

namespace triton::control {

std::vector<Thruster> thrusters_from_config(const triton::config::ControlConfig& cfg) {
  std::vector<Thruster> out;
  out.reserve(static_cast<std::size_t>(cfg.thrusters_size()));
  for (const auto& t : cfg.thrusters()) {
    Thruster th;
    th.name = t.name();
    th.p_b_m = Eigen::Vector3d(t.x_m(), t.y_m(), t.z_m());
    th.dir_b = Eigen::Vector3d(t.dir_x(), t.dir_y(), t.dir_z());
    th.max_thrust_n = t.max_thrust_n();
    th.reverse_ratio = t.reverse_ratio();
    out.push_back(th);
  }
  return out;
}

namespace {
// The SVD pseudo-inverse of m when its rows are independent (rank = rows, relative to the
// largest singular value); false and *pinv untouched otherwise.
bool full_row_rank_pinv(const Eigen::MatrixXd& m, Eigen::MatrixXd* pinv) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  if (sv.size() != m.rows() || !(sv.minCoeff() > 1e-9 * (1.0 + sv.maxCoeff())))
    return false;
  *pinv = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
  return true;
}
}  // namespace

ThrusterAllocator::ThrusterAllocator(std::vector<Thruster> thrusters)
    : thrusters_(std::move(thrusters)) {
  const auto n = static_cast<Eigen::Index>(thrusters_.size());
  if (n == 0)
    throw std::invalid_argument("thrusters: at least one thruster is needed");
  b6_.resize(6, n);
  max_n_.resize(n);
  reverse_n_.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    auto& t = thrusters_[static_cast<std::size_t>(i)];
    const std::string field = "thrusters[" + std::to_string(i) + "] '" + t.name + "'";
    const double norm = t.dir_b.norm();
    if (!std::isfinite(norm) || norm < 1e-9) {
      throw std::invalid_argument(field + ": direction (dir_x, dir_y, dir_z) must not be zero");
    }
    if (!t.p_b_m.allFinite())
      throw std::invalid_argument(field + ": position is not finite");
    if (!(t.max_thrust_n > 0.0) || !std::isfinite(t.max_thrust_n)) {
      std::ostringstream os;
      os << field << ": max_thrust_n must be positive, got " << t.max_thrust_n;
      throw std::invalid_argument(os.str());
    }
    if (!(t.reverse_ratio > 0.0) || !std::isfinite(t.reverse_ratio)) {
      std::ostringstream os;
      os << field << ": reverse_ratio must be positive, got " << t.reverse_ratio;
      throw std::invalid_argument(os.str());
    }
    t.dir_b /= norm;
    b6_.block<3, 1>(0, i) = t.dir_b;
    b6_.block<3, 1>(3, i) = t.p_b_m.cross(t.dir_b);
    max_n_(i) = t.max_thrust_n;
    reverse_n_(i) = t.max_thrust_n * t.reverse_ratio;
  }
  b_.resize(4, n);
  b_.row(0) = b6_.row(0);
  b_.row(1) = b6_.row(1);
  b_.row(2) = b6_.row(2);
  b_.row(3) = b6_.row(5);
  if (!full_row_rank_pinv(b_, &b_pinv_)) {
    std::ostringstream os;
    os << "thrusters: the " << n
       << " thrusters cannot produce every wrench in X Y Z N (allocation matrix rank < 4)";
    throw std::invalid_argument(os.str());
  }
  // With the pitch row: rank 5 means a pitch moment is available without X Y Z N.
  Eigen::MatrixXd b5(5, n);
  b5 << b_.topRows(3), b6_.row(4), b6_.row(5);
  can_pitch_ = full_row_rank_pinv(b5, &b5_pinv_);
}

double ThrusterAllocator::force_from_setpoint(double setpoint, double max_thrust_n,
                                              double reverse_ratio) {
  const double s = std::clamp(setpoint, -1.0, 1.0);
  return (s < 0.0 ? reverse_ratio : 1.0) * max_thrust_n * s * std::abs(s);
}

double ThrusterAllocator::setpoint_from_force(double force_n, double max_thrust_n,
                                              double reverse_ratio) {
  const double limit = force_n < 0.0 ? max_thrust_n * reverse_ratio : max_thrust_n;
  const double s = std::sqrt(std::min(std::abs(force_n) / limit, 1.0));
  return force_n < 0.0 ? -s : s;
}

Allocation ThrusterAllocator::allocate(const Eigen::Vector4d& wrench) const {
  if (!wrench.allFinite())
    return finish(Eigen::VectorXd());
  return finish(b_pinv_ * wrench);
}

Allocation ThrusterAllocator::allocate(const Eigen::Vector4d& wrench,
                                       double pitch_moment_nm) const {
  if (!can_pitch_)
    return allocate(wrench);
  if (!wrench.allFinite() || !std::isfinite(pitch_moment_nm))
    return finish(Eigen::VectorXd());
  Eigen::Matrix<double, 5, 1> w5;
  w5 << wrench.head<3>(), pitch_moment_nm, wrench(3);
  return finish(b5_pinv_ * w5);
}

// Saturation by uniform scaling, set-points and the produced wrench; an empty force
// vector (a non-finite request) gives zero thrust.
Allocation ThrusterAllocator::finish(Eigen::VectorXd force_n) const {
  Allocation a;
  const auto n = static_cast<Eigen::Index>(thrusters_.size());
  if (force_n.size() != n) {
    a.force_n = Eigen::VectorXd::Zero(n);
    a.setpoint = Eigen::VectorXd::Zero(n);
    a.wrench = Eigen::Vector4d::Zero();
    a.scale = 0.0;
    a.saturated = true;
    return a;
  }
  a.force_n = std::move(force_n);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < n; ++i)
    worst =
        std::max(worst, std::abs(a.force_n(i)) / (a.force_n(i) < 0.0 ? reverse_n_(i) : max_n_(i)));
  if (worst > 1.0) {
    a.scale = 1.0 / worst;
    a.saturated = true;
    a.force_n *= a.scale;
  }
  a.setpoint.resize(n);
  for (Eigen::Index i = 0; i < n; ++i)
    a.setpoint(i) = setpoint_from_force(a.force_n(i), max_n_(i), reverse_n_(i) / max_n_(i));
  a.wrench = b_ * a.force_n;
  a.pitch_moment_nm = b6_.row(4).dot(a.force_n);
  return a;
}

}  // namespace triton::control
