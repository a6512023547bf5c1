#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "triton/config.hpp"
#include "triton/control/cascade.hpp"
#include "triton/geometry.hpp"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"
#include "triton_test_plant.hpp"

namespace triton::control {
namespace {

using test::Plant;
constexpr double kDt = 0.1;  // controller period, s (10 Hz)

Plant nominal_plant(const triton::config::ControlConfig& cfg, double mass_scale = 1.0,
                    double damping_scale = 1.0) {
  return Plant(cfg.model(), thrusters_from_config(cfg), mass_scale, damping_scale);
}

struct Trace {
  double max_overshoot = 0.0;  // largest excursion past the set-point along the step, m or rad
  double settle_s = -1.0;      // last time the error was above the band
  bool saturated = false;
};

// Closed loop for `duration_s`; `err` gives the signed error along the step (set-point -
// state, positive at the start) used to measure overshoot and settling into `band`.
Trace run(CascadeController& ctl, Plant& plant, const Request& req, double duration_s,
          const std::function<double(const VehicleState&)>& err, double band) {
  Trace tr;
  const int steps = static_cast<int>(std::lround(duration_s / kDt));
  for (int k = 0; k < steps; ++k) {
    const VehicleState s = plant.state();
    const double e = err(s);
    tr.max_overshoot = std::max(tr.max_overshoot, -e);
    if (std::abs(e) > band)
      tr.settle_s = plant.t_s();
    const Output out = ctl.update(req, s, plant.t_s());
    EXPECT_TRUE(out.valid);
    tr.saturated = tr.saturated || out.allocation.saturated;
    plant.step(out.allocation.setpoint, kDt);
  }
  return tr;
}

class Cascade : public ::testing::Test {
 protected:
  triton::config::ControlConfig cfg_ = test::load_vehicle_config();
};

TEST_F(Cascade, VehicleConfigLoadsAndBuilds) {
  CascadeController ctl(cfg_);
  EXPECT_EQ(ctl.allocator().size(), 5u);
  EXPECT_NEAR(cfg_.model().mw_kg(), 659.9799, 1e-9);
}

TEST_F(Cascade, BadConfigThrowsNamingTheField) {
  auto cfg = cfg_;
  cfg.mutable_yaw()->set_max_twist(0.0);
  try {
    CascadeController ctl(cfg);
    FAIL() << "accepted yaw.max_twist = 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("yaw.max_twist"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0"), std::string::npos) << e.what();
  }
  cfg = cfg_;
  cfg.clear_thrusters();
  EXPECT_THROW(CascadeController ctl(cfg), std::invalid_argument);
  cfg = cfg_;
  cfg.mutable_thrusters(4)->set_dir_y(0.0);  // sway thruster pointing nowhere
  try {
    CascadeController ctl(cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sway"), std::string::npos) << e.what();
  }
  // A file with an out-of-range value is rejected by the loader with file and line.
  EXPECT_THROW(triton::config::parse<triton::config::ControlConfig>("x { max_wrench: -3 }", "f"),
               triton::config::ConfigError);
}

TEST_F(Cascade, PoseErrorIsExpressedInBodyWithWrappedYaw) {
  CascadeController ctl(cfg_);
  VehicleState s;
  s.yaw_rad = M_PI / 2;  // facing east
  s.p_w_b_m = Eigen::Vector3d(0, 0, 2);
  const Request req = Request::pose_4dof(Eigen::Vector4d(1.0, 0.0, 2.5, -M_PI + 0.1));
  const Output out = ctl.update(req, s, 0.0);
  // 1 m north of a vehicle facing east is 1 m to its port: e_b = (0, -1).
  EXPECT_NEAR(out.pose_error_b(kX), 0.0, 1e-12);
  EXPECT_NEAR(out.pose_error_b(kY), -1.0, 1e-12);
  EXPECT_NEAR(out.pose_error_b(kZ), 0.5, 1e-12);
  EXPECT_NEAR(out.pose_error_w(kX), 1.0, 1e-12);
  // yaw error -pi + 0.1 - pi/2 wrapped into (-pi, pi].
  EXPECT_NEAR(out.pose_error_b(kYaw), M_PI / 2 + 0.1, 1e-12);
  // The twist request points where the error is: sway to port, heave down, yaw positive.
  EXPECT_NEAR(out.twist_request(kX), 0.0, 1e-12);
  EXPECT_LT(out.twist_request(kY), 0.0);
  EXPECT_GT(out.twist_request(kZ), 0.0);
  EXPECT_GT(out.twist_request(kYaw), 0.0);
}

TEST_F(Cascade, FeedforwardHoldsTheRequestedTwist) {
  CascadeController ctl(cfg_);
  VehicleState s;
  s.twist_b = Eigen::Vector4d(0.2, 0.0, 0.0, 0.0);
  Request req = Request::approach(0.0, 0.0, 0.2);
  const Output out = ctl.update(req, s, 0.0);
  const auto& m = cfg_.model();
  // No velocity error: the wrench is the model's steady-state force at u = 0.2 m/s...
  EXPECT_NEAR(out.wrench_request(kX), -(m.xu() * 0.2 + m.xuu() * 0.04), 1e-9);
  // ...and heave compensates the net buoyancy (W - B < 0: push down).
  EXPECT_NEAR(out.wrench_request(kZ), -m.w_minus_b_n(), 1e-9);
  EXPECT_NEAR(out.feedforward(kX), out.wrench_request(kX), 1e-12);
  // Without the feed-forward the same request gives no surge force.
  auto cfg = cfg_;
  cfg.set_feedforward(false);
  CascadeController no_ff(cfg);
  EXPECT_NEAR(no_ff.update(req, s, 0.0).wrench_request(kX), 0.0, 1e-12);
}

TEST_F(Cascade, AxisModesAndLimits) {
  CascadeController ctl(cfg_);
  VehicleState s;
  s.p_w_b_m = Eigen::Vector3d(0, 0, 3);
  Request push = Request::push(3.0, 0.0, 500.0, "push");  // far above the X limit
  Output out = ctl.update(push, s, 0.0);
  EXPECT_NEAR(out.wrench_request(kX), cfg_.x().max_wrench(), 1e-12);
  EXPECT_NEAR(out.wrench_request(kY), 0.0, 1e-12);
  EXPECT_NEAR(out.twist_request(kX), 0.0, 1e-12);
  Request fast = Request::approach(3.0, 0.0, 5.0);  // far above the u limit
  out = ctl.update(fast, s, 0.1);
  EXPECT_NEAR(out.twist_request(kX), cfg_.x().max_twist(), 1e-12);
  // A large pose error gives at most the twist limit.
  out = ctl.update(Request::pose_4dof(Eigen::Vector4d(0, 0, 30, 0)), s, 0.2);
  EXPECT_NEAR(out.twist_request(kZ), cfg_.z().max_twist(), 1e-12);
  Request off;
  out = ctl.update(off, s, 0.3);
  EXPECT_TRUE(out.wrench_request.isZero());
  EXPECT_TRUE(out.allocation.setpoint.isZero());
}

TEST_F(Cascade, ModeSwitchGivesNoFeedforwardKick) {
  CascadeController ctl(cfg_);
  VehicleState s;
  s.twist_b = Eigen::Vector4d(0.25, 0, 0, 0);
  for (int k = 0; k < 10; ++k)
    ctl.update(Request::approach(0.0, 0.0, 0.25), s, k * kDt);
  // Switch surge from twist to pose (approach -> centre): the twist request drops at once,
  // but the inertia feed-forward must not turn that step into a braking impulse.
  const Output out = ctl.update(Request::pose_4dof(Eigen::Vector4d(0.1, 0, 0, 0)), s, 1.0);
  const Eigen::Vector4d steady = ctl.model_feedforward(out.twist_request);
  EXPECT_NEAR(out.feedforward(kX), steady(kX), 1e-9);
  // While the request keeps changing within one mode, the inertia term is there.
  const Output next = ctl.update(Request::pose_4dof(Eigen::Vector4d(0.5, 0, 0, 0)), s, 1.1);
  EXPECT_GT(next.feedforward(kX), ctl.model_feedforward(next.twist_request)(kX) + 1.0);
}

TEST_F(Cascade, NonFiniteEstimateGivesZeroThrust) {
  CascadeController ctl(cfg_);
  VehicleState s;
  s.yaw_rad = std::nan("");
  const Output out = ctl.update(Request::pose_4dof(Eigen::Vector4d(1, 0, 0, 0)), s, 0.0);
  EXPECT_FALSE(out.valid);
  EXPECT_TRUE(out.allocation.setpoint.isZero());
}

TEST_F(Cascade, LargeTimeGapResetsTheLoops) {
  CascadeController ctl(cfg_);
  VehicleState s;
  // A small error (inside the integral zones) so that both integrals move.
  const Request req = Request::pose_4dof(Eigen::Vector4d(0.02, 0, 0, 0));
  EXPECT_TRUE(ctl.update(req, s, 0.0).reset);
  for (int k = 1; k <= 20; ++k)
    EXPECT_FALSE(ctl.update(req, s, k * kDt).reset);
  EXPECT_GT(ctl.pose_pid(kX).integral(), 0.0);
  EXPECT_GT(ctl.twist_pid(kX).integral(), 0.0);
  const Output out = ctl.update(req, s, 2.0 + 5.0);  // 5 s without an update
  EXPECT_TRUE(out.reset);
  EXPECT_EQ(ctl.pose_pid(kX).integral(), 0.0);
  EXPECT_EQ(ctl.twist_pid(kX).integral(), 0.0);
  EXPECT_TRUE(ctl.update(req, s, 1.0).reset);  // time going backwards too
}

TEST_F(Cascade, StatusMessage) {
  CascadeController ctl(cfg_);
  VehicleState s;
  const Output out = ctl.update(Request::push(1.0, 0.2, 20.0), s, 12.5);
  triton::telemetry::ControlStatus st;
  to_status(out, "push", 12.5, &st);
  EXPECT_EQ(st.header().stamp_s(), 12.5);
  ASSERT_EQ(st.axis_modes_size(), 4);
  EXPECT_EQ(st.axis_modes(0), triton::telemetry::AXIS_MODE_WRENCH);
  EXPECT_EQ(st.axis_modes(2), triton::telemetry::AXIS_MODE_POSE);
  EXPECT_NEAR(st.pose_error(2), 1.0, 1e-12);
  EXPECT_NEAR(st.wrench_request(0), 20.0, 1e-12);
  ASSERT_EQ(st.thruster_setpoints_size(), 5);
  EXPECT_EQ(st.manoeuvre(), "push");
  EXPECT_EQ(st.saturated(), out.allocation.saturated);
}

TEST_F(Cascade, MessageAdapters) {
  triton::telemetry::NavState nav;
  nav.mutable_p_w_b_m()->set_x(1.0);
  nav.mutable_p_w_b_m()->set_y(2.0);
  nav.mutable_p_w_b_m()->set_z(3.0);
  nav.mutable_v_b_mps()->set_x(0.1);
  nav.mutable_v_b_mps()->set_z(-0.05);
  nav.set_yaw_rad(0.4);
  const VehicleState s = vehicle_state_from(nav, 0.02);
  EXPECT_EQ(s.p_w_b_m, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.yaw_rad, 0.4);
  EXPECT_EQ(s.twist_b, Eigen::Vector4d(0.1, 0, -0.05, 0.02));
  CascadeController ctl(cfg_);
  const Output out = ctl.update(Request::pose_4dof(Eigen::Vector4d(2, 2, 3, 0.4)), s, 5.0);
  triton::hw::ThrusterSetpoints sp;
  to_setpoints(out, 5.0, &sp);
  ASSERT_EQ(sp.setpoint_size(), 5);
  EXPECT_EQ(sp.header().stamp_s(), 5.0);
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(sp.setpoint(i), out.allocation.setpoint(i));
  EXPECT_GT(sp.setpoint(0), 0.0);  // 1 m ahead: both surge thrusters forward
  EXPECT_GT(sp.setpoint(1), 0.0);
}

// ---- closed loop against the identified model -------------------------------------

TEST_F(Cascade, SurgeStepResponse) {
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_state({0, 0, 2}, 0.0);
  const Request req = Request::pose_4dof(Eigen::Vector4d(2.0, 0, 2, 0));
  const Trace tr = run(
      ctl, plant, req, 60.0, [](const VehicleState& s) { return 2.0 - s.p_w_b_m.x(); }, 0.02);
  EXPECT_LT(tr.max_overshoot, 0.05);
  EXPECT_GE(tr.settle_s, 0.0);
  EXPECT_LT(tr.settle_s, 30.0);
  const auto s = plant.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 2.0, 0.005);
  EXPECT_NEAR(s.p_w_b_m.y(), 0.0, 0.005);
  EXPECT_NEAR(s.p_w_b_m.z(), 2.0, 0.005);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
}

TEST_F(Cascade, HeaveStepHoldsDepthAgainstBuoyancy) {
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_state({0, 0, 1}, 0.3);
  const Request req = Request::pose_4dof(Eigen::Vector4d(0, 0, 2.0, 0.3));
  const Trace tr = run(
      ctl, plant, req, 60.0, [](const VehicleState& s) { return 2.0 - s.p_w_b_m.z(); }, 0.02);
  EXPECT_LT(tr.max_overshoot, 0.05);
  EXPECT_LT(tr.settle_s, 30.0);
  EXPECT_NEAR(plant.state().p_w_b_m.z(), 2.0, 0.005);
}

TEST_F(Cascade, SwayAndYawSteps) {
  {
    CascadeController ctl(cfg_);
    Plant plant = nominal_plant(cfg_);
    plant.set_state({0, 0, 2}, 0.0);
    const Request req = Request::pose_4dof(Eigen::Vector4d(0, 1.0, 2, 0));
    const Trace tr = run(
        ctl, plant, req, 60.0, [](const VehicleState& s) { return 1.0 - s.p_w_b_m.y(); }, 0.02);
    EXPECT_LT(tr.max_overshoot, 0.05);
    EXPECT_LT(tr.settle_s, 40.0);
    EXPECT_NEAR(plant.state().p_w_b_m.y(), 1.0, 0.005);
  }
  {
    CascadeController ctl(cfg_);
    Plant plant = nominal_plant(cfg_);
    plant.set_state({0, 0, 2}, 3.0);
    // Through the +-pi cut: from 3.0 rad to -3.0 rad is +0.28 rad, not -6 rad.
    const Request req = Request::pose_4dof(Eigen::Vector4d(0, 0, 2, -3.0));
    const Trace tr = run(
        ctl, plant, req, 30.0,
        [](const VehicleState& s) { return triton::geometry::wrap_pi(-3.0 - s.yaw_rad); }, 0.01);
    EXPECT_LT(tr.max_overshoot, 0.02);
    EXPECT_LT(tr.settle_s, 15.0);
    EXPECT_NEAR(triton::geometry::wrap_pi(plant.state().yaw_rad + 3.0), 0.0, 0.002);
  }
}

TEST_F(Cascade, FourDofDockWaypointWithCurrentAndModelMismatch) {
  // True vehicle 25 % heavier and 30 % less damped than the controller believes, in a
  // 15 N current from the north-east: integral action removes the steady-state error.
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_, 1.25, 0.7);
  plant.set_disturbance_w({-10.0, -10.0, 0.0});
  plant.set_state({-3.0, 1.0, 2.5}, 0.8);
  const Eigen::Vector4d goal(0.0, 0.0, 3.0, 0.0);
  const Request req = Request::pose_4dof(goal, "dock");
  const Trace tr = run(
      ctl, plant, req, 120.0,
      [&](const VehicleState& s) { return (goal.head<3>() - s.p_w_b_m).norm(); }, 0.02);
  EXPECT_LT(tr.settle_s, 90.0);
  const auto s = plant.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.y(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.z(), 3.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
}

TEST_F(Cascade, HoldsStationAgainstAStrongCrossCurrent) {
  // 25 N sideways (most of the 30 N sway thruster): the twist integral must carry it.
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_disturbance_w({0.0, -25.0, 0.0});
  plant.set_state({0, 0, 2}, 0.0);
  run(
      ctl, plant, Request::pose_4dof(Eigen::Vector4d(0, 0, 2, 0)), 120.0,
      [](const VehicleState&) { return 0.0; }, 1.0);
  const auto s = plant.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.y(), 0.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
  EXPECT_NEAR(ctl.twist_pid(kY).integral(), 25.0, 1.0);
}

TEST_F(Cascade, SaturatedManoeuvreDoesNotWindUp) {
  // A far waypoint on every axis saturates the allocation for a long time; once there, the
  // vehicle must not overshoot by much (no integral stored during saturation).
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_state({0, 0, 1}, 0.0);
  const Eigen::Vector4d goal(8.0, 6.0, 5.0, 2.5);
  const Request req = Request::pose_4dof(goal);
  const Trace tr = run(
      ctl, plant, req, 150.0, [&](const VehicleState& s) { return goal(kZ) - s.p_w_b_m.z(); },
      0.02);
  EXPECT_TRUE(tr.saturated);
  EXPECT_LT(tr.max_overshoot, 0.1);
  const auto s = plant.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 8.0, 0.02);
  EXPECT_NEAR(s.p_w_b_m.y(), 6.0, 0.02);
  EXPECT_NEAR(s.yaw_rad, 2.5, 0.01);
  for (int i = 0; i < kAxes; ++i) {
    EXPECT_LT(std::abs(ctl.twist_pid(i).integral()), 10.0) << "axis " << i;
  }
}

TEST_F(Cascade, ApproachHoldsSpeedDepthAndHeading) {
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_disturbance_w({0.0, 8.0, 0.0});  // current pushing east (to starboard)
  plant.set_state({0, 0, 2}, 0.0);
  const Request req = Request::approach(2.0, 0.0, 0.25);
  run(
      ctl, plant, req, 40.0, [](const VehicleState&) { return 0.0; }, 1.0);
  const auto s = plant.state();
  EXPECT_NEAR(s.twist_b(kX), 0.25, 0.01);
  EXPECT_NEAR(s.twist_b(kY), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.z(), 2.0, 0.02);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.01);
  EXPECT_GT(s.p_w_b_m.x(), 8.0);
}

TEST_F(Cascade, PushAgainstAWallKeepsContact) {
  // A stiff wall at x = 1 m (the panel face). The push request holds the vehicle against it
  // with the requested force while depth and heading stay on their set-points.
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_state({0.5, 0, 2}, 0.0);
  const Request req = Request::push(2.0, 0.0, 40.0);
  double contact_n = 0.0;
  for (int k = 0; k < 300; ++k) {
    const auto s = plant.state();
    const double pen = s.p_w_b_m.x() - 1.0;
    // Spring-damper wall in B (heading is held at 0, so B x = W x).
    contact_n = pen > 0.0 ? -(20000.0 * pen + 2000.0 * s.twist_b(kX)) : 0.0;
    plant.set_contact_b(Eigen::Vector4d(std::min(contact_n, 0.0), 0, 0, 0));
    const Output out = ctl.update(req, s, plant.t_s());
    plant.step(out.allocation.setpoint, kDt);
  }
  const auto s = plant.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 1.0, 0.01);
  EXPECT_NEAR(s.twist_b(kX), 0.0, 0.005);
  EXPECT_NEAR(contact_n, -40.0, 2.0);
  EXPECT_NEAR(s.p_w_b_m.z(), 2.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
}

TEST_F(Cascade, SeatMovesInSlowlyThenPushesWithTheCappedForce) {
  // Wall at x = 1 m; start 0.6 m away. Free: surge at 0.1 m/s. At the wall: the twist loop
  // saturates at the request's 40 N cap (below the configured 60 N).
  CascadeController ctl(cfg_);
  Plant plant = nominal_plant(cfg_);
  plant.set_state({0.4, 0, 2}, 0.0);
  const Request req = Request::seat(2.0, 0.0, 0.1, 40.0);
  double contact_n = 0.0;
  double max_free_u = 0.0;
  double max_x_n = 0.0;
  for (int k = 0; k < 400; ++k) {
    const auto s = plant.state();
    const double pen = s.p_w_b_m.x() - 1.0;
    contact_n = pen > 0.0 ? std::min(0.0, -(20000.0 * pen + 2000.0 * s.twist_b(kX))) : 0.0;
    if (pen < -0.05)
      max_free_u = std::max(max_free_u, s.twist_b(kX));
    plant.set_contact_b(Eigen::Vector4d(contact_n, 0, 0, 0));
    const Output out = ctl.update(req, s, plant.t_s());
    max_x_n = std::max(max_x_n, out.wrench_request(kX));
    plant.step(out.allocation.setpoint, kDt);
  }
  EXPECT_NEAR(max_free_u, 0.1, 0.01);  // arrives at the wall at the push speed
  EXPECT_NEAR(contact_n, -40.0, 1.0);  // then holds the capped force against it
  EXPECT_LE(max_x_n, 40.0 + 1e-9);
  EXPECT_NEAR(plant.state().p_w_b_m.z(), 2.0, 0.01);
}

}  // namespace
}  // namespace triton::control
