#include <cmath>

#include "triton/arm/config.hpp"
#include "triton/arm/homing.hpp"

namespace triton::arm {

Homing::Homing(const triton::config::ArmConfig& cfg) : cfg_(cfg) {
  validate(cfg_);
}

void Homing::start(double t_s) {
  state_ = State::kRunning;
  t0_ = t_s;
  homed_.fill(false);
  above_since_.fill(-1);
  zero_.setZero();
}

Homing::Output Homing::update(const JointVec& reading_rad, const JointVec& current_a, double t_s) {
  Output out;
  out.state = state_;
  if (state_ != State::kRunning) {
    out.detail = state_ == State::kDone ? "homed" : "not running";
    return out;
  }
  bool all = true;
  for (int j = 0; j < kJoints; ++j) {
    const size_t k = static_cast<size_t>(j);
    if (homed_[k]) {
      continue;
    }
    const auto& jc = cfg_.joint(j);
    if (current_a(j) > cfg_.homing_current_a()) {
      if (above_since_[k] < 0) {
        above_since_[k] = t_s;
      }
      if (t_s - above_since_[k] >= cfg_.homing_debounce_s()) {
        homed_[k] = true;
        zero_(j) = (jc.home_to_max() ? jc.max_rad() : jc.min_rad()) - reading_rad(j);
        continue;
      }
    } else {
      above_since_[k] = -1;
    }
    all = false;
    const double v = std::min(cfg_.homing_speed_radps(), jc.max_speed_radps());
    out.qdot_radps(j) = jc.home_to_max() ? v : -v;
  }
  if (all) {
    state_ = State::kDone;
    out.qdot_radps.setZero();
    out.detail = "homed";
  } else if (t_s - t0_ > cfg_.homing_timeout_s()) {
    state_ = State::kFailed;
    out.qdot_radps.setZero();
    out.detail = "homing timeout: a joint never reached its limit current";
  } else {
    out.detail = "homing";
  }
  out.state = state_;
  return out;
}

}  // namespace triton::arm
