// Panel detector (front camera): ORB features of the image matched against
// pre-computed template features, RANSAC homography, guided matching over the
// whole face and a weighted refit, validation (with the corner geometry), and
// the pose of the panel in the camera from its physical size (with
// distortion).
// No I/O: images come in as cv::Mat, results go out as a struct / report.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <optional>
#include <string>
#include <vector>

#include "triton/config/perception.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::perception {

// Pinhole camera with OpenCV's distortion model (k1 k2 p1 p2 [k3 ...]).
struct CameraModel {
  cv::Matx33d k = cv::Matx33d::eye();  // intrinsics, px
  cv::Mat dist;                        // distortion coefficients, 1xN double (may be empty)
  int width_px = 0;                    // image size the calibration is for, px (0 = any)
  int height_px = 0;
};

// Node-side helper (file I/O, not used by the component): read an OpenCV
// calibration file (camera_matrix / distortion_coefficients, or K / D, or
// M1 / D1). Throws std::runtime_error with the reason if unusable.
CameraModel load_camera_yaml(const std::string& path);

struct PanelDetection {
  bool found = false;
  std::string detail;  // why not found, or "ok"
  int keypoints = 0;   // image keypoints
  int matches = 0;     // matches passing the ratio test
  int inliers = 0;     // inliers of the refined homography (guided matches)
  // Homography reprojection error of the inliers, each divided by its
  // localisation scale, as a robust RMS (median scaled to a Gaussian's RMS),
  // px at the finest pyramid level.
  double reprojection_px = 0;
  cv::Matx33d h = cv::Matx33d::eye();       // template px -> image px (distorted image pixels)
  std::array<cv::Point2d, 4> corners_px{};  // template TL, TR, BR, BL in image px
  bool has_pose = false;                    // a camera model was given and PnP succeeded
  Eigen::Vector3d p_c_p_m = Eigen::Vector3d::Zero();    // panel origin in C, m
  Eigen::Matrix3d r_c_p = Eigen::Matrix3d::Identity();  // R_c_p
  // Covariance of [x y z] in C (m^2) and of the small rotation of P about
  // the axes of C (rad^2), position first.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
};

class PanelDetector {
 public:
  // `template_image`: 8-bit grey or BGR photograph of the panel face, whose
  // extent is panel_width_m x panel_height_m. Throws std::invalid_argument
  // naming the field (or "template") when unusable.
  PanelDetector(const triton::config::PanelDetectorConfig& config, const cv::Mat& template_image,
                std::optional<CameraModel> camera = {});

  // Detect the panel in one frame (8-bit grey or BGR).
  PanelDetection detect(const cv::Mat& image) const;

  // The detection as the telemetry message (stamp = exposure time, s).
  triton::telemetry::DetectionReport report(const PanelDetection& d, double stamp_s,
                                            double time_ms) const;

  int template_features() const { return static_cast<int>(match_.points.size()); }
  cv::Size template_size() const { return tpl_size_; }
  const triton::config::PanelDetectorConfig& config() const { return cfg_; }

 private:
  // Template keypoints in full-resolution template px, their pyramid scale
  // (template px per px of the level they were found at) and their ORB
  // descriptors as 4 x 64-bit words each (`packed`) and regrouped by eight
  // for a vectorised search (`blocks`).
  struct TemplateFeatures {
    std::vector<cv::Point2f> points;
    std::vector<float> scale;
    std::vector<uint64_t> packed;
    std::vector<uint64_t> blocks;
  };
  // `budget` features over the template's octaves; grid > 0 spreads each
  // pyramid level's share over grid cells across the longer side.
  TemplateFeatures extract_template(const cv::Mat& tpl, uint32_t budget, int grid) const;

  triton::config::PanelDetectorConfig cfg_;
  std::optional<CameraModel> camera_;
  cv::Size tpl_size_;
  cv::Ptr<cv::ORB> orb_;
  TemplateFeatures match_;  // matched by descriptor alone (ratio test)
  TemplateFeatures guide_;  // denser and spread: matched near the first homography's prediction
};

}  // namespace triton::perception
