#include "triton/nav/ekf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "triton/geometry.hpp"

namespace triton::nav {

namespace {

// d(rpy) = E^-1 * omega_w for ZYX Euler angles (omega_w: small rotation in W).
Mat3 euler_rate_inverse(const Vec3& rpy) {
  const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
  const double cy = std::cos(rpy.z()), sy = std::sin(rpy.z());
  Mat3 e;
  e << cy * cp, -sy, 0, sy * cp, cy, 0, -sp, 0, 1;
  return e.inverse();
}

bool finite(const Vec3& v) {
  return v.allFinite();
}

void require(bool ok, const char* field, double value, const char* why) {
  if (!ok) {
    std::ostringstream os;
    os << "NavConfig field '" << field << "': value " << value << " " << why;
    throw std::invalid_argument(os.str());
  }
}

Vec3 to_eigen(const triton::common::Vector3& v) {
  return Vec3(v.x(), v.y(), v.z());
}
void set_vec(triton::common::Vector3* out, const Vec3& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

}  // namespace

const char* sensor_name(Sensor s) {
  switch (s) {
    case kDvl:
      return "dvl";
    case kDepth:
      return "depth";
    case kUsblVehicle:
      return "usbl_vehicle";
    case kUsblPanel:
      return "usbl_panel";
    case kVisionPanel:
      return "vision_panel";
    case kAhrs:
      return "ahrs";
    default:
      return "?";
  }
}

const char* status_name(UpdateStatus s) {
  switch (s) {
    case UpdateStatus::kAccepted:
      return "accepted";
    case UpdateStatus::kRejectedGate:
      return "rejected_gate";
    case UpdateStatus::kStale:
      return "stale";
    case UpdateStatus::kInvalid:
      return "invalid";
    case UpdateStatus::kOutOfOrder:
      return "out_of_order";
    case UpdateStatus::kNotInitialised:
      return "not_initialised";
    case UpdateStatus::kInitialised:
      return "initialised";
    case UpdateStatus::kReseeded:
      return "reseeded";
    case UpdateStatus::kFuture:
      return "future";
    case UpdateStatus::kRepeated:
      return "repeated";
  }
  return "?";
}

Ekf::Ekf(const triton::config::NavConfig& config) : cfg_(config) {
  require(cfg_.history_s() > 0, "history_s", cfg_.history_s(), "must be > 0 s");
  require(cfg_.accel_noise() > 0, "accel_noise", cfg_.accel_noise(), "must be > 0");
  require(cfg_.max_lag_s() >= 0, "max_lag_s", cfg_.max_lag_s(), "must be >= 0 s");
  require(cfg_.max_future_s() >= 0, "max_future_s", cfg_.max_future_s(), "must be >= 0 s");
  require(cfg_.panel_pos_noise() >= 0, "panel_pos_noise", cfg_.panel_pos_noise(), "must be >= 0");
  require(cfg_.panel_ang_noise() >= 0, "panel_ang_noise", cfg_.panel_ang_noise(), "must be >= 0");
  const auto& g = cfg_.gate();
  require(g.dvl() > 0, "gate.dvl", g.dvl(), "must be > 0");
  require(g.depth() > 0, "gate.depth", g.depth(), "must be > 0");
  require(g.usbl_vehicle() > 0, "gate.usbl_vehicle", g.usbl_vehicle(), "must be > 0");
  require(g.usbl_panel() > 0, "gate.usbl_panel", g.usbl_panel(), "must be > 0");
  require(g.vision_panel() > 0, "gate.vision_panel", g.vision_panel(), "must be > 0");
  require(cfg_.default_dvl_sigma_mps() > 0, "default_dvl_sigma_mps", cfg_.default_dvl_sigma_mps(),
          "must be > 0");
  require(cfg_.default_depth_sigma_m() > 0, "default_depth_sigma_m", cfg_.default_depth_sigma_m(),
          "must be > 0");
  require(cfg_.default_usbl_sigma_m() > 0, "default_usbl_sigma_m", cfg_.default_usbl_sigma_m(),
          "must be > 0");
  require(cfg_.init_velocity_sigma_mps() > 0, "init_velocity_sigma_mps",
          cfg_.init_velocity_sigma_mps(), "must be > 0");
  require(cfg_.init_panel_tilt_sigma_rad() > 0, "init_panel_tilt_sigma_rad",
          cfg_.init_panel_tilt_sigma_rad(), "must be > 0");
  require(cfg_.panel_yaw_prior_sigma_rad() > 0, "panel_yaw_prior_sigma_rad",
          cfg_.panel_yaw_prior_sigma_rad(), "must be > 0");
  require(cfg_.init_position_sigma_m() > 0, "init_position_sigma_m", cfg_.init_position_sigma_m(),
          "must be > 0");
  // Nominal forward camera: z_C = x_B, x_C = y_B, y_C = z_B.
  Mat3 nominal;
  nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const auto& cam = cfg_.camera();
  r_b_c_ = nominal * triton::geometry::rot_zyx(cam.roll_rad(), cam.pitch_rad(), cam.yaw_rad());
  t_b_c_ = Vec3(cam.x_m(), cam.y_m(), cam.z_m());
  const auto& al = cfg_.sensor_alignment();
  require(std::abs(al.dvl_yaw_rad()) <= 0.2, "sensor_alignment.dvl_yaw_rad", al.dvl_yaw_rad(),
          "must be within +-0.2 rad");
  require(std::abs(al.ahrs_heading_offset_rad()) <= 0.2, "sensor_alignment.ahrs_heading_offset_rad",
          al.ahrs_heading_offset_rad(), "must be within +-0.2 rad");
  dvl_yaw_rad_ = al.dvl_yaw_rad();
  ahrs_offset_rad_ = al.ahrs_heading_offset_rad();
  r_dvl_b_ = Eigen::AngleAxisd(-dvl_yaw_rad_, Vec3::UnitZ()).toRotationMatrix();
  if (cfg_.has_panel_position_prior()) {
    const auto& pp = cfg_.panel_position_prior();
    if (!pp.has_x_m() || !pp.has_y_m() || !pp.has_z_m())
      throw std::invalid_argument(
          "NavConfig field 'panel_position_prior': x_m, y_m and z_m must all be set");
    require(pp.sigma_m() > 0, "panel_position_prior.sigma_m", pp.sigma_m(), "must be > 0 m");
  }
  require(cfg_.init_confirm_fixes() >= 1, "init_confirm_fixes", cfg_.init_confirm_fixes(),
          "must be >= 1");
  require(cfg_.init_confirm_window() + 1 >= cfg_.init_confirm_fixes(), "init_confirm_window",
          cfg_.init_confirm_window(), "must be >= init_confirm_fixes - 1");
  require(cfg_.init_fix_max_age_s() > 0, "init_fix_max_age_s", cfg_.init_fix_max_age_s(),
          "must be > 0 s");
  require(cfg_.init_fix_gate_sigma() > 0, "init_fix_gate_sigma", cfg_.init_fix_gate_sigma(),
          "must be > 0");
  if (cfg_.has_panel_yaw_prior_rad()) {
    heading_prior_rad_ = cfg_.panel_yaw_prior_rad();
    heading_prior_sigma_rad_ = cfg_.panel_yaw_prior_sigma_rad();
  }
  for (int s = 0; s < kNumSensors; ++s) {
    counters_[s].set_sensor(sensor_name(static_cast<Sensor>(s)));
    last_stamp_[s] = -std::numeric_limits<double>::infinity();
  }
}

double Ekf::gate_for(Sensor s) const {
  const auto& g = cfg_.gate();
  switch (s) {
    case kDvl:
      return g.dvl();
    case kDepth:
      return g.depth();
    case kUsblVehicle:
      return g.usbl_vehicle();
    case kUsblPanel:
      return g.usbl_panel();
    case kVisionPanel:
      return g.vision_panel();
    default:
      return std::numeric_limits<double>::infinity();
  }
}

void Ekf::record(Sensor s, UpdateStatus st) {
  auto& c = counters_[s];
  switch (st) {
    case UpdateStatus::kAccepted:
    case UpdateStatus::kInitialised:
      c.set_accepted(c.accepted() + 1);
      break;
    case UpdateStatus::kRejectedGate:
      c.set_rejected_gate(c.rejected_gate() + 1);
      break;
    case UpdateStatus::kStale:
      c.set_stale(c.stale() + 1);
      break;
    case UpdateStatus::kInvalid:
      c.set_invalid(c.invalid() + 1);
      break;
    case UpdateStatus::kOutOfOrder:
      c.set_out_of_order(c.out_of_order() + 1);
      break;
    case UpdateStatus::kReseeded:
      c.set_rejected_gate(c.rejected_gate() + 1);
      c.set_reseeded(c.reseeded() + 1);
      break;
    case UpdateStatus::kFuture:
      c.set_future(c.future() + 1);
      break;
    case UpdateStatus::kRepeated:
      c.set_repeated(c.repeated() + 1);
      break;
    case UpdateStatus::kNotInitialised:
      break;
  }
}

void Ekf::predict_to(double t_s) {
  if (!std::isfinite(t_s) || t_s <= t_s_)
    return;
  const double dt = t_s - t_s_;
  t_s_ = t_s;
  if (!initialised_)
    return;
  const Mat3& r = r_w_b_;
  // x: p += R v dt; v, panel constant.
  x_.segment<3>(kP) += r * x_.segment<3>(kV) * dt;
  // P = F P F^T + Q with F = I + [R dt] in the (p, v) block, done blockwise.
  const Mat3 rdt = r * dt;
  Cov& p = p_;
  // Rows of p for position: P_p. += R dt * P_v.
  p.block<3, kN>(kP, 0) += rdt * p.block<3, kN>(kV, 0);
  p.block<kN, 3>(0, kP) += p.block<kN, 3>(0, kV) * rdt.transpose();
  const double q = cfg_.accel_noise() * cfg_.accel_noise();
  Mat3 qpp = Mat3::Identity() * (q * dt * dt * dt / 3.0);
  // AHRS heading noise turns into a horizontal position random walk.
  const Vec3 v_w = r * x_.segment<3>(kV);
  const double s_h = ahrs_sigma_yaw_rad_ * v_w.head<2>().norm() * dt;
  const double s_t = cfg_.ahrs_tilt_sigma_rad() * v_w.norm() * dt;
  qpp(0, 0) += s_h * s_h + s_t * s_t;
  qpp(1, 1) += s_h * s_h + s_t * s_t;
  qpp(2, 2) += s_t * s_t;
  const Mat3 qpv = r * (q * dt * dt / 2.0);
  if (cfg_.position_noise() > 0)
    qpp += Mat3::Identity() * (cfg_.position_noise() * cfg_.position_noise() * dt);
  p.block<3, 3>(kP, kP) += qpp;
  p.block<3, 3>(kP, kV) += qpv;
  p.block<3, 3>(kV, kP) += qpv.transpose();
  p.block<3, 3>(kV, kV) += Mat3::Identity() * (q * dt);
  if (cfg_.panel_pos_noise() > 0)
    p.block<3, 3>(kL, kL) +=
        Mat3::Identity() * (cfg_.panel_pos_noise() * cfg_.panel_pos_noise() * dt);
  if (cfg_.panel_ang_noise() > 0)
    p.block<3, 3>(kA, kA) +=
        Mat3::Identity() * (cfg_.panel_ang_noise() * cfg_.panel_ang_noise() * dt);
}

template <int M>
UpdateStatus Ekf::linear_update(const Eigen::Matrix<double, M, 1>& y,
                                const Eigen::Matrix<double, M, kN>& h,
                                const Eigen::Matrix<double, M, M>& r, double gate, Sensor s,
                                Event& e, bool replay) {
  using MatM = Eigen::Matrix<double, M, M>;
  const Eigen::Matrix<double, kN, M> pht = p_ * h.transpose();
  const MatM sm = h * pht + r;
  const Eigen::LLT<MatM> llt(sm);
  if (llt.info() != Eigen::Success)
    return UpdateStatus::kInvalid;
  const double nis = y.dot(llt.solve(y));
  bool accept;
  if (replay) {
    accept = e.accepted;
  } else {
    accept = std::isfinite(nis) && nis <= gate;
    e.accepted = accept;
    counters_[s].set_last_nis(nis);
  }
  if (!accept)
    return UpdateStatus::kRejectedGate;
  // K = P H^T S^-1.
  const Eigen::Matrix<double, kN, M> k = llt.solve(pht.transpose()).transpose();
  x_ += k * y;
  // P -= K S K^T (= K H P): optimal gain, so equal to the Joseph form, at a
  // fraction of its cost; symmetrised against round-off.
  p_.noalias() -= k * pht.transpose();
  p_ = 0.5 * (p_ + p_.transpose());
  x_(kA + 0) = triton::geometry::wrap_pi(x_(kA + 0));
  x_(kA + 1) = triton::geometry::wrap_pi(x_(kA + 1));
  x_(kA + 2) = triton::geometry::wrap_pi(x_(kA + 2));
  return UpdateStatus::kAccepted;
}

UpdateStatus Ekf::apply(Event& e, bool replay) {
  predict_to(e.stamp_s);
  switch (e.kind) {
    case Kind::kAhrs:
      r_w_b_ = e.rot;
      ahrs_sigma_yaw_rad_ = e.z(0);
      have_attitude_ = true;
      return UpdateStatus::kAccepted;
    case Kind::kDvl: {
      Eigen::Matrix<double, 3, kN> h = Eigen::Matrix<double, 3, kN>::Zero();
      h.block<3, 3>(0, kV).setIdentity();
      const Vec3 y = e.z.head<3>() - x_.segment<3>(kV);
      return linear_update<3>(y, h, e.r.topLeftCorner<3, 3>(), gate_for(kDvl), kDvl, e, replay);
    }
    case Kind::kDepth: {
      Eigen::Matrix<double, 1, kN> h = Eigen::Matrix<double, 1, kN>::Zero();
      h(0, kP + 2) = 1;
      Eigen::Matrix<double, 1, 1> y;
      y(0) = e.z(0) - x_(kP + 2);
      return linear_update<1>(y, h, e.r.topLeftCorner<1, 1>(), gate_for(kDepth), kDepth, e, replay);
    }
    case Kind::kUsblVehicle:
    case Kind::kUsblPanel: {
      const bool veh = e.kind == Kind::kUsblVehicle;
      const int idx = veh ? kP : kL;
      Eigen::Matrix<double, 3, kN> h = Eigen::Matrix<double, 3, kN>::Zero();
      h.block<3, 3>(0, idx).setIdentity();
      const Vec3 y = e.z.head<3>() - x_.segment<3>(idx);
      const Sensor s = veh ? kUsblVehicle : kUsblPanel;
      return linear_update<3>(y, h, e.r.topLeftCorner<3, 3>(), gate_for(s), s, e, replay);
    }
    case Kind::kVision: {
      // Position: p_c_p = R_c_w (l - p) - R_c_b t_b_c   (linear in p and l).
      const Mat3 r_c_w = r_b_c_.transpose() * r_w_b_.transpose();
      const Mat3 r_w_c = r_c_w.transpose();
      Eigen::Matrix<double, 6, kN> h = Eigen::Matrix<double, 6, kN>::Zero();
      h.block<3, 3>(0, kP) = -r_c_w;
      h.block<3, 3>(0, kL) = r_c_w;
      // Orientation: the measured R_c_p is taken to W with the AHRS attitude,
      // R_w_p = R_w_b R_b_c R_c_p, and compared with [lphi ltheta lpsi].
      h.block<3, 3>(3, kA).setIdentity();
      const Vec3 zp = e.z.head<3>();
      const Vec3 pred_p =
          r_c_w * (x_.segment<3>(kL) - x_.segment<3>(kP)) - r_b_c_.transpose() * t_b_c_;
      const Vec3 rpy_meas = triton::geometry::rpy_zyx(r_w_c * e.rot);
      Vec6 y;
      y.head<3>() = zp - pred_p;
      for (int i = 0; i < 3; ++i)
        y(3 + i) = triton::geometry::wrap_pi(rpy_meas(i) - x_(kA + i));
      // Measurement noise: detector covariance (in C) mapped to Euler angles
      // in W, plus the AHRS heading error acting on both parts.
      Mat6 t = Mat6::Zero();
      t.topLeftCorner<3, 3>().setIdentity();
      const Mat3 einv = euler_rate_inverse(rpy_meas);
      t.bottomRightCorner<3, 3>() = einv * r_w_c;
      Mat6 r = t * e.r * t.transpose();
      const double sy2 = ahrs_sigma_yaw_rad_ * ahrs_sigma_yaw_rad_;
      const double st2 = cfg_.ahrs_tilt_sigma_rad() * cfg_.ahrs_tilt_sigma_rad();
      if (sy2 > 0 || st2 > 0) {
        // AHRS error as a small rotation of B expressed in W.
        Mat3 s_ahrs = Mat3::Zero();
        s_ahrs(0, 0) = st2;
        s_ahrs(1, 1) = st2;
        s_ahrs(2, 2) = sy2;
        const Vec3 d_w = x_.segment<3>(kL) - x_.segment<3>(kP);
        const Mat3 j = r_c_w * triton::geometry::skew(d_w);
        r.topLeftCorner<3, 3>() += j * s_ahrs * j.transpose();
        r.bottomRightCorner<3, 3>() += einv * s_ahrs * einv.transpose();
      }
      UpdateStatus st = linear_update<6>(y, h, r, gate_for(kVisionPanel), kVisionPanel, e, replay);
      if (replay) {
        if (e.reseed) {
          reseed_panel(e, r);
          st = UpdateStatus::kReseeded;
        }
        return st;
      }
      if (st != UpdateStatus::kRejectedGate) {
        rejected_run_.clear();
        return st;
      }
      if (cfg_.vision_reseed_count() == 0)
        return st;
      rejected_run_.push_back(panel_from_detection(x_.segment<3>(kP), zp));
      if (rejected_run_.size() < cfg_.vision_reseed_count())
        return st;
      Vec3 mean = Vec3::Zero();
      for (const Vec3& l : rejected_run_)
        mean += l / static_cast<double>(rejected_run_.size());
      double spread = 0;
      for (const Vec3& l : rejected_run_)
        spread = std::max(spread, (l - mean).norm());
      if (spread > cfg_.vision_reseed_spread_m()) {
        rejected_run_.erase(rejected_run_.begin());  // a sliding window of the latest
        return st;
      }
      rejected_run_.clear();
      e.reseed = true;
      reseed_panel(e, r);
      return UpdateStatus::kReseeded;
    }
    case Kind::kHeading: {
      Eigen::Matrix<double, 1, kN> h = Eigen::Matrix<double, 1, kN>::Zero();
      h(0, kA + 2) = 1;
      Eigen::Matrix<double, 1, 1> y;
      y(0) = triton::geometry::wrap_pi(e.z(0) - x_(kA + 2));
      e.accepted = true;
      return linear_update<1>(y, h, e.r.topLeftCorner<1, 1>(),
                              std::numeric_limits<double>::infinity(), kNumSensors, e, true);
    }
  }
  return UpdateStatus::kInvalid;
}

void Ekf::prune_history() {
  const double keep_from = t_s_ - cfg_.history_s();
  // Keep one entry at or before keep_from so a fix exactly history_s old can roll back.
  while (history_.size() > 1 && history_[1].before.t_s < keep_from)
    history_.pop_front();
}

UpdateStatus Ekf::offer(Event e, Sensor s) {
  if (!e.z.allFinite() || !e.r.allFinite() || !std::isfinite(e.stamp_s)) {
    record(s, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  if (e.stamp_s > horizon_s_) {
    record(s, UpdateStatus::kFuture);
    return UpdateStatus::kFuture;
  }
  if (e.stamp_s <= last_stamp_[s]) {
    record(s, UpdateStatus::kOutOfOrder);
    return UpdateStatus::kOutOfOrder;
  }
  if (e.stamp_s < t_s_ - cfg_.max_lag_s()) {
    record(s, UpdateStatus::kStale);
    return UpdateStatus::kStale;
  }
  last_stamp_[s] = e.stamp_s;
  e.stamp_s = std::max(e.stamp_s, t_s_);
  if (!initialised_) {
    if (e.kind == Kind::kAhrs) {
      apply(e, false);
      record(s, UpdateStatus::kAccepted);
      if (try_initialise())
        return UpdateStatus::kInitialised;
      return UpdateStatus::kAccepted;
    }
    if (e.kind == Kind::kDvl) {
      last_dvl_v_b_ = e.z.head<3>();
      const Vec3 v_w = r_w_b_ * e.z.head<3>();
      Vec3 d_w = Vec3::Zero();
      if (!init_track_.empty()) {
        const TrackPoint& last = init_track_.back();
        d_w = last.d_w_m + 0.5 * (last.v_w_mps + v_w) * (e.stamp_s - last.stamp_s);
      }
      init_track_.push_back({e.stamp_s, d_w, v_w});
      while (init_track_.front().stamp_s < e.stamp_s - cfg_.init_fix_max_age_s())
        init_track_.pop_front();
    }
    if (e.kind == Kind::kDepth) {
      init_depths_.push_back({e.stamp_s, e.z(0), std::sqrt(e.r(0, 0))});
      while (init_depths_.front().stamp_s < e.stamp_s - cfg_.init_fix_max_age_s())
        init_depths_.pop_front();
    }
    predict_to(e.stamp_s);
    return UpdateStatus::kNotInitialised;
  }
  HistoryEntry entry{Snapshot{t_s_, x_, p_, r_w_b_}, e};
  const UpdateStatus st = apply(entry.event, false);
  entry.event.stamp_s = std::max(entry.event.stamp_s, entry.before.t_s);
  record(s, st);
  history_.push_back(entry);
  prune_history();
  return st;
}

UpdateStatus Ekf::add_ahrs(const triton::hw::AhrsAttitude& m) {
  Event e;
  e.kind = Kind::kAhrs;
  e.stamp_s = m.header().stamp_s();
  const double sy = m.sigma_yaw_rad();
  e.z(0) = std::isfinite(sy) && sy > 0 ? sy : 0.0;
  if (!std::isfinite(m.roll_rad()) || !std::isfinite(m.pitch_rad()) ||
      !std::isfinite(m.yaw_rad())) {
    record(kAhrs, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  // The calibrated heading offset (reported - true heading of B) comes off the heading.
  e.rot = triton::geometry::rot_zyx(m.roll_rad(), m.pitch_rad(), m.yaw_rad() - ahrs_offset_rad_);
  return offer(e, kAhrs);
}

UpdateStatus Ekf::add_dvl(const triton::hw::DvlVelocity& m) {
  if (!m.bottom_lock()) {
    record(kDvl, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  Event e;
  e.kind = Kind::kDvl;
  e.stamp_s = m.header().stamp_s();
  e.z.head<3>() = to_eigen(m.v_b_mps());
  // A DVL misaligned by dvl_yaw about z_B reports Rz(dvl_yaw) v_b: turned back into B.
  if (dvl_yaw_rad_ != 0)
    e.z.head<3>() = r_dvl_b_ * e.z.head<3>().eval();
  const double s = m.sigma_mps() > 0 ? m.sigma_mps() : cfg_.default_dvl_sigma_mps();
  e.r.topLeftCorner<3, 3>() = Mat3::Identity() * (s * s);
  if (!(std::abs(e.z(0)) < 20 && std::abs(e.z(1)) < 20 && std::abs(e.z(2)) < 20)) {
    record(kDvl, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  return offer(e, kDvl);
}

UpdateStatus Ekf::add_depth(const triton::hw::Depth& m) {
  Event e;
  e.kind = Kind::kDepth;
  e.stamp_s = m.header().stamp_s();
  e.z(0) = m.depth_m();
  const double s = m.sigma_m() > 0 ? m.sigma_m() : cfg_.default_depth_sigma_m();
  e.r(0, 0) = s * s;
  if (!(e.z(0) > -50 && e.z(0) < 12000)) {
    record(kDepth, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  return offer(e, kDepth);
}

UpdateStatus Ekf::add_vision(const VisionPanelMeasurement& m) {
  Event e;
  e.kind = Kind::kVision;
  e.stamp_s = m.stamp_s;
  e.z.head<3>() = m.p_c_p_m;
  e.rot = m.r_c_p;
  e.r = m.covariance;
  if (!m.r_c_p.allFinite() || !m.p_c_p_m.allFinite() || m.p_c_p_m.z() <= 0 ||
      !m.covariance.allFinite() ||
      (m.r_c_p.transpose() * m.r_c_p - Mat3::Identity()).norm() > 1e-3) {
    record(kVisionPanel, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  if (!initialised_ && cfg_.init_mode() == triton::config::NavConfig::INIT_TANK) {
    const UpdateStatus st = offer(e, kVisionPanel);
    if (st != UpdateStatus::kNotInitialised)
      return st;
    if (!have_attitude_)
      return st;
    // Tank initialisation: vehicle at the configured origin, panel from this detection.
    const Vec3 p0(cfg_.init_x_m(), cfg_.init_y_m(), cfg_.init_z_m());
    const Mat3 r_w_c = r_w_b_ * r_b_c_;
    x_.setZero();
    p_.setZero();
    x_.segment<3>(kP) = p0;
    if (last_dvl_v_b_)
      x_.segment<3>(kV) = *last_dvl_v_b_;
    x_.segment<3>(kL) = panel_from_detection(p0, m.p_c_p_m);
    const Vec3 rpy = triton::geometry::rpy_zyx(r_w_c * m.r_c_p);
    x_.segment<3>(kA) = rpy;
    const double s0 = cfg_.init_position_sigma_m() * cfg_.init_position_sigma_m();
    p_.block<3, 3>(kP, kP) = Mat3::Identity() * s0;
    p_.block<3, 3>(kV, kV) =
        Mat3::Identity() * (cfg_.init_velocity_sigma_mps() * cfg_.init_velocity_sigma_mps());
    p_.block<3, 3>(kL, kL) =
        Mat3::Identity() * s0 + r_w_c * m.covariance.topLeftCorner<3, 3>() * r_w_c.transpose();
    p_.block<3, 3>(kL, kP) = Mat3::Identity() * s0;
    p_.block<3, 3>(kP, kL) = Mat3::Identity() * s0;
    const Mat3 ta = euler_rate_inverse(rpy) * r_w_c;
    Mat3 pa = ta * m.covariance.bottomRightCorner<3, 3>() * ta.transpose();
    pa(2, 2) += ahrs_sigma_yaw_rad_ * ahrs_sigma_yaw_rad_;
    p_.block<3, 3>(kA, kA) = pa;
    initialised_ = true;
    rejected_run_.clear();
    record(kVisionPanel, UpdateStatus::kInitialised);
    return UpdateStatus::kInitialised;
  }
  return offer(e, kVisionPanel);
}

Vec3 Ekf::panel_from_detection(const Vec3& p_w_b, const Vec3& p_c_p) const {
  return p_w_b + r_w_b_ * t_b_c_ + r_w_b_ * r_b_c_ * p_c_p;
}

void Ekf::reseed_panel(const Event& e, const Mat6& r_w) {
  const Mat3 r_w_c = r_w_b_ * r_b_c_;
  // l = p + R_w_b t_b_c + R_w_c p_c_p: the panel's rows take the vehicle position's.
  x_.segment<3>(kL) = panel_from_detection(x_.segment<3>(kP), e.z.head<3>());
  const Vec3 rpy = triton::geometry::rpy_zyx(r_w_c * e.rot);
  x_(kA + 0) = 0;  // level, as at initialisation
  x_(kA + 1) = 0;
  x_(kA + 2) = rpy(2);
  p_.block<3, kN>(kL, 0) = p_.block<3, kN>(kP, 0);
  p_.block<kN, 3>(0, kL) = p_.block<kN, 3>(0, kP);
  p_.block<3, 3>(kL, kL) =
      p_.block<3, 3>(kP, kP) + r_w_c * r_w.topLeftCorner<3, 3>() * r_w_c.transpose();
  p_.block<3, kN>(kA, 0).setZero();
  p_.block<kN, 3>(0, kA).setZero();
  const double st = cfg_.init_panel_tilt_sigma_rad();
  p_(kA + 0, kA + 0) = st * st;
  p_(kA + 1, kA + 1) = st * st;
  p_(kA + 2, kA + 2) = r_w(5, 5);
  p_ = 0.5 * (p_ + p_.transpose());
}

bool Ekf::try_initialise() {
  if (initialised_ || cfg_.init_mode() != triton::config::NavConfig::INIT_USBL)
    return false;
  if (!init_vehicle_fix_ || !init_panel_fix_ || !heading_prior_rad_ || !have_attitude_)
    return false;
  const auto& fv = *init_vehicle_fix_;
  const auto& fp = *init_panel_fix_;
  const double age = std::max(0.0, t_s_ - fv.header().stamp_s());
  const Vec3 v = last_dvl_v_b_ ? *last_dvl_v_b_ : Vec3::Zero();
  x_.setZero();
  p_.setZero();
  // The fix moved on to now along the dead-reckoned track (none without a DVL sample).
  x_.segment<3>(kP) = to_eigen(fv.p_w_m()) + track_at(t_s_) - track_at(fv.header().stamp_s());
  x_.segment<3>(kV) = v;
  x_.segment<3>(kL) = to_eigen(fp.p_w_m());
  x_(kA + 2) = triton::geometry::wrap_pi(*heading_prior_rad_);
  const double sv = fix_sigma(fv);
  const double sp = fix_sigma(fp);
  const double sd = cfg_.init_delay_sigma_mps() * age;
  p_.block<3, 3>(kP, kP) = Mat3::Identity() * (sv * sv + sd * sd);
  p_.block<3, 3>(kV, kV) =
      Mat3::Identity() * (cfg_.init_velocity_sigma_mps() * cfg_.init_velocity_sigma_mps());
  p_.block<3, 3>(kL, kL) = Mat3::Identity() * (sp * sp);
  const double st = cfg_.init_panel_tilt_sigma_rad();
  p_(kA, kA) = st * st;
  p_(kA + 1, kA + 1) = st * st;
  p_(kA + 2, kA + 2) = heading_prior_sigma_rad_ * heading_prior_sigma_rad_;
  initialised_ = true;
  history_.clear();
  rejected_run_.clear();
  init_vehicle_candidates_.clear();
  init_panel_candidates_.clear();
  init_depths_.clear();
  init_track_.clear();
  return true;
}

double Ekf::fix_sigma(const triton::hw::UsblFix& m) const {
  return m.sigma_m() > 0 ? m.sigma_m() : cfg_.default_usbl_sigma_m();
}

Vec3 Ekf::track_at(double t_s) const {
  if (init_track_.empty())
    return Vec3::Zero();
  const TrackPoint& first = init_track_.front();
  const TrackPoint& last = init_track_.back();
  if (t_s <= first.stamp_s)
    return first.d_w_m + first.v_w_mps * (t_s - first.stamp_s);
  if (t_s >= last.stamp_s)
    return last.d_w_m + last.v_w_mps * (t_s - last.stamp_s);
  const auto next = std::lower_bound(init_track_.begin(), init_track_.end(), t_s,
                                     [](const TrackPoint& a, double t) { return a.stamp_s < t; });
  const TrackPoint& b = *next;
  const TrackPoint& a = *(next - 1);
  const double dt = b.stamp_s - a.stamp_s;
  const double f = dt > 0 ? (t_s - a.stamp_s) / dt : 1.0;
  return a.d_w_m + f * (b.d_w_m - a.d_w_m);
}

bool Ekf::init_fixes_agree(const triton::hw::UsblFix& older, const triton::hw::UsblFix& newer,
                           bool vehicle) const {
  const double dt_s = std::max(0.0, newer.header().stamp_s() - older.header().stamp_s());
  Vec3 moved = Vec3::Zero();
  double var = fix_sigma(older) * fix_sigma(older) + fix_sigma(newer) * fix_sigma(newer);
  if (vehicle) {
    // The vehicle moved along its dead-reckoned track in between; without a DVL reading,
    // anywhere within the initial velocity sigma.
    const double sv =
        init_track_.empty() ? cfg_.init_velocity_sigma_mps() : cfg_.init_delay_sigma_mps();
    moved = track_at(newer.header().stamp_s()) - track_at(older.header().stamp_s());
    var += sv * dt_s * sv * dt_s;
  }
  const Vec3 d = to_eigen(newer.p_w_m()) - to_eigen(older.p_w_m()) - moved;
  const double gate = cfg_.init_fix_gate_sigma();
  return d.squaredNorm() <= gate * gate * var;
}

UpdateStatus Ekf::offer_init_fix(const triton::hw::UsblFix& m, bool veh) {
  const double gate = cfg_.init_fix_gate_sigma();
  const double sig = fix_sigma(m);
  const Vec3 z = to_eigen(m.p_w_m());
  bool confirmed = false;
  if (veh) {
    // The median of the depth readings within a second of the fix's time (a spike in one
    // reading does not refuse a good fix); no check without such readings.
    std::vector<DepthReading> near;
    for (const auto& d : init_depths_)
      if (std::abs(d.stamp_s - m.header().stamp_s()) <= 1.0)
        near.push_back(d);
    if (!near.empty()) {
      auto mid = near.begin() + static_cast<long>(near.size() / 2);
      std::nth_element(
          near.begin(), mid, near.end(),
          [](const DepthReading& a, const DepthReading& b) { return a.depth_m < b.depth_m; });
      const double dz = z.z() - mid->depth_m;
      if (dz * dz > gate * gate * (sig * sig + mid->sigma_m * mid->sigma_m))
        return UpdateStatus::kRejectedGate;
    }
  }
  if (!veh && cfg_.has_panel_position_prior()) {
    const auto& pp = cfg_.panel_position_prior();
    const Vec3 d = z - Vec3(pp.x_m(), pp.y_m(), pp.z_m());
    if (d.squaredNorm() > gate * gate * (sig * sig + pp.sigma_m() * pp.sigma_m()))
      return UpdateStatus::kRejectedGate;
    confirmed = true;  // the operator's prior is the agreeing second source
  }
  auto& candidates = veh ? init_vehicle_candidates_ : init_panel_candidates_;
  std::uint32_t agreeing = 1;
  for (const auto& c : candidates)
    if (init_fixes_agree(c, m, veh))
      ++agreeing;
  confirmed = confirmed || agreeing >= cfg_.init_confirm_fixes();
  candidates.push_back(m);
  while (candidates.size() > cfg_.init_confirm_window())
    candidates.pop_front();
  if (!confirmed)
    return UpdateStatus::kNotInitialised;
  (veh ? init_vehicle_fix_ : init_panel_fix_) = m;
  return try_initialise() ? UpdateStatus::kInitialised : UpdateStatus::kNotInitialised;
}

UpdateStatus Ekf::add_usbl(const triton::hw::UsblFix& m, std::optional<double> now_s) {
  const bool veh = m.role() == triton::hw::TRANSPONDER_VEHICLE;
  const bool pan = m.role() == triton::hw::TRANSPONDER_PANEL;
  const Sensor s = veh ? kUsblVehicle : kUsblPanel;
  const Vec3 z = to_eigen(m.p_w_m());
  const double stamp = m.header().stamp_s();
  if ((!veh && !pan) || !finite(z) || !std::isfinite(stamp) || !std::isfinite(m.sigma_m())) {
    record(s, UpdateStatus::kInvalid);
    return UpdateStatus::kInvalid;
  }
  double now = now_s ? *now_s : (m.received_s() > 0 ? m.received_s() : t_s_);
  if (!std::isfinite(now))
    now = t_s_;
  predict_to(now);
  now = std::max(now, t_s_);
  if (stamp > now + cfg_.max_future_s()) {
    record(s, UpdateStatus::kFuture);
    return UpdateStatus::kFuture;
  }
  // Before initialisation a fix needs no history, only the dead-reckoned track: older ones
  // (an acoustic link that queues them) are still of use.
  if (veh && stamp < now - (initialised_ ? cfg_.history_s() : cfg_.init_fix_max_age_s())) {
    record(s, UpdateStatus::kStale);
    return UpdateStatus::kStale;
  }
  if (stamp <= last_stamp_[s]) {
    record(s, UpdateStatus::kOutOfOrder);
    return UpdateStatus::kOutOfOrder;
  }
  last_stamp_[s] = stamp;
  // A frozen head repeats its last fix with new stamps: not a measurement, before the start
  // too (two such fixes would agree, and confirm a start).
  auto& last_p = last_usbl_p_w_[veh ? 0 : 1];
  if (last_p && *last_p == z) {
    record(s, UpdateStatus::kRepeated);
    return UpdateStatus::kRepeated;
  }
  last_p = z;
  if (!initialised_) {
    const UpdateStatus st = offer_init_fix(m, veh);
    if (st != UpdateStatus::kNotInitialised)
      record(s, st);
    return st;
  }
  const double sig = fix_sigma(m);
  Event e;
  e.kind = veh ? Kind::kUsblVehicle : Kind::kUsblPanel;
  e.z.head<3>() = z;
  e.r.topLeftCorner<3, 3>() = Mat3::Identity() * (sig * sig);
  if (pan || cfg_.delay_mode() == triton::config::NavConfig::DELAY_IGNORE || stamp >= t_s_) {
    // The panel is static: its fix is valid now. DELAY_IGNORE: baseline only.
    e.stamp_s = t_s_;
    HistoryEntry entry{Snapshot{t_s_, x_, p_, r_w_b_}, e};
    const UpdateStatus st = apply(entry.event, false);
    record(s, st);
    history_.push_back(entry);
    prune_history();
    return st;
  }
  e.stamp_s = stamp;
  const UpdateStatus st = delayed_vehicle_fix(e, now);
  record(s, st);
  return st;
}

UpdateStatus Ekf::delayed_vehicle_fix(Event e, double now_s) {
  const double t_m = e.stamp_s;
  if (history_.empty() || history_.front().before.t_s > t_m)
    return UpdateStatus::kStale;
  // Last entry whose pre-event snapshot is at or before t_m.
  size_t k = 0;
  while (k + 1 < history_.size() && history_[k + 1].before.t_s <= t_m)
    ++k;
  if (cfg_.delay_mode() == triton::config::NavConfig::DELAY_PROJECT) {
    // Paper: project the fix to the present with the displacement the filter
    // estimated since the fix time.
    const Snapshot& s = history_[k].before;
    const Vec3 p_then =
        s.x.segment<3>(kP) + s.r_w_b * s.x.segment<3>(kV) * std::max(0.0, t_m - s.t_s);
    const Vec3 d = x_.segment<3>(kP) - p_then;
    Event pe = e;
    pe.stamp_s = t_s_;
    pe.z.head<3>() = e.z.head<3>() + d;
    if (cfg_.project_inflate()) {
      for (int i = 0; i < 3; ++i)
        pe.r(i, i) += std::max(0.0, p_(kP + i, kP + i) - s.p(kP + i, kP + i));
    }
    HistoryEntry entry{Snapshot{t_s_, x_, p_, r_w_b_}, pe};
    const UpdateStatus st = apply(entry.event, false);
    history_.push_back(entry);
    prune_history();
    return st;
  }
  // Re-filter: restore the snapshot, re-apply every event since with the fix inserted.
  const double t_end = std::max(now_s, t_s_);
  std::vector<HistoryEntry> tail(history_.begin() + static_cast<long>(k), history_.end());
  history_.erase(history_.begin() + static_cast<long>(k), history_.end());
  const Snapshot& s = tail.front().before;
  t_s_ = s.t_s;
  x_ = s.x;
  p_ = s.p;
  r_w_b_ = s.r_w_b;
  bool done = false;
  UpdateStatus st = UpdateStatus::kStale;
  for (HistoryEntry& entry : tail) {
    if (!done && entry.event.stamp_s > t_m) {
      HistoryEntry fix{Snapshot{t_s_, x_, p_, r_w_b_}, e};
      st = apply(fix.event, false);
      history_.push_back(fix);
      done = true;
    }
    entry.before = Snapshot{t_s_, x_, p_, r_w_b_};
    apply(entry.event, true);
    history_.push_back(entry);
  }
  if (!done) {
    HistoryEntry fix{Snapshot{t_s_, x_, p_, r_w_b_}, e};
    st = apply(fix.event, false);
    history_.push_back(fix);
  }
  predict_to(t_end);
  prune_history();
  return st;
}

void Ekf::set_panel_heading(double yaw_rad, double sigma_rad) {
  if (!std::isfinite(yaw_rad) || !(sigma_rad > 0))
    return;
  if (!initialised_) {
    heading_prior_rad_ = yaw_rad;
    heading_prior_sigma_rad_ = sigma_rad;
    try_initialise();
    return;
  }
  Event e;
  e.kind = Kind::kHeading;
  e.stamp_s = t_s_;
  e.z(0) = yaw_rad;
  e.r(0, 0) = sigma_rad * sigma_rad;
  HistoryEntry entry{Snapshot{t_s_, x_, p_, r_w_b_}, e};
  apply(entry.event, true);
  history_.push_back(entry);
}

NavOutputs Ekf::update(const NavInputs& in, double t_s) {
  struct Item {
    double key;
    int type;
    size_t i;
  };
  horizon_s_ = t_s + cfg_.max_future_s();
  std::vector<Item> items;
  items.reserve(in.ahrs.size() + in.dvl.size() + in.depth.size() + in.usbl.size() +
                in.vision.size());
  for (size_t i = 0; i < in.ahrs.size(); ++i)
    items.push_back({in.ahrs[i].header().stamp_s(), 0, i});
  for (size_t i = 0; i < in.dvl.size(); ++i)
    items.push_back({in.dvl[i].header().stamp_s(), 1, i});
  for (size_t i = 0; i < in.depth.size(); ++i)
    items.push_back({in.depth[i].header().stamp_s(), 2, i});
  for (size_t i = 0; i < in.usbl.size(); ++i) {
    const double r = in.usbl[i].received_s();
    items.push_back({r > 0 ? r : t_s, 3, i});
  }
  for (size_t i = 0; i < in.vision.size(); ++i)
    items.push_back({in.vision[i].stamp_s, 4, i});
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.key < b.key; });
  for (const Item& it : items) {
    switch (it.type) {
      case 0:
        add_ahrs(in.ahrs[it.i]);
        break;
      case 1:
        add_dvl(in.dvl[it.i]);
        break;
      case 2:
        add_depth(in.depth[it.i]);
        break;
      case 3:
        add_usbl(in.usbl[it.i], it.key);
        break;
      default:
        add_vision(in.vision[it.i]);
        break;
    }
  }
  horizon_s_ = std::numeric_limits<double>::infinity();
  predict_to(t_s);
  return NavOutputs{nav_state(), panel_estimate(), health()};
}

triton::telemetry::NavState Ekf::nav_state() const {
  triton::telemetry::NavState out;
  out.mutable_header()->set_stamp_s(t_s_);
  out.mutable_header()->set_source("nav_ekf");
  out.mutable_header()->set_frame_id("W");
  out.set_initialised(initialised_);
  set_vec(out.mutable_p_w_b_m(), x_.segment<3>(kP));
  set_vec(out.mutable_v_b_mps(), x_.segment<3>(kV));
  const Vec3 rpy = triton::geometry::rpy_zyx(r_w_b_);
  out.set_roll_rad(rpy(0));
  out.set_pitch_rad(rpy(1));
  out.set_yaw_rad(rpy(2));
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      out.add_covariance(p_(r, c));
  return out;
}

triton::telemetry::PanelEstimate Ekf::panel_estimate() const {
  triton::telemetry::PanelEstimate out;
  out.mutable_header()->set_stamp_s(t_s_);
  out.mutable_header()->set_source("nav_ekf");
  out.mutable_header()->set_frame_id("W");
  out.set_initialised(initialised_);
  set_vec(out.mutable_p_w_p_m(), x_.segment<3>(kL));
  out.set_roll_rad(x_(kA));
  out.set_pitch_rad(x_(kA + 1));
  out.set_yaw_rad(x_(kA + 2));
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 6; ++c)
      out.add_covariance(p_(kL + r, kL + c));
  const Mat3 r_w_p = triton::geometry::rot_zyx(x_(kA), x_(kA + 1), x_(kA + 2));
  set_vec(out.mutable_p_p_b_m(), r_w_p.transpose() * (x_.segment<3>(kP) - x_.segment<3>(kL)));
  out.set_yaw_p_b_rad(triton::geometry::wrap_pi(triton::geometry::rpy_zyx(r_w_b_)(2) - x_(kA + 2)));
  const Mat3 cov = p_p_b_covariance(true);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      out.add_p_p_b_covariance(cov(r, c));
  return out;
}

Mat3 Ekf::p_p_b_covariance(bool with_calibration) const {
  // J = d(R_w_p^T (p - l)) / d[p, l, angles]: R_p_w, -R_p_w, and the angles numerically.
  const Mat3 r_p_w = triton::geometry::rot_zyx(x_(kA), x_(kA + 1), x_(kA + 2)).transpose();
  const Vec3 d_w = x_.segment<3>(kP) - x_.segment<3>(kL);
  Eigen::Matrix<double, 3, kN> j = Eigen::Matrix<double, 3, kN>::Zero();
  j.block<3, 3>(0, kP) = r_p_w;
  j.block<3, 3>(0, kL) = -r_p_w;
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    Vec3 a = x_.segment<3>(kA), b = a;
    a(i) += h;
    b(i) -= h;
    j.col(kA + i) = (triton::geometry::rot_zyx(a(0), a(1), a(2)).transpose() * d_w -
                     triton::geometry::rot_zyx(b(0), b(1), b(2)).transpose() * d_w) /
                    (2 * h);
  }
  Mat3 cov = j * p_ * j.transpose();
  if (with_calibration && cfg_.has_camera_calibration()) {
    const auto& cc = cfg_.camera_calibration();
    const Mat3 r_p_b = r_p_w * r_w_b_;
    // A mounting offset moves the vehicle's position in P by itself; a mounting rotation
    // by the rotation times the camera's lever t_b_c (the panel's attitude is seen through
    // the same camera, so the rest cancels); a range scale along the camera-panel vector.
    const Mat3 t_x = triton::geometry::skew(t_b_c_);
    const Vec3 v_p = r_p_w * (x_.segment<3>(kL) - x_.segment<3>(kP) - r_w_b_ * t_b_c_);
    cov += Mat3::Identity() * (cc.mount_m() * cc.mount_m());
    cov += r_p_b * t_x * t_x.transpose() * r_p_b.transpose() * (cc.mount_rad() * cc.mount_rad());
    cov += v_p * v_p.transpose() * (cc.range_scale() * cc.range_scale());
  }
  return 0.5 * (cov + cov.transpose());
}

triton::telemetry::NavHealth Ekf::health() const {
  triton::telemetry::NavHealth out;
  out.mutable_header()->set_stamp_s(t_s_);
  out.mutable_header()->set_source("nav_ekf");
  for (const auto& c : counters_)
    *out.add_sensors() = c;
  return out;
}

double nees(const State& truth, const State& estimate, const Cov& p) {
  State e = estimate - truth;
  for (int i = 0; i < 3; ++i)
    e(kA + i) = triton::geometry::wrap_pi(e(kA + i));
  return e.dot(p.ldlt().solve(e));
}

}  // namespace triton::nav
