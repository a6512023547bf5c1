// The executive in driven mode (phases_driven: the autonomy pipeline owns the phase logic):
// start enters NAV_INIT, advance() changes phase, step mode waits in each advanced phase,
// the heading prior is kept for the filter. The default (placeholder RUNNING) rules are
// tested in tests/shared/test_components.cpp.
#include <gtest/gtest.h>

#include "triton/mission/executive.hpp"

namespace triton::mission {
namespace {

cmd::Command cmd_with(const std::string& id) {
  cmd::Command c;
  c.set_command_id(id);
  c.set_issuer("op");
  return c;
}

TEST(ExecutiveDriven, StartEntersNavInitAndAdvanceMovesOn) {
  ExecutiveConfig cfg;
  cfg.phases_driven = true;
  Executive e(cfg);
  auto s = cmd_with("1");
  s.mutable_start();
  EXPECT_EQ(e.handle(s, 0.0).result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(e.phase(), telemetry::PHASE_NAV_INIT);
  e.advance(telemetry::PHASE_APPROACH, 1.0, "filter initialised");
  e.set_phase_attempt(2);
  const auto st = e.update(3.0);
  EXPECT_EQ(st.phase(), telemetry::PHASE_APPROACH);
  EXPECT_DOUBLE_EQ(st.time_in_phase_s(), 2.0);
  EXPECT_EQ(st.phase_attempt(), 2u);
  EXPECT_NE(st.last_event().find("filter initialised"), std::string::npos);
  // Start again while active: rejected; the duplicate is not executed again.
  EXPECT_EQ(e.handle(s, 4.0).duplicate(), true);
  auto s2 = cmd_with("2");
  s2.mutable_start();
  EXPECT_EQ(e.handle(s2, 4.0).result(), cmd::RESULT_TEMPORARILY_REJECTED);
}

TEST(ExecutiveDriven, StepModeWaitsInEachAdvancedPhase) {
  ExecutiveConfig cfg;
  cfg.phases_driven = true;
  Executive e(cfg);
  auto m = cmd_with("m");
  m.mutable_set_step_mode()->set_enabled(true);
  e.handle(m, 0);
  auto s = cmd_with("s");
  s.mutable_start();
  e.handle(s, 0);
  EXPECT_TRUE(e.waiting_for_step());
  auto st = cmd_with("st1");
  st.mutable_step();
  EXPECT_EQ(e.handle(st, 1).result(), cmd::RESULT_DONE);
  EXPECT_FALSE(e.waiting_for_step());
  e.advance(telemetry::PHASE_CENTER, 2, "approach waypoint reached");
  EXPECT_TRUE(e.waiting_for_step());
  e.advance(telemetry::PHASE_ABORT, 3, "abort");
  EXPECT_FALSE(e.waiting_for_step());  // abort never waits
}

TEST(ExecutiveDriven, HeadingPriorKeptWithSigma) {
  Executive e(ExecutiveConfig{});
  auto p = cmd_with("p");
  p.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(2.0);
  p.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
  EXPECT_EQ(e.handle(p, 0).result(), cmd::RESULT_DONE);
  EXPECT_TRUE(e.has_heading_prior());
  EXPECT_DOUBLE_EQ(e.heading_prior_rad(), 2.0);
  EXPECT_DOUBLE_EQ(e.heading_prior_sigma_rad(), 0.1);
  EXPECT_EQ(e.heading_prior_count(), 1u);
  e.handle(p, 1);  // duplicate: not applied again
  EXPECT_EQ(e.heading_prior_count(), 1u);
}

}  // namespace
TEST(ExecutiveDriven, OwnersHoldIsReleasedByResumeAndOwnersAbortEndsTheMission) {
  ExecutiveConfig cfg;
  cfg.phases_driven = true;
  Executive e(cfg);
  EXPECT_FALSE(e.hold(0, "idle"));  // nothing running: nothing to hold
  EXPECT_FALSE(e.abort(0, "idle"));
  auto s = cmd_with("s");
  s.mutable_start();
  e.handle(s, 0);
  e.advance(telemetry::PHASE_DOCK_PUSH, 1, "pushing");
  EXPECT_TRUE(e.hold(2, "link-loss failsafe: stay docked and hold"));
  EXPECT_FALSE(e.hold(2, "again"));  // already held
  auto st = e.update(3);
  EXPECT_TRUE(st.paused());
  EXPECT_EQ(st.phase(), telemetry::PHASE_DOCK_PUSH);
  EXPECT_NE(st.last_event().find("link-loss failsafe"), std::string::npos);
  auto r = cmd_with("r");
  r.mutable_resume();
  const auto ack = e.handle(r, 4);
  EXPECT_EQ(ack.result(), cmd::RESULT_DONE);
  EXPECT_EQ(ack.command_id(), "r");
  EXPECT_EQ(ack.issuer(), "op");
  EXPECT_FALSE(e.paused());
  EXPECT_TRUE(e.hold(5, "held again"));
  EXPECT_TRUE(e.abort(6, "link-loss failsafe: abort"));
  EXPECT_EQ(e.phase(), telemetry::PHASE_ABORT);
  EXPECT_FALSE(e.paused());  // an abort is never left paused
  EXPECT_FALSE(e.active());
}

}  // namespace triton::mission
