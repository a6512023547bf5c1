#include "triton/perception/marker_detector.hpp"

#include "triton/perception/valve_detector.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "triton/geometry.hpp"

namespace triton::perception {

Eigen::Isometry3d to_isometry(const triton::config::PoseConfig& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = triton::geometry::rot_zyx(p.roll_rad(), p.pitch_rad(), p.yaw_rad());
  T.translation() = Eigen::Vector3d(p.x_m(), p.y_m(), p.z_m());
  return T;
}

MarkerDetector::MarkerDetector(const triton::config::MarkerDetectorConfig& config,
                               const CameraModel& camera)
    : cfg_(config), cam_(camera) {
  dict_ = cv::aruco::getPredefinedDictionary(dictionary_by_name(cfg_.dictionary()));
  if (!(cam_.k(0, 0) > 0 && cam_.k(1, 1) > 0 && cam_.k(2, 2) == 1.0)) {
    throw std::invalid_argument("camera: not a valid intrinsic matrix");
  }
  params_ = cv::aruco::DetectorParameters::create();
  params_->cornerRefinementMethod =
      cfg_.corner_refine_subpix() ? cv::aruco::CORNER_REFINE_SUBPIX : cv::aruco::CORNER_REFINE_NONE;
  gripper_params_ = cv::aruco::DetectorParameters::create();
  const std::string& method = cfg_.gripper_corner_refinement();
  if (method == "contour") {
    gripper_params_->cornerRefinementMethod = cv::aruco::CORNER_REFINE_CONTOUR;
  } else if (method == "subpix") {
    gripper_params_->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  } else if (method == "none") {
    gripper_params_->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  } else {
    throw std::invalid_argument("gripper_corner_refinement: '" + method +
                                "' is not one of contour, subpix, none");
  }
  T_m_h_ = to_isometry(cfg_.t_m_h());
  T_v_h_ = to_isometry(cfg_.t_v_h());
}

std::vector<MarkerPose> MarkerDetector::detect(const cv::Mat& image) const {
  return detect_sized(image, {}, cfg_.connector_marker_size_m());
}

std::vector<MarkerPose> MarkerDetector::detect_configured(const cv::Mat& image) const {
  const std::map<int, double> sizes = {
      {static_cast<int>(cfg_.connector_marker_id()), cfg_.connector_marker_size_m()},
      {static_cast<int>(cfg_.gripper_marker_id()), cfg_.gripper_marker_size_m()}};
  std::vector<MarkerPose> out = detect_with(image, sizes, cfg_.connector_marker_size_m(), params_);
  if (gripper_params_->cornerRefinementMethod == params_->cornerRefinementMethod) {
    return out;
  }
  // The gripper marker again with its own corner refinement.
  const int gid = static_cast<int>(cfg_.gripper_marker_id());
  bool failed = false;
  const auto again =
      detect_with(image, sizes, cfg_.connector_marker_size_m(), gripper_params_, &failed);
  if (failed) {
    return out;  // the refinement threw: the first pass's gripper marker stands
  }
  const auto g = gripper(again);
  std::vector<MarkerPose> merged;
  for (const auto& m : out) {
    if (m.id != gid) {
      merged.push_back(m);
    }
  }
  if (g) {
    merged.push_back(*g);
  }
  return merged;
}

std::vector<MarkerPose> MarkerDetector::detect_sized(const cv::Mat& image,
                                                     const std::map<int, double>& size_by_id_m,
                                                     double default_size_m) const {
  return detect_with(image, size_by_id_m, default_size_m, params_);
}

std::vector<MarkerPose> MarkerDetector::detect_with(
    const cv::Mat& image, const std::map<int, double>& size_by_id_m, double default_size_m,
    const cv::Ptr<cv::aruco::DetectorParameters>& params, bool* failed) const {
  std::vector<MarkerPose> out;
  if (image.empty()) {
    return out;
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners, rejected;
  try {
    cv::aruco::detectMarkers(grey, dict_, corners, ids, params, rejected);
  } catch (const cv::Exception&) {
    // OpenCV 4.6's contour corner refinement asserts on some candidates (a side with fewer
    // than two contour points: aruco.cpp _interpolate2Dline), seen on a sea frame; the image
    // is then read as having no markers rather than ending the process.
    if (failed != nullptr) {
      *failed = true;
    }
    return out;
  }
  for (size_t i = 0; i < ids.size(); ++i) {
    const auto it = size_by_id_m.find(ids[i]);
    const double s = it != size_by_id_m.end() ? it->second : default_size_m;
    // Marker frame: x right, y up, z out of the marker (towards the viewer); corners TL TR BR BL.
    const std::vector<cv::Point3d> obj = {
        {-s / 2, s / 2, 0}, {s / 2, s / 2, 0}, {s / 2, -s / 2, 0}, {-s / 2, -s / 2, 0}};
    std::vector<cv::Point2d> img;
    for (const auto& c : corners[i]) {
      img.emplace_back(c.x, c.y);
    }
    std::vector<cv::Mat> rvecs, tvecs;
    std::vector<double> errs;
    cv::Mat dist = cam_.dist.empty() ? cv::Mat::zeros(1, 5, CV_64F) : cam_.dist;
    const int n = cv::solvePnPGeneric(obj, img, cam_.k, dist, rvecs, tvecs, false,
                                      cv::SOLVEPNP_IPPE_SQUARE, cv::noArray(), cv::noArray(), errs);
    if (n < 1) {
      continue;
    }
    size_t best = 0;
    for (size_t k = 1; k < static_cast<size_t>(n); ++k) {
      if (errs[k] < errs[best]) {
        best = k;
      }
    }
    cv::Mat R;
    cv::Rodrigues(rvecs[best], R);
    Eigen::Matrix3d Re;
    cv::cv2eigen(R, Re);
    MarkerPose m;
    m.id = ids[i];
    for (size_t k = 0; k < 4; ++k) {
      m.corners_px[k] = corners[i][k];
    }
    m.T_c_m.linear() = Re;
    m.T_c_m.translation() = Eigen::Vector3d(tvecs[best].at<double>(0), tvecs[best].at<double>(1),
                                            tvecs[best].at<double>(2));
    m.reprojection_px = errs.empty() ? 0.0 : errs[best];
    out.push_back(m);
  }
  return out;
}

std::optional<MarkerPose> MarkerDetector::connector(const std::vector<MarkerPose>& markers) const {
  for (const auto& m : markers) {
    if (m.id == static_cast<int>(cfg_.connector_marker_id())) {
      return m;
    }
  }
  return std::nullopt;
}

std::optional<MarkerPose> MarkerDetector::gripper(const std::vector<MarkerPose>& markers) const {
  for (const auto& m : markers) {
    if (m.id == static_cast<int>(cfg_.gripper_marker_id())) {
      return m;
    }
  }
  return std::nullopt;
}

Eigen::Vector3d MarkerDetector::triangulate_centre(const StereoModel& stereo,
                                                   const MarkerPose& left,
                                                   const MarkerPose& right) {
  // The mean of the four triangulated corners is the centre exactly; the mean of the
  // image corners is not the centre's image under perspective (a tilted 5 cm marker at
  // 0.4 m: up to ~4 mm off once triangulated).
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < 4; ++k) {
    c += 0.25 *
         triangulate(stereo, cv::Point2d(left.corners_px[k]), cv::Point2d(right.corners_px[k]));
  }
  return c;
}

Eigen::Isometry3d MarkerDetector::stereo_pose(const StereoModel& stereo, const MarkerPose& left,
                                              const MarkerPose& right, double size_m,
                                              double* rms_px) {
  const double h = size_m / 2;
  // Marker frame: x right, y up, z out of the marker; corners TL TR BR BL (as detect_with).
  const std::vector<Eigen::Vector3d> model = {{-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  std::vector<Eigen::Vector3d> pts;
  for (size_t k = 0; k < 4; ++k) {
    pts.push_back(
        triangulate(stereo, cv::Point2d(left.corners_px[k]), cv::Point2d(right.corners_px[k])));
  }
  const RigidFit fit = fit_rigid(model, pts);
  Eigen::Isometry3d T = fit.T;
  const Eigen::Isometry3d T_r_l = T_right_left(stereo);
  auto residuals = [&](const Eigen::Isometry3d& X) {
    Eigen::Matrix<double, 16, 1> r;
    const auto pl = project(stereo.left, X, model);
    const auto pr = project(stereo.right, T_r_l * X, model);
    for (size_t k = 0; k < 4; ++k) {
      const auto i = static_cast<Eigen::Index>(4 * k);
      r(i) = pl[k].x - left.corners_px[k].x;
      r(i + 1) = pl[k].y - left.corners_px[k].y;
      r(i + 2) = pr[k].x - right.corners_px[k].x;
      r(i + 3) = pr[k].y - right.corners_px[k].y;
    }
    return r;
  };
  // Perturbation about the marker centre, in the camera's axes: rotation vector, translation.
  auto perturbed = [](const Eigen::Isometry3d& X, const Eigen::Matrix<double, 6, 1>& d) {
    Eigen::Isometry3d Y = X;
    const Eigen::Vector3d w = d.head<3>();
    if (w.norm() > 0) {
      Y.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * X.linear();
    }
    Y.translation() += d.tail<3>();
    return Y;
  };
  Eigen::Matrix<double, 16, 1> r = residuals(T);
  for (int it = 0; it < 10; ++it) {
    Eigen::Matrix<double, 16, 6> J;
    for (int j = 0; j < 6; ++j) {
      Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
      const double eps = j < 3 ? 1e-6 : 1e-7;
      d(j) = eps;
      J.col(j) = (residuals(perturbed(T, d)) - r) / eps;
    }
    const Eigen::Matrix<double, 6, 1> step = -(J.transpose() * J).ldlt().solve(J.transpose() * r);
    const Eigen::Isometry3d T2 = perturbed(T, step);
    const Eigen::Matrix<double, 16, 1> r2 = residuals(T2);
    if (!(r2.squaredNorm() < r.squaredNorm())) {
      break;
    }
    T = T2;
    const bool small = step.head<3>().norm() < 1e-9 && step.tail<3>().norm() < 1e-9;
    r = r2;
    if (small) {
      break;
    }
  }
  if (rms_px != nullptr) {
    *rms_px = std::sqrt(r.squaredNorm() / 8.0);
  }
  return T;
}

MarkerPose MarkerDetector::connector_pose(const StereoModel& stereo, const MarkerPose& left,
                                          const std::optional<MarkerPose>& right,
                                          bool* stereo_used) const {
  MarkerPose p = left;
  const bool both = right.has_value() && cfg_.connector_stereo_pose();
  if (both)
    p.T_c_m = stereo_pose(stereo, left, *right, cfg_.connector_marker_size_m(), &p.reprojection_px);
  if (stereo_used != nullptr)
    *stereo_used = both;
  return p;
}

ConnectorEstimate MarkerDetector::handle(const std::optional<MarkerPose>& connector_marker,
                                         const std::optional<Eigen::Isometry3d>& T_c_v,
                                         double valve_angle_rad) const {
  ConnectorEstimate e;
  if (connector_marker) {
    e.found = true;
    e.from_marker = true;
    e.T_c_h = connector_marker->T_c_m * T_m_h_;
  } else if (T_c_v) {
    e.found = true;
    e.T_c_h = handle_from_valve(*T_c_v, valve_angle_rad);
  }
  return e;
}

Eigen::Isometry3d MarkerDetector::handle_from_valve(const Eigen::Isometry3d& T_x_v,
                                                    double valve_angle_rad) const {
  // T_v_h is calibrated with the valve closed; the handle frame turns with it.
  return T_x_v * Eigen::AngleAxisd(-valve_angle_rad, Eigen::Vector3d::UnitZ()) * T_v_h_;
}

}  // namespace triton::perception
