// The DVL's yaw misalignment about z_B and the AHRS heading offset, from a run in front of the
// panel: straight legs in surge and sway between holds while the front camera sees the panel.
// No I/O.
//
// The DVL: between detections a second apart, the panel's horizontal step in the first one's
// body frame, q = R_bi_bj p_bj_p - p_bi_p (the detections through the camera mount, turned by
// the gyro's heading change), against the DVL's track over the step, D = int R_bi_b v_dvl dt:
//   q = -M D + int R_bi_b dt b',   M = Rz(-dvl_yaw) / (1 + k),
// linear least squares in (M, b'), each step weighted by its noise: the two detections'
// covariance and the DVL's white noise integrated over the step (which, not the camera,
// limits the estimate: legs both ways along x_B and y_B at speed, many of them). Legs out and
// back tell the DVL's bias b' from its misalignment; the scale k is the DVL's against the
// camera's ranges (its template print and focal length), fitted but not a DVL calibration.
// B is the camera's: the mount's rotation error is in the result.
//
// The AHRS: each detection within heading_max_range_m gives the heading of B in W from the
// panel's surveyed heading (R_w_b = Rz(panel_yaw) R_b_p^T); the offset is the AHRS heading
// minus it, a robust weighted mean. It is the offset where it was measured: the sensor's mount
// and bias, its slow wander over the run, and the magnetic deviation of the panel's steel at
// that distance, which a panel seen from where its orientation is sharp cannot tell apart.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "triton/config/calibration.pb.h"
#include "triton/config/nav.pb.h"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::calibration {

// The samples the estimate needs, from the vehicle's messages.
struct HeadingRecording {
  struct Velocity {
    double t_s = 0;
    Eigen::Vector3d v_b_mps = Eigen::Vector3d::Zero();  // DVL bottom track in B, as reported
    double sigma_mps = 0;  // the message's per-axis noise (0: not given)
  };
  struct Attitude {
    double t_s = 0;
    double yaw_rad = 0;         // AHRS heading, W
    double yaw_rate_radps = 0;  // gyro rate about z_B
    double sigma_yaw_rad = 0;   // the message's heading sigma (0: not given)
  };
  struct Detection {
    double t_s = 0;
    Eigen::Vector3d p_c_p_m = Eigen::Vector3d::Zero();    // panel origin in C, m
    Eigen::Matrix3d r_c_p = Eigen::Matrix3d::Identity();  // R_c_p
    // Covariance of the position in C (m^2) and of the small rotation of P about C's axes
    // (rad^2).
    Eigen::Matrix3d position_cov_c = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d rotation_cov_c = Eigen::Matrix3d::Identity();
  };
  std::vector<Velocity> dvl;
  std::vector<Attitude> ahrs;
  std::vector<Detection> panel;

  // Velocities without bottom lock, non-finite samples, detections that are not the front
  // camera's panel with a pose, are left out.
  void add(const triton::hw::DvlVelocity& m);
  void add(const triton::hw::AhrsAttitude& m);
  void add(const triton::telemetry::DetectionReport& m);
  double duration_s() const;
};

// One leg the estimate found (for the report).
struct HeadingLeg {
  double start_s = 0, end_s = 0;
  bool surge = true;    // along x_B (else y_B)
  double length_m = 0;  // DVL path length
  int points = 0;       // detections in its track (0: not used)
};

struct HeadingEstimate {
  // Alignment, sigmas and residuals (date and source left for the caller).
  triton::config::SensorAlignmentCalibration calibration;
  std::vector<HeadingLeg> legs;
};

class HeadingCalibrator {
 public:
  // `mount`: the front camera in B as the vehicle believes it (the calibrated mount), and the
  // 1-sigma of its rotation, rad (in both results: B is the camera's). Throws
  // std::invalid_argument naming the field when the config is out of range.
  HeadingCalibrator(const triton::config::HeadingCalibrationConfig& config,
                    const triton::config::CameraMount& mount, double mount_rotation_sigma_rad = 0);
  // Throws CalibrationError naming what is missing: no DVL, AHRS or panel detections, too few
  // legs along an axis, legs without the panel, too few detections near enough for the
  // heading.
  HeadingEstimate estimate(const HeadingRecording& rec) const;

  const Eigen::Matrix3d& r_b_c() const { return r_b_c_; }
  const Eigen::Vector3d& t_b_c() const { return t_b_c_; }

 private:
  triton::config::HeadingCalibrationConfig cfg_;
  Eigen::Matrix3d r_b_c_;
  Eigen::Vector3d t_b_c_;
  double mount_sigma_rad_ = 0;
};

// Variance of the mean of a stationary first-order Gauss-Markov process (1-sigma sigma,
// correlation time tau_s) over a span of span_s, rad^2.
double gauss_markov_mean_variance(double sigma, double tau_s, double span_s);

}  // namespace triton::calibration
