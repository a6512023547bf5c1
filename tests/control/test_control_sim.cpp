// Closed-loop tests of the cascade controller against the simulator's own vehicle
// dynamics (triton_sim: thrusters with first-order lag and the true 28.44 N limit, the 6-DoF
// body with passive roll/pitch, water currents relative to which the damping acts). The
// controller keeps its own belief (config/vehicle/control.pbtxt: 30 N thrusters, no lag).
// The estimate is the body's true state: this tests the controller, not the navigation.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "triton/control/cascade.hpp"
#include "triton/geometry.hpp"
#include "triton/sim/dynamics.hpp"
#include "triton/sim/geometry.hpp"
#include "triton_test_plant.hpp"

namespace triton::control {
namespace {

google::protobuf::RepeatedPtrField<triton::config::SimThruster> sim_thrusters() {
  // The project's nominal layout (docs/control.md), as the simulator's true vehicle.
  struct T {
    const char* name;
    double x, y, dx, dy, dz;
  };
  const T ts[] = {{"surge_port", -0.45, -0.35, 1, 0, 0},
                  {"surge_starboard", -0.45, 0.35, 1, 0, 0},
                  {"heave_bow", 0.55, 0, 0, 0, 1},
                  {"heave_stern", -0.55, 0, 0, 0, 1},
                  {"sway", 0, 0, 0, 1, 0}};
  google::protobuf::RepeatedPtrField<triton::config::SimThruster> out;
  for (const auto& t : ts) {
    auto* th = out.Add();
    th->set_name(t.name);
    th->mutable_position_b_m()->set_x(t.x);
    th->mutable_position_b_m()->set_y(t.y);
    th->mutable_direction_b()->set_x(t.dx);
    th->mutable_direction_b()->set_y(t.dy);
    th->mutable_direction_b()->set_z(t.dz);
  }
  return out;
}

// The nominal layout with the bow heave thruster weaker than its twin by `factor`.
google::protobuf::RepeatedPtrField<triton::config::SimThruster> weak_bow(double factor) {
  auto ts = sim_thrusters();
  ts.Mutable(2)->set_max_thrust_n(ts.Get(2).max_thrust_n() * factor);
  return ts;
}

class SimLoop {
 public:
  SimLoop() : SimLoop(sim_thrusters()) {}
  explicit SimLoop(const google::protobuf::RepeatedPtrField<triton::config::SimThruster>& ts)
      : thrusters_(ts), body_(triton::config::SimVehicleModel()) {}

  void set_pose(const Eigen::Vector3d& p_w, double yaw_rad) {
    body_.state().p_w = p_w;
    body_.state().q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  }
  void set_water_w(const Eigen::Vector3d& v) { water_w_ = v; }

  VehicleState state() const {
    const auto& s = body_.state();
    VehicleState v;
    v.p_w_b_m = s.p_w;
    v.yaw_rad = triton::geometry::rpy_zyx(s.q_w_b.toRotationMatrix())(2);
    v.twist_b = Eigen::Vector4d(s.v_b.x(), s.v_b.y(), s.v_b.z(), s.w_b.z());
    v.pitch_rad = pitch();
    v.pitch_rate_radps = s.w_b.y();
    return v;
  }
  double pitch() const {
    return triton::geometry::rpy_zyx(body_.state().q_w_b.toRotationMatrix())(1);
  }

  // Controller at 10 Hz, physics at 100 Hz.
  void run(CascadeController& ctl, const Request& req, double duration_s) {
    const int n = static_cast<int>(std::lround(duration_s / 0.1));
    for (int k = 0; k < n; ++k) {
      const Output out = ctl.update(req, state(), t_s_);
      std::vector<double> sp(out.allocation.setpoint.data(),
                             out.allocation.setpoint.data() + out.allocation.setpoint.size());
      thrusters_.set(sp);
      for (int j = 0; j < 10; ++j) {
        thrusters_.step(0.01);
        body_.step(0.01, thrusters_.wrench_b(), water_w_);
      }
      t_s_ += 0.1;
      max_tilt_rad_ = std::max(max_tilt_rad_, tilt());
    }
  }
  double tilt() const {
    const auto e = triton::geometry::rpy_zyx(body_.state().q_w_b.toRotationMatrix());
    return std::max(std::abs(e(0)), std::abs(e(1)));
  }
  double max_tilt_rad() const { return max_tilt_rad_; }

 private:
  triton::sim::Thrusters thrusters_;
  triton::sim::VehicleBody body_;
  Eigen::Vector3d water_w_ = Eigen::Vector3d::Zero();
  double t_s_ = 0.0;
  double max_tilt_rad_ = 0.0;
};

TEST(CascadeOnSim, FourDofWaypointStillWater) {
  CascadeController ctl(test::load_vehicle_config());
  SimLoop sim;
  sim.set_pose({-2.0, 1.0, 2.0}, 0.5);
  const Eigen::Vector4d goal(0.0, 0.0, 3.0, 0.0);
  sim.run(ctl, Request::pose_4dof(goal), 90.0);
  const auto s = sim.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.y(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.z(), 3.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
  EXPECT_LT(sim.max_tilt_rad(), 0.1);  // heave split bow/stern: no pitching
}

TEST(CascadeOnSim, HoldsStationInACurrent) {
  // 0.2 m/s current from the north-east: the damping acts on the velocity relative to the
  // water, a steady load the integrals must carry.
  CascadeController ctl(test::load_vehicle_config());
  SimLoop sim;
  sim.set_water_w({-0.14, -0.14, 0.0});
  sim.set_pose({0.0, 0.0, 2.0}, 0.0);
  const Eigen::Vector4d goal(0.0, 0.0, 2.0, 0.0);
  sim.run(ctl, Request::pose_4dof(goal), 120.0);
  const auto s = sim.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.y(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.z(), 2.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
}

TEST(CascadeOnSim, SurgeStep) {
  CascadeController ctl(test::load_vehicle_config());
  SimLoop sim;
  sim.set_pose({0.0, 0.0, 2.0}, 0.0);
  double overshoot = 0.0;
  for (int k = 0; k < 60; ++k) {
    sim.run(ctl, Request::pose_4dof(Eigen::Vector4d(2.0, 0, 2.0, 0)), 1.0);
    overshoot = std::max(overshoot, sim.state().p_w_b_m.x() - 2.0);
  }
  EXPECT_LT(overshoot, 0.05);
  EXPECT_NEAR(sim.state().p_w_b_m.x(), 2.0, 0.01);
}

TEST(CascadeOnSim, PitchTrimLevelsAVehicleWithAWeakBowThruster) {
  // The heave pair holds the vehicle's 37 N of buoyancy; with the bow thruster 30 % weak
  // the even split the allocation believes in pitches the passively stable vehicle by
  // degrees. The trim's integral finds the differential that levels it, and X Y Z N hold.
  const Eigen::Vector4d goal(0.0, 0.0, 2.0, 0.0);
  auto off = test::load_vehicle_config();
  off.mutable_pitch_trim()->set_enabled(false);
  CascadeController untrimmed(off);
  SimLoop a(weak_bow(0.7));
  a.set_pose({0.0, 0.0, 2.0}, 0.0);
  a.run(untrimmed, Request::pose_4dof(goal), 90.0);
  EXPECT_GT(std::abs(a.pitch()), 0.03) << "the weak thruster should pitch an untrimmed vehicle";

  CascadeController ctl(test::load_vehicle_config());
  ASSERT_TRUE(ctl.config().pitch_trim().enabled());
  SimLoop b(weak_bow(0.7));
  b.set_pose({0.0, 0.0, 2.0}, 0.0);
  b.run(ctl, Request::pose_4dof(goal), 90.0);
  std::cout << "pitch untrimmed " << a.pitch() << " rad, trimmed " << b.pitch() << " rad, trim "
            << ctl.pitch_trim_pid().integral() << " N m\n";
  EXPECT_LT(std::abs(b.pitch()), 0.003);
  const auto s = b.state();
  EXPECT_NEAR(s.p_w_b_m.x(), 0.0, 0.01);
  EXPECT_NEAR(s.p_w_b_m.z(), 2.0, 0.01);
  EXPECT_NEAR(s.yaw_rad, 0.0, 0.005);
  // Seated, the trim is held: the moment stays what it learnt whatever the pitch reads.
  const double learnt = ctl.pitch_trim_pid().integral();
  Request seated = Request::pose_4dof(goal);
  seated.hold_pitch_trim = true;
  VehicleState tilted = b.state();
  tilted.pitch_rad = 0.2;
  double t = 90.0;  // the loop's next step (a gap of more than max_gap_s resets every loop)
  for (int k = 0; k < 50; ++k, t += 0.1) {
    const Output out = ctl.update(seated, tilted, t);
    EXPECT_DOUBLE_EQ(out.pitch_trim_nm, learnt);
  }
  EXPECT_DOUBLE_EQ(ctl.pitch_trim_pid().integral(), learnt);
}

}  // namespace
}  // namespace triton::control
