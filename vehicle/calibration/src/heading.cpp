#include "triton/calibration/heading.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"

namespace triton::calibration {

namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

Matrix2d rot2(double a) {
  Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  return r;
}

// Median of x (x not empty).
double median(std::vector<double> x) {
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  return *mid;
}

// The recording's samples as time series the legs and the track read.
struct Series {
  std::vector<double> t_dvl;
  std::vector<Vector2d> v_dvl;  // horizontal DVL velocity, spikes replaced
  std::vector<double> t_ahrs;
  std::vector<double> heading;  // gyro-integrated heading change from the first sample, rad
  std::vector<double> yaw;      // AHRS heading, unwrapped, rad
  std::vector<double> sigma_yaw;
  double sigma_v = 0.01;  // the DVL's stated noise (median of the messages'), m/s
  // Running integrals at the DVL samples: D = int Rz(heading) v dt, and int Rz(heading) dt as
  // (int cos, int sin).
  std::vector<Vector2d> d_dvl, rot_int;

  // Linear interpolation of a sampled series at t (clamped at the ends).
  template <class T>
  static T at(const std::vector<double>& ts, const std::vector<T>& xs, double t) {
    if (t <= ts.front())
      return xs.front();
    if (t >= ts.back())
      return xs.back();
    const auto k = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t) - ts.begin());
    const double a = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
    return xs[k - 1] + a * (xs[k] - xs[k - 1]);
  }
  double heading_at(double t) const { return at(t_ahrs, heading, t); }
  double yaw_at(double t) const { return at(t_ahrs, yaw, t); }
  Vector2d d_at(double t) const { return at(t_dvl, d_dvl, t); }
  Vector2d rot_int_at(double t) const { return at(t_dvl, rot_int, t); }
};

Series series_of(const HeadingRecording& rec, double spike_mps) {
  Series s;
  auto dvl = rec.dvl;
  std::sort(dvl.begin(), dvl.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  auto ahrs = rec.ahrs;
  std::sort(ahrs.begin(), ahrs.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  for (const auto& a : ahrs) {
    if (!s.t_ahrs.empty() && !(a.t_s > s.t_ahrs.back()))
      continue;
    if (s.t_ahrs.empty()) {
      s.heading.push_back(0.0);
      s.yaw.push_back(a.yaw_rad);
    } else {
      const double dt = a.t_s - s.t_ahrs.back();
      s.heading.push_back(s.heading.back() + dt * a.yaw_rate_radps);
      s.yaw.push_back(s.yaw.back() + triton::geometry::wrap_pi(a.yaw_rad - s.yaw.back()));
    }
    s.t_ahrs.push_back(a.t_s);
    s.sigma_yaw.push_back(a.sigma_yaw_rad);
  }
  std::vector<double> sig;
  for (const auto& v : dvl) {
    if (!s.t_dvl.empty() && !(v.t_s > s.t_dvl.back()))
      continue;
    s.t_dvl.push_back(v.t_s);
    s.v_dvl.emplace_back(v.v_b_mps.x(), v.v_b_mps.y());
    if (v.sigma_mps > 0)
      sig.push_back(v.sigma_mps);
  }
  if (!sig.empty())
    s.sigma_v = median(sig);
  // Spikes: off the median of the four neighbours on either axis; replaced by their mean.
  if (spike_mps > 0 && s.v_dvl.size() >= 5) {
    std::vector<Vector2d> out = s.v_dvl;
    for (std::size_t k = 2; k + 2 < s.v_dvl.size(); ++k) {
      for (int axis = 0; axis < 2; ++axis) {
        std::vector<double> nb{s.v_dvl[k - 2](axis), s.v_dvl[k - 1](axis), s.v_dvl[k + 1](axis),
                               s.v_dvl[k + 2](axis)};
        std::sort(nb.begin(), nb.end());
        const double med = 0.5 * (nb[1] + nb[2]);
        if (std::abs(s.v_dvl[k](axis) - med) > spike_mps)
          out[k](axis) = 0.5 * (s.v_dvl[k - 1](axis) + s.v_dvl[k + 1](axis));
      }
    }
    s.v_dvl = out;
  }
  s.d_dvl.assign(s.t_dvl.size(), Vector2d::Zero());
  s.rot_int.assign(s.t_dvl.size(), Vector2d::Zero());
  for (std::size_t k = 1; k < s.t_dvl.size(); ++k) {
    const double dt = s.t_dvl[k] - s.t_dvl[k - 1];
    const double h0 = s.heading_at(s.t_dvl[k - 1]), h1 = s.heading_at(s.t_dvl[k]);
    s.d_dvl[k] = s.d_dvl[k - 1] + 0.5 * dt * (rot2(h0) * s.v_dvl[k - 1] + rot2(h1) * s.v_dvl[k]);
    s.rot_int[k] = s.rot_int[k - 1] +
                   0.5 * dt * Vector2d(std::cos(h0) + std::cos(h1), std::sin(h0) + std::sin(h1));
  }
  return s;
}

// Legs: runs of DVL speed above the threshold, gaps bridged, long enough.
std::vector<HeadingLeg> find_legs(const Series& s,
                                  const triton::config::HeadingCalibrationConfig& c) {
  std::vector<HeadingLeg> legs;
  std::size_t k = 0;
  const std::size_t n = s.t_dvl.size();
  while (k < n) {
    if (s.v_dvl[k].norm() < c.leg_min_speed_mps()) {
      ++k;
      continue;
    }
    // A leg ends where the speed stays low for leg_max_gap_s, or where the velocity turns more
    // than 60 deg from the leg's direction so far (a leg followed at once by the way back).
    std::size_t first = k, last = k;
    Vector2d dir = s.v_dvl[k];
    for (std::size_t j = k + 1; j < n; ++j) {
      if (s.t_dvl[j] - s.t_dvl[last] > c.leg_max_gap_s())
        break;
      const Vector2d& v = s.v_dvl[j];
      if (v.norm() < c.leg_min_speed_mps())
        continue;
      if (v.dot(dir) < 0.5 * v.norm() * dir.norm())
        break;
      dir += v;
      last = j;
    }
    Vector2d path = Vector2d::Zero();
    double length = 0;
    for (std::size_t j = first + 1; j <= last; ++j) {
      const double dt = s.t_dvl[j] - s.t_dvl[j - 1];
      path += dt * s.v_dvl[j];
      length += dt * s.v_dvl[j].norm();
    }
    if (length >= c.leg_min_length_m()) {
      HeadingLeg leg;
      leg.start_s = s.t_dvl[first];
      leg.end_s = s.t_dvl[last];
      leg.surge = std::abs(path.x()) >= std::abs(path.y());
      leg.length_m = length;
      legs.push_back(leg);
    }
    k = last + 1;
  }
  return legs;
}

// The panel in B from a detection through the mount.
struct PanelInB {
  Vector3d p_b_p;
  Matrix3d position_cov_b;
  Matrix3d r_b_p;
  Matrix3d rotation_cov_b;
  double range_m;
};

}  // namespace

double gauss_markov_mean_variance(double sigma, double tau_s, double span_s) {
  if (!(span_s > 0) || !(tau_s > 0))
    return sigma * sigma;
  const double x = span_s / tau_s;
  return sigma * sigma * 2.0 / x * (1.0 - (1.0 - std::exp(-x)) / x);
}

void HeadingRecording::add(const triton::hw::DvlVelocity& m) {
  if (!m.bottom_lock() || !m.has_v_b_mps())
    return;
  const Vector3d v(m.v_b_mps().x(), m.v_b_mps().y(), m.v_b_mps().z());
  if (!v.allFinite() || !std::isfinite(m.header().stamp_s()))
    return;
  dvl.push_back({m.header().stamp_s(), v,
                 std::isfinite(m.sigma_mps()) && m.sigma_mps() > 0 ? m.sigma_mps() : 0.0});
}

void HeadingRecording::add(const triton::hw::AhrsAttitude& m) {
  if (!std::isfinite(m.yaw_rad()) || !std::isfinite(m.omega_b_radps().z()) ||
      !std::isfinite(m.header().stamp_s()))
    return;
  ahrs.push_back({m.header().stamp_s(), m.yaw_rad(), m.omega_b_radps().z(),
                  std::isfinite(m.sigma_yaw_rad()) ? m.sigma_yaw_rad() : 0.0});
}

void HeadingRecording::add(const triton::telemetry::DetectionReport& m) {
  if (m.target() != triton::telemetry::DETECTION_TARGET_PANEL ||
      m.camera_id() != triton::common::CAMERA_FRONT || !m.found() || !m.has_t_c_o() ||
      m.covariance_size() != 36)
    return;
  Detection d;
  d.t_s = m.header().stamp_s();
  const auto& p = m.t_c_o();
  d.p_c_p_m = Vector3d(p.p_m().x(), p.p_m().y(), p.p_m().z());
  const Eigen::Quaterniond q(p.q().w(), p.q().x(), p.q().y(), p.q().z());
  if (!(q.norm() > 0.5) || !d.p_c_p_m.allFinite() || !std::isfinite(d.t_s))
    return;
  d.r_c_p = q.normalized().toRotationMatrix();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      d.position_cov_c(i, j) = m.covariance(6 * i + j);
      d.rotation_cov_c(i, j) = m.covariance(6 * (i + 3) + j + 3);
    }
  if (!d.position_cov_c.allFinite() || !d.rotation_cov_c.allFinite())
    return;
  panel.push_back(d);
}

double HeadingRecording::duration_s() const {
  double lo = 1e300, hi = -1e300;
  for (const auto& v : dvl)
    lo = std::min(lo, v.t_s), hi = std::max(hi, v.t_s);
  for (const auto& a : ahrs)
    lo = std::min(lo, a.t_s), hi = std::max(hi, a.t_s);
  return hi > lo ? hi - lo : 0.0;
}

HeadingCalibrator::HeadingCalibrator(const triton::config::HeadingCalibrationConfig& config,
                                     const triton::config::CameraMount& mount,
                                     double mount_rotation_sigma_rad)
    : cfg_(config) {
  try {
    triton::config::validate(cfg_, "HeadingCalibrationConfig");
  } catch (const triton::config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  if (!cfg_.has_panel_yaw_w_rad())
    throw std::invalid_argument(
        "HeadingCalibrationConfig.panel_yaw_w_rad: not set (the panel's surveyed heading)");
  if (!(mount_rotation_sigma_rad >= 0) || !std::isfinite(mount_rotation_sigma_rad))
    throw std::invalid_argument("mount_rotation_sigma_rad: " + number(mount_rotation_sigma_rad) +
                                " must be >= 0");
  // Nominal forward camera (z_C = x_B, x_C = y_B, y_C = z_B), then the mount's extra rotation,
  // as the navigation filter builds it.
  Matrix3d nominal;
  nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  r_b_c_ =
      nominal * triton::geometry::rot_zyx(mount.roll_rad(), mount.pitch_rad(), mount.yaw_rad());
  t_b_c_ = Vector3d(mount.x_m(), mount.y_m(), mount.z_m());
  mount_sigma_rad_ = mount_rotation_sigma_rad;
}

HeadingEstimate HeadingCalibrator::estimate(const HeadingRecording& rec) const {
  const auto& c = cfg_;
  if (rec.dvl.size() < 5)
    throw CalibrationError("the recording has " + std::to_string(rec.dvl.size()) +
                           " bottom-locked DVL velocities (hw.dvl), 5 needed");
  if (rec.ahrs.size() < 5)
    throw CalibrationError("the recording has " + std::to_string(rec.ahrs.size()) +
                           " AHRS attitudes (hw.ahrs), 5 needed");
  if (rec.panel.empty())
    throw CalibrationError(
        "the recording has no panel detections (tlm.detection: the front camera's panel with a "
        "pose)");
  const Series s = series_of(rec, c.dvl_spike_mps());

  // Every detection in B.
  std::vector<PanelInB> det;
  std::vector<double> t_det;
  for (const auto& d : rec.panel) {
    if (d.t_s < s.t_ahrs.front() || d.t_s > s.t_ahrs.back())
      continue;
    PanelInB p;
    p.p_b_p = r_b_c_ * d.p_c_p_m + t_b_c_;
    p.position_cov_b = r_b_c_ * d.position_cov_c * r_b_c_.transpose();
    p.r_b_p = r_b_c_ * d.r_c_p;
    p.rotation_cov_b = r_b_c_ * d.rotation_cov_c * r_b_c_.transpose();
    p.range_m = d.p_c_p_m.norm();
    det.push_back(p);
    t_det.push_back(d.t_s);
  }
  if (det.empty())
    throw CalibrationError("no panel detection falls within the AHRS's time span");

  HeadingEstimate out;
  auto& cal = out.calibration;
  cal.set_duration_s(rec.duration_s());

  // --- The DVL: the legs, then the panel's steps against the DVL's.
  out.legs = find_legs(s, c);
  std::vector<std::size_t> track;  // detections near enough for the track, in time order
  for (std::size_t i = 0; i < det.size(); ++i)
    if (det[i].range_m <= c.track_max_range_m())
      track.push_back(i);
  std::sort(track.begin(), track.end(), [&](auto x, auto y) { return t_det[x] < t_det[y]; });
  int surge_legs = 0, sway_legs = 0, found_surge = 0, found_sway = 0;
  for (auto& leg : out.legs) {
    (leg.surge ? found_surge : found_sway)++;
    const auto lo = std::lower_bound(track.begin(), track.end(), leg.start_s,
                                     [&](std::size_t i, double t) { return t_det[i] < t; });
    const auto hi = std::upper_bound(track.begin(), track.end(), leg.end_s,
                                     [&](double t, std::size_t i) { return t < t_det[i]; });
    const auto n = static_cast<int>(hi - lo);
    if (n < static_cast<int>(c.min_leg_detections()))
      continue;
    leg.points = n;
    (leg.surge ? surge_legs : sway_legs)++;
  }
  auto legs_missing = [&](const char* axis, int used, int found) {
    return std::string("the recording has ") + std::to_string(used) + " " + axis +
           " legs with the panel in view (" + std::to_string(found) + " " + axis +
           " legs of at least " + number(c.leg_min_length_m()) + " m over " +
           number(c.leg_min_speed_mps()) + " m/s, each needing " +
           std::to_string(c.min_leg_detections()) + " panel detections within " +
           number(c.track_max_range_m()) + " m), " + std::to_string(c.min_legs_per_axis()) +
           " needed";
  };
  if (surge_legs < static_cast<int>(c.min_legs_per_axis()))
    throw CalibrationError(legs_missing("surge", surge_legs, found_surge));
  if (sway_legs < static_cast<int>(c.min_legs_per_axis()))
    throw CalibrationError(legs_missing("sway", sway_legs, found_sway));

  // Steps between detections track_step_s apart, each in the body frame of its first:
  //   q = R_bi_bj p_bj_p - p_bi_p = -M D + int R_bi_b dt b',
  // D the DVL's track over the step. A step's noise: the two detections' and the DVL's
  // integrated over it (sigma_v^2 dt_ping span): the DVL's white noise adds up along a leg,
  // which is what limits the estimate.
  struct Step {
    double t_s = 0;
    Vector2d q, d;
    Matrix2d rot_int;
    Matrix2d w;  // whitening: w^T w = covariance^-1
  };
  std::vector<Step> steps;
  double ping_s = 0.2;
  if (s.t_dvl.size() >= 2) {
    std::vector<double> gaps;
    for (std::size_t k = 1; k < s.t_dvl.size(); ++k)
      gaps.push_back(s.t_dvl[k] - s.t_dvl[k - 1]);
    ping_s = median(gaps);
  }
  const double sigma_v2 = s.sigma_v * s.sigma_v;
  // A step from every detection (steps overlap: each detection's noise is averaged in, and
  // the sigma comes from the spread over blocks of the run, not from the steps' count).
  std::size_t next = 0;
  for (std::size_t k = 0; k + 1 < track.size(); ++k) {
    const std::size_t i = track[k];
    next = std::max(next, k + 1);
    while (next < track.size() && t_det[track[next]] < t_det[i] + c.track_step_s())
      ++next;
    if (next >= track.size())
      break;
    const std::size_t j = track[next];
    const double span = t_det[j] - t_det[i];
    if (span > 2 * c.track_step_s() || t_det[i] < s.t_dvl.front() || t_det[j] > s.t_dvl.back())
      continue;
    const double hi_rad = s.heading_at(t_det[i]);
    const Matrix2d rij = rot2(s.heading_at(t_det[j]) - hi_rad), rit = rot2(-hi_rad);
    Step st;
    st.q = rij * det[j].p_b_p.head<2>() - det[i].p_b_p.head<2>();
    st.d = rit * (s.d_at(t_det[j]) - s.d_at(t_det[i]));
    const Vector2d ir = rit * (s.rot_int_at(t_det[j]) - s.rot_int_at(t_det[i]));
    st.rot_int << ir.x(), -ir.y(), ir.y(), ir.x();
    const Matrix2d cov = rij * det[j].position_cov_b.topLeftCorner<2, 2>() * rij.transpose() +
                         det[i].position_cov_b.topLeftCorner<2, 2>() +
                         Matrix2d::Identity() * (sigma_v2 * ping_s * span + 1e-6);
    const Eigen::LLT<Matrix2d> llt(cov);
    if (llt.info() == Eigen::Success) {
      st.w = llt.matrixL().solve(Matrix2d::Identity());
      st.t_s = t_det[i];
      steps.push_back(st);
    }
  }
  if (steps.size() < 10)
    throw CalibrationError("the recording has " + std::to_string(steps.size()) +
                           " steps between panel detections within " +
                           number(c.track_max_range_m()) + " m, 10 needed");
  // Unknowns [a s b'x b'y]: M = [[a, -s], [s, a]].
  std::vector<bool> keep(steps.size(), true);
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  Eigen::Matrix4d cov_x = Eigen::Matrix4d::Identity();
  double rms_m = 0;
  std::size_t used_steps = 0;
  auto row = [](const Step& st) {
    Eigen::Matrix<double, 2, 4> a;
    a.col(0) = -st.d;
    a.col(1) = -Vector2d(-st.d.y(), st.d.x());
    a.block<2, 2>(0, 2) = st.rot_int;
    return a;
  };
  // The normal equations per block of the run (for the jackknife below).
  const double t_first = steps.front().t_s;
  std::vector<Eigen::Matrix4d> block_ata;
  std::vector<Eigen::Vector4d> block_atb;
  for (int pass = 0; pass < 3; ++pass) {
    Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
    Eigen::Vector4d atb = Eigen::Vector4d::Zero();
    block_ata.clear();
    block_atb.clear();
    used_steps = 0;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      if (!keep[i])
        continue;
      const Eigen::Matrix<double, 2, 4> wa = steps[i].w * row(steps[i]);
      const Eigen::Matrix4d n = wa.transpose() * wa;
      const Eigen::Vector4d b = wa.transpose() * (steps[i].w * steps[i].q);
      ata += n;
      atb += b;
      const auto blk = static_cast<std::size_t>((steps[i].t_s - t_first) / c.jackknife_block_s());
      if (block_ata.size() <= blk) {
        block_ata.resize(blk + 1, Eigen::Matrix4d::Zero());
        block_atb.resize(blk + 1, Eigen::Vector4d::Zero());
      }
      block_ata[blk] += n;
      block_atb[blk] += b;
      ++used_steps;
    }
    const Eigen::LDLT<Eigen::Matrix4d> ldlt(ata);
    x = ldlt.solve(atb);
    cov_x = ldlt.solve(Eigen::Matrix4d::Identity());
    // The steps overlap and share the DVL's noise: the covariance is the jackknife's over the
    // blocks (delete one), not the normal equations' own.
    std::vector<Eigen::Vector4d> xs;
    for (std::size_t b = 0; b < block_ata.size(); ++b) {
      if (block_ata[b].isZero(0))
        continue;
      xs.push_back(Eigen::LDLT<Eigen::Matrix4d>(ata - block_ata[b]).solve(atb - block_atb[b]));
    }
    if (xs.size() >= 3) {
      Eigen::Vector4d mean_x = Eigen::Vector4d::Zero();
      for (const auto& xk : xs)
        mean_x += xk;
      mean_x /= static_cast<double>(xs.size());
      Eigen::Matrix4d jk = Eigen::Matrix4d::Zero();
      for (const auto& xk : xs)
        jk += (xk - mean_x) * (xk - mean_x).transpose();
      cov_x = jk * (static_cast<double>(xs.size()) - 1) / static_cast<double>(xs.size());
    }
    std::vector<double> rw(steps.size(), 0.0), kept_abs;
    double sq = 0;
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const Vector2d r = steps[i].q - row(steps[i]) * x;
      rw[i] = (steps[i].w * r).norm();
      if (keep[i]) {
        sq += r.squaredNorm();
        kept_abs.push_back(rw[i]);
      }
    }
    rms_m = std::sqrt(sq / static_cast<double>(std::max<std::size_t>(used_steps, 1)));
    // The norm of a 2-D unit Gaussian has median sqrt(2 ln 2) = 1.177.
    const double robust = median(kept_abs) / 1.177;
    for (std::size_t i = 0; i < steps.size(); ++i)
      keep[i] = rw[i] <= c.outlier_sigma() * robust;
  }
  const double a = x(0), sn = x(1), n2 = a * a + sn * sn;
  const double dvl_yaw = -std::atan2(sn, a);
  const Vector2d grad(sn / n2, -a / n2);
  const double var_fit = grad.dot(cov_x.topLeftCorner<2, 2>() * grad);
  cal.mutable_alignment()->set_dvl_yaw_rad(dvl_yaw);
  cal.set_dvl_yaw_sigma_rad(std::sqrt(var_fit + mount_sigma_rad_ * mount_sigma_rad_));
  cal.set_surge_legs(static_cast<uint32_t>(surge_legs));
  cal.set_sway_legs(static_cast<uint32_t>(sway_legs));
  cal.set_track_points(static_cast<uint32_t>(used_steps));
  cal.set_track_residual_m(rms_m);
  cal.set_dvl_scale_vs_camera(1.0 / std::sqrt(n2) - 1.0);

  // --- The AHRS heading against the panel's surveyed heading.
  const Matrix3d r_w_p = triton::geometry::rot_zyx(0, 0, c.panel_yaw_w_rad());
  struct Offset {
    double t_s, o_rad, range_m;
  };
  std::vector<Offset> offs;
  for (std::size_t i = 0; i < det.size(); ++i) {
    if (det[i].range_m > c.heading_max_range_m())
      continue;
    const Matrix3d r_w_b = r_w_p * det[i].r_b_p.transpose();
    const double yaw_vis = std::atan2(r_w_b(1, 0), r_w_b(0, 0));
    const double yaw_ahrs = s.yaw_at(t_det[i]);
    offs.push_back({t_det[i], triton::geometry::wrap_pi(yaw_ahrs - yaw_vis), det[i].range_m});
  }
  if (offs.size() < c.min_heading_detections())
    throw CalibrationError("the recording has " + std::to_string(offs.size()) +
                           " panel detections within " + number(c.heading_max_range_m()) +
                           " m of the camera (for the heading), " +
                           std::to_string(c.min_heading_detections()) + " needed");
  std::vector<double> o;
  for (const auto& f : offs)
    o.push_back(f.o_rad);
  const double med = median(o);
  std::vector<double> dev;
  for (const auto& f : offs)
    dev.push_back(std::abs(triton::geometry::wrap_pi(f.o_rad - med)));
  const double mad = std::max(median(dev) * 1.4826, 1e-6);
  double sw = 0, swo = 0, range_sum = 0, t_lo = 1e300, t_hi = -1e300;
  std::vector<const Offset*> used;
  for (const auto& f : offs) {
    const double d = triton::geometry::wrap_pi(f.o_rad - med);
    if (std::abs(d) > c.outlier_sigma() * mad)
      continue;
    // Unweighted: the AHRS's own 1 deg noise dominates every detection's, and the offset is
    // then the mean over where the vehicle was.
    sw += 1.0;
    swo += d;
    range_sum += f.range_m;
    t_lo = std::min(t_lo, f.t_s);
    t_hi = std::max(t_hi, f.t_s);
    used.push_back(&f);
  }
  const double mean = triton::geometry::wrap_pi(med + swo / sw);
  double sq = 0;
  for (const auto* f : used)
    sq += std::pow(triton::geometry::wrap_pi(f->o_rad - mean), 2);
  const double resid = std::sqrt(sq / static_cast<double>(used.size()));
  // The detections of one pose share their error: the spread of 10 s blocks' means.
  std::vector<std::pair<double, int>> blocks;
  for (const auto* f : used) {
    const auto b = static_cast<std::size_t>((f->t_s - t_lo) / 10.0);
    if (blocks.size() <= b)
      blocks.resize(b + 1, {0.0, 0});
    blocks[b].first += triton::geometry::wrap_pi(f->o_rad - mean);
    blocks[b].second += 1;
  }
  std::vector<double> bm;
  for (const auto& [sum, n] : blocks)
    if (n > 0)
      bm.push_back(sum / n);
  double var_blocks = resid * resid / static_cast<double>(used.size());
  if (bm.size() >= 2) {
    double m = 0, v = 0;
    for (double b : bm)
      m += b;
    m /= static_cast<double>(bm.size());
    for (double b : bm)
      v += (b - m) * (b - m);
    var_blocks = std::max(var_blocks,
                          v / static_cast<double>(bm.size() - 1) / static_cast<double>(bm.size()));
  }
  const double var_h =
      var_blocks +
      gauss_markov_mean_variance(c.ahrs_wander_sigma_rad(), c.ahrs_wander_tau_s(), t_hi - t_lo) +
      c.panel_yaw_sigma_rad() * c.panel_yaw_sigma_rad() +
      c.heading_bias_sigma_rad() * c.heading_bias_sigma_rad() + mount_sigma_rad_ * mount_sigma_rad_;
  cal.mutable_alignment()->set_ahrs_heading_offset_rad(mean);
  cal.set_ahrs_heading_offset_sigma_rad(std::sqrt(var_h));
  cal.set_heading_detections(static_cast<uint32_t>(used.size()));
  cal.set_heading_residual_rad(resid);
  cal.set_heading_mean_range_m(range_sum / static_cast<double>(used.size()));
  if (!(std::abs(dvl_yaw) <= 0.2) || !(std::abs(mean) <= 0.2))
    throw CalibrationError("the estimate is outside the schema's +-0.2 rad (DVL yaw " +
                           number(dvl_yaw) + " rad, AHRS heading offset " + number(mean) +
                           " rad): not a misalignment");
  return out;
}

}  // namespace triton::calibration
