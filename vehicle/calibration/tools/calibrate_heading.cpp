// triton-calibrate heading: the DVL's yaw misalignment about z_B and the AHRS heading offset
// from a recording of the heading run (hw.dvl, hw.ahrs and the front camera's panel detections,
// tlm.detection) into config/vehicle/sensor_alignment.pbtxt.
#include "calibrate_heading.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/heading_files.hpp"
#include "triton/config.hpp"
#include "triton/json.hpp"

namespace triton::calibrate_tool {

namespace {

namespace fs = std::filesystem;
namespace tc = triton::calibration;

struct BadHeadingInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

template <class T>
T load_file(const std::string& path) {
  try {
    return triton::config::load<T>(path);
  } catch (const std::exception& e) {
    throw BadHeadingInput(e.what());
  }
}

constexpr double kDeg = 180.0 / M_PI;

}  // namespace

void add_heading_subcommand(CLI::App& app, HeadingOptions* o) {
  auto* hd = app.add_subcommand(
      "heading", "the DVL's yaw about z_B and the AHRS heading offset from a run before the panel");
  hd->add_option("--config", o->config,
                 "HeadingCalibrationConfig: legs, ranges, the panel's "
                 "surveyed heading")
      ->required();
  hd->add_option("--nav", o->nav, "NavConfig (nav/ekf.pbtxt): the drawing's camera mount")
      ->required();
  hd->add_option("--mount", o->mount,
                 "FrontCameraMount (front_camera_mount.pbtxt): the calibrated mount, used instead "
                 "of the drawing's");
  hd->add_option("--recording", o->recording, "MCAP with hw.dvl, hw.ahrs and tlm.detection")
      ->required();
  hd->add_option("--out", o->out, "SensorAlignmentCalibration pbtxt to write")->required();
  hd->add_option("--date", o->date, "calibration date, YYYY-MM-DD (default today)");
  hd->add_flag("--json", o->json, "print one JSON object");
}

int run_heading(const HeadingOptions& o) {
  using triton::json::number;
  using triton::json::quote;
  const auto cfg = load_file<triton::config::HeadingCalibrationConfig>(o.config);
  auto nav = load_file<triton::config::NavConfig>(o.nav);
  double mount_sigma = 0;
  if (!o.mount.empty()) {
    const auto m = load_file<triton::config::FrontCameraMount>(o.mount);
    *nav.mutable_camera() = m.mount();
    mount_sigma = m.rotation_sigma_rad();
  }
  {
    const fs::path p(o.out);
    std::error_code ec;
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec))
      throw BadHeadingInput("--out " + o.out + ": folder " + dir.string() + " does not exist");
  }
  if (!tc::days_of(o.date))
    throw BadHeadingInput("--date '" + o.date + "': not a YYYY-MM-DD date");
  const tc::Provenance prov{o.date, o.recording, "triton-calibrate heading"};
  tc::HeadingRecording rec;
  try {
    rec = tc::read_heading_recording(o.recording);
  } catch (const std::exception& e) {
    throw BadHeadingInput(std::string("--recording: ") + e.what());
  }
  std::unique_ptr<tc::HeadingCalibrator> cal;
  try {
    cal = std::make_unique<tc::HeadingCalibrator>(cfg, nav.camera(), mount_sigma);
  } catch (const std::invalid_argument& e) {
    throw BadHeadingInput(o.config + ": " + e.what());
  }
  tc::HeadingEstimate est;
  try {
    est = cal->estimate(rec);
  } catch (const tc::CalibrationError& e) {
    throw BadHeadingInput("cannot calibrate (" + o.out + " left as it was): " + o.recording + ": " +
                          e.what());
  }
  tc::write_alignment_pbtxt(o.out, est.calibration, prov);
  const auto& c = est.calibration;
  if (o.json) {
    std::cout << "{\"out\": " << quote(o.out)
              << ", \"dvl_yaw_rad\": " << number(c.alignment().dvl_yaw_rad())
              << ", \"dvl_yaw_sigma_rad\": " << number(c.dvl_yaw_sigma_rad())
              << ", \"ahrs_heading_offset_rad\": "
              << number(c.alignment().ahrs_heading_offset_rad())
              << ", \"ahrs_heading_offset_sigma_rad\": "
              << number(c.ahrs_heading_offset_sigma_rad()) << ", \"surge_legs\": " << c.surge_legs()
              << ", \"sway_legs\": " << c.sway_legs()
              << ", \"track_residual_m\": " << number(c.track_residual_m())
              << ", \"heading_detections\": " << c.heading_detections()
              << ", \"heading_residual_rad\": " << number(c.heading_residual_rad())
              << ", \"heading_mean_range_m\": " << number(c.heading_mean_range_m()) << "}\n";
    return 0;
  }
  std::printf("recording %s: %.0f s, %zu DVL, %zu AHRS, %zu panel detections\n",
              o.recording.c_str(), c.duration_s(), rec.dvl.size(), rec.ahrs.size(),
              rec.panel.size());
  for (const auto& l : est.legs)
    std::printf("  leg %6.1f-%6.1f s %-5s %.2f m  %s\n", l.start_s, l.end_s,
                l.surge ? "surge" : "sway", l.length_m,
                l.points > 0 ? (std::to_string(l.points) + " track points").c_str()
                             : "not used (panel not seen enough)");
  std::printf(
      "DVL yaw about z_B %+.3f deg +- %.3f (%u surge and %u sway legs, %u points, track residual "
      "%.1f mm, scale against the camera %+.2f %%)\n",
      c.alignment().dvl_yaw_rad() * kDeg, c.dvl_yaw_sigma_rad() * kDeg, c.surge_legs(),
      c.sway_legs(), c.track_points(), 1e3 * c.track_residual_m(), 100 * c.dvl_scale_vs_camera());
  std::printf(
      "AHRS heading offset %+.3f deg +- %.3f (%u detections at %.2f m mean range, residual %.2f "
      "deg; with the panel's magnetic deviation there)\n",
      c.alignment().ahrs_heading_offset_rad() * kDeg, c.ahrs_heading_offset_sigma_rad() * kDeg,
      c.heading_detections(), c.heading_mean_range_m(), c.heading_residual_rad() * kDeg);
  std::cout << "wrote " << o.out << "\n";
  return 0;
}

}  // namespace triton::calibrate_tool
