// Homing of the arm's joints against their limits by motor current.
#pragma once

#include <array>
#include <string>

#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// Homing: every joint is driven towards its homing limit until its motor
// current stays above the threshold (debounced); that reading then is the
// nominal limit angle: zero = limit - reading, q = reading + zero.
class Homing {
 public:
  enum class State { kIdle, kRunning, kDone, kFailed };
  struct Output {
    JointVec qdot_radps = JointVec::Zero();
    State state = State::kIdle;
    std::string detail;
  };
  explicit Homing(const triton::config::ArmConfig& cfg);
  void start(double t_s);
  Output update(const JointVec& reading_rad, const JointVec& current_a, double t_s);
  State state() const { return state_; }
  const JointVec& zero() const { return zero_; }
  // Homed before (the zeros kept across a restart of the vehicle's process while the arm's
  // driver, and so its relative encoders, kept running): done, with these zeros.
  void restore(const JointVec& zero) {
    zero_ = zero;
    state_ = State::kDone;
  }

 private:
  triton::config::ArmConfig cfg_;
  State state_ = State::kIdle;
  double t0_ = 0;
  std::array<bool, kJoints> homed_{};
  std::array<double, kJoints> above_since_{};
  JointVec zero_ = JointVec::Zero();
};

}  // namespace triton::arm
