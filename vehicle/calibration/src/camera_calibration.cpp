#include "triton/calibration/camera_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace triton::calibration {
namespace {

std::string fmt(const char* f, double a, double b = 0) {
  char buf[96];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

double median(std::vector<double> v) {
  if (v.empty())
    return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Bilinear sample of an 8-bit grey image; false outside.
bool sample(const cv::Mat& g, double x, double y, double* out) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= g.cols || y0 + 1 >= g.rows)
    return false;
  const double fx = x - x0, fy = y - y0;
  const uchar* r0 = g.ptr<uchar>(y0);
  const uchar* r1 = g.ptr<uchar>(y0 + 1);
  *out =
      (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
  return true;
}

// The 10-90 % rise of the edge crossed by the profile through `mid` along `n` (unit), over
// +-half_px, px; < 0 when the profile leaves the image or has too little contrast.
double edge_rise(const cv::Mat& g, cv::Point2d mid, cv::Point2d n, double half_px) {
  constexpr double kStep = 0.1;
  std::vector<double> p;
  for (double s = -half_px; s <= half_px + 1e-9; s += kStep) {
    double v;
    if (!sample(g, mid.x + s * n.x, mid.y + s * n.y, &v))
      return -1;
    p.push_back(v);
  }
  if (p.size() < 20)
    return -1;
  const double lo = *std::min_element(p.begin(), p.end());
  const double hi = *std::max_element(p.begin(), p.end());
  if (hi - lo < 20)
    return -1;
  const double t10 = lo + 0.1 * (hi - lo), t90 = lo + 0.9 * (hi - lo);
  int between = 0;
  for (double v : p)
    between += (v > t10 && v < t90) ? 1 : 0;
  return between * kStep;
}

// Angle between the board's normal and the ray to the board's centre, deg.
double tilt_deg(const Eigen::Isometry3d& T_c_g, const triton::board::Board& b) {
  const Eigen::Vector3d n = T_c_g.linear().col(2);
  const Eigen::Vector3d c = T_c_g * Eigen::Vector3d(0.5 * b.width_m(), 0.5 * b.height_m(), 0);
  const double cosang = std::abs(n.dot(c)) / std::max(1e-12, c.norm());
  return std::acos(std::min(1.0, cosang)) * 180 / CV_PI;
}

}  // namespace

Eigen::Isometry3d pose_of(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      T.linear()(i, j) = r(i, j);
    T.translation()(i) = tvec.at<double>(i);
  }
  return T;
}

cv::Mat distortion_row(const cv::Vec<double, 5>& d) {
  return cv::Mat(cv::Matx<double, 1, 5>(d.val)).clone();
}

ViewVerdict screen_view(const std::string& name, const BoardView& v, uint32_t min_corners) {
  ViewVerdict vv;
  vv.name = name;
  vv.corners = static_cast<int>(v.ids.size());
  vv.edge_width_px = v.edge_width_px;
  if (!v.found)
    vv.reason = "board not found: " + v.detail;
  else if (v.ids.size() < min_corners)
    vv.reason = "only " + std::to_string(v.ids.size()) + " corners (need " +
                std::to_string(min_corners) + ")";
  return vv;
}

BoardView detect_board(const triton::board::Board& board, const cv::Mat& image) {
  BoardView v;
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    v.detail = "not an 8-bit grey or BGR image";
    return v;
  }
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  if (board.charuco()) {
    std::vector<std::vector<cv::Point2f>> mk;
    std::vector<int> mid;
    auto params = cv::aruco::DetectorParameters::create();
    params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
    cv::aruco::detectMarkers(grey, board.dictionary(), mk, mid, params);
    if (mid.empty()) {
      v.detail = "no marker of " + board.config().dictionary() + " found";
      return v;
    }
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(mk, mid, grey, board.charuco_board(), corners, ids);
    if (ids.size() < 4) {
      v.detail = std::to_string(mid.size()) + " markers but only " + std::to_string(ids.size()) +
                 " ChArUco corners found";
      return v;
    }
    // interpolateCornersCharuco's own refinement is limited to a small window and leaves up to
    // half a pixel; refine again in a window as large as the white margin around the markers
    // allows (the local square size from the markers' sides).
    std::vector<double> sides;
    for (const auto& q : mk)
      sides.push_back(0.5 * (cv::norm(q[0] - q[1]) + cv::norm(q[0] - q[3])));
    const double sq_px = median(sides) * board.square_m() / board.config().marker_m();
    const double margin_px =
        0.5 * (board.square_m() - board.config().marker_m()) / board.square_m() * sq_px;
    const int win = std::max(2, std::min(10, static_cast<int>(0.8 * margin_px)));
    cv::cornerSubPix(grey, corners, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
    v.ids = ids;
    v.uv_px = corners;
  } else {
    std::vector<cv::Point2f> corners;
    const cv::Size inner = board.inner_corners();
    if (!cv::findChessboardCornersSB(
            grey, inner, corners,
            cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY)) {
      v.detail = "no chessboard of " + std::to_string(inner.width) + "x" +
                 std::to_string(inner.height) + " inner corners found";
      return v;
    }
    v.uv_px = corners;
    for (int i = 0; i < static_cast<int>(corners.size()); ++i)
      v.ids.push_back(i);
  }
  for (int id : v.ids)
    v.p_g_m.push_back(board.corner_g(id));
  v.found = true;
  v.detail = "ok";

  // Blur: the rise across each square edge between two neighbouring corners, at its middle.
  // The profile stays inside the white margin around a ChArUco marker.
  const double margin =
      board.charuco() ? 0.5 * (board.square_m() - board.config().marker_m()) / board.square_m()
                      : 0.5;
  std::map<int, cv::Point2f> at;
  for (size_t i = 0; i < v.ids.size(); ++i)
    at[v.ids[i]] = v.uv_px[i];
  const int nx = board.inner_corners().width;
  std::vector<double> across_x, across_y;  // rises measured along image x-ish / y-ish normals
  for (const auto& [id, a] : at) {
    for (int step : {1, nx}) {
      if (step == 1 && (id % nx) == nx - 1)
        continue;
      const auto it = at.find(id + step);
      if (it == at.end())
        continue;
      const cv::Point2d d(it->second.x - a.x, it->second.y - a.y);
      const double len = std::hypot(d.x, d.y);
      if (len < 6)
        continue;
      const cv::Point2d n(-d.y / len, d.x / len);
      const cv::Point2d mid(0.5 * (a.x + it->second.x), 0.5 * (a.y + it->second.y));
      const double w = edge_rise(grey, mid, n, 0.75 * margin * len);
      if (w >= 0)
        (std::abs(n.x) > std::abs(n.y) ? across_x : across_y).push_back(w);
    }
  }
  v.edge_width_px = std::max(median(across_x), median(across_y));
  return v;
}

IntrinsicsCalibrator::IntrinsicsCalibrator(const triton::config::CameraCalibrationConfig& config,
                                           const triton::config::CalibrationBoard& board)
    : cfg_(config), board_(board) {}

const BoardView& IntrinsicsCalibrator::add(const std::string& name, const cv::Mat& image) {
  if (image.empty())
    throw std::invalid_argument("view '" + name + "': empty image");
  if (size_.area() == 0)
    size_ = image.size();
  else if (image.size() != size_)
    throw std::invalid_argument("view '" + name + "': " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows) + " px, the other views are " +
                                std::to_string(size_.width) + "x" + std::to_string(size_.height));
  names_.push_back(name);
  views_.push_back(detect_board(board_, image));
  return views_.back();
}

IntrinsicsResult IntrinsicsCalibrator::calibrate() const {
  IntrinsicsResult r;
  r.image_size = size_;
  r.board = board_.describe();
  // The camera's own sharpness: the median edge width over the views with the board found.
  std::vector<double> widths;
  for (const auto& v : views_)
    if (v.found && v.ids.size() >= cfg_.min_corners())
      widths.push_back(v.edge_width_px);
  const double typical_width = median(widths);
  std::vector<size_t> use;
  for (size_t i = 0; i < views_.size(); ++i) {
    const BoardView& v = views_[i];
    ViewVerdict vv = screen_view(names_[i], v, cfg_.min_corners());
    if (vv.reason.empty() && v.edge_width_px > cfg_.max_edge_width_px())
      vv.reason =
          fmt("blurred: edges %.1f px wide (max %.1f)", v.edge_width_px, cfg_.max_edge_width_px());
    else if (vv.reason.empty() && v.edge_width_px > cfg_.max_edge_width_ratio() * typical_width)
      vv.reason = fmt("blurred: edges %.1f px wide, the views' median is %.1f", v.edge_width_px,
                      typical_width);
    if (vv.reason.empty()) {
      vv.reason = "ok";
      use.push_back(i);
    }
    r.views.push_back(vv);
  }
  int flags = 0;
  if (cfg_.zero_distortion())
    flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
  if (cfg_.fix_k3())
    flags |= cv::CALIB_FIX_K3;
  if (cfg_.zero_tangent())
    flags |= cv::CALIB_ZERO_TANGENT_DIST;

  auto check_count = [&](const char* stage) {
    if (use.size() >= cfg_.min_views())
      return;
    std::string why;
    std::map<std::string, int> reasons;
    for (const auto& vv : r.views)
      if (vv.reason != "ok")
        ++reasons[vv.reason.substr(0, vv.reason.find(':'))];
    for (const auto& [k, n] : reasons)
      why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + k;
    throw CalibrationError(std::to_string(use.size()) + " usable views of " +
                           std::to_string(views_.size()) + " " + stage + " (need " +
                           std::to_string(cfg_.min_views()) + ")" +
                           (why.empty() ? std::string() : "; left out: " + why));
  };
  check_count("with the board found sharp");

  cv::Mat k, d, std_in, std_ex, per_view;
  std::vector<cv::Mat> rv, tv;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    for (size_t i : use) {
      obj.push_back(views_[i].p_g_m);
      img.push_back(views_[i].uv_px);
    }
    k = cv::Mat();
    d = cv::Mat::zeros(1, 5, CV_64F);
    rv.clear();
    tv.clear();
    r.rms_px = cv::calibrateCamera(obj, img, size_, k, d, rv, tv, std_in, std_ex, per_view, flags);
    if (pass == 1)
      break;
    // Second pass without the views that are too oblique or do not fit.
    std::vector<size_t> keep;
    for (size_t j = 0; j < use.size(); ++j) {
      ViewVerdict& vv = r.views[use[j]];
      vv.tilt_deg = tilt_deg(pose_of(rv[j], tv[j]), board_);
      const double e = per_view.at<double>(static_cast<int>(j));
      if (vv.tilt_deg > cfg_.max_tilt_deg()) {
        vv.reason = fmt("too oblique: %.0f deg (max %.0f)", vv.tilt_deg, cfg_.max_tilt_deg());
      } else if (e > cfg_.max_view_rms_px()) {
        vv.reason = fmt("outlier: view RMS %.2f px (max %.2f)", e, cfg_.max_view_rms_px());
      } else {
        keep.push_back(use[j]);
      }
    }
    const bool same = keep.size() == use.size();
    use = keep;
    check_count("after leaving out oblique and outlier views");
    if (same)
      break;
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r.k(i, j) = k.at<double>(i, j);
  for (int i = 0; i < 5; ++i)
    r.dist[i] = d.at<double>(i);
  for (int i = 0; i < 9 && i < std_in.rows; ++i)
    r.sigma[i] = std_in.at<double>(i);
  for (size_t j = 0; j < use.size(); ++j) {
    ViewVerdict& vv = r.views[use[j]];
    vv.used = true;
    vv.T_c_g = pose_of(rv[j], tv[j]);
    vv.tilt_deg = tilt_deg(vv.T_c_g, board_);
    vv.rms_px = per_view.at<double>(static_cast<int>(j));
  }
  r.views_used = static_cast<int>(use.size());
  return r;
}

StereoCalibrator::StereoCalibrator(const triton::config::StereoCalibrationConfig& config,
                                   const triton::config::CalibrationBoard& board)
    : cfg_(config), left_(config.camera(), board), right_(config.camera(), board) {}

void StereoCalibrator::add(const std::string& name, const cv::Mat& left, const cv::Mat& right) {
  left_.add(name, left);
  right_.add(name, right);
}

StereoResult StereoCalibrator::calibrate() const {
  StereoResult s;
  try {
    s.left = left_.calibrate();
  } catch (const CalibrationError& e) {
    throw CalibrationError(std::string("left camera: ") + e.what());
  }
  try {
    s.right = right_.calibrate();
  } catch (const CalibrationError& e) {
    throw CalibrationError(std::string("right camera: ") + e.what());
  }
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img_l, img_r;
  std::vector<Eigen::Isometry3d> T_r_l_each;
  for (size_t i = 0; i < left_.views_.size(); ++i) {
    const auto& vl = s.left.views[i];
    const auto& vr = s.right.views[i];
    if (!vl.used || !vr.used) {
      s.pairs_left_out.push_back(vl.name + ": " +
                                 (!vl.used ? "left " + vl.reason : "right " + vr.reason));
      continue;
    }
    std::map<int, cv::Point2f> right_at;
    for (size_t j = 0; j < right_.views_[i].ids.size(); ++j)
      right_at[right_.views_[i].ids[j]] = right_.views_[i].uv_px[j];
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> l, r;
    const BoardView& bl = left_.views_[i];
    for (size_t j = 0; j < bl.ids.size(); ++j) {
      const auto it = right_at.find(bl.ids[j]);
      if (it == right_at.end())
        continue;
      o.push_back(bl.p_g_m[j]);
      l.push_back(bl.uv_px[j]);
      r.push_back(it->second);
    }
    if (o.size() < cfg_.camera().min_corners()) {
      s.pairs_left_out.push_back(vl.name + ": only " + std::to_string(o.size()) +
                                 " corners seen by both cameras");
      continue;
    }
    obj.push_back(o);
    img_l.push_back(l);
    img_r.push_back(r);
    T_r_l_each.push_back(vr.T_c_g * vl.T_c_g.inverse());
  }
  if (obj.size() < cfg_.min_pairs()) {
    throw CalibrationError(std::to_string(obj.size()) +
                           " pairs with the board in both cameras (need " +
                           std::to_string(cfg_.min_pairs()) + ")");
  }
  cv::Mat k1(s.left.k), d1 = distortion_row(s.left.dist), k2(s.right.k),
                        d2 = distortion_row(s.right.dist), R, T, E, F;
  s.rms_px = cv::stereoCalibrate(obj, img_l, img_r, k1, d1, k2, d2, s.left.image_size, R, T, E, F,
                                 cv::CALIB_FIX_INTRINSIC);
  s.r_r_l = cv::Matx33d(R);
  s.t_r_l_m = cv::Vec3d(T);
  s.pairs_used = static_cast<int>(obj.size());
  // Uncertainty from the spread of the per-pair estimates: their baselines, and their rotations
  // against the fit's as rotation vectors.
  Eigen::Matrix3d r_fit;
  cv::cv2eigen(s.r_r_l, r_fit);
  const double n = static_cast<double>(T_r_l_each.size());
  std::vector<double> b;
  std::vector<Eigen::Vector3d> w;
  double mb = 0;
  Eigen::Vector3d mw = Eigen::Vector3d::Zero();
  for (const auto& Ti : T_r_l_each) {
    b.push_back(Ti.translation().norm());
    const Eigen::AngleAxisd d(Ti.linear() * r_fit.transpose());
    w.push_back(d.angle() * d.axis());
    mb += b.back() / n;
    mw += w.back() / n;
  }
  double vb = 0;
  Eigen::Vector3d vw = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < b.size(); ++i) {
    vb += (b[i] - mb) * (b[i] - mb);
    vw += (w[i] - mw).cwiseAbs2();
  }
  const double dof = std::max(1.0, n - 1);
  s.baseline_sigma_m = std::sqrt(vb / dof / n);
  for (int k = 0; k < 3; ++k)
    s.rotation_sigma_rad[k] = std::sqrt(vw[k] / dof / n);
  return s;
}

}  // namespace triton::calibration
