// ArUco marker detector (OpenCV contrib aruco): the connector
// marker beside the hot stab gives T_c_m and the handle T_c_h = T_c_m * T_m_h
// (T_m_h calibrated off-line, from config); when it is occluded the handle
// follows from the valve, T_c_h = T_c_v * Rz(-angle) * T_v_h, flagged less
// accurate. The gripper marker gives the end-effector for visual servoing.
// No I/O in the component.
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "triton/board.hpp"
#include "triton/config/perception.pb.h"
#include "triton/perception/panel_detector.hpp"

namespace triton::perception {

struct StereoModel;

// R = Rz(yaw) Ry(pitch) Rx(roll), translation (x, y, z).
Eigen::Isometry3d to_isometry(const triton::config::PoseConfig& p);

// Predefined dictionary by name ("DICT_4X4_50", ...); throws std::invalid_argument if unknown.
using triton::board::dictionary_by_name;

struct MarkerPose {
  int id = -1;
  std::array<cv::Point2f, 4> corners_px{};  // image px, OpenCV order (TL TR BR BL of the marker)
  Eigen::Isometry3d T_c_m = Eigen::Isometry3d::Identity();  // marker M in the camera
  double reprojection_px = 0;                               // RMS over the 4 corners, px
};

// The hot-stab handle in the camera and where it came from.
struct ConnectorEstimate {
  bool found = false;
  bool from_marker = false;  // true: T_c_m * T_m_h; false: from the valve (less accurate)
  Eigen::Isometry3d T_c_h = Eigen::Isometry3d::Identity();
};

class MarkerDetector {
 public:
  // Throws std::invalid_argument naming the field when unusable.
  MarkerDetector(const triton::config::MarkerDetectorConfig& config, const CameraModel& camera);

  // All markers of the dictionary in one image (grey or BGR); `size_m(id)` gives each side, m.
  std::vector<MarkerPose> detect(const cv::Mat& image) const;
  // Markers with the size of the configured ids (others get `default_size_m`).
  std::vector<MarkerPose> detect_sized(const cv::Mat& image,
                                       const std::map<int, double>& size_by_id_m,
                                       double default_size_m) const;
  // Connector and gripper markers (configured ids and sizes) in one image.
  std::optional<MarkerPose> connector(const std::vector<MarkerPose>& markers) const;
  std::optional<MarkerPose> gripper(const std::vector<MarkerPose>& markers) const;
  std::vector<MarkerPose> detect_configured(const cv::Mat& image) const;

  // The marker's centre (the mean of its four corners triangulated in both rectified
  // stereo images) in the left camera, m (more accurate than one image's PnP range).
  static Eigen::Vector3d triangulate_centre(const StereoModel& stereo, const MarkerPose& left,
                                            const MarkerPose& right);
  // The marker's pose from both rectified stereo images (left camera frame): the rigid fit of
  // the square (side size_m) to its four triangulated corners, refined by Gauss-Newton on the
  // corners' reprojection error in both images. One image's PnP gets the tilt of a small,
  // nearly fronto-parallel marker from the foreshortening alone (tens of mrad: the handle
  // 17 cm away moves mm); the disparity adds the corners' depths. `rms_px` (optional) gets
  // the RMS reprojection error over the 8 corners.
  static Eigen::Isometry3d stereo_pose(const StereoModel& stereo, const MarkerPose& left,
                                       const MarkerPose& right, double size_m,
                                       double* rms_px = nullptr);
  // The connector marker as the vehicle uses it: with connector_stereo_pose and the right
  // image's detection, the pose from both images (stereo_pose; reprojection_px its RMS over
  // both), else the left image's. `stereo_used` (optional) says which.
  MarkerPose connector_pose(const StereoModel& stereo, const MarkerPose& left,
                            const std::optional<MarkerPose>& right,
                            bool* stereo_used = nullptr) const;
  // T_c_h from the marker, else from the valve pose (valve turned by valve_angle_rad).
  ConnectorEstimate handle(const std::optional<MarkerPose>& connector_marker,
                           const std::optional<Eigen::Isometry3d>& T_c_v,
                           double valve_angle_rad) const;

  // The handle from a valve pose in any frame X (T_x_v), the valve turned by valve_angle_rad
  // from closed: T_x_h.
  Eigen::Isometry3d handle_from_valve(const Eigen::Isometry3d& T_x_v, double valve_angle_rad) const;

  const Eigen::Isometry3d& T_m_h() const { return T_m_h_; }
  const Eigen::Isometry3d& T_v_h() const { return T_v_h_; }
  const triton::config::MarkerDetectorConfig& config() const { return cfg_; }

 private:
  triton::config::MarkerDetectorConfig cfg_;
  CameraModel cam_;
  cv::Ptr<cv::aruco::Dictionary> dict_;
  // Nothing, with *failed set, when OpenCV throws on the image (see detect_with's body).
  std::vector<MarkerPose> detect_with(const cv::Mat& image,
                                      const std::map<int, double>& size_by_id_m,
                                      double default_size_m,
                                      const cv::Ptr<cv::aruco::DetectorParameters>& params,
                                      bool* failed = nullptr) const;
  cv::Ptr<cv::aruco::DetectorParameters> params_, gripper_params_;  // connector / others; gripper
  Eigen::Isometry3d T_m_h_, T_v_h_;
};

}  // namespace triton::perception
