// The full intervention through triton::autonomy::Autonomy on the lock-step simulator:
// abort in each manipulation phase, scored with the simulator's ground truth.
#include "intervention_rig.hpp"

namespace triton::autonomy {
namespace {
using telemetry::Phase;
using testing::Rig;

// Abort in each manipulation phase: the gripper opens only where it is safe (never with a
// free hot stab in it), the arm lifts and parks, then the vehicle undocks and backs off.
TEST(Intervention, AbortInEachManipulationPhaseLeavesVehicleAndPanelSafe) {
  struct Case {
    Phase phase;
    double after_s;  // in the phase before the abort
  };
  for (const Case c :
       {Case{telemetry::PHASE_ARM_INIT, 15.0}, Case{telemetry::PHASE_VALVE_TURN, 9.0},
        Case{telemetry::PHASE_CONNECTOR_UNPLUG, 12.0},
        Case{telemetry::PHASE_CONNECTOR_PLUG, 2.0}}) {
    Rig r(2);
    r.command().mutable_start();
    ASSERT_TRUE(r.run_until(
        [&] { return r.phase() == c.phase && r.last.mission.time_in_phase_s() >= c.after_s; },
        600.0))
        << phase_name(c.phase) << "\n"
        << r.log;
    const auto before = r.sim.truth();
    r.command().mutable_abort();
    r.step();
    EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT) << r.log;
    ASSERT_TRUE(
        r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 200.0))
        << phase_name(c.phase) << "\n"
        << r.log;
    const auto g = r.sim.truth();
    const Manipulation* m = r.a.manipulation();
    ASSERT_NE(m, nullptr);
    std::cout << phase_name(c.phase) << ": stab " << before.hotstab_state() << " -> "
              << g.hotstab_state() << ", grasped " << g.hotstab_grasped() << ", valve "
              << g.valve_angle_rad() << " rad, parked " << m->report().parked << "\n";
    EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
    EXPECT_FALSE(r.sim.docked()) << phase_name(c.phase);
    EXPECT_EQ(r.sim.collisions(), 0u) << phase_name(c.phase);
    EXPECT_FALSE(g.valve_engaged()) << phase_name(c.phase);
    EXPECT_NE(g.hotstab_state(), triton::sim::HOTSTAB_DROPPED) << phase_name(c.phase) << r.log;
    EXPECT_EQ(r.sim.hotstab().jams(), 0) << phase_name(c.phase);
    EXPECT_TRUE(m->report().parked) << phase_name(c.phase) << r.log;
    if (g.hotstab_state() == triton::sim::HOTSTAB_FREE) {
      EXPECT_TRUE(g.hotstab_grasped()) << "a free stab stays in the jaws";
    }
  }
}

}  // namespace
}  // namespace triton::autonomy
