// The simulated tank day's hand-eye run: an as-built vehicle docks and runs ARM_INIT with its
// stereo pair calibrated on the same world; the recording of what its hardware interface
// carried (MCAP, the stereo frames as JPEG) is calibrated off line and compared with the
// simulator's drawn truth and with the vehicle's own on-line result, where the arm works (the
// gripper marker in the camera at the calibration poses).
#include <gtest/gtest.h>

#include <filesystem>

#include "campaign.hpp"
#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/calibration/hand_eye.hpp"
#include "triton/config.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;
namespace fs = std::filesystem;

namespace {

TEST(HandEyeRunSim, TheRecordingCalibratesTheAsBuiltArmAgainstTheDrawnTruth) {
  const std::string root = triton::test::source_dir();
  const std::uint64_t seed = 500006;
  const auto scfg =
      triton::campaign::load_trial_scenario(root, "tank", triton::config::WORLD_AS_BUILT);
  triton::autonomy::AutonomyConfig acfg = triton::autonomy::load_config(root);
  acfg.manipulation = triton::autonomy::load_manipulation_config(root);
  const auto day = triton::campaign::calibrate_vehicle(root, scfg, seed, true, &acfg);
  ASSERT_TRUE(day.failure.empty()) << day.failure;
  // A tank day's file the vehicle compares its own ARM_INIT with: 4 cm off along x_A.
  auto old_day = triton::config::load<triton::config::HandEyeCalibration>(
      root + "/tests/calibration/data/hand_eye_moved.pbtxt");
  acfg.manipulation.hand_eye = old_day;
  const auto run = triton::campaign::fly_hand_eye_run(root, "tank", triton::config::WORLD_AS_BUILT,
                                                      seed, 95, &acfg.manipulation);
  ASSERT_TRUE(run.failure.empty()) << run.failure;
  {
    const auto g = tc::hand_eye_agreement(tc::hand_eye_of(run.online), tc::hand_eye_of(old_day),
                                          acfg.manipulation.arm);
    char says[64];
    std::snprintf(says, sizeof says, "gripper marker %.1f mm RMS", 1e3 * g.rms_m);
    std::string event;
    for (const auto& e : run.events)
      if (e.find("manipulation: hand-eye:") != std::string::npos)
        event = e;
    EXPECT_NE(event.find(says), std::string::npos) << event << " (expected " << says << ")";
    EXPECT_NE(event.find("(2026-06-01): over the bound"), std::string::npos) << event;
  }

  const std::string path =
      ::testing::TempDir() + "/hand_eye_" + std::to_string(::getpid()) + ".mcap";
  triton::campaign::write_hand_eye_recording(path, run);
  const auto cfg = triton::config::load<triton::config::HandEyeCalibrationConfig>(
      root + "/config/calibration/hand_eye.pbtxt");
  tc::HandEyeCalibrator cal(cfg, acfg.manipulation.arm, acfg.manipulation.marker,
                            acfg.manipulation.stereo);
  const auto sum = tc::read_hand_eye_recording(path, &cal);
  fs::remove(path);
  const tc::HandEyeResult r = cal.calibrate();
  const auto truth = tc::hand_eye_of(run.truth), online = tc::hand_eye_of(run.online);
  const auto off_g = tc::hand_eye_agreement(r, truth, acfg.manipulation.arm);
  const auto on_g = tc::hand_eye_agreement(online, truth, acfg.manipulation.arm);
  std::printf(
      "%d pairs (%d decoded): %d samples at %d poses, fit RMS %.2f mm; the marker in the camera "
      "against the truth: off line RMS %.2f max %.2f mm, on line RMS %.2f max %.2f mm\n",
      sum.stereo_pairs, sum.pairs_decoded, r.samples, r.poses, 1e3 * r.rms_m, 1e3 * off_g.rms_m,
      1e3 * off_g.max_m, 1e3 * on_g.rms_m, 1e3 * on_g.max_m);
  EXPECT_TRUE(r.refined);
  EXPECT_GE(r.poses, 14);  // of the 17 calibration poses
  EXPECT_LT(r.rms_m, 0.0015);
  EXPECT_EQ(off_g.poses, 17);
  // Fresh worlds 500101-500112: RMS 0.37-0.64 mm, max at most 1.10 mm (docs/calibration.md).
  EXPECT_LT(off_g.rms_m, 0.0008);
  EXPECT_LT(off_g.max_m, 0.0013);
  // The shoulder's and elbow's zeros (the slew's trades with T_a_c's yaw: see the agreement).
  const auto zero = r.homing_zero_rad + r.joint_offset_rad,
             true_zero = truth.homing_zero_rad + truth.joint_offset_rad;
  EXPECT_NEAR(zero(1), true_zero(1), 0.01);
  EXPECT_NEAR(zero(2), true_zero(2), 0.01);
  // The same recording, the same fit: off line agrees with what the vehicle found on line.
  EXPECT_LT(tc::hand_eye_agreement(r, online, acfg.manipulation.arm).rms_m, 0.002);
}

}  // namespace
