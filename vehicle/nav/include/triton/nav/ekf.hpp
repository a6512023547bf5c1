// Navigation EKF (paper section 3): vehicle position in W, velocity in B and
// the panel landmark pose in W, driven by the AHRS attitude. No I/O: inputs
// are hardware-interface messages and vision measurements, outputs are the
// telemetry messages. See docs/navigation.md for the models and H matrices.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "triton/config/nav.pb.h"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::nav {

constexpr int kN = 12;  // state size
using State = Eigen::Matrix<double, kN, 1>;
using Cov = Eigen::Matrix<double, kN, kN>;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// State indices: [x y z | u v w | lx ly lz | lphi ltheta lpsi].
enum Index : int { kP = 0, kV = 3, kL = 6, kA = 9 };

// The panel as seen by the front camera: pose of P in C (the detector's output).
struct VisionPanelMeasurement {
  double stamp_s = 0;             // frame exposure time, s
  Vec3 p_c_p_m = Vec3::Zero();    // panel origin in C, m
  Mat3 r_c_p = Mat3::Identity();  // rotation R_c_p, unitless
  // Covariance of [x y z] (m^2, in C) and of the small rotation of P about the
  // axes of C (rad^2); 6x6, position first.
  Mat6 covariance = Mat6::Identity();
};

// Which sensor a counter is for; order of NavHealth.sensors.
enum Sensor : int { kDvl = 0, kDepth, kUsblVehicle, kUsblPanel, kVisionPanel, kAhrs, kNumSensors };
const char* sensor_name(Sensor s);

// Result of offering one measurement to the filter.
enum class UpdateStatus {
  kAccepted,
  kRejectedGate,
  kStale,
  kInvalid,
  kOutOfOrder,
  kNotInitialised,  // held for initialisation (or dropped) before the filter starts
  kInitialised,     // this measurement completed the initialisation
  kReseeded,        // rejected, the last of a consistent run: the panel was placed from it
  kFuture,          // stamped beyond max_future_s after the update's time: dropped
  kRepeated,        // a USBL fix at exactly its transponder's last position: dropped
};
const char* status_name(UpdateStatus s);

// All inputs that arrived since the previous update() call.
struct NavInputs {
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::Depth> depth;
  std::vector<triton::hw::UsblFix> usbl;
  std::vector<VisionPanelMeasurement> vision;
};

struct NavOutputs {
  triton::telemetry::NavState nav;
  triton::telemetry::PanelEstimate panel;
  triton::telemetry::NavHealth health;
};

class Ekf {
 public:
  // Throws std::invalid_argument naming the field if the config makes no sense.
  explicit Ekf(const triton::config::NavConfig& config);

  // Feed everything in `in` in stamp order (USBL by arrival), predict to t_s
  // and return the telemetry.
  NavOutputs update(const NavInputs& in, double t_s);

  // Per-sensor entry points (what update() calls). Each returns what was done.
  UpdateStatus add_ahrs(const triton::hw::AhrsAttitude& m);
  UpdateStatus add_dvl(const triton::hw::DvlVelocity& m);
  UpdateStatus add_depth(const triton::hw::Depth& m);
  // A vehicle or panel USBL fix; `now_s` is the arrival time (defaults to
  // m.received_s when that is set, else the filter time).
  UpdateStatus add_usbl(const triton::hw::UsblFix& m, std::optional<double> now_s = {});
  UpdateStatus add_vision(const VisionPanelMeasurement& m);
  // Operator command: panel heading in W and its 1-sigma, rad. Before
  // initialisation it is the prior; after, an update of lpsi.
  void set_panel_heading(double yaw_rad, double sigma_rad);
  // Predict the state to t_s (no-op if t_s is not later than the filter time).
  void predict_to(double t_s);

  bool initialised() const { return initialised_; }
  // The front camera's mount in B (from the config): R_b_c and the origin of C in B, m.
  const Mat3& r_b_c() const { return r_b_c_; }
  const Vec3& t_b_c() const { return t_b_c_; }
  double time_s() const { return t_s_; }
  // 1-sigma heading error of the latest AHRS message, rad (the vehicle's heading is not in
  // the state: the filter takes it from the AHRS).
  double ahrs_sigma_yaw_rad() const { return ahrs_sigma_yaw_rad_; }
  const State& state() const { return x_; }
  const Cov& covariance() const { return p_; }
  const triton::telemetry::SensorCounters& counters(Sensor s) const { return counters_[s]; }
  // NIS of the last accepted-or-rejected update of a sensor (for consistency tests).
  double last_nis(Sensor s) const { return counters_[s].last_nis(); }

  triton::telemetry::NavState nav_state() const;
  triton::telemetry::PanelEstimate panel_estimate() const;
  // Covariance of the vehicle's position in P, R_w_p^T (p - l), m^2: the filter's own and,
  // with_calibration, plus the camera calibration's consider part (NavConfig
  // camera_calibration: mounting offset, mounting rotation through the camera's lever
  // t_b_c, range scale along the line of sight to the panel).
  Mat3 p_p_b_covariance(bool with_calibration) const;
  triton::telemetry::NavHealth health() const;

 private:
  // One entry of the history: a measurement event and the filter just before it.
  enum class Kind { kAhrs, kDvl, kDepth, kUsblVehicle, kUsblPanel, kVision, kHeading };
  struct Event {
    Kind kind = Kind::kAhrs;
    double stamp_s = 0;
    Vec6 z = Vec6::Zero();        // measurement values (meaning depends on kind)
    Mat6 r = Mat6::Zero();        // measurement covariance
    Mat3 rot = Mat3::Identity();  // attitude (AHRS) or R_c_p (vision)
    bool accepted = false;        // gate decision at first application (kept on replay)
    bool reseed = false;          // the panel was re-seeded from it (redone on replay)
  };
  struct Snapshot {
    double t_s;
    State x;
    Cov p;
    Mat3 r_w_b;
  };
  struct HistoryEntry {
    Snapshot before;
    Event event;
  };

  // Apply an event at the current filter state (predicting to its stamp).
  // With `replay`, the stored gate decision is used and no counter changes.
  UpdateStatus apply(Event& e, bool replay);
  UpdateStatus offer(Event e, Sensor s);  // stamp checks, history, apply
  template <int M>
  UpdateStatus linear_update(const Eigen::Matrix<double, M, 1>& innovation,
                             const Eigen::Matrix<double, M, kN>& h,
                             const Eigen::Matrix<double, M, M>& r, double gate, Sensor s, Event& e,
                             bool replay);
  UpdateStatus delayed_vehicle_fix(Event e, double now_s);
  bool try_initialise();
  // Before initialisation: a USBL fix checked against the depth sensor and the panel prior,
  // kept as a candidate, and taken as the role's start once enough candidates agree.
  UpdateStatus offer_init_fix(const triton::hw::UsblFix& m, bool vehicle);
  // Whether two fixes of one role (older first) agree within init_fix_gate_sigma.
  bool init_fixes_agree(const triton::hw::UsblFix& older, const triton::hw::UsblFix& newer,
                        bool vehicle) const;
  double fix_sigma(const triton::hw::UsblFix& m) const;
  // Before initialisation: where the DVL and AHRS dead-reckoning put the vehicle at t_s,
  // relative to where it started (interpolated; beyond the track's ends, moved on with the
  // velocity at that end), W.
  Vec3 track_at(double t_s) const;
  // The panel origin in W that a detection p_c_p implies with the vehicle at p_w_b and the
  // current attitude: p_w_b + R_w_b t_b_c + R_w_c p_c_p.
  Vec3 panel_from_detection(const Vec3& p_w_b, const Vec3& p_c_p) const;
  // Place the panel from a vision event relative to the vehicle; r_w: the event's
  // covariance mapped to [position in C, Euler angles in W].
  void reseed_panel(const Event& e, const Mat6& r_w);
  void record(Sensor s, UpdateStatus st);
  void prune_history();
  double gate_for(Sensor s) const;

  triton::config::NavConfig cfg_;
  Mat3 r_b_c_ = Mat3::Identity();
  Vec3 t_b_c_ = Vec3::Zero();
  // The sensors' calibrated alignment (NavConfig.sensor_alignment): the DVL's yaw about z_B and
  // Rz(-dvl_yaw) that turns its velocities back into B; the AHRS heading offset.
  double dvl_yaw_rad_ = 0, ahrs_offset_rad_ = 0;
  Mat3 r_dvl_b_ = Mat3::Identity();
  bool initialised_ = false;
  bool have_attitude_ = false;
  double t_s_ = 0;
  // Within update(): its time plus max_future_s, the latest stamp a measurement may carry
  // (the add_* calls on their own have no time to hold it against; a USBL fix has its
  // reception time).
  double horizon_s_ = std::numeric_limits<double>::infinity();
  State x_ = State::Zero();
  Cov p_ = Cov::Zero();
  // Panel origins in W implied by the vision detections rejected in a row (first
  // application only; cleared by an accepted one).
  std::vector<Vec3> rejected_run_;
  Mat3 r_w_b_ = Mat3::Identity();
  double ahrs_sigma_yaw_rad_ = 0;
  std::array<triton::telemetry::SensorCounters, kNumSensors> counters_{};
  std::array<double, kNumSensors> last_stamp_{};
  // The last fix's position of each USBL role (vehicle, panel): a head or driver that freezes
  // sends it again with new stamps, which no measurement with noise does.
  std::array<std::optional<Vec3>, 2> last_usbl_p_w_{};
  std::deque<HistoryEntry> history_;
  // Initialisation inputs.
  // The role's start fix once confirmed, and its latest candidates (newest last).
  std::optional<triton::hw::UsblFix> init_vehicle_fix_, init_panel_fix_;
  std::deque<triton::hw::UsblFix> init_vehicle_candidates_, init_panel_candidates_;
  // Depth readings before initialisation (stamp s, depth m, 1-sigma m), the last
  // init_fix_max_age_s.
  struct DepthReading {
    double stamp_s, depth_m, sigma_m;
  };
  std::deque<DepthReading> init_depths_;
  // The dead-reckoned track before initialisation: at each DVL sample its time, the
  // displacement since the first, and the velocity, W (the last init_fix_max_age_s).
  struct TrackPoint {
    double stamp_s;
    Vec3 d_w_m, v_w_mps;
  };
  std::deque<TrackPoint> init_track_;
  std::optional<double> heading_prior_rad_;
  double heading_prior_sigma_rad_ = 0.1;
  std::optional<Vec3> last_dvl_v_b_;
};

// Normalised estimation error squared of the 12-state estimate against a
// truth state (angles wrapped), for consistency tests and campaigns.
double nees(const State& truth, const State& estimate, const Cov& p);

}  // namespace triton::nav
