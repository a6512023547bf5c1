// Rendered front-camera frames for the detector tests and bench-nav: a
// texture-rich template warped onto a seabed-like background through a
// pinhole camera with distortion, plus turbidity (attenuation towards a haze
// level and blur), sun glare and sensor noise. Seeded; no files.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "triton/perception/panel_detector.hpp"

namespace triton::perception::testing {

// A procedural "poster" like the textured face of the docking panel.
inline cv::Mat make_panel_texture(uint64_t seed, cv::Size size = cv::Size(1000, 600)) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> ux(0, size.width), uy(0, size.height), ug(0, 255), ur(5, 60);
  cv::Mat img(size, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 220; ++i) {
    const cv::Point a(ux(rng), uy(rng));
    const int r = ur(rng);
    switch (i % 4) {
      case 0:
        cv::rectangle(img, a, a + cv::Point(r, ur(rng)), cv::Scalar(ug(rng)), cv::FILLED);
        break;
      case 1:
        cv::circle(img, a, r / 2 + 3, cv::Scalar(ug(rng)), cv::FILLED);
        break;
      case 2:
        cv::line(img, a, cv::Point(ux(rng), uy(rng)), cv::Scalar(ug(rng)), 2 + r / 15);
        break;
      default:
        cv::putText(img, std::to_string(i), a, cv::FONT_HERSHEY_SIMPLEX, 0.6 + r / 40.0,
                    cv::Scalar(ug(rng)), 2);
    }
  }
  cv::rectangle(img, cv::Point(0, 0), cv::Point(size.width - 1, size.height - 1), cv::Scalar(20),
                8);
  return img;
}

inline CameraModel front_camera() {
  CameraModel c;
  c.k = cv::Matx33d(530, 0, 320, 0, 530, 240, 0, 0, 1);
  c.dist = (cv::Mat_<double>(1, 5) << -0.12, 0.05, 0, 0, 0);
  c.width_px = 640;
  c.height_px = 480;
  return c;
}

struct Water {
  double turbidity_per_m = 0;  // attenuation coefficient, 1/m
  double haze = 90;            // grey level of the scattered light
  bool glare = false;          // a saturating sun spot
  double noise = 3;            // sensor noise, grey levels (1-sigma)
};

// R_p_q as in the detector: template plane Q in the panel frame P.
inline Eigen::Matrix3d r_p_q() {
  Eigen::Matrix3d r;
  r << 0, 0, -1, -1, 0, 0, 0, 1, 0;
  return r;
}

// Pose of the panel in the camera for a view from `range_m` along the
// camera's axis, the panel turned by `yaw_rad` about its vertical axis, and
// offset laterally by dx, dy (m).
inline void panel_pose(double range_m, double yaw_rad, double dx_m, double dy_m,
                       Eigen::Vector3d* p_c_p, Eigen::Matrix3d* r_c_p) {
  // Facing: Q aligned with C; turn about the camera's y (= panel's z) axis.
  const Eigen::Matrix3d r_c_q =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  *r_c_p = r_c_q * r_p_q().transpose();
  *p_c_p = Eigen::Vector3d(dx_m, dy_m, range_m);
}

class Renderer {
 public:
  explicit Renderer(const CameraModel& cam) : cam_(cam) {
    // For every distorted output pixel, where it comes from in the ideal image.
    std::vector<cv::Point2f> grid;
    grid.reserve(static_cast<size_t>(cam.width_px * cam.height_px));
    for (int v = 0; v < cam.height_px; ++v)
      for (int u = 0; u < cam.width_px; ++u)
        grid.emplace_back(static_cast<float>(u), static_cast<float>(v));
    std::vector<cv::Point2f> ideal;
    cv::undistortPoints(grid, ideal, cam.k, cam.dist, cv::noArray(), cam.k);
    map_x_.create(cam.height_px, cam.width_px, CV_32FC1);
    map_y_.create(cam.height_px, cam.width_px, CV_32FC1);
    for (int v = 0; v < cam.height_px; ++v)
      for (int u = 0; u < cam.width_px; ++u) {
        const auto& p = ideal[static_cast<size_t>(v * cam.width_px + u)];
        map_x_.at<float>(v, u) = p.x;
        map_y_.at<float>(v, u) = p.y;
      }
  }

  // Render the template (extent w_m x h_m) at pose (p_c_p, r_c_p).
  cv::Mat render(const cv::Mat& tpl, double w_m, double h_m, const Eigen::Vector3d& p_c_p,
                 const Eigen::Matrix3d& r_c_p, const Water& water, uint64_t seed) const {
    std::mt19937_64 rng(seed);
    const cv::Size size(cam_.width_px, cam_.height_px);
    // Seabed-like background: blurred noise.
    cv::RNG cvrng(seed);  // local, seeded
    cv::Mat bg(size / 8, CV_8UC1);
    cvrng.fill(bg, cv::RNG::UNIFORM, 30, 110);
    cv::Mat ideal;
    cv::resize(bg, ideal, size, 0, 0, cv::INTER_CUBIC);
    const Eigen::Matrix3d r_c_q = r_c_p * r_p_q();
    cv::Matx33d m;
    for (int r = 0; r < 3; ++r) {
      m(r, 0) = r_c_q(r, 0);
      m(r, 1) = r_c_q(r, 1);
      m(r, 2) = p_c_p(r);
    }
    // A camera integrates over its pixels: pre-filter the template to about
    // the scale it will have in the image (no aliasing of a far panel).
    const double px_per_tpl = cam_.k(0, 0) * (w_m / tpl.cols) / std::max(0.1, p_c_p.z());
    cv::Mat src = tpl;
    if (px_per_tpl < 0.8)
      cv::resize(tpl, src, cv::Size(), px_per_tpl * 1.25, px_per_tpl * 1.25, cv::INTER_AREA);
    const double sx = w_m / src.cols, sy = h_m / src.rows;
    const cv::Matx33d s(sx, 0, -0.5 * src.cols * sx, 0, sy, -0.5 * src.rows * sy, 0, 0, 1);
    const cv::Matx33d h = cam_.k * m * s;
    cv::warpPerspective(src, ideal, h, size, cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
    cv::Mat img;
    cv::remap(ideal, img, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::Mat f;
    img.convertTo(f, CV_32F);
    if (water.turbidity_per_m > 0) {
      const double a = std::exp(-water.turbidity_per_m * p_c_p.norm());
      f = f * a + water.haze * (1 - a);
      const double blur = 0.6 * water.turbidity_per_m * p_c_p.norm() * 3;
      if (blur > 0.3)
        cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
    }
    if (water.glare) {
      std::uniform_real_distribution<double> uu(0.2 * size.width, 0.8 * size.width),
          uv(0.1 * size.height, 0.6 * size.height);
      const double cu = uu(rng), cv0 = uv(rng), rad = 0.18 * size.width;
      for (int v = 0; v < size.height; ++v) {
        float* row = f.ptr<float>(v);
        for (int u = 0; u < size.width; ++u) {
          const double d2 = ((u - cu) * (u - cu) + (v - cv0) * (v - cv0)) / (rad * rad);
          row[u] += static_cast<float>(220 * std::exp(-d2));
        }
      }
    }
    cv::Mat noise(size, CV_32F);
    cvrng.fill(noise, cv::RNG::NORMAL, 0, water.noise);
    f += noise;
    f.convertTo(img, CV_8U);
    return img;
  }

 private:
  CameraModel cam_;
  cv::Mat map_x_, map_y_;
};

}  // namespace triton::perception::testing
