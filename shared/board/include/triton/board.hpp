// Calibration boards (chessboard, ChArUco): the geometry of a CalibrationBoard config and the
// image that is printed (and that the simulator renders). Used by the calibration tools and the
// simulator alike, so both see one board. No I/O.
#pragma once

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "triton/config/calibration.pb.h"

namespace triton::board {

class Board {
 public:
  // Throws std::invalid_argument naming the field and value when the board cannot exist.
  explicit Board(const triton::config::CalibrationBoard& config);

  // The printed board, `px_per_square` pixels per square, white all around it for a margin of
  // `margin_squares` squares. Grey, 8 bit. G's origin (the first square's outer corner) is at
  // pixel (margin, margin) - 0.5 (pixel centres are integers); x to the right, y down.
  cv::Mat draw(int px_per_square, double margin_squares = 0.5) const;

  cv::Size inner_corners() const { return {sx_ - 1, sy_ - 1}; }
  int corner_count() const { return (sx_ - 1) * (sy_ - 1); }
  // An inner corner's position in G (row-major over the inner-corner grid), m.
  cv::Point3f corner_g(int id) const;
  double width_m() const { return sx_ * sq_; }
  double height_m() const { return sy_ * sq_; }
  double square_m() const { return sq_; }
  bool charuco() const { return cfg_.kind() == triton::config::CalibrationBoard::CHARUCO; }
  const triton::config::CalibrationBoard& config() const { return cfg_; }
  // ChArUco only (else null).
  const cv::Ptr<cv::aruco::CharucoBoard>& charuco_board() const { return charuco_; }
  const cv::Ptr<cv::aruco::Dictionary>& dictionary() const { return dict_; }
  // e.g. "ChArUco 9x7 squares of 40.0 mm, markers 28.0 mm, DICT_5X5_100".
  std::string describe() const;

 private:
  triton::config::CalibrationBoard cfg_;
  int sx_ = 0, sy_ = 0;
  double sq_ = 0;
  cv::Ptr<cv::aruco::Dictionary> dict_;
  cv::Ptr<cv::aruco::CharucoBoard> charuco_;
};

// OpenCV's predefined ArUco dictionary of a name ("DICT_4X4_50" ... "DICT_ARUCO_ORIGINAL").
// Throws std::invalid_argument naming the field `dictionary` when unknown.
cv::aruco::PREDEFINED_DICTIONARY_NAME dictionary_by_name(const std::string& name);

}  // namespace triton::board
