#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "triton/arm/centre.hpp"
#include "triton/arm/config.hpp"

namespace triton::arm {

std::optional<VFit> fit_v(const std::vector<double>& s_m, const std::vector<double>& y, double lo_m,
                          double hi_m) {
  const std::size_t n = s_m.size();
  if (n < 3 || y.size() != n || !(hi_m > lo_m))
    return std::nullopt;
  // y = b + a r, r = |s - s0|: least squares in (b, a) for each s0.
  auto fit = [&](double s0, VFit* v) {
    double sr = 0, sy = 0;
    std::vector<double> r(n);
    for (std::size_t k = 0; k < n; ++k) {
      r[k] = std::abs(s_m[k] - s0);
      sr += r[k];
      sy += y[k];
    }
    const double mr = sr / static_cast<double>(n), my = sy / static_cast<double>(n);
    double srr = 0, sry = 0, syy = 0;
    for (std::size_t k = 0; k < n; ++k) {
      srr += (r[k] - mr) * (r[k] - mr);
      sry += (r[k] - mr) * (y[k] - my);
      syy += (y[k] - my) * (y[k] - my);
    }
    if (srr <= 0)
      return syy;
    const double a = sry / srr;
    const double ss = std::max(0.0, syy - a * sry);
    if (v) {
      v->bottom_m = s0;
      v->slope = a;
      const double se = std::sqrt(ss / std::max(1.0, static_cast<double>(n) - 3) / srr);
      v->t_stat = se > 0 ? a / se : (a > 0 ? 1e9 : 0.0);
    }
    return ss;
  };
  double best = lo_m, best_ss = 1e300;
  auto scan = [&](double from, double to, double step) {
    for (double s0 = from; s0 <= to + 1e-12; s0 += step) {
      const double ss = fit(s0, nullptr);
      if (ss < best_ss) {
        best_ss = ss;
        best = s0;
      }
    }
  };
  scan(lo_m, hi_m, 5e-5);
  const double coarse = best;
  scan(std::max(lo_m, coarse - 5e-5), std::min(hi_m, coarse + 5e-5), 5e-6);
  VFit v;
  fit(best, &v);
  return v;
}

CentreScan::CentreScan(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin), ctl_(cfg, kin) {
  validate(cfg_);
  if (!(cfg_.centre_scan_span_m() > 0))
    throw std::invalid_argument("centre_scan_span_m: " + std::to_string(cfg_.centre_scan_span_m()) +
                                " is not > 0");
  if (cfg_.centre_scan_points() < 3)
    throw std::invalid_argument("centre_scan_points: " + std::to_string(cfg_.centre_scan_points()) +
                                " is below 3");
}

void CentreScan::start(const Eigen::Vector3d& p_a, const Eigen::Vector3d& up_a, double roll_rad,
                       const JointVec& q) {
  const Eigen::Vector3d up = up_a.normalized();
  // The directions in which the tip's offset loads the slew and the shoulder: their joints'
  // tip velocities across the stab's axis (each V's bottom is where the spring's pull has no
  // component along its joint's direction). Not necessarily at right angles (the tip need not
  // lie in the arm's plane).
  const Eigen::Matrix<double, 6, kJoints> J = kin_->jacobian(q);
  for (int a = 0; a < 2; ++a) {
    Eigen::Vector3d d = J.col(a).head<3>();
    d -= d.dot(up) * up;
    if (d.norm() < 1e-9)
      d = a == 0 ? up.unitOrthogonal() : up.cross(dir_[0]);
    dir_[a] = d.normalized();
  }
  // A basis of the plane across the axis, the slew's direction first.
  basis_[0] = dir_[0];
  basis_[1] = up.cross(dir_[0]);
  p_a_ = p_a;
  roll_rad_ = roll_rad;
  point_ = 0;
  step_ = Step::kMove;
  step_since_s_ = -1;
  for (auto& v : s_m_)
    v.clear();
  for (auto& v : y_)
    v.clear();
  state_ = State::kScanning;
}

CentreScan::Output CentreScan::update(const JointVec& q, const JointVec& current_a, double t_s) {
  Output out;
  out.state = state_;
  if (state_ != State::kScanning) {
    out.detail = state_ == State::kIdle ? "not started" : "finished";
    return out;
  }
  // One scan along the sum of the two directions: every point is offset along both, so each
  // reads both Vs.
  const int points = static_cast<int>(cfg_.centre_scan_points());
  const double span = cfg_.centre_scan_span_m();
  const double offset = -span + 2 * span * point_ / (points - 1);
  Waypoint w;
  w.name = "centre_scan";
  w.p_a = p_a_ + offset * (dir_[0] + dir_[1]);  // each direction within +-span
  w.roll_rad = roll_rad_;
  w.tolerance_m = kAtPointM;
  if (step_since_s_ < 0)
    step_since_s_ = t_s;
  const Eigen::Vector3d tip = kin_->fk(q).translation();
  switch (step_) {
    case Step::kMove: {
      const auto o = ctl_.update(q, w);
      if (o.error_m <= kAtPointM || t_s - step_since_s_ > kMoveMaxS) {
        step_ = Step::kSettle;
        step_since_s_ = t_s;
      } else {
        out.qdot_radps = o.qdot_radps;
      }
      break;
    }
    case Step::kSettle:
      if (t_s - step_since_s_ >= cfg_.centre_scan_settle_s()) {
        step_ = Step::kAverage;
        step_since_s_ = t_s;
        sum_ = Sums();
      }
      break;
    case Step::kAverage:
      sum_.y[0] += current_a(0);                 // the slew
      sum_.y[1] += current_a(1) + current_a(2);  // the shoulder and the elbow (one plane)
      for (int a = 0; a < 2; ++a)
        sum_.s[a] += dir_[a].dot(tip - p_a_);
      ++sum_.n;
      if (t_s - step_since_s_ >= cfg_.centre_scan_average_s()) {
        for (int a = 0; a < 2; ++a) {
          s_m_[a].push_back(sum_.s[a] / sum_.n);
          y_[a].push_back(sum_.y[a] / sum_.n);
        }
        ++point_;
        step_ = Step::kMove;
        step_since_s_ = t_s;
        if (point_ >= points)
          return finish(out);
      }
      break;
  }
  out.detail = "centring: scanning";
  return out;
}

CentreScan::Output CentreScan::finish(Output out) {
  constexpr double kMinTStat = 6.0;
  state_ = State::kDone;
  out.state = state_;
  out.axis_a = p_a_;
  const double span = cfg_.centre_scan_span_m();
  const double margin = 0.1 * span;
  const char* names[2] = {"slew", "shoulder and elbow"};
  bool* found[2] = {&out.found_slew, &out.found_shoulder};
  double bottom[2] = {0, 0};
  out.detail = "centring:";
  for (int axis = 0; axis < 2; ++axis) {
    const auto v = fit_v(s_m_[axis], y_[axis], -span, span);
    char b[160];
    if (v && v->t_stat >= kMinTStat && v->slope > 0 && std::abs(v->bottom_m) <= span - margin) {
      bottom[axis] = v->bottom_m;
      *found[axis] = true;
      std::snprintf(b, sizeof b, " %s %+.2f mm (%.1f mA/mm, t %.1f)", names[axis],
                    v->bottom_m * 1e3, v->slope, v->t_stat);
    } else {
      std::snprintf(b, sizeof b, " %s not found (%s)", names[axis],
                    !v                                       ? "no fit"
                    : v->t_stat < kMinTStat || v->slope <= 0 ? "no significant V"
                                                             : "its bottom at the scan's end");
    }
    out.detail += b;
    if (axis == 0)
      out.detail += ",";
  }
  // The axis c: dir_a . (c - p) = bottom_a for each direction found.
  if (out.found_slew && out.found_shoulder) {
    Eigen::Matrix2d M;
    for (int a = 0; a < 2; ++a)
      for (int e = 0; e < 2; ++e)
        M(a, e) = dir_[a].dot(basis_[e]);
    if (std::abs(M.determinant()) > 0.2) {
      const Eigen::Vector2d x = M.inverse() * Eigen::Vector2d(bottom[0], bottom[1]);
      out.axis_a += x(0) * basis_[0] + x(1) * basis_[1];
      out.across_a = {basis_[0], basis_[1]};
      return out;
    }
    out.found_shoulder = false;  // nearly parallel: the slew's alone
  }
  for (int a = 0; a < 2; ++a) {
    if (*found[a]) {
      out.axis_a += bottom[a] * dir_[a];
      out.across_a = {dir_[a]};
    }
  }
  return out;
}

}  // namespace triton::arm
