#include "triton/calibration/calibration_files.hpp"

#include <google/protobuf/text_format.h>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "triton/calibration/heading_files.hpp"
#include "triton/config.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"

namespace triton::calibration {
namespace {

// Write `path` through `path`.tmp, renamed over it once `write(tmp)` has written and closed it:
// a failed write leaves the old file whole. `write` throws on failure.
template <class F>
void replace_file(const std::string& path, F&& write) {
  const std::string tmp = path + ".tmp";
  try {
    write(tmp);
  } catch (const std::exception& e) {
    std::remove(tmp.c_str());
    throw std::runtime_error("calibration file '" + path + "': " + e.what());
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("calibration file '" + path + "': cannot replace it");
  }
}

// An OpenCV YAML file through replace_file.
template <class F>
void write_yaml(const std::string& path, F&& body) {
  replace_file(path, [&](const std::string& tmp) {
    cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened())
      throw std::runtime_error("cannot open for writing");
    body(fs);
    fs.release();
  });
}

void provenance(cv::FileStorage& fs, const Provenance& p, const std::string& board) {
  fs.writeComment(" Written by " + p.tool + " from " + p.source + ".");
  fs.writeComment(" Board: " + board + ". Figures: docs/calibration.md.");
  fs << "calibration_date" << p.date;
  fs << "calibration_source" << p.source;
  fs << "calibration_board" << board;
}

// A protobuf text file through replace_file, the header's comment lines above the message.
void write_pbtxt(const std::string& path, const google::protobuf::Message& msg,
                 const std::string& header) {
  std::string text;
  google::protobuf::TextFormat::PrintToString(msg, &text);
  replace_file(path, [&](const std::string& tmp) {
    std::ofstream f(tmp);
    f << header << text;
    f.flush();
    if (!f)
      throw std::runtime_error("cannot write");
  });
}

}  // namespace

void write_camera_yaml(const std::string& path, const IntrinsicsResult& r, const Provenance& p) {
  write_yaml(path, [&](cv::FileStorage& fs) {
    provenance(fs, p, r.board);
    fs << "image_width" << r.image_size.width;
    fs << "image_height" << r.image_size.height;
    fs << "camera_matrix" << cv::Mat(r.k);
    fs << "distortion_coefficients" << distortion_row(r.dist);
    fs << "reprojection_rms_px" << r.rms_px;
    fs << "views_used" << r.views_used;
    fs << "views_offered" << static_cast<int>(r.views.size());
    fs.writeComment(" 1-sigma of fx fy cx cy (px) and k1 k2 p1 p2 k3 from the fit.");
    fs << "sigma_fx_fy_cx_cy_px"
       << cv::Mat(cv::Vec4d(r.sigma[0], r.sigma[1], r.sigma[2], r.sigma[3])).t();
    fs << "sigma_distortion" << cv::Mat(cv::Matx<double, 1, 5>(&r.sigma[4]));
  });
}

void write_stereo_yaml(const std::string& path, const StereoResult& r, const Provenance& p) {
  write_yaml(path, [&](cv::FileStorage& fs) {
    provenance(fs, p, r.left.board);
    fs.writeComment(" OpenCV's stereoCalibrate convention: p_right = R * p_left + T, metres.");
    fs << "image_width" << r.left.image_size.width;
    fs << "image_height" << r.left.image_size.height;
    fs << "K1" << cv::Mat(r.left.k);
    fs << "D1" << distortion_row(r.left.dist);
    fs << "K2" << cv::Mat(r.right.k);
    fs << "D2" << distortion_row(r.right.dist);
    fs << "R" << cv::Mat(r.r_r_l);
    fs << "T" << cv::Mat(r.t_r_l_m);
    fs << "reprojection_rms_px" << r.rms_px;
    fs << "left_reprojection_rms_px" << r.left.rms_px;
    fs << "right_reprojection_rms_px" << r.right.rms_px;
    fs << "pairs_used" << r.pairs_used;
    fs << "baseline_m" << cv::norm(r.t_r_l_m);
    fs << "baseline_sigma_m" << r.baseline_sigma_m;
    fs << "rotation_sigma_rad" << cv::Mat(r.rotation_sigma_rad).t();
    fs << "sigma_left_fx_fy_cx_cy_px"
       << cv::Mat(cv::Vec4d(r.left.sigma[0], r.left.sigma[1], r.left.sigma[2], r.left.sigma[3]))
              .t();
    fs << "sigma_right_fx_fy_cx_cy_px"
       << cv::Mat(cv::Vec4d(r.right.sigma[0], r.right.sigma[1], r.right.sigma[2], r.right.sigma[3]))
              .t();
  });
}

void write_mount_pbtxt(const std::string& path, const MountingResult& r, const Provenance& p) {
  triton::config::FrontCameraMount m;
  *m.mutable_mount() = r.mount;
  m.set_calibration_date(p.date);
  m.set_calibration_source(p.source);
  m.set_views(static_cast<uint32_t>(r.views_used));
  m.set_position_sigma_m(r.position_sigma_m);
  m.set_rotation_sigma_rad(r.rotation_sigma_rad);
  m.set_position_residual_m(r.position_residual_m);
  m.set_rotation_residual_rad(r.rotation_residual_rad);
  write_pbtxt(path, m,
              "# The front camera's mounting in B, written by " + p.tool + " from " + p.source +
                  ".\n# Schema: FrontCameraMount (proto/triton/config/calibration.proto); the "
                  "vehicle believes it\n# instead of nav/ekf.pbtxt's camera block. "
                  "docs/calibration.md.\n");
}

void write_dynamics_pbtxt(const std::string& path, triton::config::DynamicsCalibration d,
                          const Provenance& p) {
  d.set_calibration_date(p.date);
  d.set_calibration_source(p.source);
  write_pbtxt(path, d,
              "# The vehicle's dynamics as identified, written by " + p.tool + " from " + p.source +
                  ".\n# Schema: DynamicsCalibration (proto/triton/config/calibration.proto); the "
                  "vehicle's\n# controller uses it instead of control.pbtxt's model and thrust. "
                  "docs/calibration.md.\n");
}

DynamicsRecording read_dynamics_recording(const std::string& path) {
  namespace topics = triton::msg::topics;
  DynamicsRecording rec;
  auto add = [&](const auto& msg) { rec.add(msg); };
  triton::mcap::read_topics(path, triton::mcap::on(topics::kDvl, add),
                            triton::mcap::on(topics::kAhrs, add),
                            triton::mcap::on(topics::kThrusters, add));
  return rec;
}

cv::Mat image_of(const triton::hw::CameraImage& im) {
  const int w = static_cast<int>(im.width_px()), h = static_cast<int>(im.height_px());
  const auto& d = im.data();
  switch (im.encoding()) {
    case triton::hw::ENCODING_MONO8:
    case triton::hw::ENCODING_BGR8: {
      const int channels = im.encoding() == triton::hw::ENCODING_BGR8 ? 3 : 1;
      const size_t step = im.step_bytes() > 0 ? im.step_bytes() : static_cast<size_t>(w) * channels;
      if (w <= 0 || h <= 0 || step < static_cast<size_t>(w) * channels ||
          d.size() < step * static_cast<size_t>(h))
        return {};
      return cv::Mat(h, w, channels == 3 ? CV_8UC3 : CV_8UC1, const_cast<char*>(d.data()), step)
          .clone();
    }
    case triton::hw::ENCODING_JPEG:
    case triton::hw::ENCODING_PNG: {
      const cv::Mat bytes(1, static_cast<int>(d.size()), CV_8UC1, const_cast<char*>(d.data()));
      return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
    }
    default:
      return {};
  }
}

HandEyeRecordingSummary read_hand_eye_recording(const std::string& path, HandEyeCalibrator* cal) {
  namespace topics = triton::msg::topics;
  HandEyeRecordingSummary sum;
  // The stereo pair: a left image waits for the right one with its stamp.
  std::optional<triton::hw::CameraImage> left;
  auto image = [&](triton::hw::CameraImage msg) {
    if (msg.camera_id() == triton::common::CAMERA_STEREO_LEFT) {
      left = std::move(msg);
      return;
    }
    if (msg.camera_id() != triton::common::CAMERA_STEREO_RIGHT || !left ||
        std::abs(msg.header().stamp_s() - left->header().stamp_s()) > cal->pair_skew_s())
      return;
    ++sum.stereo_pairs;
    const double t = left->header().stamp_s();
    if (cal->wants_pair(t)) {
      const cv::Mat l = image_of(*left), r = image_of(msg);
      if (l.empty() || r.empty())
        throw std::runtime_error("recording '" + path + "': a stereo image at " +
                                 std::to_string(t) + " s does not decode (encoding " +
                                 std::to_string(static_cast<int>(left->encoding())) + ")");
      cal->add_pair(t, l, r);
      ++sum.pairs_decoded;
    }
    left.reset();
  };
  triton::mcap::read_topics(path,
                            triton::mcap::on(topics::kArmJoints,
                                             [&](const triton::hw::ArmJointState& msg) {
                                               cal->add(msg);
                                               ++sum.joint_states;
                                             }),
                            triton::mcap::on(topics::kArmCurrents,
                                             [&](const triton::hw::ArmMotorCurrents& msg) {
                                               cal->add(msg);
                                               ++sum.currents;
                                             }),
                            triton::mcap::on(topics::kCameraImage, image));
  return sum;
}

void write_hand_eye_pbtxt(const std::string& path, triton::config::HandEyeCalibration h,
                          const Provenance& p) {
  h.set_calibration_date(p.date);
  h.set_calibration_source(p.source);
  write_pbtxt(path, h,
              "# The arm against the stereo camera, written by " + p.tool + " from " + p.source +
                  ".\n# Schema: HandEyeCalibration (proto/triton/config/calibration.proto); the "
                  "vehicle compares\n# its on-line ARM_INIT calibration with it. "
                  "docs/calibration.md.\n");
}

CalibrationStamp read_calibration_stamp(const std::string& path) {
  CalibrationStamp s;
  s.file = path;
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ))
      throw std::runtime_error("cannot open");
  } catch (const std::exception& e) {
    throw std::runtime_error("calibration file '" + path + "': cannot read (" + e.what() + ")");
  }
  if (fs["calibration_date"].isString())
    s.date = static_cast<std::string>(fs["calibration_date"]);
  if (fs["reprojection_rms_px"].isReal() || fs["reprojection_rms_px"].isInt())
    s.residual = static_cast<double>(fs["reprojection_rms_px"]);
  return s;
}

std::optional<long> days_of(const std::string& iso) {
  int y = 0, m = 0, d = 0;
  char tail = 0;
  if (iso.size() != 10 || std::sscanf(iso.c_str(), "%4d-%2d-%2d%c", &y, &m, &d, &tail) != 3 ||
      m < 1 || m > 12 || d < 1 || d > 31)
    return std::nullopt;
  // Days from civil (proleptic Gregorian), 1970-01-01 = 0.
  y -= m <= 2 ? 1 : 0;
  const long era = (y >= 0 ? y : y - 399) / 400;
  const long yoe = y - era * 400;
  const long doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const long doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

std::string today_iso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

std::vector<std::string> calibration_warnings(const std::vector<CalibrationStamp>& stamps,
                                              const std::string& today, double max_age_days) {
  std::vector<std::string> w;
  const auto now = days_of(today);
  char buf[256];
  for (const auto& s : stamps) {
    if (!s.date) {
      w.push_back(s.file + ": no calibration_date: the drawing's values, not a calibration");
      continue;
    }
    const auto then = days_of(*s.date);
    if (!then) {
      w.push_back(s.file + ": calibration_date '" + *s.date + "' is not a YYYY-MM-DD date");
    } else if (now && static_cast<double>(*now - *then) > max_age_days) {
      std::snprintf(buf, sizeof buf, "%s: calibrated %s, %ld days ago (max %.0f)", s.file.c_str(),
                    s.date->c_str(), *now - *then, max_age_days);
      w.push_back(buf);
    } else if (now && *then > *now) {
      w.push_back(s.file + ": calibration_date " + *s.date + " is after today " + today);
    }
    if (s.max_residual > 0 && s.residual && *s.residual > s.max_residual) {
      std::snprintf(buf, sizeof buf, "%s: %s %.3f %s over its bound %.3f %s", s.file.c_str(),
                    s.residual_name.c_str(), *s.residual, s.residual_unit.c_str(), s.max_residual,
                    s.residual_unit.c_str());
      w.push_back(buf);
    }
  }
  return w;
}

std::vector<std::string> check_vehicle_calibrations(const std::string& root,
                                                    const std::string& today) {
  const auto cfg = triton::config::load<triton::config::CalibrationCheckConfig>(
      root + "/config/vehicle/calibration.pbtxt");
  auto front = read_calibration_stamp(root + "/config/vehicle/front_camera.yaml");
  front.max_residual = cfg.front_max_rms_px();
  auto stereo = read_calibration_stamp(root + "/config/vehicle/stereo_camera.yaml");
  stereo.max_residual = cfg.stereo_max_rms_px();
  std::vector<CalibrationStamp> stamps{front, stereo};
  const std::string mount_file = root + "/config/vehicle/front_camera_mount.pbtxt";
  if (std::ifstream(mount_file).good()) {
    const auto m = triton::config::load<triton::config::FrontCameraMount>(mount_file);
    CalibrationStamp st;
    st.file = mount_file;
    st.date = m.calibration_date();
    stamps.push_back(st);
  }
  const std::string dyn_file = root + "/config/vehicle/dynamics.pbtxt";
  if (std::ifstream(dyn_file).good()) {
    const auto d = triton::config::load<triton::config::DynamicsCalibration>(dyn_file);
    CalibrationStamp st;
    st.file = dyn_file;
    st.date = d.calibration_date();
    double worst = 0;
    for (const auto& f : d.fit())
      worst = std::max(worst, f.fit_ratio());
    st.residual = worst;
    st.max_residual = cfg.dynamics_max_fit_ratio();
    st.residual_name = "worst axis fit ratio";
    st.residual_unit = "";
    stamps.push_back(st);
  }
  const std::string he_file = root + "/config/vehicle/hand_eye.pbtxt";
  if (std::ifstream(he_file).good()) {
    const auto h = triton::config::load<triton::config::HandEyeCalibration>(he_file);
    CalibrationStamp st;
    st.file = he_file;
    st.date = h.calibration_date();
    st.residual = h.rms_m() * 1e3;
    st.max_residual = cfg.hand_eye_max_rms_m() * 1e3;
    st.residual_name = "marker-centre RMS";
    st.residual_unit = "mm";
    stamps.push_back(st);
  }
  const std::string alignment_file = root + kSensorAlignmentFile;
  if (std::ifstream(alignment_file).good())
    stamps.push_back(alignment_stamp(alignment_file, cfg));
  return calibration_warnings(stamps, today, cfg.max_age_days());
}

}  // namespace triton::calibration
