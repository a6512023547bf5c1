#include "triton/perception/valve_detector.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace triton::perception {

namespace {

cv::Mat read_matrix(cv::FileStorage& fs, const std::string& path, const char* key, int rows,
                    int cols) {
  cv::Mat m;
  if (fs[key].empty()) {
    throw std::runtime_error("stereo file '" + path + "': no " + key);
  }
  fs[key] >> m;
  if (m.empty() || m.total() != static_cast<size_t>(rows) * static_cast<size_t>(cols) ||
      !cv::checkRange(m)) {
    throw std::runtime_error("stereo file '" + path + "': " + key + " must be " +
                             std::to_string(rows) + "x" + std::to_string(cols) + " finite numbers");
  }
  m.convertTo(m, CV_64F);
  return m.reshape(1, rows);
}

void check_intrinsics(const CameraModel& c, const std::string& what) {
  if (!(c.k(0, 0) > 0 && c.k(1, 1) > 0 && std::isfinite(c.k(0, 2)) && std::isfinite(c.k(1, 2)) &&
        c.k(2, 2) == 1.0)) {
    throw std::invalid_argument(what + ": not a valid intrinsic matrix");
  }
}

// Undistorted (ideal) pixel of a measured pixel.
cv::Point2d ideal(const CameraModel& c, const cv::Point2d& p) {
  if (c.dist.empty() || cv::countNonZero(c.dist) == 0) {
    return p;
  }
  std::vector<cv::Point2d> in{p}, out;
  cv::undistortPoints(in, out, c.k, c.dist, cv::noArray(), c.k);
  return out[0];
}

// Linear (DLT) triangulation of one point from two 3x4 projections.
Eigen::Vector3d triangulate(const cv::Matx34d& p1, const cv::Matx34d& p2, const cv::Point2d& a,
                            const cv::Point2d& b) {
  Eigen::Matrix4d A;
  for (int j = 0; j < 4; ++j) {
    A(0, j) = a.x * p1(2, j) - p1(0, j);
    A(1, j) = a.y * p1(2, j) - p1(1, j);
    A(2, j) = b.x * p2(2, j) - p2(0, j);
    A(3, j) = b.y * p2(2, j) - p2(1, j);
  }
  Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d X = svd.matrixV().col(3);
  return X.head<3>() / X(3);
}

std::array<double, 3> sorted_distances(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c) {
  std::array<double, 3> d{(a - b).norm(), (b - c).norm(), (a - c).norm()};
  std::sort(d.begin(), d.end());
  return d;
}

}  // namespace

StereoModel load_stereo_yaml(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) {
      throw std::runtime_error("cannot open");
    }
  } catch (const std::exception& e) {
    throw std::runtime_error("stereo file '" + path + "': cannot read (" + e.what() + ")");
  }
  StereoModel s;
  s.left.k = cv::Matx33d(read_matrix(fs, path, "K1", 3, 3));
  s.right.k = cv::Matx33d(read_matrix(fs, path, "K2", 3, 3));
  s.left.dist = fs["D1"].empty() ? cv::Mat() : read_matrix(fs, path, "D1", 1, 5);
  s.right.dist = fs["D2"].empty() ? cv::Mat() : read_matrix(fs, path, "D2", 1, 5);
  s.r = cv::Matx33d(read_matrix(fs, path, "R", 3, 3));
  const cv::Mat t = read_matrix(fs, path, "T", 3, 1);
  s.t_m = cv::Vec3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  for (CameraModel* c : {&s.left, &s.right}) {
    if (!fs["image_width"].empty()) {
      fs["image_width"] >> c->width_px;
    }
    if (!fs["image_height"].empty()) {
      fs["image_height"] >> c->height_px;
    }
  }
  return s;
}

HueSatHistogram train_hue_sat_histogram(const std::vector<cv::Mat>& images,
                                        const std::vector<cv::Mat>& masks, int hue_bins,
                                        int sat_bins) {
  if (images.empty() || images.size() != masks.size()) {
    throw std::invalid_argument("training: need one mask per image and at least one image");
  }
  if (hue_bins < 2 || sat_bins < 2) {
    throw std::invalid_argument("training: hue_bins and sat_bins must be >= 2");
  }
  HueSatHistogram h;
  h.hue_bins = hue_bins;
  h.sat_bins = sat_bins;
  const int channels[] = {0, 1};
  const int sizes[] = {hue_bins, sat_bins};
  const float hr[] = {0, 180}, sr[] = {0, 256};
  const float* ranges[] = {hr, sr};
  bool any = false;
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].empty() || images[i].type() != CV_8UC3 || masks[i].type() != CV_8UC1 ||
        masks[i].size() != images[i].size()) {
      throw std::invalid_argument("training: image " + std::to_string(i) +
                                  " must be 8-bit BGR with an 8-bit mask of the same size");
    }
    if (cv::countNonZero(masks[i]) == 0) {
      continue;
    }
    any = true;
    cv::Mat hsv;
    cv::cvtColor(images[i], hsv, cv::COLOR_BGR2HSV);
    cv::calcHist(&hsv, 1, channels, masks[i], h.hist, 2, sizes, ranges, true,
                 i > 0 && !h.hist.empty());
  }
  if (!any) {
    throw std::invalid_argument("training: no masked (marker) pixel in any image");
  }
  // Spread each bin into its neighbours: a few thousand training pixels leave
  // gaps between bins that the image noise then falls into.
  cv::GaussianBlur(h.hist, h.hist, {3, 3}, 0.8, 0.8, cv::BORDER_REPLICATE);
  cv::normalize(h.hist, h.hist, 0, 255, cv::NORM_MINMAX);
  return h;
}

void save_histogram(const HueSatHistogram& h, const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) {
    throw std::runtime_error("histogram file '" + path + "': cannot write");
  }
  fs << "hue_bins" << h.hue_bins << "sat_bins" << h.sat_bins << "hist" << h.hist;
}

HueSatHistogram load_histogram(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) {
      throw std::runtime_error("cannot open");
    }
  } catch (const std::exception& e) {
    throw std::runtime_error("histogram file '" + path + "': cannot read (" + e.what() + ")");
  }
  HueSatHistogram h;
  fs["hue_bins"] >> h.hue_bins;
  fs["sat_bins"] >> h.sat_bins;
  fs["hist"] >> h.hist;
  if (h.hist.empty() || h.hist.type() != CV_32F || h.hist.rows != h.hue_bins ||
      h.hist.cols != h.sat_bins) {
    throw std::runtime_error("histogram file '" + path +
                             "': hist must be a hue_bins x sat_bins float matrix");
  }
  return h;
}

RigidFit fit_rigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  RigidFit f;
  if (a.size() != b.size() || a.size() < 3) {
    return f;
  }
  const double n = static_cast<double>(a.size());
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ca += a[i] / n;
    cb += b[i] / n;
  }
  // Cross-covariance H = sum (a_i - ca)(b_i - cb)^T; R = V diag(1, 1, det(V U^T)) U^T.
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    H += (a[i] - ca) * (b[i] - cb).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(1) < 1e-12) {
    return f;  // collinear points: the rotation about their line is unknown
  }
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  f.T.linear() = R;
  f.T.translation() = cb - R * ca;
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    se += (f.T * a[i] - b[i]).squaredNorm();
  }
  f.rms_m = std::sqrt(se / n);
  f.ok = true;
  return f;
}

Eigen::Vector3d triangulate(const StereoModel& stereo, const cv::Point2d& left_px,
                            const cv::Point2d& right_px) {
  cv::Matx34d rt2;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      rt2(i, j) = stereo.r(i, j);
    }
    rt2(i, 3) = stereo.t_m[i];
  }
  return triangulate(stereo.left.k * cv::Matx34d::eye(), stereo.right.k * rt2,
                     ideal(stereo.left, left_px), ideal(stereo.right, right_px));
}

std::vector<cv::Point2d> project(const CameraModel& camera, const Eigen::Isometry3d& T_c_o,
                                 const std::vector<Eigen::Vector3d>& p_o) {
  std::vector<cv::Point3d> obj;
  obj.reserve(p_o.size());
  for (const auto& p : p_o) {
    const Eigen::Vector3d c = T_c_o * p;
    obj.emplace_back(c.x(), c.y(), c.z());
  }
  std::vector<cv::Point2d> img;
  if (!obj.empty()) {
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera.k, camera.dist, img);
  }
  return img;
}

std::array<cv::Point2d, 4> project_axes(const CameraModel& camera, const Eigen::Isometry3d& T_c_o,
                                        double length_m) {
  const auto img =
      project(camera, T_c_o,
              {Eigen::Vector3d::Zero(), length_m * Eigen::Vector3d::UnitX(),
               length_m * Eigen::Vector3d::UnitY(), length_m * Eigen::Vector3d::UnitZ()});
  return {img[0], img[1], img[2], img[3]};
}

Eigen::Isometry3d T_right_left(const StereoModel& stereo) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      T.linear()(i, j) = stereo.r(i, j);
    }
    T.translation()(i) = stereo.t_m[i];
  }
  return T;
}

Eigen::Vector4d quat_xyzw(const Eigen::Matrix3d& r) {
  Eigen::Quaterniond q(r);
  q.normalize();
  if (q.w() < 0) {
    q.coeffs() = -q.coeffs();
  }
  return {q.x(), q.y(), q.z(), q.w()};
}

ValveDetector::ValveDetector(const triton::config::ValveDetectorConfig& config,
                             const HueSatHistogram& histogram, const StereoModel& stereo)
    : cfg_(config), hist_(histogram), stereo_(stereo) {
  if (hist_.hist.empty() || hist_.hist.type() != CV_32F || hist_.hist.rows != hist_.hue_bins ||
      hist_.hist.cols != hist_.sat_bins) {
    throw std::invalid_argument("histogram: must be a hue_bins x sat_bins float matrix");
  }
  if (cfg_.min_blob_area_px2() >= cfg_.max_blob_area_px2()) {
    throw std::invalid_argument("min_blob_area_px2: " + std::to_string(cfg_.min_blob_area_px2()) +
                                " is not below max_blob_area_px2");
  }
  if (cfg_.min_disparity_px() >= cfg_.max_disparity_px()) {
    throw std::invalid_argument("min_disparity_px: " + std::to_string(cfg_.min_disparity_px()) +
                                " is not below max_disparity_px");
  }
  check_intrinsics(stereo_.left, "stereo K1");
  check_intrinsics(stereo_.right, "stereo K2");
  if (cv::norm(stereo_.t_m) < 1e-6) {
    throw std::invalid_argument("stereo T: zero baseline");
  }
  cv::Matx34d rt1 = cv::Matx34d::eye(), rt2;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      rt2(i, j) = stereo_.r(i, j);
    }
    rt2(i, 3) = stereo_.t_m[i];
  }
  p_left_ = stereo_.left.k * rt1;
  p_right_ = stereo_.right.k * rt2;
}

std::array<Eigen::Vector3d, 4> ValveDetector::model_points() const {
  const double h = cfg_.bar_half_length_m(), s = cfg_.stem_length_m(), m = cfg_.marker_height_m();
  return {Eigen::Vector3d(0, h, -m), Eigen::Vector3d(0, -h, -m), Eigen::Vector3d(s, 0, -m),
          Eigen::Vector3d(0, 0, -m)};
}

cv::Mat ValveDetector::marker_mask(const cv::Mat& bgr) const {
  cv::Mat hsv, bp, mask, bright;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  const int channels[] = {0, 1};
  const float hr[] = {0, 180}, sr[] = {0, 256};
  const float* ranges[] = {hr, sr};
  cv::calcBackProject(&hsv, 1, channels, hist_.hist, bp, ranges, 1.0, true);
  // Pixel noise scatters single pixels out of the histogram's peak: average first.
  cv::GaussianBlur(bp, bp, {5, 5}, 1.2);
  cv::threshold(bp, mask, static_cast<double>(cfg_.backproject_threshold()) - 0.5, 255,
                cv::THRESH_BINARY);
  cv::extractChannel(hsv, bright, 2);
  cv::threshold(bright, bright, static_cast<double>(cfg_.min_value()) - 0.5, 255,
                cv::THRESH_BINARY);
  cv::bitwise_and(mask, bright, mask);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, {5, 5}));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  return mask;
}

std::vector<cv::Point2d> ValveDetector::blobs(const cv::Mat& bgr) const {
  const cv::Mat mask = marker_mask(bgr);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<std::pair<double, cv::Point2d>> found;
  for (int i = 1; i < n; ++i) {
    const double area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area >= cfg_.min_blob_area_px2() && area <= cfg_.max_blob_area_px2()) {
      found.push_back({area, {centroids.at<double>(i, 0), centroids.at<double>(i, 1)}});
    }
  }
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<cv::Point2d> out;
  for (size_t i = 0; i < found.size() && i < cfg_.max_blobs(); ++i) {
    out.push_back(found[i].second);
  }
  return out;
}

ValveDetection ValveDetector::detect(const cv::Mat& left_bgr, const cv::Mat& right_bgr) const {
  ValveDetection d;
  if (left_bgr.empty() || right_bgr.empty() || left_bgr.type() != CV_8UC3 ||
      right_bgr.type() != CV_8UC3) {
    d.detail = "need two 8-bit BGR images";
    return d;
  }
  std::vector<cv::Point2d> L = blobs(left_bgr), R = blobs(right_bgr);
  d.blobs_left = static_cast<int>(L.size());
  d.blobs_right = static_cast<int>(R.size());
  if (L.size() < 3 || R.size() < 3) {
    d.detail = "fewer than 3 marker blobs (left " + std::to_string(L.size()) + ", right " +
               std::to_string(R.size()) + ")";
    return d;
  }
  std::vector<cv::Point2d> Li, Ri;
  for (const auto& p : L) {
    Li.push_back(ideal(stereo_.left, p));
  }
  for (const auto& p : R) {
    Ri.push_back(ideal(stereo_.right, p));
  }
  // Pairwise-valid matches (rectified: same row, positive disparity in range).
  const size_t nl = L.size(), nr = R.size();
  std::vector<std::vector<int>> ok(nl, std::vector<int>(nr, 0));
  std::vector<std::vector<Eigen::Vector3d>> X(nl, std::vector<Eigen::Vector3d>(nr));
  for (size_t i = 0; i < nl; ++i) {
    for (size_t j = 0; j < nr; ++j) {
      const double disp = Li[i].x - Ri[j].x;
      if (std::abs(Li[i].y - Ri[j].y) <= cfg_.max_row_diff_px() &&
          disp >= cfg_.min_disparity_px() && disp <= cfg_.max_disparity_px()) {
        ok[i][j] = 1;
        X[i][j] = triangulate(p_left_, p_right_, Li[i], Ri[j]);
        ++d.matches;
      }
    }
  }
  // The left triple and its right partners whose triangulated distances best fit the model.
  const auto M = model_points();
  const auto model_d = sorted_distances(M[0], M[1], M[2]);
  double best = 1e9;
  std::array<size_t, 3> bl{}, br{};
  for (size_t a = 0; a < nl; ++a) {
    for (size_t b = a + 1; b < nl; ++b) {
      for (size_t c = b + 1; c < nl; ++c) {
        const size_t li[3] = {a, b, c};
        for (size_t ra = 0; ra < nr; ++ra) {
          for (size_t rb = 0; rb < nr; ++rb) {
            for (size_t rc = 0; rc < nr; ++rc) {
              if (ra == rb || rb == rc || ra == rc || !ok[a][ra] || !ok[b][rb] || !ok[c][rc]) {
                continue;
              }
              const auto dd = sorted_distances(X[a][ra], X[b][rb], X[c][rc]);
              double e = 0;
              for (int k = 0; k < 3; ++k) {
                e = std::max(
                    e, std::abs(dd[static_cast<size_t>(k)] - model_d[static_cast<size_t>(k)]));
              }
              if (e < best) {
                best = e;
                bl = {li[0], li[1], li[2]};
                br = {ra, rb, rc};
              }
            }
          }
        }
      }
    }
  }
  if (best > cfg_.max_distance_error_m()) {
    d.detail = best > 1e8 ? "no left/right match of three blobs"
                          : "marker distances do not fit the valve model (" +
                                std::to_string(best * 1000) + " mm off)";
    return d;
  }
  std::array<Eigen::Vector3d, 3> P;
  std::array<cv::Point2d, 3> px, rpx;
  for (size_t k = 0; k < 3; ++k) {
    P[k] = X[bl[k]][br[k]];
    px[k] = L[bl[k]];
    rpx[k] = R[br[k]];
  }
  // Label: the crossbar is the farthest pair; +y is the end for which
  // (stem - cross) x (end - cross) points away from the camera (z_V into the panel).
  size_t s = 0;
  double far = -1;
  for (size_t k = 0; k < 3; ++k) {
    const double dk = (P[(k + 1) % 3] - P[(k + 2) % 3]).norm();
    if (dk > far) {
      far = dk;
      s = k;
    }
  }
  size_t bp = (s + 1) % 3, bm = (s + 2) % 3;
  const Eigen::Vector3d cross = 0.5 * (P[bp] + P[bm]);
  if ((P[s] - cross).cross(P[bp] - cross).dot(cross) < 0) {
    std::swap(bp, bm);
  }
  d.points_c = {P[bp], P[bm], P[s], cross};
  d.left_px = {px[bp], px[bm], px[s]};
  d.right_px = {rpx[bp], rpx[bm], rpx[s]};
  fit_model(&d);
  return d;
}

void ValveDetector::fit_model(ValveDetection* d) const {
  const auto M = model_points();
  const RigidFit f = fit_rigid({M.begin(), M.end()}, {d->points_c.begin(), d->points_c.end()});
  d->residual_m = f.rms_m;
  d->found = false;
  if (!f.ok || f.rms_m > cfg_.max_residual_m()) {
    d->detail = "rigid fit residual " + std::to_string(f.rms_m * 1000) + " mm too large";
    return;
  }
  d->T_c_v = f.T;
  d->found = true;
  d->detail = "ok";
}

ValveDetection ValveDetector::refit(const ValveDetection& seen) const {
  ValveDetection d = seen;
  for (size_t k = 0; k < 3; ++k) {
    d.points_c[k] = triangulate(p_left_, p_right_, ideal(stereo_.left, d.left_px[k]),
                                ideal(stereo_.right, d.right_px[k]));
  }
  d.points_c[3] = 0.5 * (d.points_c[0] + d.points_c[1]);
  fit_model(&d);
  return d;
}

double ValveDetector::disparity_offset_px(const ValveDetection& d) const {
  // A rectified pair's depth is f B / disparity: an offset dd in the disparity scales every
  // point at depth Z by k = d / (d + dd), and the valve's marker spacings with it. The
  // spacings are known, so k, and with the measured disparity d + dd, the offset follows.
  const auto M = model_points();
  double seen = 0, drawn = 0, disparity = 0;
  for (size_t i = 0; i < 3; ++i) {
    for (size_t j = i + 1; j < 3; ++j) {
      seen += (d.points_c[i] - d.points_c[j]).norm();
      drawn += (M[i] - M[j]).norm();
    }
    disparity += (ideal(stereo_.left, d.left_px[i]).x - ideal(stereo_.right, d.right_px[i]).x) / 3;
  }
  return disparity * (1 - seen / drawn);
}

StereoModel with_disparity_offset(StereoModel stereo, double offset_px) {
  // The right camera's principal point moved by the offset: every disparity read with this
  // model is offset_px smaller than with the original.
  stereo.right.k(0, 2) -= offset_px;
  return stereo;
}

}  // namespace triton::perception
