// The hot stab's handle seen directly: its orange body and dark T bar, as drawn, fitted to the
// stereo images around an estimate from the connector marker and the valve. The socket's place
// relative to those is only as good as the panel's build (mm); the body is the socket's own.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "triton/config/perception.pb.h"
#include "triton/perception/valve_detector.hpp"

namespace triton::perception {

struct HandleFit {
  bool found = false;
  std::string detail;  // why not found, or "ok"
  // The estimate moved (across its axis, and along the left camera's ray when both images are
  // used and depth_search_m is set) to where the drawn body's silhouette best covers the body
  // pixels seen; left camera, m.
  Eigen::Isometry3d T_c_h = Eigen::Isometry3d::Identity();
  Eigen::Vector3d shift_m = Eigen::Vector3d::Zero();  // along x_H, y_H and that ray, m
  bool depth_fitted = false;  // the depth from the pair's disparity (else the estimate's)
  double iou = 0;             // mean over the images used, 0..1
  int pixels_left = 0, pixels_right = 0;  // body pixels in each window (right: 0 if not used)
};

class HandleDetector {
 public:
  // Throws std::invalid_argument naming the field when unusable.
  HandleDetector(const triton::config::HandleDetectorConfig& config, const StereoModel& stereo);

  // Fit around T_c_h_estimate (left camera; z_H down the body, x_H along the bar) in the pair
  // (BGR, the right image may be empty: the left alone). With the left alone the depth stays
  // the estimate's and the fit moves the handle across its axis only; with both and
  // depth_search_m > 0 it also moves it along the left camera's ray (the depth).
  HandleFit fit(const cv::Mat& left, const cv::Mat& right,
                const Eigen::Isometry3d& T_c_h_estimate) const;

  const triton::config::HandleDetectorConfig& config() const { return cfg_; }

 private:
  struct View;  // one image's window: its body mask and the rays of its pixels
  bool view(const cv::Mat& image, const CameraModel& cam, const Eigen::Isometry3d& T_cam_c,
            const Eigen::Vector3d& p_c, View* out, std::string* why) const;
  double iou(const View& v, const Eigen::Vector3d& p_c, const Eigen::Vector3d& x_c,
             const Eigen::Vector3d& z_c) const;

  triton::config::HandleDetectorConfig cfg_;
  StereoModel stereo_;
};

}  // namespace triton::perception
