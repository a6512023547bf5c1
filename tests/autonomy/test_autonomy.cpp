// The onboard pipeline (triton::autonomy::Autonomy: EKF, panel detector on the rendered
// front camera, docking manoeuvre, cascade, mission phases) against the lock-step simulator
// in the tank. The autonomy sees only the hardware-interface messages; the tests score with
// the simulator's ground truth.
#include <gtest/gtest.h>

#include <functional>
#include <iostream>
#include <string>

#include "campaign.hpp"
#include "triton/phase.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::autonomy {
namespace {

using telemetry::Phase;

triton::config::SimConfig scenario(const std::string& name) {
  auto s = triton::sim::load_scenario(triton::test::source_dir() + "/config/scenarios/" + name +
                                      ".pbtxt");
  s.mutable_stereo_camera()->set_enabled(false);
  return s;
}

// The simulator and the autonomy stepped together at 10 Hz.
struct Rig {
  triton::config::SimConfig scfg;
  triton::sim::Simulator sim;
  Autonomy a;
  Inputs in;
  Outputs last;
  std::uint32_t seq = 0;
  std::string log;
  bool surface = true;  // the surface is heard every step (the gateway's link pings)

  Rig(const std::string& name, std::uint64_t seed,
      const std::function<void(AutonomyConfig&)>& tweak = {})
      : scfg(scenario(name)),
        sim(scfg, triton::sim::load_assets(scfg, triton::test::source_dir()), seed),
        a(make(sim, seed, tweak)) {}

  static AutonomyConfig make(const triton::sim::Simulator& s, std::uint64_t seed,
                             const std::function<void(AutonomyConfig&)>& tweak) {
    AutonomyConfig c = campaign::vehicle_config(triton::test::source_dir(), s, seed);
    if (tweak)
      tweak(c);
    return c;
  }

  cmd::Command& command() {
    in.commands.push_back(
        campaign::make_command("c" + std::to_string(seq + 1), seq + 1, sim.time_s()));
    ++seq;
    return in.commands.back();
  }
  const Outputs& step() {
    const double t = sim.time_s();
    in.surface_heard = surface;
    last = a.update(in, t);
    for (const auto& e : last.events)
      log += std::to_string(t) + " s: " + e + "\n";
    in = campaign::step_sim(sim, last, 0.1);
    return last;
  }
  // Step until pred() or max_s of simulated time more; true if pred() became true.
  bool run_until(const std::function<bool()>& pred, double max_s) {
    const double end = sim.time_s() + max_s;
    while (sim.time_s() < end) {
      step();
      if (pred())
        return true;
    }
    return false;
  }
  // Step until the vehicle swims toward the panel (APPROACH or CENTER), at most max_s.
  bool run_until_approaching(double max_s) {
    return run_until(
        [&] { return phase() == telemetry::PHASE_APPROACH || phase() == telemetry::PHASE_CENTER; },
        max_s);
  }
  // Step max_s of simulated time; true if the probes stayed seated throughout.
  bool seated_for(double max_s) {
    bool always = true;
    run_until(
        [&] {
          always = always && sim.docked();
          return false;
        },
        max_s);
    return always;
  }
  double x_p() { return sim.T_p_b().translation().x(); }
  Phase phase() const { return a.phase(); }
};

TEST(Autonomy, IdleUntilStartedThrustersOff) {
  Rig r("tank", 1);
  for (int i = 0; i < 20; ++i) {
    r.step();
    ASSERT_EQ(r.last.mission.phase(), telemetry::PHASE_IDLE);
    for (double s : r.last.thrusters.setpoint())
      ASSERT_EQ(s, 0.0);
  }
  r.command().mutable_start();
  r.step();
  // The filter already has the panel from the detections made while idle: NAV_INIT is
  // passed in the same update (and the tank start is at the standoff: APPROACH too).
  ASSERT_FALSE(r.last.events.empty());
  EXPECT_EQ(r.last.events[0], "IDLE -> NAV_INIT: start");
  EXPECT_GE(r.last.mission.phase(), telemetry::PHASE_NAV_INIT);
  EXPECT_LE(r.last.mission.phase(), telemetry::PHASE_CENTER);
  ASSERT_EQ(r.last.acks.size(), 1u);
  EXPECT_EQ(r.last.acks[0].result(), cmd::RESULT_ACCEPTED);
}

TEST(Autonomy, StepModeWaitsInEachPhaseForAStep) {
  Rig r("tank", 2);
  r.command().mutable_set_step_mode()->set_enabled(true);
  r.command().mutable_start();
  r.step();
  ASSERT_EQ(r.phase(), telemetry::PHASE_NAV_INIT);
  EXPECT_TRUE(r.last.mission.waiting_for_step());
  // Waiting: 20 s and the phase does not move on.
  const Eigen::Vector3d p0 = r.sim.body().p_w;
  r.run_until([] { return false; }, 20.0);
  EXPECT_EQ(r.phase(), telemetry::PHASE_NAV_INIT) << r.log;
  EXPECT_TRUE(r.last.mission.waiting_for_step());
  EXPECT_GT(r.last.mission.time_in_phase_s(), 19.0);
  // Each step lets the waiting phase run; the mission then waits in the next phase and the
  // vehicle holds. (A phase whose goal is already met, like the tank's APPROACH from the
  // start at the standoff, ends in the update it began: the next one waits.)
  std::vector<Phase> seen = {r.phase()};
  while (seen.back() < telemetry::PHASE_DOCK_APPROACH) {
    const Phase before = r.phase();
    r.command().mutable_step();
    r.step();
    ASSERT_FALSE(r.last.acks.empty());
    EXPECT_EQ(r.last.acks[0].result(), cmd::RESULT_DONE) << r.last.acks[0].reason();
    ASSERT_TRUE(r.run_until([&] { return r.phase() != before; }, 200.0)) << r.log;
    ASSERT_GT(r.phase(), before) << r.log;
    seen.push_back(r.phase());
    ASSERT_TRUE(r.last.mission.waiting_for_step()) << r.log;
    const Eigen::Vector3d here = r.sim.body().p_w;
    r.run_until([] { return false; }, 10.0);
    EXPECT_EQ(r.phase(), seen.back()) << r.log;
    EXPECT_TRUE(r.last.mission.waiting_for_step());
    EXPECT_LT((r.sim.body().p_w - here).norm(), 0.3) << "holds while waiting\n" << r.log;
  }
  EXPECT_GE(seen.size(), 3u);
  EXPECT_LT((r.sim.body().p_w - p0).norm(), 5.0);
  EXPECT_EQ(r.sim.collisions(), 0u);
}

TEST(Autonomy, DocksInStillWaterFromTheTankStart) {
  campaign::TrialSpec s;
  s.scenario = "tank";
  s.seed = 1;
  s.max_time_s = 600;
  const campaign::TrialResult t = campaign::run_trial(triton::test::source_dir(), s);
  std::cout << t.log;
  EXPECT_TRUE(t.success) << t.failure << "\n" << t.log;
  EXPECT_EQ(t.final_phase, telemetry::PHASE_DONE) << t.log;
  EXPECT_EQ(t.collisions, 0u);
  ASSERT_TRUE(t.predock_valid);
  EXPECT_LT(t.predock_true.head<3>().norm(), 0.10) << "within the funnels' capture radius";
  // The filter's own 1-sigma of the pose in P at the push: the campaigns' consistency figure.
  EXPECT_GT(t.predock_nav_sigma.minCoeff(), 0.0) << t.predock_nav_sigma.transpose();
  EXPECT_LT(t.predock_nav_sigma.head<3>().maxCoeff(), 0.05) << t.predock_nav_sigma.transpose();
  // The phases in order.
  // The phases in order (the tank start is at the standoff: APPROACH ends as it begins).
  std::vector<std::string> names;
  for (const auto& p : t.phases)
    if (p.second != "APPROACH")
      names.push_back(p.second);
  const std::vector<std::string> want = {"NAV_INIT",  "CENTER", "DOCK_APPROACH",
                                         "DOCK_PUSH", "UNDOCK", "DONE"};
  EXPECT_EQ(names, want) << t.log;
  std::cout << "docked at " << t.docking_time_s << " s, pre-dock error true "
            << t.predock_true.transpose() << ", estimated " << t.predock_est.transpose() << "\n";
}

TEST(Autonomy, AbortInEachDockingPhaseBacksOffWithoutCollision) {
  for (Phase abort_in :
       {telemetry::PHASE_CENTER, telemetry::PHASE_DOCK_APPROACH, telemetry::PHASE_DOCK_PUSH}) {
    Rig r("tank", 3);
    r.command().mutable_start();
    ASSERT_TRUE(r.run_until(
        [&] { return r.phase() == abort_in && r.last.mission.time_in_phase_s() >= 2.0; }, 400.0))
        << phase_name(abort_in) << "\n"
        << r.log;
    const double x0 = r.x_p();
    r.command().mutable_abort();
    r.step();
    ASSERT_EQ(r.phase(), telemetry::PHASE_ABORT) << r.log;
    EXPECT_EQ(r.last.acks.at(0).result(), cmd::RESULT_ACCEPTED);
    // ABORT is final but its back-off runs on: a start now is refused, not undone.
    EXPECT_EQ(r.last.mission.settling(), "abort back-off") << phase_name(abort_in);
    r.command().mutable_start();
    r.step();
    ASSERT_EQ(r.last.acks.size(), 1u);
    EXPECT_EQ(r.last.acks[0].result(), cmd::RESULT_TEMPORARILY_REJECTED);
    EXPECT_EQ(r.last.acks[0].reason(),
              "start not allowed in phase ABORT: the abort back-off is still under way");
    EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
    ASSERT_TRUE(
        r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 120.0))
        << phase_name(abort_in) << "\n"
        << r.log;
    r.run_until([] { return false; }, 5.0);  // holding
    EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
    EXPECT_EQ(r.last.mission.settling(), "");
    EXPECT_EQ(r.sim.collisions(), 0u) << phase_name(abort_in) << "\n" << r.log;
    EXPECT_FALSE(r.sim.docked()) << phase_name(abort_in);
    EXPECT_GT(r.x_p(), x0 + 0.7) << phase_name(abort_in) << ": backed off\n" << r.log;
    // Settled: a start is accepted and stays started.
    r.command().mutable_start();
    r.step();
    EXPECT_EQ(r.last.acks.at(0).result(), cmd::RESULT_ACCEPTED) << r.last.acks.at(0).reason();
    r.run_until([] { return false; }, 2.0);
    EXPECT_NE(r.phase(), telemetry::PHASE_ABORT) << phase_name(abort_in) << "\n" << r.log;
  }
}

TEST(Autonomy, AbortFromNavInitHoldsAndARestartIsAccepted) {
  Rig r("tank", 4);
  r.command().mutable_start();
  r.step();
  ASSERT_EQ(r.phase(), telemetry::PHASE_NAV_INIT);
  r.command().mutable_abort();
  r.step();
  EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
  r.run_until([] { return false; }, 5.0);
  EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
  r.command().mutable_start();
  r.step();
  EXPECT_NE(r.log.find("ABORT -> NAV_INIT: start"), std::string::npos) << r.log;
  EXPECT_GE(r.phase(), telemetry::PHASE_NAV_INIT) << r.log;
  EXPECT_LE(r.phase(), telemetry::PHASE_CENTER) << r.log;
}

TEST(Autonomy, NavInitTimesOutWithoutAPanelDetection) {
  // Cameras off: in the tank the panel landmark comes from the first detection, so the
  // mission cannot leave NAV_INIT; after the timeout it aborts and says why.
  Rig r("tank", 5, [](AutonomyConfig& c) { c.nav_init_timeout_s = 15; });
  r.sim.set_cameras_enabled(false);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_ABORT; }, 30.0)) << r.log;
  EXPECT_GT(r.last.mission.mission_time_s(), 14.9);
  EXPECT_NE(r.last.mission.last_event().find("nav init timeout"), std::string::npos)
      << r.last.mission.last_event();
  EXPECT_EQ(r.sim.collisions(), 0u);
}

TEST(Autonomy, PanelLostWhileCentringBacksOffRetriesThenAborts) {
  // No detection once CENTER begins: the centre step times out, the recovery backs off and
  // retries a bounded number of times, then the mission aborts. (The camera is switched off
  // to lose the panel; that the camera itself is gone is the sensor-health monitor's, which
  // aborts at once: ACameraLostWhileCentringAbortsAtOnce. Its camera timeout is out of the
  // way here.)
  Rig r("tank", 6, [](AutonomyConfig& c) {
    c.docking.set_center_timeout_s(8);
    c.nav.mutable_health()->set_camera_timeout_s(600);
  });
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_CENTER; }, 200.0)) << r.log;
  r.sim.set_cameras_enabled(false);
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 600.0))
      << r.log;
  EXPECT_EQ(r.phase(), telemetry::PHASE_ABORT);
  EXPECT_TRUE(r.last.docking.failed) << r.log;
  EXPECT_GT(r.last.mission.phase_attempt(), 1u) << r.log;
  EXPECT_NE(r.log.find("centre timeout"), std::string::npos) << r.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
}

// The front camera stops delivering frames while centring: the sensor-health monitor names it
// lost after camera_timeout_s and the table backs off (abort), with no collision; NavHealth
// carries the fault.
TEST(Autonomy, ACameraLostWhileCentringAbortsAtOnce) {
  Rig r("tank", 6);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_CENTER; }, 200.0)) << r.log;
  const double lost_at = r.sim.time_s();
  r.sim.set_cameras_enabled(false);
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 60.0))
      << r.log;
  EXPECT_NE(r.log.find("CENTER -> ABORT: sensor fault: front camera lost (no usable sample for"),
            std::string::npos)
      << r.log;
  EXPECT_EQ(r.last.mission.phase_attempt(), 1u) << r.log;  // no retry on a lost camera
  EXPECT_LT(r.sim.time_s() - lost_at, 20.0);
  ASSERT_EQ(r.last.nav_health.faults_size(), 1);
  EXPECT_NE(r.last.nav_health.faults(0).find("front camera lost"), std::string::npos);
  EXPECT_EQ(r.sim.collisions(), 0u);
}

// A DVL that stops while the vehicle approaches: stop and hold station, held until a resume
// (the hold is the executive's pause; the fault stays in NavHealth).
TEST(Autonomy, ADvlLostOnTheApproachStopsAndHolds) {
  Rig r("sea", 3);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_APPROACH; }, 300.0)) << r.log;
  config::SimFault f;
  f.set_sensor(config::SimFault::DVL);
  f.set_mode(config::SimFault::OFF);
  f.set_start_s(r.sim.time_s());
  r.sim.add_fault(f);
  ASSERT_TRUE(r.run_until([&] { return r.a.failsafe() != link::FailsafeAction::kNone; }, 30.0))
      << r.log;
  EXPECT_EQ(r.a.failsafe(), link::FailsafeAction::kStopAndHold);
  EXPECT_EQ(r.phase(), telemetry::PHASE_APPROACH);
  EXPECT_TRUE(r.last.mission.paused()) << r.log;
  EXPECT_EQ(r.last.mission.failsafe(), "stop and hold station");
  EXPECT_NE(r.log.find("sensor failsafe: stop and hold station: sensor fault: DVL lost"),
            std::string::npos)
      << r.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
}

TEST(Autonomy, PauseHoldsAndFreezesTheManoeuvreClock) {
  Rig r("tank", 7);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until_approaching(200.0)) << r.log;
  const Phase p = r.phase();
  r.command().mutable_pause();
  r.step();
  ASSERT_TRUE(r.last.mission.paused());
  const Eigen::Vector3d here = r.sim.body().p_w;
  r.run_until([] { return false; }, 30.0);
  EXPECT_EQ(r.phase(), p);
  EXPECT_LT((r.sim.body().p_w - here).norm(), 0.3) << r.log;
  r.command().mutable_resume();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_DOCK_APPROACH; }, 300.0))
      << r.log;
}

// Paused while docked, the vehicle keeps its docked push (a pose hold would follow the
// filter's drift while seated): the probes stay seated for the whole pause, and the mission
// goes on to undock after the resume.
TEST(Autonomy, PauseWhileDockedKeepsThePush) {
  Rig r("tank", 1);
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kDocked; }, 300.0))
      << r.log;
  r.command().mutable_pause();
  r.step();
  ASSERT_TRUE(r.last.mission.paused());
  EXPECT_EQ(r.last.control.manoeuvre(), "paused, docked push");
  EXPECT_TRUE(r.seated_for(60.0)) << r.log;
  EXPECT_EQ(r.phase(), telemetry::PHASE_DOCK_PUSH);
  r.command().mutable_resume();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_DONE; }, 120.0)) << r.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
}

// Link-loss failsafe (docs/acoustic.md): the surface goes silent while the vehicle swims
// toward the panel: it stops and holds station, stays held when a link is back, and goes on
// only on the operator's resume.
TEST(Autonomy, LinkLossWhileApproachingStopsAndHoldsUntilResume) {
  Rig r("tank", 7, [](AutonomyConfig& c) { c.link_loss_s = 10; });
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until_approaching(200.0)) << r.log;
  r.surface = false;
  const double lost_s = r.sim.time_s();
  ASSERT_TRUE(r.run_until([&] { return !r.last.mission.failsafe().empty(); }, 15.0)) << r.log;
  EXPECT_NEAR(r.sim.time_s() - lost_s, 10.0, 0.25);
  const Phase p = r.phase();  // centring or the docking approach: free-swimming either way
  EXPECT_TRUE(p == telemetry::PHASE_CENTER || p == telemetry::PHASE_DOCK_APPROACH) << r.log;
  EXPECT_EQ(r.last.mission.failsafe(), "stop and hold station");
  EXPECT_TRUE(r.last.mission.paused());
  EXPECT_GE(r.last.mission.surface_silent_s(), 10.0);
  EXPECT_EQ(r.phase(), p);
  EXPECT_NE(r.log.find("link-loss failsafe: no surface message"), std::string::npos) << r.log;
  const Eigen::Vector3d here = r.sim.body().p_w;
  r.run_until([] { return false; }, 30.0);
  EXPECT_LT((r.sim.body().p_w - here).norm(), 0.3) << r.log;
  EXPECT_EQ(r.phase(), p);
  // A link is back: still held (the operator decides), and the vehicle says so.
  r.surface = true;
  r.run_until([] { return false; }, 5.0);
  EXPECT_TRUE(r.last.mission.paused());
  EXPECT_EQ(r.last.mission.failsafe(), "stop and hold station");
  EXPECT_NE(r.log.find("the surface is heard again"), std::string::npos) << r.log;
  r.command().mutable_resume();
  r.step();
  EXPECT_TRUE(r.last.mission.failsafe().empty());
  EXPECT_FALSE(r.last.mission.paused());
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kDocked; }, 300.0))
      << r.log;
}

// Docked when the surface goes silent: the vehicle keeps its docked push, seated throughout;
// after the resume it finishes the mission.
TEST(Autonomy, LinkLossWhileDockedStaysDockedAndPushing) {
  Rig r("tank", 1, [](AutonomyConfig& c) { c.link_loss_s = 10; });
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kDocked; }, 300.0))
      << r.log;
  r.surface = false;
  ASSERT_TRUE(r.run_until([&] { return !r.last.mission.failsafe().empty(); }, 15.0)) << r.log;
  EXPECT_EQ(r.last.mission.failsafe(), "stay docked and hold");
  EXPECT_EQ(r.phase(), telemetry::PHASE_DOCK_PUSH);
  EXPECT_EQ(r.last.control.manoeuvre(), "paused, docked push");
  EXPECT_TRUE(r.seated_for(60.0)) << r.log;
  EXPECT_EQ(r.phase(), telemetry::PHASE_DOCK_PUSH);  // no undock without the surface
  r.surface = true;
  r.command().mutable_resume();
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_DONE; }, 120.0)) << r.log;
  EXPECT_EQ(r.sim.collisions(), 0u);
}

// Docked and nobody comes back: after link_loss_escalate_s of holding the vehicle takes the
// mission's safe abort by itself (undocks, backs off, holds), without a collision.
TEST(Autonomy, LinkLossHoldWithNobodyThereEscalatesToTheSafeAbort) {
  Rig r("tank", 1, [](AutonomyConfig& c) {
    c.link_loss_s = 10;
    c.link_loss_escalate_s = 20;
  });
  r.command().mutable_start();
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kDocked; }, 300.0))
      << r.log;
  r.surface = false;
  const double lost_s = r.sim.time_s();
  ASSERT_TRUE(r.run_until([&] { return !r.last.mission.failsafe().empty(); }, 15.0)) << r.log;
  EXPECT_EQ(r.last.mission.failsafe(), "stay docked and hold");
  EXPECT_TRUE(r.seated_for(15.0)) << "held docked until the escalation\n" << r.log;
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_ABORT; }, 10.0)) << r.log;
  EXPECT_NEAR(r.sim.time_s() - lost_s, 30.0, 0.25);
  EXPECT_NE(r.log.find("after stay docked and hold for 20"), std::string::npos) << r.log;
  ASSERT_TRUE(r.run_until([&] { return r.a.manoeuvre().step() == docking::Step::kAborted; }, 120.0))
      << r.log;
  EXPECT_FALSE(r.sim.docked());
  EXPECT_EQ(r.sim.collisions(), 0u) << r.log;
}

// Silent from the start at sea (NAV_INIT waits for USBL fixes there): the mission does not
// begin blind (NAV_INIT -> ABORT), and a configuration error names the field.
TEST(Autonomy, LinkLossInNavInitAbortsAndTheLimitIsValidated) {
  Rig r("sea", 3, [](AutonomyConfig& c) { c.link_loss_s = 0.5; });
  r.surface = false;
  r.command().mutable_start();
  r.step();
  ASSERT_EQ(r.phase(), telemetry::PHASE_NAV_INIT);
  ASSERT_TRUE(r.run_until([&] { return r.phase() == telemetry::PHASE_ABORT; }, 5.0)) << r.log;
  EXPECT_NE(r.log.find("NAV_INIT -> ABORT: link-loss failsafe"), std::string::npos) << r.log;
  EXPECT_TRUE(r.last.mission.failsafe().empty());  // the abort is the end state, not a hold
  EXPECT_FALSE(r.last.mission.paused());
  try {
    Rig bad("tank", 3, [](AutonomyConfig& c) { c.link_loss_s = -1; });
    ADD_FAILURE() << "a negative link_loss_s was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("link_loss_s"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace triton::autonomy
