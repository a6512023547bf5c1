#include "triton/calibration/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/config.hpp"
#include "triton/control/allocation.hpp"

namespace triton::calibration {
namespace {

using triton::config::DynamicsManoeuvre;

int axis_index(DynamicsManoeuvre::Axis a) {
  switch (a) {
    case DynamicsManoeuvre::SURGE:
      return triton::control::kX;
    case DynamicsManoeuvre::SWAY:
      return triton::control::kY;
    case DynamicsManoeuvre::HEAVE:
      return triton::control::kZ;
    default:
      return triton::control::kYaw;
  }
}

const char* axis_label(int axis) {
  static const char* names[] = {"surge", "sway", "heave", "yaw"};
  return names[axis];
}

const char* speed_unit(int axis) {
  return axis == triton::control::kYaw ? "rad/s" : "m/s";
}

double max_twist(const triton::config::ControlConfig& c, int axis) {
  switch (axis) {
    case triton::control::kX:
      return c.x().max_twist();
    case triton::control::kY:
      return c.y().max_twist();
    case triton::control::kZ:
      return c.z().max_twist();
    default:
      return c.yaw().max_twist();
  }
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

template <class T>
const T& validated(const T& msg, const char* name) {
  try {
    triton::config::validate(msg, name);
  } catch (const triton::config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  return msg;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The recording.

void DynamicsRecording::add(const triton::hw::DvlVelocity& m) {
  const Eigen::Vector3d v(m.v_b_mps().x(), m.v_b_mps().y(), m.v_b_mps().z());
  if (m.bottom_lock() && v.allFinite() && std::isfinite(m.header().stamp_s()))
    dvl.push_back({m.header().stamp_s(), v});
}

void DynamicsRecording::add(const triton::hw::AhrsAttitude& m) {
  const double r = m.omega_b_radps().z();
  if (std::isfinite(r) && std::isfinite(m.header().stamp_s()))
    yaw_rate.push_back({m.header().stamp_s(), r});
}

void DynamicsRecording::add(const triton::hw::ThrusterSetpoints& m) {
  thrusters.push_back({m.header().stamp_s(), {m.setpoint().begin(), m.setpoint().end()}});
}

double DynamicsRecording::duration_s() const {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& s : dvl) {
    lo = std::min(lo, s.t_s);
    hi = std::max(hi, s.t_s);
  }
  return hi > lo ? hi - lo : 0.0;
}

// ---------------------------------------------------------------------------------------------
// The manoeuvre program.

ManoeuvreProgram::ManoeuvreProgram(const triton::config::DynamicsRunConfig& run,
                                   const triton::config::ControlConfig& control)
    : run_(validated(run, "DynamicsRunConfig")), cascade_(control) {
  double t = run_.settle_s();
  segments_.push_back({0.0, t, -1});
  for (int i = 0; i < run_.manoeuvre_size(); ++i) {
    const auto& m = run_.manoeuvre(i);
    const std::string field = "DynamicsRunConfig.manoeuvre[" + std::to_string(i) + "]";
    const int axis = axis_index(m.axis());
    const double limit = max_twist(control, axis);
    for (int j = 0; j < m.level_size(); ++j) {
      if (!(std::abs(m.level(j)) <= limit))
        throw std::invalid_argument(field + ".level[" + std::to_string(j) +
                                    "]: " + number(m.level(j)) + " " + speed_unit(axis) +
                                    " is above the controller's " + axis_label(axis) +
                                    " max_twist " + number(limit));
    }
    if (m.sine_cycles() > 0 && m.sine_amplitude() > limit)
      throw std::invalid_argument(field + ".sine_amplitude: " + number(m.sine_amplitude()) + " " +
                                  speed_unit(axis) + " is above the controller's " +
                                  axis_label(axis) + " max_twist " + number(limit));
    const double len = m.level_size() * m.hold_s() +
                       (m.sine_amplitude() > 0 ? m.sine_cycles() * m.sine_period_s() : 0.0);
    if (!(len > 0))
      throw std::invalid_argument(field + ": no levels and no sine cycles: nothing to fly");
    segments_.push_back({t, t + len, i});
    t += len;
    segments_.push_back({t, t + run_.settle_s(), -1});
    t += run_.settle_s();
  }
  duration_s_ = t;
}

double ManoeuvreProgram::twist_at(const DynamicsManoeuvre& m, double since_s) const {
  const double steps_s = m.level_size() * m.hold_s();
  if (since_s < steps_s) {
    const int k = std::clamp(static_cast<int>(since_s / m.hold_s()), 0, m.level_size() - 1);
    return m.level(k);
  }
  return m.sine_amplitude() * std::sin(2.0 * M_PI * (since_s - steps_s) / m.sine_period_s());
}

ManoeuvreOutput ManoeuvreProgram::update(const ManoeuvreInputs& in, double t_s) {
  // Dead reckoning: the DVL's velocity over the seabed, turned into W with the AHRS heading.
  for (const auto& m : in.ahrs) {
    yaw_rad_ = m.yaw_rad();
    pitch_rad_ = m.pitch_rad();
    r_radps_ = m.omega_b_radps().z();
    q_radps_ = m.omega_b_radps().y();
    have_ahrs_ = true;
  }
  for (const auto& m : in.depth) {
    depth_m_ = m.depth_m();
    have_depth_ = true;
  }
  for (const auto& m : in.dvl) {
    if (!m.bottom_lock())
      continue;
    const double t = m.header().stamp_s();
    if (have_dvl_ && t > last_dvl_t_s_) {
      const double c = std::cos(yaw_rad_), s = std::sin(yaw_rad_);
      const double dt = t - last_dvl_t_s_;
      xy_w_ += dt * Eigen::Vector2d(c * v_b_.x() - s * v_b_.y(), s * v_b_.x() + c * v_b_.y());
    }
    v_b_ = Eigen::Vector3d(m.v_b_mps().x(), m.v_b_mps().y(), m.v_b_mps().z());
    last_dvl_t_s_ = t;
    have_dvl_ = true;
  }

  ManoeuvreOutput out;
  const auto n = cascade_.allocator().size();
  auto zero = [&](const char* segment) {
    out.thrusters.mutable_header()->set_stamp_s(t_s);
    for (std::size_t i = 0; i < n; ++i)
      out.thrusters.add_setpoint(0.0);
    out.segment = segment;
  };
  if (!started_) {
    if (!(have_dvl_ && have_ahrs_ && have_depth_)) {
      zero("waiting for DVL, AHRS and depth");
      return out;
    }
    started_ = true;
    t0_s_ = t_s;
    start_ = Eigen::Vector4d(xy_w_.x(), xy_w_.y(), depth_m_, yaw_rad_);
  }
  out.started = true;
  const double since = t_s - t0_s_;
  if (since >= duration_s_) {
    out.done = true;
    zero("done");
    return out;
  }
  const auto seg = std::find_if(segments_.begin(), segments_.end(),
                                [&](const Segment& s) { return since < s.end_s; });
  auto req = triton::control::Request::pose_4dof(start_, "dynamics hold");
  out.segment = "settle";
  if (seg != segments_.end() && seg->manoeuvre >= 0) {
    const auto& m = run_.manoeuvre(seg->manoeuvre);
    const int axis = axis_index(m.axis());
    const double rel = since - seg->start_s;
    if (m.open_loop()) {
      // The force that held the vehicle in the last settle (the real W - B on heave, not the
      // drawing's) plus the drawing's drag at the requested speed, without feedback on this
      // axis: the thrust then carries none of the DVL's noise.
      Eigen::Vector4d v = Eigen::Vector4d::Zero();
      v(axis) = twist_at(m, rel);
      req.mode[static_cast<std::size_t>(axis)] = triton::control::AxisMode::kWrench;
      req.wrench(axis) = hold_wrench_(axis) + cascade_.model_feedforward(v)(axis) -
                         cascade_.model_feedforward(Eigen::Vector4d::Zero())(axis);
    } else {
      // Closed loop on the pose, along the path the requested speed traces from the start:
      // the axis moves at that speed, and what the controller cannot follow (a buoyant
      // vehicle rises more easily than it dives) does not add up from step to step. Surge and
      // sway follow a straight line along x_B or y_B of the start heading.
      if (path_segment_ != seg - segments_.begin()) {
        path_segment_ = seg - segments_.begin();
        path_offset_ = 0.0;
        path_t_s_ = t_s;
      }
      path_offset_ += twist_at(m, rel) * std::max(t_s - path_t_s_, 0.0);
      path_t_s_ = t_s;
      if (axis == triton::control::kZ || axis == triton::control::kYaw) {
        req.pose(axis) = start_(axis) + path_offset_;
      } else {
        const double c = std::cos(start_(3)), s = std::sin(start_(3));
        const Eigen::Vector2d along =
            axis == triton::control::kX ? Eigen::Vector2d(c, s) : Eigen::Vector2d(-s, c);
        req.pose(0) = start_(0) + path_offset_ * along.x();
        req.pose(1) = start_(1) + path_offset_ * along.y();
      }
    }
    out.segment =
        std::string(axis_label(axis)) + (rel < m.level_size() * m.hold_s() ? " steps" : " sine");
    req.manoeuvre = "dynamics " + out.segment;
  }
  triton::control::VehicleState est;
  est.p_w_b_m = Eigen::Vector3d(xy_w_.x(), xy_w_.y(), depth_m_);
  est.yaw_rad = yaw_rad_;
  est.twist_b = Eigen::Vector4d(v_b_.x(), v_b_.y(), v_b_.z(), r_radps_);
  est.pitch_rad = pitch_rad_;
  est.pitch_rate_radps = q_radps_;
  const auto o = cascade_.update(req, est, t_s);
  // The mean wrench over the second half of each settle: what holds the vehicle still.
  if (seg != segments_.end() && seg->manoeuvre < 0) {
    if (since < 0.5 * (seg->start_s + seg->end_s)) {
      hold_sum_.setZero();
      hold_n_ = 0;
    } else {
      hold_sum_ += o.wrench_request;
      ++hold_n_;
      hold_wrench_ = hold_sum_ / hold_n_;
    }
  }
  triton::control::to_setpoints(o, t_s, &out.thrusters);
  return out;
}

// ---------------------------------------------------------------------------------------------
// The fit.

namespace {

// Running integral of a sampled signal by the trapezoid rule, at the samples.
std::vector<double> cumulative(const std::vector<double>& t, const std::vector<double>& x) {
  std::vector<double> c(t.size(), 0.0);
  for (std::size_t k = 1; k < t.size(); ++k)
    c[k] = c[k - 1] + 0.5 * (x[k] + x[k - 1]) * (t[k] - t[k - 1]);
  return c;
}

// The thrusters' commanded force through a first-order lag, split into its forward (>= 0) and
// reverse (< 0) parts, with their running integrals evaluable at any time.
class ForceIntegrals {
 public:
  ForceIntegrals(const std::vector<DynamicsRecording::Setpoints>& sp,
                 const std::vector<double>& max_n, double tau_s)
      : tau_(tau_s) {
    const std::size_t n = max_n.size();
    t_.reserve(sp.size());
    for (const auto& s : sp)
      t_.push_back(s.t_s);
    for (int part = 0; part < 2; ++part) {
      auto& target = target_[part];
      auto& f0 = f0_[part];
      auto& c0 = c0_[part];
      target.assign(sp.size(), std::vector<double>(n, 0.0));
      f0.assign(sp.size(), std::vector<double>(n, 0.0));
      c0.assign(sp.size(), std::vector<double>(n, 0.0));
      for (std::size_t k = 0; k < sp.size(); ++k)
        for (std::size_t i = 0; i < n; ++i) {
          const double f =
              triton::control::ThrusterAllocator::force_from_setpoint(sp[k].setpoint[i], max_n[i]);
          target[k][i] = part == 0 ? std::max(f, 0.0) : std::min(f, 0.0);
        }
      for (std::size_t k = 1; k < sp.size(); ++k) {
        const double dt = t_[k] - t_[k - 1];
        for (std::size_t i = 0; i < n; ++i) {
          const auto [f, c] = advance(target[k - 1][i], f0[k - 1][i], dt);
          f0[k][i] = f;
          c0[k][i] = c0[k - 1][i] + c;
        }
      }
    }
  }
  // Integral of thruster i's forward (part 0) or reverse (part 1) force from the first set-
  // point to t, N s.
  double at(int part, std::size_t i, double t) const {
    if (t_.empty() || t <= t_.front())
      return 0.0;
    const auto it = std::upper_bound(t_.begin(), t_.end(), t);
    const auto k = static_cast<std::size_t>(it - t_.begin()) - 1;
    return c0_[part][k][i] + advance(target_[part][k][i], f0_[part][k][i], t - t_[k]).second;
  }

 private:
  // Force after dt from f0 toward target, and its integral over dt.
  std::pair<double, double> advance(double target, double f0, double dt) const {
    if (tau_ <= 0.0)
      return {target, target * dt};
    const double e = std::exp(-dt / tau_);
    return {target + (f0 - target) * e, target * dt + (f0 - target) * tau_ * (1.0 - e)};
  }
  double tau_;
  std::vector<double> t_;
  std::vector<std::vector<double>> target_[2], f0_[2], c0_[2];
};

// One axis's samples and their windows.
struct AxisData {
  int axis = 0;
  std::vector<double> t, v, c_v, c_vv;  // time, velocity, integrals of v and |v| v
  // Each window's equation is averaged over its copies shifted by -shift..+shift samples: the
  // same centred smoothing of every term, so the DVL's noise in the velocity change shrinks and
  // the equation still holds.
  std::size_t shift = 0;
  struct Window {
    std::size_t k0, k1;
  };
  std::vector<Window> windows;
  int excited = 0;  // windows with |v| above min_speed
};

AxisData axis_data(int axis, const DynamicsRecording& rec,
                   const triton::config::DynamicsIdentificationConfig& cfg) {
  const double window_s = cfg.window_s(), min_speed = cfg.min_speed();
  AxisData d;
  d.axis = axis;
  std::vector<double> t, v;
  if (axis == triton::control::kYaw) {
    for (const auto& s : rec.yaw_rate) {
      t.push_back(s.t_s);
      v.push_back(s.r_radps);
    }
  } else {
    for (const auto& s : rec.dvl) {
      t.push_back(s.t_s);
      v.push_back(s.v_b_mps(axis));
    }
  }
  // Spikes: a sample far from the median of its four neighbours.
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (cfg.spike_threshold() > 0 && k >= 2 && k + 2 < v.size()) {
      double nb[4] = {v[k - 2], v[k - 1], v[k + 1], v[k + 2]};
      std::sort(nb, nb + 4);
      if (std::abs(v[k] - 0.5 * (nb[1] + nb[2])) > cfg.spike_threshold())
        continue;
    }
    d.t.push_back(t[k]);
    d.v.push_back(v[k]);
  }
  // The quadratic term from the velocity averaged over velocity_smoothing_s: of a noisy
  // velocity x = v + e, x |x| is biased by ~2 sigma |v| near zero, a linear term in disguise.
  std::vector<double> vv(d.v.size());
  {
    const double half = 0.5 * cfg.velocity_smoothing_s();
    std::size_t lo = 0, hi = 0;
    double sum = 0;
    for (std::size_t k = 0; k < d.v.size(); ++k) {
      while (hi < d.v.size() && d.t[hi] <= d.t[k] + half)
        sum += d.v[hi++];
      while (d.t[lo] < d.t[k] - half)
        sum -= d.v[lo++];
      const double vs = sum / static_cast<double>(hi - lo);
      vv[k] = std::abs(vs) * vs;
    }
  }
  d.c_v = cumulative(d.t, d.v);
  d.c_vv = cumulative(d.t, vv);
  if (d.t.size() < 3)
    return d;
  // The typical sample period; a window may not span a gap of more than three of them.
  std::vector<double> dts;
  for (std::size_t k = 1; k < d.t.size(); ++k)
    dts.push_back(d.t[k] - d.t[k - 1]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
  const double period = dts[dts.size() / 2];
  const std::size_t J = d.shift =
      static_cast<std::size_t>(std::lround(0.5 * cfg.velocity_smoothing_s() / period));
  std::size_t k1 = 0;
  for (std::size_t k0 = J; k0 < d.t.size(); ++k0) {
    k1 = std::max(k1, k0 + 1);
    while (k1 < d.t.size() && d.t[k1] - d.t[k0] < window_s - 0.5 * period)
      ++k1;
    if (k1 + J >= d.t.size())
      break;
    bool gap = false;
    double vmax = 0.0;
    for (std::size_t k = k0 - J + 1; k <= k1 + J; ++k) {
      gap = gap || d.t[k] - d.t[k - 1] > 3.0 * period;
      vmax = std::max(vmax, std::abs(d.v[k]));
    }
    if (gap)
      continue;
    d.windows.push_back({k0, k1});
    if (vmax > min_speed)
      ++d.excited;
  }
  return d;
}

}  // namespace

DynamicsIdentifier::DynamicsIdentifier(const triton::config::DynamicsIdentificationConfig& config,
                                       const triton::config::ControlConfig& control)
    : cfg_(validated(config, "DynamicsIdentificationConfig")),
      control_(validated(control, "ControlConfig")) {
  // The allocator checks the thrusters' geometry.
  triton::control::ThrusterAllocator check(triton::control::thrusters_from_config(control_));
  (void)check;
}

triton::config::DynamicsCalibration DynamicsIdentifier::identify(
    const DynamicsRecording& rec_in) const {
  using triton::control::kYaw;
  using triton::control::kZ;
  DynamicsRecording rec = rec_in;
  auto by_time = [](const auto& a, const auto& b) { return a.t_s < b.t_s; };
  std::stable_sort(rec.dvl.begin(), rec.dvl.end(), by_time);
  std::stable_sort(rec.yaw_rate.begin(), rec.yaw_rate.end(), by_time);
  std::stable_sort(rec.thrusters.begin(), rec.thrusters.end(), by_time);
  const triton::control::ThrusterAllocator alloc(triton::control::thrusters_from_config(control_));
  const std::size_t n = alloc.size();
  if (rec.thrusters.empty())
    throw CalibrationError("the recording has no thruster set-points (hw.thrusters)");
  if (rec.dvl.size() < 10)
    throw CalibrationError("the recording has " + std::to_string(rec.dvl.size()) +
                           " DVL velocities with bottom lock (hw.dvl); a fit needs a run of them");
  if (rec.yaw_rate.size() < 10)
    throw CalibrationError("the recording has " + std::to_string(rec.yaw_rate.size()) +
                           " AHRS rates (hw.ahrs); a fit needs a run of them");
  for (const auto& s : rec.thrusters)
    if (s.setpoint.size() != n)
      throw CalibrationError("a thruster set-point at t = " + number(s.t_s) + " s has " +
                             std::to_string(s.setpoint.size()) + " values; control.pbtxt has " +
                             std::to_string(n) + " thrusters");

  std::vector<double> max_n(n), rev_drawing(n);
  for (std::size_t i = 0; i < n; ++i) {
    max_n[i] = alloc.thrusters()[i].max_thrust_n;
    rev_drawing[i] = alloc.thrusters()[i].reverse_ratio;
  }
  const ForceIntegrals forces(rec.thrusters, max_n, cfg_.thruster_time_constant_s());
  const Eigen::MatrixXd& B = alloc.matrix();  // 4 x n: X Y Z N per unit force

  // Units: thrusters with the same column act alike on the four axes, so the motion cannot
  // tell them apart; they share one gain.
  std::vector<int> unit_of(n, -1);
  std::vector<std::vector<std::size_t>> units;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t u = 0; u < units.size() && unit_of[i] < 0; ++u)
      if ((B.col(static_cast<Eigen::Index>(units[u][0])) - B.col(static_cast<Eigen::Index>(i)))
              .norm() < 1e-6)
        unit_of[i] = static_cast<int>(u);
    if (unit_of[i] < 0) {
      unit_of[i] = static_cast<int>(units.size());
      units.push_back({});
    }
    units[static_cast<std::size_t>(unit_of[i])].push_back(i);
  }
  const std::size_t nu = units.size();
  auto b_of = [&](int axis, std::size_t u) {
    return B(axis, static_cast<Eigen::Index>(units[u][0]));
  };

  // Each thruster's forward and reverse force integrals over the whole run decide whether its
  // reverse thrust was exercised.
  const double t_end = rec.thrusters.back().t_s;
  std::vector<bool> reverse_fit(nu, false);
  for (std::size_t u = 0; u < nu; ++u) {
    double fwd = 0, rev = 0;
    for (auto i : units[u]) {
      fwd += forces.at(0, i, t_end);
      rev += -forces.at(1, i, t_end);
    }
    reverse_fit[u] = rev > 0 && rev >= cfg_.min_reverse_share() * std::max(fwd, 1e-9);
  }

  // Groups: axes joined by the units that drive them.
  std::vector<int> axis_group(4, -1), unit_group(nu, -1);
  int groups = 0;
  for (int a0 = 0; a0 < 4; ++a0) {
    if (axis_group[static_cast<std::size_t>(a0)] >= 0)
      continue;
    std::vector<int> todo{a0};
    axis_group[static_cast<std::size_t>(a0)] = groups;
    while (!todo.empty()) {
      const int a = todo.back();
      todo.pop_back();
      for (std::size_t u = 0; u < nu; ++u) {
        if (std::abs(b_of(a, u)) < 1e-9 || unit_group[u] >= 0)
          continue;
        unit_group[u] = groups;
        for (int a2 = 0; a2 < 4; ++a2)
          if (axis_group[static_cast<std::size_t>(a2)] < 0 && std::abs(b_of(a2, u)) > 1e-9) {
            axis_group[static_cast<std::size_t>(a2)] = groups;
            todo.push_back(a2);
          }
      }
    }
    ++groups;
  }

  std::vector<AxisData> data;
  for (int a = 0; a < 4; ++a) {
    static const char* symbol[] = {"u", "v", "w", "r"};
    data.push_back(axis_data(a, rec, cfg_));
    const auto& d = data.back();
    if (d.excited < static_cast<int>(cfg_.min_excited_windows()))
      throw CalibrationError(std::string("the recording has no ") + axis_label(a) +
                             " manoeuvre: |" + symbol[a] + "| is over " + number(cfg_.min_speed()) +
                             " " + speed_unit(a) + " in " + std::to_string(d.excited) +
                             " windows of " + number(cfg_.window_s()) + " s, " +
                             std::to_string(cfg_.min_excited_windows()) + " needed");
  }

  triton::config::DynamicsCalibration out;
  auto* model = out.mutable_model();
  std::vector<double> gain(nu, 1.0), gain_sigma(nu, 0.0), rev(nu, 0.0), rev_sigma(nu, 0.0);
  for (std::size_t u = 0; u < nu; ++u)
    rev[u] = rev_drawing[units[u][0]];
  std::vector<triton::config::DynamicsAxisFit> fits(4);

  for (int g = 0; g < groups; ++g) {
    std::vector<int> axes;
    for (int a = 0; a < 4; ++a)
      if (axis_group[static_cast<std::size_t>(a)] == g)
        axes.push_back(a);
    std::vector<std::size_t> gunits;
    for (std::size_t u = 0; u < nu; ++u)
      if (unit_group[u] == g)
        gunits.push_back(u);
    if (gunits.empty())
      throw CalibrationError(std::string("no thruster drives ") + axis_label(axes[0]));
    // Parameters: per axis m, d1, d2 and a constant force (W - B on heave; on the others the
    // net weight's share through the trim's pitch and roll, or a tether's pull: left out, a
    // fraction of a newton against the few newtons of drag at the slowest steps went into the
    // damping); per unit a reverse gain where its reverse was exercised; the forward gains'
    // departures from the drawing, summing to zero.
    std::map<int, int> col_m, col_d1, col_d2, col_offset;
    int cols = 0;
    for (int a : axes) {
      col_m[a] = cols++;
      col_d1[a] = cols++;
      col_d2[a] = cols++;
      col_offset[a] = cols++;
    }
    std::map<std::size_t, int> col_rev;
    for (auto u : gunits)
      if (reverse_fit[u])
        col_rev[u] = cols++;
    const int k = static_cast<int>(gunits.size());
    const int col_delta = cols;
    cols += k - 1;  // gain_u = 1 + delta_u (u < k-1), gain_{k-1} = 1 - sum delta

    std::size_t rows = 0;
    for (int a : axes)
      rows += data[static_cast<std::size_t>(a)].windows.size();
    std::vector<int> row_axis(rows);
    // The window equations from a set of velocity series (the measured ones, or the model's
    // simulated ones for the instruments).
    auto build = [&](const std::vector<AxisData>& series, Eigen::MatrixXd* A_out,
                     Eigen::VectorXd* b_out) {
      Eigen::MatrixXd& A = *A_out;
      Eigen::VectorXd& b = *b_out;
      A = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows), cols);
      b = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(rows));
      Eigen::Index r = 0;
      for (int a : axes) {
        const auto& d = series[static_cast<std::size_t>(a)];
        for (const auto& w : d.windows) {
          // m dv - d1 int v - d2 int |v|v - f0 dt - sum b (gain F+ + rev F-) = 0, averaged
          // over the window's shifted copies.
          const auto J = static_cast<long>(d.shift);
          const double nshift = static_cast<double>(2 * J + 1);
          double dv = 0, iv = 0, ivv = 0, dt = 0;
          std::vector<double> fp(static_cast<std::size_t>(k), 0.0), fm(fp);
          for (long sh = -J; sh <= J; ++sh) {
            const auto k0 = static_cast<std::size_t>(static_cast<long>(w.k0) + sh);
            const auto k1 = static_cast<std::size_t>(static_cast<long>(w.k1) + sh);
            const double t0 = d.t[k0], t1 = d.t[k1];
            dv += (d.v[k1] - d.v[k0]) / nshift;
            iv += (d.c_v[k1] - d.c_v[k0]) / nshift;
            ivv += (d.c_vv[k1] - d.c_vv[k0]) / nshift;
            dt += (t1 - t0) / nshift;
            for (int j = 0; j < k; ++j)
              for (auto i : units[gunits[static_cast<std::size_t>(j)]]) {
                fp[static_cast<std::size_t>(j)] +=
                    (forces.at(0, i, t1) - forces.at(0, i, t0)) / nshift;
                fm[static_cast<std::size_t>(j)] +=
                    (forces.at(1, i, t1) - forces.at(1, i, t0)) / nshift;
              }
          }
          A(r, col_m[a]) = dv;
          A(r, col_d1[a]) = -iv;
          A(r, col_d2[a]) = -ivv;
          A(r, col_offset[a]) = -dt;
          double rhs = 0.0;
          for (int j = 0; j < k; ++j) {
            const auto u = gunits[static_cast<std::size_t>(j)];
            const double bu = b_of(a, u);
            const double p = fp[static_cast<std::size_t>(j)], m = fm[static_cast<std::size_t>(j)];
            rhs += bu * p;  // the drawing's forward gain
            if (j < k - 1)
              A(r, col_delta + j) -= bu * p;
            else
              for (int jj = 0; jj < k - 1; ++jj)
                A(r, col_delta + jj) += bu * p;
            if (reverse_fit[u])
              A(r, col_rev[u]) = -bu * m;
            else
              rhs += bu * rev[u] * m;
          }
          b(r) = rhs;
          row_axis[static_cast<std::size_t>(r)] = a;
          ++r;
        }
      }
    };
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    build(data, &A, &b);
    // Columns to unit norm for the conditioning; rows weighted by each axis's residual (the
    // axes' equations are in N s and N m s), two passes.
    Eigen::VectorXd scale = A.colwise().norm().transpose();
    for (Eigen::Index c = 0; c < cols; ++c)
      if (!(scale(c) > 0))
        throw CalibrationError(std::string("the recording does not excite every parameter of ") +
                               axis_label(axes[0]));
    // A damping term fitted with the wrong sign (> 0) is held at zero and the group refitted:
    // the recording could not separate it from the other (a small true term lost in the noise).
    std::set<int> pinned;
    Eigen::VectorXd theta;
    Eigen::MatrixXd cov;
    std::map<int, double> rms;
    std::map<int, double> oe_rms, v_rms;
    for (;;) {
      Eigen::VectorXd wrow = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(rows));
      // Pass 0 unweighted; pass 1 each axis weighted by its residual RMS; pass 2 the same without
      // the windows whose residual is over outlier_sigma of it.
      std::vector<bool> outlier(rows, false);
      for (int pass = 0; pass < 3; ++pass) {
        Eigen::MatrixXd As = wrow.asDiagonal() * A * scale.cwiseInverse().asDiagonal();
        Eigen::VectorXd bs = wrow.asDiagonal() * b;
        // Held terms: a row that weighs theta_c = 0 far above the data.
        for (int c : pinned) {
          As.conservativeResize(As.rows() + 1, Eigen::NoChange);
          As.row(As.rows() - 1).setZero();
          As(As.rows() - 1, c) = 1e6;
          bs.conservativeResize(bs.size() + 1);
          bs(bs.size() - 1) = 0.0;
        }
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(As, Eigen::ComputeThinU | Eigen::ComputeThinV);
        const Eigen::VectorXd sv = svd.singularValues();
        // Singular values come sorted, largest first.
        const Eigen::Index ns = sv.size();
        if (ns == 0 || !(sv(ns - 1) > 1e-9 * sv(0)))
          throw CalibrationError(std::string("the recording's manoeuvres do not separate the ") +
                                 axis_label(axes[0]) +
                                 " parameters (the fit is singular): fly steps at several speeds "
                                 "in both directions");
        const Eigen::VectorXd ts = svd.solve(bs);
        theta = scale.cwiseInverse().asDiagonal() * ts;
        for (int c : pinned)
          theta(c) = 0.0;
        const Eigen::VectorXd res = A * theta - b;
        // Covariance of theta from the weighted residual.
        const Eigen::VectorXd wres = wrow.asDiagonal() * res;
        const double used = static_cast<double>(std::count(outlier.begin(), outlier.end(), false));
        const double s2 = wres.squaredNorm() / std::max(used - cols, 1.0);
        const Eigen::MatrixXd vinv = sv.cwiseInverse().cwiseAbs2().asDiagonal();
        cov = scale.cwiseInverse().asDiagonal() * svd.matrixV() * vinv * svd.matrixV().transpose() *
              scale.cwiseInverse().asDiagonal() * s2;
        std::map<int, double> ss;
        std::map<int, int> cnt;
        for (std::size_t i = 0; i < rows; ++i) {
          if (outlier[i])
            continue;
          ss[row_axis[i]] += res(static_cast<Eigen::Index>(i)) * res(static_cast<Eigen::Index>(i));
          ++cnt[row_axis[i]];
        }
        for (int a : axes)
          rms[a] = std::sqrt(ss[a] / std::max(cnt[a], 1));
        for (std::size_t i = 0; i < rows; ++i) {
          const double ra = std::max(rms[row_axis[i]], 1e-12);
          if (pass >= 1)
            outlier[i] = std::abs(res(static_cast<Eigen::Index>(i))) > cfg_.outlier_sigma() * ra;
          wrow(static_cast<Eigen::Index>(i)) = outlier[i] ? 0.0 : 1.0 / ra;
        }
      }
      // Output error: least squares in the equations above takes the DVL's noise into its
      // regressors (the velocity change, int v, int |v|v) and, on a closed-loop axis, into the
      // thrust through the controller's feedback; that biases it, most visibly the split of the
      // damping into its linear and quadratic terms. From that start, Levenberg-Marquardt fits the
      // parameters so the model, driven by the recorded thrust, simulates the measured velocities:
      // the noise is then in the output only.
      if (cfg_.output_error_iterations() > 0) {
        // The thrust integrals on a fine grid between each axis's samples: the part fixed by the
        // drawing, and one basis per thrust parameter (forward share, reverse gain).
        struct Grid {
          std::vector<double> h, known;            // substep length, fixed thrust integral
          std::vector<std::vector<double>> basis;  // per column of theta (empty: none)
          std::vector<std::size_t> sample_end;     // last substep index of each sample interval
        };
        std::map<int, Grid> grid;
        for (int a : axes) {
          const auto& d = data[static_cast<std::size_t>(a)];
          Grid& gr = grid[a];
          gr.basis.assign(static_cast<std::size_t>(cols), {});
          for (std::size_t kk = 1; kk < d.t.size(); ++kk) {
            const double t0 = d.t[kk - 1], t1 = d.t[kk];
            const int nsub = std::max(1, static_cast<int>(std::ceil((t1 - t0) / 0.02)));
            for (int q = 0; q < nsub; ++q) {
              const double ta = t0 + (t1 - t0) * q / nsub, tb = t0 + (t1 - t0) * (q + 1) / nsub;
              gr.h.push_back(tb - ta);
              double known = 0.0;
              std::vector<double> col(static_cast<std::size_t>(cols), 0.0);
              for (int j = 0; j < k; ++j) {
                const auto u = gunits[static_cast<std::size_t>(j)];
                double fp = 0, fm = 0;
                for (auto i : units[u]) {
                  fp += forces.at(0, i, tb) - forces.at(0, i, ta);
                  fm += forces.at(1, i, tb) - forces.at(1, i, ta);
                }
                const double bu = b_of(a, u);
                known += bu * fp;
                if (j < k - 1)
                  col[static_cast<std::size_t>(col_delta + j)] += bu * fp;
                else
                  for (int jj = 0; jj < k - 1; ++jj)
                    col[static_cast<std::size_t>(col_delta + jj)] -= bu * fp;
                if (reverse_fit[u])
                  col[static_cast<std::size_t>(col_rev[u])] += bu * fm;
                else
                  known += bu * rev[u] * fm;
              }
              gr.known.push_back(known);
              for (int c = 0; c < cols; ++c)
                if (col[static_cast<std::size_t>(c)] != 0.0 ||
                    !gr.basis[static_cast<std::size_t>(c)].empty()) {
                  auto& bc = gr.basis[static_cast<std::size_t>(c)];
                  bc.resize(gr.h.size() - 1, 0.0);
                  bc.push_back(col[static_cast<std::size_t>(c)]);
                }
            }
            gr.sample_end.push_back(gr.h.size());
          }
          for (auto& bc : gr.basis)
            if (!bc.empty())
              bc.resize(gr.h.size(), 0.0);
        }
        // The simulated velocity at each sample (restarted from the measurement after a gap).
        auto simulate = [&](int a, const Eigen::VectorXd& th, std::vector<double>* sim_v) {
          const auto& d = data[static_cast<std::size_t>(a)];
          const Grid& gr = grid[a];
          const double m = th(col_m[a]), d1 = th(col_d1[a]), d2 = th(col_d2[a]);
          const double f0 = th(col_offset[a]);
          sim_v->assign(d.v.size(), 0.0);
          double v = d.v.empty() ? 0.0 : d.v[0];
          (*sim_v)[0] = v;
          std::size_t q = 0;
          for (std::size_t kk = 1; kk < d.t.size(); ++kk) {
            if (d.t[kk] - d.t[kk - 1] > 1.0)
              v = d.v[kk - 1];
            for (; q < gr.sample_end[kk - 1]; ++q) {
              double f = gr.known[q];
              for (int c = 0; c < cols; ++c)
                if (!gr.basis[static_cast<std::size_t>(c)].empty())
                  f += th(c) * gr.basis[static_cast<std::size_t>(c)][q];
              const double h = gr.h[q];
              v = (m * v + f + f0 * h) / (m - (d1 + d2 * std::abs(v)) * h);
            }
            (*sim_v)[kk] = v;
          }
        };
        std::map<int, double> wt;
        for (int a : axes)
          wt[a] = 1.0;
        auto residuals = [&](const Eigen::VectorXd& th) {
          std::vector<double> r;
          std::vector<double> sim;
          for (int a : axes) {
            simulate(a, th, &sim);
            const auto& d = data[static_cast<std::size_t>(a)];
            for (std::size_t kk = 1; kk < d.v.size(); ++kk)
              r.push_back((d.v[kk] - sim[kk]) * wt[a]);
          }
          return Eigen::Map<Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size())).eval();
        };
        auto reweight = [&](const Eigen::VectorXd& th) {
          std::vector<double> sim;
          for (int a : axes) {
            simulate(a, th, &sim);
            const auto& d = data[static_cast<std::size_t>(a)];
            double ss = 0, vv2 = 0;
            for (std::size_t kk = 1; kk < d.v.size(); ++kk) {
              ss += std::pow(d.v[kk] - sim[kk], 2);
              vv2 += d.v[kk] * d.v[kk];
            }
            const double n_s = static_cast<double>(std::max<std::size_t>(d.v.size() - 1, 1));
            oe_rms[a] = std::sqrt(ss / n_s);
            v_rms[a] = std::sqrt(vv2 / n_s);
            wt[a] = 1.0 / std::max(oe_rms[a], 1e-9);
          }
        };
        reweight(theta);
        Eigen::VectorXd th = theta;
        Eigen::VectorXd r0 = residuals(th);
        double cost = r0.squaredNorm(), lambda = 1e-3;
        Eigen::MatrixXd J(r0.size(), cols);
        // J^T J of the residuals at t (forward differences; held terms get no column and
        // `held` on the diagonal), with J and r left in *J_out.
        auto normal_matrix = [&](const Eigen::VectorXd& t, const Eigen::VectorXd& r,
                                 Eigen::MatrixXd* J_out, double held) {
          for (int c = 0; c < cols; ++c) {
            Eigen::VectorXd tp = t;
            const double step = 1e-6 * std::max(std::abs(t(c)), 1e-3);
            tp(c) += step;
            J_out->col(c) = (residuals(tp) - r) / step;
          }
          for (int c : pinned)
            J_out->col(c).setZero();
          Eigen::MatrixXd JtJ = J_out->transpose() * *J_out;
          for (int c : pinned)
            JtJ(c, c) = held;
          return JtJ;
        };
        for (unsigned it = 0; it < cfg_.output_error_iterations(); ++it) {
          const Eigen::MatrixXd JtJ = normal_matrix(th, r0, &J, 1.0);
          const Eigen::VectorXd grad = J.transpose() * r0;
          bool improved = false;
          for (int tries = 0; tries < 10 && !improved; ++tries) {
            Eigen::MatrixXd H = JtJ;
            H.diagonal() *= 1.0 + lambda;
            const Eigen::VectorXd delta = H.ldlt().solve(-grad);
            const Eigen::VectorXd tn = th + delta;
            // A step may not take a mass beyond half or twice the least-squares one (the output
            // error's valleys are long where the recording says little).
            bool ok = true;
            for (int a : axes)
              ok = ok && tn(col_m[a]) > 0.5 * theta(col_m[a]) &&
                   tn(col_m[a]) < 2.0 * theta(col_m[a]);
            const Eigen::VectorXd rn = ok ? residuals(tn) : r0;
            if (ok && rn.allFinite() && rn.squaredNorm() < cost) {
              const double rel = (cost - rn.squaredNorm()) / cost;
              th = tn;
              r0 = rn;
              cost = rn.squaredNorm();
              lambda = std::max(lambda / 10, 1e-9);
              improved = true;
              if (rel < 1e-9)
                it = cfg_.output_error_iterations();
            } else {
              lambda *= 10;
            }
          }
          if (!improved)
            break;
        }
        theta = th;
        reweight(theta);
        // Covariance from the output error's Jacobian (unit weight per axis).
        const Eigen::VectorXd rr = residuals(theta);
        const Eigen::MatrixXd JtJ = normal_matrix(theta, rr, &J, 1e12);
        const double dof = std::max<double>(static_cast<double>(rr.size()) - cols, 1.0);
        cov = JtJ.ldlt().solve(Eigen::MatrixXd::Identity(cols, cols)) * (rr.squaredNorm() / dof);
      }
      bool again = false;
      for (int a : axes) {
        const bool lin = theta(col_d1[a]) > 0, quad = theta(col_d2[a]) > 0;
        if (lin != quad && !pinned.count(lin ? col_d1[a] : col_d2[a])) {
          pinned.insert(lin ? col_d1[a] : col_d2[a]);
          again = true;
        }
      }
      if (!again)
        break;
    }
    auto sigma = [&](int c) { return std::sqrt(std::max(cov(c, c), 0.0)); };
    for (int a : axes) {
      const double m = theta(col_m[a]), d1 = theta(col_d1[a]), d2 = theta(col_d2[a]);
      const std::string what = axis_label(a);
      if (!(m > 0))
        throw CalibrationError(what + ": the fitted mass " + number(m) +
                               " is not positive: the recording does not excite its inertia");
      if (d1 > 0 || d2 > 0 || (d1 == 0 && d2 == 0))
        throw CalibrationError(what + ": the fitted damping (" + number(d1) + ", " + number(d2) +
                               ") is not a damping (> 0): fly steps at several speeds so linear "
                               "and quadratic terms separate");
      switch (a) {
        case triton::control::kX:
          model->set_mu_kg(m), model->set_xu(d1), model->set_xuu(d2);
          break;
        case triton::control::kY:
          model->set_mv_kg(m), model->set_yv(d1), model->set_yvv(d2);
          break;
        case kZ:
          model->set_mw_kg(m), model->set_zw(d1), model->set_zww(d2);
          model->set_w_minus_b_n(theta(col_offset[a]));
          break;
        default:
          model->set_ir_kgm2(m), model->set_nr(d1), model->set_nrr(d2);
      }
      auto& f = fits[static_cast<std::size_t>(a)];
      const auto& d = data[static_cast<std::size_t>(a)];
      f.set_axis(what);
      f.set_windows(static_cast<std::uint32_t>(d.windows.size()));
      if (oe_rms.count(a)) {
        f.set_residual_rms(oe_rms[a]);
        f.set_fit_ratio(v_rms[a] > 0 ? oe_rms[a] / v_rms[a] : 0.0);
      } else {
        double dv2 = 0;
        for (const auto& w : d.windows)
          dv2 += std::pow(d.v[w.k1] - d.v[w.k0], 2);
        const double dv_rms = std::sqrt(dv2 / std::max<std::size_t>(d.windows.size(), 1));
        f.set_residual_rms(rms[a] / m);
        f.set_fit_ratio(dv_rms > 0 ? rms[a] / m / dv_rms : 0.0);
      }
      if (pinned.count(col_d1[a]))
        f.set_held_at_zero("linear");
      if (pinned.count(col_d2[a]))
        f.set_held_at_zero("quadratic");
      f.set_mass_sigma_rel(sigma(col_m[a]) / m);
      f.set_linear_sigma_rel(d1 < 0 ? sigma(col_d1[a]) / -d1 : 0.0);
      f.set_quadratic_sigma_rel(d2 < 0 ? sigma(col_d2[a]) / -d2 : 0.0);
      if (a != kZ)
        f.set_offset(theta(col_offset[a]));
    }
    double last = 1.0, last_var = 0.0;
    for (int j = 0; j < k - 1; ++j) {
      const auto u = gunits[static_cast<std::size_t>(j)];
      gain[u] = 1.0 + theta(col_delta + j);
      gain_sigma[u] = sigma(col_delta + j);
      last -= theta(col_delta + j);
      for (int jj = 0; jj < k - 1; ++jj)
        last_var += cov(col_delta + j, col_delta + jj);
    }
    gain[gunits.back()] = last;
    gain_sigma[gunits.back()] = std::sqrt(std::max(last_var, 0.0));
    for (auto [u, c] : col_rev) {
      rev[u] = theta(c) / gain[u];
      rev_sigma[u] = sigma(c) / gain[u];
      if (!(rev[u] > 0.05 && rev[u] < 2.0))
        throw CalibrationError(alloc.thrusters()[units[u][0]].name + ": the fitted reverse ratio " +
                               number(rev[u]) + " is outside 0.05-2");
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(unit_of[i]);
    auto* t = out.add_thruster();
    t->set_name(alloc.thrusters()[i].name);
    if (!(gain[u] > 0))
      throw CalibrationError(t->name() + ": the fitted thrust share " + number(gain[u]) +
                             " is not positive");
    t->set_max_thrust_n(max_n[i] * gain[u]);
    t->set_max_thrust_sigma_n(max_n[i] * gain_sigma[u]);
    t->set_reverse_ratio(rev[u]);
    t->set_reverse_fitted(reverse_fit[u]);
    t->set_reverse_ratio_sigma(rev_sigma[u]);
  }
  for (auto& f : fits)
    *out.add_fit() = f;
  out.set_duration_s(rec.duration_s());
  // The file's own schema (ranges of every term): a fit outside it is not written.
  try {
    triton::config::DynamicsCalibration check = out;
    check.set_calibration_date("1970-01-01");
    triton::config::validate(check, "the fitted dynamics");
  } catch (const triton::config::ConfigError& e) {
    throw CalibrationError(std::string("the fit is out of range: ") + e.what());
  }
  return out;
}

}  // namespace triton::calibration
