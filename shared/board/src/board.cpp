#include "triton/board.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace triton::board {

cv::aruco::PREDEFINED_DICTIONARY_NAME dictionary_by_name(const std::string& name) {
  static const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
  };
  const auto it = names.find(name);
  if (it == names.end()) {
    throw std::invalid_argument("dictionary: '" + name + "' is not a predefined ArUco dictionary");
  }
  return it->second;
}

Board::Board(const triton::config::CalibrationBoard& config) : cfg_(config) {
  using K = triton::config::CalibrationBoard;
  if (cfg_.kind() != K::CHESSBOARD && cfg_.kind() != K::CHARUCO) {
    throw std::invalid_argument("board.kind: must be CHESSBOARD or CHARUCO");
  }
  sx_ = static_cast<int>(cfg_.squares_x());
  sy_ = static_cast<int>(cfg_.squares_y());
  sq_ = cfg_.square_m();
  if (sx_ < 3 || sy_ < 3) {
    throw std::invalid_argument("board.squares_x / squares_y: " + std::to_string(sx_) + " x " +
                                std::to_string(sy_) + " squares, need at least 3 x 3");
  }
  if (!(sq_ > 0)) {
    throw std::invalid_argument("board.square_m: " + std::to_string(sq_) + " must be > 0");
  }
  if (charuco()) {
    if (!(cfg_.marker_m() > 0) || cfg_.marker_m() >= sq_) {
      throw std::invalid_argument("board.marker_m: " + std::to_string(cfg_.marker_m()) +
                                  " must be > 0 and < square_m " + std::to_string(sq_));
    }
    dict_ = cv::aruco::getPredefinedDictionary(dictionary_by_name(cfg_.dictionary()));
    const int markers = (sx_ * sy_) / 2;
    if (markers > dict_->bytesList.rows) {
      throw std::invalid_argument("board.dictionary: " + cfg_.dictionary() + " has " +
                                  std::to_string(dict_->bytesList.rows) +
                                  " markers, the board needs " + std::to_string(markers));
    }
    charuco_ = cv::aruco::CharucoBoard::create(sx_, sy_, static_cast<float>(sq_),
                                               static_cast<float>(cfg_.marker_m()), dict_);
  }
}

cv::Point3f Board::corner_g(int id) const {
  const int nx = sx_ - 1;
  return {static_cast<float>((id % nx + 1) * sq_), static_cast<float>((id / nx + 1) * sq_), 0.f};
}

cv::Mat Board::draw(int px_per_square, double margin_squares) const {
  if (px_per_square < 8) {
    throw std::invalid_argument("board image: " + std::to_string(px_per_square) +
                                " px per square, need at least 8");
  }
  const int m = static_cast<int>(std::lround(margin_squares * px_per_square));
  cv::Mat img(sy_ * px_per_square + 2 * m, sx_ * px_per_square + 2 * m, CV_8UC1, cv::Scalar(255));
  // Black squares where x and y have the same parity (OpenCV's ChArUco layout: (0, 0) black).
  for (int y = 0; y < sy_; ++y)
    for (int x = 0; x < sx_; ++x)
      if (x % 2 == y % 2)
        img(cv::Rect(m + x * px_per_square, m + y * px_per_square, px_per_square, px_per_square)) =
            0;
  if (!charuco())
    return img;
  // Each marker where the board's geometry puts it, in its own corner order (TL, TR, BR, BL).
  const double px_per_m = px_per_square / sq_;
  for (size_t i = 0; i < charuco_->ids.size(); ++i) {
    const auto& c = charuco_->objPoints[i];
    const double x0 = c[0].x * px_per_m, y0 = c[0].y * px_per_m;
    const double side = (c[1].x - c[0].x) * px_per_m;
    if (!(side > 0) || std::abs(c[3].y - c[0].y - (c[1].x - c[0].x)) > 1e-6 ||
        std::abs(c[1].y - c[0].y) > 1e-6) {
      throw std::logic_error("ChArUco marker layout is not the axis-aligned one expected");
    }
    const int s = static_cast<int>(std::lround(side));
    cv::Mat mk;
    cv::aruco::drawMarker(dict_, charuco_->ids[i], s, mk, 1);
    mk.copyTo(img(cv::Rect(m + static_cast<int>(std::lround(x0)),
                           m + static_cast<int>(std::lround(y0)), s, s)));
  }
  return img;
}

std::string Board::describe() const {
  char buf[160];
  if (charuco()) {
    std::snprintf(buf, sizeof buf, "ChArUco %dx%d squares of %.1f mm, markers %.1f mm, %s", sx_,
                  sy_, sq_ * 1e3, cfg_.marker_m() * 1e3, cfg_.dictionary().c_str());
  } else {
    std::snprintf(buf, sizeof buf, "chessboard %dx%d squares of %.1f mm (%dx%d inner corners)", sx_,
                  sy_, sq_ * 1e3, sx_ - 1, sy_ - 1);
  }
  return buf;
}

}  // namespace triton::board
