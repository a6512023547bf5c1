// The as-built world: drawn per seed around the drawings by the scenario's tolerances,
// reported, the nominal world untouched, bad tolerances refused naming the file and field.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_util.hpp"
#include "triton/config.hpp"
#include "triton/sim/as_built.hpp"

namespace ts = triton::sim;
using ts::testing::assets;
using ts::testing::scenario;

namespace {

triton::config::SimConfig as_built(const std::string& name) {
  auto c = scenario(name);
  c.set_world(triton::config::WORLD_AS_BUILT);
  return c;
}

double sd(const std::vector<double>& v) {
  double m = 0, s = 0;
  for (double x : v)
    m += x / static_cast<double>(v.size());
  for (double x : v)
    s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

}  // namespace

TEST(AsBuiltWorld, NominalWorldIsTheScenarioExactly) {
  const auto cfg = scenario("tank");
  const auto a = assets(cfg);
  const ts::DrawnWorld w = ts::draw_world(cfg, a, 7);
  EXPECT_FALSE(w.record.as_built());
  EXPECT_EQ(w.cfg.SerializeAsString(), cfg.SerializeAsString());
  EXPECT_EQ(w.assets.front.K, a.front.K);
  EXPECT_TRUE(w.record.infeasible().empty()) << w.record.infeasible();
  ts::Simulator sim(cfg, a, 7);
  EXPECT_FALSE(sim.truth().as_built().as_built());
}

TEST(AsBuiltWorld, DrawnPerSeedReproduciblyAndReported) {
  const auto cfg = as_built("tank");
  const auto a = assets(cfg);
  const ts::DrawnWorld w1 = ts::draw_world(cfg, a, 11), w2 = ts::draw_world(cfg, a, 11),
                       w3 = ts::draw_world(cfg, a, 12);
  EXPECT_TRUE(w1.record.as_built());
  EXPECT_EQ(w1.record.SerializeAsString(), w2.record.SerializeAsString());
  EXPECT_NE(w1.record.SerializeAsString(), w3.record.SerializeAsString());
  // What was drawn is what the world is.
  EXPECT_NEAR(w1.assets.front.K(0, 0), a.front.K(0, 0) * (1 + w1.record.front().fx_rel()), 1e-9);
  EXPECT_NEAR(w1.cfg.valve().position_p_m().x(),
              cfg.valve().position_p_m().x() + w1.record.valve_p_m().x(), 1e-12);
  EXPECT_NEAR(w1.cfg.panel().face_width_m(),
              cfg.panel().face_width_m() * (1 + w1.record.template_scale()), 1e-12);
  EXPECT_NEAR(w1.cfg.front_camera().pose_b().yaw(),
              cfg.front_camera().pose_b().yaw() + w1.record.front().mount_rpy_rad().z(), 1e-12);
  ASSERT_EQ(w1.record.thruster_size(), cfg.thruster_size());
  EXPECT_NEAR(w1.cfg.thruster(0).max_thrust_n(),
              cfg.thruster(0).max_thrust_n() * w1.record.thruster(0).gain(), 1e-9);
  // The simulator runs the drawn world and reports it in its truth.
  ts::Simulator sim(cfg, a, 11);
  const auto g = sim.truth();
  EXPECT_TRUE(g.as_built().as_built());
  EXPECT_NEAR(sim.valve().cross_p().y() - cfg.valve().position_p_m().y(),
              g.as_built().valve_p_m().y(), 1e-12);
}

TEST(AsBuiltWorld, DeviationsHaveTheScenarioTolerances) {
  // Over 400 draws the sample sd of each quantity is within 15 % of its tolerance, and no
  // draw is beyond the 3-sigma truncation.
  const auto cfg = as_built("tank");
  const auto a = assets(cfg);
  const auto& tol = cfg.as_built();
  std::vector<double> fx, cx, yaw, valve, wb, gain, db;
  for (uint64_t s = 1; s <= 400; ++s) {
    const auto r = ts::draw_world(cfg, a, s).record;
    fx.push_back(r.front().fx_rel());
    cx.push_back(r.front().cx_px());
    yaw.push_back(r.front().mount_rpy_rad().z());
    valve.push_back(r.valve_p_m().x());
    wb.push_back(r.w_minus_b_n());
    gain.push_back(r.thruster(2).gain() - 1);
    db.push_back(r.thruster(2).dead_band());
    EXPECT_LE(std::abs(r.valve_p_m().z()), 3 * tol.panel_object_sigma_m() + 1e-12);
    EXPECT_GE(r.thruster(0).reverse_ratio(), tol.thruster_reverse_ratio_min());
  }
  EXPECT_NEAR(sd(fx), tol.front_focal_sigma(), 0.15 * tol.front_focal_sigma());
  EXPECT_NEAR(sd(cx), tol.front_principal_point_sigma_px(),
              0.15 * tol.front_principal_point_sigma_px());
  EXPECT_NEAR(sd(yaw), tol.camera_rotation_sigma_rad(), 0.15 * tol.camera_rotation_sigma_rad());
  EXPECT_NEAR(sd(valve), tol.panel_object_sigma_m(), 0.15 * tol.panel_object_sigma_m());
  EXPECT_NEAR(sd(wb), tol.buoyancy_sigma_n(), 0.15 * tol.buoyancy_sigma_n());
  EXPECT_NEAR(sd(gain), tol.thruster_gain_sigma(), 0.15 * tol.thruster_gain_sigma());
  // Uniform in [0, max]: sd = max / sqrt(12).
  EXPECT_NEAR(sd(db), tol.thruster_dead_band_max() / std::sqrt(12.0),
              0.15 * tol.thruster_dead_band_max() / std::sqrt(12.0));
}

TEST(AsBuiltWorld, OtherComponentsNoiseIsUnchangedByTheDraw) {
  // The draw has its own stream: the DVL's bias (drawn from its own) is the same in both.
  auto nominal = scenario("tank");
  const auto a = assets(nominal);
  ts::Simulator s1(nominal, a, 5), s2(as_built("tank"), a, 5);
  EXPECT_EQ(s1.dvl().bias(), s2.dvl().bias());
  EXPECT_EQ(s1.ahrs().yaw_bias_rad(), s2.ahrs().yaw_bias_rad());
}

TEST(AsBuiltWorld, ThrusterDeadBandGivesNoThrustBelowIt) {
  auto cfg = scenario("tank");
  cfg.mutable_thruster(0)->set_dead_band(0.1);
  const ts::Thrusters t(cfg.thruster());
  EXPECT_EQ(t.steady_force_n(0, 0.09), 0.0);
  EXPECT_EQ(t.steady_force_n(0, -0.09), 0.0);
  EXPECT_NEAR(t.steady_force_n(0, 0.5), cfg.thruster(0).max_thrust_n() * 0.25, 1e-9);
  EXPECT_NEAR(t.steady_force_n(1, 0.05), cfg.thruster(1).max_thrust_n() * 0.0025, 1e-9);
}

TEST(AsBuiltWorld, BadTolerancesAreRefusedNamingFileLineAndField) {
  for (const char* bad : {"as_built { mass_sigma: -0.1 }", "as_built { funnel_sigma_m: nan }",
                          "as_built { thruster_reverse_ratio_min: 2 }"}) {
    try {
      triton::config::parse<triton::config::SimConfig>(std::string("name: \"t\"\n") + bad,
                                                       "scen.pbtxt");
      FAIL() << "accepted: " << bad;
    } catch (const triton::config::ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("scen.pbtxt:2"), std::string::npos) << what;
      EXPECT_NE(what.find("as_built."), std::string::npos) << what;
    }
  }
}

TEST(AsBuiltWorld, SensorOverlayHoldsOnlyInTheAsBuiltWorld) {
  auto cfg = scenario("sea");
  cfg.mutable_as_built()->mutable_sensors()->mutable_usbl()->set_sigma_m(2.5);
  cfg.mutable_as_built()->mutable_sensors()->mutable_dvl()->set_dropout_probability(0.2);
  EXPECT_EQ(ts::draw_world(cfg, assets(cfg), 1).cfg.usbl().sigma_m(), cfg.usbl().sigma_m());
  cfg.set_world(triton::config::WORLD_AS_BUILT);
  const auto w = ts::draw_world(cfg, assets(cfg), 1);
  EXPECT_EQ(w.cfg.usbl().sigma_m(), 2.5);
  EXPECT_EQ(w.cfg.dvl().dropout_probability(), 0.2);
  // Fields the overlay does not set keep the scenario's values.
  EXPECT_EQ(w.cfg.usbl().head_w_m().x(), cfg.usbl().head_w_m().x());
  EXPECT_EQ(w.cfg.dvl().rate_hz(), cfg.dvl().rate_hz());
}

TEST(AsBuiltWorld, AVehicleItsThrustersCannotHoldIsReportedInfeasible) {
  auto cfg = as_built("tank");
  // Two heave thrusters of 28.44 N: 57 N down; 80 % of it may hold the buoyancy.
  cfg.mutable_vehicle()->set_w_minus_b_n(-45);
  EXPECT_EQ(ts::infeasible_reason(cfg), "");
  cfg.mutable_vehicle()->set_w_minus_b_n(-47);
  EXPECT_NE(ts::infeasible_reason(cfg).find("cannot hold depth"), std::string::npos);
  // Heavy: the reverse thrust counts.
  cfg.mutable_vehicle()->set_w_minus_b_n(40);
  for (auto& t : *cfg.mutable_thruster())
    t.set_reverse_ratio(0.8);
  EXPECT_NE(ts::infeasible_reason(cfg).find("cannot hold depth"), std::string::npos);
}

TEST(AsBuiltWorld, AnObjectOutOfReachIsReportedInfeasible) {
  auto cfg = as_built("tank");
  EXPECT_EQ(ts::infeasible_reason(cfg), "");
  cfg.mutable_valve()->mutable_position_p_m()->set_x(1.5);
  const std::string why = ts::infeasible_reason(cfg);
  EXPECT_NE(why.find("valve out of the arm's reach"), std::string::npos) << why;
  EXPECT_NE(ts::draw_world(cfg, assets(cfg), 3).record.infeasible().find("valve out of"),
            std::string::npos);
}
