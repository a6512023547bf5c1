// The link-loss failsafe of the docked intervention: Manipulation::safe_park
// in each stage finishes the safe step, parks the arm and holds; resume() continues the
// intervention. The component drives the real simulator's arm (ManipRig); scored with the
// simulator's ground truth.
#include <iostream>

#include "manip_rig.hpp"

namespace triton::autonomy {
namespace {
using S = ManipStage;
using testing::ManipRig;

bool has_event(const std::string& log, const std::string& what) {
  return log.find(what) != std::string::npos;
}

// Held: no joint moves for a while, the estimate stays where it is.
void expect_holds(ManipRig& r, double s) {
  const arm::JointVec q0 = r.m.q();
  for (int k = 0; k < static_cast<int>(s / 0.1); ++k) {
    r.step();
    ASSERT_EQ(r.m.stage(), S::kHeld);
    for (int j = 0; j < arm::kJoints; ++j)
      ASSERT_EQ(r.last.arm_qdot.qdot_radps(j), 0.0);
  }
  EXPECT_LT((r.m.q() - q0).cwiseAbs().maxCoeff(), 2e-3);
}

// One docked intervention with the failsafe raised in DETECT, ARM_INIT (homed, then not yet
// homed), VALVE_TURN before the valve and mid-turn, CONNECTOR_UNPLUG before and after the grasp and
// CONNECTOR_PLUG mid-insert, each resumed; the intervention still completes (kDone).
TEST(ManipulationFailsafe, EachStageFinishesTheSafeStepParksHoldsAndResumes) {
  ManipRig r(1);
  ASSERT_TRUE(r.dock());
  r.m.start(r.sim.time_s());
  EXPECT_EQ(r.m.resume_stage(), S::kDetect);

  // DETECT: the arm is still: held at once; resume -> DETECT afresh.
  r.run_until([&] { return false; }, 0.5);
  ASSERT_EQ(r.m.stage(), S::kDetect) << r.log;
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_TRUE(r.m.held());
  EXPECT_FALSE(r.m.arm_active());
  EXPECT_EQ(phase_of(r.m.stage()), telemetry::PHASE_ARM_PARK);
  r.m.safe_park(r.sim.time_s(), "again");  // idempotent
  EXPECT_EQ(r.m.resume_stage(), S::kDetect);
  expect_holds(r, 1.0);
  EXPECT_TRUE(has_event(r.log, "manipulation: failsafe: link lost: finishing nothing")) << r.log;
  EXPECT_FALSE(has_event(r.log, "failsafe: again"));
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kDetect);
  r.step();
  EXPECT_TRUE(has_event(r.log, "manipulation: resumed: detect")) << r.log;

  // ARM_INIT, homed, on the way to a calibration pose: park, hold; resume -> rehome.
  ASSERT_TRUE(r.run_until([&] { return r.m.stage() == S::kArmInit && r.m.report().homed; }, 60))
      << r.log;
  r.run_until([&] { return false; }, 1.0);
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.stage(), S::kSafePark);
  EXPECT_TRUE(r.m.arm_active());
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 60)) << r.log;
  EXPECT_LT(r.from_park_rad(), 0.02);
  EXPECT_EQ(r.m.resume_stage(), S::kArmInit);
  expect_holds(r, 1.0);
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kArmInit);

  // ARM_INIT, not homed yet (homing afresh, 2 s in): stop at once and hold; resume -> rehome.
  r.run_until([&] { return false; }, 2.0);
  ASSERT_EQ(r.m.stage(), S::kArmInit) << r.log;
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_TRUE(r.m.held());
  r.step();
  for (int j = 0; j < arm::kJoints; ++j)
    EXPECT_EQ(r.last.arm_qdot.qdot_radps(j), 0.0);
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kArmInit);

  // VALVE_TURN on the way to valve_pre (the tool not on the valve): lift clear, park, the valve
  // untouched; resume -> VALVE_TURN afresh.
  ASSERT_TRUE(r.run_until([&] { return r.targeting("valve_pre"); }, 150)) << r.log;
  r.run_until([&] { return false; }, 1.0);
  ASSERT_TRUE(r.targeting("valve_pre")) << r.log;
  const double valve0_rad = r.sim.truth().valve_angle_rad();
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.resume_stage(), S::kValveTurn);
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 120)) << r.log;
  EXPECT_FALSE(r.sim.truth().valve_engaged());
  EXPECT_NEAR(r.sim.truth().valve_angle_rad(), valve0_rad, 1e-6);
  EXPECT_LT(r.from_park_rad(), 0.02);
  EXPECT_TRUE(has_event(r.log, "finishing the lift clear")) << r.log;
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kValveTurn);

  // VALVE_TURN mid-turn: finish the turn and the lift to post, park; resume -> UNPLUG.
  ASSERT_TRUE(r.run_until([&] { return r.targeting("valve_turn"); }, 150)) << r.log;
  r.run_until([&] { return false; }, 0.5);
  ASSERT_TRUE(r.targeting("valve_turn")) << r.log;
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.resume_stage(), S::kUnplug);
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 120)) << r.log;
  {
    const auto g = r.sim.truth();
    EXPECT_NEAR(g.valve_angle_rad(), r.scfg.valve().range_rad(), 1e-3) << "valve turned";
    EXPECT_FALSE(g.valve_engaged());
    EXPECT_TRUE(r.m.report().valve_turned);
    EXPECT_LT(r.from_park_rad(), 0.02);
    EXPECT_TRUE(has_event(r.log, "finishing the valve turn")) << r.log;
    EXPECT_TRUE(has_event(r.log, "reached valve_post")) << r.log;
    EXPECT_TRUE(has_event(r.log, "manipulation: failsafe: arm parked, holding")) << r.log;
  }
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kUnplug);

  // CONNECTOR_UNPLUG before the grasp (descending onto the handle): lift, park, the stab
  // untouched; resume -> UNPLUG afresh.
  ASSERT_TRUE(r.run_until([&] { return r.targeting("connector_manipulation"); }, 90)) << r.log;
  r.run_until([&] { return false; }, 0.5);
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.resume_stage(), S::kUnplug);
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 120)) << r.log;
  {
    const auto g = r.sim.truth();
    EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_PLUGGED);
    EXPECT_FALSE(g.hotstab_grasped());
    EXPECT_LT(r.from_park_rad(), 0.02);
    EXPECT_TRUE(has_event(r.log, "reached failsafe_lift")) << r.log;
  }
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kUnplug);

  // CONNECTOR_UNPLUG after the grasp (pulling out): finish the pull, keep the grip, park
  // holding the stab; resume -> UNDOCK_REQUESTED.
  ASSERT_TRUE(r.run_until([&] { return r.targeting("connector_unplug"); }, 90)) << r.log;
  r.run_until([&] { return false; }, 0.3);
  ASSERT_EQ(r.m.stage(), S::kUnplug) << r.log;
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.resume_stage(), S::kUndockRequested);
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 120)) << r.log;
  {
    const auto g = r.sim.truth();
    EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_FREE);
    EXPECT_TRUE(g.hotstab_grasped()) << "the stab stays in the jaws";
    EXPECT_TRUE(r.m.report().unplugged);
    EXPECT_LT(r.from_park_rad(), 0.02);
  }
  expect_holds(r, 1.0);
  EXPECT_TRUE(r.sim.truth().hotstab_grasped());
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kUndockRequested);

  // The owner would undock and redock; the vehicle stays seated here (the base did not move,
  // the plug still plans from fresh detections). CONNECTOR_PLUG mid-insert: finish the plug,
  // park; resume -> DONE.
  r.step();
  r.m.redocked(r.sim.time_s());
  ASSERT_EQ(r.m.stage(), S::kPlug);
  ASSERT_TRUE(r.run_until([&] { return r.targeting("connector_plug"); }, 90)) << r.log;
  r.run_until([&] { return false; }, 0.3);
  ASSERT_TRUE(r.targeting("connector_plug")) << r.log;
  r.m.safe_park(r.sim.time_s(), "link lost");
  EXPECT_EQ(r.m.resume_stage(), S::kPark);
  ASSERT_TRUE(r.run_until([&] { return r.m.held(); }, 120)) << r.log;
  {
    const auto g = r.sim.truth();
    EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_PLUGGED) << "stab seated";
    EXPECT_FALSE(g.hotstab_grasped());
    EXPECT_TRUE(r.m.report().plugged);
    EXPECT_TRUE(r.m.report().parked);
    EXPECT_LT(r.from_park_rad(), 0.02);
  }
  EXPECT_EQ(r.m.resume_stage(), S::kDone);
  r.m.resume(r.sim.time_s());
  EXPECT_EQ(r.m.stage(), S::kDone);
  r.m.safe_park(r.sim.time_s(), "link lost");  // nothing to do once done
  EXPECT_EQ(r.m.stage(), S::kDone);

  EXPECT_FALSE(r.opened_with_free_stab) << r.log;
  EXPECT_EQ(r.sim.hotstab().jams(), 0);
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_TRUE(r.sim.docked());
  std::cout << r.log << "failsafe run: " << r.sim.time_s() << " s simulated\n";
}

// The valve's handle offset believed 25 mm off along y_P (the marker's right), the handle not
// seen directly: the two estimates disagree, the valve's is tried first and the grasp closes
// on nothing; the retry takes the marker's, presses on the handle and centres on it, and
// unplugs. Before, every retry went back to the same place. After the press both estimates
// have learnt their offset to the seat found (the valve's its 25 mm), so the grasp from it
// plans with them fused again.
TEST(ManipulationRetry, AMissedGraspRetriesWithTheOtherHandleEstimate) {
  ManipRig r(1, [](ManipulationConfig& c) {
    c.handle.set_enabled(false);
    c.marker.mutable_t_v_h()->set_y_m(c.marker.t_v_h().y_m() + 0.025);
  });
  ASSERT_TRUE(r.dock());
  r.m.start(r.sim.time_s());
  ASSERT_TRUE(r.run_until([&] { return r.m.stage() == S::kUndockRequested; }, 600)) << r.log;
  EXPECT_TRUE(has_event(r.log, "manipulation: grasp missed the handle (from valve)")) << r.log;
  EXPECT_TRUE(has_event(r.log, "the marker's used (a grasp missed with the valve's)")) << r.log;
  EXPECT_TRUE(r.m.report().connector_touched);
  EXPECT_TRUE(r.m.report().connector_centred);
  EXPECT_EQ(r.m.report().handle_source, "marker+valve");
  const auto g = r.sim.truth();
  EXPECT_EQ(g.hotstab_state(), triton::sim::HOTSTAB_FREE);
  EXPECT_TRUE(g.hotstab_grasped());
}

}  // namespace
}  // namespace triton::autonomy
