// triton-sim-heading-run and triton-calibrate heading as a user runs them (real subprocesses):
// the simulated heading run to a recording, the estimate into sensor_alignment.pbtxt, the
// start-up check of that file and the vehicle's config loading it; bad input (exit 2, a message
// naming what is missing, the file that was there left alone).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/config.hpp"
#include "triton/hw.pb.h"
#include "triton/mcap/mcap.hpp"
#include "triton_test_files.hpp"
#include "triton_test_paths.hpp"
#include "triton_test_process.hpp"

namespace fs = std::filesystem;
using triton::test::run_command;

namespace {

std::string src(const std::string& rel) {
  return triton::test::source_dir() + "/" + rel;
}

using triton::test::slurp;

std::string heading_cmd(const std::string& recording, const std::string& out) {
  return triton::test::bin("triton-calibrate") + " heading --config " +
         src("config/calibration/heading.pbtxt") + " --nav " + src("config/vehicle/nav/ekf.pbtxt") +
         " --recording " + recording + " --out " + out;
}

}  // namespace

TEST(HeadingTool, RecordingToTheVehiclesFileAndRefusedRecordings) {
  const std::string d = ::testing::TempDir() + "/headingday_" + std::to_string(::getpid());
  fs::remove_all(d);
  fs::create_directories(d);
  // A shorter run than the shipped one (the tool is what is tested here; test_heading_sim
  // flies the shipped run): the hold, 20 surge legs, 12 sway legs.
  std::ofstream(d + "/short.pbtxt")
      << "settle_s: 5\n"
         "manoeuvre { axis: SURGE open_loop: false level: [0] hold_s: 20 }\n"
         "manoeuvre { axis: SURGE open_loop: false level: [-0.28, 0.28, -0.28, 0.28, -0.28, "
         "0.28, -0.28, 0.28, -0.28, 0.28, -0.28, 0.28, -0.28, 0.28, -0.28, 0.28, -0.28, 0.28, "
         "-0.28, 0.28] hold_s: 4.3 }\n"
         "manoeuvre { axis: SWAY open_loop: false level: [0.12, -0.12, -0.12, 0.12, 0.12, "
         "-0.12, -0.12, 0.12, 0.12, -0.12, -0.12, 0.12] hold_s: 3 }\n";
  const std::string fly = triton::test::bin("triton-sim-heading-run") +
                          " --scenario tank --seed 500003 --root " + triton::test::source_dir();
  auto r = run_command(fly + " --program " + d + "/short.pbtxt --out " + d + "/run.mcap --truth " +
                       d + "/truth.txt");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(slurp(d + "/truth.txt").find("dvl_yaw_rad:"), std::string::npos);

  // A vehicle config root: the shipped config/vehicle with the new file in it.
  const std::string root = d + "/root";
  fs::create_directories(root + "/config");
  fs::copy(src("config/vehicle"), root + "/config/vehicle", fs::copy_options::recursive);
  const std::string out = root + "/config/vehicle/sensor_alignment.pbtxt";
  r = run_command(heading_cmd(d + "/run.mcap", out) + " --date 2026-12-20 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"dvl_yaw_rad\": "), std::string::npos) << r.out;
  const auto written = triton::config::load<triton::config::SensorAlignmentCalibration>(out);
  EXPECT_EQ(written.calibration_date(), "2026-12-20");
  EXPECT_GE(written.surge_legs(), 10u);
  EXPECT_GE(written.sway_legs(), 4u);
  EXPECT_GT(written.heading_detections(), 100u);
  EXPECT_LT(std::abs(written.alignment().dvl_yaw_rad()), 0.05);
  EXPECT_GT(written.dvl_yaw_sigma_rad(), 0.0);
  // The vehicle's config applies it.
  const auto acfg = triton::autonomy::load_config(root);
  EXPECT_EQ(acfg.nav.sensor_alignment().dvl_yaw_rad(), written.alignment().dvl_yaw_rad());
  EXPECT_EQ(acfg.nav.sensor_alignment().ahrs_heading_offset_rad(),
            written.alignment().ahrs_heading_offset_rad());
  // The start-up check: the file's residuals within their bounds; over a tightened bound, a
  // warning naming the file.
  auto w = triton::calibration::check_vehicle_calibrations(root, "2026-12-24");
  for (const auto& s : w)
    EXPECT_EQ(s.find("sensor_alignment"), std::string::npos) << s;
  {
    std::string check = slurp(root + "/config/vehicle/calibration.pbtxt");
    const auto k = check.find("alignment_max_track_residual_m:");
    ASSERT_NE(k, std::string::npos);
    check.replace(k, check.find('\n', k) - k, "alignment_max_track_residual_m: 0.0001");
    std::ofstream(root + "/config/vehicle/calibration.pbtxt") << check;
  }
  w = triton::calibration::check_vehicle_calibrations(root, "2026-12-24");
  bool warned = false;
  for (const auto& s : w)
    warned |= s.find("sensor_alignment.pbtxt") != std::string::npos &&
              s.find("over its bound") != std::string::npos;
  EXPECT_TRUE(warned);

  // Refused: the file that is there stays as it was.
  const std::string kept = d + "/kept.pbtxt";
  std::ofstream(kept) << "# kept\n";
  auto expect_refused = [&](const std::string& cmd, const std::string& says) {
    const auto rr = run_command(cmd);
    EXPECT_EQ(rr.rc, 2) << cmd << "\n" << rr.out;
    EXPECT_NE(rr.out.find(says), std::string::npos) << cmd << "\n" << rr.out;
    EXPECT_EQ(slurp(kept), "# kept\n") << "overwritten by: " << cmd;
  };
  expect_refused(heading_cmd(d + "/missing.mcap", kept), "missing.mcap");
  // A recording of the sensors without the panel detections (no camera on the run).
  {
    triton::mcap::Writer wr(d + "/no_panel.mcap");
    const auto dv = wr.add_channel("hw.dvl", wr.add_schema(triton::hw::DvlVelocity::descriptor()));
    const auto ah =
        wr.add_channel("hw.ahrs", wr.add_schema(triton::hw::AhrsAttitude::descriptor()));
    for (int i = 0; i < 100; ++i) {
      const double t = 0.2 * i;
      triton::hw::DvlVelocity m;
      m.mutable_header()->set_stamp_s(t);
      m.set_bottom_lock(true);
      m.mutable_v_b_mps()->set_x(0.1);
      wr.write(dv, triton::mcap::to_ns(t), triton::mcap::to_ns(t), m.SerializeAsString());
      triton::hw::AhrsAttitude a;
      a.mutable_header()->set_stamp_s(t);
      wr.write(ah, triton::mcap::to_ns(t), triton::mcap::to_ns(t), a.SerializeAsString());
    }
    wr.close();
  }
  expect_refused(heading_cmd(d + "/no_panel.mcap", kept), "no panel detections");
  // A run without the sway legs.
  std::ofstream(d + "/surge_only.pbtxt")
      << "settle_s: 5\n"
         "manoeuvre { axis: SURGE open_loop: false level: [0] hold_s: 10 }\n"
         "manoeuvre { axis: SURGE open_loop: false level: [-0.28, 0.28, -0.28, 0.28] hold_s: 4.3 "
         "}\n";
  r = run_command(fly + " --program " + d + "/surge_only.pbtxt --out " + d + "/surge_only.mcap");
  ASSERT_EQ(r.rc, 0) << r.out;
  expect_refused(heading_cmd(d + "/surge_only.mcap", kept), "0 sway legs");
  std::ofstream(d + "/text.mcap") << "not an mcap file\n";
  expect_refused(heading_cmd(d + "/text.mcap", kept), "text.mcap");
  // A config with a typo: named.
  std::ofstream(d + "/bad.pbtxt") << "panel_yaw_w_rad: 3.1\nleg_min_sped_mps: 0.1\n";
  expect_refused(triton::test::bin("triton-calibrate") + " heading --config " + d +
                     "/bad.pbtxt --nav " + src("config/vehicle/nav/ekf.pbtxt") + " --recording " +
                     d + "/run.mcap --out " + kept,
                 "leg_min_sped_mps");
  fs::remove_all(d);
}
