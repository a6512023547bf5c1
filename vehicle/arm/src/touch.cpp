#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "triton/arm/arm.hpp"

namespace triton::arm {

namespace {
triton::config::ArmConfig slowed(triton::config::ArmConfig cfg) {
  cfg.set_max_tip_speed_mps(cfg.touch_speed_mps());
  return cfg;
}
}  // namespace

TouchOff::TouchOff(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin), slow_(slowed(cfg), kin) {
  validate(cfg_);
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"touch_speed_mps", cfg_.touch_speed_mps()},
        {"touch_overtravel_m", cfg_.touch_overtravel_m()},
        {"touch_max_correction_m", cfg_.touch_max_correction_m()},
        {"touch_current_a", cfg_.touch_current_a()}}) {
    if (!(v > 0))
      throw std::invalid_argument(std::string(name) + ": " + std::to_string(v) + " is not > 0");
  }
  if (cfg_.touch_min_overtravel_m() > cfg_.touch_overtravel_m())
    throw std::invalid_argument(
        "touch_min_overtravel_m: " + std::to_string(cfg_.touch_min_overtravel_m()) +
        " is above touch_overtravel_m " + std::to_string(cfg_.touch_overtravel_m()));
}

void TouchOff::start(const Eigen::Vector3d& p_a, const Eigen::Vector3d& n_a, double roll_rad,
                     double overtravel_m) {
  overtravel_m_ = overtravel_m < 0 ? cfg_.touch_overtravel_m()
                                   : std::min(overtravel_m, cfg_.touch_overtravel_m());
  p_a_ = p_a;
  n_a_ = n_a.normalized();
  roll_rad_ = roll_rad;
  above_since_.fill(-1);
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
  // Contact: a joint that moves the tip stalls against the surface.
  for (int j = 0; j < 3; ++j) {
    auto& since = above_since_[static_cast<size_t>(j)];
    if (current_a(j) > cfg_.touch_current_a()) {
      if (since < 0)
        since = t_s;
    } else {
      since = -1;
    }
    if (since >= 0 && t_s - since >= cfg_.touch_debounce_s()) {
      if (std::abs(out.height_m) > cfg_.touch_max_correction_m()) {
        return fail("touch-off: contact " + std::to_string(out.height_m * 1e3) +
                    " mm from the surface believed (more than touch_max_correction_m " +
                    std::to_string(cfg_.touch_max_correction_m() * 1e3) + " mm)");
      }
      state_ = State::kDone;
      out.state = state_;
      out.correction_m = out.height_m / into;
      out.detail = "touch-off: contact at " + std::to_string(out.height_m * 1e3) +
                   " mm above the surface believed (" + cfg_.joint(j).name() + " current): tool " +
                   std::to_string(out.correction_m * 1e3) + " mm";
      return out;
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
  out.qdot_radps = slow_.update(q, w).qdot_radps;
  out.detail = "touch-off: descending";
  return out;
}

}  // namespace triton::arm
