// The simulated tank day's dynamics run: the vehicle's manoeuvre program flies an as-built
// vehicle (plant, thrusters and sensors drawn around the drawing), the fit reads only the
// hardware interface's messages, and the result is compared with the simulator's drawn truth
// in the thrust scale the fit keeps (dynamics_truth).
#include <gtest/gtest.h>

#include "campaign.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/config.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;

namespace {

TEST(DynamicsRunSim, FitsTheAsBuiltVehicleAgainstTheDrawnTruth) {
  const std::string root = triton::test::source_dir();
  const auto control =
      triton::config::load<triton::config::ControlConfig>(root + "/config/vehicle/control.pbtxt");
  const auto scfg =
      triton::campaign::load_trial_scenario(root, "tank", triton::config::WORLD_AS_BUILT);
  const auto run = triton::campaign::fly_dynamics_run(root, scfg, 500001, control);
  EXPECT_TRUE(run.contacts.empty()) << run.contacts.refusal();
  const tc::DynamicsRecording rec = triton::campaign::recording_of(run);
  const auto fit_cfg = triton::config::load<triton::config::DynamicsIdentificationConfig>(
      root + "/config/calibration/dynamics.pbtxt");
  const auto d = tc::DynamicsIdentifier(fit_cfg, control).identify(rec);
  const auto truth = triton::campaign::dynamics_truth(run.world, control);
  triton::campaign::CalibrationDay day;
  triton::campaign::score_dynamics(d, truth, &day);
  std::printf(
      "mass %.2f %%, damping %.1f %%, W-B %.2f %%, thrust %.2f %%, reverse %.2f %%, "
      "fit ratio %.3f\n",
      100 * day.dyn_mass_rel, 100 * day.dyn_damping_rel, 100 * day.dyn_buoyancy_rel,
      100 * day.dyn_thrust_rel, 100 * day.dyn_reverse_rel, day.dyn_fit_ratio);
  EXPECT_LT(day.dyn_mass_rel, 0.05);
  EXPECT_LT(day.dyn_buoyancy_rel, 0.05);
  EXPECT_LT(day.dyn_thrust_rel, 0.02);
  EXPECT_LT(day.dyn_reverse_rel, 0.10);
  EXPECT_LT(day.dyn_fit_ratio, 0.5);  // the start-up check's bound
  // Yaw (the gyro's rate): both damping terms.
  EXPECT_NEAR(d.model().nr() / truth.model().nr(), 1.0, 0.10);
  EXPECT_NEAR(d.model().nrr() / truth.model().nrr(), 1.0, 0.10);
  // Surge, sway, heave (the DVL's noisy velocity): the linear/quadratic split is not within
  // 10 % (docs/calibration.md); the drag they give together at the speeds flown is.
  auto drag = [](double d1, double d2, double v) { return -(d1 * v + d2 * v * v); };
  const auto &a = d.model(), &b = truth.model();
  for (double v : {0.1, 0.2, 0.3})
    EXPECT_NEAR(drag(a.xu(), a.xuu(), v) / drag(b.xu(), b.xuu(), v), 1.0, 0.10) << "surge " << v;
  for (double v : {0.05, 0.1, 0.15}) {
    EXPECT_NEAR(drag(a.yv(), a.yvv(), v) / drag(b.yv(), b.yvv(), v), 1.0, 0.10) << "sway " << v;
    EXPECT_NEAR(drag(a.zw(), a.zww(), v) / drag(b.zw(), b.zww(), v), 1.0, 0.10) << "heave " << v;
  }
}

}  // namespace
