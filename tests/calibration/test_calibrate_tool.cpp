// triton-calibrate and triton-sim-calibration-views as a user runs them (real subprocesses): the
// simulated tank day end to end, and bad input (exit 2, a message naming the problem, no
// calibration file touched).
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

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
std::string calibrate() {
  return triton::test::bin("triton-calibrate");
}

using triton::test::slurp;

// A refused command: exit 2, a message with `says`, and `kept` still holding `text`.
void expect_refused(const std::string& cmd, const std::string& says, const std::string& kept,
                    const std::string& text) {
  const auto r = run_command(cmd);
  EXPECT_EQ(r.rc, 2) << cmd << "\n" << r.out;
  EXPECT_NE(r.out.find(says), std::string::npos) << cmd << "\n" << r.out;
  EXPECT_EQ(slurp(kept), text) << "overwritten by: " << cmd;
}

// A recording of the vehicle's DVL alone (no thruster set-points, no arm).
void write_dvl_only(const std::string& path) {
  triton::mcap::Writer w(path);
  const auto ch = w.add_channel("hw.dvl", w.add_schema(triton::hw::DvlVelocity::descriptor()));
  for (int i = 0; i < 50; ++i) {
    triton::hw::DvlVelocity m;
    m.mutable_header()->set_stamp_s(0.2 * i);
    m.set_bottom_lock(true);
    w.write(ch, triton::mcap::to_ns(0.2 * i), triton::mcap::to_ns(0.2 * i), m.SerializeAsString());
  }
  w.close();
}

// One simulated day, rendered once for the whole file.
const std::string& day_dir() {
  static const std::string dir = [] {
    // Per process: ctest runs each test of this file in its own process, at the same time.
    const std::string d = ::testing::TempDir() + "/calday_" + std::to_string(::getpid());
    fs::remove_all(d);
    const auto r = run_command(triton::test::bin("triton-sim-calibration-views") +
                               " --scenario tank --seed 500002 --root " +
                               triton::test::source_dir() + " --out " + d);
    EXPECT_EQ(r.rc, 0) << r.out;
    return d;
  }();
  return dir;
}

std::string intrinsics(const std::string& images, const std::string& out,
                       const std::string& board = src("config/calibration/front_board.pbtxt")) {
  return calibrate() + " intrinsics --board " + board + " --config " +
         src("config/calibration/front.pbtxt") + " --images " + images + " --out " + out;
}

TEST(CalibrateTool, HandEyeFromARecordingAndRefusedRecordings) {
  const std::string d = ::testing::TempDir() + "/handeye_" + std::to_string(::getpid());
  fs::remove_all(d);
  fs::create_directories(d);
  auto r = run_command(triton::test::bin("triton-sim-hand-eye-run") +
                       " --scenario tank --seed 500007 --root " + triton::test::source_dir() +
                       " --out " + d + "/run.mcap --truth " + d + "/truth.pbtxt --online " + d +
                       "/online.pbtxt");
  ASSERT_EQ(r.rc, 0) << r.out;
  const std::string fit = calibrate() + " hand-eye --config " +
                          src("config/calibration/hand_eye.pbtxt") + " --root " +
                          triton::test::source_dir() + " --recording ";
  r = run_command(fit + d + "/run.mcap --out " + d + "/hand_eye.pbtxt --date 2026-12-20");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("samples at"), std::string::npos) << r.out;
  const auto written =
      triton::config::load<triton::config::HandEyeCalibration>(d + "/hand_eye.pbtxt");
  EXPECT_EQ(written.calibration_date(), "2026-12-20");
  EXPECT_GE(written.poses(), 6u);
  EXPECT_EQ(written.joint_offset_rad_size(), 4);
  r = run_command(calibrate() + " compare --root " + triton::test::source_dir() +
                  " --calibration " + d + "/hand_eye.pbtxt --against " + d + "/truth.pbtxt");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("the gripper marker in the camera at the 17 calibration poses"),
            std::string::npos)
      << r.out;

  // Refused: the file that is there stays as it was.
  const std::string out = d + "/kept.pbtxt";
  std::ofstream(out) << "# kept\n";
  auto expect_refused = [&](const std::string& cmd, const std::string& says) {
    ::expect_refused(cmd, says, out, "# kept\n");
  };
  expect_refused(fit + d + "/missing.mcap --out " + out, "missing.mcap");
  // A recording of the vehicle's navigation sensors only.
  write_dvl_only(d + "/dvl_only.mcap");
  expect_refused(fit + d + "/dvl_only.mcap --out " + out, "no arm joint readings");
  std::ofstream(d + "/text.mcap") << "not an mcap file\n";
  expect_refused(fit + d + "/text.mcap --out " + out, "text.mcap");
  // A config the calibrator refuses.
  std::ofstream(d + "/bad.pbtxt") << "min_poses: 1\n";
  expect_refused(calibrate() + " hand-eye --config " + d + "/bad.pbtxt --root " +
                     triton::test::source_dir() + " --recording " + d + "/run.mcap --out " + out,
                 "min_poses");
  fs::remove_all(d);
}

}  // namespace

TEST(CalibrateTool, SimulatedTankDayWritesTheVehiclesFiles) {
  const std::string d = day_dir();
  const std::string root = d + "/root";
  fs::create_directories(root + "/config/vehicle");
  fs::copy_file(src("config/vehicle/calibration.pbtxt"),
                root + "/config/vehicle/calibration.pbtxt");
  auto r = run_command(intrinsics(d + "/front", root + "/config/vehicle/front_camera.yaml") +
                       " --date 2026-12-20");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("blurred"), std::string::npos) << r.out;
  r = run_command(calibrate() + " stereo --board " + src("config/calibration/stereo_board.pbtxt") +
                  " --config " + src("config/calibration/stereo.pbtxt") + " --left " + d +
                  "/stereo/left --right " + d + "/stereo/right --out " + root +
                  "/config/vehicle/stereo_camera.yaml --date 2026-12-20 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"baseline_m\": 0.12"), std::string::npos) << r.out;
  r = run_command(calibrate() + " mounting --board " + src("config/calibration/front_board.pbtxt") +
                  " --config " + src("config/calibration/front.pbtxt") + " --jig " +
                  src("config/calibration/front_mount_jig.pbtxt") + " --camera " + root +
                  "/config/vehicle/front_camera.yaml --images " + d + "/mount --out " + root +
                  "/config/vehicle/front_camera_mount.pbtxt --date 2026-12-20 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"views_used\": 7"), std::string::npos) << r.out;
  // The files read back as the vehicle reads them, against the world's truth.
  cv::FileStorage got(root + "/config/vehicle/front_camera.yaml", cv::FileStorage::READ),
      truth(d + "/truth/front_camera.yaml", cv::FileStorage::READ);
  cv::Mat k, kt;
  got["camera_matrix"] >> k;
  truth["camera_matrix"] >> kt;
  ASSERT_FALSE(k.empty() || kt.empty());
  EXPECT_NEAR(k.at<double>(0, 0) / kt.at<double>(0, 0), 1, 0.002);
  EXPECT_EQ(static_cast<std::string>(got["calibration_date"]), "2026-12-20");
  // The start-up check: current a few days later, stale a year later.
  r = run_command(calibrate() + " check --root " + root + " --today 2026-12-24");
  EXPECT_EQ(r.rc, 0) << r.out;
  r = run_command(calibrate() + " check --root " + root + " --today 2027-12-24");
  EXPECT_EQ(r.rc, 1) << r.out;
  EXPECT_NE(r.out.find("front_camera.yaml: calibrated 2026-12-20, 369 days ago (max 180)"),
            std::string::npos)
      << r.out;
}

TEST(CalibrateTool, BadInputExitsTwoAndLeavesTheFileAlone) {
  const std::string d = day_dir();
  const std::string out = d + "/kept.yaml";
  std::ofstream(out) << "%YAML:1.0\n---\nkept: 1\n";
  auto expect_refused = [&](const std::string& cmd, const std::string& says) {
    ::expect_refused(cmd, says, out, "%YAML:1.0\n---\nkept: 1\n");
  };
  // Too few views.
  const std::string few = d + "/few";
  fs::create_directories(few);
  for (const char* f : {"000.png", "001.png", "002.png"})
    fs::copy_file(d + "/front/" + f, few + "/" + f, fs::copy_options::overwrite_existing);
  expect_refused(intrinsics(few, out), "3 usable views of 3");
  // No board in the images.
  const std::string none = d + "/none";
  fs::create_directories(none);
  for (int i = 0; i < 12; ++i)
    fs::copy_file("/usr/share/doc/opencv-doc/examples/data/graf1.png",
                  none + "/g" + std::to_string(i) + ".png", fs::copy_options::overwrite_existing);
  expect_refused(intrinsics(none, out), "12 board not found");
  // A folder that is not there, an empty folder, a board that cannot exist.
  expect_refused(intrinsics(d + "/nowhere", out), "nowhere: no such file or folder");
  fs::create_directories(d + "/empty");
  expect_refused(intrinsics(d + "/empty", out), "no images in the folder");
  std::ofstream(d + "/bad_board.pbtxt") << "kind: CHARUCO\nsquares_x: 9\nsquares_y: 7\n"
                                           "square_m: 0.04\nmarker_m: 0.05\n";
  expect_refused(intrinsics(d + "/front", out, d + "/bad_board.pbtxt"), "marker_m");
  std::ofstream(d + "/typo_board.pbtxt") << "kind: CHARUCO\nsquares_x: 9\nsquares_y: 7\n"
                                            "square: 0.04\n";
  expect_refused(intrinsics(d + "/front", out, d + "/typo_board.pbtxt"), "square");
  // Stereo: unequal image counts.
  expect_refused(calibrate() + " stereo --board " + src("config/calibration/stereo_board.pbtxt") +
                     " --config " + src("config/calibration/stereo.pbtxt") + " --left " + few +
                     " --right " + d + "/stereo/right --out " + out,
                 "3 left images but 40 right images");
  expect_refused(intrinsics(d + "/front", out) + " --date 2026-24-12", "not a YYYY-MM-DD date");
  // Mounting: fewer images than the jig has poses; intrinsics that are not a camera file.
  const std::string mount = calibrate() + " mounting --board " +
                            src("config/calibration/front_board.pbtxt") + " --config " +
                            src("config/calibration/front.pbtxt") + " --jig " +
                            src("config/calibration/front_mount_jig.pbtxt") + " --out " + out;
  expect_refused(mount + " --camera " + d + "/truth/front_camera.yaml --images " + few,
                 "3 images for the jig's 7 poses");
  expect_refused(mount + " --camera " + d + "/truth/stereo_camera.yaml --images " + d + "/mount",
                 "no 3x3 camera_matrix");
  expect_refused(calibrate() + " intrinsics --images x", "--board is required");
}

// The dynamics day through the tools: the simulated run's recording, the fit, the comparison
// with the truth; and recordings that cannot give a fit.
TEST(CalibrateTool, DynamicsFromARecordingAndRefusedRecordings) {
  const std::string d = ::testing::TempDir() + "/dynday_" + std::to_string(::getpid());
  fs::remove_all(d);
  fs::create_directories(d);
  auto r = run_command(triton::test::bin("triton-sim-dynamics-run") +
                       " --scenario tank --seed 500003 --root " + triton::test::source_dir() +
                       " --out " + d + "/run.mcap --truth " + d + "/truth.pbtxt");
  ASSERT_EQ(r.rc, 0) << r.out;
  const std::string fit = calibrate() + " dynamics --config " +
                          src("config/calibration/dynamics.pbtxt") + " --control " +
                          src("config/vehicle/control.pbtxt") + " --recording ";
  r = run_command(fit + d + "/run.mcap --out " + d + "/dynamics.pbtxt --date 2026-12-20");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto written =
      triton::config::load<triton::config::DynamicsCalibration>(d + "/dynamics.pbtxt");
  EXPECT_EQ(written.calibration_date(), "2026-12-20");
  EXPECT_EQ(written.fit_size(), 4);
  r = run_command(calibrate() + " compare --calibration " + d + "/dynamics.pbtxt --against " + d +
                  "/truth.pbtxt");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("mu_kg"), std::string::npos) << r.out;

  // Refused: the file that is there stays as it was.
  const std::string out = d + "/kept.pbtxt";
  std::ofstream(out) << "# kept\n";
  auto expect_refused = [&](const std::string& cmd, const std::string& says) {
    ::expect_refused(cmd, says, out, "# kept\n");
  };
  expect_refused(fit + d + "/missing.mcap --out " + out, "missing.mcap");
  // A recording without thruster set-points (a DVL log alone).
  write_dvl_only(d + "/dvl_only.mcap");
  expect_refused(fit + d + "/dvl_only.mcap --out " + out, "no thruster set-points");
  // A file that is not a recording at all.
  std::ofstream(d + "/text.mcap") << "not an mcap file\n";
  expect_refused(fit + d + "/text.mcap --out " + out, "text.mcap");
  fs::remove_all(d);
}
