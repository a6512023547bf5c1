#include "triton/sim/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace triton::sim {

Thrusters::Thrusters(const google::protobuf::RepeatedPtrField<triton::config::SimThruster>& cfg) {
  if (cfg.empty()) {
    throw std::invalid_argument("thruster: at least one thruster is required");
  }
  for (int i = 0; i < cfg.size(); ++i) {
    const auto& t = cfg.Get(i);
    Vec3 d = to_vec(t.direction_b());
    if (d.norm() < 1e-6) {
      throw std::invalid_argument("thruster[" + std::to_string(i) +
                                  "].direction_b: zero vector is not a direction");
    }
    cfg_.push_back({to_vec(t.position_b_m()), d.normalized(), t.max_thrust_n(), t.time_constant_s(),
                    t.reverse_ratio(), t.dead_band()});
  }
  setpoint_.assign(cfg_.size(), 0.0);
  force_n_.assign(cfg_.size(), 0.0);
}

bool Thrusters::set(const std::vector<double>& setpoints) {
  if (setpoints.size() != cfg_.size()) {
    return false;
  }
  for (std::size_t i = 0; i < cfg_.size(); ++i) {
    const double s = std::isfinite(setpoints[i]) ? setpoints[i] : 0.0;
    setpoint_[i] = std::clamp(s, -1.0, 1.0);
  }
  return true;
}

double Thrusters::steady_force_n(std::size_t i, double setpoint) const {
  const double s = std::clamp(setpoint, -1.0, 1.0);
  if (std::abs(s) < cfg_[i].dead_band) {
    return 0.0;
  }
  const double f = cfg_[i].max_n * s * std::abs(s);
  return s < 0 ? f * cfg_[i].reverse : f;
}

void Thrusters::step(double dt_s) {
  for (std::size_t i = 0; i < cfg_.size(); ++i) {
    const double target = steady_force_n(i, setpoint_[i]);
    const double a = 1.0 - std::exp(-dt_s / cfg_[i].tau_s);
    force_n_[i] += (target - force_n_[i]) * a;
  }
}

Vec6 Thrusters::wrench_b() const {
  Vec6 w = Vec6::Zero();
  for (std::size_t i = 0; i < cfg_.size(); ++i) {
    const Vec3 f = cfg_[i].d_b * force_n_[i];
    w.head<3>() += f;
    w.tail<3>() += cfg_[i].p_b.cross(f);
  }
  return w;
}

WaterCurrents::WaterCurrents(const triton::config::SimCurrent& current,
                             const triton::config::SimJet& jet, const Pose& T_w_p, uint64_t seed)
    : cur_(current), jet_(jet), mean_w_(to_vec(current.mean_w_mps())), rng_(seed) {
  if (jet.enabled()) {
    const Vec3 d = to_vec(jet.direction_p());
    if (d.norm() < 1e-6) {
      throw std::invalid_argument("jet.direction_p: zero vector is not a direction");
    }
    if (jet.min_level() > jet.max_level()) {
      throw std::invalid_argument("jet.min_level: " + std::to_string(jet.min_level()) +
                                  " is above jet.max_level");
    }
    jet_p_w_ = T_w_p * to_vec(jet.position_p_m());
    jet_d_w_ = T_w_p.linear() * d.normalized();
    const double area = M_PI * jet.nozzle_diameter_m() * jet.nozzle_diameter_m() / 4.0;
    // Momentum theory: T = rho A U0^2.
    jet_u0_mps_per_sqrt_level_ = std::sqrt(jet.max_thrust_n() / (jet.water_density_kgpm3() * area));
  }
}

void WaterCurrents::step(double dt_s, double t_s) {
  if (cur_.gust_sigma_mps() > 0) {
    std::normal_distribution<double> n(0.0, 1.0);
    const double a = std::exp(-dt_s / cur_.gust_tau_s());
    const double b = cur_.gust_sigma_mps() * std::sqrt(1.0 - a * a);
    for (int k = 0; k < 3; ++k) {
      if (k == 2 && !cur_.gust_vertical()) {
        continue;
      }
      gust_w_[k] = a * gust_w_[k] + b * n(rng_);
    }
  }
  if (jet_.enabled() && t_s >= next_level_change_s_) {
    std::uniform_real_distribution<double> u(jet_.min_level(), jet_.max_level());
    jet_level_ = u(rng_);
    next_level_change_s_ = t_s + jet_.level_period_s();
  }
}

Vec3 WaterCurrents::at(const Vec3& p_w) const {
  Vec3 v = mean_w_ + gust_w_;
  if (jet_.enabled() && jet_level_ > 0) {
    const Vec3 r = p_w - jet_p_w_;
    const double xa = r.dot(jet_d_w_);
    if (xa > 0) {
      const double D = jet_.nozzle_diameter_m();
      const double u0 = jet_u0_mps_per_sqrt_level_ * std::sqrt(jet_level_);
      const double uc = xa < 6.2 * D ? u0 : 6.2 * u0 * D / xa;
      const double radial = (r - xa * jet_d_w_).norm();
      const double half = 0.1 * xa + 0.5 * D;
      v += jet_d_w_ * uc * std::exp(-std::log(2.0) * (radial / half) * (radial / half));
    }
  }
  return v;
}

Pose BodyState::pose() const {
  Pose T = Pose::Identity();
  T.linear() = q_w_b.toRotationMatrix();
  T.translation() = p_w;
  return T;
}

VehicleBody::VehicleBody(const triton::config::SimVehicleModel& cfg) : m_(cfg) {}

void VehicleBody::step(double dt_s, const Vec6& tau_b, const Vec3& water_w_mps) {
  const Mat3 R = s_.q_w_b.toRotationMatrix();
  const Vec3 vr = s_.v_b - R.transpose() * water_w_mps;
  // Net weight minus buoyancy acts along +z_W at the vehicle origin.
  const Vec3 g_b = R.transpose() * Vec3(0, 0, m_.w_minus_b_n());
  // Restoring moment of the weight acting at the CG, z_bg below the CB (origin).
  const Vec3 r_g(0, 0, m_.z_bg_m());
  const Vec3 m_restore = r_g.cross(R.transpose() * Vec3(0, 0, m_.weight_n()));
  const Vec3& w = s_.w_b;
  Vec6 a;
  a[0] =
      (tau_b[0] + m_.xu() * vr.x() + m_.xuu() * std::abs(vr.x()) * vr.x() + g_b.x()) / m_.mu_kg();
  a[1] =
      (tau_b[1] + m_.yv() * vr.y() + m_.yvv() * std::abs(vr.y()) * vr.y() + g_b.y()) / m_.mv_kg();
  a[2] =
      (tau_b[2] + m_.zw() * vr.z() + m_.zww() * std::abs(vr.z()) * vr.z() + g_b.z()) / m_.mw_kg();
  a[3] = (tau_b[3] + m_.kp() * w.x() + m_restore.x()) / m_.ip_kgm2();
  a[4] = (tau_b[4] + m_.mq() * w.y() + m_restore.y()) / m_.iq_kgm2();
  a[5] = (tau_b[5] + m_.nr() * w.z() + m_.nrr() * std::abs(w.z()) * w.z()) / m_.ir_kgm2();
  acc_ = a;
  // Semi-implicit Euler: velocities first, then pose with the new velocities.
  s_.v_b += a.head<3>() * dt_s;
  s_.w_b += a.tail<3>() * dt_s;
  s_.p_w += s_.q_w_b * s_.v_b * dt_s;
  const Vec3 dth = s_.w_b * dt_s;
  const double ang = dth.norm();
  if (ang > 1e-12) {
    s_.q_w_b = s_.q_w_b * Eigen::Quaterniond(Eigen::AngleAxisd(ang, dth / ang));
  }
  s_.q_w_b.normalize();
}

}  // namespace triton::sim
