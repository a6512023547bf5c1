// The intervention world: the ECA ARM5E-like arm, the panel with its docking
// funnels, the 1/4-turn valve and the hot-stab connector.
#pragma once

#include <array>
#include <random>
#include <string>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"
#include "triton/sim.pb.h"
#include "triton/sim/geometry.hpp"

namespace triton::sim {

constexpr int kArmJoints = 4;  // slew, shoulder, elbow, wrist roll
using JointVec = std::array<double, kArmJoints>;

// Arm kinematic parameters (nominal from config, or the true miscalibrated ones).
struct ArmGeometry {
  Pose T_b_a = Pose::Identity();  // arm base A in B
  double a1 = 0, l2 = 0, l3 = 0, lt = 0;
  // End-effector E in A: x_E = approach axis (forearm), rotated by the wrist roll.
  Pose fk(const JointVec& q) const;
  // Elbow and wrist points in A (for drawing the links).
  std::array<Vec3, 4> points(const JointVec& q) const;
};

// The arm: joint velocity commands with limits, relative encoders with an
// unknown zero, motor currents that rise at a limit, a gripper.
class Arm {
 public:
  Arm(const triton::config::SimArm& cfg, uint64_t seed);
  void command(const triton::hw::ArmJointVelocityCommand& cmd, double t_s);
  void gripper(const triton::hw::GripperCommand& cmd);
  // blocked[j]: an external object stops joint j (e.g. the valve at its stop).
  // grip_stop: the gripper closes on an object and stops at this opening.
  void step(double dt_s, const std::array<bool, kArmJoints>& blocked, double grip_stop);
  // The joint angles the next step(dt_s, blocked, ...) would reach.
  JointVec predict(double dt_s, const std::array<bool, kArmJoints>& blocked) const;
  // External load on the joints (contact forces through the arm's Jacobian), N m: from the
  // next step on, each joint's current rises by (stall - free) |tau| / max_torque.
  void set_load(const JointVec& tau_nm) { load_nm_ = tau_nm; }
  const JointVec& load_nm() const { return load_nm_; }
  // Each jaw's offset from the x_E axis along y_E at the present opening, m.
  double jaw_offset_m() const { return 0.005 + 0.03 * grip_; }
  // The two jaw ends in A (the tip +- the jaws' offset along y_E at the present opening).
  std::array<Vec3, 2> jaw_ends_a(const JointVec& q) const;
  triton::hw::ArmJointState joint_state(double t_s);
  triton::hw::ArmMotorCurrents currents(double t_s);

  const JointVec& q() const { return q_; }
  const JointVec& qdot() const { return qdot_; }
  JointVec encoder_offset() const;  // true - reading
  double gripper_opening() const { return grip_; }
  bool gripper_closing() const { return grip_target_ < grip_ - 1e-9 || grip_target_ <= 0.0; }
  const ArmGeometry& true_geometry() const { return truth_; }
  const ArmGeometry& nominal_geometry() const { return nominal_; }
  const triton::config::SimArm& config() const { return cfg_; }
  // Commanded velocity of the wrist (sign tells which way it is driven).
  double commanded(int j) const { return cmd_[static_cast<std::size_t>(j)]; }

 private:
  triton::config::SimArm cfg_;
  std::mt19937_64 rng_;
  ArmGeometry nominal_, truth_;
  JointVec lo_{}, hi_{}, vmax_{}, q_{}, qdot_{}, cmd_{}, q0_{}, current_{}, load_nm_{};
  double grip_ = 1.0, grip_target_ = 1.0, grip_rate_ = 0, grip_current_ = 0;
  uint64_t seq_state_ = 0, seq_current_ = 0;
};

// Panel geometry in P and the docking mechanics.
class Panel {
 public:
  Panel(const triton::config::SimPanel& panel, const triton::config::SimDocking& docking);
  // Probe tips of B (in P) for a vehicle pose T_p_b.
  std::vector<Vec3> probes_p(const Pose& T_p_b) const;
  // Largest lateral (y,z) probe error to its funnel axis and smallest axial
  // distance in front of the seat; in_capture when all probes are in the funnels.
  struct Capture {
    bool in_capture = false;
    Vec3 mean_err_p = Vec3::Zero();  // mean probe minus funnel seat, P, m
    double lateral_m = 1e9;          // worst probe
    double axial_m = 1e9;            // along x_P to the seat, worst probe
  };
  Capture capture(const Pose& T_p_b) const;
  // Penetration of a point (in P) into the structure or shelf: depth and
  // outward normal in P; returns false when outside.
  bool penetration(const Vec3& p_p, double* depth_m, Vec3* normal_p, std::string* what) const;
  // Distance of a point (in P) to the structure and shelf boxes, m; 0 inside.
  double distance_m(const Vec3& p_p) const;
  // Signed distance to the structure and shelf boxes, m: > 0 outside, < 0 inside (minus the
  // depth to the nearest face).
  double signed_distance_m(const Vec3& p_p) const;
  const std::vector<Vec3>& funnels_p() const { return funnels_; }
  const Pose& T_p_b_dock() const { return dock_; }
  const triton::config::SimPanel& config() const { return cfg_; }
  const triton::config::SimDocking& docking() const { return dcfg_; }

 private:
  triton::config::SimPanel cfg_;
  triton::config::SimDocking dcfg_;
  Pose dock_;
  std::vector<Vec3> probes_b_, funnels_;
};

// The 1/4-turn T-handle valve and the spring-mounted V tool on its handle.
class Valve {
 public:
  explicit Valve(const triton::config::SimValve& cfg);
  // The V tool (end-effector pose in P) on the handle.
  struct ToolContact {
    bool engaged = false;       // within the limits: turning the wrist turns the handle
    bool at_bar = false;        // the tip more than 1 mm below the engagement's top (tolerance)
    double lateral_m = 0;       // tip off the valve axis (x, y in P), m
    double above_m = 0;         // tip above the cross, m (0 when below)
    double press_m = 0;         // tip below the cross (the handle pressed down), m
    double misalignment_m = 0;  // combined: hypot(lateral, above), m
    // Pressed past the axial spring travel onto the handle (a rigid stop), m; < 0: short of it.
    double beyond_m = -1e9;
    Vec3 force_p_n = Vec3::Zero();  // the compliance's force on the tool, P, N
  };
  ToolContact contact(const Pose& T_p_e) const;
  // Is the V end-effector (pose in P) engaged on the handle?
  bool engaged(const Pose& T_p_e) const { return contact(T_p_e).engaged; }
  // Would turning by the wrist in direction `sign` be blocked (stop or friction)?
  bool blocks(double sign) const;
  void turn(double dq_rad);
  double angle_rad() const { return angle_; }
  // Cross point and the three marker points (crossbar ends, stem end) in P.
  Vec3 cross_p() const;
  std::array<Vec3, 3> ends_p() const;
  const triton::config::SimValve& config() const { return cfg_; }

 private:
  triton::config::SimValve cfg_;
  double angle_;
};

// The hot-stab connector and its funnel socket.
class HotStab {
 public:
  explicit HotStab(const triton::config::SimHotStab& cfg, double shelf_z_m);
  // Advance with the gripper tip (P), its opening and whether it is closing.
  // Returns the opening at which the gripper is stopped by the handle (or -1).
  double update(const Pose& T_p_e, double gripper_opening, bool closing);
  triton::sim::HotStabState state() const { return state_; }
  bool grasped() const { return grasped_; }
  bool jammed() const { return jammed_; }
  // The spring-mounted handle's force on the gripper after the last update, P, N.
  const Vec3& force_p_n() const { return force_p_n_; }
  // How far a gripper tip at T_p_e would push the held stab past its handle spring's travel
  // (seated or jammed, it cannot go deeper: a rigid stop), m; < 0 short of it or not held.
  double beyond_m(const Pose& T_p_e) const;
  Vec3 handle_p() const { return handle_; }
  Vec3 socket_top_p() const;  // handle position when seated
  const triton::config::SimHotStab& config() const { return cfg_; }
  int jams() const { return jams_; }

 private:
  triton::config::SimHotStab cfg_;
  double shelf_z_;
  triton::sim::HotStabState state_;
  bool grasped_ = false, jammed_ = false;
  Vec3 handle_;
  Vec3 force_p_n_ = Vec3::Zero();
  int jams_ = 0;
  void jam(const Vec3& handle_p);
};

}  // namespace triton::sim
