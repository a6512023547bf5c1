#include "triton/calibration/mounting.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/calib3d.hpp>

#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"

namespace triton::calibration {
namespace {

Eigen::Isometry3d pose_of(const triton::config::PoseConfig& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = triton::geometry::rot_zyx(p.roll_rad(), p.pitch_rad(), p.yaw_rad());
  T.translation() = Eigen::Vector3d(p.x_m(), p.y_m(), p.z_m());
  return T;
}

}  // namespace

triton::config::CameraMount camera_mount_of(const Eigen::Isometry3d& T_b_c) {
  Eigen::Matrix3d nominal;
  nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(nominal.transpose() * T_b_c.linear());
  triton::config::CameraMount m;
  m.set_x_m(T_b_c.translation().x());
  m.set_y_m(T_b_c.translation().y());
  m.set_z_m(T_b_c.translation().z());
  m.set_roll_rad(rpy.x());
  m.set_pitch_rad(rpy.y());
  m.set_yaw_rad(rpy.z());
  return m;
}

MountingCalibrator::MountingCalibrator(const triton::config::CameraCalibrationConfig& config,
                                       const triton::config::CalibrationBoard& board,
                                       const triton::config::CalibrationJig& jig,
                                       const cv::Matx33d& k, const cv::Mat& dist)
    : cfg_(config), board_(board), k_(k), dist_(dist.clone()) {
  if (jig.board_b_size() == 0)
    throw std::invalid_argument("jig.board_b: no pose");
  if (!(k(0, 0) > 0 && k(1, 1) > 0))
    throw std::invalid_argument("camera: focal length must be > 0");
  for (const auto& p : jig.board_b())
    T_b_g_.push_back(pose_of(p));
  survey_m_ = jig.survey_sigma_m();
  survey_rad_ = jig.survey_sigma_rad();
}

const BoardView& MountingCalibrator::add(const std::string& name, const cv::Mat& image) {
  if (views_.size() >= T_b_g_.size())
    throw std::invalid_argument("view '" + name + "': the jig has only " +
                                std::to_string(T_b_g_.size()) + " poses");
  names_.push_back(name);
  views_.push_back(detect_board(board_, image));
  return views_.back();
}

MountingResult MountingCalibrator::calibrate() const {
  if (views_.size() != T_b_g_.size())
    throw CalibrationError(std::to_string(views_.size()) + " images for the jig's " +
                           std::to_string(T_b_g_.size()) + " poses (one image per pose, in order)");
  MountingResult r;
  std::vector<Eigen::Isometry3d> each;
  for (size_t i = 0; i < views_.size(); ++i) {
    const BoardView& v = views_[i];
    ViewVerdict vv = screen_view(names_[i], v, cfg_.min_corners());
    if (vv.reason.empty()) {
      cv::Mat rvec, tvec;
      cv::solvePnP(v.p_g_m, v.uv_px, cv::Mat(k_), dist_, rvec, tvec, false, cv::SOLVEPNP_IPPE);
      cv::solvePnPRefineLM(v.p_g_m, v.uv_px, cv::Mat(k_), dist_, rvec, tvec);
      std::vector<cv::Point2f> back;
      cv::projectPoints(v.p_g_m, rvec, tvec, cv::Mat(k_), dist_, back);
      double se = 0;
      for (size_t j = 0; j < back.size(); ++j) {
        const cv::Point2f d = back[j] - v.uv_px[j];
        se += d.dot(d);
      }
      vv.rms_px = std::sqrt(se / static_cast<double>(back.size()));
      vv.T_c_g = pose_of(rvec, tvec);
      if (vv.rms_px > cfg_.max_view_rms_px()) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "outlier: view RMS %.2f px (max %.2f)", vv.rms_px,
                      cfg_.max_view_rms_px());
        vv.reason = buf;
      } else {
        vv.reason = "ok";
        vv.used = true;
        each.push_back(T_b_g_[i] * vv.T_c_g.inverse());
      }
    }
    r.views.push_back(vv);
  }
  if (each.size() < 3)
    throw CalibrationError(std::to_string(each.size()) +
                           " jig poses with the board found (need 3)");
  // Chordal mean of the rotations, mean of the positions.
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& T : each) {
    sum += T.linear();
    mean += T.translation() / static_cast<double>(each.size());
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixU() * d * svd.matrixV().transpose();
  double sr = 0, sp = 0;
  for (const auto& T : each) {
    sr += std::pow(Eigen::AngleAxisd(T.linear() * R.transpose()).angle(), 2);
    sp += (T.translation() - mean).squaredNorm();
  }
  const double n = static_cast<double>(each.size());
  r.rotation_residual_rad = std::sqrt(sr / n);
  r.position_residual_m = std::sqrt(sp / n);
  // Per axis, of the mean: the spread over 3 axes and n - 1 degrees of freedom, over sqrt(n).
  // The jig's survey error is shared by every view: added, not averaged.
  r.rotation_sigma_rad = std::hypot(std::sqrt(sr / (3 * (n - 1))) / std::sqrt(n), survey_rad_);
  r.position_sigma_m = std::hypot(std::sqrt(sp / (3 * (n - 1))) / std::sqrt(n), survey_m_);
  r.T_b_c.linear() = R;
  r.T_b_c.translation() = mean;
  r.mount = camera_mount_of(r.T_b_c);
  r.views_used = static_cast<int>(each.size());
  return r;
}

}  // namespace triton::calibration
