// gateway::LinkRouter driven directly: which link is up, where a command goes (failover to
// the acoustic link when the tether is down), the tether ping's round trip, the acoustic
// keep-alive and the LinkStatus the clients get.
#include <gtest/gtest.h>

#include <stdexcept>

#include "triton/gateway/link_router.hpp"
#include "triton/msg/command.hpp"

using triton::gateway::LinkFigures;
using triton::gateway::LinkRouter;
using triton::gateway::LinkRouterConfig;
using triton::gateway::Links;

namespace {

Links tether_only(bool heard, bool connected) {
  Links l;
  l.vehicle_heard = heard;
  l.vehicle_command_connected = connected;
  return l;
}

Links with_acoustic(bool tether, bool modem, std::optional<double> heard_s = {}) {
  Links l = tether_only(tether, tether);
  l.acoustic = true;
  l.modem_connected = modem;
  l.acoustic_heard_pace_s = heard_s;
  return l;
}

}  // namespace

TEST(LinkRouter, TheTetherNeedsHeartbeatsAndTheCommandSocket) {
  EXPECT_TRUE(LinkRouter::tether_up(tether_only(true, true)));
  // After a vehicle restart its telemetry can be back before its command socket.
  EXPECT_FALSE(LinkRouter::tether_up(tether_only(true, false)));
  EXPECT_FALSE(LinkRouter::tether_up(tether_only(false, true)));
}

TEST(LinkRouter, AnAdmittedCommandTakesTheTetherThenTheModemThenNothing) {
  const LinkRouter r({30, 20});
  using Route = LinkRouter::Route;
  EXPECT_EQ(r.route(with_acoustic(true, true)), Route::kTether);
  EXPECT_EQ(r.route(with_acoustic(true, false)), Route::kTether);
  EXPECT_EQ(r.route(with_acoustic(false, true)), Route::kAcoustic);  // failover
  EXPECT_EQ(r.route(with_acoustic(false, false)), Route::kUnreachable);
  EXPECT_EQ(r.route(tether_only(false, false)), Route::kUnreachable);
  EXPECT_EQ(LinkRouter::unreachable_reason(with_acoustic(false, false)),
            "vehicle not reachable on the tether nor the acoustic modem");
  EXPECT_EQ(LinkRouter::unreachable_reason(tether_only(false, false)),
            "vehicle not reachable on the tether");
}

TEST(LinkRouter, ACommandStaysOnTheLinkThatCarriesIt) {
  const LinkRouter r({30, 20});
  using Intake = LinkRouter::Intake;
  // A resend of a command the acoustic link carries stays there, tether up or not.
  EXPECT_EQ(r.intake(with_acoustic(true, true), true, false), Intake::kAcoustic);
  EXPECT_EQ(r.intake(with_acoustic(false, false), true, true), Intake::kAcoustic);
  // One in flight on a tether that went down waits for it: never sent twice.
  EXPECT_EQ(r.intake(with_acoustic(false, true), false, true), Intake::kHold);
  EXPECT_EQ(r.intake(tether_only(false, false), false, true), Intake::kHold);
  // In flight with the tether up (a resend) or new: the relay decides.
  EXPECT_EQ(r.intake(with_acoustic(true, true), false, true), Intake::kAdmit);
  EXPECT_EQ(r.intake(with_acoustic(false, true), false, false), Intake::kAdmit);
  // No acoustic link: "carried" cannot be true of it.
  EXPECT_EQ(r.intake(tether_only(true, true), true, false), Intake::kAdmit);
}

TEST(LinkRouter, TheAcousticLinkIsUpWhileHeardWithinTheLostTime) {
  const LinkRouter r({30, 20});
  EXPECT_FALSE(r.acoustic_up(with_acoustic(false, true), 100));  // never heard
  EXPECT_TRUE(r.acoustic_up(with_acoustic(false, true, 80.0), 100));
  EXPECT_TRUE(r.acoustic_up(with_acoustic(false, true, 80.0), 109.9));
  EXPECT_FALSE(r.acoustic_up(with_acoustic(false, true, 80.0), 110.0));
  EXPECT_FALSE(r.acoustic_up(with_acoustic(false, false, 99.0), 100));  // modem gone
  EXPECT_FALSE(r.acoustic_up(tether_only(true, true), 100));
}

TEST(LinkRouter, ThePingsRoundTripIsTheLastAnsweredOnes) {
  LinkRouter r({30, 20});
  const auto a = r.make_ping("link-", 1000.0);
  EXPECT_EQ(a.command_id(), "link-1");
  EXPECT_EQ(a.sequence(), 1u);
  EXPECT_EQ(a.issuer(), triton::msg::kLinkPingIssuer);
  EXPECT_DOUBLE_EQ(a.issued_s(), 1000.0);
  EXPECT_TRUE(a.has_ping());
  EXPECT_EQ(r.ping_round_trip_s(), -1);
  r.ping_sent(a.command_id(), 10.0);
  triton::cmd::Ack ack;
  ack.set_issuer(std::string(triton::msg::kLinkPingIssuer));
  ack.set_command_id("link-1");
  EXPECT_TRUE(r.on_ack(ack, 10.25));
  EXPECT_DOUBLE_EQ(r.ping_round_trip_s(), 0.25);
  // A keep-alive shares the counter; its answer is the gateway's, but sets no round trip.
  const auto k = r.make_ping("keepalive-", 1001.0);
  EXPECT_EQ(k.command_id(), "keepalive-2");
  ack.set_command_id(k.command_id());
  EXPECT_TRUE(r.on_ack(ack, 30.0));
  EXPECT_DOUBLE_EQ(r.ping_round_trip_s(), 0.25);
  // A client's ack is not the router's.
  ack.set_issuer("op1");
  ack.set_command_id("link-1");
  EXPECT_FALSE(r.on_ack(ack, 11.0));
  EXPECT_DOUBLE_EQ(r.ping_round_trip_s(), 0.25);
}

TEST(LinkRouter, TheKeepAliveIsDueOnAQuietAcousticLinkOnly) {
  LinkRouter r({30, 20});
  r.acoustic_command(100.0);
  EXPECT_FALSE(r.keepalive_due(with_acoustic(false, true), 119.9));
  EXPECT_TRUE(r.keepalive_due(with_acoustic(false, true), 120.0));
  EXPECT_FALSE(r.keepalive_due(with_acoustic(true, true), 200.0));    // the tether is up
  EXPECT_FALSE(r.keepalive_due(with_acoustic(false, false), 200.0));  // no modem
  r.acoustic_command(150.0);
  EXPECT_FALSE(r.keepalive_due(with_acoustic(false, true), 160.0));
  const LinkRouter off({30, 0});
  EXPECT_FALSE(off.keepalive_due(with_acoustic(false, true), 1e6));
}

TEST(LinkRouter, TheStatusSaysBothLinks) {
  LinkRouter r({30, 20});
  const LinkFigures tether{1700000000.5, 0.04, 2, 10, 1};
  const LinkFigures acoustic{1700000000.0, 4.5, 3, 7, 2};
  auto ls = r.status(with_acoustic(true, true, 95.0), 100.0, tether, acoustic, 4);
  ASSERT_EQ(ls.links_size(), 2);
  EXPECT_EQ(ls.links(0).name(), "tether");
  EXPECT_TRUE(ls.links(0).up());
  EXPECT_DOUBLE_EQ(ls.links(0).last_heard_s(), 1700000000.5);
  EXPECT_DOUBLE_EQ(ls.links(0).latency_s(), 0.04);  // no ping answered: the relay's
  EXPECT_EQ(ls.links(0).queue_depth(), 2u);
  EXPECT_EQ(ls.links(0).delivered(), 10u);
  EXPECT_EQ(ls.links(0).failed(), 1u);
  EXPECT_EQ(ls.links(1).name(), "acoustic");
  EXPECT_TRUE(ls.links(1).up());
  EXPECT_DOUBLE_EQ(ls.links(1).latency_s(), 4.5);
  EXPECT_EQ(ls.links(1).queue_depth(), 3u);
  EXPECT_EQ(ls.clients(), 4u);
  // An answered ping replaces the relay's round trip; 40 s unheard takes the acoustic link down.
  const auto p = r.make_ping("link-", 0);
  r.ping_sent(p.command_id(), 100.0);
  triton::cmd::Ack ack;
  ack.set_issuer(std::string(triton::msg::kLinkPingIssuer));
  ack.set_command_id(p.command_id());
  r.on_ack(ack, 100.01);
  ls = r.status(with_acoustic(false, true, 95.0), 135.0, tether, acoustic, 0);
  EXPECT_FALSE(ls.links(0).up());
  EXPECT_NEAR(ls.links(0).latency_s(), 0.01, 1e-9);
  EXPECT_FALSE(ls.links(1).up());
  // No acoustic link: the tether alone.
  EXPECT_EQ(r.status(tether_only(true, true), 0, tether, std::nullopt, 0).links_size(), 1);
}

TEST(LinkRouter, ConfigIsValidated) {
  EXPECT_THROW(LinkRouter(LinkRouterConfig{0, 20}), std::invalid_argument);
  EXPECT_THROW(LinkRouter(LinkRouterConfig{30, -1}), std::invalid_argument);
  try {
    LinkRouter bad(LinkRouterConfig{-2, 20});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("acoustic_lost_s"), std::string::npos) << e.what();
  }
}
