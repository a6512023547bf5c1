// Command authority at the gateway (component): one operator in control, the
// others watch; denials carry a reason; control lapses; ping and abort are free.
#include <gtest/gtest.h>

#include "triton/gateway/authority.hpp"

using namespace triton;
using gateway::Authority;

namespace {

cmd::Command make(const std::string& issuer, std::uint32_t seq) {
  cmd::Command c;
  c.set_issuer(issuer);
  c.set_sequence(seq);
  c.set_command_id(issuer + "-" + std::to_string(seq));
  return c;
}
cmd::Command request(const std::string& who, std::uint32_t seq) {
  auto c = make(who, seq);
  c.mutable_request_control();
  return c;
}
cmd::Command release(const std::string& who, std::uint32_t seq) {
  auto c = make(who, seq);
  c.mutable_release_control();
  return c;
}
cmd::Command start(const std::string& who, std::uint32_t seq) {
  auto c = make(who, seq);
  c.mutable_start();
  return c;
}

}  // namespace

TEST(Authority, OneOperatorInControlOthersDeniedWithReason) {
  Authority a({false, 0});
  // Nobody in control and not required: commands pass.
  EXPECT_FALSE(a.check("bob", start("bob", 1), 0).has_value());
  auto r = a.check("alice", request("alice", 1), 1);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), cmd::RESULT_DONE);
  EXPECT_EQ(r->command_id(), "alice-1");
  EXPECT_EQ(a.holder(), "alice");
  EXPECT_EQ(a.state().holder(), "alice");
  EXPECT_DOUBLE_EQ(a.state().since_s(), 1);
  // Alice's commands are forwarded, Bob's denied with a reason naming the holder.
  EXPECT_FALSE(a.check("alice", start("alice", 2), 2).has_value());
  r = a.check("bob", start("bob", 2), 2);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), cmd::RESULT_DENIED);
  EXPECT_NE(r->reason().find("held by 'alice'"), std::string::npos) << r->reason();
  // Bob cannot take over nor release Alice's control; he can still ping.
  r = a.check("bob", request("bob", 3), 3);
  EXPECT_EQ(r->result(), cmd::RESULT_DENIED);
  EXPECT_NE(r->reason().find("alice"), std::string::npos);
  EXPECT_EQ(a.check("bob", release("bob", 4), 4)->result(), cmd::RESULT_DENIED);
  auto ping = make("bob", 5);
  ping.mutable_ping();
  EXPECT_FALSE(a.check("bob", ping, 5).has_value());
  EXPECT_EQ(a.denied(), 3U);
  // Re-requesting is harmless; release hands it back, then Bob can take it.
  EXPECT_EQ(a.check("alice", request("alice", 3), 6)->result(), cmd::RESULT_DONE);
  EXPECT_EQ(a.check("alice", release("alice", 4), 7)->result(), cmd::RESULT_DONE);
  EXPECT_EQ(a.holder(), "");
  EXPECT_EQ(a.check("bob", request("bob", 6), 8)->result(), cmd::RESULT_DONE);
  EXPECT_EQ(a.check("alice", start("alice", 5), 9)->result(), cmd::RESULT_DENIED);
  EXPECT_EQ(a.changes(), 3U);
}

TEST(Authority, RequiredControlDeniesEveryoneUntilSomeoneTakesIt) {
  Authority a({true, 0});
  auto r = a.check("bob", start("bob", 1), 0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->result(), cmd::RESULT_DENIED);
  EXPECT_NE(r->reason().find("request control first"), std::string::npos);
  EXPECT_EQ(a.check("bob", release("bob", 2), 0)->result(), cmd::RESULT_DENIED);
  EXPECT_EQ(a.check("bob", request("bob", 3), 0)->result(), cmd::RESULT_DONE);
  EXPECT_FALSE(a.check("bob", start("bob", 4), 0).has_value());
  EXPECT_TRUE(a.state().required());
}

TEST(Authority, ControlLapsesAfterSilenceOfTheHolder) {
  Authority a({false, 10});
  ASSERT_EQ(a.check("alice", request("alice", 1), 0)->result(), cmd::RESULT_DONE);
  EXPECT_FALSE(a.update(9.9));
  auto ping = make("alice", 2);
  ping.mutable_ping();
  EXPECT_FALSE(a.check("alice", ping, 9.9).has_value());  // a ping keeps it
  EXPECT_FALSE(a.update(19.8));
  EXPECT_EQ(a.holder(), "alice");
  EXPECT_TRUE(a.update(20.0));
  EXPECT_EQ(a.holder(), "");
  // Bob's command at a time after the lapse passes (check() lapses first).
  Authority b({false, 10});
  ASSERT_EQ(b.check("alice", request("alice", 1), 0)->result(), cmd::RESULT_DONE);
  EXPECT_FALSE(b.check("bob", start("bob", 1), 10.5).has_value());
  EXPECT_THROW(Authority({false, -1}), std::invalid_argument);
}

// The gateway runs authority on its monotonic clock (a step of the wall clock neither lapses
// control nor holds it); what it publishes is on the wall clock of the other stamps.
TEST(Authority, SinceIsPublishedOnTheStampsClock) {
  Authority a({true, 300});
  ASSERT_EQ(a.check("alice", request("alice", 1), 42.0)->result(), cmd::RESULT_DONE);
  const double wall_minus_mono = 1.8e9;
  const auto st = a.state(wall_minus_mono);
  EXPECT_EQ(st.holder(), "alice");
  EXPECT_DOUBLE_EQ(st.since_s(), 42.0 + wall_minus_mono);
  EXPECT_DOUBLE_EQ(a.state().since_s(), 42.0);
  EXPECT_FALSE(a.update(42.0 + 299));  // monotonic: the lapse counts only real silence
  EXPECT_TRUE(a.update(42.0 + 301));
  EXPECT_DOUBLE_EQ(a.state(wall_minus_mono).since_s(), 0.0);  // free: no since
}

// A watcher used to be denied an abort ("'bob' is watching"): a supervisor who sees the
// vehicle head for the structure could not stop it while another console held control.
TEST(Authority, AnyStationMayAbortAtAnyTimeAndIsNamed) {
  for (const bool required : {false, true}) {
    SCOPED_TRACE(required);
    Authority a({required, 0});
    auto abort = make("bob", 1);
    abort.mutable_abort();
    // Nobody in control (required or not): forwarded, an emergency abort by bob.
    EXPECT_FALSE(a.check("bob", abort, 0).has_value());
    EXPECT_EQ(a.emergency_aborts(), 1U);
    EXPECT_EQ(a.last_abort_by(), "bob");
    ASSERT_EQ(a.check("alice", request("alice", 1), 1)->result(), cmd::RESULT_DONE);
    // Alice in control: bob's abort is forwarded and named, his start is still denied.
    abort.set_command_id("bob-2");
    EXPECT_FALSE(a.check("bob", abort, 2).has_value());
    EXPECT_EQ(a.emergency_aborts(), 2U);
    EXPECT_EQ(a.check("bob", start("bob", 3), 3)->result(), cmd::RESULT_DENIED);
    // The holder's own abort is an ordinary command.
    auto own = make("alice", 2);
    own.mutable_abort();
    EXPECT_FALSE(a.check("alice", own, 4).has_value());
    EXPECT_EQ(a.emergency_aborts(), 2U);
    EXPECT_EQ(a.holder(), "alice");  // an abort does not take control
  }
}
