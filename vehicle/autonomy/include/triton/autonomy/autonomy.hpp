// The onboard autonomy pipeline as one component (no I/O): the navigation EKF, the panel
// detector on the front camera, the docking manoeuvre, the cascade controller and the
// mission phases of the executive (IDLE -> NAV_INIT -> APPROACH -> CENTER -> DOCK_APPROACH
// -> DOCK_PUSH -> UNDOCK -> DONE, ABORT from every phase). With manipulation.enabled the
// docked intervention runs between DOCK_PUSH and the final UNDOCK: DETECT ->
// ARM_INIT -> VALVE_TURN -> CONNECTOR_UNPLUG -> UNDOCK -> REDOCK -> CONNECTOR_PLUG -> ARM_PARK
// -> UNDOCK -> DONE. Inputs are the hardware-interface messages and commands that arrived;
// outputs are the thruster set-points, the arm and gripper commands and the telemetry.
// It never sees simulator ground truth.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "triton/autonomy/manipulation.hpp"
#include "triton/command.pb.h"
#include "triton/config/calibration.pb.h"
#include "triton/config/control.pb.h"
#include "triton/config/nav.pb.h"
#include "triton/config/perception.pb.h"
#include "triton/control/cascade.hpp"
#include "triton/docking/docking.hpp"
#include "triton/health/sensor_health.hpp"
#include "triton/hw.pb.h"
#include "triton/link/failsafe.hpp"
#include "triton/mission/executive.hpp"
#include "triton/nav/ekf.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton/state.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::autonomy {

struct AutonomyConfig {
  triton::config::NavConfig nav;
  triton::config::PanelDetectorConfig detector;
  cv::Mat panel_template;                        // BGR or grey photograph of the panel face
  triton::perception::CameraModel front_camera;  // the vehicle's front-camera calibration
  triton::config::ControlConfig control;
  triton::config::DockingConfig docking;
  triton::mission::ExecutiveConfig executive;  // phases_driven is forced true
  double detect_period_s = 0.2;  // minimum time between detector runs, s (frames between skipped)
  double nav_init_timeout_s = 120;  // NAV_INIT longer than this: abort, s
  double docked_hold_s = 10;  // pushing while docked before undocking, s (manipulation goes here)
  bool detect_when_docked = false;  // run the detector while docked (the panel fills the view)
  // Seated, the vehicle's pose in P is known (docking.docked_x_p_m, on the docking line,
  // facing the panel): fed to the filter as a panel observation every detect_period_s, with
  // these 1-sigmas (m; rad), so the estimate does not dead-reckon away while docked (the
  // DVL's bias moved it ~18 cm in 60 s without it). 0 = off.
  double seat_sigma_m = 0.02;
  double seat_sigma_rad = 0.02;
  // The docked intervention; enabled = false keeps the docking-only mission (docked_hold_s).
  ManipulationConfig manipulation;
  // Link-loss failsafe (docs/acoustic.md): no message from the surface (Inputs::
  // surface_heard, or a command) for this long -> the action of the phase, chosen by
  // triton::link::failsafe_for: abort (NAV_INIT), stop and hold station (free-swimming),
  // stay docked and hold (docked), or finish the arm's safe step, park it and hold docked
  // (manipulating). It holds until a Resume or an Abort; s, 0 = off.
  double link_loss_s = 0;
  // A failsafe hold with still no surface for this much longer becomes the mission's safe
  // abort (release, reverse, back off, hold), s; 0 = hold until a Resume or an Abort.
  double link_loss_escalate_s = 0;
};

struct Inputs {
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::Depth> depth;
  std::vector<triton::hw::UsblFix> usbl;  // fixes delivered to the vehicle
  // Camera frames: front (panel detector) and the stereo pair (valve, markers).
  std::vector<triton::hw::CameraImage> images;
  std::vector<triton::cmd::Command> commands;
  std::vector<triton::hw::ArmJointState> arm_state;        // hw.arm_joints
  std::vector<triton::hw::ArmMotorCurrents> arm_currents;  // hw.arm_currents
  std::vector<triton::hw::LeakStatus> leak;                // hw.leak
  std::vector<triton::hw::BatteryStatus> battery;          // hw.battery
  // A message from the surface arrived since the last update on any link (the gateway's
  // tether link ping, an acoustic frame); commands count as heard without it.
  bool surface_heard = false;
};

struct Outputs {
  triton::hw::ThrusterSetpoints thrusters;
  triton::telemetry::NavState nav;
  triton::telemetry::PanelEstimate panel;
  triton::telemetry::NavHealth nav_health;
  triton::telemetry::ControlStatus control;
  triton::telemetry::MissionStatus mission;
  std::vector<triton::telemetry::DetectionReport> detections;
  std::vector<triton::cmd::Ack> acks;
  triton::docking::Output
      docking;  // the manoeuvre's output of this update (step kIdle before it starts)
  std::vector<std::string> events;  // phase changes and manoeuvre events of this update
  // Arm joint velocities (hw.arm_qdot): filled every update when manipulation is enabled
  // (zeros while the arm is idle), empty otherwise.
  triton::hw::ArmJointVelocityCommand arm_qdot;
  // Gripper action (hw.gripper) when it changes.
  std::optional<triton::hw::GripperCommand> gripper;
};

class Autonomy {
 public:
  // Throws std::invalid_argument naming a bad field (its own and those of the parts).
  explicit Autonomy(AutonomyConfig cfg);

  Outputs update(const Inputs& in, double t_s);

  triton::telemetry::Phase phase() const { return exec_.phase(); }
  const triton::mission::Executive& executive() const { return exec_; }
  // The acks of the commands handled before a restart (Executive::restore).
  void restore_ledger(const std::vector<cmd::Ack>& acks) { exec_.restore(acks); }
  // What a restart needs to come up safely (the node writes it when it changes, apart from
  // its stamp): the phase, the seat and its push, the arm's stage, homing zeros and jaws.
  triton::state::MissionRecord record(double t_s) const;
  // Before the first update, in a fresh component: the mission as the record left it. A
  // mission that had ended (IDLE, DONE) leaves the component IDLE. Otherwise it comes up
  // held, and an operator decides:
  // - seated: the docked push is kept (on the wrench axis alone until the filter is
  //   initialised), the arm stays stopped where it is, the jaws as they were; the docking
  //   manoeuvre is restored docked once the panel estimate is back (the seat's observations);
  // - free-swimming: thrusters off until the filter is initialised, then a hold station.
  // Before the arm moved (free-swimming before the intervention, or seated before ARM_INIT)
  // a Resume continues: the approach again from NAV_INIT, or the docked mission from
  // DOCK_PUSH (the intervention afresh from DETECT). After the arm moved (a tool operation,
  // the arm's abort parking, the redock with a stab in the jaws) the stage's progress is
  // gone: a Resume is refused (MissionStatus.resume_blocked) and an Abort releases where
  // safe, lifts and parks the arm, then reverses out. A record in ABORT goes on aborting.
  // Returns what it did, for the node's log; the same goes out in the first update's events.
  std::string restore(const triton::state::MissionRecord& r, double t_s);
  // Throws std::invalid_argument naming the field when restore() could not take the record
  // up (a request that is not four axes, an unknown stage, zeros not one per joint).
  static void check(const triton::state::MissionRecord& r);
  const triton::docking::DockingManoeuvre& manoeuvre() const { return manoeuvre_; }
  const triton::nav::Ekf& ekf() const { return ekf_; }
  const AutonomyConfig& config() const { return cfg_; }
  // The docked intervention (nullptr when manipulation is disabled).
  const Manipulation* manipulation() const { return manip_ ? &*manip_ : nullptr; }
  // The sensor-health monitor (its faults also go out in NavHealth.faults).
  const health::SensorHealthMonitor& sensor_health() const { return health_; }
  // The failsafe in force, link loss or sensor fault (kNone when none).
  triton::link::FailsafeAction failsafe() const { return failsafe_action_; }
  // The phase the mission is in for a docking step.
  static triton::telemetry::Phase phase_of(triton::docking::Step s);

 private:
  void set_phase(triton::telemetry::Phase p, double t_s, const std::string& why, Outputs* out);
  control::Request hold_request(const control::VehicleState& v, const std::string& name);
  // The mission's safe abort (operator or failsafe): the arm parks first when it is out.
  void begin_abort(double t_s, const std::string& why, Outputs* out);
  // Link-loss failsafe: track the surface, apply the table's action once per loss.
  void link_failsafe(const Inputs& in, double t_s, Outputs* out);
  // A failsafe's action (link loss or sensor fault): the mission's safe abort, or a hold until a
  // resume or an abort (not taken while another hold is in force). True when taken.
  bool apply_failsafe(triton::link::FailsafeAction action, const std::string& why, double t_s,
                      Outputs* out);
  // Sensor failsafe: the reaction of the table to each sensor that turned faulty.
  void sensor_failsafe(const health::SensorHealthMonitor::Output& h, double t_s, Outputs* out);
  // One step of the manipulation: its outputs into out; returns its stage before the step.
  ManipStage step_arm(double t_s, Outputs* out);
  // The docked intervention's step: runs the manipulation, undocks / redocks for it and
  // returns the mission phase (want = the docking manoeuvre's phase).
  triton::telemetry::Phase intervention(const docking::Inputs& din, double tm, double t_s,
                                        triton::telemetry::Phase want, Outputs* out);

  AutonomyConfig cfg_;
  triton::nav::Ekf ekf_;
  triton::perception::PanelDetector detector_;
  triton::docking::DockingManoeuvre manoeuvre_;
  control::CascadeController controller_;
  triton::mission::Executive exec_;
  health::SensorHealthMonitor health_;
  double last_position_sigma_m_ = 0;  // the filter's horizontal 1-sigma after the last update
  triton::telemetry::Phase health_phase_ = triton::telemetry::PHASE_UNSPECIFIED;

  double yaw_rate_radps_ = 0;
  double pitch_rate_radps_ = 0;
  double last_detect_s_ = -1e18;
  double last_seat_s_ = -1e18;  // the last seat observation, s
  std::uint64_t vision_seen_ = 0;
  double last_detection_s_ = -1e18;
  unsigned long prior_count_ = 0;
  bool manoeuvre_started_ = false;
  double nav_init_start_s_ = 0;
  // Manoeuvre clock: mission time minus the time spent paused or waiting for a step, so the
  // manoeuvre's step timeouts do not run while the operator holds the vehicle.
  double frozen_total_s_ = 0;
  bool frozen_ = false;
  double frozen_since_s_ = 0;
  bool hold_set_ = false;
  Eigen::Vector4d hold_pose_w_ = Eigen::Vector4d::Zero();
  double docked_since_m_s_ = -1;  // manoeuvre clock when docked
  bool undock_sent_ = false;
  std::optional<Manipulation> manip_;
  std::vector<triton::hw::ArmJointState> arm_in_;
  std::vector<triton::hw::ArmMotorCurrents> currents_in_;
  std::vector<triton::hw::CameraImage> stereo_in_;
  bool manip_started_ = false;
  bool redock_undock_sent_ = false;  // undock before the redock requested
  bool redocking_ = false;           // redock manoeuvre running
  bool abort_after_arm_ = false;     // operator abort waiting for the arm to park
  control::Request docked_request_;  // the manoeuvre's docked push, held while the arm is out
  bool docked_request_valid_ = false;
  std::string abort_reason_;
  std::optional<triton::link::LinkLossFailsafe> link_loss_;  // when link_loss_s > 0
  double surface_heard_s_ = 0;
  bool surface_seen_ = false;  // surface_heard_s_ set (from the first update)
  triton::link::FailsafeAction failsafe_action_ = triton::link::FailsafeAction::kNone;
  // Restarted (restore): seated with the manoeuvre not yet restored docked; free-swimming
  // outside NAV_INIT and ABORT, holding station.
  bool restart_seated_ = false;
  bool restart_free_ = false;
  std::vector<std::string> pending_events_;  // restore's, for the first update
};

// Node/tool-side helper (file I/O, not used by the component): the vehicle's own beliefs
// under root/config/vehicle (never a file the simulator reads): nav/ekf.pbtxt,
// perception/panel_detector.pbtxt, front_camera.yaml (its calibration of the front camera),
// panel_template.png (its photograph of the docking face), control.pbtxt, docking.pbtxt, and
// front_camera_mount.pbtxt, dynamics.pbtxt and sensor_alignment.pbtxt when a calibration wrote
// them (apply_camera_mount, apply_dynamics, apply_sensor_alignment).
AutonomyConfig load_config(const std::string& root);
// An identified dynamics file into the control config: its model, and each thruster's
// max_thrust_n and reverse_ratio. Throws std::invalid_argument naming the thruster when the file
// and the config do not list the same thrusters in the same order.
void apply_dynamics(const triton::config::DynamicsCalibration& d,
                    triton::config::ControlConfig* control);
// A calibrated front camera mount into the navigation config: the mount itself, and its stated
// sigmas as the camera calibration's mount sigmas.
void apply_camera_mount(const triton::config::FrontCameraMount& m, triton::config::NavConfig* nav);
// A calibrated DVL yaw and AHRS heading offset (config/vehicle/sensor_alignment.pbtxt) into the
// navigation config.
void apply_sensor_alignment(const triton::config::SensorAlignmentCalibration& a,
                            triton::config::NavConfig* nav);
// The shipped manipulation config under root (enabled = false; the caller enables it):
// config/vehicle/arm/arm.pbtxt, config/vehicle/perception/{valve_detector,marker_detector}.pbtxt,
// the valve histogram next to them, config/vehicle/stereo_camera.yaml.
ManipulationConfig load_manipulation_config(const std::string& root);

}  // namespace triton::autonomy
