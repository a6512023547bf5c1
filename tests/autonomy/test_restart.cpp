// A restart of the vehicle's process mid-mission (Autonomy::record / restore) on the lock-step
// simulator: the old component's record is taken up by a fresh one while the simulated vehicle,
// arm and panel go on. Scored with the simulator's ground truth (docked, collisions, the valve,
// the stab); the autonomy sees only the hardware-interface messages.
#include <google/protobuf/text_format.h>

#include "intervention_rig.hpp"

namespace triton::autonomy {
namespace {
using telemetry::Phase;
using testing::Rig;

// The restarted process: a fresh component with the same config, the record through its text
// form (as the node writes and reads it), driven on the same simulator.
struct Restarted {
  Autonomy a;
  Inputs in;
  Outputs last;
  std::string log;
  std::uint32_t seq = 100;
  triton::sim::Simulator* sim;

  Restarted(Rig& r, const std::function<void(AutonomyConfig&)>& tweak)
      : a(Rig::make(r.sim, 2, tweak)), in(r.in), sim(&r.sim) {
    std::string text;
    EXPECT_TRUE(google::protobuf::TextFormat::PrintToString(r.a.record(r.sim.time_s()), &text));
    state::MissionRecord back;
    EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &back)) << text;
    log = "record:\n" + text + "restore: " + a.restore(back, r.sim.time_s()) + "\n";
  }
  cmd::Command& command() {
    ++seq;
    in.commands.push_back(campaign::make_command("r" + std::to_string(seq), seq, sim->time_s()));
    return in.commands.back();
  }
  const Outputs& step() {
    const double t = sim->time_s();
    last = a.update(in, t);
    for (const auto& e : last.events)
      log += std::to_string(t) + " s: " + e + "\n";
    in = campaign::step_sim(*sim, last, 0.1);
    return last;
  }
  bool run_until(const std::function<bool()>& pred, double max_s) {
    const double end = sim->time_s() + max_s;
    while (sim->time_s() < end) {
      step();
      if (pred())
        return true;
    }
    return false;
  }
};

double max_abs_qdot(const Outputs& o) {
  double m = 0;
  for (double q : o.arm_qdot.qdot_radps())
    m = std::max(m, std::abs(q));
  return m;
}

// Restarted with the arm on the valve: held docked with the arm stopped and the jaws as they
// were; a Resume is refused with the reason, an Abort parks the arm and reverses out safely.
TEST(Restart, InAToolOperationHoldsThenOnlyAnAbortLeavesAndItIsSafe) {
  Rig r(2);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until(
      [&] {
        return r.phase() == telemetry::PHASE_VALVE_TURN && r.last.mission.time_in_phase_s() >= 9;
      },
      600.0))
      << r.log;
  const state::MissionRecord rec = r.a.record(r.sim.time_s());
  EXPECT_TRUE(rec.seated());
  EXPECT_TRUE(rec.arm_moved());
  EXPECT_TRUE(rec.homed());
  const double valve_before = r.sim.truth().valve_angle_rad();

  Restarted b(r, {});
  b.step();
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_VALVE_TURN) << b.log;
  EXPECT_TRUE(b.last.mission.paused());
  EXPECT_EQ(b.last.mission.failsafe(), "stay docked and hold");
  EXPECT_NE(b.last.mission.resume_blocked().find("restarted seated in VALVE_TURN"),
            std::string::npos)
      << b.last.mission.resume_blocked();
  // 30 s held: seated, the arm still, no gripper command, no contact lost.
  bool gripper_sent = false;
  double qdot_max = 0;
  for (int i = 0; i < 300; ++i) {
    b.step();
    gripper_sent = gripper_sent || b.last.gripper.has_value();
    qdot_max = std::max(qdot_max, max_abs_qdot(b.last));
    ASSERT_TRUE(r.sim.docked()) << "t " << r.sim.time_s() << "\n" << b.log;
  }
  EXPECT_FALSE(gripper_sent);
  EXPECT_EQ(qdot_max, 0.0);
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_NEAR(r.sim.truth().valve_angle_rad(), valve_before, 0.05);

  b.command().mutable_resume();
  b.step();
  ASSERT_EQ(b.last.acks.size(), 1u);
  EXPECT_EQ(b.last.acks[0].result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_NE(b.last.acks[0].reason().find("only an abort"), std::string::npos)
      << b.last.acks[0].reason();
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_VALVE_TURN);

  b.command().mutable_abort();
  b.step();
  EXPECT_EQ(b.last.acks.at(0).result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_ABORT);
  ASSERT_TRUE(b.run_until([&] { return b.a.manoeuvre().step() == docking::Step::kAborted; }, 200.0))
      << b.log;
  const auto g = r.sim.truth();
  EXPECT_FALSE(r.sim.docked());
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_FALSE(g.valve_engaged()) << b.log;
  EXPECT_NE(g.hotstab_state(), triton::sim::HOTSTAB_DROPPED);
  EXPECT_EQ(r.sim.hotstab().jams(), 0);
  const Manipulation* m = b.a.manipulation();
  ASSERT_NE(m, nullptr);
  EXPECT_TRUE(m->report().parked) << b.log;
  std::cout << b.log.substr(0, 4000);
}

// Docking only, restarted docked: the push kept, and a Resume continues the docked hold, the
// undock and the back-off to DONE.
TEST(Restart, DockedBeforeTheArmResumesToDone) {
  auto docking_only = [](AutonomyConfig& c) {
    c.manipulation.enabled = false;
    c.docked_hold_s = 20;
  };
  Rig r(2, docking_only);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kDocked; }, 400))
      << r.log;
  r.run_until([] { return false; }, 3.0);
  Restarted b(r, docking_only);
  b.step();
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_DOCK_PUSH) << b.log;
  EXPECT_TRUE(b.last.mission.paused());
  EXPECT_TRUE(b.last.mission.resume_blocked().empty()) << b.last.mission.resume_blocked();
  for (int i = 0; i < 300; ++i) {
    b.step();
    ASSERT_TRUE(r.sim.docked()) << "t " << r.sim.time_s() << "\n" << b.log;
  }
  EXPECT_EQ(b.a.manoeuvre().step(), docking::Step::kDocked) << b.log;
  b.command().mutable_resume();
  b.step();
  EXPECT_EQ(b.last.acks.at(0).result(), cmd::RESULT_DONE) << b.last.acks.at(0).reason();
  ASSERT_TRUE(b.run_until([&] { return b.a.phase() == telemetry::PHASE_DONE; }, 200)) << b.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
  EXPECT_FALSE(r.sim.docked());
}

// Restarted free-swimming on the way to the funnels: thrusters off until the filter is
// initialised, then a hold station; a Resume begins the approach again and docks.
TEST(Restart, OnTheDockingApproachHoldsThenResumesAndDocks) {
  auto docking_only = [](AutonomyConfig& c) { c.manipulation.enabled = false; };
  Rig r(2, docking_only);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until(
      [&] {
        return r.phase() == telemetry::PHASE_DOCK_APPROACH && r.last.mission.time_in_phase_s() >= 8;
      },
      200))
      << r.log;
  Restarted b(r, docking_only);
  b.step();
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_NAV_INIT) << b.log;
  EXPECT_TRUE(b.last.mission.paused());
  EXPECT_EQ(b.last.mission.failsafe(), "stop and hold station");
  const Eigen::Vector3d p0 = (r.sim.T_w_p() * r.sim.T_p_b()).translation();
  for (int i = 0; i < 300; ++i)
    b.step();
  EXPECT_EQ(b.a.phase(), telemetry::PHASE_NAV_INIT) << "held: no NAV_INIT timeout";
  const double drift_m = ((r.sim.T_w_p() * r.sim.T_p_b()).translation() - p0).norm();
  std::cout << "held 30 s after the restart: moved " << drift_m << " m (truth)\n";
  EXPECT_LT(drift_m, 1.0);
  b.command().mutable_resume();
  b.step();
  EXPECT_EQ(b.last.acks.at(0).result(), cmd::RESULT_DONE);
  ASSERT_TRUE(b.run_until([&] { return b.a.manoeuvre().step() == docking::Step::kDocked; }, 400))
      << b.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
}

}  // namespace
}  // namespace triton::autonomy
