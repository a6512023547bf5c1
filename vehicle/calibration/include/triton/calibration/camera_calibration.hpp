// Camera calibration from views of a board: each view's corners and blur, then one camera's
// intrinsics (OpenCV's pinhole + distortion model) with their standard deviations, or a stereo
// pair's rotation and baseline with theirs. Rejected views say why. No I/O: images come in as
// cv::Mat, results go out as structs (calibration_files.hpp writes them).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "triton/board.hpp"
#include "triton/config/calibration.pb.h"

namespace triton::calibration {

// A calibration that cannot be made: what() says what is missing (too few views, no board...).
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What one image gives: the board corners seen, in the board frame G and in the image.
struct BoardView {
  bool found = false;
  std::string detail;              // why not found, or "ok"
  std::vector<int> ids;            // corner ids, row-major over the inner-corner grid
  std::vector<cv::Point3f> p_g_m;  // those corners in G, m
  std::vector<cv::Point2f> uv_px;  // the same corners in the image, px
  // Blur: the larger of the median 10-90 % rises across the board's vertical and horizontal
  // square edges, px (a sharp edge is ~1-2 px; motion blur widens the edges across it).
  double edge_width_px = 0;
};

// The pose of a board from OpenCV's rotation and translation vectors (rvec, tvec).
Eigen::Isometry3d pose_of(const cv::Mat& rvec, const cv::Mat& tvec);
// Distortion coefficients as the 1x5 row OpenCV's functions and files take.
cv::Mat distortion_row(const cv::Vec<double, 5>& d);

// Find the board's corners in an 8-bit grey or BGR image, sub-pixel.
BoardView detect_board(const triton::board::Board& board, const cv::Mat& image);

// One view's part in a calibration.
struct ViewVerdict {
  std::string name;
  bool used = false;
  std::string reason;  // "ok", or why the view was left out
  int corners = 0;
  double edge_width_px = 0;
  double tilt_deg = 0;  // board normal vs the ray to its centre (after the first fit)
  double rms_px = 0;    // this view's reprojection RMS in the final fit (0 when left out)
  Eigen::Isometry3d T_c_g = Eigen::Isometry3d::Identity();  // board pose in the camera (used views)
};

// The verdict every calibration gives a view first: its name, corners and blur, and the
// reason it cannot count ("board not found: ...", "only N corners (need M)"), or "" when it may.
ViewVerdict screen_view(const std::string& name, const BoardView& v, uint32_t min_corners);

struct IntrinsicsResult {
  cv::Size image_size;
  cv::Matx33d k = cv::Matx33d::eye();                    // px
  cv::Vec<double, 5> dist = cv::Vec<double, 5>::all(0);  // k1 k2 p1 p2 k3
  double rms_px = 0;                                     // over every used corner
  // 1-sigma of fx fy cx cy (px) k1 k2 p1 p2 k3 (OpenCV's estimate from the fit's Jacobian).
  cv::Vec<double, 9> sigma = cv::Vec<double, 9>::all(0);
  int views_used = 0;
  std::vector<ViewVerdict> views;  // every view offered, in order
  std::string board;               // Board::describe()
};

class IntrinsicsCalibrator {
 public:
  // Throws std::invalid_argument naming the field when the config (or its board) is unusable.
  IntrinsicsCalibrator(const triton::config::CameraCalibrationConfig& config,
                       const triton::config::CalibrationBoard& board);
  // Offer one view; returns what was found in it. All views must have one size.
  const BoardView& add(const std::string& name, const cv::Mat& image);
  // Fit. Throws CalibrationError naming what is missing when it cannot.
  IntrinsicsResult calibrate() const;
  const triton::board::Board& board() const { return board_; }
  size_t views() const { return views_.size(); }

 private:
  friend class StereoCalibrator;
  triton::config::CameraCalibrationConfig cfg_;
  triton::board::Board board_;
  cv::Size size_;
  std::vector<std::string> names_;
  std::vector<BoardView> views_;
};

struct StereoResult {
  IntrinsicsResult left, right;
  // OpenCV's convention: p_right = r_r_l * p_left + t_r_l_m.
  cv::Matx33d r_r_l = cv::Matx33d::eye();
  cv::Vec3d t_r_l_m{0, 0, 0};
  double rms_px = 0;  // stereoCalibrate's RMS over both images
  int pairs_used = 0;
  // 1-sigma of the baseline |t| (m) and of the rotation about the right camera's axes (rad):
  // the spread of the pair's per-view estimates over the square root of their number.
  double baseline_sigma_m = 0;
  cv::Vec3d rotation_sigma_rad{0, 0, 0};
  std::vector<std::string> pairs_left_out;  // "name: why"
};

class StereoCalibrator {
 public:
  StereoCalibrator(const triton::config::StereoCalibrationConfig& config,
                   const triton::config::CalibrationBoard& board);
  // Offer one simultaneous pair.
  void add(const std::string& name, const cv::Mat& left, const cv::Mat& right);
  StereoResult calibrate() const;

 private:
  triton::config::StereoCalibrationConfig cfg_;
  IntrinsicsCalibrator left_, right_;
};

}  // namespace triton::calibration
