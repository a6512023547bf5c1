// The EKF on the simulator's sensor models: DVL, AHRS, depth and
// surface USBL fixes delivered 2-10 s late, in the "sea" scenario, the
// vehicle driven by constant thrust. Tests may link the simulator; the
// filter only sees the hardware-interface messages.
#include <gtest/gtest.h>

#include <boost/math/distributions/chi_squared.hpp>
#include <cstdio>

#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace tn = triton::nav;
namespace ts = triton::sim;

namespace {}  // namespace

TEST(NavEkfSim, ConsistentOnSimulatorSensors) {
  const int runs = 4;
  const double duration_s = 150, check_from_s = 40, dt_s = 0.05;
  auto cfg = ts::load_scenario(triton::test::source_dir() + "/config/scenarios/sea.pbtxt");
  const ts::SimAssets assets = ts::load_assets(cfg, triton::test::source_dir());
  auto nav_cfg = triton::config::load<triton::config::NavConfig>(triton::test::source_dir() +
                                                                 "/config/vehicle/nav/ekf.pbtxt");
  nav_cfg.set_panel_yaw_prior_rad(cfg.panel().pose_w().yaw());  // scenario prior
  // Constant thrust: the only accelerations are the thruster transients and
  // the currents' gusts, so a lower process noise than the shipped one (0.05,
  // which closed-loop docking needs; tests/docking/test_docking_sim) is right.
  nav_cfg.set_accel_noise(0.01);
  if (std::getenv("NAV_Q"))
    nav_cfg.set_accel_noise(std::atof(std::getenv("NAV_Q")));
  if (std::getenv("NAV_PN"))
    nav_cfg.set_position_noise(std::atof(std::getenv("NAV_PN")));
  double nees_sum = 0, nis_dvl = 0, nis_usbl = 0;
  long n_nees = 0, n_dvl = 0, n_usbl = 0, inside3 = 0, n_pos = 0;
  double se_h = 0;
  for (int r = 0; r < runs; ++r) {
    ts::Simulator sim(cfg, assets, 100 + static_cast<uint64_t>(r));
    sim.set_cameras_enabled(false);
    triton::hw::ThrusterSetpoints sp;
    for (double v : {0.35, 0.3, 0.82, 0.82, 0.1})
      sp.add_setpoint(v);
    sim.set_thrusters(sp);
    tn::Ekf ekf(nav_cfg);
    for (double t = 0; t < duration_s; t += dt_s) {
      const ts::SensorOutputs out = sim.step(dt_s);
      const auto dvl0 = ekf.counters(tn::kDvl).accepted();
      const auto usbl0 = ekf.counters(tn::kUsblVehicle).accepted();
      for (const auto& f : out.usbl_delivered)
        ekf.add_usbl(f, f.received_s());
      for (const auto& a : out.ahrs)
        ekf.add_ahrs(a);
      for (const auto& d : out.dvl)
        ekf.add_dvl(d);
      for (const auto& d : out.depth)
        ekf.add_depth(d);
      ekf.predict_to(sim.time_s());
      if (!ekf.initialised() || sim.time_s() < check_from_s)
        continue;
      if (ekf.counters(tn::kDvl).accepted() > dvl0) {
        nis_dvl += ekf.last_nis(tn::kDvl);
        ++n_dvl;
      }
      if (ekf.counters(tn::kUsblVehicle).accepted() > usbl0) {
        nis_usbl += ekf.last_nis(tn::kUsblVehicle);
        ++n_usbl;
      }
      // Truth (test only): vehicle position, velocity, panel pose.
      const auto& b = sim.body();
      tn::State truth;
      truth.segment<3>(tn::kP) = b.p_w;
      truth.segment<3>(tn::kV) = b.v_b;
      truth.segment<3>(tn::kL) = sim.T_w_p().translation();
      truth.segment<3>(tn::kA) = triton::geometry::rpy_zyx(sim.T_w_p().linear());
      // Vehicle-position NEES (3 dof) every 0.5 s.
      if (static_cast<long>(std::lround(t / dt_s)) % 10 == 0) {
        const tn::Vec3 e = ekf.state().segment<3>(tn::kP) - truth.segment<3>(tn::kP);
        const tn::Mat3 p = ekf.covariance().block<3, 3>(tn::kP, tn::kP);
        const double nees = e.dot(p.ldlt().solve(e));
        nees_sum += nees;
        ++n_nees;
        inside3 += nees < 14.16 ? 1 : 0;  // chi2(3) 99.7 %
        ++n_pos;
        se_h += e.head<2>().squaredNorm();
      }
    }
    EXPECT_GT(ekf.counters(tn::kUsblVehicle).accepted(), 20u);
    EXPECT_GT(ekf.counters(tn::kUsblPanel).accepted(), 5u);
  }
  ASSERT_GT(n_nees, 100);
  ASSERT_GT(n_dvl, 100);
  ASSERT_GT(n_usbl, 30);
  const double anees = nees_sum / n_nees;
  std::printf(
      "simulator sea scenario, %d runs x %.0f s: vehicle-position NEES mean %.2f (3 dof), "
      "%.1f %% of samples inside chi2 99.7 %%; NIS dvl %.2f (3 dof, n=%ld), usbl %.2f (3 "
      "dof, n=%ld); horizontal RMS error %.2f m\n",
      runs, duration_s, anees, 100.0 * inside3 / n_pos, nis_dvl / n_dvl, n_dvl, nis_usbl / n_usbl,
      n_usbl, std::sqrt(se_h / n_pos));
  // Samples are strongly correlated in time, so the bounds of the mean are
  // those of the number of independent USBL fixes (~one per 3 s), not of samples.
  const double n_ind = static_cast<double>(n_usbl);
  boost::math::chi_squared chi_u(3.0 * n_ind);
  EXPECT_GE(nis_usbl, boost::math::quantile(chi_u, 0.025));
  EXPECT_LE(nis_usbl, boost::math::quantile(chi_u, 0.975));
  EXPECT_GE(anees, boost::math::quantile(chi_u, 0.025) / n_ind);
  EXPECT_LE(anees, boost::math::quantile(chi_u, 0.975) / n_ind);
  EXPECT_GE(static_cast<double>(inside3) / static_cast<double>(n_pos), 0.95);
  // DVL samples are nearly independent (white noise, 5 Hz): 95 % bounds of the mean
  // widened for the unmodelled 2 mm/s bias.
  EXPECT_GT(nis_dvl / n_dvl, 3.0 * 0.6);
  EXPECT_LT(nis_dvl / n_dvl, 3.0 * 1.2);
}
