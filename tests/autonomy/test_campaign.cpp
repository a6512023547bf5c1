// A small campaign (3 still-water tank trials) through the campaign runner, the faults
// protocol's docking and intervention trials, and the Wilson interval against published values.
#include <gtest/gtest.h>

#include <future>
#include <iostream>

#include "campaign.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::campaign {
namespace {

TEST(Campaign, WilsonInterval) {
  // 11/12: 0.646 .. 0.985 (Wilson score, z = 1.96).
  auto [lo, hi] = wilson95(11, 12);
  EXPECT_NEAR(lo, 0.6461, 1e-3);
  EXPECT_NEAR(hi, 0.9851, 1e-3);
  auto [lo0, hi0] = wilson95(0, 5);
  EXPECT_EQ(lo0, 0.0);
  EXPECT_NEAR(hi0, 0.4345, 1e-3);
}

TEST(Campaign, ThreeTankTrialsDeterministicPerSeed) {
  std::vector<std::future<TrialResult>> f;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    TrialSpec s;
    s.scenario = "tank";
    s.seed = seed;
    s.max_time_s = 400;
    f.push_back(
        std::async(std::launch::async, [s] { return run_trial(triton::test::source_dir(), s); }));
  }
  int ok = 0;
  std::vector<TrialResult> rs;
  for (auto& x : f)
    rs.push_back(x.get());
  for (const auto& r : rs) {
    ok += r.success ? 1 : 0;
    std::cout << "seed " << r.spec.seed << ": " << (r.success ? "docked" : r.failure) << " at "
              << r.docking_time_s << " s, pre-dock true " << r.predock_true.transpose() << " est "
              << r.predock_est.transpose() << ", wall " << r.wall_time_s << " s\n";
    EXPECT_GT(r.detections_found, 10u);
  }
  EXPECT_GE(ok, 3) << rs[0].log;
  // Same seed, same trial.
  TrialSpec s = rs[0].spec;
  const TrialResult again = run_trial(triton::test::source_dir(), s);
  EXPECT_EQ(again.docking_time_s, rs[0].docking_time_s);
  EXPECT_EQ(again.predock_true, rs[0].predock_true);
}

// The faults protocol's trial: the DVL goes silent as the docking approach begins; the vehicle
// names it lost after its timeout, backs off (the table's abort for DOCK_APPROACH) and nothing
// collides; the same trial without the fault docks.
TEST(Campaign, ADvlLostOnTheDockingApproachIsMetAsTheTableSays) {
  TrialSpec s;
  s.scenario = "tank";
  s.seed = 12;
  s.max_time_s = 400;
  TrialSpec::Fault f;
  f.fault.set_sensor(config::SimFault::DVL);
  f.fault.set_mode(config::SimFault::OFF);
  f.phase = telemetry::PHASE_DOCK_APPROACH;
  s.faults.push_back(f);
  const TrialResult r = run_trial(triton::test::source_dir(), s);
  ASSERT_GE(r.fault.begin_s, 0) << r.log;
  ASSERT_GE(r.fault.detect_s, 0) << r.log;
  EXPECT_NEAR(r.fault.detect_s - r.fault.begin_s, 3.0, 0.5) << r.log;
  EXPECT_EQ(r.fault.detect_phase, telemetry::PHASE_DOCK_APPROACH);
  EXPECT_EQ(r.fault.reaction, "abort") << r.log;
  EXPECT_EQ(r.fault.reaction_sensor, "DVL");
  EXPECT_EQ(r.fault.table, "abort");
  EXPECT_EQ(r.collisions, 0u);
  EXPECT_FALSE(r.fault.false_dock);
  EXPECT_EQ(r.final_phase, telemetry::PHASE_ABORT);
}

TEST(Campaign, AToolOperationIsReadFromTheTruth) {
  triton::sim::GroundTruth g;
  g.set_hotstab_state(triton::sim::HOTSTAB_PLUGGED);
  EXPECT_EQ(tool_in_operation(g), "");
  g.set_hotstab_state(triton::sim::HOTSTAB_FREE);
  g.set_hotstab_grasped(true);  // carried in the gripper: no operation under way
  EXPECT_EQ(tool_in_operation(g), "");
  g.set_hotstab_state(triton::sim::HOTSTAB_IN_SOCKET);
  EXPECT_EQ(tool_in_operation(g), "the hot stab part-way in its socket");
  g.set_hotstab_state(triton::sim::HOTSTAB_DROPPED);
  EXPECT_EQ(tool_in_operation(g), "the hot stab dropped");
  g.set_hotstab_state(triton::sim::HOTSTAB_PLUGGED);
  g.set_valve_engaged(true);
  EXPECT_EQ(tool_in_operation(g), "the gripper engaged on the valve handle");
}

// The faults protocol's intervention trials: the stereo camera goes silent as the unplug
// begins (the arm finishes its safe step, parks and the vehicle holds docked), and water in
// the main housing as the valve turn begins (the abort parks the arm, then backs off). In
// neither is the arm left in a tool operation, nor does it touch anything after the fault.
TEST(Campaign, InterventionFaultsEndWithTheArmOutOfTheTool) {
  auto trial = [](config::SimFault::Sensor sensor, config::SimFault::Mode mode, double value,
                  telemetry::Phase phase) {
    TrialSpec::Fault f;
    f.fault.set_sensor(sensor);
    f.fault.set_mode(mode);
    f.fault.set_value(value);
    f.phase = phase;
    return std::async(std::launch::async, [f] {
      return run_manipulation_trial(triton::test::source_dir(), 7, 0, "tank",
                                    triton::config::WORLD_NOMINAL, LatencySpec(), false, {f}, 120);
    });
  };
  auto camera = trial(config::SimFault::STEREO_CAMERA, config::SimFault::OFF, 0,
                      telemetry::PHASE_CONNECTOR_UNPLUG);
  auto leak =
      trial(config::SimFault::LEAK, config::SimFault::BIASED, 1, telemetry::PHASE_VALVE_TURN);
  const ManipTrialResult c = camera.get();
  ASSERT_GE(c.fault.begin_s, 0) << c.log;
  ASSERT_GE(c.fault.detect_s, 0) << c.log;
  EXPECT_EQ(c.fault.reaction_sensor, "stereo camera") << c.log;
  EXPECT_EQ(c.fault.reaction, c.fault.table) << c.log;
  EXPECT_EQ(c.fault.reaction_phase, telemetry::PHASE_CONNECTOR_UNPLUG);
  EXPECT_EQ(c.final_stage, "held") << c.log;
  EXPECT_EQ(c.tool_left, "") << c.log;
  EXPECT_EQ(c.arm_collisions, c.fault.arm_collisions_at_begin);
  EXPECT_EQ(c.collisions, 0u);

  const ManipTrialResult l = leak.get();
  ASSERT_GE(l.fault.detect_s, 0) << l.log;
  EXPECT_EQ(l.fault.reaction, "abort") << l.log;
  EXPECT_EQ(l.fault.table, "abort");
  EXPECT_EQ(l.fault.reaction_phase, telemetry::PHASE_VALVE_TURN);
  EXPECT_EQ(l.final_phase, telemetry::PHASE_ABORT);
  EXPECT_EQ(l.tool_left, "") << l.log;
  EXPECT_EQ(l.arm_collisions, l.fault.arm_collisions_at_begin);
  EXPECT_EQ(l.collisions, 0u);
}

TEST(Campaign, OperatorsKnowledgeComesFromTheScenarioNotItsName) {
  // The tank declares a known start: the filter starts where the vehicle truly is (exactly in
  // the nominal world, within a few start_sigma_m as built).
  auto tank =
      load_trial_scenario(triton::test::source_dir(), "tank", triton::config::WORLD_NOMINAL);
  const triton::sim::Simulator s1(tank, triton::sim::load_assets(tank, triton::test::source_dir()),
                                  3);
  const auto c1 = vehicle_config(triton::test::source_dir(), s1, 3);
  EXPECT_EQ(c1.nav.init_mode(), triton::config::NavConfig::INIT_TANK);
  EXPECT_EQ(c1.nav.init_x_m(), s1.T_w_b_start().translation().x());
  tank.set_world(triton::config::WORLD_AS_BUILT);
  const triton::sim::Simulator s2(tank, triton::sim::load_assets(tank, triton::test::source_dir()),
                                  3);
  const auto c2 = vehicle_config(triton::test::source_dir(), s2, 3);
  const double ex = c2.nav.init_x_m() - s2.T_w_b_start().translation().x();
  EXPECT_NE(ex, 0.0);
  EXPECT_LT(std::abs(ex), 5 * tank.operators().start_sigma_m());
  // The same tank declared as an open-water start: USBL, whatever its name.
  tank.mutable_operators()->set_start(triton::config::SimOperators::USBL_START);
  const triton::sim::Simulator s3(tank, triton::sim::load_assets(tank, triton::test::source_dir()),
                                  3);
  EXPECT_EQ(vehicle_config(triton::test::source_dir(), s3, 3).nav.init_mode(),
            triton::config::NavConfig::INIT_USBL);
  // The sea declares a heading prior; the tank none.
  std::uint32_t seq = 0;
  EXPECT_TRUE(operator_commands(s1, 3, &seq).empty());
  const auto sea =
      load_trial_scenario(triton::test::source_dir(), "sea", triton::config::WORLD_NOMINAL);
  const triton::sim::Simulator s4(sea, triton::sim::load_assets(sea, triton::test::source_dir()),
                                  3);
  const auto cmds = operator_commands(s4, 3, &seq);
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_TRUE(cmds[0].has_set_panel_heading_prior());
  EXPECT_EQ(seq, 1u);
}

TEST(Campaign, AsBuiltTankTrialDocksUndocksAndReportsItsWorld) {
  TrialSpec s;
  s.scenario = "tank";
  s.seed = 21;
  s.world = triton::config::WORLD_AS_BUILT;
  s.max_time_s = 400;
  const TrialResult r = run_trial(triton::test::source_dir(), s);
  EXPECT_TRUE(r.as_built.as_built());
  EXPECT_NE(r.as_built.front().fx_rel(), 0.0);
  EXPECT_TRUE(r.success) << r.failure << "\n" << r.log;
  EXPECT_EQ(r.final_phase, triton::telemetry::PHASE_DONE);
  EXPECT_EQ(r.collisions, 0u);
}

}  // namespace
}  // namespace triton::campaign
