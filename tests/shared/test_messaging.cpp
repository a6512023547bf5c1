// The messaging layer over real ZeroMQ sockets on loopback / inproc.
#include <gtest/gtest.h>

#include <cerrno>
#include <thread>

#include "triton/clock.hpp"
#include "triton/command_ledger.hpp"
#include "triton/liveness.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/loop.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/process.hpp"

using namespace triton;
using namespace std::chrono_literals;

namespace {

std::string tcp() {
  return "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
}

// PUB/SUB joins asynchronously: publish a probe until the subscriber sees one.
template <class T>
void await_join(msg::Publisher& pub, msg::Subscriber& sub, const msg::Topic<T>& topic, int* seen) {
  for (int i = 0; i < 500 && *seen == 0; ++i) {
    pub.publish(topic, T{});
    sub.poll(10ms);
  }
  ASSERT_GT(*seen, 0) << "subscriber never joined";
}

}  // namespace

TEST(PubSub, TypedMessagesArriveOnTheirExactTopicOnly) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::Publisher pub(ctx, ep);
  msg::Subscriber sub(ctx);
  int nav = 0, health = 0;
  double last_x = 0;
  sub.on(msg::topics::kNavState, [&](const telemetry::NavState& m) {
    ++nav;
    last_x = m.p_w_b_m().x();
  });
  sub.on(msg::topics::kNavHealth, [&](const telemetry::NavHealth&) { ++health; });
  sub.connect(ep);
  await_join(pub, sub, msg::topics::kNavState, &nav);
  nav = 0;
  health = 0;
  telemetry::NavState s;
  s.mutable_p_w_b_m()->set_x(3.5);
  pub.publish(msg::topics::kNavState, s);
  pub.publish(msg::topics::kNavHealth, telemetry::NavHealth{});
  for (int i = 0; i < 100 && (nav < 1 || health < 1); ++i)
    sub.poll(10ms);
  EXPECT_EQ(nav, 1);  // "tlm.nav" must not also receive "tlm.nav_health"
  EXPECT_EQ(health, 1);
  EXPECT_DOUBLE_EQ(last_x, 3.5);
}

TEST(PubSub, MalformedPayloadsAndFramesAreCountedNotDelivered) {
  zmq::context_t ctx;
  const auto ep = tcp();
  zmq::socket_t raw(ctx, zmq::socket_type::pub);
  raw.bind(ep);
  msg::Subscriber sub(ctx);
  int good = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { ++good; });
  sub.connect(ep);
  const std::string topic(msg::topics::kHeartbeat.name);
  for (int i = 0; i < 500 && good == 0; ++i) {  // join
    raw.send(zmq::buffer(topic), zmq::send_flags::sndmore);
    raw.send(zmq::buffer(telemetry::Heartbeat{}.SerializeAsString()));
    sub.poll(10ms);
  }
  ASSERT_GT(good, 0);
  const auto before = sub.malformed();
  good = 0;
  raw.send(zmq::buffer(topic), zmq::send_flags::sndmore);
  raw.send(zmq::str_buffer("\xff\xff\xff garbage"));
  raw.send(zmq::buffer(topic));  // single frame
  raw.send(zmq::buffer(topic), zmq::send_flags::sndmore);
  raw.send(zmq::str_buffer("a"), zmq::send_flags::sndmore);
  raw.send(zmq::str_buffer("b"));  // three frames
  for (int i = 0; i < 50 && sub.malformed() < before + 3; ++i)
    sub.poll(10ms);
  EXPECT_EQ(sub.malformed(), before + 3);
  EXPECT_EQ(good, 0);
}

TEST(PubSub, HeaderSequenceCountsPerTopic) {
  zmq::context_t ctx;
  msg::Publisher pub(ctx, "inproc://seq");
  pub.set_source("me");
  EXPECT_EQ(pub.header("a", 1.0).seq(), 1u);
  EXPECT_EQ(pub.header("a", 2.0).seq(), 2u);
  const auto h = pub.header("b", 3.0, "W");
  EXPECT_EQ(h.seq(), 1u);
  EXPECT_EQ(h.source(), "me");
  EXPECT_EQ(h.frame_id(), "W");
  EXPECT_DOUBLE_EQ(h.stamp_s(), 3.0);
}

TEST(PubSub, ClosingAPublisherFlushesWhatItAccepted) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::Subscriber sub(ctx, 100000);
  int n = 0;
  sub.on(msg::topics::kAck, [&](const cmd::Ack&) { ++n; });
  sub.connect(ep);
  {
    msg::Publisher pub(ctx, ep);
    await_join(pub, sub, msg::topics::kAck, &n);
    n = 0;
    cmd::Ack a;
    a.set_reason(std::string(200, 'x'));
    for (int i = 0; i < 5000; ++i)
      pub.publish(msg::topics::kAck, a);
  }  // closed with linger: queued messages still go out
  for (int i = 0; i < 300 && n < 5000; ++i)
    sub.poll(10ms);
  EXPECT_EQ(n, 5000);
}

TEST(Command, RequestRetriesWithTheSameIdAndTheServerDedupes) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::CommandServer server(ctx, ep);
  msg::CommandClient client(ctx, ep, "tester");
  CommandLedger ledger(16);
  int executed = 0, received = 0;
  std::atomic<bool> stop{false};
  std::thread srv([&] {
    while (!stop) {
      zmq::pollitem_t it{server.socket().handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&it, 1, 10ms);
      while (auto req = server.receive()) {
        ++received;
        if (received == 1)
          continue;  // lose the first answer: the client must retry
        cmd::Ack ack;
        if (auto seen = ledger.find(req->command.issuer(), req->command.command_id())) {
          ack = *seen;
          ack.set_duplicate(true);
        } else {
          ++executed;
          ack.set_issuer(req->command.issuer());
          ack.set_command_id(req->command.command_id());
          ack.set_result(cmd::RESULT_DONE);
          ledger.record(ack);
        }
        server.reply(req->identity, ack);
      }
    }
  });
  auto c = client.make(0.0);
  c.mutable_ping();
  msg::CommandClient::Options o;
  o.ack_timeout_s = 0.2;
  o.retries = 3;
  auto ack = client.request(c, o);
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->result(), cmd::RESULT_DONE);
  EXPECT_EQ(received, 2);
  // Sending it again is harmless: answered from the ledger, not executed.
  auto again = client.request(c, o);
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->duplicate());
  EXPECT_EQ(executed, 1);
  stop = true;
  srv.join();
}

TEST(Command, SilentServerSeesEveryRetryWithTheSameIdThenTheClientGivesUp) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::CommandServer server(ctx, ep);  // receives, never answers
  msg::CommandClient client(ctx, ep, "tester");
  auto c = client.make(0.0);
  c.mutable_ping();
  msg::CommandClient::Options o;
  o.ack_timeout_s = 0.05;
  o.retries = 2;
  EXPECT_FALSE(client.request(c, o).has_value());
  std::vector<std::string> ids;
  for (int i = 0; i < 100 && ids.size() < 3; ++i) {
    zmq::pollitem_t it{server.socket().handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&it, 1, 10ms);
    while (auto req = server.receive())
      ids.push_back(req->command.command_id());
  }
  EXPECT_EQ(ids, std::vector<std::string>(3, c.command_id()));  // 1 try + 2 retries
}

TEST(Command, ImmediateClientRefusesWhenNoPeerIsConnected) {
  zmq::context_t ctx;
  msg::CommandClient client(ctx, tcp(), "gw", /*immediate=*/true);
  auto c = client.make(0);
  c.mutable_start();
  EXPECT_FALSE(client.send(c));
  EXPECT_FALSE(client.connected());
}

// The gateway counts the tether up only once its command socket is connected: a vehicle's
// telemetry can be back before the command connection is (contract.python flaked on it).
TEST(Command, ImmediateClientReportsItsConnectionComingAndGoing) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::CommandClient client(ctx, ep, "gw", /*immediate=*/true);
  EXPECT_FALSE(client.connected());
  auto c = client.make(0);
  c.mutable_ping();
  {
    msg::CommandServer server(ctx, ep);
    ASSERT_TRUE(client.await_connected(true, 5s)) << "never connected to " << ep;
    EXPECT_TRUE(client.send(c));  // connected() means a send can be queued
    std::optional<msg::CommandServer::Request> req;
    for (int i = 0; i < 500 && !req; ++i) {
      zmq::pollitem_t item{server.socket().handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&item, 1, 10ms);
      req = server.receive();
    }
    ASSERT_TRUE(req.has_value());
    EXPECT_EQ(req->command.command_id(), c.command_id());
  }
  EXPECT_TRUE(client.await_connected(false, 5s)) << "the server's close was not seen";
  msg::CommandServer again(ctx, ep);
  EXPECT_TRUE(client.await_connected(true, 5s)) << "no reconnection";
}

TEST(Command, OrdinaryClientIsAlwaysConnected) {
  zmq::context_t ctx;
  msg::CommandClient client(ctx, tcp(), "console");
  EXPECT_TRUE(client.connected());  // it queues until a peer comes: nothing to watch
}

TEST(Command, MalformedRequestsAreCountedSkippedAndAnsweredWithTheReason) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::CommandServer server(ctx, ep, "test-server");
  zmq::socket_t dealer(ctx, zmq::socket_type::dealer);
  dealer.connect(ep);
  dealer.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
  dealer.send(zmq::str_buffer("\x0a\xff\xff"));  // does not parse
  dealer.send(zmq::str_buffer("nonsense"));      // one frame
  dealer.send(zmq::str_buffer("xyz"), zmq::send_flags::sndmore);
  dealer.send(zmq::str_buffer("payload"));  // unknown kind
  cmd::Command no_id;
  no_id.set_issuer("no-id");
  no_id.mutable_ping();
  dealer.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
  dealer.send(zmq::buffer(no_id.SerializeAsString()));  // no command id
  cmd::Command c;
  c.set_command_id("ok-1");
  c.mutable_ping();
  dealer.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
  dealer.send(zmq::buffer(c.SerializeAsString()));
  std::optional<msg::CommandServer::Request> got;
  for (int i = 0; i < 200 && !got; ++i) {
    zmq::pollitem_t it{server.socket().handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&it, 1, 10ms);
    got = server.receive();
  }
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->command.command_id(), "ok-1");
  EXPECT_EQ(server.malformed(), 4u);
  // Each malformed request was answered DENIED with what was wrong, at once.
  std::vector<cmd::Ack> answers;
  for (int i = 0; i < 200 && answers.size() < 4; ++i) {
    zmq::pollitem_t it{dealer.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&it, 1, 10ms);
    zmq::message_t kind, payload;
    if (!dealer.recv(kind, zmq::recv_flags::dontwait))
      continue;
    ASSERT_TRUE(kind.more());
    ASSERT_TRUE(dealer.recv(payload));
    EXPECT_EQ(kind.to_string(), "ack");
    cmd::Ack a;
    ASSERT_TRUE(a.ParseFromString(payload.to_string()));
    answers.push_back(a);
  }
  ASSERT_EQ(answers.size(), 4u);
  const std::vector<std::string> why = {
      "malformed command: payload (3 bytes) is not a triton.cmd.Command",
      "malformed command: a command is 2 frames (kind \"cmd\", payload), got 1",
      "malformed command: frame kind \"xyz\" is not \"cmd\"",
      "malformed command: command_id is empty",
  };
  for (std::size_t i = 0; i < answers.size(); ++i) {
    EXPECT_EQ(answers[i].result(), cmd::RESULT_DENIED);
    EXPECT_EQ(answers[i].reason(), why[i]);
    EXPECT_EQ(answers[i].header().source(), "test-server");
    EXPECT_GT(answers[i].header().stamp_s(), 1.7e9);
  }
  EXPECT_EQ(answers[3].issuer(), "no-id");  // as far as the payload parsed
}

// A peer that sends a message over kMaxMessageBytes is cut off before the message is taken in;
// the server goes on serving the others.
TEST(Command, AnOversizedRequestDropsItsSenderAndTheServerServesTheNext) {
  zmq::context_t ctx;
  const auto ep = tcp();
  msg::CommandServer server(ctx, ep);
  auto wait_request = [&](int tries) {
    std::optional<msg::CommandServer::Request> got;
    for (int i = 0; i < tries && !got; ++i) {
      zmq::pollitem_t it{server.socket().handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&it, 1, 10ms);
      got = server.receive();
    }
    return got;
  };
  zmq::socket_t big(ctx, zmq::socket_type::dealer);
  big.connect(ep);
  cmd::Command c;
  c.set_command_id("big-1");
  c.mutable_ping();
  std::string payload = c.SerializeAsString();
  // Without the bound it would arrive and be counted as malformed.
  payload.resize(static_cast<std::size_t>(msg::kMaxMessageBytes) + 1, '\0');
  big.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
  big.send(zmq::buffer(payload));
  EXPECT_FALSE(wait_request(50).has_value());
  zmq::socket_t ok(ctx, zmq::socket_type::dealer);
  ok.connect(ep);
  c.set_command_id("ok-1");
  ok.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
  ok.send(zmq::buffer(c.SerializeAsString()));
  const auto got = wait_request(200);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->command.command_id(), "ok-1");
  EXPECT_EQ(server.malformed(), 0u);
}

TEST(Names, ResultsAndActions) {
  EXPECT_EQ(msg::result_name(cmd::RESULT_TEMPORARILY_REJECTED), "TEMPORARILY_REJECTED");
  cmd::Command c;
  EXPECT_EQ(msg::action_name(c), "unknown");
  c.mutable_set_step_mode();
  EXPECT_EQ(msg::action_name(c), "set_step_mode");
  EXPECT_TRUE(msg::is_final(cmd::RESULT_ACCEPTED));
  EXPECT_FALSE(msg::is_final(cmd::RESULT_IN_PROGRESS));
}

TEST(Ledger, RemembersUpToCapacity) {
  CommandLedger l(2);
  cmd::Ack a;
  a.set_issuer("op");
  for (const char* id : {"1", "2", "3"}) {
    a.set_command_id(id);
    l.record(a);
  }
  EXPECT_FALSE(l.find("op", "1").has_value());
  EXPECT_TRUE(l.find("op", "2").has_value());
  EXPECT_TRUE(l.find("op", "3").has_value());
  EXPECT_FALSE(l.find("other", "3").has_value());
  EXPECT_THROW(CommandLedger(0), std::invalid_argument);
}

TEST(Liveness, LostAfterMissedHeartbeatsAndBackAgain) {
  Liveness live({3});
  auto t = live.heard("veh", 0.5, 10.0);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_TRUE(t[0].alive);
  EXPECT_TRUE(live.update(11.4).empty());  // 2.8 periods
  auto lost = live.update(11.6);           // 3.2 periods
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_FALSE(lost[0].alive);
  EXPECT_FALSE(live.alive("veh"));
  EXPECT_TRUE(live.update(20).empty());  // reported once
  EXPECT_EQ(live.heard("veh", 0.5, 21).size(), 1u);
  EXPECT_TRUE(live.alive("veh"));
  EXPECT_THROW(Liveness({0}), std::invalid_argument);
}

TEST(Loop, TimersFollowASteppedClock) {
  SteppedClock clock(100.0);
  msg::Loop loop(clock);
  std::vector<double> fired;
  loop.every(1.0, [&](double now) { fired.push_back(now); });
  loop.run_once(0ms);  // first turn fires
  for (int i = 0; i < 25; ++i) {
    clock.advance(0.1);
    loop.run_once(0ms);
  }
  // 100.0, then every simulated second: 101.0, 102.0 (within float steps)
  ASSERT_EQ(fired.size(), 3u);
  EXPECT_NEAR(fired[1] - fired[0], 1.0, 0.11);
  EXPECT_NEAR(fired[2] - fired[1], 1.0, 0.11);
  EXPECT_FALSE(clock.set(50.0));  // never backwards
  EXPECT_NEAR(clock.now_s(), fired[0] + 2.5, 1e-9);
}

// A signal arriving during a handler's ZeroMQ call (cppzmq throws it as EINTR) is the
// shutdown, not a failure: the round ends, the error does not escape (before, the gateway
// exited "fatal: Interrupted system call" on a SIGTERM at the wrong moment); others do.
TEST(Loop, ASignalInterruptingAHandlerEndsTheRoundAndOthersErrorsEscape) {
  SteppedClock clock(0.0);
  msg::Loop loop(clock);
  int calls = 0;
  int throw_errno = EINTR;
  loop.every(1.0, [&](double) {
    ++calls;
    if (throw_errno != 0) {
      errno = throw_errno;  // cppzmq's error_t takes the errno ZeroMQ leaves
      throw zmq::error_t();
    }
  });
  EXPECT_NO_THROW(loop.run_once(0ms));
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(loop.interrupted(), 1u);
  throw_errno = EFAULT;
  clock.advance(1.0);
  EXPECT_THROW(loop.run_once(0ms), zmq::error_t);
  throw_errno = 0;
  clock.advance(1.0);
  EXPECT_NO_THROW(loop.run_once(0ms));
  EXPECT_EQ(calls, 3);
}

// A wall clock stepped back an hour (NTP, an operator's `date`) while the monotonic clock runs
// on: timers keep their pace, handlers get the stepped time. On the system clock itself the
// control loop stopped for the length of the step.
TEST(Loop, TimersKeepTheirPaceWhenTheWallClockStepsBack) {
  struct SteppableWall final : Clock {
    double wall_s = 1.0e9, mono_s = 100.0;
    double now_s() const override { return wall_s; }
    double pace_s() const override { return mono_s; }
  } clock;
  msg::Loop loop(clock);
  std::vector<double> fired;
  loop.every(1.0, [&](double now) { fired.push_back(now); });
  for (int i = 0; i < 50; ++i) {
    loop.run_once(0ms);
    clock.mono_s += 0.1;
    clock.wall_s += i == 25 ? 0.1 - 3600.0 : 0.1;  // half-way between two ticks
  }
  // 5 s of monotonic time: a tick each second, across the step.
  ASSERT_EQ(fired.size(), 5u);
  EXPECT_NEAR(fired[1] - fired[0], 1.0, 0.11);
  EXPECT_NEAR(fired[2] - fired[1], 1.0, 0.11);
  EXPECT_NEAR(fired[3] - fired[2], 1.0 - 3600.0, 0.11);  // the handler sees the wall step
  EXPECT_NEAR(fired[4] - fired[3], 1.0, 0.11);
  // The system clock paces by the monotonic one.
  const WallClock wall;
  const double m0 = monotonic_s(), p = wall.pace_s(), m1 = monotonic_s();
  EXPECT_GE(p, m0);
  EXPECT_LE(p, m1);
}

TEST(Loop, WallTimersRunWhileSimulatedTimeStandsStill) {
  SteppedClock clock(0.0);  // the simulator has not started
  msg::Loop loop(clock);
  int sim_ticks = 0, wall_ticks = 0;
  loop.every(0.01, [&](double) { ++sim_ticks; });
  loop.every_wall(0.01, [&](double now) {
    ++wall_ticks;
    EXPECT_DOUBLE_EQ(now, 0.0);  // handlers still get the loop clock's time
  });
  const double t0 = monotonic_s();
  while (monotonic_s() - t0 < 0.1)
    loop.run_once(5ms);
  EXPECT_EQ(sim_ticks, 1);   // only the first turn
  EXPECT_GE(wall_ticks, 3);  // paced by the wall clock (bounded, not timed tightly)
}
