// Docking capture and release, collisions, homing current at a joint limit,
// valve and hot-stab logic, determinism for a seed.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_test_util.hpp"
#include "triton/geometry.hpp"

namespace ts = triton::sim;
using triton::sim::testing::quiet_tank;
using triton::sim::testing::scenario;
using triton::sim::testing::setpoints;

namespace {

void set_pose_p(ts::Simulator* sim, const ts::Pose& T_p_b) {
  const ts::Pose T = sim->T_w_p() * T_p_b;
  sim->body().p_w = T.translation();
  sim->body().q_w_b = Eigen::Quaterniond(T.linear());
  sim->body().v_b.setZero();
  sim->body().w_b.setZero();
}

ts::Pose offset(const ts::Pose& base, double dx_p, double dy_p, double dz_p) {
  ts::Pose T = base;
  T.translation() += ts::Vec3(dx_p, dy_p, dz_p);
  return T;
}
}  // namespace

TEST(Docking, CaptureSeatWithOffsetAndReleaseOnReverseThrust) {
  const auto cfg = quiet_tank();
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 21);
  const ts::Pose dock = sim.panel().T_p_b_dock();
  set_pose_p(&sim, offset(dock, 0.12, 0.04, -0.03));  // 12 cm out, 5 cm off the axis
  sim.set_thrusters(setpoints({0.8, 0.8, 0, 0, 0}));
  sim.step(6.0);
  ASSERT_TRUE(sim.docked());
  EXPECT_EQ(sim.collisions(), 0u);
  const ts::Pose seat = sim.T_p_b();
  const double sig = cfg.docking().seat_sigma_m();
  EXPECT_LT((seat.translation() - dock.translation()).norm(), 6 * sig);
  EXPECT_GT((seat.translation() - dock.translation()).norm(), 0.0);  // a real seating offset
  // Held while pushing, and still held with zero thrust.
  sim.set_thrusters(setpoints({0, 0, 0, 0, 0}));
  sim.step(3.0);
  EXPECT_TRUE(sim.docked());
  EXPECT_LT((sim.T_p_b().translation() - seat.translation()).norm(), 1e-9);
  // Reverse thrust releases and the vehicle backs off.
  sim.set_thrusters(setpoints({-0.8, -0.8, 0, 0, 0}));
  sim.step(4.0);
  EXPECT_FALSE(sim.docked());
  EXPECT_GT(sim.T_p_b().translation().x(), dock.translation().x() + 0.3);
  // Re-docking gives a different seat (the arm base shifts relative to the panel).
  sim.set_thrusters(setpoints({0.8, 0.8, 0, 0, 0}));
  sim.step(12.0);
  ASSERT_TRUE(sim.docked());
  EXPECT_GT((sim.T_p_b().translation() - seat.translation()).norm(), 1e-6);
  EXPECT_EQ(sim.truth().docking_count(), 2u);
}

TEST(Docking, HittingTheStructureOutsideTheFunnelsIsACollision) {
  const auto cfg = quiet_tank();
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 22);
  const ts::Pose dock = sim.panel().T_p_b_dock();
  set_pose_p(&sim, offset(dock, 0.5, 0.3, 0));  // 30 cm off: outside the 10 cm funnels
  sim.set_thrusters(setpoints({0.8, 0.8, 0, 0, 0}));
  sim.step(8.0);
  EXPECT_FALSE(sim.docked());
  EXPECT_GE(sim.collisions(), 1u);
  // Contact is resolved: no hull point is inside the structure.
  for (const auto& pb : sim.hull_points_b()) {
    double d;
    ts::Vec3 n;
    std::string what;
    EXPECT_FALSE(sim.panel().penetration(sim.T_p_b() * pb, &d, &n, &what) && d > 0.01);
  }
  const auto truth = sim.truth();
  ASSERT_GE(truth.recent_contacts_size(), 1);
  EXPECT_EQ(truth.recent_contacts(0).what(), "structure");
}

TEST(Arm, RelativeEncodersAndHomingCurrentRiseAtALimit) {
  const auto cfg = quiet_tank();
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 23);
  auto out = sim.step(0.1);
  ASSERT_FALSE(out.arm_state.empty());
  for (double p : out.arm_state.back().position_rad()) {
    EXPECT_NEAR(p, 0.0, 1e-9);  // relative encoders read zero at power-up
  }
  triton::hw::ArmJointVelocityCommand cmd;
  for (double v : {0.0, 0.3, 0.0, 0.0}) {
    cmd.add_qdot_radps(v);
  }
  sim.set_arm_velocity(cmd);
  out = sim.step(0.5);
  const double moving = out.arm_currents.back().current_a(1);
  const auto& j = cfg.arm().joint(1);
  EXPECT_NEAR(moving, j.free_current_a() + j.moving_current_a_per_radps() * 0.3, 0.15);
  // Drive until the limit (0.15 rad away from 0.45 to 0.6, + miscalibration).
  out = sim.step(3.0);
  const double stalled = out.arm_currents.back().current_a(1);
  EXPECT_NEAR(stalled, j.stall_current_a(), 0.15);
  EXPECT_GT(stalled, moving + 1.0);
  // At the limit the encoder stops; the true limit is off the nominal one by a small error.
  const double enc = out.arm_state.back().position_rad(1);
  EXPECT_NEAR(enc + sim.arm().encoder_offset()[1], sim.arm().q()[1],
              cfg.arm().encoder_resolution_rad());
  EXPECT_NEAR(sim.arm().q()[1], j.max_rad(), 5 * cfg.arm().zero_error_sigma_rad());
  EXPECT_NE(sim.arm().q()[1], j.max_rad());
}

TEST(Valve, EngagesOnlyWithinToleranceAndStopsAtQuarterTurn) {
  const auto cfg = scenario("tank");
  ts::Valve v(cfg.valve());
  ts::Pose e = ts::Pose::Identity();
  // x_E down (+z_P), y_E along the crossbar (y_P at angle 0).
  e.linear() = triton::geometry::rot_zyx(0, -M_PI / 2, 0) * triton::geometry::rot_zyx(0, 0, 0);
  ASSERT_NEAR(e.linear().col(0).z(), 1.0, 1e-9);
  e.translation() = v.cross_p() + ts::Vec3(0.01, 0.005, 0);
  EXPECT_TRUE(v.engaged(e));
  e.translation() = v.cross_p() + ts::Vec3(0.03, 0, 0);
  EXPECT_FALSE(v.engaged(e));  // 3 cm off, tolerance 2 cm
  e.translation() = v.cross_p();
  ts::Pose rolled = e;
  rolled.linear() = e.linear() * Eigen::AngleAxisd(M_PI / 2, ts::Vec3::UnitX()).toRotationMatrix();
  EXPECT_FALSE(v.engaged(rolled));  // V notch across the bar
  EXPECT_TRUE(v.blocks(-1));        // end stop at 0
  EXPECT_FALSE(v.blocks(+1));
  v.turn(2.0);
  EXPECT_DOUBLE_EQ(v.angle_rad(), cfg.valve().range_rad());
  EXPECT_TRUE(v.blocks(+1));
  auto stiff = cfg.valve();
  stiff.set_friction_torque_nm(10);  // more than the wrist can give
  EXPECT_TRUE(ts::Valve(stiff).blocks(+1));
}

TEST(HotStab, GraspUnplugAlongAxisJamSidewaysPlugWithinTolerance) {
  const auto cfg = scenario("tank");
  const double shelf = cfg.panel().shelf_z_m();
  ts::HotStab s(cfg.hotstab(), shelf);
  const ts::Vec3 top = s.socket_top_p();
  ts::Pose e = ts::Pose::Identity();
  e.linear() = triton::geometry::rot_zyx(0, -M_PI / 2,
                                         0);  // x_E down (+z_P): the stab along the socket axis
  e.translation() = top + ts::Vec3(0.03, 0, 0);
  s.update(e, 0.3, true);
  EXPECT_FALSE(s.grasped());  // 3 cm from the handle
  e.translation() = top + ts::Vec3(0.005, 0, 0);
  EXPECT_DOUBLE_EQ(s.update(e, 0.5, true), 0.3);
  EXPECT_TRUE(s.grasped());
  // Pull up along the axis.
  for (double lift = 0; lift <= 0.12; lift += 0.005) {
    e.translation() = top + ts::Vec3(0.005, 0, -lift);
    s.update(e, 0.3, true);
    if (lift > 0 && lift < cfg.hotstab().insert_depth_m()) {
      EXPECT_EQ(s.state(), triton::sim::HOTSTAB_IN_SOCKET);
    }
  }
  EXPECT_EQ(s.state(), triton::sim::HOTSTAB_FREE);
  // Plug 4 cm off the axis (outside the funnel's mouth): rests beside the socket, not plugged.
  for (double lift = 0.12; lift >= -0.01; lift -= 0.005) {
    e.translation() = top + ts::Vec3(0.04, 0, -lift);
    s.update(e, 0.3, true);
  }
  EXPECT_EQ(s.state(), triton::sim::HOTSTAB_FREE);
  // Back up and plug 1.5 cm off: the funnel socket (2 cm) takes it.
  for (double lift = 0.12; lift >= 0; lift -= 0.005) {
    e.translation() = top + ts::Vec3(0.015, 0, -lift);
    s.update(e, 0.3, true);
  }
  e.translation() = top + ts::Vec3(0.0, 0, 0.001);
  s.update(e, 0.3, true);
  EXPECT_EQ(s.state(), triton::sim::HOTSTAB_PLUGGED);
  // Sideways pull while in the socket jams and the gripper slips off.
  e.translation() = top + ts::Vec3(0.0, 0, -0.02);
  s.update(e, 0.3, true);
  e.translation() = top + ts::Vec3(0.05, 0, -0.02);
  s.update(e, 0.3, true);
  EXPECT_FALSE(s.grasped());
  EXPECT_EQ(s.jams(), 1);
  EXPECT_NE(s.state(), triton::sim::HOTSTAB_FREE);
}

TEST(Determinism, SameSeedSameOutputsDifferentSeedDifferent) {
  auto cfg = scenario("tank_currents");
  cfg.mutable_stereo_camera()->set_enabled(false);
  const auto assets = ts::testing::assets(cfg);
  auto run = [&](uint64_t seed) {
    ts::Simulator sim(cfg, assets, seed);
    std::string all;
    sim.set_thrusters(setpoints({0.4, 0.3, 0.2, 0.2, 0.1}));
    for (int k = 0; k < 40; ++k) {
      const auto out = sim.step(0.25);
      for (const auto& m : out.dvl)
        all += m.SerializeAsString();
      for (const auto& m : out.ahrs)
        all += m.SerializeAsString();
      for (const auto& m : out.depth)
        all += m.SerializeAsString();
      for (const auto& m : out.arm_currents)
        all += m.SerializeAsString();
      for (const auto& m : out.images)
        all += m.SerializeAsString();
      all += sim.truth().SerializeAsString();
    }
    return all;
  };
  const std::string a = run(7), b = run(7), c = run(8);
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
}
