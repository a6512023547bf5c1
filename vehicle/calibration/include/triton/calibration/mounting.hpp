// The front camera's mounting on the vehicle from a board held by a jig at surveyed poses in
// the body frame: each view's board pose in the camera (PnP with the calibrated intrinsics)
// gives one T_b_c = T_b_g * T_g_c; their rotation and position means are the mounting, their
// spread its uncertainty. No I/O.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/config/calibration.pb.h"
#include "triton/config/nav.pb.h"

namespace triton::calibration {

struct MountingResult {
  Eigen::Isometry3d T_b_c = Eigen::Isometry3d::Identity();  // the camera in B
  triton::config::CameraMount mount;  // the same as the navigation's config reads it
  int views_used = 0;
  // Of the mean, per axis, with the jig's survey sigma.
  double position_sigma_m = 0, rotation_sigma_rad = 0;
  double position_residual_m = 0, rotation_residual_rad = 0;  // RMS of the views about it
  std::vector<ViewVerdict> views;
};

class MountingCalibrator {
 public:
  // k, dist: the camera's calibrated intrinsics. Throws std::invalid_argument naming the field
  // when the board, the jig or the intrinsics are unusable.
  MountingCalibrator(const triton::config::CameraCalibrationConfig& config,
                     const triton::config::CalibrationBoard& board,
                     const triton::config::CalibrationJig& jig, const cv::Matx33d& k,
                     const cv::Mat& dist);
  // The image of the jig's next pose (images come in the jig's order).
  const BoardView& add(const std::string& name, const cv::Mat& image);
  // Throws CalibrationError when fewer than 3 poses give the board, or the images and the jig's
  // poses do not pair up.
  MountingResult calibrate() const;

 private:
  triton::config::CameraCalibrationConfig cfg_;
  triton::board::Board board_;
  std::vector<Eigen::Isometry3d> T_b_g_;
  double survey_m_ = 0, survey_rad_ = 0;
  cv::Matx33d k_;
  cv::Mat dist_;
  std::vector<std::string> names_;
  std::vector<BoardView> views_;
};

// The navigation's CameraMount of a camera pose in B: the position, and the ZYX Euler angles of
// the rotation after the nominal forward mount (z_C = x_B, x_C = y_B, y_C = z_B).
triton::config::CameraMount camera_mount_of(const Eigen::Isometry3d& T_b_c);

}  // namespace triton::calibration
