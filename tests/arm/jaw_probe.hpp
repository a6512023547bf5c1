// Probe for arm-pose-survey (a design aid, not vehicle code): can the vehicle see the tool tip?
// At a pose where the gripper marker is seen, the two jaws of the gripper are searched in an
// image along their axes, placed by the marker's pose and the nominal gripper geometry; the
// end of each jaw (where the bright jaw gives way to what lies beyond it) is found on the
// intensity profile (mid-level crossing) and converted to the offset of the tip along x_E
// from the nominal tip (the rounded end's radius taken off). See docs/manipulation.md
// "Accuracy": at the calibration poses the gripper body hides the jaws.
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "triton/perception/panel_detector.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace jaw_probe {

using triton::perception::CameraModel;

struct JawGeometry {
  Eigen::Isometry3d T_m_e = Eigen::Isometry3d::Identity();  // nominal tip E in the marker M
  double half_gap_m = 0.035;     // jaw axis off the x_E axis along +-y_E, m
  double radius_m = 0.008;       // jaw radius (its end is rounded), m
  double search_from_m = -0.03;  // search along x_E from the nominal tip, m (on the jaw)
  double search_to_m = 0.035;    // ... to, m (beyond the jaw's end)
  double min_contrast = 20;      // grey levels between the jaw and beyond, 8-bit
  double min_px_per_m = 300;     // the jaw axis must not point at the camera: px per m along it
};

struct JawTip {
  double offset_m = 0;  // true tip - nominal tip along x_E, m
  double contrast = 0;  // jaw - beyond, grey levels
  double px_per_m = 0;  // image scale along the jaw axis at its end
  cv::Point2d edge_px;  // the jaw's end in the image, px
};

namespace detail {

inline double sample(const cv::Mat& grey, const cv::Point2d& p) {
  const int x0 = static_cast<int>(std::floor(p.x)), y0 = static_cast<int>(std::floor(p.y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= grey.cols || y0 + 1 >= grey.rows)
    return -1;
  const double fx = p.x - x0, fy = p.y - y0;
  auto at = [&](int x, int y) { return static_cast<double>(grey.at<uint8_t>(y, x)); };
  return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
         fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace detail

inline std::vector<JawTip> find_jaw_tips(const cv::Mat& image, const CameraModel& camera,
                                         const Eigen::Isometry3d& T_c_m, const JawGeometry& g) {
  std::vector<JawTip> out;
  if (image.empty())
    return out;
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image;
  const Eigen::Isometry3d T_c_e = T_c_m * g.T_m_e;
  const Eigen::Vector3d xe = T_c_e.linear().col(0), ye = T_c_e.linear().col(1);
  constexpr double kStep = 0.0005;  // m along the jaw axis
  const int n = static_cast<int>(std::lround((g.search_to_m - g.search_from_m) / kStep)) + 1;
  for (double sgn : {-1.0, 1.0}) {
    std::vector<cv::Point3d> pts;
    pts.reserve(static_cast<std::size_t>(n));
    bool in_front = true;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p =
          T_c_e.translation() + xe * (g.search_from_m + kStep * i) + ye * (sgn * g.half_gap_m);
      in_front = in_front && p.z() > 0.05;
      pts.emplace_back(p.x(), p.y(), p.z());
    }
    if (!in_front)
      continue;
    std::vector<cv::Point2d> uv;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), camera.k,
                      camera.dist.empty() ? cv::Mat() : camera.dist, uv);
    std::vector<double> prof(static_cast<std::size_t>(n));
    bool inside = true;
    for (int i = 0; i < n; ++i) {
      prof[static_cast<std::size_t>(i)] = detail::sample(grey, uv[static_cast<std::size_t>(i)]);
      inside = inside && prof[static_cast<std::size_t>(i)] >= 0;
    }
    if (!inside)
      continue;
    // Levels: on the jaw (the first 15 mm of the search) and beyond it (the last 10 mm).
    const int n_on = static_cast<int>(0.015 / kStep), n_off = static_cast<int>(0.010 / kStep);
    const double on = detail::median(std::vector<double>(prof.begin(), prof.begin() + n_on));
    const double off = detail::median(std::vector<double>(prof.end() - n_off, prof.end()));
    if (on - off < g.min_contrast)
      continue;  // the jaw is not brighter than what lies beyond it (occluded, or background)
    const double mid = 0.5 * (on + off);
    // The first fall through the mid level after the on-region.
    int k = -1;
    for (int i = n_on / 2; i + 1 < n; ++i) {
      if (prof[static_cast<std::size_t>(i)] >= mid && prof[static_cast<std::size_t>(i + 1)] < mid) {
        k = i;
        break;
      }
    }
    if (k < 0)
      continue;
    // It must stay below (no second bright run beyond: another object, not the jaw's end).
    bool stays = true;
    for (int i = k + 1; i < n; ++i)
      stays = stays && prof[static_cast<std::size_t>(i)] < mid + 0.25 * (on - off);
    if (!stays)
      continue;
    const double a = prof[static_cast<std::size_t>(k)], b = prof[static_cast<std::size_t>(k + 1)];
    const double f = (a - mid) / (a - b);
    const double s_edge = g.search_from_m + kStep * (k + f);
    const cv::Point2d e =
        uv[static_cast<std::size_t>(k)] +
        f * (uv[static_cast<std::size_t>(k + 1)] - uv[static_cast<std::size_t>(k)]);
    const cv::Point2d d = uv[static_cast<std::size_t>(k + 1)] - uv[static_cast<std::size_t>(k)];
    const double px_per_m = std::hypot(d.x, d.y) / kStep;
    if (px_per_m < g.min_px_per_m)
      continue;
    // The rounded end: its outline reaches the jaw's radius (as seen at that depth) beyond
    // the end point of the axis, in the image.
    const double z = pts[static_cast<std::size_t>(k)].z;
    const double h_px = g.radius_m * camera.k(0, 0) / z;
    JawTip t;
    t.offset_m = s_edge - h_px / px_per_m;
    t.contrast = on - off;
    t.px_per_m = px_per_m;
    t.edge_px = e;
    out.push_back(t);
  }
  return out;
}

inline std::optional<double> robust_tool_offset(std::vector<double> offsets_m, int min_count) {
  if (static_cast<int>(offsets_m.size()) < std::max(1, min_count))
    return std::nullopt;
  const double med = detail::median(offsets_m);
  std::vector<double> dev;
  dev.reserve(offsets_m.size());
  for (double v : offsets_m)
    dev.push_back(std::abs(v - med));
  const double lim = std::max(0.001, 3 * 1.4826 * detail::median(dev));
  double sum = 0;
  int k = 0;
  for (double v : offsets_m) {
    if (std::abs(v - med) <= lim) {
      sum += v;
      ++k;
    }
  }
  if (k < std::max(1, min_count))
    return std::nullopt;
  return sum / k;
}

}  // namespace jaw_probe
