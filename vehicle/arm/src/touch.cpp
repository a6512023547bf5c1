#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "triton/arm/config.hpp"
#include "triton/arm/touch.hpp"

namespace triton::arm {

namespace {
triton::config::ArmConfig slowed(triton::config::ArmConfig cfg, double speed_mps) {
  cfg.set_max_tip_speed_mps(speed_mps);
  return cfg;
}

// Least squares of y on [1, r] over the samples kept: residual sum of squares, slope, and the
// slope's standard error.
struct LineFit {
  double ss = 0, slope = 0, se = 0;
};
LineFit fit_line(const std::vector<double>& r, const std::vector<double>& y) {
  const double n = static_cast<double>(r.size());
  double sr = 0, sy = 0;
  for (std::size_t k = 0; k < r.size(); ++k) {
    sr += r[k];
    sy += y[k];
  }
  const double mr = sr / n, my = sy / n;
  double srr = 0, sry = 0, syy = 0;
  for (std::size_t k = 0; k < r.size(); ++k) {
    srr += (r[k] - mr) * (r[k] - mr);
    sry += (r[k] - mr) * (y[k] - my);
    syy += (y[k] - my) * (y[k] - my);
  }
  LineFit f;
  if (srr <= 0) {
    f.ss = syy;
    return f;
  }
  f.slope = sry / srr;
  f.ss = std::max(0.0, syy - f.slope * sry);
  f.se = std::sqrt(f.ss / std::max(1.0, n - 2) / srr);
  return f;
}
}  // namespace

std::optional<SpringKnee> fit_spring_knee(const std::vector<TouchSample>& samples,
                                          double stop_height_m, double tau_s, double lo_m,
                                          double hi_m) {
  constexpr double kStopMarginM = 0.0003, kAboveM = 0.003;
  std::vector<std::size_t> keep;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const double h = samples[k].height_m;
    if (h >= stop_height_m + kStopMarginM && h <= hi_m + kAboveM)
      keep.push_back(k);
  }
  if (keep.size() < 20 || !(hi_m > lo_m))
    return std::nullopt;
  // The press through the lag, for each sample in time order; the fit uses the kept ones.
  auto pressed = [&](double h0) {
    std::vector<double> r;
    r.reserve(keep.size());
    double f = 0;
    std::size_t next = 0;
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const double target = std::max(0.0, h0 - samples[k].height_m);
      const double dt = k == 0 ? 0.0 : samples[k].t_s - samples[k - 1].t_s;
      f = k == 0 || tau_s <= 0 ? target : f + (target - f) * (1.0 - std::exp(-dt / tau_s));
      if (next < keep.size() && keep[next] == k) {
        r.push_back(f);
        ++next;
      }
    }
    return r;
  };
  std::array<std::vector<double>, 3> y;
  for (int j = 0; j < 3; ++j)
    for (std::size_t k : keep)
      y[static_cast<std::size_t>(j)].push_back(samples[k].current_a[static_cast<std::size_t>(j)]);
  auto cost = [&](double h0, SpringKnee* knee) {
    const auto r = pressed(h0);
    double ss = 0;
    for (int j = 0; j < 3; ++j) {
      const LineFit f = fit_line(r, y[static_cast<std::size_t>(j)]);
      ss += f.ss;
      const double t = f.se > 0 ? f.slope / f.se : 0.0;
      if (knee && t > knee->t_stat) {
        knee->t_stat = t;
        knee->slope_a_per_m = f.slope;
        knee->joint = j;
      }
    }
    return ss;
  };
  double best = lo_m, best_ss = 1e300;
  auto scan = [&](double from, double to, double step) {
    for (double h0 = from; h0 <= to; h0 += step) {
      const double ss = cost(h0, nullptr);
      if (ss < best_ss) {
        best_ss = ss;
        best = h0;
      }
    }
  };
  scan(lo_m, hi_m, 1e-4);  // the grid, then finer about its best
  const double coarse = best;
  scan(std::max(lo_m, coarse - 2e-4), std::min(hi_m, coarse + 2e-4), 1e-5);
  SpringKnee knee;
  knee.height_m = best;
  cost(best, &knee);
  return knee;
}

TouchOff::TouchOff(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg),
      kin_(&kin),
      slow_(slowed(cfg, cfg.touch_speed_mps()), kin),
      spring_(slowed(cfg, cfg.touch_spring_speed_mps()), kin) {
  validate(cfg_);
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"touch_speed_mps", cfg_.touch_speed_mps()},
        {"touch_overtravel_m", cfg_.touch_overtravel_m()},
        {"touch_max_correction_m", cfg_.touch_max_correction_m()},
        {"touch_current_a", cfg_.touch_current_a()},
        {"touch_spring_travel_m", cfg_.touch_spring_travel_m()},
        {"touch_spring_speed_mps", cfg_.touch_spring_speed_mps()},
        {"touch_spring_check_m", cfg_.touch_spring_check_m()}}) {
    if (!(v > 0))
      throw std::invalid_argument(std::string(name) + ": " + std::to_string(v) + " is not > 0");
  }
  if (cfg_.touch_min_overtravel_m() > cfg_.touch_overtravel_m())
    throw std::invalid_argument(
        "touch_min_overtravel_m: " + std::to_string(cfg_.touch_min_overtravel_m()) +
        " is above touch_overtravel_m " + std::to_string(cfg_.touch_overtravel_m()));
}

void TouchOff::start(const Eigen::Vector3d& p_a, const Eigen::Vector3d& n_a, double roll_rad,
                     double overtravel_m, double spring_travel_m) {
  if (!(spring_travel_m >= 0))
    throw std::invalid_argument("TouchOff::start: spring_travel_m " +
                                std::to_string(spring_travel_m) + " is not >= 0");
  on_spring_ = spring_travel_m > 0;
  spring_travel_m_ = spring_travel_m;
  samples_.clear();
  overtravel_m_ = overtravel_m < 0 ? cfg_.touch_overtravel_m()
                  : on_spring_     ? overtravel_m
                                   : std::min(overtravel_m, cfg_.touch_overtravel_m());
  p_a_ = p_a;
  n_a_ = n_a.normalized();
  roll_rad_ = roll_rad;
  above_since_.fill(-1);
  above_height_m_.fill(0);
  lowest_m_ = 1e9;
  progress_s_ = -1e9;
  state_ = State::kDescending;
}

TouchOff::Output TouchOff::update(const JointVec& q, const JointVec& current_a, double t_s) {
  Output out;
  const Eigen::Isometry3d T_a_e = kin_->fk(q);
  out.height_m = n_a_.dot(T_a_e.translation() - p_a_);
  out.state = state_;
  if (state_ != State::kDescending) {
    out.detail = state_ == State::kIdle ? "not started" : "finished";
    return out;
  }
  auto fail = [&](const std::string& why) {
    state_ = State::kFailed;
    out.state = state_;
    out.qdot_radps.setZero();
    out.detail = why;
    return out;
  };
  const double into = T_a_e.linear().col(0).dot(-n_a_);  // x_E . -n: 1 pointing straight in
  if (into < 0.5) {
    return fail("touch-off: the tool points " + std::to_string(std::acos(std::min(1.0, into))) +
                " rad away from the surface normal");
  }
  if (on_spring_)
    samples_.push_back({t_s, out.height_m, {current_a(0), current_a(1), current_a(2)}});
  // Contact: a joint that moves the tip stalls against the surface (on a spring: against the
  // stop, the tip held still; the spring's press alone keeps it moving).
  constexpr double kStillM = 0.0003;
  for (int j = 0; j < 3; ++j) {
    const auto u = static_cast<size_t>(j);
    auto& since = above_since_[u];
    if (current_a(j) > cfg_.touch_current_a()) {
      if (since < 0 || (on_spring_ && above_height_m_[u] - out.height_m > kStillM)) {
        since = t_s;
        above_height_m_[u] = out.height_m;
      }
    } else {
      since = -1;
    }
    if (since >= 0 && t_s - since >= cfg_.touch_debounce_s()) {
      if (on_spring_)
        return finish_on_spring(out, into);
      return contact(out, out.height_m, into, cfg_.joint(j).name() + " current");
    }
  }
  Waypoint w;
  w.name = "touch_down";
  w.p_a = p_a_ - overtravel_m_ * n_a_;
  w.roll_rad = roll_rad_;
  w.tolerance_m = 0.0005;
  if (out.height_m < -overtravel_m_ + w.tolerance_m) {
    return fail("touch-off: no contact within " + std::to_string(overtravel_m_ * 1e3) +
                " mm below the surface believed");
  }
  // Progress: a descent held up without a contact (a joint at its limit) fails too.
  if (out.height_m < lowest_m_ - 0.0005) {
    lowest_m_ = out.height_m;
    progress_s_ = t_s;
  } else if (t_s - progress_s_ > kStallS) {
    return fail("touch-off: the descent stopped " + std::to_string(out.height_m * 1e3) +
                " mm above the surface believed without a contact (a joint at its limit?)");
  }
  out.qdot_radps = (on_spring_ ? spring_ : slow_).update(q, w).qdot_radps;
  out.detail = "touch-off: descending";
  return out;
}

TouchOff::Output TouchOff::finish_on_spring(Output out, double into) {
  out.qdot_radps.setZero();
  const double stop_m = out.height_m;
  // The press began about the spring's travel above the stop: the knee is looked for there.
  const double from_stop_m = stop_m + spring_travel_m_;
  const double window_m = cfg_.touch_spring_check_m();
  const auto knee = fit_spring_knee(samples_, stop_m, cfg_.touch_current_tau_s(),
                                    from_stop_m - window_m, from_stop_m + window_m);
  auto fail = [&](const std::string& why) {
    state_ = State::kFailed;
    out.state = state_;
    out.detail = why;
    return out;
  };
  constexpr double kMinTStat = 8.0;
  if (!knee || knee->t_stat < kMinTStat) {
    return fail("touch-off: the stop " + std::to_string(stop_m * 1e3) +
                " mm above the surface believed, but no spring's press in the currents before it" +
                (knee ? " (t " + std::to_string(knee->t_stat) + ")" : std::string()));
  }
  if (std::abs(knee->height_m - from_stop_m) > window_m - 2e-4) {
    return fail("touch-off: the press began " + std::to_string(knee->height_m * 1e3) +
                " mm above the surface believed, at the edge of touch_spring_check_m (" +
                std::to_string(window_m * 1e3) + " mm) from the stop less the spring's travel, " +
                std::to_string(from_stop_m * 1e3) + " mm");
  }
  // The stop, read at rest, less the travel measures the contact; the knee, read on the move
  // (at sea the docked vehicle moves under it), only confirms that the spring was pressed.
  return contact(out, from_stop_m, into,
                 "the spring's stop less its travel; the press began at " +
                     std::to_string(knee->height_m * 1e3) + " mm, " +
                     cfg_.joint(knee->joint).name() + " current, t " +
                     std::to_string(knee->t_stat));
}

TouchOff::Output TouchOff::contact(Output out, double height_m, double into,
                                   const std::string& how) {
  out.qdot_radps.setZero();
  out.height_m = height_m;
  if (std::abs(height_m) > cfg_.touch_max_correction_m()) {
    state_ = State::kFailed;
    out.state = state_;
    out.detail = "touch-off: contact " + std::to_string(height_m * 1e3) +
                 " mm from the surface believed (more than touch_max_correction_m " +
                 std::to_string(cfg_.touch_max_correction_m() * 1e3) + " mm)";
    return out;
  }
  state_ = State::kDone;
  out.state = state_;
  out.correction_m = height_m / into;
  out.detail = "touch-off: contact at " + std::to_string(height_m * 1e3) +
               " mm above the surface believed (" + how + "): tool " +
               std::to_string(out.correction_m * 1e3) + " mm";
  return out;
}

}  // namespace triton::arm
