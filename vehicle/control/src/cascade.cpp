#include "triton/control/cascade.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::control {
namespace {

const triton::config::ControlConfig& validated(const triton::config::ControlConfig& cfg) {
  try {
    triton::config::validate(cfg, "ControlConfig");
  } catch (const triton::config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  return cfg;
}

const triton::config::AxisConfig& axis_config(const triton::config::ControlConfig& cfg, int i) {
  switch (i) {
    case kX:
      return cfg.x();
    case kY:
      return cfg.y();
    case kZ:
      return cfg.z();
    default:
      return cfg.yaw();
  }
}

const char* axis_name(int i) {
  static const char* names[kAxes] = {"x", "y", "z", "yaw"};
  return names[i];
}

PidGains gains(const triton::config::PidGainsConfig& g, double out_limit) {
  PidGains p;
  p.kp = g.kp();
  p.ki = g.ki();
  p.kd = g.kd();
  p.i_limit = g.i_limit();
  p.i_zone = g.i_zone();
  p.out_limit = out_limit;
  return p;
}

triton::telemetry::AxisMode to_proto(AxisMode m) {
  switch (m) {
    case AxisMode::kPose:
      return triton::telemetry::AXIS_MODE_POSE;
    case AxisMode::kTwist:
      return triton::telemetry::AXIS_MODE_TWIST;
    case AxisMode::kWrench:
      return triton::telemetry::AXIS_MODE_WRENCH;
    case AxisMode::kOff:
      return triton::telemetry::AXIS_MODE_OFF;
  }
  return triton::telemetry::AXIS_MODE_UNSPECIFIED;
}

bool uses_twist_loop(AxisMode m) {
  return m == AxisMode::kPose || m == AxisMode::kTwist;
}

}  // namespace

const char* to_string(AxisMode m) {
  switch (m) {
    case AxisMode::kOff:
      return "off";
    case AxisMode::kPose:
      return "pose";
    case AxisMode::kTwist:
      return "twist";
    case AxisMode::kWrench:
      return "wrench";
  }
  return "?";
}

Request Request::pose_4dof(const Eigen::Vector4d& pose_w, std::string name) {
  Request r;
  r.mode = {AxisMode::kPose, AxisMode::kPose, AxisMode::kPose, AxisMode::kPose};
  r.pose = pose_w;
  r.manoeuvre = std::move(name);
  return r;
}

Request Request::approach(double z_m, double yaw_rad, double u_mps, std::string name) {
  Request r;
  r.mode = {AxisMode::kTwist, AxisMode::kTwist, AxisMode::kPose, AxisMode::kPose};
  r.pose = Eigen::Vector4d(0.0, 0.0, z_m, yaw_rad);
  r.twist = Eigen::Vector4d(u_mps, 0.0, 0.0, 0.0);
  r.manoeuvre = std::move(name);
  return r;
}

Request Request::seat(double z_m, double yaw_rad, double u_mps, double max_x_n, std::string name) {
  Request r;
  r.mode = {AxisMode::kTwist, AxisMode::kWrench, AxisMode::kPose, AxisMode::kPose};
  r.pose = Eigen::Vector4d(0.0, 0.0, z_m, yaw_rad);
  r.twist = Eigen::Vector4d(u_mps, 0.0, 0.0, 0.0);
  r.wrench_limit = Eigen::Vector4d(max_x_n, 0.0, 0.0, 0.0);
  r.manoeuvre = std::move(name);
  return r;
}

Request Request::push(double z_m, double yaw_rad, double x_n, std::string name) {
  Request r;
  r.mode = {AxisMode::kWrench, AxisMode::kWrench, AxisMode::kPose, AxisMode::kPose};
  r.pose = Eigen::Vector4d(0.0, 0.0, z_m, yaw_rad);
  r.wrench = Eigen::Vector4d(x_n, 0.0, 0.0, 0.0);
  r.manoeuvre = std::move(name);
  return r;
}

CascadeController::CascadeController(const triton::config::ControlConfig& cfg)
    : cfg_(validated(cfg)), allocator_(thrusters_from_config(cfg_)) {
  for (int i = 0; i < kAxes; ++i) {
    const auto& a = axis_config(cfg_, i);
    const auto k = static_cast<std::size_t>(i);
    max_twist_[k] = a.max_twist();
    max_wrench_[k] = a.max_wrench();
    pose_[k] = Pid(gains(a.pose(), max_twist_[k]), std::string(axis_name(i)) + ".pose");
    twist_[k] = Pid(gains(a.twist(), max_wrench_[k]), std::string(axis_name(i)) + ".twist");
  }
  const auto& pt = cfg_.pitch_trim();
  if (pt.enabled() && !allocator_.can_pitch()) {
    throw std::invalid_argument(
        "ControlConfig.pitch_trim.enabled: the thrusters cannot give a pitch moment without "
        "X Y Z N (no differential pair)");
  }
  pitch_trim_ = Pid(gains(pt.gains(), pt.max_moment_nm()), "pitch_trim");
}

void CascadeController::reset() {
  for (auto& p : pose_)
    p.reset();
  for (auto& p : twist_)
    p.reset();
  pitch_trim_.reset();
  accel_filtered_.setZero();
  started_ = false;
}

Eigen::Vector4d CascadeController::model_feedforward(const Eigen::Vector4d& v,
                                                     const Eigen::Vector4d& a) const {
  const auto& m = cfg_.model();
  Eigen::Vector4d f;
  // m dv/dt = d1 v + d2 |v| v (+ W-B) + tau  =>  tau = m a - (d1 v + d2 |v| v) (- (W-B)).
  f(kX) = m.mu_kg() * a(kX) - (m.xu() * v(kX) + m.xuu() * std::abs(v(kX)) * v(kX));
  f(kY) = m.mv_kg() * a(kY) - (m.yv() * v(kY) + m.yvv() * std::abs(v(kY)) * v(kY));
  f(kZ) =
      m.mw_kg() * a(kZ) - (m.zw() * v(kZ) + m.zww() * std::abs(v(kZ)) * v(kZ)) - m.w_minus_b_n();
  f(kYaw) = m.ir_kgm2() * a(kYaw) - (m.nr() * v(kYaw) + m.nrr() * std::abs(v(kYaw)) * v(kYaw));
  return f;
}

Output CascadeController::update(const Request& request, const VehicleState& est, double t_s) {
  Output out;
  out.mode = request.mode;
  const bool finite = std::isfinite(t_s) && est.p_w_b_m.allFinite() && std::isfinite(est.yaw_rad) &&
                      est.twist_b.allFinite();
  if (!finite) {
    reset();
    out.reset = true;
    out.allocation = allocator_.allocate(Eigen::Vector4d::Zero());
    return out;
  }

  // Timing: first update, time going backwards or a gap longer than max_gap_s resets the loops.
  double dt = 0.0;
  if (!started_ || t_s < last_t_s_ || t_s - last_t_s_ > cfg_.max_gap_s()) {
    for (auto& p : pose_)
      p.reset();
    for (auto& p : twist_)
      p.reset();
    pitch_trim_.reset();
    accel_filtered_.setZero();
    last_twist_ = est.twist_b;
    out.reset = true;
    started_ = true;
  } else {
    dt = t_s - last_t_s_;
  }
  last_t_s_ = t_s;

  // Measured acceleration (for the twist loops' derivative on the measurement), filtered.
  if (dt > 0.0) {
    const Eigen::Vector4d raw = (est.twist_b - last_twist_) / dt;
    const double tau = cfg_.derivative_filter_s();
    const double alpha = tau > 0.0 ? dt / (tau + dt) : 1.0;
    accel_filtered_ += alpha * (raw - accel_filtered_);
  }
  last_twist_ = est.twist_b;

  // Eq. 6: pose error, position part rotated into B with the vehicle's yaw, yaw wrapped.
  const double c = std::cos(est.yaw_rad);
  const double s = std::sin(est.yaw_rad);
  const Eigen::Vector3d e_w = request.pose.head<3>() - est.p_w_b_m;
  const double e_yaw = triton::geometry::wrap_pi(request.pose(kYaw) - est.yaw_rad);
  Eigen::Vector4d e_b(c * e_w.x() + s * e_w.y(), -s * e_w.x() + c * e_w.y(), e_w.z(), e_yaw);
  Eigen::Vector4d e_world(e_w.x(), e_w.y(), e_w.z(), e_yaw);
  // Measured rate of each pose coordinate: body velocity (x y in B), w (small roll and pitch), r.
  const Eigen::Vector4d pose_rate = est.twist_b;

  Eigen::Vector4d twist_req = Eigen::Vector4d::Zero();
  Eigen::Vector4d wrench = Eigen::Vector4d::Zero();
  std::array<double, kAxes> twist_integral_before{};
  for (int i = 0; i < kAxes; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const AxisMode mode = request.mode[k];
    if (mode != last_mode_[k]) {
      if (mode == AxisMode::kPose)
        pose_[k].reset();
      if (!uses_twist_loop(last_mode_[k]))
        twist_[k].reset();
    }
    if (mode == AxisMode::kPose) {
      out.pose_error_b(i) = e_b(i);
      out.pose_error_w(i) = e_world(i);
      twist_req(i) = pose_[k].update(e_b(i), pose_rate(i), dt);
    } else if (mode == AxisMode::kTwist) {
      const double v = request.twist(i);
      twist_req(i) = std::isfinite(v) ? std::clamp(v, -max_twist_[k], max_twist_[k]) : 0.0;
    }
  }
  // Rate of the twist request (inertia feed-forward), filtered like the measured rates. An
  // axis whose mode just changed starts from its present request (no kick from the switch).
  for (int i = 0; i < kAxes; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (out.reset || request.mode[k] != last_mode_[k]) {
      last_twist_req_(i) = twist_req(i);
      ref_accel_filtered_(i) = 0.0;
    }
  }
  if (dt > 0.0) {
    const Eigen::Vector4d raw = (twist_req - last_twist_req_) / dt;
    const double tau = cfg_.derivative_filter_s();
    const double alpha = tau > 0.0 ? dt / (tau + dt) : 1.0;
    ref_accel_filtered_ += alpha * (raw - ref_accel_filtered_);
  }
  last_twist_req_ = twist_req;
  const Eigen::Vector4d ref_accel =
      cfg_.acceleration_feedforward() ? ref_accel_filtered_ : Eigen::Vector4d::Zero();
  const Eigen::Vector4d ff =
      cfg_.feedforward() ? model_feedforward(twist_req, ref_accel) : Eigen::Vector4d::Zero();
  for (int i = 0; i < kAxes; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const AxisMode mode = request.mode[k];
    twist_integral_before[k] = twist_[k].integral();
    if (uses_twist_loop(mode)) {
      out.feedforward(i) = ff(i);
      wrench(i) = twist_[k].update(twist_req(i) - est.twist_b(i), accel_filtered_(i), dt, ff(i),
                                   request.wrench_limit(i));
    } else if (mode == AxisMode::kWrench) {
      const double w = request.wrench(i);
      const double lr = request.wrench_limit(i);
      const double lim =
          lr > 0.0 && std::isfinite(lr) ? std::min(lr, max_wrench_[k]) : max_wrench_[k];
      wrench(i) = std::isfinite(w) ? std::clamp(w, -lim, lim) : 0.0;
    }
    last_mode_[k] = mode;
  }

  if (cfg_.pitch_trim().enabled()) {
    // Set-point 0: error = -pitch, derivative on the measured pitch rate. Seated, the
    // learnt moment is kept as it is.
    const bool pitch_ok = std::isfinite(est.pitch_rad) && std::isfinite(est.pitch_rate_radps);
    if (request.hold_pitch_trim || !pitch_ok)
      out.pitch_trim_nm = pitch_trim_.integral();
    else
      out.pitch_trim_nm = pitch_trim_.update(-est.pitch_rad, est.pitch_rate_radps, dt);
    out.allocation = allocator_.allocate(wrench, out.pitch_trim_nm);
  } else {
    out.allocation = allocator_.allocate(wrench);
  }
  if (out.allocation.saturated) {
    // Anti-windup through the allocation: a twist loop whose integral pushed further in the
    // direction of its (scaled-down) wrench keeps its previous integral.
    for (int i = 0; i < kAxes; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double grew = twist_[k].integral() - twist_integral_before[k];
      if (grew * wrench(i) > 0.0) {
        twist_[k].set_integral(twist_integral_before[k]);
      }
    }
  }
  out.valid = true;
  out.twist_request = twist_req;
  out.wrench_request = wrench;
  return out;
}

void to_status(const Output& out, const std::string& manoeuvre, double t_s,
               triton::telemetry::ControlStatus* status) {
  status->Clear();
  status->mutable_header()->set_stamp_s(t_s);
  status->mutable_header()->set_frame_id("B");
  for (int i = 0; i < kAxes; ++i) {
    status->add_axis_modes(to_proto(out.mode[static_cast<std::size_t>(i)]));
    status->add_pose_error(out.pose_error_w(i));
    status->add_twist_request(out.twist_request(i));
    status->add_wrench_request(out.wrench_request(i));
  }
  for (Eigen::Index i = 0; i < out.allocation.setpoint.size(); ++i) {
    status->add_thruster_setpoints(out.allocation.setpoint(i));
  }
  status->set_saturated(out.allocation.saturated);
  status->set_pitch_trim_nm(out.pitch_trim_nm);
  status->set_manoeuvre(manoeuvre);
}

}  // namespace triton::control

namespace triton::control {

void to_setpoints(const Output& out, double t_s, triton::hw::ThrusterSetpoints* msg) {
  msg->Clear();
  msg->mutable_header()->set_stamp_s(t_s);
  for (Eigen::Index i = 0; i < out.allocation.setpoint.size(); ++i) {
    msg->add_setpoint(out.allocation.setpoint(i));
  }
}

VehicleState vehicle_state_from(const triton::telemetry::NavState& nav, double yaw_rate_radps,
                                double pitch_rate_radps) {
  VehicleState s;
  s.pitch_rad = nav.pitch_rad();
  s.pitch_rate_radps = pitch_rate_radps;
  s.p_w_b_m = Eigen::Vector3d(nav.p_w_b_m().x(), nav.p_w_b_m().y(), nav.p_w_b_m().z());
  s.yaw_rad = nav.yaw_rad();
  s.twist_b =
      Eigen::Vector4d(nav.v_b_mps().x(), nav.v_b_mps().y(), nav.v_b_mps().z(), yaw_rate_radps);
  return s;
}

}  // namespace triton::control
