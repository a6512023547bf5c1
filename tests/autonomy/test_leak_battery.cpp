// Water in a housing and a battery running down, in the simulated tank with the whole
// autonomy: the vehicle sees them on hw.leak and hw.battery (the simulator's pack drains with
// the hotel load and the thrusters) and leaves by the mission's safe abort; scored with the
// simulator's ground truth (collisions, the seat, the stab).
#include "intervention_rig.hpp"

namespace triton::autonomy {
namespace {
using testing::Rig;

bool logged(const std::string& log, const std::string& what) {
  return log.find(what) != std::string::npos;
}

// Docking only; water enters 30 s into the mission, on the way to the funnels.
TEST(LeakAndBattery, WaterOnTheDockingApproachAbortsAndBacksOff) {
  Rig r(
      2, [](AutonomyConfig& c) { c.manipulation.enabled = false; },
      [](config::SimConfig& s) { s.set_leak_at_s(30); });
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_ABORT; }, 120)) << r.log;
  EXPECT_TRUE(logged(r.log,
                     "DOCK_APPROACH -> ABORT: sensor fault: leak detector water detected "
                     "(water in main)"))
      << r.log;
  EXPECT_GE(r.sim.time_s(), 30.0);
  EXPECT_LT(r.sim.time_s(), 32.5);  // seen within the detector's next message (1 Hz)
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 120))
      << r.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_FALSE(r.sim.docked());
}

// The whole intervention on a pack that reaches its 20 % reserve while the arm works (hotel
// load alone, 1 kW, so the time is known): the arm parks, the vehicle undocks and backs off.
TEST(LeakAndBattery, ALowBatteryWithTheArmOutParksItThenLeaves) {
  const double cross_s = 185;  // 25 % -> 20 % of 1027.8 Wh at 1 kW
  Rig r(2, {}, [&](config::SimConfig& s) {
    s.mutable_battery()->set_initial_state_of_charge(0.25);
    s.mutable_battery()->set_hotel_w(1000);
    s.mutable_battery()->set_thruster_max_w(0);
    s.mutable_battery()->set_capacity_wh(1000.0 * cross_s / (0.05 * 3600));
  });
  r.command().mutable_start();
  telemetry::Phase before = telemetry::PHASE_UNSPECIFIED;
  ASSERT_TRUE(r.run_until(
      [&] {
        if (r.phase() != telemetry::PHASE_ABORT)
          before = r.phase();
        return r.phase() == telemetry::PHASE_ABORT;
      },
      400))
      << r.log;
  std::cout << "abort from " << phase_name(before) << " at " << r.sim.time_s() << " s\n";
  EXPECT_NEAR(r.sim.time_s(), cross_s, 1.5);
  EXPECT_TRUE(logged(r.log, "ABORT: sensor fault: battery below its reserve (charge 19.9"))
      << r.log;
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 200))
      << r.log;
  const auto g = r.sim.truth();
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_FALSE(r.sim.docked());
  EXPECT_FALSE(g.valve_engaged());
  EXPECT_NE(g.hotstab_state(), triton::sim::HOTSTAB_DROPPED);
  const Manipulation* m = r.a.manipulation();
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->report().parked) << r.log;
  EXPECT_NEAR(r.sim.state_of_charge(), 0.25 - 0.05 * r.sim.time_s() / cross_s, 1e-6);
}

}  // namespace
}  // namespace triton::autonomy
