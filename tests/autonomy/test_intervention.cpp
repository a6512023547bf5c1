// The full intervention through triton::autonomy::Autonomy on the lock-step simulator
// (issue 8), scored with the simulator's ground truth.
#include "intervention_rig.hpp"

namespace triton::autonomy {
namespace {
using telemetry::Phase;
using testing::Rig;

TEST(Intervention, DockTurnValveUnplugRedockPlugParkUndock) {
  Rig r(1);
  r.command().mutable_start();
  const bool done = r.run_until(
      [&] { return r.phase() == telemetry::PHASE_DONE || r.phase() == telemetry::PHASE_ABORT; },
      900.0);
  std::cout << r.log;
  ASSERT_TRUE(done) << r.log;
  EXPECT_EQ(r.phase(), telemetry::PHASE_DONE);
  const auto g = r.sim.truth();
  EXPECT_NEAR(g.valve_angle_rad(), r.scfg.valve().range_rad(), 1e-3) << "valve turned";
  EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_PLUGGED);
  EXPECT_EQ(r.sim.hotstab().jams(), 0);
  EXPECT_FALSE(r.sim.docked());
  EXPECT_EQ(r.sim.collisions(), 0u);
  const Manipulation* m = r.a.manipulation();
  ASSERT_NE(m, nullptr);
  const ManipReport rep = m->report();
  EXPECT_TRUE(rep.valve_turned && rep.unplugged && rep.plugged && rep.parked);
  std::cout << "finished at " << r.sim.time_s() << " s sim\n";
}

}  // namespace
}  // namespace triton::autonomy
