// The three-stage cascade of the paper (section 4):
//   pose PID (x y z yaw, eq. 6 error: position error expressed in B with the vehicle's yaw,
//   yaw error wrapped to (-pi, pi]) -> twist request;
//   twist PID + open-loop model feed-forward (eq. 7) -> wrench request [X Y Z N];
//   wrench -> thruster allocation -> normalised thruster set-points.
// Each axis (x = surge, y = sway, z = heave, yaw) is driven in its own mode, so a request
// can mix e.g. pose z, yaw with a twist u (approach) or a wrench X (push).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>

#include "triton/config/control.pb.h"
#include "triton/control/allocation.hpp"
#include "triton/control/pid.hpp"

namespace triton::telemetry {
class ControlStatus;
class NavState;
}  // namespace triton::telemetry
namespace triton::hw {
class ThrusterSetpoints;
}

namespace triton::control {

enum class AxisMode { kOff, kPose, kTwist, kWrench };
const char* to_string(AxisMode m);

constexpr int kAxes = 4;  // x, y, z, yaw
enum Axis : int { kX = 0, kY = 1, kZ = 2, kYaw = 3 };

// What the manoeuvre asks, per axis.
struct Request {
  std::array<AxisMode, kAxes> mode{AxisMode::kOff, AxisMode::kOff, AxisMode::kOff, AxisMode::kOff};
  Eigen::Vector4d pose = Eigen::Vector4d::Zero();    // x_m y_m z_m in W, yaw_rad (POSE axes)
  Eigen::Vector4d twist = Eigen::Vector4d::Zero();   // u v w (m/s, B), r (rad/s) (TWIST axes)
  Eigen::Vector4d wrench = Eigen::Vector4d::Zero();  // X Y Z (N, B), N (N m) (WRENCH axes)
  // Per-axis wrench bound for this request, N / N m; > 0 lowers the configured max_wrench.
  Eigen::Vector4d wrench_limit = Eigen::Vector4d::Zero();
  std::string manoeuvre;  // human-readable name
  // Seated on the panel: the pitch trim keeps the moment it has learnt and does not
  // integrate (the seat, not the thrusters, holds the pitch there).
  bool hold_pitch_trim = false;

  // Pose on all four axes (dock, hold).
  static Request pose_4dof(const Eigen::Vector4d& pose_w, std::string name = "pose");
  // Pose z, yaw; twist u forward; twist v = 0 (no sideways drift) (approach).
  static Request approach(double z_m, double yaw_rad, double u_mps, std::string name = "approach");
  // Pose z, yaw; wrench X; sway free (wrench Y = 0, the funnels centre the probes)
  // (push, stay docked, undock with a negative X).
  static Request push(double z_m, double yaw_rad, double x_n, std::string name = "push");
  // Pose z, yaw; surge at a slow speed u whose force is capped at max_x_n, sway free: moves
  // in at u and, once contact stops the vehicle, the twist loop rises to push with max_x_n
  // (seat the probes and keep them seated without hitting the panel at full thrust).
  static Request seat(double z_m, double yaw_rad, double u_mps, double max_x_n,
                      std::string name = "seat");
};

// The navigation filter's estimate, filled by the node.
struct VehicleState {
  Eigen::Vector3d p_w_b_m = Eigen::Vector3d::Zero();  // vehicle position in W, m
  double yaw_rad = 0.0;                               // heading of B in W, rad
  Eigen::Vector4d twist_b = Eigen::Vector4d::Zero();  // u v w (m/s, B), r (rad/s)
  double pitch_rad = 0.0;         // pitch of B in W (ZYX Euler, from the AHRS), rad
  double pitch_rate_radps = 0.0;  // AHRS angular rate about y_B, rad/s
};

struct Output {
  bool valid = false;  // false: the inputs were not finite; thrusters are zero
  bool reset = false;  // the loops were reset this step (first update or a time gap)
  std::array<AxisMode, kAxes> mode{AxisMode::kOff, AxisMode::kOff, AxisMode::kOff, AxisMode::kOff};
  Eigen::Vector4d pose_error_w = Eigen::Vector4d::Zero();  // set-point - estimate: x y z (m, W),
                                                           // yaw (rad, wrapped); 0 on non-POSE axes
  Eigen::Vector4d pose_error_b =
      Eigen::Vector4d::Zero();  // the same with x y expressed in B (eq. 6)
  Eigen::Vector4d twist_request =
      Eigen::Vector4d::Zero();  // u v w (m/s), r (rad/s); 0 on WRENCH/OFF axes
  Eigen::Vector4d wrench_request =
      Eigen::Vector4d::Zero();                            // X Y Z (N), N (N m), before allocation
  Eigen::Vector4d feedforward = Eigen::Vector4d::Zero();  // model part of wrench_request
  double pitch_trim_nm = 0.0;  // pitch trim moment requested, N m about y_B (0 with it off)
  Allocation allocation;       // forces, set-points, produced wrench, scale, saturated
};

// Fill the telemetry message from an output (header stamp = t_s, frame "B").
void to_status(const Output& out, const std::string& manoeuvre, double t_s,
               triton::telemetry::ControlStatus* status);

// The thruster set-points of an output, for the hardware interface (header stamp = t_s).
void to_setpoints(const Output& out, double t_s, triton::hw::ThrusterSetpoints* msg);

// The controller's input from the navigation filter's state and the AHRS yaw and pitch
// rates (not in the filter's state), rad/s.
VehicleState vehicle_state_from(const triton::telemetry::NavState& nav, double yaw_rate_radps,
                                double pitch_rate_radps = 0.0);

class CascadeController {
 public:
  // Validates the config (schema ranges and the thruster geometry); throws
  // std::invalid_argument naming the bad field and value.
  explicit CascadeController(const triton::config::ControlConfig& cfg);

  Output update(const Request& request, const VehicleState& estimate, double t_s);
  void reset();

  // The open-loop model (eq. 7): wrench that holds twist `v` in steady state, plus the
  // inertia term for an acceleration `a` (u v w dot in m/s^2, r dot in rad/s^2).
  Eigen::Vector4d model_feedforward(const Eigen::Vector4d& twist,
                                    const Eigen::Vector4d& accel = Eigen::Vector4d::Zero()) const;

  const ThrusterAllocator& allocator() const { return allocator_; }
  const triton::config::ControlConfig& config() const { return cfg_; }
  const Pid& pose_pid(int axis) const { return pose_[static_cast<std::size_t>(axis)]; }
  const Pid& twist_pid(int axis) const { return twist_[static_cast<std::size_t>(axis)]; }
  const Pid& pitch_trim_pid() const { return pitch_trim_; }

 private:
  triton::config::ControlConfig cfg_;
  ThrusterAllocator allocator_;
  std::array<Pid, kAxes> pose_;
  std::array<Pid, kAxes> twist_;
  Pid pitch_trim_;
  std::array<double, kAxes> max_twist_{};
  std::array<double, kAxes> max_wrench_{};
  std::array<AxisMode, kAxes> last_mode_{AxisMode::kOff, AxisMode::kOff, AxisMode::kOff,
                                         AxisMode::kOff};
  Eigen::Vector4d last_twist_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d accel_filtered_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d last_twist_req_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d ref_accel_filtered_ = Eigen::Vector4d::Zero();
  double last_t_s_ = 0.0;
  bool started_ = false;
};

}  // namespace triton::control
