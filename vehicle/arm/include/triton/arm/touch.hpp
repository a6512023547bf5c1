// The touch-off: the tool length found by pressing the tip onto a surface,
// rigid or through a spring (the knee of the currents).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "triton/arm/controller.hpp"
#include "triton/arm/kinematics.hpp"
#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// One reading of a touch-off's descent: the tip's believed height above the surface and the
// slew, shoulder and elbow currents.
struct TouchSample {
  double t_s = 0;
  double height_m = 0;
  std::array<double, 3> current_a{0, 0, 0};
};

// The knee of the currents where a spring begins to be pressed: the height h0 (m, in the
// samples' heights) that best explains every joint's current as b_j + a_j r(t), r the press
// max(0, h0 - height) through a first-order lag tau_s (the drive's current filter), by least
// squares over h0 in [lo_m, hi_m] (0.1 mm grid, then 0.01 mm). The fit uses the samples from
// 3 mm above hi_m (higher up, the V's flanks meeting the bar add a step of their own) down to
// 0.3 mm above stop_height_m (at the rigid stop). t_stat: the best-explained joint's slope
// over its standard error; slope_a_per_m its slope. Empty when fewer than 20 samples remain.
struct SpringKnee {
  double height_m = 0;
  double slope_a_per_m = 0;
  double t_stat = 0;
  int joint = 0;
};
std::optional<SpringKnee> fit_spring_knee(const std::vector<TouchSample>& samples,
                                          double stop_height_m, double tau_s, double lo_m,
                                          double hi_m);

// Touch-off (ArmConfig touch_*): from above a surface point p_a (normal n_a, out of the
// surface, in A) the tip goes down along -n_a at touch_speed_mps (J+, as the Controller) until
// one of the slew, shoulder and elbow currents stays above touch_current_a for
// touch_debounce_s: the surface stopped the arm. There the tip's believed height above the
// surface, h = n_a . (fk(q) - p_a), is what the tip is believed off relative to the detected
// surface along n_a; as a tool length along x_E: correction = h / (x_E . -n_a) (the tip is
// further along x_E than believed). kFailed: no contact within touch_overtravel_m below the
// surface, a contact further than touch_max_correction_m from it, a descent that stops 3 s
// without one (a joint at its limit), or x_E not pointing into the surface.
// On a spring (start(..., spring_travel_m > 0); the V tool on the valve handle, ArmConfig
// touch_on_valve, or the stab handle's spring, connector_touch): the descent goes on at
// touch_spring_speed_mps through the spring's press until its rigid stop holds the tip still
// with a current above touch_current_a; the surface is the stop less the spring's travel,
// and the knee of the currents against the believed
// height (fit_spring_knee), looked for within touch_spring_check_m of it, must show that the
// spring was pressed (kFailed: no knee, or one at the window's edge).
class TouchOff {
 public:
  enum class State { kIdle, kDescending, kDone, kFailed };
  struct Output {
    JointVec qdot_radps = JointVec::Zero();
    State state = State::kIdle;
    double height_m = 0;      // believed tip height above the surface, m
    double correction_m = 0;  // kDone: tool length correction along x_E, m
    std::string detail;
  };
  TouchOff(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // Begin at the hover point (tip above p_a); roll_rad: the wrist roll to keep; the descent
  // goes at most overtravel_m below p_a (negative: touch_overtravel_m; on a spring the caller
  // passes the depth that reaches the stop). spring_travel_m > 0: the surface is pressed
  // through a spring of that travel to a rigid stop (the V tool's, the stab handle's); 0: a
  // rigid surface (the pad).
  void start(const Eigen::Vector3d& p_a, const Eigen::Vector3d& n_a, double roll_rad,
             double overtravel_m = -1, double spring_travel_m = 0);
  // q: the joint estimate (nominal arm joints of the calibrated tip), current_a: motor currents.
  Output update(const JointVec& q, const JointVec& current_a, double t_s);
  State state() const { return state_; }
  // The point above p_a where the descent starts, in A.
  Eigen::Vector3d hover_a() const { return p_a_ + cfg_.touch_hover_m() * n_a_; }

 private:
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
  Output finish_on_spring(Output out, double into);
  // The contact h above the surface believed: kDone with the tool correction, or kFailed
  // beyond touch_max_correction_m; how: what measured it, for the detail.
  Output contact(Output out, double height_m, double into, const std::string& how);
  Controller slow_;    // the J+ controller at touch_speed_mps
  Controller spring_;  // and at touch_spring_speed_mps
  State state_ = State::kIdle;
  Eigen::Vector3d p_a_ = Eigen::Vector3d::Zero(), n_a_ = Eigen::Vector3d::UnitZ();
  double roll_rad_ = 0;
  double overtravel_m_ = 0;
  bool on_spring_ = false;
  double spring_travel_m_ = 0;        // on_spring_: the spring's travel to its stop, m
  std::vector<TouchSample> samples_;  // on a spring: the descent, for the knee
  std::array<double, 3> above_since_{-1, -1, -1};
  std::array<double, 3> above_height_m_{0, 0, 0};  // the height when the current rose, m
  static constexpr double kStallS = 3.0;           // no 0.5 mm of progress for this long: failed, s
  double lowest_m_ = 1e9, progress_s_ = -1e9;
};

}  // namespace triton::arm
