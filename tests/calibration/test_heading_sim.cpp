// The simulated tank day's heading run: the trial's as-built vehicle (its DVL misalignment, its
// AHRS mount, bias, wander and the panel's magnetic deviation) flies the run before the tank's
// panel with the front camera it has just calibrated on the day's boards, the estimate reads
// only the vehicle's messages, and the result is compared with the simulator's drawn truth.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "campaign.hpp"
#include "heading_run.hpp"
#include "triton/calibration/heading.hpp"
#include "triton/config.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;

namespace {

constexpr double kDeg = 180.0 / M_PI;

TEST(HeadingRunSim, EstimatesTheAsBuiltOffsetsAgainstTheDrawnTruth) {
  const std::string root = triton::test::source_dir();
  const std::uint64_t seed = 500002;
  const auto scfg =
      triton::campaign::load_trial_scenario(root, "tank", triton::config::WORLD_AS_BUILT);
  // The vehicle's beliefs: the shipped files, then its front camera and mount calibrated on the
  // day's boards (what the team does before this run).
  auto acfg = triton::autonomy::load_config(root);
  const auto t0 = std::chrono::steady_clock::now();
  const auto day = triton::campaign::calibrate_vehicle(root, scfg, seed, false, &acfg);
  ASSERT_TRUE(day.failure.empty()) << day.failure;
  const auto hcfg = triton::config::load<triton::config::HeadingCalibrationConfig>(
      root + "/config/calibration/heading.pbtxt");
  const auto run = triton::campaign::fly_heading_run(root, scfg, seed, acfg.control, acfg,
                                                     hcfg.heading_max_range_m());
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_TRUE(run.contacts.empty()) << run.contacts.refusal();
  // The run's sensors are the trial's: the same drawn offsets as the trial's simulator.
  {
    const triton::sim::Simulator trial(scfg, triton::sim::load_assets(scfg, root), seed);
    const auto d = trial.sensor_deviations();
    EXPECT_EQ(d.dvl_misalignment_yaw_rad(), run.dvl_yaw_rad);
    EXPECT_EQ(d.ahrs_yaw_bias_rad() + d.ahrs_mount_yaw_rad(), run.ahrs_offset_rad);
  }
  const auto est =
      tc::HeadingCalibrator(hcfg, acfg.nav.camera(), acfg.nav.camera_calibration().mount_rad())
          .estimate(triton::campaign::heading_recording_of(run));
  const auto& c = est.calibration;
  const double dvl_err = (c.alignment().dvl_yaw_rad() - run.dvl_yaw_rad) * kDeg;
  const double lumped_err =
      (c.alignment().ahrs_heading_offset_rad() - run.ahrs_lumped_rad()) * kDeg;
  const double const_err = (c.alignment().ahrs_heading_offset_rad() - run.ahrs_offset_rad) * kDeg;
  std::printf(
      "seed %llu (%.0f s to fly, %u frames): DVL yaw %+.3f deg, true %+.3f: error %+.3f "
      "(sigma %.3f); AHRS offset %+.3f deg, true constant %+.3f, magnetic %+.3f, wander %+.3f: "
      "error %+.3f against the offset where measured, %+.3f against the constant part (sigma "
      "%.3f); %u+%u legs, track residual %.1f mm, %u heading detections at %.2f m\n",
      static_cast<unsigned long long>(seed), std::chrono::duration<double>(t1 - t0).count(),
      run.frames, c.alignment().dvl_yaw_rad() * kDeg, run.dvl_yaw_rad * kDeg, dvl_err,
      c.dvl_yaw_sigma_rad() * kDeg, c.alignment().ahrs_heading_offset_rad() * kDeg,
      run.ahrs_offset_rad * kDeg, run.magnetic_mean_rad * kDeg, run.wander_mean_rad * kDeg,
      lumped_err, const_err, c.ahrs_heading_offset_sigma_rad() * kDeg, c.surge_legs(),
      c.sway_legs(), 1e3 * c.track_residual_m(), c.heading_detections(), c.heading_mean_range_m());
  // The goal: each within 0.2 deg of what the run can see.
  EXPECT_LT(std::abs(dvl_err), 0.2);
  EXPECT_LT(std::abs(lumped_err), 0.2);
  EXPECT_GE(c.surge_legs(), 4u);
  EXPECT_GE(c.sway_legs(), 4u);
}

}  // namespace
