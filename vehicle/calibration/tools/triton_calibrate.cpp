// triton-calibrate: the vehicle's calibrations from board images (a folder of real images, or
// the simulated tank day's) and its dynamics from a recording. Writes the files the vehicle reads,
// with their residuals, uncertainty and date; writes nothing when a calibration cannot be made.
//   triton-calibrate intrinsics --config front.pbtxt --images DIR|FILES... --out front_camera.yaml
//   triton-calibrate stereo --config stereo.pbtxt --left DIR|FILES... --right DIR|FILES... --out S
//   triton-calibrate mounting --board B --config C --jig J --camera front_camera.yaml --images DIR
//                    --out front_camera_mount.pbtxt
//   triton-calibrate dynamics --config dynamics.pbtxt --control control.pbtxt --recording R.mcap
//                    --out config/vehicle/dynamics.pbtxt
//   triton-calibrate hand-eye --config hand_eye.pbtxt --root DIR --recording R.mcap
//                    --out config/vehicle/hand_eye.pbtxt
//   triton-calibrate heading --config heading.pbtxt --nav nav/ekf.pbtxt [--mount M.pbtxt]
//                    --recording R.mcap --out config/vehicle/sensor_alignment.pbtxt
//   triton-calibrate compare --calibration A.yaml|A.pbtxt --against B.yaml|B.pbtxt
//   triton-calibrate check --root DIR
// Exit status: 0 done, 1 check found warnings, 2 bad input or a calibration that cannot be made.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>

#include "calibrate_heading.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/calibration/hand_eye.hpp"
#include "triton/calibration/mounting.hpp"
#include "triton/cli.hpp"
#include "triton/config.hpp"
#include "triton/config/arm.pb.h"
#include "triton/geometry.hpp"
#include "triton/json.hpp"

namespace fs = std::filesystem;
namespace tc = triton::calibration;
using triton::json::number;
using triton::json::quote;

namespace {

struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Files named directly, and every .png / .jpg / .jpeg / .bmp / .tif of a folder, sorted by name.
std::vector<std::string> image_files(const std::vector<std::string>& args, const char* what) {
  std::vector<std::string> out;
  for (const auto& a : args) {
    std::error_code ec;
    if (fs::is_directory(a, ec)) {
      std::vector<std::string> here;
      for (const auto& e : fs::directory_iterator(a)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (e.is_regular_file() &&
            (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif"))
          here.push_back(e.path().string());
      }
      std::sort(here.begin(), here.end());
      if (here.empty())
        throw BadInput(std::string("--") + what + " " + a + ": no images in the folder");
      out.insert(out.end(), here.begin(), here.end());
    } else if (fs::is_regular_file(a, ec)) {
      out.push_back(a);
    } else {
      throw BadInput(std::string("--") + what + " " + a + ": no such file or folder");
    }
  }
  return out;
}

cv::Mat read_image(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty())
    throw BadInput(path + ": not an image OpenCV can read");
  return m;
}

std::string name_of(const std::string& path) {
  return fs::path(path).filename().string();
}

void check_out(const std::string& out) {
  const fs::path p(out);
  std::error_code ec;
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec))
    throw BadInput("--out " + out + ": folder " + dir.string() + " does not exist");
}

std::string views_text(const tc::IntrinsicsResult& r) {
  std::ostringstream os;
  char buf[256];
  for (const auto& v : r.views) {
    std::snprintf(buf, sizeof buf,
                  "  %-28s %-4s corners %3d  edge %4.1f px  tilt %4.0f deg  rms %5.3f px  %s\n",
                  v.name.c_str(), v.used ? "used" : "out", v.corners, v.edge_width_px, v.tilt_deg,
                  v.rms_px, v.used ? "" : v.reason.c_str());
    os << buf;
  }
  return os.str();
}

std::string camera_text(const char* label, const tc::IntrinsicsResult& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s: %d of %zu views used, RMS %.3f px\n"
                "  fx %.2f +- %.2f  fy %.2f +- %.2f  cx %.2f +- %.2f  cy %.2f +- %.2f px\n"
                "  k1 %.4f +- %.4f  k2 %.4f +- %.4f  p1 %.5f  p2 %.5f  k3 %.4f\n",
                label, r.views_used, r.views.size(), r.rms_px, r.k(0, 0), r.sigma[0], r.k(1, 1),
                r.sigma[1], r.k(0, 2), r.sigma[2], r.k(1, 2), r.sigma[3], r.dist[0], r.sigma[4],
                r.dist[1], r.sigma[5], r.dist[2], r.dist[3], r.dist[4]);
  return buf;
}

std::string camera_json(const tc::IntrinsicsResult& r) {
  std::ostringstream os;
  os << "{\"image_size\": [" << r.image_size.width << ", " << r.image_size.height << "]"
     << ", \"rms_px\": " << number(r.rms_px) << ", \"views_used\": " << r.views_used
     << ", \"fx_fy_cx_cy_px\": [" << number(r.k(0, 0)) << ", " << number(r.k(1, 1)) << ", "
     << number(r.k(0, 2)) << ", " << number(r.k(1, 2)) << "], \"distortion\": [";
  for (int i = 0; i < 5; ++i)
    os << (i ? ", " : "") << number(r.dist[i]);
  os << "], \"sigma\": [";
  for (int i = 0; i < 9; ++i)
    os << (i ? ", " : "") << number(r.sigma[i]);
  os << "], \"views\": [";
  for (size_t i = 0; i < r.views.size(); ++i) {
    const auto& v = r.views[i];
    os << (i ? ", " : "") << "{\"name\": " << quote(v.name)
       << ", \"used\": " << (v.used ? "true" : "false") << ", \"reason\": " << quote(v.reason)
       << ", \"corners\": " << v.corners << ", \"edge_width_px\": " << number(v.edge_width_px)
       << ", \"tilt_deg\": " << number(v.tilt_deg) << ", \"rms_px\": " << number(v.rms_px) << "}";
  }
  os << "]}";
  return os.str();
}

template <class T>
T load_config(const std::string& path) {
  try {
    return triton::config::load<T>(path);
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }
}

tc::Provenance provenance(const std::string& tool, const std::string& source,
                          const std::string& date) {
  if (!tc::days_of(date))
    throw BadInput("--date '" + date + "': not a YYYY-MM-DD date");
  return {date, source, tool};
}

// "DIR/ (13 images, left01.jpg ... left14.jpg)" when the images share a folder.
std::string source_of(const std::vector<std::string>& files) {
  if (files.empty())
    return "no images";
  const fs::path dir = fs::path(files.front()).parent_path();
  const bool one_dir = std::all_of(files.begin(), files.end(), [&](const std::string& f) {
    return fs::path(f).parent_path() == dir;
  });
  const std::string n = std::to_string(files.size()) + " images, " + name_of(files.front()) +
                        (files.size() > 1 ? " ... " + name_of(files.back()) : "");
  return one_dir ? dir.string() + "/ (" + n + ")" : n;
}

int run_intrinsics(const std::string& config, const std::string& board,
                   const std::vector<std::string>& images, const std::string& out,
                   const std::string& date, bool json) {
  const auto cfg = load_config<triton::config::CameraCalibrationConfig>(config);
  const auto bcfg = load_config<triton::config::CalibrationBoard>(board);
  check_out(out);
  const auto files = image_files(images, "images");
  const auto prov = provenance("triton-calibrate intrinsics", source_of(files), date);
  std::unique_ptr<tc::IntrinsicsCalibrator> cal;
  try {
    cal = std::make_unique<tc::IntrinsicsCalibrator>(cfg, bcfg);
  } catch (const std::invalid_argument& e) {
    throw BadInput(board + ": " + e.what());
  }
  for (const auto& f : files) {
    try {
      cal->add(name_of(f), read_image(f));
    } catch (const std::invalid_argument& e) {
      throw BadInput(e.what());
    }
  }
  tc::IntrinsicsResult r;
  try {
    r = cal->calibrate();
  } catch (const tc::CalibrationError& e) {
    throw BadInput(std::string("cannot calibrate (") + out + " left as it was): " + e.what());
  }
  tc::write_camera_yaml(out, r, prov);
  if (json) {
    std::cout << "{\"out\": " << quote(out) << ", \"camera\": " << camera_json(r) << "}\n";
  } else {
    std::cout << views_text(r) << camera_text("camera", r) << "wrote " << out << "\n";
  }
  return 0;
}

int run_stereo(const std::string& config, const std::string& board,
               const std::vector<std::string>& left, const std::vector<std::string>& right,
               const std::string& out, const std::string& date, bool json) {
  const auto cfg = load_config<triton::config::StereoCalibrationConfig>(config);
  const auto bcfg = load_config<triton::config::CalibrationBoard>(board);
  check_out(out);
  const auto lf = image_files(left, "left"), rf = image_files(right, "right");
  const auto prov =
      provenance("triton-calibrate stereo", source_of(lf) + " and " + source_of(rf), date);
  if (lf.size() != rf.size())
    throw BadInput(std::to_string(lf.size()) + " left images but " + std::to_string(rf.size()) +
                   " right images: the pairs are taken in name order and must match");
  std::unique_ptr<tc::StereoCalibrator> cal;
  try {
    cal = std::make_unique<tc::StereoCalibrator>(cfg, bcfg);
  } catch (const std::invalid_argument& e) {
    throw BadInput(board + ": " + e.what());
  }
  for (size_t i = 0; i < lf.size(); ++i) {
    try {
      cal->add(name_of(lf[i]) + "|" + name_of(rf[i]), read_image(lf[i]), read_image(rf[i]));
    } catch (const std::invalid_argument& e) {
      throw BadInput(e.what());
    }
  }
  tc::StereoResult r;
  try {
    r = cal->calibrate();
  } catch (const tc::CalibrationError& e) {
    throw BadInput(std::string("cannot calibrate (") + out + " left as it was): " + e.what());
  }
  tc::write_stereo_yaml(out, r, prov);
  const double b = cv::norm(r.t_r_l_m);
  if (json) {
    std::cout << "{\"out\": " << quote(out) << ", \"left\": " << camera_json(r.left)
              << ", \"right\": " << camera_json(r.right) << ", \"rms_px\": " << number(r.rms_px)
              << ", \"pairs_used\": " << r.pairs_used << ", \"t_r_l_m\": [" << number(r.t_r_l_m[0])
              << ", " << number(r.t_r_l_m[1]) << ", " << number(r.t_r_l_m[2])
              << "], \"baseline_m\": " << number(b)
              << ", \"baseline_sigma_m\": " << number(r.baseline_sigma_m)
              << ", \"rotation_sigma_rad\": [" << number(r.rotation_sigma_rad[0]) << ", "
              << number(r.rotation_sigma_rad[1]) << ", " << number(r.rotation_sigma_rad[2])
              << "]}\n";
  } else {
    char buf[256];
    std::snprintf(
        buf, sizeof buf,
        "pair: %d pairs used, RMS %.3f px, baseline %.5f +- %.5f m, T [%.5f %.5f %.5f] m\n",
        r.pairs_used, r.rms_px, b, r.baseline_sigma_m, r.t_r_l_m[0], r.t_r_l_m[1], r.t_r_l_m[2]);
    std::cout << camera_text("left", r.left) << camera_text("right", r.right) << buf;
    for (const auto& p : r.pairs_left_out)
      std::cout << "  left out " << p << "\n";
    std::cout << "wrote " << out << "\n";
  }
  return 0;
}

int run_mounting(const std::string& config, const std::string& board, const std::string& jig,
                 const std::string& camera, const std::vector<std::string>& images,
                 const std::string& out, const std::string& date, bool json) {
  const auto cfg = load_config<triton::config::CameraCalibrationConfig>(config);
  const auto bcfg = load_config<triton::config::CalibrationBoard>(board);
  const auto jcfg = load_config<triton::config::CalibrationJig>(jig);
  check_out(out);
  cv::FileStorage cam;
  try {
    if (!cam.open(camera, cv::FileStorage::READ))
      throw std::runtime_error("cannot open");
  } catch (const std::exception& e) {
    throw BadInput("--camera " + camera + ": cannot read (" + e.what() + ")");
  }
  cv::Mat k, d;
  cam["camera_matrix"] >> k;
  cam["distortion_coefficients"] >> d;
  if (k.rows != 3 || k.cols != 3)
    throw BadInput("--camera " + camera + ": no 3x3 camera_matrix");
  k.convertTo(k, CV_64F);
  if (!d.empty())
    d.convertTo(d, CV_64F);
  const auto files = image_files(images, "images");
  const auto prov = provenance("triton-calibrate mounting", source_of(files), date);
  std::unique_ptr<tc::MountingCalibrator> cal;
  try {
    cal = std::make_unique<tc::MountingCalibrator>(cfg, bcfg, jcfg, cv::Matx33d(k), d);
  } catch (const std::invalid_argument& e) {
    throw BadInput(jig + ": " + e.what());
  }
  for (const auto& f : files) {
    try {
      cal->add(name_of(f), read_image(f));
    } catch (const std::invalid_argument& e) {
      throw BadInput(e.what());
    }
  }
  tc::MountingResult r;
  try {
    r = cal->calibrate();
  } catch (const tc::CalibrationError& e) {
    throw BadInput(std::string("cannot calibrate (") + out + " left as it was): " + e.what());
  }
  tc::write_mount_pbtxt(out, r, prov);
  const auto& m = r.mount;
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "mount: %d of %zu jig poses, position [%.4f %.4f %.4f] m +- %.4f, rotation after "
                "the nominal mount [%.3f %.3f %.3f] deg +- %.3f; residuals %.4f m %.3f deg\n",
                r.views_used, r.views.size(), m.x_m(), m.y_m(), m.z_m(), r.position_sigma_m,
                m.roll_rad() * 180 / CV_PI, m.pitch_rad() * 180 / CV_PI, m.yaw_rad() * 180 / CV_PI,
                r.rotation_sigma_rad * 180 / CV_PI, r.position_residual_m,
                r.rotation_residual_rad * 180 / CV_PI);
  if (json) {
    std::cout << "{\"out\": " << quote(out) << ", \"views_used\": " << r.views_used
              << ", \"position_b_m\": [" << number(m.x_m()) << ", " << number(m.y_m()) << ", "
              << number(m.z_m()) << "], \"rpy_rad\": [" << number(m.roll_rad()) << ", "
              << number(m.pitch_rad()) << ", " << number(m.yaw_rad())
              << "], \"position_sigma_m\": " << number(r.position_sigma_m)
              << ", \"rotation_sigma_rad\": " << number(r.rotation_sigma_rad) << "}\n";
  } else {
    for (const auto& v : r.views)
      std::cout << "  " << v.name << (v.used ? " used" : " out: " + v.reason) << "\n";
    std::cout << buf << "wrote " << out << "\n";
  }
  return 0;
}

// The model's parameters by name, for printing and comparing.
std::vector<std::pair<const char*, double>> model_terms(
    const triton::config::VehicleModelConfig& m) {
  return {{"mu_kg", m.mu_kg()},
          {"mv_kg", m.mv_kg()},
          {"mw_kg", m.mw_kg()},
          {"ir_kgm2", m.ir_kgm2()},
          {"w_minus_b_n", m.w_minus_b_n()},
          {"xu", m.xu()},
          {"xuu", m.xuu()},
          {"yv", m.yv()},
          {"yvv", m.yvv()},
          {"zw", m.zw()},
          {"zww", m.zww()},
          {"nr", m.nr()},
          {"nrr", m.nrr()}};
}

int run_dynamics(const std::string& config, const std::string& control,
                 const std::string& recording, const std::string& out, const std::string& date,
                 bool json) {
  const auto cfg = load_config<triton::config::DynamicsIdentificationConfig>(config);
  const auto ccfg = load_config<triton::config::ControlConfig>(control);
  check_out(out);
  const auto prov = provenance("triton-calibrate dynamics", recording, date);
  tc::DynamicsRecording rec;
  try {
    rec = tc::read_dynamics_recording(recording);
  } catch (const std::exception& e) {
    throw BadInput(std::string("--recording: ") + e.what());
  }
  std::unique_ptr<tc::DynamicsIdentifier> id;
  try {
    id = std::make_unique<tc::DynamicsIdentifier>(cfg, ccfg);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  triton::config::DynamicsCalibration d;
  try {
    d = id->identify(rec);
  } catch (const tc::CalibrationError& e) {
    throw BadInput(std::string("cannot identify (") + out + " left as it was): " + recording +
                   ": " + e.what());
  }
  tc::write_dynamics_pbtxt(out, d, prov);
  if (json) {
    std::cout << "{\"out\": " << quote(out) << ", \"duration_s\": " << number(d.duration_s())
              << ", \"model\": {";
    bool first = true;
    for (const auto& [name, v] : model_terms(d.model())) {
      std::cout << (first ? "" : ", ") << quote(name) << ": " << number(v);
      first = false;
    }
    std::cout << "}, \"thrusters\": [";
    for (int i = 0; i < d.thruster_size(); ++i) {
      const auto& t = d.thruster(i);
      std::cout << (i ? ", " : "") << "{\"name\": " << quote(t.name())
                << ", \"max_thrust_n\": " << number(t.max_thrust_n())
                << ", \"reverse_ratio\": " << number(t.reverse_ratio()) << "}";
    }
    std::cout << "], \"fit_ratio\": [";
    for (int i = 0; i < d.fit_size(); ++i)
      std::cout << (i ? ", " : "") << number(d.fit(i).fit_ratio());
    std::cout << "]}\n";
    return 0;
  }
  std::printf("recording %s: %.0f s\n", recording.c_str(), d.duration_s());
  for (const auto& f : d.fit()) {
    std::printf(
        "  %-5s %4u windows, residual %.4f (fit ratio %.3f); sigma mass %.1f %%, "
        "linear %.1f %%, quadratic %.1f %%",
        f.axis().c_str(), f.windows(), f.residual_rms(), f.fit_ratio(), 100 * f.mass_sigma_rel(),
        100 * f.linear_sigma_rel(), 100 * f.quadratic_sigma_rel());
    if (f.has_offset())
      std::printf("; offset %+.2f %s", f.offset(), f.axis() == "yaw" ? "N m" : "N");
    std::printf("\n");
  }
  for (const auto& [name, v] : model_terms(d.model()))
    std::printf("  %-12s %10.3f  (drawing %10.3f)\n", name, v, [&, n = std::string(name)] {
      for (const auto& [n2, v2] : model_terms(ccfg.model()))
        if (n == n2)
          return v2;
      return 0.0;
    }());
  for (const auto& t : d.thruster())
    std::printf("  %-16s forward %6.2f N +- %.2f, reverse ratio %.3f %s\n", t.name().c_str(),
                t.max_thrust_n(), t.max_thrust_sigma_n(), t.reverse_ratio(),
                t.reverse_fitted() ? "(fitted)" : "(the drawing's: not flown in reverse)");
  std::cout << "wrote " << out << "\n";
  return 0;
}

int run_hand_eye(const std::string& config, const std::string& root, const std::string& recording,
                 const std::string& out, const std::string& date, bool json) {
  const auto cfg = load_config<triton::config::HandEyeCalibrationConfig>(config);
  const auto arm = load_config<triton::config::ArmConfig>(root + "/config/vehicle/arm/arm.pbtxt");
  const auto marker = load_config<triton::config::MarkerDetectorConfig>(
      root + "/config/vehicle/perception/marker_detector.pbtxt");
  triton::perception::StereoModel stereo;
  try {
    stereo = triton::perception::load_stereo_yaml(root + "/config/vehicle/stereo_camera.yaml");
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }
  check_out(out);
  const auto prov = provenance("triton-calibrate hand-eye", recording, date);
  std::unique_ptr<tc::HandEyeCalibrator> cal;
  try {
    cal = std::make_unique<tc::HandEyeCalibrator>(cfg, arm, marker, stereo);
  } catch (const std::invalid_argument& e) {
    throw BadInput(config + ": " + e.what());
  }
  tc::HandEyeRecordingSummary sum;
  try {
    sum = tc::read_hand_eye_recording(recording, cal.get());
  } catch (const std::exception& e) {
    throw BadInput(std::string("--recording: ") + e.what());
  }
  tc::HandEyeResult r;
  try {
    r = cal->calibrate();
  } catch (const tc::CalibrationError& e) {
    throw BadInput(std::string("cannot calibrate (") + out + " left as it was): " + recording +
                   ": " + e.what());
  }
  tc::write_hand_eye_pbtxt(out, tc::hand_eye_message(r), prov);
  const Eigen::Vector3d t = r.T_a_c.translation();
  const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(r.T_a_c.linear());
  if (json) {
    std::cout << "{\"out\": " << quote(out) << ", \"t_a_c_m\": [" << number(t.x()) << ", "
              << number(t.y()) << ", " << number(t.z()) << "], \"rpy_a_c_rad\": [" << number(rpy(0))
              << ", " << number(rpy(1)) << ", " << number(rpy(2)) << "], \"joint_offset_rad\": [";
    for (int j = 0; j < 4; ++j)
      std::cout << (j ? ", " : "") << number(r.joint_offset_rad(j));
    std::cout << "], \"length_correction_m\": [" << number(r.length_correction_m(0)) << ", "
              << number(r.length_correction_m(1)) << ", " << number(r.length_correction_m(2))
              << "], \"rms_m\": " << number(r.rms_m) << ", \"samples\": " << r.samples
              << ", \"poses\": " << r.poses << ", \"refined\": " << (r.refined ? "true" : "false")
              << "}\n";
    return 0;
  }
  std::printf(
      "recording %s: %.0f s, %d joint states, %d stereo pairs (%d decoded), homed at %.1f s\n",
      recording.c_str(), r.duration_s, sum.joint_states, sum.stereo_pairs, sum.pairs_decoded,
      r.homed_s);
  std::printf("  %d samples at %d poses (%d pairs without the marker in both images)\n", r.samples,
              r.poses, cal->pairs_without_marker());
  std::printf("  T_a_c: t %.4f %.4f %.4f m, rpy %.3f %.3f %.3f deg\n", t.x(), t.y(), t.z(),
              rpy(0) * 180 / M_PI, rpy(1) * 180 / M_PI, rpy(2) * 180 / M_PI);
  std::printf("  joint offsets beyond homing %.2f %.2f %.2f mrad; lengths %+.2f %+.2f %+.2f mm%s\n",
              1e3 * r.joint_offset_rad(0), 1e3 * r.joint_offset_rad(1), 1e3 * r.joint_offset_rad(2),
              1e3 * r.length_correction_m(0), 1e3 * r.length_correction_m(1),
              1e3 * r.length_correction_m(2),
              r.refined ? "" : " (the rigid fit alone: the refinement was refused)");
  std::printf("  marker-centre RMS %.2f mm\n", 1e3 * r.rms_m);
  std::cout << "wrote " << out << "\n";
  return 0;
}

// Two hand-eye files side by side: a against b.
int compare_hand_eye(const std::string& a_path, const std::string& b_path,
                     const std::string& root) {
  const auto arm = load_config<triton::config::ArmConfig>(root + "/config/vehicle/arm/arm.pbtxt");
  const auto a = tc::hand_eye_of(load_config<triton::config::HandEyeCalibration>(a_path));
  const auto b = tc::hand_eye_of(load_config<triton::config::HandEyeCalibration>(b_path));
  std::printf("%s against %s\n", a_path.c_str(), b_path.c_str());
  const Eigen::Vector3d dt = a.T_a_c.translation() - b.T_a_c.translation();
  const Eigen::AngleAxisd aa(a.T_a_c.linear() * b.T_a_c.linear().transpose());
  const Eigen::Vector3d w_a = aa.angle() * aa.axis();  // the rotation difference in A, rad
  std::printf("  T_a_c: %.2f mm (%+.2f %+.2f %+.2f), rotation %.3f deg (in A: %+.3f %+.3f %+.3f)\n",
              1e3 * dt.norm(), 1e3 * dt.x(), 1e3 * dt.y(), 1e3 * dt.z(), aa.angle() * 180 / M_PI,
              w_a.x() * 180 / M_PI, w_a.y() * 180 / M_PI, w_a.z() * 180 / M_PI);
  const auto zero_a = a.homing_zero_rad + a.joint_offset_rad,
             zero_b = b.homing_zero_rad + b.joint_offset_rad;
  // The slew's offset and T_a_c's rotation about z_A are one motion (the slew turns the arm
  // about z_A): what the marker and the camera fix is Rz(-slew offset) T_a_c. Its difference:
  const Eigen::Isometry3d S_a =
                              Eigen::AngleAxisd(-a.joint_offset_rad(0), Eigen::Vector3d::UnitZ()) *
                              a.T_a_c,
                          S_b =
                              Eigen::AngleAxisd(-b.joint_offset_rad(0), Eigen::Vector3d::UnitZ()) *
                              b.T_a_c;
  const Eigen::Vector3d ds = S_a.translation() - S_b.translation();
  std::printf("  slew-aligned T_a_c: %.2f mm, rotation %.3f deg\n", 1e3 * ds.norm(),
              Eigen::AngleAxisd(S_a.linear() * S_b.linear().transpose()).angle() * 180 / M_PI);
  std::printf("  joint zeros (homing + offset; one recording's): %+.2f %+.2f %+.2f mrad\n",
              1e3 * (zero_a(0) - zero_b(0)), 1e3 * (zero_a(1) - zero_b(1)),
              1e3 * (zero_a(2) - zero_b(2)));
  const Eigen::Vector3d dl = a.length_correction_m - b.length_correction_m;
  std::printf("  lengths: %+.2f %+.2f %+.2f mm\n", 1e3 * dl(0), 1e3 * dl(1), 1e3 * dl(2));
  const auto g = tc::hand_eye_agreement(a, b, arm);
  std::printf(
      "  the gripper marker in the camera at the %d calibration poses: RMS %.2f mm, max "
      "%.2f mm\n",
      g.poses, 1e3 * g.rms_m, 1e3 * g.max_m);
  return 0;
}

// Two dynamics files side by side, relative differences of a against b.
int compare_dynamics(const std::string& a_path, const std::string& b_path) {
  const auto a = load_config<triton::config::DynamicsCalibration>(a_path);
  const auto b = load_config<triton::config::DynamicsCalibration>(b_path);
  std::printf("%s against %s\n", a_path.c_str(), b_path.c_str());
  const auto ta = model_terms(a.model()), tb = model_terms(b.model());
  double worst = 0;
  for (std::size_t i = 0; i < ta.size(); ++i) {
    const double rel = tb[i].second != 0 ? ta[i].second / tb[i].second - 1 : 0.0;
    worst = std::max(worst, std::abs(rel));
    std::printf("  %-12s %10.3f against %10.3f  %+6.1f %%\n", ta[i].first, ta[i].second,
                tb[i].second, 100 * rel);
  }
  if (a.thruster_size() != b.thruster_size())
    throw BadInput(a_path + " lists " + std::to_string(a.thruster_size()) + " thrusters, " +
                   b_path + " " + std::to_string(b.thruster_size()));
  for (int i = 0; i < a.thruster_size(); ++i) {
    const auto &x = a.thruster(i), &y = b.thruster(i);
    std::printf("  %-16s forward %+6.1f %%  reverse ratio %+6.1f %%\n", x.name().c_str(),
                100 * (x.max_thrust_n() / y.max_thrust_n() - 1),
                100 * (x.reverse_ratio() / y.reverse_ratio() - 1));
  }
  std::printf("largest model difference %.1f %%\n", 100 * worst);
  return 0;
}

int run_check(const std::string& root, const std::string& today) {
  if (!tc::days_of(today))
    throw BadInput("--today '" + today + "': not a YYYY-MM-DD date");
  const auto w = tc::check_vehicle_calibrations(root, today);
  for (const auto& s : w)
    std::cout << "warning: " << s << "\n";
  if (w.empty())
    std::cout << "calibrations current\n";
  return w.empty() ? 0 : 1;
}

// Two calibration files of one camera (or pair) side by side: a new calibration against an
// old one, or the simulated day's result against the simulator's truth.
int run_compare(const std::string& a_path, const std::string& b_path, const std::string& root) {
  if (fs::path(a_path).extension() == ".pbtxt") {
    // A hand-eye file when it parses as one, else a dynamics file.
    bool hand_eye = true;
    try {
      triton::config::load<triton::config::HandEyeCalibration>(a_path);
    } catch (const std::exception&) {
      hand_eye = false;
    }
    return hand_eye ? compare_hand_eye(a_path, b_path, root) : compare_dynamics(a_path, b_path);
  }
  cv::FileStorage a, b;
  for (auto [fs, p] : {std::pair{&a, &a_path}, std::pair{&b, &b_path}}) {
    try {
      if (!fs->open(*p, cv::FileStorage::READ))
        throw std::runtime_error("cannot open");
    } catch (const std::exception& e) {
      throw BadInput(*p + ": cannot read (" + e.what() + ")");
    }
  }
  auto mat = [](cv::FileStorage& fs, const std::string& path, const char* key) {
    cv::Mat m;
    fs[key] >> m;
    if (m.empty())
      throw BadInput(path + ": no " + key);
    m.convertTo(m, CV_64F);
    return m;
  };
  auto camera = [&](const char* label, const char* kk, const char* dk) {
    const cv::Mat ka = mat(a, a_path, kk), kb = mat(b, b_path, kk);
    const cv::Mat da = mat(a, a_path, dk).reshape(1, 1), db = mat(b, b_path, dk).reshape(1, 1);
    std::printf("%s: fx %+.3f %%  fy %+.3f %%  cx %+.2f px  cy %+.2f px  k1 %+.4f  k2 %+.4f\n",
                label, 100 * (ka.at<double>(0, 0) / kb.at<double>(0, 0) - 1),
                100 * (ka.at<double>(1, 1) / kb.at<double>(1, 1) - 1),
                ka.at<double>(0, 2) - kb.at<double>(0, 2),
                ka.at<double>(1, 2) - kb.at<double>(1, 2), da.at<double>(0) - db.at<double>(0),
                da.at<double>(1) - db.at<double>(1));
  };
  std::printf("%s against %s\n", a_path.c_str(), b_path.c_str());
  if (!a["camera_matrix"].empty()) {
    camera("camera", "camera_matrix", "distortion_coefficients");
    return 0;
  }
  camera("left", "K1", "D1");
  camera("right", "K2", "D2");
  const cv::Mat ta = mat(a, a_path, "T"), tb = mat(b, b_path, "T");
  const cv::Mat ra = mat(a, a_path, "R"), rb = mat(b, b_path, "R");
  cv::Mat w;
  cv::Rodrigues(ra * rb.t(), w);
  std::printf("pair: baseline %+.3f %% (%+.3f mm)  rotation %.4f deg\n",
              100 * (cv::norm(ta) / cv::norm(tb) - 1), 1e3 * (cv::norm(ta) - cv::norm(tb)),
              cv::norm(w) * 180 / CV_PI);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"triton-calibrate: the vehicle's calibrations from board images"};
  app.require_subcommand(1);
  std::string config, board, out, root = ".", date = tc::today_iso(), today = tc::today_iso();
  std::vector<std::string> images, left, right;
  bool json = false;
  auto* in = app.add_subcommand("intrinsics", "one camera's intrinsics and distortion");
  in->add_option("--board", board, "CalibrationBoard: the board in the images")->required();
  in->add_option("--config", config, "CameraCalibrationConfig: limits and distortion model")
      ->required();
  in->add_option("--images", images, "folders or image files of the board")->required();
  in->add_option("--out", out, "OpenCV calibration YAML to write")->required();
  in->add_option("--date", date, "calibration date, YYYY-MM-DD (default today)");
  in->add_flag("--json", json, "print one JSON object");
  auto* st = app.add_subcommand("stereo", "a stereo pair: intrinsics, rotation and baseline");
  st->add_option("--board", board, "CalibrationBoard: the board in the images")->required();
  st->add_option("--config", config, "StereoCalibrationConfig")->required();
  st->add_option("--left", left, "folders or image files, left camera")->required();
  st->add_option("--right", right, "folders or image files, right camera")->required();
  st->add_option("--out", out, "stereo YAML to write (K1 D1 K2 D2 R T)")->required();
  st->add_option("--date", date, "calibration date, YYYY-MM-DD (default today)");
  st->add_flag("--json", json, "print one JSON object");
  std::string jig, camera;
  auto* mt = app.add_subcommand("mounting", "the front camera's mounting from a jig's board views");
  mt->add_option("--board", board, "CalibrationBoard: the board on the jig")->required();
  mt->add_option("--config", config, "CameraCalibrationConfig: limits")->required();
  mt->add_option("--jig", jig, "CalibrationJig: the board's surveyed poses in B")->required();
  mt->add_option("--camera", camera, "the camera's calibrated intrinsics (YAML)")->required();
  mt->add_option("--images", images, "one image per jig pose, in the jig's order")->required();
  mt->add_option("--out", out, "FrontCameraMount pbtxt to write")->required();
  mt->add_option("--date", date, "calibration date, YYYY-MM-DD (default today)");
  mt->add_flag("--json", json, "print one JSON object");
  std::string control, recording;
  auto* dy = app.add_subcommand("dynamics", "the model of eqs. 8-11 and the thrusters from a run");
  dy->add_option("--config", config, "DynamicsIdentificationConfig: windows and checks")
      ->required();
  dy->add_option("--control", control, "ControlConfig: the drawing's thrusters and model")
      ->required();
  dy->add_option("--recording", recording, "MCAP with hw.dvl, hw.ahrs and hw.thrusters")
      ->required();
  dy->add_option("--out", out, "DynamicsCalibration pbtxt to write")->required();
  dy->add_option("--date", date, "calibration date, YYYY-MM-DD (default today)");
  dy->add_flag("--json", json, "print one JSON object");
  auto* he = app.add_subcommand("hand-eye", "the arm against the stereo camera from a recording");
  he->add_option("--config", config, "HandEyeCalibrationConfig: poses and samples")->required();
  he->add_option("--root", root,
                 "folder holding config/vehicle: the arm, marker and stereo files (default .)");
  he->add_option("--recording", recording,
                 "MCAP with hw.arm_joints, hw.arm_currents and the stereo hw.camera images")
      ->required();
  he->add_option("--out", out, "HandEyeCalibration pbtxt to write")->required();
  he->add_option("--date", date, "calibration date, YYYY-MM-DD (default today)");
  he->add_flag("--json", json, "print one JSON object");
  triton::calibrate_tool::HeadingOptions heading;
  triton::calibrate_tool::add_heading_subcommand(app, &heading);
  std::string against;
  auto* cp = app.add_subcommand("compare", "a calibration file against another (or the truth)");
  cp->add_option("--calibration", out,
                 "the calibration file (camera or stereo YAML, dynamics or hand-eye pbtxt)")
      ->required();
  cp->add_option("--against", against, "the file to compare it with")->required();
  cp->add_option("--root", root, "folder holding config/vehicle (hand-eye: the arm; default .)");
  auto* ck = app.add_subcommand("check", "the vehicle's start-up check of its calibration files");
  ck->add_option("--root", root, "folder holding config/vehicle (default .)");
  ck->add_option("--today", today, "date to check against, YYYY-MM-DD (default today)");
  if (const auto status = triton::parse_command_line(app, argc, argv))
    return *status;
  const std::string verb = app.get_subcommands().front()->get_name();
  try {
    if (verb == "intrinsics")
      return run_intrinsics(config, board, images, out, date, json);
    if (verb == "stereo")
      return run_stereo(config, board, left, right, out, date, json);
    if (verb == "mounting")
      return run_mounting(config, board, jig, camera, images, out, date, json);
    if (verb == "dynamics")
      return run_dynamics(config, control, recording, out, date, json);
    if (verb == "hand-eye")
      return run_hand_eye(config, root, recording, out, date, json);
    if (verb == "heading")
      return triton::calibrate_tool::run_heading(heading);
    if (verb == "compare")
      return run_compare(out, against, root);
    return run_check(root, today);
  } catch (const std::exception& e) {
    std::cerr << "triton-calibrate " << verb << ": " << e.what() << "\n";
    return 2;
  }
}
