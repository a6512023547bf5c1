// Components of the foundation, driven directly: the executive's command
// rules and the gateway's command relay bookkeeping.
#include <gtest/gtest.h>

#include <unistd.h>

#include "triton/gateway/command_relay.hpp"
#include "triton/ledger_file.hpp"
#include "triton/mission/executive.hpp"
#include "triton/msg/command.hpp"

using namespace triton;

namespace {

cmd::Command make(const std::string& id, void (*set)(cmd::Command&),
                  const std::string& who = "op") {
  cmd::Command c;
  c.set_command_id(id);
  c.set_issuer(who);
  set(c);
  return c;
}
void start(cmd::Command& c) {
  c.mutable_start();
}
void abort_(cmd::Command& c) {
  c.mutable_abort();
}
void pause(cmd::Command& c) {
  c.mutable_pause();
}
void resume(cmd::Command& c) {
  c.mutable_resume();
}
void step(cmd::Command& c) {
  c.mutable_step();
}
void step_on(cmd::Command& c) {
  c.mutable_set_step_mode()->set_enabled(true);
}
void none(cmd::Command&) {}

}  // namespace

TEST(Executive, StartInIdleThenRejectedWhileRunning) {
  mission::Executive e({});
  EXPECT_EQ(e.update(0).phase(), telemetry::PHASE_IDLE);
  auto a = e.handle(make("1", start), 1.0);
  EXPECT_EQ(a.result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(a.command_id(), "1");
  EXPECT_EQ(e.phase(), telemetry::PHASE_RUNNING);
  auto b = e.handle(make("2", start), 2.0);
  EXPECT_EQ(b.result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_NE(b.reason().find("RUNNING"), std::string::npos) << b.reason();
  const auto s = e.update(4.0);
  EXPECT_DOUBLE_EQ(s.time_in_phase_s(), 3.0);
  EXPECT_DOUBLE_EQ(s.mission_time_s(), 3.0);
}

TEST(Executive, DuplicateCommandIsAnsweredNotExecutedAgain) {
  mission::Executive e({});
  e.handle(make("1", start), 0);
  e.handle(make("2", abort_), 1);
  EXPECT_EQ(e.phase(), telemetry::PHASE_ABORT);
  auto again = e.handle(make("1", start), 2);  // a retry of the first start
  EXPECT_TRUE(again.duplicate());
  EXPECT_EQ(again.result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(e.phase(), telemetry::PHASE_ABORT);
  EXPECT_EQ(e.executed(), 2u);
  // The same id from another issuer is another command.
  EXPECT_EQ(e.handle(make("1", start, "other"), 3).result(), cmd::RESULT_ACCEPTED);
}

TEST(Executive, AbortOnlyWhenSomethingRuns) {
  mission::Executive e({});
  EXPECT_EQ(e.handle(make("1", abort_), 0).result(), cmd::RESULT_TEMPORARILY_REJECTED);
  e.handle(make("2", start), 0);
  EXPECT_EQ(e.handle(make("3", abort_), 1).result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(e.handle(make("4", abort_), 2).result(), cmd::RESULT_TEMPORARILY_REJECTED);
}

TEST(Executive, PauseResumeAndStepMode) {
  mission::Executive e({});
  EXPECT_EQ(e.handle(make("p0", pause), 0).result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_EQ(e.handle(make("s0", step_on), 0).result(), cmd::RESULT_DONE);
  EXPECT_EQ(e.handle(make("st0", step), 0).result(), cmd::RESULT_TEMPORARILY_REJECTED);
  e.handle(make("go", start), 1);
  EXPECT_TRUE(e.update(1).waiting_for_step());
  EXPECT_EQ(e.handle(make("st1", step), 2).result(), cmd::RESULT_DONE);
  EXPECT_FALSE(e.update(2).waiting_for_step());
  EXPECT_EQ(e.handle(make("st2", step), 3).result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_EQ(e.handle(make("p1", pause), 3).result(), cmd::RESULT_DONE);
  EXPECT_TRUE(e.update(3).paused());
  EXPECT_EQ(e.handle(make("p2", pause), 3).result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_EQ(e.handle(make("r1", resume), 4).result(), cmd::RESULT_DONE);
  EXPECT_EQ(e.handle(make("r2", resume), 4).result(), cmd::RESULT_TEMPORARILY_REJECTED);
}

TEST(Executive, BadParametersAreDeniedAndUnknownActionsUnsupported) {
  mission::Executive e({});
  cmd::Command h = make("h", none);
  h.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(1.0);
  h.mutable_set_panel_heading_prior()->set_sigma_rad(0.0);
  EXPECT_EQ(e.handle(h, 0).result(), cmd::RESULT_DENIED);
  h.set_command_id("h2");
  h.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
  EXPECT_EQ(e.handle(h, 0).result(), cmd::RESULT_DONE);
  EXPECT_EQ(e.handle(make("u", none), 0).result(), cmd::RESULT_UNSUPPORTED);
  EXPECT_THROW(mission::Executive({16, ""}), std::invalid_argument);
}

TEST(CommandRelay, RoutesAcksBackWithRoundTripAndForgetsFinalOnes) {
  gateway::CommandRelay r({10.0, 4});
  auto c = make("1", start);
  EXPECT_FALSE(r.admit("client-a", c, 0.0).has_value());
  r.forwarded("client-a", c, 0.0);
  EXPECT_EQ(r.pending(), 1u);
  cmd::Ack prog;
  prog.set_issuer("op");
  prog.set_command_id("1");
  prog.set_result(cmd::RESULT_IN_PROGRESS);
  auto p = r.on_ack(prog, 0.25);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->client, "client-a");
  EXPECT_DOUBLE_EQ(p->ack.round_trip_s(), 0.25);
  prog.set_result(cmd::RESULT_DONE);
  EXPECT_TRUE(r.on_ack(prog, 0.5).has_value());
  EXPECT_EQ(r.pending(), 0u);
  EXPECT_FALSE(r.on_ack(prog, 0.6).has_value());  // nobody waits any more
  EXPECT_EQ(r.delivered(), 1u);
}

TEST(CommandRelay, UnansweredCommandsAreUnknownAfterTheTimeout) {
  gateway::CommandRelay r({2.0, 4});
  auto c = make("1", start);
  r.forwarded("a", c, 0.0);
  EXPECT_TRUE(r.expire(1.9).empty());
  auto failed = r.expire(2.1);
  ASSERT_EQ(failed.size(), 1u);
  // It may have run and its ack been lost: not FAILED but UNKNOWN.
  EXPECT_EQ(failed[0].ack.result(), cmd::RESULT_UNKNOWN);
  EXPECT_NE(failed[0].ack.reason().find("may or may not have run"), std::string::npos);
  EXPECT_EQ(failed[0].client, "a");
  EXPECT_EQ(r.pending(), 0u);
  EXPECT_EQ(r.failed(), 1u);
}

// Exactly once across links and resends: a command answered (on the tether, over the acoustic
// link, or UNKNOWN at the timeout) is answered again from memory, marked duplicate; the memory
// follows a later result and is bounded in time and count.
TEST(CommandRelay, AnsweredCommandsAreRepeatedFromMemoryNotSentAgain) {
  gateway::CommandRelayConfig cfg;
  cfg.command_timeout_s = 2;
  cfg.answered_memory_s = 60;
  cfg.answered_max = 2;
  gateway::CommandRelay r(cfg);
  auto c1 = make("1", start);
  EXPECT_FALSE(r.repeat("a", c1).has_value());
  r.forwarded("a", c1, 0.0);
  EXPECT_TRUE(r.in_flight(c1));
  cmd::Ack ack = msg::ack_for(c1, cmd::RESULT_ACCEPTED, "", 0.1, "vehicle");
  ASSERT_TRUE(r.on_ack(ack, 0.1).has_value());
  EXPECT_FALSE(r.in_flight(c1));
  auto again = r.repeat("b", c1);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->client, "b");
  EXPECT_EQ(again->ack.result(), cmd::RESULT_ACCEPTED);
  EXPECT_TRUE(again->ack.duplicate());
  // The later DONE (on tlm.ack only: nobody waits) is what a resend now gets.
  ack.set_result(cmd::RESULT_DONE);
  EXPECT_FALSE(r.on_ack(ack, 5.0).has_value());
  EXPECT_EQ(r.repeat("b", c1)->ack.result(), cmd::RESULT_DONE);
  // UNKNOWN at the timeout is remembered too: a resend does not run it a second time.
  auto c2 = make("2", start);
  r.forwarded("a", c2, 10.0);
  ASSERT_EQ(r.expire(12.5).size(), 1u);
  EXPECT_EQ(r.repeat("a", c2)->ack.result(), cmd::RESULT_UNKNOWN);
  // Answers given on another path (the acoustic link's).
  auto c3 = make("3", start);
  r.remember(msg::ack_for(c3, cmd::RESULT_DONE, "", 13, "acoustic"), 13.0);
  EXPECT_TRUE(r.repeat("a", c3).has_value());
  EXPECT_EQ(r.answered(), 2u);  // at most answered_max: the oldest (c1) forgotten
  EXPECT_FALSE(r.repeat("a", c1).has_value());
  r.expire(13.0 + 61);
  EXPECT_EQ(r.answered(), 0u);  // and not beyond answered_memory_s
  cfg.answered_memory_s = -1;
  EXPECT_THROW(gateway::CommandRelay{cfg}, std::invalid_argument);
}

// A gateway restart: the answers that entered the memory go to the node's file (a real
// LedgerFile), and a fresh relay restored from it answers the resends, duplicate, for
// answered_memory_s from the restart.
TEST(CommandRelay, AnswersKeptInAFileAnswerResendsAfterARestart) {
  gateway::CommandRelayConfig cfg;
  cfg.command_timeout_s = 2;
  cfg.answered_memory_s = 60;
  std::string dir = ::testing::TempDir() + "/triton-answered-XXXXXX";
  ASSERT_NE(::mkdtemp(dir.data()), nullptr);
  const std::string path = dir + "/answered";
  auto c1 = make("1", start);
  auto c2 = make("2", start);
  auto c3 = make("3", start);
  {
    gateway::CommandRelay r(cfg);
    LedgerFile file(path, 4096);
    r.forwarded("a", c1, 0.0);
    cmd::Ack ack = msg::ack_for(c1, cmd::RESULT_ACCEPTED, "", 0.1, "vehicle");
    ASSERT_TRUE(r.on_ack(ack, 0.1).has_value());
    ack.set_result(cmd::RESULT_DONE);
    EXPECT_FALSE(r.on_ack(ack, 3.0).has_value());
    r.forwarded("a", c2, 1.0);
    ASSERT_EQ(r.expire(3.5).size(), 1u);
    r.remember(msg::ack_for(c3, cmd::RESULT_DONE, "", 4, "acoustic"), 4.0);
    const auto rec = r.take_recorded();
    ASSERT_EQ(rec.size(), 4u);
    EXPECT_EQ(rec[0].result(), cmd::RESULT_ACCEPTED);
    EXPECT_EQ(rec[1].result(), cmd::RESULT_DONE);
    EXPECT_EQ(rec[2].result(), cmd::RESULT_UNKNOWN);
    EXPECT_EQ(rec[3].command_id(), "3");
    EXPECT_TRUE(r.take_recorded().empty());
    for (const auto& a : rec)
      ASSERT_TRUE(file.append(a));
  }
  LedgerFile file(path, 4096);
  gateway::CommandRelay r(cfg);
  r.restore(file.loaded(), 1000.0);
  EXPECT_TRUE(r.take_recorded().empty());
  EXPECT_EQ(r.answered(), 3u);
  const auto a1 = r.repeat("b", c1);
  ASSERT_TRUE(a1.has_value());
  EXPECT_EQ(a1->ack.result(), cmd::RESULT_DONE);  // the later result replaced the first
  EXPECT_TRUE(a1->ack.duplicate());
  EXPECT_EQ(r.repeat("b", c2)->ack.result(), cmd::RESULT_UNKNOWN);
  EXPECT_EQ(r.repeat("b", c3)->ack.result(), cmd::RESULT_DONE);
  r.expire(1000.0 + 59);
  EXPECT_EQ(r.answered(), 3u);
  r.expire(1000.0 + 61);
  EXPECT_EQ(r.answered(), 0u);
}

TEST(CommandRelay, BoundedInFlight) {
  gateway::CommandRelay r({2.0, 1});
  r.forwarded("a", make("1", start), 0.0);
  auto rej = r.admit("a", make("2", start), 0.0);
  ASSERT_TRUE(rej.has_value());
  EXPECT_EQ(rej->ack.result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_FALSE(r.admit("a", make("1", start), 0.0).has_value());  // a resend is fine
  EXPECT_THROW(gateway::CommandRelay({0.0, 1}), std::invalid_argument);
}
