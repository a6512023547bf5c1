// Manipulation contacts (docs/simulator.md "Contacts"): the spring-mounted V tool on the
// valve handle absorbs misalignment up to its limit with a force the joint currents show and
// slips off beyond it; the hot stab plugs within the funnel's capture and jams half-way
// beyond it; an arm link driven into the structure stops there and is counted.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "arm_test_util.hpp"
#include "sim_test_util.hpp"
#include "triton/geometry.hpp"

namespace ts = triton::sim;
using triton::sim::testing::drive;
using triton::sim::testing::quiet_tank;
using triton::sim::testing::scenario;
using triton::sim::testing::setpoints;
using triton::sim::testing::solve;
using triton::sim::testing::T_p_e;
using triton::sim::testing::wrist;

namespace {

// A simulator docked by pushing from 12 cm out of the funnels.
std::unique_ptr<ts::Simulator> docked(const triton::config::SimConfig& cfg, uint64_t seed) {
  auto sim = std::make_unique<ts::Simulator>(cfg, ts::testing::assets(cfg), seed);
  ts::Pose start = sim->panel().T_p_b_dock();
  start.translation().x() += 0.12;
  const ts::Pose T = sim->T_w_p() * start;
  sim->body().p_w = T.translation();
  sim->body().q_w_b = Eigen::Quaterniond(T.linear());
  sim->set_thrusters(setpoints({0.6, 0.6, 0, 0, 0}));
  sim->step(5);
  // Docked, the parked gripper is a few millimetres from the face: fold the elbow back first.
  ts::JointVec clear = sim->arm().q();
  clear[2] = -2.1;
  drive(*sim, clear, 5);
  return sim;
}

// The wrist roll that lays the V notch (y_E) along the crossbar (y_P at angle 0) at joints q.
double notch_roll(ts::Simulator& sim, ts::JointVec q) {
  double best_roll = 0, best_dot = -1;
  for (double r = -3.0; r <= 3.0; r += 0.005) {
    q[3] = r;
    const double d = std::abs(T_p_e(sim, q).linear().col(1).y());
    if (d > best_dot + 1e-9 || (d > best_dot - 1e-9 && std::abs(r) < std::abs(best_roll))) {
      best_dot = d;
      best_roll = r;
    }
  }
  return best_roll;
}

// Mean of each joint's current over `seconds` of stepping with the present command.
ts::JointVec mean_currents(ts::Simulator& sim, double seconds) {
  const auto out = sim.step(seconds);
  ts::JointVec m{};
  for (const auto& c : out.arm_currents) {
    for (std::size_t j = 0; j < ts::kArmJoints; ++j) {
      m[j] += c.current_a(static_cast<int>(j)) / static_cast<double>(out.arm_currents.size());
    }
  }
  return m;
}

double max_of_first3(const ts::JointVec& v) {
  return std::max({v[0], v[1], v[2]});
}

// Tip and cross in P: the tip's offset from the valve's cross.
ts::Vec3 tip_off_cross(ts::Simulator& sim) {
  return T_p_e(sim, sim.arm().q()).translation() - sim.valve().cross_p();
}

}  // namespace

TEST(Contacts, VToolAbsorbsMisalignmentWithinItsLimitAndTheCurrentsShowIt) {
  const auto cfg = quiet_tank();
  auto sim = docked(cfg, 41);
  ASSERT_TRUE(sim->docked());
  const ts::Vec3 cross = sim->valve().cross_p();
  const double roll = notch_roll(*sim, solve(*sim, cross, 0));
  const ts::Vec3 off(0.012, 0.008, 0);  // 1.4 cm lateral, inside the 2 cm the V absorbs
  const ts::JointVec above = solve(*sim, cross + off - ts::Vec3(0, 0, 0.08), roll);
  drive(*sim, above, 20);
  ASSERT_FALSE(sim->truth().valve_engaged());
  // Free running: the wrist turning in the air, and the arm holding still.
  wrist(*sim, 0.4, 0.5);
  const ts::JointVec free_turn = mean_currents(*sim, 1.0);
  wrist(*sim, -0.4, 1.5);
  drive(*sim, above, 5);
  const ts::JointVec free_hold = mean_currents(*sim, 1.0);

  drive(*sim, solve(*sim, cross + off, sim->arm().q()[3]), 10);
  const auto g = sim->truth();
  ASSERT_TRUE(g.valve_engaged()) << "tip off the cross " << tip_off_cross(*sim).transpose();
  // The V tool's mount springs back with k x (500 N/m [A] on the lateral error).
  const double lateral = std::hypot(tip_off_cross(*sim).x(), tip_off_cross(*sim).y());
  EXPECT_NEAR(g.tool_force_n(), cfg.valve().compliance_n_per_m() * lateral, 0.5);
  EXPECT_GT(lateral, 0.01);
  const ts::JointVec hold = mean_currents(*sim, 1.0);
  // The contact force loads the shoulder and elbow through the Jacobian.
  EXPECT_GT(max_of_first3(hold), max_of_first3(free_hold) + 0.15)
      << "holding " << max_of_first3(hold) << " A, free " << max_of_first3(free_hold) << " A";

  // Turning: the handle's running torque on the wrist, above the free-running current.
  const double a0 = sim->valve().angle_rad();
  wrist(*sim, 0.4, 0.5);
  const ts::JointVec turn = mean_currents(*sim, 1.0);
  EXPECT_GT(sim->valve().angle_rad() - a0, 0.5);
  EXPECT_GT(turn[3], free_turn[3] + 0.25)
      << "turning " << turn[3] << " A, free running " << free_turn[3] << " A";
  // Below the vehicle's end-stop threshold (1.5 A in config/vehicle), so turning is not a stop.
  EXPECT_LT(turn[3], 1.5);
  wrist(*sim, 0.4, 4.0);
  EXPECT_NEAR(sim->valve().angle_rad(), cfg.valve().range_rad(), 1e-6);
  EXPECT_EQ(sim->valve_slips(), 0u);
  EXPECT_EQ(sim->arm_collisions(), 0u);
}

TEST(Contacts, VToolSlipsOffBeyondItsLimitAndTheValveStopsTurning) {
  const auto cfg = quiet_tank();
  auto sim = docked(cfg, 43);
  ASSERT_TRUE(sim->docked());
  const ts::Vec3 cross = sim->valve().cross_p();
  const double roll = notch_roll(*sim, solve(*sim, cross, 0));
  drive(*sim, solve(*sim, cross - ts::Vec3(0, 0, 0.08), roll), 20);
  // 2.6 cm off: beyond what the V absorbs, never engaged, the wrist turns freely.
  drive(*sim, solve(*sim, cross + ts::Vec3(0.026, 0, 0), roll), 10);
  EXPECT_FALSE(sim->truth().valve_engaged());
  wrist(*sim, 0.4, 1.0);
  EXPECT_EQ(sim->valve().angle_rad(), 0.0);
  wrist(*sim, -0.4, 1.0);
  // On the cross: engaged, turns.
  drive(*sim, solve(*sim, cross, sim->arm().q()[3]), 10);
  ASSERT_TRUE(sim->truth().valve_engaged());
  wrist(*sim, 0.4, 1.0);
  const double turned = sim->valve().angle_rad();
  EXPECT_GT(turned, 0.3);
  wrist(*sim, 0, 0.1);
  // Pulled sideways at the bar's height: the spring takes 2 cm, then the tool slips off.
  double force_max = 0;
  const double q4 = sim->arm().q()[3];
  for (double dx = 0.0025; dx <= 0.03 + 1e-9; dx += 0.0025) {
    drive(*sim, solve(*sim, cross + ts::Vec3(dx, 0, 0), q4), 3);
    force_max = std::max(force_max, sim->truth().tool_force_n());
  }
  EXPECT_FALSE(sim->truth().valve_engaged());
  EXPECT_EQ(sim->valve_slips(), 1u);
  EXPECT_GT(force_max, 0.8 * cfg.valve().compliance_n_per_m() * cfg.valve().engage_tolerance_m());
  EXPECT_EQ(sim->truth().tool_force_n(), 0.0);
  wrist(*sim, 0.4, 1.0);
  EXPECT_DOUBLE_EQ(sim->valve().angle_rad(), turned);  // the valve no longer turns
}

TEST(Contacts, StabPlugsWithinTheFunnelCaptureAndJamsHalfWayBeyondIt) {
  const auto cfg = scenario("tank");
  const auto& hc = cfg.hotstab();
  const double shelf = cfg.panel().shelf_z_m();
  // Carry a free stab down to the socket from 12 cm above, `dx` off its axis, tilted `tilt`.
  auto plug = [&](double dx, double tilt, ts::HotStab* s) {
    const ts::Vec3 top = s->socket_top_p();
    ts::Pose e = ts::Pose::Identity();
    e.linear() =
        triton::geometry::rot_zyx(0, -M_PI / 2 + tilt, 0);  // x_E down (+z_P), tilted about y_P
    e.translation() = top;
    s->update(e, 0.5, true);  // grasp at the seat
    for (double lift = 0; lift <= 0.12; lift += 0.005) {
      e.translation() = top + ts::Vec3(0, 0, -lift);
      s->update(e, 0.3, true);
    }
    EXPECT_EQ(s->state(), triton::sim::HOTSTAB_FREE);
    double force_max = 0;
    for (int k = 0; k <= 54; ++k) {  // from 12 cm above the seat to 1.5 cm below it
      e.translation() = top + ts::Vec3(dx, 0, -(0.12 - 0.0025 * k));
      s->update(e, 0.3, true);
      force_max = std::max(force_max, s->force_p_n().norm());
    }
    return force_max;
  };
  {
    // 1.5 cm off the axis: the funnel captures it; the handle's spring takes the error.
    ts::HotStab s(hc, shelf);
    const double f = plug(0.015, 0, &s);
    EXPECT_EQ(s.state(), triton::sim::HOTSTAB_PLUGGED);
    EXPECT_EQ(s.jams(), 0);
    EXPECT_GT(f, hc.handle_stiffness_n_per_m() * 0.015 * 0.9);
    // Pushed 1.5 cm past the seat (the vehicle's plug push): the axial spring takes it.
    EXPECT_NEAR(s.force_p_n().z(), -hc.axial_stiffness_n_per_m() * 0.015, 1e-6);
    ts::Pose deeper = ts::Pose::Identity();
    deeper.translation() = s.socket_top_p() + ts::Vec3(0, 0, hc.axial_travel_m() + 0.005);
    EXPECT_NEAR(s.beyond_m(deeper), 0.005, 1e-9);  // past the travel: a rigid stop
  }
  {
    // 2.5 cm off: in the funnel's mouth (3 cm) but past its capture (2 cm): jams half-way.
    ts::HotStab s(hc, shelf);
    plug(0.025, 0, &s);
    EXPECT_EQ(s.state(), triton::sim::HOTSTAB_IN_SOCKET);
    EXPECT_TRUE(s.jammed());
    EXPECT_EQ(s.jams(), 1);
    EXPECT_NEAR(s.handle_p().z(), s.socket_top_p().z() - hc.jam_lift_m(), 1e-9);
    EXPECT_TRUE(s.grasped());
    ts::Pose push = ts::Pose::Identity();
    push.translation() = s.handle_p() + ts::Vec3(0.025, 0, hc.axial_travel_m() + 0.002);
    EXPECT_GT(s.beyond_m(push), 0.0);  // it goes no deeper
  }
  {
    // On the axis but tilted 0.25 rad (> 0.15): jams half-way too.
    ts::HotStab s(hc, shelf);
    plug(0.0, 0.25, &s);
    EXPECT_EQ(s.state(), triton::sim::HOTSTAB_IN_SOCKET);
    EXPECT_EQ(s.jams(), 1);
  }
  {
    // 4 cm off: outside the funnel's mouth, it rests on the shelf beside the socket.
    ts::HotStab s(hc, shelf);
    plug(0.04, 0, &s);
    EXPECT_EQ(s.state(), triton::sim::HOTSTAB_FREE);
    EXPECT_EQ(s.jams(), 0);
  }
}

TEST(Contacts, ArmDrivenIntoTheStructureStopsThereAndIsCounted) {
  const auto cfg = quiet_tank();
  auto sim = docked(cfg, 47);
  ASSERT_TRUE(sim->docked());
  const ts::Vec3 cross = sim->valve().cross_p();
  const ts::JointVec above = solve(*sim, cross - ts::Vec3(0, 0, 0.1), 0);
  drive(*sim, above, 20);
  ASSERT_EQ(sim->arm_collisions(), 0u);
  const ts::Pose T_p_a = sim->T_p_b() * sim->arm().true_geometry().T_b_a;
  ASSERT_LT(sim->arm_depth_m(T_p_a, sim->arm().q(), nullptr), 0.0);
  // Toward the panel's face (x_P = 0) at the same height: the gripper body meets the face.
  const ts::JointVec into = solve(*sim, ts::Vec3(-0.06, 0, cross.z() - 0.1), 0);
  drive(*sim, into, 8);
  EXPECT_EQ(sim->arm_collisions(), 1u);
  ts::Vec3 hit;
  const double depth = sim->arm_depth_m(T_p_a, sim->arm().q(), &hit);
  EXPECT_GT(depth, -1e-3);  // at the face
  EXPECT_LT(depth, 5e-3);   // and no deeper than a step's travel
  // The deepest capsule axis point sits one radius off the face.
  EXPECT_GT(hit.x(), cfg.arm_contact().link_radius_m() - 0.003) << "hit at " << hit.transpose();
  EXPECT_LT(hit.x(), cfg.arm_contact().gripper_radius_m() + 0.003) << "hit at " << hit.transpose();
  const double tip_x = T_p_e(*sim, sim->arm().q()).translation().x();
  EXPECT_GT(tip_x, -0.06 + 0.05);  // stopped well short of the target
  // The pushing joints stall.
  const auto out = sim->step(0.5);
  ASSERT_FALSE(out.arm_currents.empty());
  const auto& cur = out.arm_currents.back();
  EXPECT_GT(std::max({cur.current_a(0), cur.current_a(1), cur.current_a(2)}),
            0.8 * cfg.arm().joint(1).stall_current_a());
  const auto truth = sim->truth();
  EXPECT_EQ(truth.arm_collisions(), 1u);
  EXPECT_EQ(truth.collisions(), 0u);  // the hull's count is separate
  bool reported = false;
  for (const auto& c : truth.recent_contacts()) {
    reported = reported || c.what() == "arm";
  }
  EXPECT_TRUE(reported);
  // Backing off is free; going in again is a second collision.
  drive(*sim, above, 20);
  EXPECT_LT(sim->arm_depth_m(T_p_a, sim->arm().q(), nullptr), 0.0);
  EXPECT_EQ(sim->arm_collisions(), 1u);
  drive(*sim, into, 8);
  EXPECT_EQ(sim->arm_collisions(), 2u);
}

// Lifted straight off with the tip 5 mm beside the cross: the engagement ends 19.4 mm above it,
// just under the 2 cm; a release, not a slip (the lift passes that band in 0.2 mm steps).
TEST(Contacts, VToolLiftedStraightOffBesideTheCrossIsAReleaseNotASlip) {
  const auto cfg = quiet_tank();
  auto sim = docked(cfg, 43);
  ASSERT_TRUE(sim->docked());
  const ts::Vec3 cross = sim->valve().cross_p();
  const double roll = notch_roll(*sim, solve(*sim, cross, 0));
  const ts::Vec3 beside(0.005, 0, 0);
  drive(*sim, solve(*sim, cross + beside - ts::Vec3(0, 0, 0.08), roll), 20);
  drive(*sim, solve(*sim, cross + beside, sim->arm().q()[3]), 10);
  ASSERT_TRUE(sim->truth().valve_engaged());
  const double q4 = sim->arm().q()[3];
  for (double up = 0.015; up <= 0.024 + 1e-9; up += 0.0002)
    drive(*sim, solve(*sim, cross + beside - ts::Vec3(0, 0, up), q4), 0.2);
  EXPECT_FALSE(sim->truth().valve_engaged());
  EXPECT_EQ(sim->valve_slips(), 0u);
}
