#include "triton/perception/handle_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace triton::perception {

namespace {

// The ray t*d (t > 0, from the camera's centre) against a solid cylinder of radius r whose
// axis runs from c along the unit a for len: the entry distance, or -1 when it misses.
double enter_cylinder(const Eigen::Vector3d& d, const Eigen::Vector3d& c, const Eigen::Vector3d& a,
                      double len, double r) {
  const Eigen::Vector3d w = -c;
  const double da = d.dot(a), wa = w.dot(a);
  const Eigen::Vector3d dp = d - da * a, wp = w - wa * a;
  double t0 = -1e30, t1 = 1e30;
  const double A = dp.squaredNorm(), B = 2 * wp.dot(dp), C = wp.squaredNorm() - r * r;
  if (A < 1e-15) {
    if (C > 0)
      return -1;
  } else {
    const double disc = B * B - 4 * A * C;
    if (disc < 0)
      return -1;
    const double s = std::sqrt(disc);
    t0 = (-B - s) / (2 * A);
    t1 = (-B + s) / (2 * A);
  }
  if (std::abs(da) < 1e-15) {
    if (wa < 0 || wa > len)
      return -1;
  } else {
    double s0 = -wa / da, s1 = (len - wa) / da;
    if (s0 > s1)
      std::swap(s0, s1);
    t0 = std::max(t0, s0);
    t1 = std::min(t1, s1);
  }
  if (t0 > t1 || t1 <= 0)
    return -1;
  return std::max(t0, 0.0);
}

}  // namespace

struct HandleDetector::View {
  Eigen::Isometry3d T_cam_c = Eigen::Isometry3d::Identity();  // left camera -> this camera
  std::vector<Eigen::Vector3d> rays;                          // per window pixel, z = 1
  std::vector<unsigned char> seen;                            // body colour, per window pixel
  int seen_count = 0;
};

HandleDetector::HandleDetector(const triton::config::HandleDetectorConfig& config,
                               const StereoModel& stereo)
    : cfg_(config), stereo_(stereo) {
  auto bad = [](const std::string& field, double v) {
    throw std::invalid_argument("HandleDetectorConfig." + field + ": " + std::to_string(v) +
                                " is not usable");
  };
  if (cfg_.hue_min() >= cfg_.hue_max())
    bad("hue_min (must be below hue_max)", cfg_.hue_min());
  if (cfg_.hue_max() > 180)
    bad("hue_max", cfg_.hue_max());
  if (!(cfg_.coarse_step_m() > 0) || cfg_.coarse_step_m() > cfg_.search_m())
    bad("coarse_step_m (0 < coarse_step_m <= search_m)", cfg_.coarse_step_m());
  if (!(cfg_.fine_step_m() > 0) || cfg_.fine_step_m() > cfg_.coarse_step_m())
    bad("fine_step_m (0 < fine_step_m <= coarse_step_m)", cfg_.fine_step_m());
  if (cfg_.depth_search_m() > 0 && cfg_.depth_search_m() < cfg_.coarse_step_m())
    bad("depth_search_m (0, or at least coarse_step_m)", cfg_.depth_search_m());
  if (!(cfg_.body_radius_m() > 0))
    bad("body_radius_m", cfg_.body_radius_m());
  if (!(cfg_.bar_radius_m() > 0))
    bad("bar_radius_m", cfg_.bar_radius_m());
}

bool HandleDetector::view(const cv::Mat& image, const CameraModel& cam,
                          const Eigen::Isometry3d& T_cam_c, const Eigen::Vector3d& p_c, View* out,
                          std::string* why) const {
  if (image.empty() || image.type() != CV_8UC3) {
    *why = "no colour image";
    return false;
  }
  const Eigen::Vector3d p = T_cam_c * p_c;
  if (p.z() <= 0.05) {
    *why = "handle estimate behind the camera";
    return false;
  }
  std::vector<cv::Point3d> obj{cv::Point3d(p.x(), p.y(), p.z())};
  std::vector<cv::Point2d> px;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.k, cam.dist, px);
  const int h = static_cast<int>(cfg_.window_px());
  const cv::Rect win = cv::Rect(static_cast<int>(std::lround(px[0].x)) - h,
                                static_cast<int>(std::lround(px[0].y)) - h, 2 * h, 2 * h) &
                       cv::Rect(0, 0, image.cols, image.rows);
  if (win.area() < h * h) {
    *why = "handle estimate outside the image";
    return false;
  }
  cv::Mat hsv, mask;
  cv::cvtColor(image(win), hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(cfg_.hue_min(), cfg_.sat_min(), cfg_.val_min()),
              cv::Scalar(cfg_.hue_max(), 255, 255), mask);
  out->T_cam_c = T_cam_c;
  out->seen.assign(mask.datastart, mask.dataend);
  out->seen_count = cv::countNonZero(mask);
  std::vector<cv::Point2d> pix, norm;
  pix.reserve(static_cast<std::size_t>(win.area()));
  for (int y = 0; y < win.height; ++y)
    for (int x = 0; x < win.width; ++x)
      pix.emplace_back(win.x + x, win.y + y);
  cv::undistortPoints(pix, norm, cam.k, cam.dist);
  out->rays.clear();
  out->rays.reserve(norm.size());
  for (const auto& n : norm)
    out->rays.emplace_back(n.x, n.y, 1.0);
  return true;
}

double HandleDetector::iou(const View& v, const Eigen::Vector3d& p_c, const Eigen::Vector3d& x_c,
                           const Eigen::Vector3d& z_c) const {
  const Eigen::Vector3d p = v.T_cam_c * p_c;
  const Eigen::Vector3d x = v.T_cam_c.linear() * x_c, z = v.T_cam_c.linear() * z_c;
  const double L = cfg_.bar_half_length_m();
  const Eigen::Vector3d bar0 = p - L * x;
  int inter = 0, pred = 0;
  for (std::size_t i = 0; i < v.rays.size(); ++i) {
    const double tb = enter_cylinder(v.rays[i], p, z, cfg_.body_length_m(), cfg_.body_radius_m());
    if (tb < 0)
      continue;
    const double tbar = enter_cylinder(v.rays[i], bar0, x, 2 * L, cfg_.bar_radius_m());
    if (tbar >= 0 && tbar <= tb)
      continue;  // the bar in front of the body
    ++pred;
    inter += v.seen[i] ? 1 : 0;
  }
  const int uni = pred + v.seen_count - inter;
  return uni > 0 ? static_cast<double>(inter) / uni : 0.0;
}

HandleFit HandleDetector::fit(const cv::Mat& left, const cv::Mat& right,
                              const Eigen::Isometry3d& T_c_h_estimate) const {
  HandleFit out;
  out.T_c_h = T_c_h_estimate;
  const Eigen::Vector3d p0 = T_c_h_estimate.translation();
  const Eigen::Vector3d x = T_c_h_estimate.linear().col(0), y = T_c_h_estimate.linear().col(1),
                        z = T_c_h_estimate.linear().col(2);
  std::vector<View> views(1);
  std::string why;
  if (!view(left, stereo_.left, Eigen::Isometry3d::Identity(), p0, &views[0], &why)) {
    out.detail = "left image: " + why;
    return out;
  }
  out.pixels_left = views[0].seen_count;
  if (out.pixels_left < static_cast<int>(cfg_.min_pixels())) {
    out.detail = "left image: " + std::to_string(out.pixels_left) +
                 " body-coloured pixels around the estimate, min_pixels " +
                 std::to_string(cfg_.min_pixels());
    return out;
  }
  if (!right.empty()) {
    View r;
    if (view(right, stereo_.right, T_right_left(stereo_), p0, &r, &why)) {
      out.pixels_right = r.seen_count;
      if (r.seen_count >= static_cast<int>(cfg_.min_pixels()))
        views.push_back(std::move(r));
    }
  }
  // With both images and depth_search_m the left image places the handle across its axis and
  // the right one then moves it along the left camera's ray through it: that leaves the left
  // silhouette in place and slides the right one along its epipolar line, so the depth comes
  // from the disparity alone (a silhouette that differs from the drawn cylinder's shifts both
  // images alike). Otherwise every image used places it across its axis, at the estimate's
  // depth.
  const bool depth = views.size() == 2 && cfg_.depth_search_m() > 0;
  const std::size_t across_views = depth ? 1 : views.size();
  auto score = [&](const Eigen::Vector3d& p_c, std::size_t first, std::size_t end) {
    double sum = 0;
    for (std::size_t i = first; i < end; ++i)
      sum += iou(views[i], p_c, x, z);
    return sum / static_cast<double>(end - first);
  };
  // The best of a grid of points c + i*step*u + j*step*v (|i*step|, |j*step| within half_u,
  // half_v) under f, refined on a grid of fine steps around it. The fine grid's best is one
  // of a plateau (the silhouette moves by whole pixels): the plateau's centre, its points
  // within kPlateau of the best averaged. Returns (i, j) in metres and the best score.
  constexpr double kPlateau = 0.004;
  auto search = [&](const auto& f, const Eigen::Vector3d& c, const Eigen::Vector3d& u,
                    const Eigen::Vector3d& v, double half_u, double half_v) {
    struct Cell {
      Eigen::Vector2d s;
      double score;
    };
    auto grid = [&](const Eigen::Vector2d& mid, double hu, double hv, double step) {
      const int nu = static_cast<int>(std::lround(hu / step));
      const int nv = static_cast<int>(std::lround(hv / step));
      std::vector<Cell> g;
      for (int i = -nu; i <= nu; ++i)
        for (int j = -nv; j <= nv; ++j) {
          const Eigen::Vector2d sh = mid + step * Eigen::Vector2d(i, j);
          g.push_back({sh, f(c + sh.x() * u + sh.y() * v)});
        }
      return g;
    };
    auto by_score = [](const Cell& l, const Cell& r) { return l.score < r.score; };
    const auto coarse = grid(Eigen::Vector2d::Zero(), half_u, half_v, cfg_.coarse_step_m());
    const Eigen::Vector2d mid = std::max_element(coarse.begin(), coarse.end(), by_score)->s;
    const double fu = half_u > 0 ? cfg_.coarse_step_m() : 0.0;
    const double fv = half_v > 0 ? cfg_.coarse_step_m() : 0.0;
    const auto fine = grid(mid, fu, fv, cfg_.fine_step_m());
    const double top = std::max_element(fine.begin(), fine.end(), by_score)->score;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    for (const auto& g : fine)
      if (g.score >= top - kPlateau) {
        sum += g.s;
        ++n;
      }
    return std::pair<Eigen::Vector2d, double>(sum / n, top);
  };
  const auto [across, across_iou] =
      search([&](const Eigen::Vector3d& p) { return score(p, 0, across_views); }, p0, x, y,
             cfg_.search_m(), cfg_.search_m());
  const Eigen::Vector3d p1 = p0 + across.x() * x + across.y() * y;
  double along = 0, best = across_iou;
  if (depth) {
    const Eigen::Vector3d ray = p1.normalized();
    const auto [d, depth_iou] = search([&](const Eigen::Vector3d& p) { return score(p, 1, 2); }, p1,
                                       ray, Eigen::Vector3d::Zero(), cfg_.depth_search_m(), 0);
    along = d.x();
    best = 0.5 * (across_iou + depth_iou);
    out.T_c_h.translation() = p1 + along * ray;
    out.depth_fitted = true;
  } else {
    out.T_c_h.translation() = p1;
  }
  out.iou = best;
  out.shift_m = Eigen::Vector3d(across.x(), across.y(), along);
  if (best < cfg_.min_iou()) {
    char b[96];
    std::snprintf(b, sizeof b, "best overlap %.2f below min_iou %.2f", best, cfg_.min_iou());
    out.detail = b;
    return out;
  }
  const double edge = 0.5 * cfg_.coarse_step_m();
  if (std::max(std::abs(across.x()), std::abs(across.y())) >= cfg_.search_m() - edge ||
      (depth && std::abs(along) >= cfg_.depth_search_m() - edge)) {
    out.detail = "fit at the edge of the search (estimate too far off)";
    return out;
  }
  out.found = true;
  out.detail = "ok";
  return out;
}

}  // namespace triton::perception
