#include "triton/perception/panel_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace triton::perception {

namespace {

void require(bool ok, const char* field, double value, const char* why) {
  if (!ok) {
    std::ostringstream os;
    os << "PanelDetectorConfig field '" << field << "': value " << value << " " << why;
    throw std::invalid_argument(os.str());
  }
}

cv::Mat to_grey(const cv::Mat& in) {
  if (in.channels() == 1)
    return in;
  cv::Mat g;
  cv::cvtColor(in, g, in.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return g;
}

cv::Point2d apply_h(const cv::Matx33d& h, const cv::Point2d& p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

// R_p_q: the template plane frame Q (x = template u, y = template v, z into
// the face) expressed in the panel frame P (x out of the face, z down).
Eigen::Matrix3d r_p_q() {
  Eigen::Matrix3d r;
  r << 0, 0, -1, -1, 0, 0, 0, 1, 0;
  return r;
}

// Two nearest Hamming neighbours of each 256-bit query descriptor among the
// template's (brute force on packed 64-bit words). OpenCV's BFMatcher in the
// distribution build does not use the POPCNT instruction; this does, when
// the CPU has it (checked at run time).
struct Nearest2 {
  int index;
  int d1;
  int d2;
};

inline void knn2_body(const uint64_t* q, size_t nq, const uint64_t* t, size_t nt, Nearest2* out) {
  for (size_t i = 0; i < nq; ++i) {
    const uint64_t a0 = q[4 * i], a1 = q[4 * i + 1], a2 = q[4 * i + 2], a3 = q[4 * i + 3];
    int d1 = 1 << 20, d2 = 1 << 20, best = -1;
    for (size_t j = 0; j < nt; ++j) {
      const uint64_t* b = t + 4 * j;
      const int d = __builtin_popcountll(a0 ^ b[0]) + __builtin_popcountll(a1 ^ b[1]) +
                    __builtin_popcountll(a2 ^ b[2]) + __builtin_popcountll(a3 ^ b[3]);
      if (d < d2) {
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = static_cast<int>(j);
        } else {
          d2 = d;
        }
      }
    }
    out[i] = Nearest2{best, d1, d2};
  }
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("popcnt"))) void knn2_popcnt(const uint64_t* q, size_t nq, const uint64_t* t,
                                                   size_t nt, Nearest2* out) {
  knn2_body(q, nq, t, nt, out);
}
#endif

void knn2(const uint64_t* q, size_t nq, const uint64_t* t, size_t nt, Nearest2* out) {
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool has_popcnt = __builtin_cpu_supports("popcnt");
  if (has_popcnt) {
    knn2_popcnt(q, nq, t, nt, out);
    return;
  }
#endif
  knn2_body(q, nq, t, nt, out);
}

std::vector<uint64_t> pack(const cv::Mat& desc) {
  std::vector<uint64_t> v(static_cast<size_t>(desc.rows) * 4);
  for (int r = 0; r < desc.rows; ++r)
    std::memcpy(&v[static_cast<size_t>(r) * 4], desc.ptr(r), 32);
  return v;
}

}  // namespace

Eigen::Vector3d rpy_of(const Eigen::Matrix3d& r) {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

CameraModel load_camera_yaml(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ))
      throw std::runtime_error("cannot open");
  } catch (const std::exception& e) {
    throw std::runtime_error("camera file '" + path + "': cannot read (" + e.what() + ")");
  }
  CameraModel cam;
  cv::Mat k, d;
  for (const char* name : {"camera_matrix", "K", "M1", "cameraMatrix"}) {
    if (!fs[name].empty()) {
      fs[name] >> k;
      break;
    }
  }
  for (const char* name : {"distortion_coefficients", "D", "D1", "distCoeffs"}) {
    if (!fs[name].empty()) {
      fs[name] >> d;
      break;
    }
  }
  if (k.empty() || k.rows != 3 || k.cols != 3)
    throw std::runtime_error("camera file '" + path + "': no 3x3 camera_matrix");
  k.convertTo(k, CV_64F);
  cam.k = cv::Matx33d(k);
  if (!(cam.k(0, 0) > 0 && cam.k(1, 1) > 0 && std::isfinite(cam.k(0, 2)) &&
        std::isfinite(cam.k(1, 2)) && cam.k(2, 2) == 1.0))
    throw std::runtime_error("camera file '" + path +
                             "': camera_matrix is not a valid intrinsic matrix");
  if (!d.empty()) {
    d.convertTo(d, CV_64F);
    d = d.reshape(1, 1);
    const int n = d.cols;
    if (!(n == 4 || n == 5 || n == 8 || n == 12 || n == 14) || !cv::checkRange(d))
      throw std::runtime_error(
          "camera file '" + path +
          "': distortion_coefficients must be 4, 5, 8, 12 or 14 finite numbers");
    cam.dist = d;
  }
  if (!fs["image_width"].empty())
    fs["image_width"] >> cam.width_px;
  if (!fs["image_height"].empty())
    fs["image_height"] >> cam.height_px;
  return cam;
}

PanelDetector::PanelDetector(const triton::config::PanelDetectorConfig& config,
                             const cv::Mat& template_image, std::optional<CameraModel> camera)
    : cfg_(config), camera_(std::move(camera)) {
  require(cfg_.orb_features() >= 50, "orb_features", cfg_.orb_features(), "must be >= 50");
  require(cfg_.orb_scale_factor() > 1.0, "orb_scale_factor", cfg_.orb_scale_factor(),
          "must be > 1");
  require(cfg_.orb_levels() >= 1, "orb_levels", cfg_.orb_levels(), "must be >= 1");
  require(cfg_.template_octaves() >= 1, "template_octaves", cfg_.template_octaves(),
          "must be >= 1");
  require(cfg_.ratio() > 0 && cfg_.ratio() <= 1, "ratio", cfg_.ratio(), "must be in (0, 1]");
  require(cfg_.ransac_px() > 0, "ransac_px", cfg_.ransac_px(), "must be > 0");
  require(cfg_.min_inliers() >= 4, "min_inliers", cfg_.min_inliers(), "must be >= 4");
  require(cfg_.max_skew() >= 1, "max_skew", cfg_.max_skew(), "must be >= 1");
  require(cfg_.panel_width_m() > 0, "panel_width_m", cfg_.panel_width_m(), "must be > 0");
  require(cfg_.panel_height_m() > 0, "panel_height_m", cfg_.panel_height_m(), "must be > 0");
  require(cfg_.pixel_sigma_px() > 0, "pixel_sigma_px", cfg_.pixel_sigma_px(), "must be > 0");
  if (template_image.empty() || template_image.depth() != CV_8U || template_image.cols < 32 ||
      template_image.rows < 32)
    throw std::invalid_argument("template: must be an 8-bit image of at least 32x32 px");
  if (camera_) {
    const auto& k = camera_->k;
    if (!(k(0, 0) > 0 && k(1, 1) > 0))
      throw std::invalid_argument("camera: focal lengths must be > 0");
  }
  const cv::Mat tpl = to_grey(template_image);
  tpl_size_ = tpl.size();
  orb_ = cv::ORB::create(static_cast<int>(cfg_.orb_features()),
                         static_cast<float>(cfg_.orb_scale_factor()),
                         static_cast<int>(cfg_.orb_levels()), 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                         static_cast<int>(cfg_.orb_fast_threshold()));
  // Template features at full size and at successive halvings, so that a
  // panel far away (small in the image) still finds its scale.
  const int octaves = static_cast<int>(cfg_.template_octaves());
  double weight_sum = 0;
  for (int o = 0; o < octaves; ++o)
    weight_sum += std::pow(0.5, o);
  std::vector<cv::Mat> descs;
  for (int o = 0; o < octaves; ++o) {
    const double s = std::pow(0.5, o);
    cv::Mat img;
    if (o == 0) {
      img = tpl;
    } else {
      cv::resize(tpl, img, cv::Size(), s, s, cv::INTER_AREA);
    }
    if (img.cols < 64 || img.rows < 64)
      break;
    const int n = std::max(50, static_cast<int>(cfg_.template_features() * s / weight_sum));
    auto orb = cv::ORB::create(n, static_cast<float>(cfg_.orb_scale_factor()),
                               static_cast<int>(cfg_.orb_levels()), 31, 0, 2, cv::ORB::HARRIS_SCORE,
                               31, static_cast<int>(cfg_.orb_fast_threshold()));
    std::vector<cv::KeyPoint> kps;
    cv::Mat d;
    orb->detectAndCompute(img, cv::noArray(), kps, d);
    for (const auto& kp : kps)
      tpl_points_.emplace_back(static_cast<float>(kp.pt.x / s), static_cast<float>(kp.pt.y / s));
    if (!d.empty())
      descs.push_back(d);
  }
  if (!descs.empty())
    cv::vconcat(descs, tpl_desc_);
  if (!tpl_desc_.empty() && (tpl_desc_.type() != CV_8U || tpl_desc_.cols != 32))
    throw std::invalid_argument("template: unexpected ORB descriptor layout");
  tpl_packed_ = pack(tpl_desc_);
  if (tpl_points_.size() < cfg_.min_inliers())
    throw std::invalid_argument("template: only " + std::to_string(tpl_points_.size()) +
                                " ORB features; a texture-rich image is needed");
}

PanelDetection PanelDetector::detect(const cv::Mat& image) const {
  PanelDetection out;
  if (image.empty() || image.depth() != CV_8U) {
    out.detail = "empty or non-8-bit image";
    return out;
  }
  const cv::Mat grey = to_grey(image);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  orb_->detectAndCompute(grey, cv::noArray(), kps, desc);
  out.keypoints = static_cast<int>(kps.size());
  if (kps.size() < cfg_.min_inliers()) {
    out.detail = "too few image features (" + std::to_string(kps.size()) + ")";
    return out;
  }
  // Ratio test on the two nearest template descriptors.
  const std::vector<uint64_t> qp = pack(desc);
  std::vector<Nearest2> nn(static_cast<size_t>(desc.rows));
  knn2(qp.data(), nn.size(), tpl_packed_.data(), tpl_points_.size(), nn.data());
  std::vector<cv::Point2f> tp, ip;
  tp.reserve(nn.size());
  ip.reserve(nn.size());
  const double ratio = cfg_.ratio();
  for (size_t i = 0; i < nn.size(); ++i) {
    if (nn[i].index < 0 || nn[i].d1 >= ratio * nn[i].d2)
      continue;
    tp.push_back(tpl_points_[static_cast<size_t>(nn[i].index)]);
    ip.push_back(kps[i].pt);
  }
  out.matches = static_cast<int>(tp.size());
  if (tp.size() < cfg_.min_inliers()) {
    out.detail = "too few matches (" + std::to_string(tp.size()) + ")";
    return out;
  }
  // With a camera, fit the homography in undistorted pixels (a plane maps by
  // a homography only without distortion).
  std::vector<cv::Point2f> iu = ip;
  if (camera_ && !camera_->dist.empty())
    cv::undistortPoints(ip, iu, camera_->k, camera_->dist, cv::noArray(), camera_->k);
  std::vector<unsigned char> mask;
  cv::Mat hm = cv::findHomography(tp, iu, cv::RANSAC, cfg_.ransac_px(), mask, 2000, 0.995);
  if (hm.empty()) {
    out.detail = "no homography";
    return out;
  }
  cv::Matx33d h(hm);
  std::vector<cv::Point2f> tin, iin, iraw;
  double se = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (!mask[i])
      continue;
    tin.push_back(tp[i]);
    iin.push_back(iu[i]);
    iraw.push_back(ip[i]);
    const cv::Point2d q = apply_h(h, tp[i]);
    se += (q.x - iu[i].x) * (q.x - iu[i].x) + (q.y - iu[i].y) * (q.y - iu[i].y);
  }
  out.inliers = static_cast<int>(tin.size());
  out.reprojection_px = tin.empty() ? 0 : std::sqrt(se / static_cast<double>(tin.size()));
  if (tin.size() < cfg_.min_inliers()) {
    out.detail = "too few inliers (" + std::to_string(tin.size()) + ")";
    return out;
  }
  if (out.reprojection_px > cfg_.max_reprojection_px()) {
    out.detail = "reprojection error too large";
    return out;
  }
  // Sanity: the projected template is a convex quadrilateral with the
  // template's orientation, of sensible area and without extreme skew.
  const double w = tpl_size_.width, hh = tpl_size_.height;
  const std::array<cv::Point2d, 4> tc{cv::Point2d(0, 0), cv::Point2d(w, 0), cv::Point2d(w, hh),
                                      cv::Point2d(0, hh)};
  std::array<cv::Point2d, 4> qc;
  for (int i = 0; i < 4; ++i)
    qc[i] = apply_h(h, tc[i]);
  double area = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d a = qc[(i + 1) % 4] - qc[i];
    const cv::Point2d b = qc[(i + 2) % 4] - qc[(i + 1) % 4];
    if (a.x * b.y - a.y * b.x <= 0) {
      out.detail = "homography flips or folds the template";
      return out;
    }
    area += qc[i].x * qc[(i + 1) % 4].y - qc[(i + 1) % 4].x * qc[i].y;
  }
  area *= 0.5;
  if (area < cfg_.min_area_px2()) {
    out.detail = "projected template too small";
    return out;
  }
  {
    // Local affine part at the template centre.
    const cv::Vec3d c = h * cv::Vec3d(w / 2, hh / 2, 1);
    const double s = c[2];
    cv::Matx22d j;
    for (int r = 0; r < 2; ++r)
      for (int k = 0; k < 2; ++k)
        j(r, k) = (h(r, k) - c[r] / s * h(2, k)) / s;
    cv::Mat sv;
    cv::SVD::compute(cv::Mat(j), sv, cv::SVD::NO_UV);
    const double s0 = sv.at<double>(0), s1 = sv.at<double>(1);
    if (!(s1 > 0) || s0 / s1 > cfg_.max_skew()) {
      out.detail = "homography too skewed";
      return out;
    }
  }
  out.h = h;
  for (int i = 0; i < 4; ++i)
    out.corners_px[i] = qc[i];
  // Pose of the panel in the camera from the inliers (plane Q: z = 0).
  if (camera_) {
    const double sx = cfg_.panel_width_m() / w, sy = cfg_.panel_height_m() / hh;
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    const size_t n = tin.size();
    const size_t step = std::max<size_t>(1, n / cfg_.max_pnp_points());
    for (size_t i = 0; i < n; i += step) {
      obj.emplace_back(static_cast<float>((tin[i].x - w / 2) * sx),
                       static_cast<float>((tin[i].y - hh / 2) * sy), 0.0f);
      img.push_back(iin[i]);
    }
    // IPPE gives both poses of the planar ambiguity. Far away their
    // reprojection errors are nearly equal; then prefer the upright panel
    // (z_P along the camera's y axis: the vehicle is passively level).
    std::vector<cv::Mat> rvecs, tvecs;
    std::vector<double> errs;
    cv::Mat rvec, tvec;
    const int nsol = cv::solvePnPGeneric(obj, img, camera_->k, cv::noArray(), rvecs, tvecs, false,
                                         cv::SOLVEPNP_IPPE, cv::noArray(), cv::noArray(), errs);
    // Smallest reprojection error wins; within 10 % of each other (the
    // ambiguous case) the more upright pose wins.
    int best = -1;
    double best_err = 0, best_up = 0;
    for (int i = 0; i < nsol; ++i) {
      const auto ui = static_cast<size_t>(i);
      if (tvecs[ui].at<double>(2) <= 0)
        continue;
      cv::Mat rm;
      cv::Rodrigues(rvecs[ui], rm);
      // y_Q = z_P in C is column 1 of R_c_q; upright means it is close to +y_C.
      const double up = rm.at<double>(1, 1);
      const double err = errs.size() > ui ? errs[ui] : 0.0;
      bool take = best < 0;
      if (!take) {
        const bool tie = std::abs(err - best_err) <= 0.1 * std::max(err, best_err);
        take = (tie && cfg_.upright_prior()) ? up > best_up : err < best_err;
      }
      if (take) {
        best = i;
        best_err = err;
        best_up = up;
      }
    }
    // Both IPPE poses explain the image about equally: the tilt is ambiguous.
    bool ambiguous = false;
    double min_cos_view = 1.0;  // most oblique view among the poses that fit
    if (nsol == 2 && errs.size() == 2 && tvecs[0].at<double>(2) > 0 && tvecs[1].at<double>(2) > 0)
      ambiguous = std::abs(errs[0] - errs[1]) <= 0.1 * std::max(errs[0], errs[1]);
    if (ambiguous) {
      for (std::size_t i = 0; i < 2; ++i) {
        cv::Mat rm;
        cv::Rodrigues(rvecs[i], rm);
        const cv::Vec3d ray = cv::normalize(cv::Vec3d(tvecs[i]));
        // z_Q along the ray to the panel: the cosine of the view angle.
        min_cos_view =
            std::min(min_cos_view, rm.at<double>(0, 2) * ray[0] + rm.at<double>(1, 2) * ray[1] +
                                       rm.at<double>(2, 2) * ray[2]);
      }
    }
    if (best >= 0) {
      rvec = rvecs[static_cast<size_t>(best)];
      tvec = tvecs[static_cast<size_t>(best)];
    }
    if (best >= 0) {
      cv::solvePnPRefineLM(obj, img, camera_->k, cv::noArray(), rvec, tvec);
      cv::Mat rm;
      cv::Rodrigues(rvec, rm);
      Eigen::Matrix3d r_c_q;
      for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
          r_c_q(r, k) = rm.at<double>(r, k);
      out.r_c_p = r_c_q * r_p_q().transpose();
      out.p_c_p_m = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
      out.has_pose = true;
      // Corners in the (distorted) image through the camera model.
      std::vector<cv::Point3f> c3;
      for (const auto& c : tc)
        c3.emplace_back(static_cast<float>((c.x - w / 2) * sx),
                        static_cast<float>((c.y - hh / 2) * sy), 0.0f);
      std::vector<cv::Point2f> c2;
      cv::projectPoints(c3, rvec, tvec, camera_->k, camera_->dist, c2);
      for (int i = 0; i < 4; ++i)
        out.corners_px[i] = c2[static_cast<size_t>(i)];
      // Homography in image pixels: least squares over the raw inliers.
      if (!camera_->dist.empty()) {
        cv::Mat hr = cv::findHomography(tin, iraw, 0);
        if (!hr.empty())
          out.h = cv::Matx33d(hr);
      }
      // Covariance from n inliers with pixel_sigma_px noise on a face of size
      // L at range z, focal f (docs/perception.md):
      //   lateral  ~ z s / (f sqrt n)
      //   range    ~ z^2 s / (f L sqrt n)
      //   tilt about the axes across the line of sight ~ 4 z^2 s / (f L^2 sqrt n)
      //   (foreshortening)
      //   rotation about the line of sight ~ z s / (f L sqrt n)
      // scaled by covariance_factor; the tilt ambiguity also moves the range.
      // The axes are those of the line of sight to the panel, not of the
      // optical axis: a panel off the image centre is seen along its own ray,
      // and its tilt ambiguity (a mirror about that ray) then turns it about
      // an axis that has a component along z_C.
      const double z = out.p_c_p_m.norm();
      const Eigen::Vector3d los = out.p_c_p_m / z;
      const double f = 0.5 * (camera_->k(0, 0) + camera_->k(1, 1));
      const double sq = std::sqrt(static_cast<double>(tin.size()));
      const double l = std::min(cfg_.panel_width_m(), cfg_.panel_height_m());
      const double k = cfg_.covariance_factor() * cfg_.pixel_sigma_px();
      double s_tilt = std::max(cfg_.min_sigma_rad(), k * 4 * z * z / (f * l * l * sq));
      if (ambiguous) {
        s_tilt = std::max(s_tilt, cfg_.ambiguous_tilt_sigma_rad());
        out.detail = "ok (tilt ambiguous)";
      }
      const double s_roll = std::max(cfg_.min_sigma_rad(), k * z / (f * l * sq));
      const double s_lat = std::max(cfg_.min_sigma_m(), k * z / (f * sq));
      // Range and tilt trade off through the foreshortening: at a view angle
      // theta, a tilt error d moves the range by z tan(theta) d.
      const double cos_view =
          std::clamp(std::min(-out.r_c_p.col(0).dot(los), min_cos_view), 0.2, 1.0);
      const double tan_view = std::sqrt(1 - cos_view * cos_view) / cos_view;
      const double s_rng =
          std::max(cfg_.min_sigma_m(),
                   std::hypot(k * z * z / (f * l * sq), s_tilt * z * (tan_view + 0.5 * l / z)));
      // R_c_s: the line-of-sight frame S in C (z_S along the ray, x_S across it
      // in the image's horizontal plane, y_S completing it).
      Eigen::Matrix3d r_c_s;
      r_c_s.col(2) = los;
      r_c_s.col(0) = Eigen::Vector3d::UnitY().cross(los).normalized();
      r_c_s.col(1) = los.cross(r_c_s.col(0));
      const Eigen::Vector3d var_p(s_lat * s_lat, s_lat * s_lat, s_rng * s_rng);
      const Eigen::Vector3d var_r(s_tilt * s_tilt, s_tilt * s_tilt, s_roll * s_roll);
      out.covariance.setZero();
      out.covariance.topLeftCorner<3, 3>() = r_c_s * var_p.asDiagonal() * r_c_s.transpose();
      out.covariance.bottomRightCorner<3, 3>() = r_c_s * var_r.asDiagonal() * r_c_s.transpose();
    } else {
      out.detail = "pose: PnP failed";
    }
  }
  out.found = true;
  if (out.detail.empty())
    out.detail = "ok";
  return out;
}

triton::telemetry::DetectionReport PanelDetector::report(const PanelDetection& d, double stamp_s,
                                                         double time_ms) const {
  triton::telemetry::DetectionReport r;
  r.mutable_header()->set_stamp_s(stamp_s);
  r.mutable_header()->set_source("panel_detector");
  r.mutable_header()->set_frame_id("C_front");
  r.set_target(triton::telemetry::DETECTION_TARGET_PANEL);
  r.set_camera_id(triton::common::CAMERA_FRONT);
  r.set_found(d.found);
  r.set_inliers(static_cast<uint32_t>(std::max(0, d.inliers)));
  r.set_residual(d.reprojection_px);
  r.set_time_ms(time_ms);
  r.set_detail(d.detail);
  if (d.found) {
    for (const auto& c : d.corners_px) {
      auto* px = r.add_outline_px();
      px->set_u_px(c.x);
      px->set_v_px(c.y);
    }
  }
  if (d.has_pose) {
    auto* p = r.mutable_t_c_o();
    p->mutable_p_m()->set_x(d.p_c_p_m.x());
    p->mutable_p_m()->set_y(d.p_c_p_m.y());
    p->mutable_p_m()->set_z(d.p_c_p_m.z());
    const Eigen::Quaterniond q(d.r_c_p);
    p->mutable_q()->set_x(q.x());
    p->mutable_q()->set_y(q.y());
    p->mutable_q()->set_z(q.z());
    p->mutable_q()->set_w(q.w());
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        r.add_covariance(d.covariance(i, j));
  }
  return r;
}

}  // namespace triton::perception
