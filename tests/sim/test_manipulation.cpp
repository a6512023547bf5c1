// Manipulation through the simulator's own loop: dock, drive the arm with
// joint velocity commands onto the valve and turn it to its end stop (wrist
// current rises), then grasp the hot stab and pull it out along its axis.
// The test solves the arm's inverse kinematics on the true geometry (tests
// may use ground truth; the vehicle never does).
#include <gtest/gtest.h>

#include <cmath>

#include "arm_test_util.hpp"
#include "sim_test_util.hpp"

namespace ts = triton::sim;
using triton::sim::testing::drive;
using triton::sim::testing::grip;
using triton::sim::testing::scenario;
using triton::sim::testing::setpoints;
using triton::sim::testing::solve;
using triton::sim::testing::T_p_e;
using triton::sim::testing::wrist;

TEST(Manipulation, DockTurnTheValveThenUnplugTheHotStab) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 31);
  // Dock: start 12 cm out of the funnels and push.
  ts::Pose start = sim.panel().T_p_b_dock();
  start.translation().x() += 0.12;
  const ts::Pose T = sim.T_w_p() * start;
  sim.body().p_w = T.translation();
  sim.body().q_w_b = Eigen::Quaterniond(T.linear());
  sim.set_thrusters(setpoints({0.6, 0.6, 0, 0, 0}));
  sim.step(5);
  ASSERT_TRUE(sim.docked());
  // The parked gripper is a few millimetres from the face: fold the elbow back first.
  ts::JointVec clear = sim.arm().q();
  clear[2] = -2.1;
  drive(sim, clear, 5);

  // Valve: find the wrist roll that lays the V notch along the crossbar.
  const ts::Vec3 cross = sim.valve().cross_p();
  ts::JointVec q = solve(sim, cross, 0);
  double best_roll = 0, best_dot = -1;
  for (double r = -3.0; r <= 3.0; r += 0.005) {
    ts::JointVec c = q;
    c[3] = r;
    const ts::Vec3 ye = T_p_e(sim, c).linear().col(1);
    const double d = std::abs(ye.y());  // crossbar along y_P at angle 0
    if (d > best_dot + 1e-9 || (d > best_dot - 1e-9 && std::abs(r) < std::abs(best_roll))) {
      best_dot = d;
      best_roll = r;
    }
  }
  q[3] = best_roll;
  ts::JointVec above = solve(sim, cross - ts::Vec3(0, 0, 0.08), best_roll);
  drive(sim, above, 20);
  EXPECT_FALSE(sim.truth().valve_engaged());
  drive(sim, q, 10);
  ASSERT_TRUE(sim.truth().valve_engaged())
      << "tip " << (T_p_e(sim, sim.arm().q()).translation() - cross).norm();
  wrist(sim, 0.4, 6.0);  // 2.4 rad requested, the valve stops at pi/2
  const auto g = sim.truth();
  EXPECT_NEAR(g.valve_angle_rad(), cfg.valve().range_rad(), 1e-6);
  auto out = sim.step(1.0);
  ASSERT_FALSE(out.arm_currents.empty());
  EXPECT_GT(out.arm_currents.back().current_a(3), 0.8 * cfg.arm().joint(3).stall_current_a());
  wrist(sim, 0, 0.5);
  // Lift straight off the handle (a sideways move on it would slip the V tool off).
  drive(sim, solve(sim, cross - ts::Vec3(0, 0, 0.03), sim.arm().q()[3]), 10);

  // Hot stab: open, go down onto the handle, close, pull up along the axis.
  drive(sim, above, 20);
  grip(sim, triton::hw::GripperCommand::ACTION_OPEN);
  const ts::Vec3 handle = sim.hotstab().socket_top_p();
  drive(sim, solve(sim, handle - ts::Vec3(0, 0, 0.08), 0), 20);
  drive(sim, solve(sim, handle, 0), 10);
  grip(sim, triton::hw::GripperCommand::ACTION_CLOSE);
  ASSERT_TRUE(sim.hotstab().grasped());
  EXPECT_NEAR(sim.arm().gripper_opening(), 0.3, 1e-9);  // jaws stopped on the handle
  for (double lift = 0.01; lift <= 0.13; lift += 0.01) {
    drive(sim, solve(sim, handle - ts::Vec3(0, 0, lift), 0), 5);
  }
  EXPECT_EQ(sim.hotstab().state(), triton::sim::HOTSTAB_FREE);
  EXPECT_EQ(sim.hotstab().jams(), 0);
  EXPECT_LT((sim.hotstab().handle_p() - T_p_e(sim, sim.arm().q()).translation()).norm(), 1e-9);
  EXPECT_EQ(sim.arm_collisions(), 0u);
  EXPECT_EQ(sim.valve_slips(), 0u);
}
