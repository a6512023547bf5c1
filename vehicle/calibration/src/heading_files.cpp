#include "triton/calibration/heading_files.hpp"

#include <google/protobuf/text_format.h>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "triton/config.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"

namespace triton::calibration {

HeadingRecording read_heading_recording(const std::string& path) {
  namespace topics = triton::msg::topics;
  HeadingRecording rec;
  auto add = [&](const auto& msg) { rec.add(msg); };
  triton::mcap::read_topics(path, triton::mcap::on(topics::kDvl, add),
                            triton::mcap::on(topics::kAhrs, add),
                            triton::mcap::on(topics::kDetection, add));
  return rec;
}

void write_alignment_pbtxt(const std::string& path, triton::config::SensorAlignmentCalibration c,
                           const Provenance& p) {
  c.set_calibration_date(p.date);
  c.set_calibration_source(p.source);
  std::string text;
  google::protobuf::TextFormat::PrintToString(c, &text);
  const std::string header =
      "# The DVL's yaw about z_B and the AHRS heading offset, written by " + p.tool + " from " +
      p.source +
      ".\n# Schema: SensorAlignmentCalibration (proto/triton/config/calibration.proto); the "
      "vehicle's\n# navigation corrects its DVL velocities and AHRS headings with it. The "
      "heading offset holds\n# the magnetic deviation where it was measured "
      "(heading_mean_range_m). docs/calibration.md.\n";
  // Through path.tmp renamed over path: a failed write leaves the old file whole.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << header << text;
    f.flush();
    if (!f) {
      std::remove(tmp.c_str());
      throw std::runtime_error("calibration file '" + path + "': cannot write");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("calibration file '" + path + "': cannot replace it");
  }
}

CalibrationStamp alignment_stamp(const std::string& path,
                                 const triton::config::CalibrationCheckConfig& check) {
  const auto a = triton::config::load<triton::config::SensorAlignmentCalibration>(path);
  CalibrationStamp st;
  st.file = path;
  st.date = a.calibration_date();
  st.residual = std::max(a.track_residual_m() / check.alignment_max_track_residual_m(),
                         a.heading_residual_rad() / check.alignment_max_heading_residual_rad());
  st.max_residual = 1.0;
  st.residual_name = "worse of track and heading residuals over their bounds";
  st.residual_unit = "";
  return st;
}

}  // namespace triton::calibration
