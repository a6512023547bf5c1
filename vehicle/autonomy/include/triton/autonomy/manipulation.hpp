// The docked intervention as one component: DETECT (valve and
// connector from the down-looking stereo pair), ARM_INIT (homing, T_a_c
// calibration with the gripper marker), VALVE_TURN, CONNECTOR_UNPLUG, then
// (after the owner undocks and redocks the vehicle) CONNECTOR_PLUG from fresh
// detections, and ARM_PARK. Every phase has a timeout and retries; abort
// opens the gripper only where that is safe (never with a free hot stab in
// it), lifts the tool clear, parks the arm and then lets the owner undock.
// No I/O; never sees simulator ground truth.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "triton/arm/arm.hpp"
#include "triton/config/arm.pb.h"
#include "triton/config/calibration.pb.h"
#include "triton/config/perception.pb.h"
#include "triton/hw.pb.h"
#include "triton/perception/handle_detector.hpp"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton/telemetry.pb.h"

namespace triton::autonomy {

struct ManipulationConfig {
  bool enabled = false;  // false: the docking-only mission (dock, hold, undock)
  triton::config::ArmConfig arm;
  triton::config::ValveDetectorConfig valve;
  triton::perception::HueSatHistogram valve_histogram;
  triton::config::MarkerDetectorConfig marker;
  triton::config::HandleDetectorConfig handle;  // the stab's handle seen directly
  triton::perception::StereoModel stereo;
  int detect_frames = 3;              // stereo pairs averaged per object estimate, count
  double detect_timeout_s = 30;       // DETECT, s
  double arm_init_timeout_s = 180;    // ARM_INIT (homing, calibration, touch-off: ~100 s), s
  double valve_timeout_s = 90;        // VALVE_TURN per attempt, s
  double unplug_timeout_s = 150;      // CONNECTOR_UNPLUG per attempt (the press, the centring), s
  double plug_timeout_s = 150;        // CONNECTOR_PLUG per attempt (the press, the centring), s
  double park_timeout_s = 60;         // ARM_PARK and the abort's arm retreat, s
  int max_retries = 2;                // retries per phase before the abort, count
  double turn_stall_current_a = 1.5;  // wrist current at the valve's end stop, A
  double turn_stall_s = 0.3;          // held that long: the valve is at its stop, s
  double turn_overshoot_rad = 0.15;   // wrist commanded past the quarter turn, rad
  double plug_push_m = 0.015;  // plug waypoint below the seated handle, m (covers ~1 cm z error)
  double grasp_min_opening = 0.12;  // closed jaws stopped above this: holding, unitless
  double valve_initial_rad = 0;     // the valve's angle before the turn (closed), rad
  // The handle from both the connector marker (T_c_m * T_m_h) and the valve (T_c_v * Rz *
  // T_v_h) when both are seen: positions agreeing within handle_agree_m, m, are averaged
  // with handle_marker_weight on the marker's (orientation from the valve); further apart,
  // the valve's is used (the arm holding the stab over the marker can hide part of it).
  double handle_agree_m = 0.006;
  double handle_marker_weight = 0.25;  // 0..1 (DETECT, 6 trials: valve 0.7 mm RMS, marker 2.3)
  // The tank day's off-line hand-eye calibration (config/vehicle/hand_eye.pbtxt) when there is
  // one: ARM_INIT's own calibration is compared with it and the distance reported; further than
  // hand_eye_agree_m (the gripper marker in the camera, RMS over the calibration poses, m), the
  // event says the stereo pair or the arm may have moved since.
  std::optional<triton::config::HandEyeCalibration> hand_eye;
  double hand_eye_agree_m = 0.003;
};

// Stage of the intervention (the owner maps stages to mission phases).
enum class ManipStage {
  kIdle,
  kDetect,
  kArmInit,
  kValveTurn,
  kUnplug,
  kUndockRequested,  // owner: undock, then redock, then call redocked()
  kPlug,
  kPark,
  kDone,       // owner: final undock
  kAbortArm,   // abort: release where safe, lift, park
  kAbortDone,  // arm parked after an abort: owner undocks
  kSafePark,   // link-loss failsafe: finishing the safe step, then parking the arm
  kHeld,       // link-loss failsafe: arm parked (or stopped), holding until resume()
};
triton::telemetry::Phase phase_of(ManipStage s);
const char* stage_name(ManipStage s);  // e.g. "valve turn"

// What a restarted vehicle process needs to move the arm safely again: its stage, homing's
// zeros (the relative encoders keep counting in the arm's driver) and the jaws.
struct ManipSnapshot {
  ManipStage stage = ManipStage::kIdle;
  bool homed = false;
  arm::JointVec zero = arm::JointVec::Zero();  // angle = reading + zero, rad
  bool gripper_closed = false;
  bool holding_free_stab = false;  // a hot stab out of its socket in the jaws: never open
};

struct ManipInputs {
  std::vector<triton::hw::ArmJointState> arm_state;
  std::vector<triton::hw::ArmMotorCurrents> arm_currents;
  std::vector<triton::hw::CameraImage> images;  // stereo left/right frames (others ignored)
};

struct ManipOutputs {
  triton::hw::ArmJointVelocityCommand arm_qdot;       // always filled (zeros when idle)
  std::optional<triton::hw::GripperCommand> gripper;  // when the action changes
  std::vector<std::string> events;
  // Valve, connector and gripper-marker detections of this update, for the surface
  // (tlm.detection): one report per camera image, outline_px = the valve's blob centroids
  // or the marker's corners in that image, axes_px = the object frame drawn in it.
  std::vector<triton::telemetry::DetectionReport> detections;
};

// What the vehicle believes it did (for reports; the truth is the simulator's).
struct ManipReport {
  bool valve_detected = false, connector_detected = false, connector_from_marker = false;
  bool homed = false, calibrated = false;
  bool touched = false;          // ARM_INIT's touch-off found the pad
  double tool_correction_m = 0;  // the tool length correction it gave (along x_E), m
  // The press on the stab handle's spring (ArmConfig.connector_touch): the seat found, and
  // how far above the handle estimate it was (along the stab's axis, up), m.
  bool connector_touched = false;
  double connector_touch_height_m = 0;
  bool connector_centred = false;  // the centring found the stab's axis in both directions
  bool valve_turned = false, unplugged = false, plugged = false, parked = false;
  struct Reached {
    std::string name;
    double t_s = 0;
    double error_est_m = 0;  // tip error by the vehicle's own estimate, m
    // The true tip error the vehicle expects: error_est_m with the arm calibration's residual
    // and the error budget of the waypoint's reference (arm budget_*_m), RMS, m.
    double error_expected_m = 0;
    Eigen::Vector3d target_a = Eigen::Vector3d::Zero();  // in A, m
  };
  std::vector<Reached> waypoints;
  std::string failure;
  int valve_detections = 0, marker_detections = 0, gripper_detections = 0;
  // The handle in the left camera by each source at the last planning (DETECT, then
  // CONNECTOR_PLUG's fresh detections), m; none where that source was not seen.
  std::optional<Eigen::Isometry3d> handle_marker_c, handle_valve_c;
  // The handle seen directly (HandleDetector at DETECT: the fits averaged, at the depth of
  // the marker's and the valve's estimate; at the grasp's planning on the level axis); none
  // when not seen (and at the plug: the stab is then in the gripper).
  std::optional<Eigen::Isometry3d> handle_seen_c;
  // "marker", "valve", "marker+valve" (fused), "seen" (the body fitted in the images)
  std::string handle_source;
  // The stereo pair's disparity offset re-estimated at DETECT from the valve's geometry, px
  // (subtracted from every disparity from then on); none when not estimated.
  std::optional<double> disparity_offset_px;
};

class Manipulation {
 public:
  explicit Manipulation(ManipulationConfig cfg);  // throws std::invalid_argument
  // Begin the docked intervention (vehicle docked).
  void start(double t_s);
  // The owner redocked after kUndockRequested: plug from fresh detections.
  void redocked(double t_s);
  // Abort: release where safe, lift, park (then kAbortDone).
  void abort(double t_s, const std::string& why);
  ManipSnapshot snapshot() const;
  // A fresh component after a restart of the vehicle's process in a tool operation: the arm
  // stopped where it is (kHeld), homed with the kept zeros, the jaws as they were. resume()
  // does nothing then (the stage's progress is gone); abort() releases where safe, lifts
  // and parks from the homed angles (without the servo's calibration, a few mrad).
  void restore_held(const ManipSnapshot& m, double t_s);
  bool restored() const { return restored_; }
  // Link-loss failsafe: finish the current safe step, then park the arm and hold
  // (stage kSafePark, then kHeld). Nothing to do in kIdle, kDone, kUndockRequested or the
  // abort stages (an abort already ends parked). Idempotent.
  void safe_park(double t_s, const std::string& why);
  // Link back and the operator resumed: continue the intervention where the failsafe left it
  // (stage resume_stage(), planned afresh from the current detections). No-op unless kHeld
  // or kSafePark.
  void resume(double t_s);
  bool held() const { return stage_ == ManipStage::kHeld; }
  ManipStage resume_stage() const;  // where resume() continues
  ManipOutputs update(const ManipInputs& in, double t_s);

  ManipStage stage() const { return stage_; }
  bool arm_active() const {
    return stage_ != ManipStage::kIdle && stage_ != ManipStage::kDone &&
           stage_ != ManipStage::kAbortDone && stage_ != ManipStage::kUndockRequested &&
           stage_ != ManipStage::kHeld;
  }
  const ManipReport& report() const { return report_; }
  const ManipulationConfig& config() const { return cfg_; }
  unsigned attempt() const { return static_cast<unsigned>(retries_ + 1); }
  // Joint estimate (homed and servo-corrected), rad.
  arm::JointVec q() const { return servo_.corrected(reading_ + zero_); }
  // The same estimate in the calibrated arm's own joints (servo().calibrated_kinematics()), rad.
  arm::JointVec q_calibrated() const { return reading_ + zero_ + servo_.offset(); }
  // Homing's joint zeros (angle = reading + zero), rad; zero until homed.
  const arm::JointVec& homing_zero() const { return zero_; }
  const arm::Kinematics& kinematics() const { return kin_; }
  const arm::VisualServo& servo() const { return servo_; }
  // The Cartesian waypoint the arm is servoing to in this update (none while idle, homing,
  // calibrating or in a joint-space move such as the park).
  const std::optional<arm::Waypoint>& target() const { return target_; }
  // The stereo pair as the vehicle uses it now (the calibration, with the disparity offset
  // re-estimated at DETECT).
  const triton::perception::StereoModel& stereo() const { return stereo_; }
  // The connector handle (socket top) in the left stereo camera the plans use (DETECT's, then
  // CONNECTOR_PLUG's fresh detection); none before the first.
  const std::optional<Eigen::Isometry3d>& T_c_h() const { return T_c_h_; }

 private:
  void enter(ManipStage s, double t_s, const std::string& why, ManipOutputs* out);
  void fail_or_retry(double t_s, const std::string& why, ManipOutputs* out);
  void perceive(const ManipInputs& in, double t_s, ManipOutputs* out);
  bool move_to(const arm::Waypoint& w, double t_s, ManipOutputs* out);
  // ARM_INIT after the calibration: plan the touch-off (plan_ = its hover waypoint), close the
  // jaws; false (and aborted) when the valve is unknown or the spot out of reach.
  bool start_touch_off(double t_s, ManipOutputs* out);
  // How far ARM_INIT's calibration is from the tank day's file (cfg_.hand_eye), as an event.
  std::string hand_eye_event() const;
  // The handle in A from this stage's marker and valve samples (kept in handle_seen_, then
  // fuse_handle); nullopt with neither.
  std::optional<Eigen::Isometry3d> estimate_handle(bool marker_ok, bool valve_ok,
                                                   ManipOutputs* out);
  // The handle in A from the marker's and the valve's poses in the camera (see
  // handle_agree_m; levelled with `level`, handle_axis_from_drawing), with the offsets learnt
  // where the handle was seen; no side effects.
  struct HandleSeen;
  struct HandleChoice {
    std::optional<Eigen::Isometry3d> marker_a, valve_a;  // each source's handle, T_a_h
    std::optional<Eigen::Isometry3d> T_a_h;              // the one chosen
    std::string source;                                  // as ManipReport::handle_source
    std::string note;                                    // why not the preferred, if not
  };
  HandleChoice choose_handle(const HandleSeen& seen, bool level) const;
  // T_a_h from handle_seen_ with the current T_a_c (choose_handle, then the handle seen
  // directly where it was); sets T_c_h_, report_.handle_* and report_.connector_from_marker.
  std::optional<Eigen::Isometry3d> fuse_handle(ManipOutputs* out);
  // The press on the handle's spring found the seat at seat_a (A) (height: it did), and the
  // centring its axis along the directions in `across` (A, unit): each source's estimate
  // (marker, valve) learns its offset to it along z_H and those, kept in socket_learned_.
  void learn_seat(const Eigen::Vector3d& seat_a, bool height,
                  const std::vector<Eigen::Vector3d>& across, ManipOutputs* out);
  // The centring's result as a seat (A) from the scan's axis at the height it scanned: the
  // directions found appended to `across`, an event.
  Eigen::Vector3d centred_seat(const arm::CentreScan::Output& o, const Eigen::Vector3d& seat_a,
                               std::vector<Eigen::Vector3d>* across, ManipOutputs* out) const;
  // Whether the next grasp of CONNECTOR_UNPLUG presses on the handle's spring first.
  bool connector_touch_pending() const;
  // The press on the handle's spring from touch_p_a_ (the seat believed) along touch_n_a_
  // (up the stab's axis): the waypoint connector_touch_lift_m above the seat to start from
  // (at's roll); the start (false: out of the arm's reach, an event); each update: none while
  // pressing, then the seat's height above the believed one, m, or NaN (failed, an event).
  arm::Waypoint press_lift(const arm::Waypoint& at, const char* name) const;
  bool start_press(double roll_rad, ManipOutputs* out);
  std::optional<double> update_press(double t_s, ManipOutputs* out);
  // DETECT's end: the agreeing handle fits averaged into handle_seen_.T_c_s (and the report),
  // or the reason there is no sighting, as an event.
  void take_handle_fits(ManipOutputs* out);
  bool missed_with(const std::string& source) const;  // a grasp missed with that handle source
  void grip(triton::hw::GripperCommand::Action a, ManipOutputs* out);
  bool gripper_settled(double t_s) const;
  // VALVE_TURN's turn step (wrist past the quarter turn until the end-stop current).
  enum class Turn { kTurning, kAtStop, kFreeTurn, kStuck };
  Turn turn_valve(double t_s, ManipOutputs* out);
  arm::Waypoint plug_post() const;                // above the seated stab after the release
  void safe_step(double t_s, ManipOutputs* out);  // kSafePark
  double stage_timeout_s(ManipStage s) const;
  std::optional<Eigen::Isometry3d> average(const std::vector<Eigen::Isometry3d>& v) const;
  // T_a_v from a valve pose in the left camera (levelled with valve_axis_from_drawing).
  Eigen::Isometry3d valve_in_arm(const Eigen::Isometry3d& T_c_v) const;
  // A frame drawn with its z along z_A, turned so it is: x_X's horizontal part kept.
  static Eigen::Isometry3d level_in_arm(const Eigen::Isometry3d& T_a_x);
  // DETECT: the disparity offset from the valve frames seen so far (median), the pair
  // corrected with it and this stage's valve and marker samples computed again; marks the
  // estimate tried (disparity_pending() false from then on).
  void correct_disparity(ManipOutputs* out);
  // The disparity offset is still to be estimated in this intervention (DETECT before
  // ARM_INIT's calibration, not yet tried).
  bool disparity_pending() const;
  bool disparity_tried_ = false;

  ManipulationConfig cfg_;
  arm::Kinematics kin_;
  arm::Homing homing_;
  arm::VisualServo servo_;
  arm::Controller ctl_;
  arm::GraspPlanner planner_;
  arm::WaypointSettle settle_;              // the final settle at precise waypoints
  arm::TouchOff touch_;                     // ARM_INIT's touch-off on the touch pad
  arm::CentreScan centre_;                  // the centring on the stab handle's spring
  triton::perception::StereoModel stereo_;  // cfg_.stereo, then corrected (correct_disparity)
  triton::perception::ValveDetector valve_det_;
  triton::perception::MarkerDetector marker_det_;
  triton::perception::HandleDetector handle_det_;  // with stereo_

  ManipStage stage_ = ManipStage::kIdle;
  ManipStage aborted_from_ = ManipStage::kIdle;
  int sub_ = 0;
  int retries_ = 0;
  double stage_start_s_ = 0, sub_start_s_ = 0;
  arm::JointVec reading_ = arm::JointVec::Zero(), current_ = arm::JointVec::Zero();
  arm::JointVec zero_ = arm::JointVec::Zero();
  arm::JointVec qdot_ = arm::JointVec::Zero();
  double gripper_opening_ = 1.0, gripper_changed_s_ = 0, last_opening_ = 1.0;
  triton::hw::GripperCommand::Action grip_action_ = triton::hw::GripperCommand::ACTION_UNSPECIFIED;
  bool have_state_ = false;
  // Latest detections (camera frame) and their times.
  std::vector<Eigen::Isometry3d> valve_samples_, marker_samples_;  // T_c_v, T_c_m (connector)
  // DETECT's sightings behind those samples, kept to compute them again with a corrected pair.
  std::vector<triton::perception::ValveDetection> valve_seen_;
  std::vector<
      std::pair<triton::perception::MarkerPose, std::optional<triton::perception::MarkerPose>>>
      connector_seen_;
  std::optional<Eigen::Isometry3d> T_c_v_, T_c_h_;
  // What the last handle estimate was made from (camera frame; averaged), so that it can be
  // composed in A again once ARM_INIT has calibrated T_a_c.
  struct HandleSeen {
    std::optional<Eigen::Isometry3d> T_c_m, T_c_v;
    std::optional<Eigen::Isometry3d> T_c_s;  // the handle seen directly (fits averaged)
    bool depth_seen = false;                 // T_c_s's depth from the pair, not the estimate
    double valve_angle_rad = 0;
  } handle_seen_;
  std::vector<triton::perception::HandleFit> handle_fits_;  // DETECT's direct fits (found)
  std::string handle_fit_detail_;  // the last fit's outcome (why not, if not)
  // Where the handle was seen: the marker's and the valve's estimate to it, in H, m.
  struct SocketLearned {
    Eigen::Vector3d from_marker_h = Eigen::Vector3d::Zero(), from_valve_h = Eigen::Vector3d::Zero();
  };
  std::optional<SocketLearned> socket_learned_;
  // The press on the handle's spring: pending (before the first grasp of an attempt that has
  // not yet pressed), done (its seat taken into socket_learned_ along z_H).
  bool connector_touch_done_ = false;
  bool connector_centred_ = false;  // the centring found the axis: the seen handle no longer used
  std::vector<Eigen::Vector3d> centre_across_;  // the directions the centring found (A)
  // The handle sources ("marker+valve", "marker", "valve") a grasp missed with in this
  // intervention: the next estimate prefers one not yet missed with.
  std::vector<std::string> handle_missed_;
  std::optional<Eigen::Isometry3d> gripper_T_c_m_;
  Eigen::Vector3d touch_p_a_ = Eigen::Vector3d::Zero(), touch_n_a_ = Eigen::Vector3d::UnitZ();
  std::optional<arm::Waypoint> sight_;  // the touch-off's marker sighting before the valve
  int sight_accepted_ = 0;              // the servo's accepted sightings on arrival there
  double touch_overtravel_m_ = 0;       // the touch-off's descent below the pad the arm reaches, m
  double valve_angle_rad_ = 0;
  bool restored_ = false;           // restore_held: a restart in a tool operation
  bool holding_free_stab_ = false;  // grasped and out of the socket: never open
  std::vector<arm::Waypoint> plan_;
  std::optional<arm::Waypoint> target_;  // the waypoint servoed to in this update
  size_t wp_ = 0;
  double stall_since_s_ = -1;
  int cal_pose_ = 0, cal_frames_ = 0;
  ManipReport report_;
  // Link-loss failsafe: the stage it interrupted, where resume() continues, the retries of
  // the interrupted stage, and events raised outside update() (emitted by the next update).
  ManipStage safe_from_ = ManipStage::kIdle, resume_stage_ = ManipStage::kIdle;
  int safe_retries_ = 0;
  bool finishing_ = false;       // kSafePark: the safe step (turn, pull, plug) not yet done
  bool resume_pending_ = false;  // resume() came while finishing: continue once it is done
  arm::Waypoint safe_lift_;      // kSafePark: the lift clear before the park
  std::vector<std::string> pending_events_;
};

}  // namespace triton::autonomy
