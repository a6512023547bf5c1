// A small 4-DoF plant for the controller tests: the paper's identified, decoupled model
// (eqs. 8-11: m dv/dt = d1 v + d2 |v| v (+ W-B) + tau) driven by thruster set-points through
// the thruster model F = F_max s |s| and the thrusters' geometry, with optional parameter
// mismatch and a constant disturbance force in W (a water current's drag, N).
#pragma once

#include <Eigen/Dense>
#include <cmath>

#include "triton/config.hpp"
#include "triton/config/control.pb.h"
#include "triton/control/allocation.hpp"
#include "triton/control/cascade.hpp"
#include "triton/geometry.hpp"
#include "triton_test_paths.hpp"

namespace triton::control::test {

class Plant {
 public:
  // `model` is the true vehicle; `mass_scale`/`damping_scale` scale it against the
  // controller's belief; `thrusters` is the true thruster layout.
  Plant(const triton::config::VehicleModelConfig& model, std::vector<Thruster> thrusters,
        double mass_scale = 1.0, double damping_scale = 1.0)
      : m_(model), alloc_(std::move(thrusters)), ms_(mass_scale), ds_(damping_scale) {}

  void set_state(const Eigen::Vector3d& p_w_b_m, double yaw_rad) {
    p_ = p_w_b_m;
    yaw_ = yaw_rad;
  }
  void set_twist(const Eigen::Vector4d& v) { v_ = v; }
  // Constant force in W on the vehicle (x y z), N.
  void set_disturbance_w(const Eigen::Vector3d& f_w_n) { dist_w_ = f_w_n; }
  // External body wrench [X Y Z N] (e.g. a contact), N / N m; reset every call to step.
  void set_contact_b(const Eigen::Vector4d& w) { contact_ = w; }

  // Advance by dt_s with constant set-points, in 1 ms sub-steps (semi-implicit Euler).
  void step(const Eigen::VectorXd& setpoint, double dt_s) {
    const auto& ts = alloc_.thrusters();
    Eigen::VectorXd f(static_cast<Eigen::Index>(ts.size()));
    for (std::size_t i = 0; i < ts.size(); ++i) {
      f(static_cast<Eigen::Index>(i)) = ThrusterAllocator::force_from_setpoint(
          setpoint(static_cast<Eigen::Index>(i)), ts[i].max_thrust_n);
    }
    const Eigen::Vector4d tau = alloc_.matrix() * f;
    last_thrust_ = tau;
    const int n = std::max(1, static_cast<int>(std::lround(dt_s / 1e-3)));
    const double h = dt_s / n;
    for (int k = 0; k < n; ++k) {
      const double c = std::cos(yaw_), s = std::sin(yaw_);
      const Eigen::Vector4d d(c * dist_w_.x() + s * dist_w_.y(), -s * dist_w_.x() + c * dist_w_.y(),
                              dist_w_.z(), 0.0);
      const Eigen::Vector4d t = tau + d + contact_;
      const double u = v_(0), v = v_(1), w = v_(2), r = v_(3);
      Eigen::Vector4d acc;
      acc(0) = (ds_ * (m_.xu() * u + m_.xuu() * std::abs(u) * u) + t(0)) / (ms_ * m_.mu_kg());
      acc(1) = (ds_ * (m_.yv() * v + m_.yvv() * std::abs(v) * v) + t(1)) / (ms_ * m_.mv_kg());
      acc(2) = (ds_ * (m_.zw() * w + m_.zww() * std::abs(w) * w) + m_.w_minus_b_n() + t(2)) /
               (ms_ * m_.mw_kg());
      acc(3) = (ds_ * (m_.nr() * r + m_.nrr() * std::abs(r) * r) + t(3)) / (ms_ * m_.ir_kgm2());
      v_ += h * acc;
      p_.x() += h * (c * v_(0) - s * v_(1));
      p_.y() += h * (s * v_(0) + c * v_(1));
      p_.z() += h * v_(2);
      yaw_ = triton::geometry::wrap_pi(yaw_ + h * v_(3));
    }
    t_s_ += dt_s;
  }

  VehicleState state() const {
    VehicleState s;
    s.p_w_b_m = p_;
    s.yaw_rad = yaw_;
    s.twist_b = v_;
    return s;
  }
  double t_s() const { return t_s_; }
  const Eigen::Vector4d& last_thrust() const { return last_thrust_; }

 private:
  triton::config::VehicleModelConfig m_;
  ThrusterAllocator alloc_;
  double ms_, ds_;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero();
  double yaw_ = 0.0;
  Eigen::Vector4d v_ = Eigen::Vector4d::Zero();
  Eigen::Vector3d dist_w_ = Eigen::Vector3d::Zero();
  Eigen::Vector4d contact_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d last_thrust_ = Eigen::Vector4d::Zero();
  double t_s_ = 0.0;
};

// The vehicle's control config from config/vehicle/control.pbtxt (TRITON_SOURCE_DIR).
inline triton::config::ControlConfig load_vehicle_config() {
  return triton::config::load<triton::config::ControlConfig>(triton::test::source_dir() +
                                                             "/config/vehicle/control.pbtxt");
}

}  // namespace triton::control::test
