// The ECA ARM5E on the vehicle (issue 8): nominal kinematics (FK, Jacobian,
// IK), homing against the joint limits by motor current, visual servoing with
// the gripper marker (T_a_c calibration, then joint offsets held while the
// marker is unseen), grasp planning relative to the detected objects, and the
// J+ joint-velocity controller with the Jacobian's orientation rows zeroed.
// Frames: A = arm base (axes of B), E = end-effector (x_E = approach axis,
// y_E = the V notch / jaw direction), C = stereo left camera. No I/O.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "triton/config/arm.pb.h"

namespace triton::arm {

constexpr int kJoints = 4;  // slew, shoulder, elbow, wrist roll
using JointVec = Eigen::Vector4d;

// Validates the config (throws std::invalid_argument naming the field).
void validate(const triton::config::ArmConfig& cfg);

class Kinematics {
 public:
  explicit Kinematics(const triton::config::ArmConfig& cfg);
  // Tip pose in A.
  Eigen::Isometry3d fk(const JointVec& q) const;
  // Geometric Jacobian in A: rows 0-2 tip velocity, 3-5 angular velocity.
  Eigen::Matrix<double, 6, kJoints> jacobian(const JointVec& q) const;
  // Tip at p_a with the elbow down (q2 <= 0) and the given wrist roll; nullopt if out of reach.
  std::optional<JointVec> ik(const Eigen::Vector3d& p_a, double roll_rad) const;
  // Joints of a measured tip pose (position -> q0..q2, orientation -> roll).
  std::optional<JointVec> ik(const Eigen::Isometry3d& T_a_e) const;
  // Wrist roll laying y_E along +-y_dir_a (mod pi) at joints q, the candidate
  // closest to near_rad whose [roll, roll + extra_rad] stays inside the limits.
  double roll_for(const JointVec& q, const Eigen::Vector3d& y_dir_a, double near_rad,
                  double extra_rad = 0) const;
  double lo(int j) const { return lo_[static_cast<size_t>(j)]; }
  double hi(int j) const { return hi_[static_cast<size_t>(j)]; }
  bool within_limits(const JointVec& q, double margin_rad = 0) const;
  const Eigen::Isometry3d& T_b_a() const { return T_b_a_; }

 private:
  Eigen::Isometry3d T_b_a_;
  double a1_, l2_, l3_, lt_;
  std::array<double, kJoints> lo_{}, hi_{};
};

// The arm with its link lengths corrected by dl_m (shoulder offset, upper arm, forearm + tool,
// as VisualServo::length_corrections_m) and its tool beyond the gripper marker by dtool_m.
Kinematics with_lengths(triton::config::ArmConfig cfg, const Eigen::Vector3d& dl_m,
                        double dtool_m = 0);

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

// Visual servoing: T_a_c = T_a_e(q) * (T_c_m * T_m_e)^-1 at the calibration
// poses. With samples from one pose, the mean of those poses; with samples
// from three or more poses, the SVD rigid fit of the marker centres predicted
// by forward kinematics (A) to the detected ones (C), which does not depend
// on the marker's orientation estimate (the least accurate part of a small
// marker's pose); with six or more samples refined together with offsets of
// slew, shoulder and elbow (what homing leaves: the limits' miscalibration),
// which become the initial joint offsets; with calibrate_lengths also with
// corrections of the shoulder offset, upper arm and forearm + tool lengths, a
// least-squares fit with priors (the arm's tolerances, config) over all the
// poses' marker centres. Thereafter each gripper-marker detection gives the marker
// centre in A = T_a_c * p_c_m; the joint estimate is the IK of that point on the
// calibrated arm (Gauss-Newton over slew, shoulder and elbow from the internal
// estimate; the wrist roll does not move the tip and keeps its reading), and the
// offset = estimated - internal (low-pass), held while the marker is unseen.
// corrected() gives the joints of the nominal arm whose tip is the calibrated
// arm's tip, so the planner and controller (nominal kinematics) put the
// calibrated tip on their targets.
class VisualServo {
 public:
  VisualServo(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // One calibration sample (any number of poses).
  void add_calibration(const JointVec& q_internal, const Eigen::Isometry3d& T_c_m);
  // Compute T_a_c from the samples; false if there are fewer than calibration_samples.
  bool finish_calibration();
  int calibration_size() const { return static_cast<int>(samples_.size()); }
  bool calibrated() const { return calibrated_; }
  const Eigen::Isometry3d& T_a_c() const { return T_a_c_; }
  // RMS residual of the marker centres after the calibration fit, m (0 for one pose).
  double calibration_rms_m() const { return cal_rms_m_; }
  // A frame: internal joint estimate and the gripper marker if seen. Returns
  // whether the offset was updated.
  bool update(const JointVec& q_internal, const std::optional<Eigen::Isometry3d>& T_c_m);
  const JointVec& offset() const { return offset_; }
  // Joint estimate in the nominal arm's joints (see above), rad.
  JointVec corrected(const JointVec& q_internal) const;
  // The calibrated arm (nominal until a length fit) and its length corrections:
  // shoulder offset, upper arm, forearm + tool, m.
  const Kinematics& calibrated_kinematics() const { return cal_kin_; }
  const Eigen::Vector3d& length_corrections_m() const { return dl_m_; }
  // The tool beyond the gripper marker, which the marker cannot see: a correction of the
  // tool length along x_E (the touch-off's), m. The marker stays where it is on the wrist;
  // only the tip moves. Cleared by reset() and by a new calibration.
  void set_tool_correction(double dtool_m);
  double tool_correction_m() const { return dtool_m_; }
  int accepted() const { return accepted_; }
  int rejected() const { return rejected_; }
  void reset();

 private:
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
  Kinematics cal_kin_;
  Eigen::Vector3d dl_m_ = Eigen::Vector3d::Zero();
  double dtool_m_ = 0;
  Eigen::Isometry3d T_e_m_, T_a_c_ = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> samples_;      // T_a_c per sample
  std::vector<Eigen::Vector3d> cal_a_, cal_c_;  // marker centre in A (FK), in C
  std::vector<JointVec> qs_;                    // joints of each calibration sample
  bool calibrated_ = false;
  double cal_rms_m_ = 0;
  JointVec offset_ = JointVec::Zero();
  int accepted_ = 0, rejected_ = 0;
};

struct Waypoint {
  std::string name;
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();  // tip target in A, m
  double roll_rad = 0;                            // wrist roll target, rad
  double tolerance_m = 0.002;                     // tip tolerance, m
};

// qdot = J+ x_e with the orientation rows of J zeroed (the tip position is
// servoed; the wrist roll is servoed in joint space), joint limits respected.
class Controller {
 public:
  struct Output {
    JointVec qdot_radps = JointVec::Zero();
    bool reached = false;
    double error_m = 0;  // tip position error, m
    double roll_error_rad = 0;
  };
  Controller(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  Output update(const JointVec& q, const Waypoint& w) const;
  // Joint-space move (park, calibration pose): P control, speed-limited.
  Output joint_move(const JointVec& q, const JointVec& target, double tolerance_rad) const;

 private:
  JointVec limit_speeds(JointVec qdot) const;
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
};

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

// The final settle at a precise waypoint (tolerance <= ArmConfig.position_tolerance_m): the
// controller's `reached` is the moment the tip enters the tolerance, ~position_tolerance_m off
// along the approach; the settle keeps servoing until the believed error is within
// settle_tolerance_m or settle_max_s has passed since the tip first came inside (encoder
// counts may keep the believed error above a tight tolerance). Waypoints with a looser
// tolerance (transition, abort lift) pass straight through. Once settled, a waypoint stays
// reached while the controller says so; a new waypoint name (or reset()) settles afresh.
class WaypointSettle {
 public:
  explicit WaypointSettle(const triton::config::ArmConfig& cfg);
  bool update(const Waypoint& w, const Controller::Output& o, double t_s);
  void reset();

 private:
  double tolerance_m_, settle_tolerance_m_, settle_max_s_;
  std::string name_;
  double since_s_ = -1;
  bool settled_ = false;
};

// Waypoints relative to the detected objects (poses in A).
class GraspPlanner {
 public:
  GraspPlanner(const triton::config::ArmConfig& cfg, const Kinematics& kin);
  // Valve (T_a_v: V at the T cross, y_V along the crossbar): pre-manipulation
  // above the cross, manipulation at the cross, post-manipulation above it
  // (after the turn: roll + valve_turn_rad). Empty if out of reach.
  std::vector<Waypoint> valve(const Eigen::Isometry3d& T_a_v) const;
  // Transition height above an object, keeping the roll.
  Waypoint transition(const Eigen::Vector3d& p_a, double roll_rad) const;
  // Connector (T_a_h: handle, z_H down the socket axis): pre-manipulation
  // above the handle, manipulation at it, unplug (lifted along -z_H).
  std::vector<Waypoint> connector_unplug(const Eigen::Isometry3d& T_a_h) const;
  // Plug: the held stab above the socket (pre), then down to the seat (T_a_h
  // = the handle's seated pose from a fresh detection).
  std::vector<Waypoint> connector_plug(const Eigen::Isometry3d& T_a_h) const;

 private:
  std::optional<Waypoint> at(const std::string& name, const Eigen::Vector3d& p_a,
                             const Eigen::Vector3d& y_dir_a, double extra_rad) const;
  triton::config::ArmConfig cfg_;
  const Kinematics* kin_;
};

// Pose from config (R = Rz Ry Rx).
Eigen::Isometry3d pose_of(const triton::config::PoseConfig& p);
JointVec joints_of(const google::protobuf::RepeatedField<double>& v, const char* field);

}  // namespace triton::arm
