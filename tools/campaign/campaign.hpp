// Docking trials in lock-step, in-process: the simulator (triton_sim) and the onboard
// pipeline (triton_autonomy) stepped together at 10 Hz, scored with the simulator's ground
// truth; optionally with the vehicle's compute time charged as latency (LatencySpec).
// Tool/test code: it links both, the autonomy never sees the truth.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/config/calibration.pb.h"
#include "triton/config/sim.pb.h"
#include "triton/perception/valve_detector.hpp"
#include "triton/sim.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::sim {
class Simulator;
}

namespace triton::campaign {

// Seeds: every protocol reports on seeds from kReportingSeedBase up, a range no tuning used;
// tuning and development use seeds below it (docs/campaigns.md "Seeds").
constexpr std::uint64_t kReportingSeedBase = 500000;
// Reporting seeds a later change was worked out on: development seeds since (paper-sea
// 510001-510040, paper-manipulation 520001-520100, faults 540001-546999: the sensor-health
// thresholds and table were set on their first runs, and its gate time on sea seed 510040).
struct SeedRange {
  std::uint64_t first, last;
};
constexpr SeedRange kRetiredSeeds[] = {{510001, 510040}, {520001, 520100}, {540001, 546999}};
inline bool reporting_seed(std::uint64_t seed) {
  if (seed < kReportingSeedBase)
    return false;
  for (const SeedRange& r : kRetiredSeeds)
    if (seed >= r.first && seed <= r.last)
      return false;
  return true;
}

// How the vehicle's compute time enters the simulated world (docs/campaigns.md "Latency").
// kNone: lock-step, the world stands still while the vehicle computes (exact, reproducible:
// the tests and debugging). kMeasured: each update's outputs reach the actuators after the
// wall-clock time that update took (times scale: a slower onboard computer), so the results
// depend on the machine and its load. kFixed: the same latency for every update
// (reproducible).
struct LatencySpec {
  enum class Mode { kNone, kMeasured, kFixed };
  Mode mode = Mode::kNone;
  double fixed_s = 0;  // kFixed: the latency of every update, s
  double scale = 1;    // kMeasured: the measured compute time is charged times this
  // The latency charged to an update that took compute_s of wall-clock time, s.
  double latency_s(double compute_s) const;
  // "none", "measured", "measured x3", "fixed 50 ms".
  std::string name() const;
};
// --latency's value: none | measured | a fixed latency in ms (>= 0); scale is
// --latency-scale's (a factor > 0, other than 1 only with measured). Throws
// std::invalid_argument naming the option and the value.
LatencySpec parse_latency(const std::string& value, const std::string& scale = "1");

// One trial's timing: the wall-clock compute time of each Autonomy::update (measured in every
// mode) and what the latency mode made of it.
struct TimingStats {
  std::string latency = "none";  // LatencySpec::name() of the mode the trial ran in
  std::uint32_t updates = 0;
  double compute_p50_ms = 0, compute_p99_ms = 0, compute_max_ms = 0;
  double latency_max_ms = 0;   // the largest latency charged to an update
  std::uint32_t overruns = 0;  // updates whose latency exceeded the exchange period
  // Camera frames a newer frame of the same camera replaced while the vehicle was busy.
  std::uint32_t frames_skipped = 0;
};
// Nearest-rank percentiles (p50, p99) and the maximum of compute times, ms (zeros when empty).
void compute_percentiles(std::vector<double> compute_ms, TimingStats* stats);

// What the vehicle's calibration day measured on a trial's world (calibrate_vehicle).
struct CalibrationDay {
  std::string failure;                        // why a calibration could not be made ("" when done)
  double front_fx_rel = 0, front_fy_rel = 0;  // (estimate - true) / true
  double front_cx_px = 0, front_cy_px = 0;    // estimate - true, px
  double front_rms_px = 0;                    // reprojection RMS
  int front_views = 0;                        // views used
  double mount_rotation_deg = 0;              // angle of R_b_c,est R_b_c,true^T
  double mount_position_m = 0;                // |p_b_c,est - p_b_c,true|
  double stereo_baseline_rel = 0;             // (estimate - true) / true
  double stereo_rotation_deg = 0;             // angle of R_est R_true^T
  double stereo_rms_px = 0;
  int stereo_pairs = 0;
  // Dynamics (with --calibrated-dynamics; score_dynamics: the fit against the truth in the
  // vehicle's thrust scale, dynamics_truth): the largest |estimate
  // / true - 1| of the masses and inertia, of the damping terms, of W - B, and of the thrusters'
  // forward thrust and reverse ratio.
  bool dynamics = false;
  double dyn_mass_rel = 0, dyn_damping_rel = 0, dyn_buoyancy_rel = 0;
  double dyn_thrust_rel = 0, dyn_reverse_rel = 0;
  double dyn_fit_ratio = 0;  // worst axis
  // Why the run or the fit was refused ("" when made); the vehicle then keeps the drawing's
  // model.
  std::string dynamics_refused;
  // The DVL yaw and AHRS heading offset (with --calibrated-heading; fly_heading_run, the
  // estimate), estimate - truth, deg: the DVL's yaw about z_B; the AHRS offset against its
  // constant part (bias and mount) and against the offset with the magnetic deviation and the
  // wander where it was measured (HeadingRun::ahrs_lumped_rad). The estimate's own sigmas, deg.
  bool heading = false;
  double dvl_yaw_err_deg = 0, ahrs_offset_err_deg = 0, ahrs_lumped_err_deg = 0;
  double dvl_yaw_sigma_deg = 0, ahrs_offset_sigma_deg = 0;
  // Why the run or the estimate was refused ("" when made); the vehicle then keeps 0.
  std::string heading_refused;
};

// The hull's contacts that make a calibration run not free motion: with the
// panel, its structure or shelf, the seabed or a wall, and reaching the surface (the sim holds
// the vehicle there, as it does at a wall).
class HullContacts {
 public:
  // After each step of the run's simulator.
  void update(triton::sim::Simulator& sim);
  bool empty() const { return seen_.empty(); }
  const std::vector<std::string>& seen() const { return seen_; }  // "wall at 312.4 s"
  // "" when free; else "the hull touched the tank 2 times (wall at 312.4 s, surface at 400.0 s)".
  std::string refusal() const;

 private:
  std::vector<std::string> seen_;
  bool at_surface_ = false;
};

// The calibration tank (config/scenarios/tank.pbtxt) with a trial's as-built vehicle: its plant,
// thrusters, DVL, AHRS and depth sensor (`trial` is the trial's drawn world).
triton::config::SimConfig calibration_tank(const std::string& root,
                                           const triton::config::SimConfig& trial);

// The tank's dynamics run: the vehicle flies config/calibration/dynamics_run.pbtxt with its
// ManoeuvreProgram in the calibration tank (config/scenarios/tank.pbtxt) with the trial's
// as-built vehicle (its plant, thrusters and sensors); the messages its hardware interface
// carried.
struct DynamicsRun {
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::Depth> depth;
  std::vector<triton::hw::ThrusterSetpoints> thrusters;
  HullContacts contacts;                    // during the run
  double min_depth_m = 0, max_depth_m = 0;  // the vehicle's true depth range during the run
  double duration_s = 0;
  triton::config::SimConfig world;  // the tank with the trial's vehicle (truth; scoring only)
};
DynamicsRun fly_dynamics_run(const std::string& root, const triton::config::SimConfig& scfg,
                             std::uint64_t seed, const triton::config::ControlConfig& control);
// The run's messages as the fit reads them.
triton::calibration::DynamicsRecording recording_of(const DynamicsRun& run);
// What a perfect identification would give for a simulated vehicle, in the thrust scale the
// fit keeps (each group's mean forward thrust as control.pbtxt draws it; docs/calibration.md):
// the true plant divided by the group's mean true/drawn forward thrust.
// The identified dynamics against that truth into day's dyn_* figures.
void score_dynamics(const triton::config::DynamicsCalibration& d,
                    const triton::config::DynamicsCalibration& truth, CalibrationDay* day);
triton::config::DynamicsCalibration dynamics_truth(const triton::config::SimConfig& world,
                                                   const triton::config::ControlConfig& control);

// The tank day's hand-eye run: a paper-manipulation trial's vehicle docks and runs ARM_INIT
// (homing, the calibration poses, the touch-off); a recorder started as ARM_INIT begins and
// stopped as it ends keeps what the hardware interface carried to the vehicle (hw.arm_joints,
// hw.arm_currents, the stereo pair's hw.camera frames as JPEG, quality jpeg_quality, or PNG when
// it is 0), in the order the vehicle received them.
struct HandEyeRun {
  struct Message {
    std::string topic;
    double stamp_s = 0;
    std::string bytes;  // the serialised message
  };
  std::vector<Message> messages;
  std::string failure;              // why there is no recording ("" when ARM_INIT ran to its end)
  std::vector<std::string> events;  // the vehicle's, during ARM_INIT
  // The vehicle's own on-line ARM_INIT calibration at its end (the vehicle's belief).
  triton::config::HandEyeCalibration online;
  // The world's truth: the left stereo camera in A; homing_zero_rad = the vehicle's homing's,
  // joint_offset_rad = the true encoder zeros (true angle - reading) minus them; the true link
  // lengths - the drawing's.
  triton::config::HandEyeCalibration truth;
  double duration_s = 0;
};
// manipulation: the vehicle's manipulation config (nullptr: root's config/vehicle files).
HandEyeRun fly_hand_eye_run(const std::string& root, const std::string& scenario,
                            triton::config::SimWorld world, std::uint64_t seed,
                            int jpeg_quality = 95,
                            const autonomy::ManipulationConfig* manipulation = nullptr);
// The run's messages as an MCAP recording, in their order. Throws std::runtime_error naming the
// file when it cannot be written; returns the messages' bytes.
std::size_t write_hand_eye_recording(const std::string& path, const HandEyeRun& run);

struct TrialSpec {
  std::string scenario = "tank";  // config/scenarios/<name>.pbtxt
  std::uint64_t seed = 1;
  // The world of the trial (the library's default is the exact one; triton-campaign's is
  // the as-built world).
  triton::config::SimWorld world = triton::config::WORLD_NOMINAL;
  double max_time_s = 900;  // simulated, s
  bool record = false;      // keep the time series (for plots)
  LatencySpec latency;      // default: lock-step
  // The vehicle calibrates its cameras on the trial's world first (calibrate_vehicle) instead
  // of believing the drawings' files.
  bool calibrated = false;
  // With calibrated: it identifies its dynamics too (fly_dynamics_run, the fit) and its
  // controller uses them.
  bool calibrated_dynamics = false;
  // With calibrated: it calibrates its DVL yaw and AHRS heading offset too (fly_heading_run,
  // with its calibrated front camera) and its navigation uses them.
  bool calibrated_heading = false;
  // A sensor fault injected in the trial's world (the faults protocol): it begins when the
  // mission first enters `phase` (its start_s then counts from there), or at its start_s when
  // phase is PHASE_UNSPECIFIED. A trial held by a failsafe ends hold_after_s after the hold.
  struct Fault {
    triton::config::SimFault fault;
    triton::telemetry::Phase phase = triton::telemetry::PHASE_UNSPECIFIED;
  };
  std::vector<Fault> faults;
  double hold_after_s = 60;
};

// What a trial with a sensor fault saw (TrialSpec::faults).
struct FaultOutcome {
  double begin_s = -1;   // the fault began, s (-1: never: the phase was not reached)
  double detect_s = -1;  // the vehicle's monitor named the sensor faulty, s
  triton::telemetry::Phase detect_phase = triton::telemetry::PHASE_UNSPECIFIED;
  std::string detail;  // the monitor's line
  // The first reaction after it began: "abort", a hold ("stop and hold station", ...) or ""
  // (none), the phase it was taken in and the sensor it was for (the injected one, or one a
  // fault led to: "navigation" when the position grew uncertain).
  std::string reaction;
  double reaction_s = -1;
  triton::telemetry::Phase reaction_phase = triton::telemetry::PHASE_UNSPECIFIED;
  std::string reaction_sensor;
  // What the vehicle's table gives there ("none", "abort", a hold): for the reaction's sensor,
  // phase and seat when it reacted, else for the injected sensor where it was detected.
  std::string table;
  bool false_dock = false;  // the vehicle decided docked and the probes never seated
  std::uint32_t arm_collisions_at_begin = 0;  // the truth's arm contacts when it began, count
};

struct Sample {
  double t_s = 0;
  Eigen::Vector4d true_p =
      Eigen::Vector4d::Zero();  // vehicle in P: x y z (m), yaw rel. facing (rad)
  Eigen::Vector4d est_p = Eigen::Vector4d::Zero();  // the same from the vehicle's estimates
  bool est_valid = false;
  triton::telemetry::Phase phase = triton::telemetry::PHASE_IDLE;
};

struct TrialResult {
  TrialSpec spec;
  // Success: the vehicle decided it was docked, the probes were seated, the mission reached
  // DONE (undocked) and nothing collided during the whole mission.
  bool success = false;
  std::string failure;         // empty on success
  std::string infeasible;      // the drawn world cannot be done: not scored as a failure
  double docking_time_s = -1;  // start -> the vehicle decided it is docked, s
  bool predock_valid = false;  // the 0.7 m waypoint was reached
  Eigen::Vector4d predock_true =
      Eigen::Vector4d::Zero();                            // vehicle - waypoint in P (truth): m, rad
  Eigen::Vector4d predock_est = Eigen::Vector4d::Zero();  // the same as the vehicle estimated it
  // The navigation filter's 1-sigma of the vehicle's pose in P at the same moment: x y z
  // (m), yaw (rad: the panel heading's and the AHRS heading's). predock_est - predock_true
  // is the error it is the sigma of.
  Eigen::Vector4d predock_nav_sigma = Eigen::Vector4d::Zero();
  // The same with the camera calibration's stated residual (what the vehicle reports in
  // PanelEstimate.p_p_b_covariance).
  Eigen::Vector4d predock_believed_sigma = Eigen::Vector4d::Zero();
  double sim_time_s = 0, wall_time_s = 0;
  std::uint32_t collisions = 0;  // during the whole mission
  std::uint32_t attempts = 1;
  std::uint64_t detections = 0, detections_found = 0;
  triton::telemetry::Phase final_phase = triton::telemetry::PHASE_IDLE;
  std::vector<std::pair<double, std::string>> phases;  // start time, name
  std::vector<Sample> samples;
  triton::sim::AsBuiltWorld as_built;         // the world drawn for the trial
  std::optional<CalibrationDay> calibration;  // when the vehicle calibrated first
  std::string log;
  TimingStats timing;
  FaultOutcome fault;  // with TrialSpec::faults
};

// A scenario for a trial: config/scenarios/<name>.pbtxt in the given world.
triton::config::SimConfig load_trial_scenario(const std::string& root, const std::string& scenario,
                                              triton::config::SimWorld world);

// The vehicle's shipped config for a trial, with what the operators know as the scenario
// declares it (SimConfig.operators): a known start (the simulator's true start as measured:
// exact in the nominal world, with the declared start_sigma_m in the as-built world; the
// panel from the first detection) or the USBL fixes.
triton::autonomy::AutonomyConfig vehicle_config(const std::string& root,
                                                const triton::sim::Simulator& sim,
                                                std::uint64_t seed);
// The operators' commands at t = 0 before `start`: the panel heading prior when the scenario
// declares one (the true heading with the declared error). seq is advanced per command.
std::vector<triton::cmd::Command> operator_commands(const triton::sim::Simulator& sim,
                                                    std::uint64_t seed, std::uint32_t* seq);
// operator_commands, then the mission's start.
std::vector<triton::cmd::Command> mission_start(const triton::sim::Simulator& sim,
                                                std::uint64_t seed, std::uint32_t* seq);
// A command from the "campaign" issuer (action to be set by the caller).
triton::cmd::Command make_command(const std::string& id, std::uint32_t seq, double t_s);

// root: the source tree (configs). Deterministic for a spec.
TrialResult run_trial(const std::string& root, const TrialSpec& spec);

// The full intervention in lock-step: dock, detect, arm init, valve turn, unplug,
// undock, redock, plug, park, undock. Scored with the simulator's truth.
struct ManipTrialResult {
  std::string scenario = "tank";
  std::uint64_t seed = 1;
  // DONE, valve at its end stop, hot stab out of its socket in the gripper at some time and
  // plugged at the end, no jam, no collision of the hull or the arm: all from the truth.
  bool success = false;
  std::string failure;
  std::string infeasible;  // the drawn world cannot be done: not scored as a failure
  bool valve_turned = false, unplugged = false, plugged = false;
  double valve_angle_true_rad = 0;
  // Each waypoint reached: its name and the true tip error to the true target point, m.
  std::vector<std::pair<std::string, double>> waypoint_errors_true_m;
  // The same waypoints' error split with the truth (all vectors in P, m): true tip minus
  // the tip the vehicle believes (kinematics and joint estimate), the vehicle's target
  // minus the true target (perception and T_a_c), and of the latter the part due to the
  // T_a_c estimate alone; joint error = the vehicle's joint estimate minus the true
  // joints, rad. Diagnostics for the accuracy work (docs/manipulation.md).
  struct WaypointSplit {
    std::string name;
    Eigen::Vector3d tip_p = Eigen::Vector3d::Zero(), target_p = Eigen::Vector3d::Zero(),
                    extrinsic_p = Eigen::Vector3d::Zero(),
                    // the connector handle the vehicle uses (T_c_h) - the true one, in P
        handle_p = Eigen::Vector3d::Zero();
    bool has_handle = false;
    // each source's handle - the true one, in P (zero when that source was not seen)
    Eigen::Vector3d handle_marker_p = Eigen::Vector3d::Zero(),
                    handle_valve_p = Eigen::Vector3d::Zero(),
                    handle_seen_p = Eigen::Vector3d::Zero();  // the handle seen directly
    bool has_marker = false, has_valve = false, has_seen = false;
    // the simulator's tool length error beyond the gripper marker (0.7 of the tool's, along
    // x_E), in P: the part of true - believed tip no marker observation can see; less the
    // touch-off's tool correction (what of it is left)
    Eigen::Vector3d tool_p = Eigen::Vector3d::Zero();
    // the true waypoint error, true tip - true target, in P
    Eigen::Vector3d error_p = Eigen::Vector3d::Zero();
    Eigen::Vector4d joint_rad = Eigen::Vector4d::Zero();
    // The vehicle's own figures for it: its servo residual (the tip it believes against its
    // target) and the true error it expects (that with its error budget), m.
    double error_est_m = 0, error_expected_m = 0;
  };
  std::vector<WaypointSplit> waypoint_split;
  std::optional<double> disparity_offset_px;  // the vehicle's stereo correction at DETECT, px
  double sim_time_s = 0, wall_time_s = 0;
  std::uint32_t collisions = 0;
  // Arm links / gripper body against the panel, the valve or the stab; hot-stab jams; V tool
  // slips off the valve handle (reported, not scored: a slip that ends turned is recovered).
  std::uint32_t arm_collisions = 0, jams = 0, valve_slips = 0;
  triton::telemetry::Phase final_phase = triton::telemetry::PHASE_IDLE;
  triton::sim::AsBuiltWorld as_built;
  std::optional<CalibrationDay> calibration;  // when the vehicle calibrated first
  std::string log;
  TimingStats timing;
  FaultOutcome fault;  // with faults
  // From the truth: the arm left in a tool operation (the gripper engaged on the valve handle,
  // the hot stab part-way in its socket, or dropped) when the trial ended, or when the vehicle
  // left the dock; empty when it was not.
  std::string tool_left;
  std::string final_stage;  // the intervention's stage at the end ("held", "done", ...)
};
// The arm in a tool operation, from the truth: "the gripper engaged on the valve handle", "the
// hot stab part-way in its socket", "the hot stab dropped", or "" when it is in none.
std::string tool_in_operation(const triton::sim::GroundTruth& g);

// max_time_s 0: 900 s, or 1500 s from an open-water (USBL) start. `faults` as in TrialSpec:
// a trial held by a failsafe ends hold_after_s after the hold, and an aborted one when its
// back-off has ended (the abort parks the arm first).
ManipTrialResult run_manipulation_trial(
    const std::string& root, std::uint64_t seed, double max_time_s = 900,
    const std::string& scenario = "tank",
    triton::config::SimWorld world = triton::config::WORLD_NOMINAL,
    const LatencySpec& latency = LatencySpec(), bool calibrated = false,
    const std::vector<TrialSpec::Fault>& faults = {}, double hold_after_s = 60);

// The simulated tank day of a trial's world (docs/calibration.md): the boards of
// config/calibration/ held as config/sim/calibration_views_*.pbtxt say, rendered through the
// world's true cameras and water, calibrated from the images alone as triton-calibrate does,
// and the results set as the vehicle's front camera (and stereo pair, when `stereo`); with
// `dynamics`, the dynamics run flown and fitted first and set as the vehicle's control model
// and thrusters; with `heading`, the heading run flown before the tank's panel with the
// calibrated front camera and its DVL yaw and AHRS heading offset set as the vehicle's
// navigation's sensor alignment. The errors against the world's truth are for the report only.
CalibrationDay calibrate_vehicle(const std::string& root, const triton::config::SimConfig& scfg,
                                 std::uint64_t seed, bool stereo,
                                 triton::autonomy::AutonomyConfig* acfg, bool dynamics = false,
                                 bool heading = false);

// One lock-step exchange between the vehicle's pipeline and the simulator: the pipeline's
// actuator outputs (thrusters, arm joint velocities when filled, the gripper when it
// changes) to the simulator, dt_s of simulation, and its sensor data back as the pipeline's
// next inputs (the USBL fixes as delivered to the vehicle; no commands).
autonomy::Inputs step_sim(triton::sim::Simulator& sim, const autonomy::Outputs& out, double dt_s);

// The exchange with the vehicle's latency charged: the world keeps moving while the vehicle
// computes. The simulator runs latency_s on the outputs it already holds (the previous
// update's), then takes `out` and runs to the end of the exchange. A latency longer than
// dt_s is an overrun: the simulator runs whole periods on the old outputs, takes `out` inside
// the period where the latency ends, and the vehicle's next update is at the end of that
// period (the ticks it was busy through are skipped, as a periodic onboard loop skips them).
// That update reads what the hardware interface queued meanwhile: every AHRS, DVL, depth,
// USBL and arm message, and of the camera frames only the newest of each camera (a frame
// grabber keeps the newest; a backlog of frames would only deepen the overrun).
// latency_s 0 is the lock-step exchange of step_sim.
struct DelayedExchange {
  autonomy::Inputs inputs;  // what the vehicle's next update reads
  int periods = 1;          // exchange periods until that update (> 1: an overrun)
  int frames_skipped = 0;   // camera frames replaced by a newer one of the same camera
};
// Throws std::invalid_argument for dt_s <= 0 or a latency that is negative or not finite.
DelayedExchange step_sim_delayed(triton::sim::Simulator& sim, const autonomy::Outputs& out,
                                 double dt_s, double latency_s);

// The true target point in P of a named grasp waypoint ("valve_pre", "connector_plug", ...):
// the planner's definition on the simulator's true valve cross and hot-stab socket. False
// for an unknown name. Used by the campaign and by triton-demo to score the arm.
bool true_target(const std::string& name, const triton::sim::Simulator& sim,
                 const autonomy::ManipulationConfig& mc, Eigen::Vector3d* p);

// Detection repeatability over a static test (the paper's Figure 9): the vehicle held at
// the docked pose, duration_s of stereo frames (5 Hz); for the valve (T_c_v origin) and the
// connector marker (T_c_m origin), the distance of each detection from the mean detection.
struct Repeatability {
  int frames = 0, valve_found = 0, marker_found = 0;
  double valve_mean_m = 0, valve_sd_m = 0, marker_mean_m = 0, marker_sd_m = 0;
  double valve_bias_m = 0, marker_bias_m = 0;  // mean detection vs truth, m
};
Repeatability run_static_repeatability(
    const std::string& root, const std::string& scenario, std::uint64_t seed,
    double duration_s = 30, triton::config::SimWorld world = triton::config::WORLD_NOMINAL);

// Wilson score interval (95 %) of k successes in n.
std::pair<double, double> wilson95(int k, int n);

// Figure-8-like plot: x y z yaw in P over time, true and estimated, phases marked.
bool write_plot(const TrialResult& r, const std::string& png_path);

}  // namespace triton::campaign
