// The centring on a spring-mounted handle held in the jaws: a scan across its
// axis and the V fit of the joint currents.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "triton/arm/controller.hpp"
#include "triton/arm/kinematics.hpp"
#include "triton/arm/types.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// The knee of a V: the bottom s0 of y = b + a |s - s0| (a > 0) over s0 in [lo, hi] by least
// squares (a 0.05 mm grid, then 0.005 mm); t_stat: the slope a over its standard error.
struct VFit {
  double bottom_m = 0, slope = 0, t_stat = 0;
};
std::optional<VFit> fit_v(const std::vector<double>& s_m, const std::vector<double>& y, double lo_m,
                          double hi_m);

// The centring on a spring-mounted handle held in the closed jaws (ArmConfig.centre_scan_*):
// the tip is held still at points across the believed axis point p_a, along the sum of the
// directions the slew and the shoulder move the tip across the axis (from the Jacobian), each
// within +-centre_scan_span_m; at each point, after the settle, the slew current and the
// shoulder + elbow currents are averaged with the believed tip. The handle's spring pulls the
// tip towards the axis and the drive reports the current's size, so each joint's reading is a
// V whose bottom is where the pull has no component along its direction (fit_v); the two
// bottoms place the axis. kDone: axis_a, with found_* false for a V with no significant slope
// or its bottom at the scan's ends (that direction stays p_a's).
class CentreScan {
 public:
  enum class State { kIdle, kScanning, kDone };
  struct Output {
    JointVec qdot_radps = JointVec::Zero();
    State state = State::kIdle;
    Eigen::Vector3d axis_a = Eigen::Vector3d::Zero();
    bool found_slew = false, found_shoulder = false;  // the slew's V, the shoulder's
    // Orthonormal directions across the axis along which axis_a was measured (both: the
    // plane; one: that joint's direction; none: axis_a is p_a).
    std::vector<Eigen::Vector3d> across_a;
    std::string detail;
  };
  CentreScan(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // p_a: the believed axis at the height to scan; up_a: the stab's axis (up); roll kept;
  // q: the joints there (the directions the joints load).
  void start(const Eigen::Vector3d& p_a, const Eigen::Vector3d& up_a, double roll_rad,
             const JointVec& q);
  Output update(const JointVec& q, const JointVec& current_a, double t_s);
  State state() const { return state_; }

 private:
  Output finish(Output out);
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
  Controller ctl_;
  State state_ = State::kIdle;
  Eigen::Vector3d p_a_ = Eigen::Vector3d::Zero(), dir_[2], basis_[2];
  double roll_rad_ = 0;
  int point_ = 0;  // along the scan
  enum class Step { kMove, kSettle, kAverage } step_ = Step::kMove;
  double step_since_s_ = 0;
  struct Sums {
    double y[2] = {0, 0}, s[2] = {0, 0};
    int n = 0;
  } sum_;
  std::vector<double> s_m_[2], y_[2];          // [0] slew, [1] shoulder: offsets along dir_, m; A
  static constexpr double kMoveMaxS = 2.5;     // the move to a point, at most, s
  static constexpr double kAtPointM = 0.0005;  // believed within this of the point: there, m
};

}  // namespace triton::arm
