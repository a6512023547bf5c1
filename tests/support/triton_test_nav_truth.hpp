// A small seeded truth + sensor-noise generator for the EKF tests (until the
// simulator's sensor models are used). Truth follows the filter's own model:
// white acceleration in B, attitude from a smooth heading profile, static panel.
// Noise levels: data-sheet values also used by config/vehicle/nav/ekf.pbtxt.
#pragma once

#include <cmath>
#include <deque>
#include <random>

#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"

namespace triton::nav::testing {

struct TruthParams {
  double dt_s = 0.05;          // AHRS period (20 Hz)
  int dvl_every = 4;           // DVL at 5 Hz
  int depth_every = 2;         // depth at 10 Hz
  int vision_every = 2;        // camera at 10 Hz
  double usbl_period_s = 3.0;  // vehicle USBL fix period
  double panel_usbl_period_s = 10.0;
  double usbl_delay_min_s = 2.0;  // acoustic delivery delay (paper: 2-10 s)
  double usbl_delay_max_s = 10.0;
  double accel_noise = 0.02;  // truth white acceleration, m/s^2/sqrt(Hz)
  double dvl_sigma_mps = 0.01;
  double depth_sigma_m = 0.02;
  double usbl_sigma_m = 1.0;
  double ahrs_yaw_sigma_rad = 0.0087;   // 0.5 deg heading
  double ahrs_tilt_sigma_rad = 0.0035;  // 0.2 deg roll/pitch (Xsens data sheet, as the simulator)
  double yaw_amp_rad = 0.3;             // heading profile amplitude
  double yaw_period_s = 60;
  bool vision = true;
  double vision_max_range_m = 6.0;
  double vision_half_fov_rad = 0.5;
  double outlier_prob = 0.0;  // probability a vehicle USBL fix jumps by outlier_m
  double outlier_m = 10.0;
  double outlier_after_s = 30.0;            // no outliers before (the first fixes seed the filter)
  Vec3 p0 = Vec3(-4.0, 0.0, 5.0);           // vehicle start, W
  Vec3 v0 = Vec3(0.05, 0.0, 0.0);           // start velocity, B
  Vec3 l0 = Vec3(0.0, 0.0, 5.2);            // panel origin, W
  double panel_yaw_rad = 3.14159265358979;  // x_P toward -x_W (facing the vehicle)
  // Station keeping: a critically damped pull back to p0 with this natural frequency, rad/s
  // (0 = the vehicle drifts freely with the white acceleration).
  double hold_rad_s = 0.0;
};

// Detector-like vision noise: grows with range.
inline Mat6 vision_cov(double range_m) {
  const double sl = 0.003 + 0.004 * range_m;            // lateral, m
  const double sr = 0.005 + 0.006 * range_m * range_m;  // along the optical axis, m
  const double sa = 0.01 + 0.01 * range_m;              // rotation, rad
  Vec6 d;
  d << sl * sl, sl * sl, sr * sr, sa * sa, sa * sa, sa * sa;
  return d.asDiagonal();
}

struct Tick {
  NavInputs in;
  double t_s = 0;
  State truth = State::Zero();
  int vehicle_fixes_sent = 0;
  int outliers_sent = 0;
};

class TruthGen {
 public:
  TruthGen(const TruthParams& p, uint64_t seed) : p_(p), rng_(seed) {
    x_.segment<3>(kP) = p.p0;
    x_.segment<3>(kV) = p.v0;
    x_.segment<3>(kL) = p.l0;
    x_(kA + 2) = p.panel_yaw_rad;
    Mat3 nominal;
    nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    r_b_c_ = nominal;
    t_b_c_ = Vec3(0.7, 0.0, -0.1);  // config/vehicle/nav/ekf.pbtxt, as the simulator's front camera
  }
  Mat3 r_w_b() const { return triton::geometry::rot_zyx(0, 0, yaw(t_)); }
  double yaw(double t) const {
    return p_.yaw_amp_rad * std::sin(2 * 3.14159265358979 * t / p_.yaw_period_s);
  }
  const TruthParams& params() const { return p_; }

  // Advance one AHRS period and return the measurements produced during it.
  Tick step() {
    Tick out;
    // Truth dynamics: fine Euler sub-steps of the white-acceleration model.
    const int sub = 10;
    const double h = p_.dt_s / sub;
    std::normal_distribution<double> n01(0, 1);
    for (int i = 0; i < sub; ++i) {
      const Mat3 r = triton::geometry::rot_zyx(0, 0, yaw(t_));
      x_.segment<3>(kP) += r * x_.segment<3>(kV) * h;
      if (p_.hold_rad_s > 0) {
        const double w = p_.hold_rad_s;
        const Vec3 a_b =
            -w * w * (r.transpose() * (x_.segment<3>(kP) - p_.p0)) - 2 * w * x_.segment<3>(kV);
        x_.segment<3>(kV) += a_b * h;
      }
      for (int a = 0; a < 3; ++a)
        x_(kV + a) += p_.accel_noise * std::sqrt(h) * n01(rng_);
      t_ += h;
    }
    ++k_;
    const Mat3 r = r_w_b();
    out.t_s = t_;
    out.truth = x_;
    // AHRS.
    triton::hw::AhrsAttitude a;
    a.mutable_header()->set_stamp_s(t_);
    a.set_roll_rad(p_.ahrs_tilt_sigma_rad * n01(rng_));
    a.set_pitch_rad(p_.ahrs_tilt_sigma_rad * n01(rng_));
    a.set_yaw_rad(triton::geometry::wrap_pi(yaw(t_) + p_.ahrs_yaw_sigma_rad * n01(rng_)));
    a.set_sigma_yaw_rad(p_.ahrs_yaw_sigma_rad);
    out.in.ahrs.push_back(a);
    if (k_ % p_.dvl_every == 0) {
      triton::hw::DvlVelocity d;
      d.mutable_header()->set_stamp_s(t_);
      d.set_bottom_lock(true);
      d.mutable_v_b_mps()->set_x(x_(kV) + p_.dvl_sigma_mps * n01(rng_));
      d.mutable_v_b_mps()->set_y(x_(kV + 1) + p_.dvl_sigma_mps * n01(rng_));
      d.mutable_v_b_mps()->set_z(x_(kV + 2) + p_.dvl_sigma_mps * n01(rng_));
      d.set_sigma_mps(p_.dvl_sigma_mps);
      out.in.dvl.push_back(d);
    }
    if (k_ % p_.depth_every == 0) {
      triton::hw::Depth d;
      d.mutable_header()->set_stamp_s(t_);
      d.set_depth_m(x_(kP + 2) + p_.depth_sigma_m * n01(rng_));
      d.set_sigma_m(p_.depth_sigma_m);
      out.in.depth.push_back(d);
    }
    // USBL fixes are measured now and queued with a delay; delivery keeps order.
    if (t_ + 1e-9 >= next_usbl_) {
      next_usbl_ += p_.usbl_period_s;
      triton::hw::UsblFix f = fix(triton::hw::TRANSPONDER_VEHICLE, x_.segment<3>(kP));
      std::uniform_real_distribution<double> u01(0, 1);
      if (u01(rng_) < p_.outlier_prob && t_ > p_.outlier_after_s) {
        const double ang = 2 * 3.14159265358979 * u01(rng_);
        f.mutable_p_w_m()->set_x(f.p_w_m().x() + p_.outlier_m * std::cos(ang));
        f.mutable_p_w_m()->set_y(f.p_w_m().y() + p_.outlier_m * std::sin(ang));
        ++outliers_;
        f.set_transponder_id(99);  // marks an injected outlier for the test
      }
      ++fixes_;
      queue(f);
    }
    if (t_ + 1e-9 >= next_panel_usbl_) {
      next_panel_usbl_ += p_.panel_usbl_period_s;
      queue(fix(triton::hw::TRANSPONDER_PANEL, x_.segment<3>(kL)));
    }
    while (!pending_.empty() && pending_.front().received_s() <= t_ + 1e-9) {
      out.in.usbl.push_back(pending_.front());
      pending_.pop_front();
    }
    out.vehicle_fixes_sent = fixes_;
    out.outliers_sent = outliers_;
    // Vision: panel pose in the camera, when in view.
    if (p_.vision && k_ % p_.vision_every == 0) {
      const Mat3 r_w_p = triton::geometry::rot_zyx(x_(kA), x_(kA + 1), x_(kA + 2));
      const Mat3 r_c_w = r_b_c_.transpose() * r.transpose();
      const Vec3 p_c_p =
          r_c_w * (x_.segment<3>(kL) - x_.segment<3>(kP)) - r_b_c_.transpose() * t_b_c_;
      const double range = p_c_p.norm();
      if (p_c_p.z() > 0.3 && range < p_.vision_max_range_m &&
          std::atan2(std::hypot(p_c_p.x(), p_c_p.y()), p_c_p.z()) < p_.vision_half_fov_rad) {
        VisionPanelMeasurement v;
        v.stamp_s = t_;
        v.covariance = vision_cov(range);
        Eigen::LLT<Mat6> llt(v.covariance);
        Vec6 w;
        for (int i = 0; i < 6; ++i)
          w(i) = n01(rng_);
        const Vec6 n = llt.matrixL() * w;
        v.p_c_p_m = p_c_p + n.head<3>();
        const Vec3 dth = n.tail<3>();
        const Mat3 dr = dth.norm() > 0
                            ? Eigen::AngleAxisd(dth.norm(), dth.normalized()).toRotationMatrix()
                            : Mat3::Identity();
        v.r_c_p = dr * r_c_w * r_w_p;
        out.in.vision.push_back(v);
      }
    }
    return out;
  }

 private:
  triton::hw::UsblFix fix(triton::hw::TransponderRole role, const Vec3& p) {
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> ud(p_.usbl_delay_min_s, p_.usbl_delay_max_s);
    triton::hw::UsblFix f;
    f.mutable_header()->set_stamp_s(t_);
    f.set_role(role);
    f.set_transponder_id(role == triton::hw::TRANSPONDER_VEHICLE ? 1 : 2);
    f.mutable_p_w_m()->set_x(p.x() + p_.usbl_sigma_m * n01(rng_));
    f.mutable_p_w_m()->set_y(p.y() + p_.usbl_sigma_m * n01(rng_));
    f.mutable_p_w_m()->set_z(p.z() + p_.usbl_sigma_m * n01(rng_));
    f.set_sigma_m(p_.usbl_sigma_m);
    double arrive = t_ + ud(rng_);
    arrive = std::max(arrive, last_arrival_ + 0.05);
    last_arrival_ = arrive;
    f.set_received_s(arrive);
    return f;
  }
  void queue(const triton::hw::UsblFix& f) {
    auto it = pending_.begin();
    while (it != pending_.end() && it->received_s() <= f.received_s())
      ++it;
    pending_.insert(it, f);
  }

  TruthParams p_;
  std::mt19937_64 rng_;
  State x_ = State::Zero();
  Mat3 r_b_c_;
  Vec3 t_b_c_;
  double t_ = 0;
  long k_ = 0;
  double next_usbl_ = 0.5;
  double next_panel_usbl_ = 0.7;
  double last_arrival_ = 0;
  int fixes_ = 0;
  int outliers_ = 0;
  std::deque<triton::hw::UsblFix> pending_;
};

}  // namespace triton::nav::testing
