// The docking manoeuvre and the cascade controller against the full lock-step simulator
// (triton_sim: its thrusters, 6-DoF body, panel contacts, funnels and seat) in the tank
// scenario. The estimates are the simulator's ground truth plus seeded noise, and a vision
// update is counted every 0.5 s while the panel is in a 60 deg field of view: this checks
// the manoeuvre's logic, the controller and the docking geometry agree with the
// simulator's mechanics. It is not a docking result (no navigation filter, no camera).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <string>

#include "triton/config.hpp"
#include "triton/docking/docking.hpp"
#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/geometry.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"
#include "triton_test_plant.hpp"

namespace triton::docking {
namespace {

struct TankRun {
  bool docked_step = false;      // the manoeuvre decided it is docked
  bool sim_docked_then = false;  // the simulator had the probes seated at that moment
  double docked_at_s = -1.0;
  double pre_dock_error_true_m = 1e9;
  Output last;
  std::uint32_t collisions = 0;
  bool sim_docked_at_end = true;
  bool aborted = false;
  double x_p_at_docked_m = 0.0;  // true x_P of the vehicle origin when the manoeuvre said docked
  double x_p_at_abort_m = 0.0;   // true x_P of the vehicle origin when aborted
  double x_p_at_end_m = 0.0;
  std::string log;
};

// With `abort_in` set, the manoeuvre is aborted 2 s after it enters that step.
TankRun dock_in_tank(double pos_noise_m, std::uint64_t seed, Step abort_in = Step::kIdle,
                     const std::string& scenario = "tank") {
  const auto scfg = triton::sim::load_scenario(triton::test::source_dir() + "/config/scenarios/" +
                                               scenario + ".pbtxt");
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, triton::test::source_dir()),
                             seed);
  sim.set_cameras_enabled(false);
  const auto ccfg = control::test::load_vehicle_config();
  control::CascadeController ctl(ccfg);
  const auto dcfg = triton::config::load<triton::config::DockingConfig>(
      triton::test::source_dir() + "/config/vehicle/docking.pbtxt");
  DockingManoeuvre m(dcfg);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);

  const triton::sim::Pose T_w_p = sim.T_w_p();
  PanelEstimate panel;
  panel.valid = true;
  panel.p_w_p_m = T_w_p.translation();
  panel.yaw_rad = triton::geometry::rpy_zyx(T_w_p.linear())(2);
  Inputs in;
  in.panel = panel;
  TankRun r;
  m.start(0.0);
  for (int k = 0; k < 3000 && !r.last.finished; ++k) {
    const double t = sim.time_s();
    const auto& b = sim.body();
    const double yaw = triton::geometry::rpy_zyx(b.q_w_b.toRotationMatrix())(2);
    in.vehicle.p_w_b_m = b.p_w;
    for (int i = 0; i < 3; ++i)
      in.vehicle.p_w_b_m(i) += pos_noise_m * n01(rng);
    in.vehicle.yaw_rad = yaw;
    in.vehicle.twist_b = Eigen::Vector4d(b.v_b.x(), b.v_b.y(), b.v_b.z(), b.w_b.z());
    const Eigen::Vector3d to_panel = panel.p_w_p_m - b.p_w;
    if (k % 5 == 0 && std::abs(triton::geometry::wrap_pi(std::atan2(to_panel.y(), to_panel.x()) -
                                                         yaw)) < M_PI / 6) {
      ++in.vision_updates;
      in.last_detection_s = t;
    }
    r.last = m.update(in, t);
    for (const auto& e : r.last.events)
      r.log += std::to_string(t) + " s: " + e + "\n";
    if (r.last.step == Step::kPush && r.pre_dock_error_true_m > 1e8) {
      r.pre_dock_error_true_m =
          (b.p_w - m.waypoint_w(panel, m.origin_x_p(dcfg.dock_near_m())).head<3>()).norm();
    }
    if (r.last.docked && !r.docked_step) {
      r.docked_step = true;
      r.sim_docked_then = sim.docked();
      r.docked_at_s = t;
    }
    if (abort_in != Step::kIdle && !r.aborted && r.last.step == abort_in &&
        r.last.time_in_step_s >= 2.0) {
      m.abort(t, "test");
      r.aborted = true;
      r.x_p_at_abort_m = (sim.T_w_p().inverse() * b.p_w).x();
    }
    // Stay docked 10 s (pushing), then undock.
    if (r.docked_step && r.last.docked && t > r.docked_at_s + 10.0)
      m.undock(t);
    const control::Output c = ctl.update(r.last.request, in.vehicle, t);
    triton::hw::ThrusterSetpoints sp;
    control::to_setpoints(c, t, &sp);
    sim.set_thrusters(sp);
    sim.step(0.1);
  }
  r.collisions = sim.collisions();
  r.sim_docked_at_end = sim.docked();
  r.x_p_at_end_m = (sim.T_w_p().inverse() * sim.body().p_w).x();
  return r;
}

TEST(DockingOnSim, TankStillWaterDocksSeatsAndUndocks) {
  const TankRun r = dock_in_tank(0.0, 1);
  EXPECT_TRUE(r.docked_step) << r.log;
  EXPECT_TRUE(r.sim_docked_then) << "the manoeuvre said docked, the simulator disagreed\n" << r.log;
  EXPECT_EQ(r.last.step, Step::kUndocked) << r.last.failure << "\n" << r.log;
  EXPECT_FALSE(r.sim_docked_at_end);
  EXPECT_EQ(r.collisions, 0u) << r.log;
  EXPECT_LT(r.pre_dock_error_true_m, 0.05);
  std::cout << r.log << "pre-dock true error " << r.pre_dock_error_true_m << " m, docked at "
            << r.docked_at_s << " s\n";
}

TEST(DockingOnSim, TankWithNoisyPositionEstimate) {
  // 2 cm white noise on the position estimate (of the order of the filter's at the panel).
  for (std::uint64_t seed : {5u, 6u}) {
    const TankRun r = dock_in_tank(0.02, seed);
    EXPECT_TRUE(r.docked_step) << "seed " << seed << "\n" << r.log;
    EXPECT_TRUE(r.sim_docked_then) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.last.step, Step::kUndocked) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.collisions, 0u) << "seed " << seed;
    std::cout << "seed " << seed << ": pre-dock true error " << r.pre_dock_error_true_m
              << " m, docked at " << r.docked_at_s << " s\n";
  }
}

TEST(DockingOnSim, TankWithThePerturbationJet) {
  // The tank_currents scenario: the paper's 14 kgf jet beside the panel at 30-70 %, with
  // gusts. Seeds draw different jet levels and gusts.
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const TankRun r = dock_in_tank(0.0, seed, Step::kIdle, "tank_currents");
    EXPECT_TRUE(r.docked_step) << "seed " << seed << "\n" << r.log;
    EXPECT_TRUE(r.sim_docked_then) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.last.step, Step::kUndocked) << "seed " << seed << "\n" << r.log;
    std::cout << "jet seed " << seed << ": pre-dock true error " << r.pre_dock_error_true_m
              << " m, docked at " << r.docked_at_s << " s, attempt " << r.last.attempt
              << ", collisions " << r.collisions << "\n";
  }
}

TEST(DockingOnSim, SeaFromFarAwayWithACurrent) {
  // The sea scenario: 28 m from the panel at 1 m depth (panel at 5.1 m), a mean current
  // with gusts: the approach step matters here.
  const TankRun r = dock_in_tank(0.0, 1, Step::kIdle, "sea");
  EXPECT_TRUE(r.docked_step) << r.log;
  EXPECT_TRUE(r.sim_docked_then) << r.log;
  EXPECT_EQ(r.last.step, Step::kUndocked) << r.last.failure << "\n" << r.log;
  EXPECT_EQ(r.collisions, 0u) << r.log;
  std::cout << r.log << "sea: pre-dock true error " << r.pre_dock_error_true_m << " m, docked at "
            << r.docked_at_s << " s\n";
}

TEST(DockingOnSim, AbortInEachStepBacksOffWithoutCollision) {
  for (Step s : {Step::kCenter, Step::kDockFar, Step::kDockNear, Step::kPush, Step::kDocked}) {
    const TankRun r = dock_in_tank(0.0, 3, s);
    ASSERT_TRUE(r.aborted) << to_string(s) << "\n" << r.log;
    EXPECT_EQ(r.last.step, Step::kAborted) << to_string(s) << "\n" << r.log;
    EXPECT_FALSE(r.last.failed) << to_string(s);  // an operator abort, not a failure
    EXPECT_EQ(r.collisions, 0u) << to_string(s) << "\n" << r.log;
    EXPECT_FALSE(r.sim_docked_at_end) << to_string(s);
    // Backed off: at least most of backoff_m (1 m) further from the panel than at the abort.
    EXPECT_GT(r.x_p_at_end_m, r.x_p_at_abort_m + 0.7) << to_string(s) << "\n" << r.log;
  }
}

// The navigation filter in the loop: the simulator's DVL, AHRS and depth feed the EKF
// (tank initialisation: the vehicle at its known start, the panel from the first
// detection); the panel detections are a stand-in computed from the true camera pose with
// seeded noise (0.5 % of range + 1 cm, 1 deg) at 5 Hz while the panel is in a 60 deg field
// of view between 1 and 8 m. The manoeuvre and the controller see only the filter's output.
struct NavRun {
  TankRun run;
  double pre_dock_error_est_m = 1e9;  // the filter's view of the same
};

// The simulator's seat: x_P of the vehicle origin when docked (tank scenarios).
double dock_seat_x_p() {
  const auto scfg =
      triton::sim::load_scenario(triton::test::source_dir() + "/config/scenarios/tank.pbtxt");
  return scfg.docking().docked_pose_p().x();
}

NavRun dock_with_nav(std::uint64_t seed, const std::string& scenario) {
  const auto scfg = triton::sim::load_scenario(triton::test::source_dir() + "/config/scenarios/" +
                                               scenario + ".pbtxt");
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, triton::test::source_dir()),
                             seed);
  sim.set_cameras_enabled(false);
  auto ncfg = triton::config::load<triton::config::NavConfig>(triton::test::source_dir() +
                                                              "/config/vehicle/nav/ekf.pbtxt");
  ncfg.set_init_mode(triton::config::NavConfig::INIT_TANK);
  ncfg.set_init_x_m(scfg.initial_pose_w().x());
  ncfg.set_init_y_m(scfg.initial_pose_w().y());
  ncfg.set_init_z_m(scfg.initial_pose_w().z());
  // The camera mount from the scenario itself (config/vehicle/nav/ekf.pbtxt carries the same
  // values).
  ncfg.mutable_camera()->set_x_m(scfg.front_camera().pose_b().x());
  ncfg.mutable_camera()->set_y_m(scfg.front_camera().pose_b().y());
  ncfg.mutable_camera()->set_z_m(scfg.front_camera().pose_b().z());
  triton::nav::Ekf ekf(ncfg);
  const auto ccfg = control::test::load_vehicle_config();
  control::CascadeController ctl(ccfg);
  const auto dcfg = triton::config::load<triton::config::DockingConfig>(
      triton::test::source_dir() + "/config/vehicle/docking.pbtxt");
  DockingManoeuvre m(dcfg);
  std::mt19937_64 rng(seed * 7919u + 1u);
  std::normal_distribution<double> n01(0.0, 1.0);
  const triton::sim::Pose T_w_p = sim.T_w_p();
  PanelEstimate truth_panel;
  truth_panel.valid = true;
  truth_panel.p_w_p_m = T_w_p.translation();
  truth_panel.yaw_rad = triton::geometry::rpy_zyx(T_w_p.linear())(2);

  NavRun nr;
  TankRun& r = nr.run;
  Inputs in;
  double yaw_rate = 0.0;
  double last_vision_s = -1e9;
  m.start(0.0);
  triton::sim::SensorOutputs so;
  for (int k = 0; k < 3000 && !r.last.finished; ++k) {
    const double t = sim.time_s();
    triton::nav::NavInputs ni;
    ni.ahrs = so.ahrs;
    ni.dvl = so.dvl;
    ni.depth = so.depth;
    ni.usbl = so.usbl_delivered;
    if (!so.ahrs.empty())
      yaw_rate = so.ahrs.back().omega_b_radps().z();
    // Detection stand-in at 5 Hz.
    const triton::sim::Pose T_c_p = sim.T_w_front().inverse() * T_w_p;
    const Eigen::Vector3d p_c = T_c_p.translation();
    const double range = p_c.norm();
    if (t - last_vision_s >= 0.2 - 1e-9 && p_c.z() > 1.0 && range < 8.0 &&
        std::abs(std::atan2(p_c.x(), p_c.z())) < M_PI / 6) {
      last_vision_s = t;
      triton::nav::VisionPanelMeasurement v;
      v.stamp_s = t;
      const double sp = 0.005 * range + 0.01;
      const double sa = 0.0175;
      v.p_c_p_m = p_c + sp * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
      v.r_c_p =
          T_c_p.linear() * triton::geometry::rot_zyx(sa * n01(rng), sa * n01(rng), sa * n01(rng));
      v.covariance.setZero();
      v.covariance.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() * sp * sp;
      v.covariance.bottomRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * sa * sa;
      ni.vision.push_back(v);
    }
    const triton::nav::NavOutputs no = ekf.update(ni, t);
    in.vehicle = control::vehicle_state_from(no.nav, yaw_rate);
    in.panel = panel_from(no.panel);
    in.panel.valid = in.panel.valid && no.nav.initialised();
    const auto& vc = ekf.counters(triton::nav::kVisionPanel);
    if (vc.accepted() > in.vision_updates)
      in.last_detection_s = t;
    in.vision_updates = vc.accepted();

    const auto& b = sim.body();
    r.last = m.update(in, t);
    for (const auto& e : r.last.events)
      r.log += std::to_string(t) + " s: " + e + " [true x_P " +
               std::to_string((T_w_p.inverse() * b.p_w).x()) + ", sim docked " +
               (sim.docked() ? "yes" : "no") + "]\n";
    if (r.last.step == Step::kPush && r.pre_dock_error_true_m > 1e8) {
      const Eigen::Vector3d wp_true =
          m.waypoint_w(truth_panel, m.origin_x_p(dcfg.dock_near_m())).head<3>();
      r.pre_dock_error_true_m = (b.p_w - wp_true).norm();
      const Eigen::Vector3d wp_est =
          m.waypoint_w(in.panel, m.origin_x_p(dcfg.dock_near_m())).head<3>();
      nr.pre_dock_error_est_m = (in.vehicle.p_w_b_m - wp_est).norm();
    }
    if (r.last.docked && !r.docked_step) {
      r.docked_step = true;
      r.sim_docked_then = sim.docked();
      r.docked_at_s = t;
      r.x_p_at_docked_m = (T_w_p.inverse() * b.p_w).x();
    }
    if (r.docked_step && r.last.docked && t > r.docked_at_s + 10.0)
      m.undock(t);
    const control::Output c = ctl.update(r.last.request, in.vehicle, t);
    triton::hw::ThrusterSetpoints sp;
    control::to_setpoints(c, t, &sp);
    sim.set_thrusters(sp);
    so = sim.step(0.1);
  }
  r.collisions = sim.collisions();
  r.sim_docked_at_end = sim.docked();
  const auto& dvl = ekf.counters(triton::nav::kDvl);
  r.log += "dvl accepted " + std::to_string(dvl.accepted()) + ", rejected by the gate " +
           std::to_string(dvl.rejected_gate()) + "\n";
  return nr;
}

TEST(DockingOnSim, TankWithTheNavigationFilterInTheLoop) {
  // What the manoeuvre must do with the filter's estimates: a full dock / undock cycle on
  // the first attempt, its docked decision taken with the vehicle really stopped at the
  // panel. (Before push_speed_mps, the 0.3 m/s stop at the seat made the filter overshoot by
  // 30 cm, the seat check failed and every push timed out.) Whether the probes really
  // seated depends on the navigation and perception accuracy (the funnels take 10 cm); it
  // is printed, not asserted: this stand-in's detection noise is not the detector's.
  for (std::uint64_t seed : {1u, 2u}) {
    const NavRun nr = dock_with_nav(seed, "tank_currents");
    const TankRun& r = nr.run;
    EXPECT_TRUE(r.docked_step) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.last.step, Step::kUndocked) << "seed " << seed << "\n" << r.log;
    EXPECT_EQ(r.last.attempt, 1u) << "seed " << seed << "\n" << r.log;
    EXPECT_LT(std::abs(r.x_p_at_docked_m - dock_seat_x_p()), 0.05) << "seed " << seed << "\n"
                                                                   << r.log;
    std::cout << r.log << "nav seed " << seed << ": pre-dock error true " << r.pre_dock_error_true_m
              << " m, estimated " << nr.pre_dock_error_est_m << " m, docked at " << r.docked_at_s
              << " s, simulator seated: " << (r.sim_docked_then ? "yes" : "no") << ", collisions "
              << r.collisions << "\n";
  }
}

}  // namespace
}  // namespace triton::docking
