#include "triton/sim/camera.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace triton::sim {

namespace {
constexpr double kNear = 0.02;  // near clipping plane, m
constexpr int kLow = 4;         // background is rendered at 1/kLow resolution
constexpr int kNoiseMargin = 64;
constexpr int kShift = 4;             // sub-pixel bits for polygon filling
constexpr double kLightScale = 4096;  // light factor 1 = 4096 in the 16-bit light map (max 16)
constexpr int kBeamLut = 1024;        // beam profile table, uniform in sqrt((1 - cos) / 2)
constexpr double kRangeLutStep = 0.005, kRangeLutMax = 40;  // lamp range table, m
constexpr double kMinBlurPx = 0.5;                          // motion blur below this is not drawn

// SplitMix64 of the camera's seed mixed with a constant per effect: each effect has its own
// generator, so turning one on does not change the random numbers of any other.
uint64_t effect_seed(uint64_t seed, uint64_t k) {
  uint64_t z = seed ^ (0xd1b54a32d192ed03ULL * (k + 1));
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::vector<Vec3> clip_near(const std::vector<Vec3>& in) {
  std::vector<Vec3> out;
  const std::size_t n = in.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& a = in[i];
    const Vec3& b = in[(i + 1) % n];
    const bool ia = a.z() >= kNear, ib = b.z() >= kNear;
    if (ia) {
      out.push_back(a);
    }
    if (ia != ib) {
      const double s = (kNear - a.z()) / (b.z() - a.z());
      out.push_back(a + s * (b - a));
    }
  }
  return out;
}

// Does the convex polygon uv contain the rectangle r (all four corners)?
bool covers(const std::vector<cv::Point2d>& uv, const cv::Rect& r) {
  if (uv.size() < 3) {
    return false;
  }
  const cv::Point2d corners[4] = {{r.x - 1.0, r.y - 1.0},
                                  {r.x + r.width + 1.0, r.y - 1.0},
                                  {r.x + r.width + 1.0, r.y + r.height + 1.0},
                                  {r.x - 1.0, r.y + r.height + 1.0}};
  for (const auto& c : corners) {
    int sign = 0;
    for (std::size_t i = 0; i < uv.size(); ++i) {
      const cv::Point2d a = uv[i], b = uv[(i + 1) % uv.size()];
      const double cr = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      const int sg = cr > 0 ? 1 : (cr < 0 ? -1 : 0);
      if (sg != 0 && sign != 0 && sg != sign) {
        return false;
      }
      sign = sg != 0 ? sg : sign;
    }
  }
  return true;
}

cv::Mat read_mat(const cv::FileStorage& fs, const std::string& key, const std::string& path) {
  cv::Mat m;
  fs[key] >> m;
  if (m.empty()) {
    throw std::runtime_error(path + ": missing key '" + key + "'");
  }
  m.convertTo(m, CV_64F);
  return m;
}

CameraModel camera_from(const cv::Mat& K, const cv::Mat& D, int w, int h, const std::string& path,
                        const std::string& key) {
  if (K.rows != 3 || K.cols != 3) {
    throw std::runtime_error(path + ": '" + key + "' must be 3x3");
  }
  if (D.total() != 5 && D.total() != 4) {
    throw std::runtime_error(path + ": distortion for '" + key + "' must have 4 or 5 values");
  }
  if (w <= 0 || h <= 0) {
    throw std::runtime_error(path + ": image_width / image_height must be > 0");
  }
  CameraModel c;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      c.K(r, k) = K.at<double>(r, k);
    }
  }
  for (int i = 0; i < static_cast<int>(D.total()); ++i) {
    c.D[i] = D.at<double>(i);
  }
  c.size = cv::Size(w, h);
  return c;
}
}  // namespace

bool CameraModel::project(const Vec3& p, cv::Point2d* uv, bool distort) const {
  if (p.z() <= 1e-9) {
    return false;
  }
  double x = p.x() / p.z(), y = p.y() / p.z();
  if (distort) {
    const double r2 = x * x + y * y;
    const double rad = 1 + D[0] * r2 + D[1] * r2 * r2 + D[4] * r2 * r2 * r2;
    const double xd = x * rad + 2 * D[2] * x * y + D[3] * (r2 + 2 * x * x);
    const double yd = y * rad + D[2] * (r2 + 2 * y * y) + 2 * D[3] * x * y;
    x = xd;
    y = yd;
  }
  uv->x = K(0, 0) * x + K(0, 1) * y + K(0, 2);
  uv->y = K(1, 1) * y + K(1, 2);
  return true;
}

CameraModel read_camera_yaml(const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::READ);
  if (!fs.isOpened()) {
    throw std::runtime_error(path + ": cannot open camera calibration");
  }
  return camera_from(read_mat(fs, "camera_matrix", path),
                     read_mat(fs, "distortion_coefficients", path),
                     static_cast<int>(fs["image_width"]), static_cast<int>(fs["image_height"]),
                     path, "camera_matrix");
}

StereoModel read_stereo_yaml(const std::string& path) {
  cv::FileStorage fs(path, cv::FileStorage::READ);
  if (!fs.isOpened()) {
    throw std::runtime_error(path + ": cannot open stereo calibration");
  }
  const int w = static_cast<int>(fs["image_width"]), h = static_cast<int>(fs["image_height"]);
  StereoModel s;
  s.left = camera_from(read_mat(fs, "K1", path), read_mat(fs, "D1", path), w, h, path, "K1");
  s.right = camera_from(read_mat(fs, "K2", path), read_mat(fs, "D2", path), w, h, path, "K2");
  const cv::Mat R = read_mat(fs, "R", path), T = read_mat(fs, "T", path);
  if (R.rows != 3 || R.cols != 3 || T.total() != 3) {
    throw std::runtime_error(path + ": R must be 3x3 and T 3x1");
  }
  // OpenCV stereo convention: p_r = R p_l + T, so T_r_l = [R | T].
  Pose T_r_l = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      T_r_l.linear()(r, k) = R.at<double>(r, k);
    }
    T_r_l.translation()[r] = T.at<double>(r);
  }
  s.T_l_r = T_r_l.inverse();
  return s;
}

std::shared_ptr<Texture> Texture::make(const cv::Mat& bgr) {
  auto t = std::make_shared<Texture>();
  t->levels.push_back(bgr.clone());
  while (t->levels.back().cols > 16 && t->levels.back().rows > 16) {
    // Exact halving by 2x2 area averaging keeps pixel centres where the
    // homography expects them (pyrDown would shift them by a quarter pixel).
    cv::Mat d;
    const cv::Mat& b = t->levels.back();
    cv::resize(b(cv::Rect(0, 0, b.cols & ~1, b.rows & ~1)), d, cv::Size(b.cols / 2, b.rows / 2), 0,
               0, cv::INTER_AREA);
    t->levels.push_back(d);
  }
  return t;
}

Renderer::Renderer(const CameraModel& cam, const RenderStyle& style, uint64_t seed)
    : cam_(cam),
      style_(style),
      rng_(seed),
      drop_rng_(effect_seed(seed, 1)),
      gain_rng_(effect_seed(seed, 2)),
      snow_rng_(effect_seed(seed, 3)) {
  const cv::Size sz = cam.size;
  // Distortion: for every output (distorted) pixel, the ideal pinhole pixel.
  std::vector<cv::Point2f> px;
  px.reserve(static_cast<std::size_t>(sz.area()));
  for (int v = 0; v < sz.height; ++v) {
    for (int u = 0; u < sz.width; ++u) {
      px.emplace_back(static_cast<float>(u), static_cast<float>(v));
    }
  }
  std::vector<cv::Point2f> ideal;
  cv::undistortPoints(px, ideal, cv::Mat(cam.K), cv::Mat(cam.D), cv::noArray(), cv::Mat(cam.K),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-6));
  // The ideal canvas must contain every ideal point a distorted pixel looks at.
  double x0 = 0, y0 = 0, x1 = sz.width - 1, y1 = sz.height - 1;
  for (const auto& p : ideal) {
    x0 = std::min(x0, static_cast<double>(p.x));
    y0 = std::min(y0, static_cast<double>(p.y));
    x1 = std::max(x1, static_cast<double>(p.x));
    y1 = std::max(y1, static_cast<double>(p.y));
  }
  const bool lens = cv::norm(cam.D) > 0;
  canvas_off_ =
      lens ? cv::Point(static_cast<int>(std::ceil(-x0)) + 2, static_cast<int>(std::ceil(-y0)) + 2)
           : cv::Point(0, 0);
  ideal_cam_ = cam;
  ideal_cam_.D = cv::Vec<double, 5>::all(0);
  ideal_cam_.K(0, 2) += canvas_off_.x;
  ideal_cam_.K(1, 2) += canvas_off_.y;
  ideal_cam_.size = lens ? cv::Size(static_cast<int>(std::ceil(x1)) + canvas_off_.x + 3,
                                    static_cast<int>(std::ceil(y1)) + canvas_off_.y + 3)
                         : sz;
  cv::Mat mx(sz, CV_32F), my(sz, CV_32F);
  for (int v = 0; v < sz.height; ++v) {
    for (int u = 0; u < sz.width; ++u) {
      const auto& p = ideal[static_cast<std::size_t>(v * sz.width + u)];
      mx.at<float>(v, u) = p.x + static_cast<float>(canvas_off_.x);
      my.at<float>(v, u) = p.y + static_cast<float>(canvas_off_.y);
    }
  }
  cv::convertMaps(mx, my, map1_, map2_, CV_16SC2);
  // Noise bank: one large Gaussian field, cropped at a random offset per frame.
  cv::RNG cvrng(seed ^ 0x9e3779b97f4a7c15ULL);
  cv::Mat n(sz.height + kNoiseMargin, sz.width + kNoiseMargin, CV_16SC3);
  cvrng.fill(n, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(style.noise_sigma_dn));
  cv::Mat pos = cv::max(n, 0), neg = cv::max(-n, 0);
  pos.convertTo(noise_pos_, CV_8U);
  neg.convertTo(noise_neg_, CV_8U);
  // Sun caustics: a periodic low-resolution pattern.
  const int lw = sz.width / kLow, lh = sz.height / kLow;
  glare_.create(2 * lh, 2 * lw, CV_32F);
  for (int v = 0; v < glare_.rows; ++v) {
    for (int u = 0; u < glare_.cols; ++u) {
      const double a = std::sin(u * 0.21 + 0.7 * std::sin(v * 0.13)) *
                       std::sin(v * 0.17 + 0.9 * std::sin(u * 0.11));
      glare_.at<float>(v, u) = static_cast<float>(std::pow(std::abs(a), 3.0));
    }
  }
  const cv::Matx33d Ki = ideal_cam_.K.inv();
  const int cw = (ideal_cam_.size.width + kLow - 1) / kLow,
            ch = (ideal_cam_.size.height + kLow - 1) / kLow;
  for (int v = 0; v < ch; ++v) {
    for (int u = 0; u < cw; ++u) {
      const cv::Vec3d d =
          Ki * cv::Vec3d(u * kLow + 0.5 * (kLow - 1), v * kLow + 0.5 * (kLow - 1), 1);
      low_rays_.push_back(d);
    }
  }
  // The same grid seen through the lens: background rendered directly distorted.
  std::vector<cv::Point2f> lp, li;
  for (int v = 0; v < lh; ++v) {
    for (int u = 0; u < lw; ++u) {
      lp.emplace_back(static_cast<float>(u * kLow + 0.5 * (kLow - 1)),
                      static_cast<float>(v * kLow + 0.5 * (kLow - 1)));
    }
  }
  cv::undistortPoints(lp, li, cv::Mat(cam.K), cv::Mat(cam.D), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-6));
  for (const auto& p : li) {
    low_rays_distorted_.emplace_back(p.x, p.y, 1.0);
  }
  low_ideal_.create(ch, cw, CV_8UC3);
  low_dist_.create(lh, lw, CV_8UC3);
}

cv::Rect Renderer::distorted_box(const cv::Rect& b) const {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (int k = 0; k <= 8; ++k) {
    const double f = k / 8.0;
    const cv::Point2d pts[4] = {{b.x + f * b.width, static_cast<double>(b.y)},
                                {b.x + f * b.width, static_cast<double>(b.y + b.height)},
                                {static_cast<double>(b.x), b.y + f * b.height},
                                {static_cast<double>(b.x + b.width), b.y + f * b.height}};
    for (const auto& p : pts) {
      cv::Point2d d;
      cam_.project(Vec3((p.x - ideal_cam_.K(0, 2)) / ideal_cam_.K(0, 0),
                        (p.y - ideal_cam_.K(1, 2)) / ideal_cam_.K(1, 1), 1),
                   &d, true);
      x0 = std::min(x0, d.x);
      y0 = std::min(y0, d.y);
      x1 = std::max(x1, d.x);
      y1 = std::max(y1, d.y);
    }
  }
  const cv::Rect r(
      cv::Point(static_cast<int>(std::floor(x0)) - 3, static_cast<int>(std::floor(y0)) - 3),
      cv::Point(static_cast<int>(std::ceil(x1)) + 4, static_cast<int>(std::ceil(y1)) + 4));
  return r & cv::Rect(0, 0, cam_.size.width, cam_.size.height);
}

cv::Scalar Renderer::attenuate(const cv::Scalar& c, double range_m) const {
  const double t = std::exp(-style_.attenuation_per_m * range_m);
  cv::Scalar o;
  for (int k = 0; k < 3; ++k) {
    o[k] = c[k] * t + style_.backscatter_bgr[k] * (1 - t);
  }
  return o;
}

namespace {
// The first hit of the ray o + t d with the seabed, the surface or the tank walls.
struct BackgroundHit {
  double t = 1e9;         // ray parameter (1e9: none; may be <= 0 behind the origin)
  int what = 0;           // 0 water, 1 seabed, 2 wall, 3 surface
  double wall_coord = 0;  // along the wall, m (what == 2)
};

BackgroundHit cast_background(const Environment& env, const Vec3& o, const Vec3& d) {
  BackgroundHit h;
  if (d.z() > 1e-9) {
    h.t = (env.seabed_depth_m - o.z()) / d.z();
    h.what = 1;
  } else if (d.z() < -1e-9) {
    h.t = (env.surface_z_m - o.z()) / d.z();
    h.what = 3;
  }
  if (env.tank_length_m > 0) {
    for (int k = 0; k < 2; ++k) {
      const double half = 0.5 * (k == 0 ? env.tank_length_m : env.tank_width_m);
      if (std::abs(d[k]) > 1e-9) {
        const double tw = ((d[k] > 0 ? half : -half) - o[k]) / d[k];
        if (tw > 0 && tw < h.t) {
          h.t = tw;
          h.what = 2;
          h.wall_coord = o[1 - k] + tw * d[1 - k];
        }
      }
    }
  }
  return h;
}
}  // namespace

void Renderer::background(const Environment& env, const Pose& T_w_c,
                          const std::vector<cv::Vec3d>& rays, cv::Mat* low,
                          const cv::Size& out_size, cv::Mat* out) {
  cv::Mat& lo = *low;
  const Mat3 R = T_w_c.linear();
  const Vec3 o = T_w_c.translation();
  const double c = style_.attenuation_per_m;
  const cv::Mat* sea =
      env.seabed ? &env.seabed->levels[std::min<std::size_t>(2, env.seabed->levels.size() - 1)]
                 : nullptr;
  const double tex_scale = sea ? sea->cols / env.seabed_tile_m : 0;
  const bool lamps = lit();
  const std::vector<float>* beam = &rays == &low_rays_ ? &beam_ideal_ : &beam_distorted_;
  for (int v = 0; v < lo.rows; ++v) {
    auto* row = lo.ptr<cv::Vec3b>(v);
    for (int u = 0; u < lo.cols; ++u) {
      const cv::Vec3d& dc = rays[static_cast<std::size_t>(v * lo.cols + u)];
      const Vec3 d = R * Vec3(dc[0], dc[1], dc[2]);
      const double len = d.norm();
      const BackgroundHit hit = cast_background(env, o, d);
      const double t = hit.t, wall_coord = hit.wall_coord;
      const int what = hit.what;
      cv::Vec3d col(style_.backscatter_bgr[0], style_.backscatter_bgr[1],
                    style_.backscatter_bgr[2]);
      if (lamps) {
        col *= style_.lamp_ambient;  // the veiling light is ambient light scattered
      }
      if (t > 0 && t < 1e8) {
        const Vec3 p = o + t * d;
        cv::Vec3d src;
        if (what == 1 && sea) {
          int x = static_cast<int>(std::floor(p.x() * tex_scale)) % sea->cols;
          int y = static_cast<int>(std::floor(p.y() * tex_scale)) % sea->rows;
          x = x < 0 ? x + sea->cols : x;
          y = y < 0 ? y + sea->rows : y;
          const cv::Vec3b s = sea->at<cv::Vec3b>(y, x);
          src = cv::Vec3d(s[0], s[1], s[2]);
        } else if (what == 2) {
          const bool grout =
              std::fmod(std::abs(wall_coord), 0.5) < 0.04 || std::fmod(std::abs(p.z()), 0.5) < 0.04;
          const double g = grout ? 0.6 : 1.0;
          src = cv::Vec3d(env.wall_bgr[0] * g, env.wall_bgr[1] * g, env.wall_bgr[2] * g);
        } else {
          src = col * 1.8;  // the lit surface seen from below
        }
        if (lamps && what != 3) {
          // The seabed and walls, metres away: the lamps as if at the camera (precomputed
          // beam map per cell, range from the camera).
          const auto k =
              std::min(range_lut_.size() - 1, static_cast<std::size_t>(t * len / kRangeLutStep));
          src *= style_.lamp_ambient + (*beam)[static_cast<std::size_t>(v * lo.cols + u)] *
                                           static_cast<double>(range_lut_[k]);
        }
        const double tr = std::exp(-c * t * len);
        col = src * tr + col * (1 - tr);
      }
      row[u] = cv::Vec3b(cv::saturate_cast<uchar>(col[0]), cv::saturate_cast<uchar>(col[1]),
                         cv::saturate_cast<uchar>(col[2]));
    }
  }
  cv::resize(lo, *out, out_size, 0, 0, cv::INTER_LINEAR);
}

cv::Rect Renderer::draw(const Primitive& pr, const Pose& T_c_w, cv::Mat* img) {
  std::vector<Vec3> pc;
  pc.reserve(pr.p_w.size());
  for (const auto& p : pr.p_w) {
    pc.push_back(T_c_w * p);
  }
  const cv::Rect full(0, 0, img->cols, img->rows);
  if (pr.kind == Primitive::kCylinder) {
    Vec3 a = pc[0], b = pc[1];
    if (a.z() < kNear && b.z() < kNear) {
      return {};
    }
    if (a.z() < kNear) {
      a = a + (kNear - a.z()) / (b.z() - a.z()) * (b - a);
    } else if (b.z() < kNear) {
      b = b + (kNear - b.z()) / (a.z() - b.z()) * (a - b);
    }
    cv::Point2d ua, ub;
    ideal_cam_.project(a, &ua, false);
    ideal_cam_.project(b, &ub, false);
    // Silhouette: a quad whose half-width follows the depth at each end
    // (perspective), with round caps when they are small.
    const double f = ideal_cam_.K(0, 0);
    const double ha = std::min(300.0, pr.radius_m * f / a.z()),
                 hb = std::min(300.0, pr.radius_m * f / b.z());
    cv::Point2d dir = ub - ua;
    const double len = std::hypot(dir.x, dir.y);
    const cv::Point2d n = len > 1e-9 ? cv::Point2d(-dir.y / len, dir.x / len) : cv::Point2d(0, 1);
    const cv::Scalar col = attenuate(pr.bgr, (0.5 * (a + b)).norm());
    const double s = 1 << kShift;
    auto P = [&](const cv::Point2d& p) {
      return cv::Point(static_cast<int>(std::lround(std::clamp(p.x, -1e5, 1e5) * s)),
                       static_cast<int>(std::lround(std::clamp(p.y, -1e5, 1e5) * s)));
    };
    const std::vector<cv::Point> quad = {P(ua + n * ha), P(ub + n * hb), P(ub - n * hb),
                                         P(ua - n * ha)};
    cv::fillConvexPoly(*img, quad, col, cv::LINE_AA, kShift);
    if (mark_) {
      Plane pl;
      pl.planar = false;
      pl.d = 0.5 * (a.z() + b.z());
      mark({ua + n * ha, ub + n * hb, ub - n * hb, ua - n * ha}, pl);
    }
    for (const auto& [c, h] : {std::pair{ua, ha}, std::pair{ub, hb}}) {
      if (h < 60) {
        cv::circle(*img, P(c), static_cast<int>(std::lround(h * s)), col, cv::FILLED, cv::LINE_AA,
                   kShift);
      }
    }
    const double m = std::max(ha, hb) + 2;
    const cv::Point2d lo(std::clamp(std::min(ua.x, ub.x), -1e5, 1e5),
                         std::clamp(std::min(ua.y, ub.y), -1e5, 1e5));
    const cv::Point2d hi(std::clamp(std::max(ua.x, ub.x), -1e5, 1e5),
                         std::clamp(std::max(ua.y, ub.y), -1e5, 1e5));
    return cv::Rect(cv::Point(static_cast<int>(lo.x - m), static_cast<int>(lo.y - m)),
                    cv::Point(static_cast<int>(hi.x + m) + 1, static_cast<int>(hi.y + m) + 1)) &
           full;
  }
  const std::vector<Vec3> clipped = clip_near(pc);
  if (clipped.size() < 3) {
    return {};
  }
  std::vector<cv::Point2d> uv(clipped.size());
  Vec3 centroid = Vec3::Zero();
  for (std::size_t i = 0; i < clipped.size(); ++i) {
    ideal_cam_.project(clipped[i], &uv[i], false);
    centroid += clipped[i];
  }
  centroid /= static_cast<double>(clipped.size());
  double area = 0;
  for (std::size_t i = 0; i < uv.size(); ++i) {
    const auto& p = uv[i];
    const auto& q = uv[(i + 1) % uv.size()];
    area += p.x * q.y - q.x * p.y;
  }
  if (!pr.two_sided && area <= 0) {
    return {};  // back face
  }
  // Bounding box, guarded against huge coordinates near the clipping plane.
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (auto& p : uv) {
    p.x = std::clamp(p.x, -1e5, 1e5);
    p.y = std::clamp(p.y, -1e5, 1e5);
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  const cv::Rect roi =
      cv::Rect(
          cv::Point(static_cast<int>(std::floor(x0)) - 1, static_cast<int>(std::floor(y0)) - 1),
          cv::Point(static_cast<int>(std::ceil(x1)) + 2, static_cast<int>(std::ceil(y1)) + 2)) &
      full;
  if (roi.empty()) {
    return {};
  }
  const double s = 1 << kShift;
  std::vector<cv::Point> ip(uv.size());
  for (std::size_t i = 0; i < uv.size(); ++i) {
    ip[i] = cv::Point(static_cast<int>(std::lround((uv[i].x - roi.x) * s)),
                      static_cast<int>(std::lround((uv[i].y - roi.y) * s)));
  }
  const double range = centroid.norm();
  if (mark_) {
    // The polygon's plane in C (Newell's normal of the clipped polygon).
    Vec3 nrm = Vec3::Zero();
    for (std::size_t i = 0; i < clipped.size(); ++i) {
      const Vec3& p = clipped[i];
      const Vec3& q = clipped[(i + 1) % clipped.size()];
      nrm += Vec3((p.y() - q.y()) * (p.z() + q.z()), (p.z() - q.z()) * (p.x() + q.x()),
                  (p.x() - q.x()) * (p.y() + q.y()));
    }
    Plane pl;
    if (nrm.norm() > 1e-12) {
      pl.n_c = nrm.normalized();
      pl.d = pl.n_c.dot(centroid);
    } else {
      pl.planar = false;
      pl.d = centroid.z();
    }
    mark(uv, pl);
  }
  cv::Mat dst = (*img)(roi);
  if (pr.kind == Primitive::kPolygon || !pr.tex) {
    cv::fillConvexPoly(dst, ip, attenuate(pr.bgr, range), cv::LINE_AA, kShift);
    return roi;
  }
  // Textured quad: exact plane homography, texture level by projected size.
  const Vec3 e1 = pc[1] - pc[0], e2 = pc[3] - pc[0];
  const double proj_w = std::max(x1 - x0, y1 - y0);
  std::size_t level = 0;
  while (level + 1 < pr.tex->levels.size() &&
         std::max(pr.tex->levels[level + 1].cols, pr.tex->levels[level + 1].rows) >= proj_w) {
    ++level;
  }
  const cv::Mat& tex = pr.tex->levels[level];
  // Level L pixel x covers level-0 pixels [x 2^L, (x + 1) 2^L): map through level-0 extents.
  const double sc = static_cast<double>(1 << level);
  const double tw = pr.tex->levels[0].cols / sc, th = pr.tex->levels[0].rows / sc;
  const cv::Matx33d M(e1.x(), e2.x(), pc[0].x(), e1.y(), e2.y(), pc[0].y(), e1.z(), e2.z(),
                      pc[0].z());
  const cv::Matx33d S(1 / tw, 0, 0.5 / tw, 0, 1 / th, 0.5 / th, 0, 0, 1);
  const cv::Matx33d Tr(1, 0, -roi.x, 0, 1, -roi.y, 0, 0, 1);
  const cv::Matx33d H = Tr * ideal_cam_.K * M * S;
  const double t = std::exp(-style_.attenuation_per_m * range);
  if (covers(uv, roi)) {
    // The quad covers its whole box: warp straight into the image, no mask.
    cv::warpPerspective(tex, dst, cv::Mat(H), roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    dst.convertTo(dst, -1, t, 0);
    cv::add(dst, style_.backscatter_bgr * (1 - t), dst);
    return roi;
  }
  cv::warpPerspective(tex, tmp_, cv::Mat(H), roi.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  tmp_.convertTo(tmp_, -1, t, 0);
  cv::add(tmp_, style_.backscatter_bgr * (1 - t), tmp_);
  cv::Mat mask = cv::Mat::zeros(roi.size(), CV_8U);
  cv::fillConvexPoly(mask, ip, cv::Scalar(255), cv::LINE_8, kShift);
  tmp_.copyTo(dst, mask);
  return roi;
}

bool Renderer::covers_frame(const Primitive& pr, const Pose& T_c_w) const {
  if (pr.kind == Primitive::kCylinder || pr.p_w.size() < 3) {
    return false;
  }
  std::vector<cv::Point2d> uv(pr.p_w.size());
  for (std::size_t i = 0; i < pr.p_w.size(); ++i) {
    const Vec3 p = T_c_w * pr.p_w[i];
    if (p.z() < kNear) {
      return false;
    }
    ideal_cam_.project(p, &uv[i], false);
  }
  return covers(uv, cv::Rect(0, 0, ideal_cam_.size.width, ideal_cam_.size.height));
}

namespace {
// FNV-1a over the bytes of a value.
template <class T>
void mix(uint64_t* h, const T& v) {
  const auto* p = reinterpret_cast<const unsigned char*>(&v);
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    *h = (*h ^ p[i]) * 1099511628211ULL;
  }
}

uint64_t signature(const std::vector<Primitive>& scene, const Environment& env, const Pose& T_w_c) {
  uint64_t h = 1469598103934665603ULL;
  for (int i = 0; i < 16; ++i) {
    mix(&h, T_w_c.matrix().data()[i]);
  }
  mix(&h, env.seabed_depth_m);
  mix(&h, env.seabed.get());
  for (const auto& p : scene) {
    mix(&h, static_cast<int>(p.kind));
    mix(&h, p.group);
    mix(&h, p.radius_m);
    mix(&h, p.tex.get());
    for (int k = 0; k < 4; ++k) {
      mix(&h, p.bgr[k]);
    }
    for (const auto& q : p.p_w) {
      mix(&h, q.x());
      mix(&h, q.y());
      mix(&h, q.z());
    }
  }
  return h;
}
}  // namespace

cv::Mat Renderer::render(const std::vector<Primitive>& scene, const Environment& env,
                         const Pose& T_w_c, double t_s, const CameraMotion& motion) {
  // An unchanged scene from an unchanged pose (e.g. docked, arm still) gives
  // the same optical image: reuse it; glare and sensor noise stay per frame.
  // Motion blur, marine snow, gain and flicker are per frame too, on top of it.
  prepare_effects();
  const uint64_t sig = signature(scene, env, T_w_c);
  if (sig != cached_sig_ || cached_.empty()) {
    cached_ = optical(scene, env, T_w_c);
    cached_sig_ = sig;
    cached_inv_depth_ = scene_inv_depth_;
    if (style_.auto_exposure) {
      // Metered as the sensor sees it, vignetting included.
      const double n = static_cast<double>(cached_.total() * cached_.channels());
      if (style_.vignetting > 0) {
        cached_mean_dn_ = cached_.dot(vignette_) / (255.0 * n);
      } else {
        const cv::Scalar m = cv::mean(cached_);
        cached_mean_dn_ = (m[0] + m[1] + m[2]) / 3.0;
      }
    }
  }
  cv::Mat out = cached_.clone();
  last_blur_px_ = 0;
  if (style_.exposure_time_s > 0) {
    motion_blur(&out, motion);
  }
  if (style_.snow_density_per_m3 > 0) {
    marine_snow(&out, T_w_c, t_s, motion);
  }
  sensor_effects(&out, T_w_c, t_s);
  return out;
}

cv::Mat Renderer::optical(const std::vector<Primitive>& scene, const Environment& env,
                          const Pose& T_w_c) {
  const Pose T_c_w = T_w_c.inverse();
  // Painter's order: by group, then far to near.
  std::vector<std::pair<std::pair<int, double>, const Primitive*>> order;
  order.reserve(scene.size());
  for (const auto& p : scene) {
    Vec3 c = Vec3::Zero();
    for (const auto& q : p.p_w) {
      c += q;
    }
    c /= static_cast<double>(std::max<std::size_t>(1, p.p_w.size()));
    order.push_back({{p.group, -(T_c_w * c).norm()}, &p});
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  // Occlusion culling: nothing before the last primitive that covers the whole
  // frame can be seen (e.g. the docking face right in front of the camera).
  std::size_t first = 0;
  for (std::size_t i = order.size(); i-- > 0;) {
    if (covers_frame(*order[i].second, T_c_w)) {
      first = i;
      break;
    }
  }
  mark_ = lit() || style_.exposure_time_s > 0;
  if (mark_) {
    ids_low_.create(low_ideal_.size(), CV_16U);
    ids_low_.setTo(0);
    planes_.clear();
  }
  if (first == 0 && !(order.size() > 0 && covers_frame(*order[0].second, T_c_w))) {
    background(env, T_w_c, low_rays_, &low_ideal_, ideal_cam_.size, &ideal_);
  } else {
    ideal_.create(ideal_cam_.size, CV_8UC3);
  }
  cv::Rect box;
  for (std::size_t i = first; i < order.size(); ++i) {
    const auto& o = order[i];
    const cv::Rect r = draw(*o.second, T_c_w, &ideal_);
    box = box.empty() ? r : (r.empty() ? box : (box | r));
  }
  if (mark_) {
    light_objects(box, env, T_w_c);
    mark_ = false;
  }
  // Optics blur where there is detail (the background is already smooth).
  const cv::Rect full(0, 0, ideal_.cols, ideal_.rows);
  const int k = 2 * static_cast<int>(std::ceil(style_.blur_sigma_px)) + 1;
  if (style_.blur_sigma_px > 0.05 && !box.empty()) {
    const cv::Rect b = cv::Rect(box.x - k, box.y - k, box.width + 2 * k, box.height + 2 * k) & full;
    cv::Mat roi = ideal_(b);
    cv::GaussianBlur(roi, roi, cv::Size(k, k), style_.blur_sigma_px);
  }
  cv::Mat out;
  if (style_.distort && cv::norm(cam_.D) > 0) {
    // Lens distortion: background straight through the lens model, the
    // objects' region remapped from the ideal image.
    const cv::Rect d =
        box.empty()
            ? cv::Rect()
            : distorted_box(cv::Rect(box.x - k, box.y - k, box.width + 2 * k, box.height + 2 * k) &
                            full);
    if (d == cv::Rect(0, 0, cam_.size.width, cam_.size.height)) {
      cv::remap(ideal_, out, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    } else {
      background(env, T_w_c, low_rays_distorted_, &low_dist_, cam_.size, &out);
      if (!d.empty()) {
        cv::Mat dst = out(d);
        cv::remap(ideal_, dst, map1_(d), map2_(d), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      }
    }
  } else {
    out = ideal_(cv::Rect(canvas_off_, cam_.size)).clone();
  }
  return out;
}

void Renderer::sensor_effects(cv::Mat* img, const Pose& T_w_c, double t_s) {
  cv::Mat& out = *img;
  if (style_.glare_amplitude > 0) {
    const double depth = std::max(0.0, T_w_c.translation().z());
    const double a = style_.glare_amplitude * std::exp(-depth / style_.glare_depth_scale_m) *
                     (0.6 + 0.4 * std::sin(2 * M_PI * style_.glare_frequency_hz * t_s));
    const int ox = static_cast<int>(std::fmod(t_s * 7.0, glare_.cols / 2.0));
    const int oy = static_cast<int>(std::fmod(t_s * 5.0, glare_.rows / 2.0));
    cv::Mat g;
    glare_(cv::Rect(ox, oy, low_dist_.cols, low_dist_.rows)).convertTo(g, CV_8U, a);
    cv::Mat g3;
    cv::cvtColor(g, g3, cv::COLOR_GRAY2BGR);
    cv::resize(g3, g3, cam_.size, 0, 0, cv::INTER_LINEAR);
    cv::add(out, g3, out);
  }
  apply_gain(&out, t_s);
  if (style_.noise_sigma_dn > 0) {
    std::uniform_int_distribution<int> off(0, kNoiseMargin - 1);
    const cv::Rect r(off(rng_), off(rng_), out.cols, out.rows);
    cv::add(out, noise_pos_(r), out);
    cv::subtract(out, noise_neg_(r), out);
  }
}

namespace {
// Ray parameter t of the first hit of o + t d with the seabed, the tank walls or the surface
// (1e9: none), as background() casts it.
double background_hit(const Environment& env, const Vec3& o, const Vec3& d) {
  const double t = cast_background(env, o, d).t;
  return t > 0 ? t : 1e9;
}

bool same_lamps(const std::vector<Lamp>& a, const std::vector<Lamp>& b) {
  if (a.size() != b.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].p_c_m != b[i].p_c_m || a[i].dir_c != b[i].dir_c ||
        a[i].half_angle_rad != b[i].half_angle_rad || a[i].intensity_1m != b[i].intensity_1m) {
      return false;
    }
  }
  return true;
}
}  // namespace

void Renderer::prepare_effects() {
  if (lit() && (lut_c_ != style_.attenuation_per_m || !same_lamps(lut_lamps_, style_.lamps))) {
    // Beam profile exp(-ln 2 (angle / half-angle)^2) (half power at the half-angle), indexed by
    // sqrt((1 - cos angle) / 2) = sin(angle / 2), so that narrow beams are resolved.
    beam_lut_.assign(style_.lamps.size(), std::vector<float>(kBeamLut + 1));
    for (std::size_t i = 0; i < style_.lamps.size(); ++i) {
      const double h = style_.lamps[i].half_angle_rad;
      for (int k = 0; k <= kBeamLut; ++k) {
        const double ang = 2 * std::asin(static_cast<double>(k) / kBeamLut);
        beam_lut_[i][static_cast<std::size_t>(k)] =
            static_cast<float>(std::exp(-std::log(2.0) * (ang / h) * (ang / h)));
      }
    }
    // Range: inverse square times the water along the lamp path, 1 at 1 m [MG].
    const int n = static_cast<int>(kRangeLutMax / kRangeLutStep) + 1;
    range_lut_.resize(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      const double r = std::max(0.1, (k + 0.5) * kRangeLutStep);
      range_lut_[static_cast<std::size_t>(k)] =
          static_cast<float>(std::exp(-style_.attenuation_per_m * (r - 1)) / (r * r));
    }
    lut_lamps_ = style_.lamps;
    lut_c_ = style_.attenuation_per_m;
    lamps_f_.clear();
    for (const Lamp& l : style_.lamps) {
      LampF lf;
      for (int k = 0; k < 3; ++k) {
        lf.p[k] = static_cast<float>(l.p_c_m[k]);
        lf.a[k] = static_cast<float>(l.dir_c[k]);
      }
      lf.intensity = static_cast<float>(l.intensity_1m);
      lamps_f_.push_back(lf);
    }
    // The background's beam maps: sum of intensity x beam at the angle of each cell's ray
    // off each lamp's axis.
    for (auto [rays, map] :
         {std::pair{&low_rays_, &beam_ideal_}, std::pair{&low_rays_distorted_, &beam_distorted_}}) {
      map->assign(rays->size(), 0.0f);
      for (std::size_t c = 0; c < rays->size(); ++c) {
        const cv::Vec3d& r = (*rays)[c];
        const Vec3 u = Vec3(r[0], r[1], r[2]).normalized();
        for (std::size_t i = 0; i < style_.lamps.size(); ++i) {
          const double sh = std::sqrt(std::max(0.0, 0.5 * (1 - u.dot(style_.lamps[i].dir_c))));
          const int kb = std::min(kBeamLut, static_cast<int>(sh * kBeamLut + 0.5));
          (*map)[c] += static_cast<float>(style_.lamps[i].intensity_1m) *
                       beam_lut_[i][static_cast<std::size_t>(kb)];
        }
      }
    }
  }
  if (style_.vignetting > 0 && vignette_v_ != style_.vignetting) {
    // Natural vignetting, 1 - v (1 - cos^4 angle) at the ray of each output pixel.
    const cv::Size sz = cam_.size;
    std::vector<cv::Point2f> px, xy;
    px.reserve(static_cast<std::size_t>(sz.area()));
    for (int v = 0; v < sz.height; ++v) {
      for (int u = 0; u < sz.width; ++u) {
        px.emplace_back(static_cast<float>(u), static_cast<float>(v));
      }
    }
    if (style_.distort && cv::norm(cam_.D) > 0) {
      cv::undistortPoints(
          px, xy, cv::Mat(cam_.K), cv::Mat(cam_.D), cv::noArray(), cv::noArray(),
          cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 1e-6));
    } else {
      xy.resize(px.size());
      for (std::size_t i = 0; i < px.size(); ++i) {
        xy[i] = cv::Point2f(static_cast<float>((px[i].x - cam_.K(0, 2)) / cam_.K(0, 0)),
                            static_cast<float>((px[i].y - cam_.K(1, 2)) / cam_.K(1, 1)));
      }
    }
    cv::Mat g(sz, CV_8U);
    for (int v = 0; v < sz.height; ++v) {
      for (int u = 0; u < sz.width; ++u) {
        const auto& p = xy[static_cast<std::size_t>(v * sz.width + u)];
        const double c2 = 1.0 / (1.0 + p.x * p.x + p.y * p.y);  // cos^2
        g.at<uchar>(v, u) =
            cv::saturate_cast<uchar>(255.0 * (1 - style_.vignetting * (1 - c2 * c2)));
      }
    }
    cv::cvtColor(g, vignette_, cv::COLOR_GRAY2BGR);
    vignette_v_ = style_.vignetting;
  }
}

double Renderer::lamp_light(const Vec3& p_c) const {
  // Single precision and tables: called per low-resolution cell and per snow particle.
  float f = static_cast<float>(style_.lamp_ambient);
  const float x = static_cast<float>(p_c.x()), y = static_cast<float>(p_c.y()),
              z = static_cast<float>(p_c.z());
  const int nr = static_cast<int>(range_lut_.size());
  const float inv_step = static_cast<float>(1 / kRangeLutStep);
  for (std::size_t i = 0; i < lamps_f_.size(); ++i) {
    const LampF& l = lamps_f_[i];
    const float dx = x - l.p[0], dy = y - l.p[1], dz = z - l.p[2];
    const float r2 = dx * dx + dy * dy + dz * dz;
    if (r2 < 1e-12f) {
      continue;
    }
    const float r = std::sqrt(r2);
    const float cs = (dx * l.a[0] + dy * l.a[1] + dz * l.a[2]) / r;
    const float s = std::sqrt(std::max(0.0f, 0.5f * (1 - cs)));
    const int kb = std::min(kBeamLut, static_cast<int>(s * kBeamLut + 0.5f));
    const int kr = std::min(nr - 1, static_cast<int>(r * inv_step));
    f += l.intensity * beam_lut_[i][static_cast<std::size_t>(kb)] *
         range_lut_[static_cast<std::size_t>(kr)];
  }
  return f;
}

void Renderer::mark(const std::vector<cv::Point2d>& uv, const Plane& plane) {
  if (planes_.size() >= 65535) {
    return;
  }
  planes_.push_back(plane);
  const double s = (1 << kShift) / static_cast<double>(kLow), o = 0.5 * (kLow - 1);
  std::vector<cv::Point> lp(uv.size());
  for (std::size_t i = 0; i < uv.size(); ++i) {
    lp[i] = cv::Point(static_cast<int>(std::lround((std::clamp(uv[i].x, -1e5, 1e5) - o) * s)),
                      static_cast<int>(std::lround((std::clamp(uv[i].y, -1e5, 1e5) - o) * s)));
  }
  cv::fillConvexPoly(ids_low_, lp, cv::Scalar(static_cast<double>(planes_.size())), cv::LINE_8,
                     kShift);
}

void Renderer::light_objects(const cv::Rect& box, const Environment& env, const Pose& T_w_c) {
  const bool lamps = lit(), depth = style_.exposure_time_s > 0;
  const int cw = ids_low_.cols, ch = ids_low_.rows;
  // Scene depth for motion blur: mean inverse depth over the central quarter of the view.
  const int u0 = cw / 4, u1 = cw - cw / 4, v0 = ch / 4, v1 = ch - ch / 4;
  const Mat3 R = T_w_c.linear();
  const Vec3 o = T_w_c.translation();
  double inv_sum = 0;
  int inv_n = 0;
  if (lamps) {
    light_low_.create(ch, cw, CV_16U);
  }
  for (int v = 0; v < ch; ++v) {
    const auto* id = ids_low_.ptr<uint16_t>(v);
    auto* li = lamps ? light_low_.ptr<uint16_t>(v) : nullptr;
    const bool central_row = v >= v0 && v < v1;
    for (int u = 0; u < cw; ++u) {
      const bool central = depth && central_row && u >= u0 && u < u1;
      if (id[u] == 0 && !central) {
        if (li) {
          li[u] = static_cast<uint16_t>(kLightScale);  // background: lit in background()
        }
        continue;
      }
      const cv::Vec3d& rc = low_rays_[static_cast<std::size_t>(v * cw + u)];
      const Vec3 ray(rc[0], rc[1], rc[2]);  // z = 1: ray parameter = depth
      double z = -1;
      if (id[u] > 0) {
        const Plane& pl = planes_[id[u] - 1];
        if (!pl.planar) {
          z = pl.d;
        } else {
          const double den = pl.n_c.dot(ray);
          z = std::abs(den) > 1e-9 ? pl.d / den : -1;
        }
        if (li) {
          li[u] = z > 0 ? cv::saturate_cast<uint16_t>(kLightScale * lamp_light(z * ray))
                        : static_cast<uint16_t>(kLightScale);
        }
      } else if (li) {
        li[u] = static_cast<uint16_t>(kLightScale);
      }
      if (central) {
        if (id[u] == 0) {
          z = background_hit(env, o, R * ray);
        }
        inv_sum += z > 0 && z < 1e8 ? 1.0 / z : 0.0;
        ++inv_n;
      }
    }
  }
  scene_inv_depth_ = inv_n > 0 ? inv_sum / inv_n : 0;
  if (lamps && !box.empty()) {
    // One light factor per low-resolution cell, upscaled (cell centres where the background's
    // are) and applied over the objects' box, in 1/4096 steps (8-bit steps would band).
    // Only the cells over the box (and one more each side, so that the box's pixels are
    // interpolated as in the whole map).
    const int c0 = std::max(0, box.x / kLow - 1), r0 = std::max(0, box.y / kLow - 1);
    const int c1 = std::min(cw, (box.x + box.width) / kLow + 2),
              r1 = std::min(ch, (box.y + box.height) / kLow + 2);
    cv::resize(light_low_(cv::Rect(c0, r0, c1 - c0, r1 - r0)), light_full_,
               cv::Size((c1 - c0) * kLow, (r1 - r0) * kLow), 0, 0, cv::INTER_LINEAR);
    // Per row: the factor repeated for the three channels, then blocks of 16 bytes of fixed
    // length (which the compiler vectorises) and the rest.
    const int n = 3 * box.width;
    light_row_.resize(static_cast<std::size_t>(n));
    uint16_t* l3 = light_row_.data();
    for (int y = box.y; y < box.y + box.height; ++y) {
      uchar* p = ideal_.ptr<uchar>(y) + 3 * box.x;
      const uint16_t* l = light_full_.ptr<uint16_t>(y - r0 * kLow) + (box.x - c0 * kLow);
      for (int x = 0; x < box.width; ++x) {
        l3[3 * x] = l3[3 * x + 1] = l3[3 * x + 2] = l[x];
      }
      int i = 0;
      for (; i + 16 <= n; i += 16) {
        uchar in[16], out[16];
        uint16_t lm[16];
        std::memcpy(in, p + i, sizeof(in));
        std::memcpy(lm, l3 + i, sizeof(lm));
        for (int k = 0; k < 16; ++k) {
          const uint32_t q = (static_cast<uint32_t>(in[k]) * lm[k] + 2048u) >> 12;
          out[k] = static_cast<uchar>(q > 255u ? 255u : q);
        }
        std::memcpy(p + i, out, sizeof(out));
      }
      for (; i < n; ++i) {
        const uint32_t q = (static_cast<uint32_t>(p[i]) * l3[i] + 2048u) >> 12;
        p[i] = static_cast<uchar>(q > 255u ? 255u : q);
      }
    }
  }
}

void Renderer::motion_blur(cv::Mat* img, const CameraMotion& m) {
  // Image motion at the centre during the exposure: a static point at depth Z moves in C as
  // -v - w x p, i.e. du = -f (v_x / Z + w_y) t, dv = f (w_x - v_y / Z) t.
  const double t = style_.exposure_time_s, iz = cached_inv_depth_;
  double bu = -t * cam_.K(0, 0) * (m.v_c_mps.x() * iz + m.w_c_radps.y());
  double bv = t * cam_.K(1, 1) * (m.w_c_radps.x() - m.v_c_mps.y() * iz);
  const double len = std::hypot(bu, bv);
  if (len <= kMinBlurPx) {
    return;
  }
  last_blur_px_ = len;
  bu = std::abs(bu) < 0.25 ? 0 : bu;  // a component under a quarter pixel: a 1-D kernel
  bv = std::abs(bv) < 0.25 ? 0 : bv;
  const int kx = 2 * static_cast<int>(std::ceil(std::abs(bu) / 2)) + 1;
  const int ky = 2 * static_cast<int>(std::ceil(std::abs(bv) / 2)) + 1;
  // The segment of length |b| through the kernel's centre, splatted bilinearly.
  cv::Mat k = cv::Mat::zeros(ky, kx, CV_32F);
  const int n = std::max(2, static_cast<int>(std::ceil(8 * len)));
  for (int i = 0; i < n; ++i) {
    const double s = (i + 0.5) / n - 0.5;
    const double x = 0.5 * (kx - 1) + s * bu, y = 0.5 * (ky - 1) + s * bv;
    const int x0 = std::clamp(static_cast<int>(std::floor(x)), 0, kx - 1);
    const int y0 = std::clamp(static_cast<int>(std::floor(y)), 0, ky - 1);
    const int x1 = std::min(x0 + 1, kx - 1), y1 = std::min(y0 + 1, ky - 1);
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    k.at<float>(y0, x0) += (1 - fx) * (1 - fy);
    k.at<float>(y0, x1) += fx * (1 - fy);
    k.at<float>(y1, x0) += (1 - fx) * fy;
    k.at<float>(y1, x1) += fx * fy;
  }
  k /= cv::sum(k)[0];
  const cv::Mat one(1, 1, CV_32F, cv::Scalar(1));
  if (ky == 1) {
    cv::sepFilter2D(*img, *img, -1, k, one, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  } else if (kx == 1) {
    cv::sepFilter2D(*img, *img, -1, one, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  } else {
    cv::filter2D(*img, *img, -1, k, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
  }
}

void Renderer::marine_snow(cv::Mat* img, const Pose& T_w_c, double t_s, const CameraMotion& m) {
  // Particles fill a box in C around the view's frustum out to snow_max_range_m; they drift
  // with the water in W, and one that leaves the box re-enters on the other side (the box
  // wraps), which keeps the density uniform whatever the vehicle does. A follower (the right
  // camera of the pair) draws its leader's particles, already moved for this frame.
  constexpr double kZ0 = 0.1;  // nearest particle, m
  constexpr std::size_t kMaxParticles = 20000;
  const double fx = cam_.K(0, 0), fy = cam_.K(1, 1);
  const double hx = 1.15 * std::max(cam_.K(0, 2), cam_.size.width - 1 - cam_.K(0, 2)) / fx;
  const double hy = 1.15 * std::max(cam_.K(1, 2), cam_.size.height - 1 - cam_.K(1, 2)) / fy;
  const double zm = style_.snow_max_range_m, X = hx * zm, Y = hy * zm;
  const double volume_m3 = 4 * X * Y * (zm - kZ0);
  const auto n = std::min(
      kMaxParticles, static_cast<std::size_t>(std::lround(style_.snow_density_per_m3 * volume_m3)));
  if (snow_leader_ == nullptr && snow_w_.size() != n) {
    std::uniform_real_distribution<double> ux(-X, X), uy(-Y, Y), uz(kZ0, zm);
    std::lognormal_distribution<double> size(0.0, 0.4);
    snow_w_.clear();
    snow_size_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const double x = ux(snow_rng_), y = uy(snow_rng_), z = uz(snow_rng_);
      snow_w_.push_back(T_w_c * Vec3(x, y, z));
      snow_size_.push_back(static_cast<float>(size(snow_rng_)));
    }
    snow_t_s_ = t_s;
  }
  if (sprites_.empty()) {
    for (double sg = 0.5; sg < 6.01; sg *= 1.2) {
      const int r = static_cast<int>(std::ceil(2.5 * sg));
      cv::Mat sp(2 * r + 1, 2 * r + 1, CV_32F);
      for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) {
          sp.at<float>(y + r, x + r) =
              static_cast<float>(std::exp(-(x * x + y * y) / (2 * sg * sg)));
        }
      }
      sprites_.push_back(sp);
    }
  }
  const double dt = std::max(0.0, t_s - snow_t_s_);
  snow_t_s_ = t_s;
  const Pose T_c_w = T_w_c.inverse();
  const bool lens = style_.distort && cv::norm(cam_.D) > 0;
  const double c = style_.attenuation_per_m;
  auto wrap = [](double v, double lo, double hi, bool* moved) {
    if (v >= lo && v < hi) {
      return v;
    }
    *moved = true;
    const double w = hi - lo;
    double r = std::fmod(v - lo, w);
    return lo + (r < 0 ? r + w : r);
  };
  cv::Mat& out = *img;
  if (snow_leader_ == nullptr) {
    for (std::size_t i = 0; i < n; ++i) {
      Vec3& pw = snow_w_[i];
      pw += m.water_w_mps * dt;
      Vec3 pc = T_c_w * pw;
      bool moved = false;
      pc.x() = wrap(pc.x(), -X, X, &moved);
      pc.y() = wrap(pc.y(), -Y, Y, &moved);
      pc.z() = wrap(pc.z(), kZ0, zm, &moved);
      if (moved) {
        pw = T_w_c * pc;
      }
    }
  }
  const std::vector<Vec3>& pts = snow_leader_ != nullptr ? snow_leader_->snow_w_ : snow_w_;
  const std::vector<float>& sizes = snow_leader_ != nullptr ? snow_leader_->snow_size_ : snow_size_;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 pc = T_c_w * pts[i];
    if (pc.z() < kZ0 || pc.z() > zm || std::abs(pc.x()) > hx * pc.z() ||
        std::abs(pc.y()) > hy * pc.z()) {
      continue;
    }
    // Size from the depth (radius f d / 2 z, at least the optics' ~0.5 px); a particle smaller
    // than its dot spreads its light over it.
    const double rg = 0.5 * fx * style_.snow_diameter_m * sizes[i] / pc.z();
    const double sd = std::clamp(std::hypot(rg, 0.5), 0.5, 6.0);
    const double light = lit() ? lamp_light(pc) : 1.0;
    const double amp = style_.snow_brightness_dn * light * std::exp(-c * pc.z()) *
                       std::min(1.0, (rg / sd) * (rg / sd));
    if (amp < 2) {
      continue;  // below the noise: not drawn
    }
    cv::Point2d uv;
    if (!cam_.project(pc, &uv, lens)) {
      continue;
    }
    const auto k = std::min(
        sprites_.size() - 1,
        static_cast<std::size_t>(std::max(0L, std::lround(std::log(sd / 0.5) / std::log(1.2)))));
    const cv::Mat& sp = sprites_[k];
    const int r = sp.rows / 2;
    const int cx = static_cast<int>(std::lround(uv.x)), cy = static_cast<int>(std::lround(uv.y));
    for (int y = std::max(0, cy - r); y <= std::min(out.rows - 1, cy + r); ++y) {
      auto* row = out.ptr<uchar>(y);
      const float* s = sp.ptr<float>(y - cy + r);
      for (int x = std::max(0, cx - r); x <= std::min(out.cols - 1, cx + r); ++x) {
        const int a = static_cast<int>(amp * s[x - cx + r] + 0.5);
        if (a <= 0) {
          continue;
        }
        for (int ch = 0; ch < 3; ++ch) {
          row[3 * x + ch] = cv::saturate_cast<uchar>(row[3 * x + ch] + a);
        }
      }
    }
  }
}

// Gain (auto-exposure, steps, flicker) and lens vignetting, on the sensor: after the glare,
// before the noise.
void Renderer::apply_gain(cv::Mat* img, double t_s) {
  const bool ae = style_.auto_exposure, steps = style_.gain_step_rate_hz > 0,
             flicker = style_.gain_flicker_sigma > 0, vignetting = style_.vignetting > 0;
  if (!ae && !steps && !flicker) {
    if (vignetting) {
      cv::multiply(*img, vignette_, *img, 1.0 / 255.0);
    }
    return;
  }
  const double dt = gain_t_s_ < 0 ? 0 : std::max(0.0, t_s - gain_t_s_);
  gain_t_s_ = t_s;
  if (steps && dt > 0) {
    // Steps at random times (Poisson), each to a new level exp(N(0, sigma)).
    std::uniform_real_distribution<double> u(0, 1);
    if (u(gain_rng_) < 1 - std::exp(-style_.gain_step_rate_hz * dt)) {
      std::normal_distribution<double> n(0.0, style_.gain_step_sigma);
      step_gain_ = std::exp(n(gain_rng_));
    }
  }
  double g = step_gain_;
  if (ae) {
    // The gain that brings the metered image (with the step disturbance) to the target,
    // followed with a first-order lag; settled at the first frame.
    const double want =
        std::clamp(style_.ae_target_dn / std::max(1.0, cached_mean_dn_ * step_gain_),
                   style_.ae_min_gain, style_.ae_max_gain);
    ae_gain_ =
        ae_gain_ < 0 ? want : want + (ae_gain_ - want) * std::exp(-dt / style_.ae_time_constant_s);
    g *= ae_gain_;
  }
  if (flicker) {
    std::normal_distribution<double> n(0.0, style_.gain_flicker_sigma);
    g *= std::exp(n(gain_rng_));
  }
  last_gain_ = g;
  // Vignetting and the gain in one pass.
  if (vignetting) {
    cv::multiply(*img, vignette_, *img, g / 255.0);
  } else if (g != 1) {
    img->convertTo(*img, -1, g);
  }
}

bool Renderer::drop_frame() {
  if (style_.drop_probability <= 0) {
    return false;
  }
  // A burst goes on with probability 1 - 1 / mean length; otherwise a frame is lost with
  // drop_probability (that starts a new burst).
  std::uniform_real_distribution<double> u(0, 1);
  if (in_drop_burst_ && u(drop_rng_) < 1 - 1 / style_.drop_burst_mean_frames) {
    return true;
  }
  in_drop_burst_ = u(drop_rng_) < style_.drop_probability;
  return in_drop_burst_;
}

cv::Mat make_panel_template(int w, int h, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> X(0, w - 1), Y(0, h - 1), C(0, 255), S(8, std::max(9, w / 8));
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(215, 215, 215));
  for (int i = 0; i < 140; ++i) {
    const cv::Scalar col(C(rng), C(rng), C(rng));
    const int kind = i % 4;
    const cv::Point p(X(rng), Y(rng));
    const int s = S(rng);
    if (kind == 0) {
      cv::rectangle(img, cv::Rect(p.x, p.y, s, s * 2 / 3), col, cv::FILLED);
    } else if (kind == 1) {
      cv::circle(img, p, s / 2, col, cv::FILLED, cv::LINE_AA);
    } else if (kind == 2) {
      cv::line(img, p, cv::Point(X(rng), Y(rng)), col, 2 + s / 16, cv::LINE_AA);
    } else {
      const std::vector<cv::Point> tri = {p, p + cv::Point(s, s / 3), p + cv::Point(s / 4, s)};
      cv::fillConvexPoly(img, tri, col, cv::LINE_AA);
    }
  }
  // A checker strip along the bottom and large lettering: corners and edges.
  const int cs = std::max(4, h / 20);
  for (int x = 0; x + cs <= w; x += cs) {
    if ((x / cs) % 2 == 0) {
      cv::rectangle(img, cv::Rect(x, h - 2 * cs, cs, cs), cv::Scalar(0, 0, 0), cv::FILLED);
      cv::rectangle(img, cv::Rect(x + cs, h - cs, std::min(cs, w - x - cs), cs),
                    cv::Scalar(0, 0, 0), cv::FILLED);
    }
  }
  cv::putText(img, "TRITON", cv::Point(w / 10, h / 2), cv::FONT_HERSHEY_DUPLEX, w / 220.0,
              cv::Scalar(20, 20, 160), std::max(2, w / 120), cv::LINE_AA);
  cv::rectangle(img, cv::Rect(0, 0, w, h), cv::Scalar(0, 0, 0), std::max(4, w / 60));
  return img;
}

cv::Mat make_seabed_texture(const std::string& kind, int n, uint64_t seed) {
  cv::Mat img(n, n, CV_8UC3);
  if (kind == "tiles") {
    img.setTo(cv::Scalar(190, 175, 150));
    const int tile = n / 8;
    for (int k = 0; k <= n; k += tile) {
      cv::line(img, cv::Point(k, 0), cv::Point(k, n), cv::Scalar(110, 100, 90),
               std::max(1, n / 128));
      cv::line(img, cv::Point(0, k), cv::Point(n, k), cv::Scalar(110, 100, 90),
               std::max(1, n / 128));
    }
    return img;
  }
  // Sand: value noise in three octaves, periodic so it tiles.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  cv::Mat acc(n, n, CV_32F, cv::Scalar(0));
  double amp = 1.0;
  for (int cells = 8; cells <= 64; cells *= 2) {
    cv::Mat g(cells, cells, CV_32F);
    for (int i = 0; i < g.rows; ++i) {
      for (int j = 0; j < g.cols; ++j) {
        g.at<float>(i, j) = static_cast<float>(U(rng));
      }
    }
    cv::Mat big;
    cv::Mat tiled;
    cv::repeat(g, 3, 3, tiled);
    cv::resize(tiled, big, cv::Size(3 * n, 3 * n), 0, 0, cv::INTER_CUBIC);
    acc += big(cv::Rect(n, n, n, n)) * amp;
    amp *= 0.5;
  }
  cv::normalize(acc, acc, 0, 1, cv::NORM_MINMAX);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double a = acc.at<float>(i, j);
      img.at<cv::Vec3b>(i, j) =
          cv::Vec3b(cv::saturate_cast<uchar>(80 + 70 * a), cv::saturate_cast<uchar>(120 + 80 * a),
                    cv::saturate_cast<uchar>(140 + 90 * a));
    }
  }
  return img;
}

cv::Mat make_marker(int id, int side_px) {
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const int cell = side_px / 8;
  cv::Mat m;
  cv::aruco::drawMarker(dict, id, cell * 6, m, 1);
  cv::Mat out(cell * 8, cell * 8, CV_8U, cv::Scalar(255));
  m.copyTo(out(cv::Rect(cell, cell, cell * 6, cell * 6)));
  cv::Mat bgr;
  cv::cvtColor(out, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

}  // namespace triton::sim
