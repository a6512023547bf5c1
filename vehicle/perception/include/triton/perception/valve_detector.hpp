// Valve detector (down-looking stereo pair; paper eqs. 12-14): a
// hue-saturation histogram trained on the red markers is back-projected in
// each rectified image, the three blob centroids are matched left/right and
// triangulated, a fourth point is put at the T's cross (the middle of the
// crossbar markers), and the SVD rigid fit of the four points to the valve
// model gives T_c_v (V in the left camera). Fits with large residuals are
// rejected. No I/O in the component; load/save helpers are for node shells.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "triton/config/perception.pb.h"
#include "triton/perception/panel_detector.hpp"

namespace triton::perception {

// A calibrated stereo pair (OpenCV convention: p_right = R p_left + T, m).
struct StereoModel {
  CameraModel left, right;
  cv::Matx33d r = cv::Matx33d::eye();
  cv::Vec3d t_m{0, 0, 0};
};

// Node-side helper: read K1 D1 K2 D2 R T (and image_width/height) from an
// OpenCV YAML. Throws std::runtime_error naming the file and the key.
StereoModel load_stereo_yaml(const std::string& path);

// Hue-saturation histogram (CV_32F, hue_bins x sat_bins, peak normalised to 255).
struct HueSatHistogram {
  cv::Mat hist;
  int hue_bins = 0, sat_bins = 0;
};

// Training: accumulate the HSV pixels of `images` (BGR) under `masks`
// (8-bit, non-zero = marker pixel; one per image). Throws
// std::invalid_argument when the inputs are unusable or no pixel is masked.
HueSatHistogram train_hue_sat_histogram(const std::vector<cv::Mat>& images,
                                        const std::vector<cv::Mat>& masks, int hue_bins,
                                        int sat_bins);
// Node-side helpers: cv::FileStorage YAML (keys hue_bins, sat_bins, hist).
void save_histogram(const HueSatHistogram& h, const std::string& path);
HueSatHistogram load_histogram(const std::string& path);

// Rigid transform (R, t) minimising sum |R a_i + t - b_i|^2 (Arun / Kabsch,
// SVD of the cross-covariance, reflection corrected). rms_m = RMS residual.
struct RigidFit {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();  // maps a into b (T_b_a)
  double rms_m = 0;
  bool ok = false;
};
RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b);

struct ValveDetection {
  bool found = false;
  std::string detail;                       // why not found, or "ok"
  int blobs_left = 0, blobs_right = 0;      // candidate blobs per image
  int matches = 0;                          // left/right matches triangulated
  std::array<cv::Point2d, 3> left_px{};     // bar +y, bar -y, stem (left image)
  std::array<cv::Point2d, 3> right_px{};    // bar +y, bar -y, stem (right image), px
  std::array<Eigen::Vector3d, 4> points_c;  // triangulated bar +y, bar -y, stem, cross (C), m
  Eigen::Isometry3d T_c_v = Eigen::Isometry3d::Identity();
  double residual_m = 0;  // RMS residual of the rigid fit, m
};

class ValveDetector {
 public:
  // Throws std::invalid_argument naming the field when the config, the
  // histogram or the calibration make no sense.
  ValveDetector(const triton::config::ValveDetectorConfig& config, const HueSatHistogram& histogram,
                const StereoModel& stereo);

  // One rectified stereo pair (BGR).
  ValveDetection detect(const cv::Mat& left_bgr, const cv::Mat& right_bgr) const;

  // The same pixels triangulated and fitted again with this detector's stereo model (after
  // a re-estimated calibration); found and detail say whether the fit still passes.
  ValveDetection refit(const ValveDetection& seen) const;
  // The pair's horizontal disparity offset, px, that makes the valve's triangulated marker
  // spacings those of the model (the range scale error of a residual right-camera principal
  // point, focal length, baseline or yaw): subtract it with with_disparity_offset().
  double disparity_offset_px(const ValveDetection& found) const;

  // Marker mask of one image (the back-projection thresholded), for training and debugging.
  cv::Mat marker_mask(const cv::Mat& bgr) const;
  // The model points in V: bar +y, bar -y, stem, cross (marker centres).
  std::array<Eigen::Vector3d, 4> model_points() const;
  const triton::config::ValveDetectorConfig& config() const { return cfg_; }

 private:
  std::vector<cv::Point2d> blobs(const cv::Mat& bgr) const;
  void fit_model(ValveDetection* d) const;  // points_c -> T_c_v, residual, found

  triton::config::ValveDetectorConfig cfg_;
  HueSatHistogram hist_;
  StereoModel stereo_;
  cv::Matx34d p_left_, p_right_;
};

// The pair with every disparity offset_px smaller (the right camera's principal point moved).
StereoModel with_disparity_offset(StereoModel stereo, double offset_px);

// A point seen at left_px / right_px (image pixels), triangulated (DLT) in the left camera, m.
Eigen::Vector3d triangulate(const StereoModel& stereo, const cv::Point2d& left_px,
                            const cv::Point2d& right_px);

// Points p_o of an object at T_c_o projected into the camera's image (its distortion
// included), px.
std::vector<cv::Point2d> project(const CameraModel& camera, const Eigen::Isometry3d& T_c_o,
                                 const std::vector<Eigen::Vector3d>& p_o);
// The object's frame drawn in the image: [origin, x tip, y tip, z tip] (axes length_m long), px.
std::array<cv::Point2d, 4> project_axes(const CameraModel& camera, const Eigen::Isometry3d& T_c_o,
                                        double length_m);
// The left camera in the right one (p_right = R p_left + T): T_cr_cl.
Eigen::Isometry3d T_right_left(const StereoModel& stereo);

// Quaternion (x, y, z, w) of a rotation matrix.
Eigen::Vector4d quat_xyzw(const Eigen::Matrix3d& r);

}  // namespace triton::perception
