// The docking manoeuvre (paper section 4, design brief section 5): approach a waypoint in
// front of the panel within USBL accuracy; centre the panel in the front camera and collect
// vision updates; reach waypoints at dock_far_m and dock_near_m along x_P with the holonomic
// 4-DoF controller; push to seat the probes and keep pushing while docked; undock by
// reverse thrust and backing off. Every step has a timeout and a recovery; the vehicle
// decides it is docked from its own estimate (no ground truth).
//
// A component: no I/O. Inputs are plain structs from the navigation filter and the
// perception; the output is a controller Request plus the step and its events.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "triton/config/control.pb.h"
#include "triton/control/cascade.hpp"

namespace triton::telemetry {
class PanelEstimate;
}

namespace triton::docking {

enum class Step {
  kIdle,           // not started
  kApproach,       // to the waypoint in front of the panel (USBL accuracy)
  kCenter,         // hold there, panel centred in the camera, collecting vision updates
  kBackoff,        // recovery: back off along x_P, then centre again
  kDockFar,        // to the waypoint at dock_far_m
  kDockNear,       // to the waypoint at dock_near_m (the pre-dock pose)
  kPush,           // push forward until docked
  kDocked,         // docked, still pushing
  kUndockReverse,  // reverse thrust
  kUndockBackoff,  // back off to the far waypoint
  kUndocked,       // undocked, holding at the far waypoint (done)
  kAbortReverse,   // abort: reverse thrust (when in contact)
  kAbortBackoff,   // abort: back off along x_P
  kAborted,        // abort done, holding (done)
};
const char* to_string(Step s);

// The panel as estimated by the navigation filter (EKF landmark), in W.
struct PanelEstimate {
  bool valid = false;
  Eigen::Vector3d p_w_p_m = Eigen::Vector3d::Zero();       // panel centre in W, m
  double yaw_rad = 0.0;                                    // heading of x_P in W, rad
  Eigen::Matrix3d cov_p_m2 = Eigen::Matrix3d::Identity();  // position covariance, m^2
};

// From the filter's telemetry message (covariance: the position block of the 6x6).
PanelEstimate panel_from(const triton::telemetry::PanelEstimate& msg);

struct Inputs {
  control::VehicleState vehicle;  // vehicle estimate (W, B)
  PanelEstimate panel;
  std::uint64_t vision_updates = 0;  // panel detections accepted by the filter so far, count
  double last_detection_s = -std::numeric_limits<double>::infinity();  // time of the last one, s
};

struct Output {
  control::Request request;  // what the controller should do now
  Step step = Step::kIdle;
  double time_in_step_s = 0.0;      // s
  std::uint32_t attempt = 1;        // 1 + recoveries so far
  std::vector<std::string> events;  // what happened during this update (step changes etc.)
  bool docked = false;              // in kDocked
  bool finished = false;            // kUndocked or kAborted
  bool failed = false;              // aborted because of a failure (not an operator abort)
  std::string failure;              // why, when failed
  // Vehicle minus the current waypoint in P: x y z (m), yaw (rad); zero when there is none.
  Eigen::Vector4d waypoint_error_p = Eigen::Vector4d::Zero();
  // Vehicle pose in P (x y z m, yaw rad relative to facing the panel), when the panel is valid.
  Eigen::Vector4d vehicle_p = Eigen::Vector4d::Zero();
};

class DockingManoeuvre {
 public:
  // Throws std::invalid_argument naming a bad field (schema ranges, dock_near_m <
  // dock_far_m <= approach_standoff_m, docked_x_p_m < origin_x_p(dock_near_m)).
  explicit DockingManoeuvre(const triton::config::DockingConfig& cfg);

  // Begin (or begin again after kUndocked / kAborted). False if already active.
  bool start(double t_s);
  // Undock from kDocked (or kPush). False otherwise.
  bool undock(double t_s);
  // A restarted vehicle that was seated: the manoeuvre as it was when docked (kDocked, first
  // attempt), so that an undock or an abort reverses out as from a docking of its own. False
  // when already active.
  bool restore_docked(double t_s);
  // Abort from any active step: reverse thrust if in contact, back off, hold.
  void abort(double t_s, const std::string& reason);

  Output update(const Inputs& in, double t_s);

  Step step() const { return step_; }
  const triton::config::DockingConfig& config() const { return cfg_; }

  // Pose (x y z in W, yaw facing the panel) of the vehicle origin at x_P = d_m.
  Eigen::Vector4d waypoint_w(const PanelEstimate& panel, double d_m) const;
  // x_P of the vehicle origin when its reference point (the probe tips) is d_m from the
  // panel centre: d_m + reference_x_b_m. The configured distances (approach_standoff_m,
  // dock_far_m, dock_near_m) are of the reference point.
  double origin_x_p(double d_m) const;

 private:
  void enter(Step s, double t_s, const std::string& why);
  // A first attempt from step s (start, restore_docked); false when already active.
  bool begin(Step s, double t_s, const std::string& why);
  void fail_and_abort(double t_s, const std::string& why);
  void recover(double t_s, const std::string& why, double current_x_p);
  control::Request hold_here(const Inputs& in, const std::string& name) const;

  triton::config::DockingConfig cfg_;
  Step step_ = Step::kIdle;
  double step_start_s_ = 0.0;
  std::uint32_t attempt_ = 1;
  std::uint64_t vision_at_step_start_ = 0;
  bool vision_base_set_ = false;
  double settled_since_s_ = -1.0;
  double backoff_d_m_ = 0.0;        // target x_P of a back-off
  double center_standoff_m_ = 0.0;  // centring distance now: approach_standoff_m, less after
                                    // a search step
  int look_ = 0;  // the centring's look-around: 0 at the panel, 1 to its left, 2 to its right
  bool failed_ = false;
  std::string failure_;
  std::vector<std::string> events_;
  Eigen::Vector4d hold_pose_w_ = Eigen::Vector4d::Zero();
  bool hold_pose_set_ = false;
  PanelEstimate last_panel_;
};

}  // namespace triton::docking
