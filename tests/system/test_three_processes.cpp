// Integration: the real triton-vehicle, triton-gateway and triton-ctl
// processes on loopback. Status flows vehicle -> gateway -> ctl; start and
// abort are acked; the gateway is SIGKILLed and restarted and the vehicle
// keeps running, the link recovers, and no command is executed twice.
#include <gtest/gtest.h>

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <optional>
#include <regex>
#include <sstream>

#include "triton/clock.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/curve.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/msg/topics.hpp"
#include "triton/process.hpp"
#include "triton_test_files.hpp"
#include "triton_test_paths.hpp"

using namespace triton;
using namespace std::chrono_literals;

namespace {

using triton::test::bin;
using triton::test::slurp;

struct Ports {
  std::string v_tlm = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  std::string v_cmd = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  std::string g_tlm = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  std::string g_cmd = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
};

class ThreeProcesses : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = testing::TempDir() + "/triton-it-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    log_dir_ = tmpl;
    vehicle_ = std::make_unique<Subprocess>(
        std::vector<std::string>{bin("triton-vehicle"), "--set", "telemetry_bind=" + p_.v_tlm,
                                 "--set", "command_bind=" + p_.v_cmd, "--set",
                                 "heartbeat.period_s=0.1", "--set", "status_rate_hz=10"},
        log_dir_ + "/vehicle.log");
    start_gateway();
  }
  void start_gateway() {
    gateway_ = std::make_unique<Subprocess>(
        std::vector<std::string>{
            bin("triton-gateway"), "--set", "require_control=false", "--set",
            "vehicle_telemetry_connect=" + p_.v_tlm, "--set", "vehicle_command_connect=" + p_.v_cmd,
            "--set", "client_telemetry_bind=" + p_.g_tlm, "--set",
            "client_command_bind=" + p_.g_cmd, "--set", "heartbeat.period_s=0.1"},
        log_dir_ + "/gateway.log");
  }
  std::vector<std::string> ctl(std::vector<std::string> words) {
    std::vector<std::string> a{bin("triton-ctl"),
                               "--set",
                               "gateway_telemetry_connect=" + p_.g_tlm,
                               "--set",
                               "gateway_command_connect=" + p_.g_cmd,
                               "--set",
                               "ack_timeout_s=0.5"};
    a.insert(a.end(), words.begin(), words.end());
    return a;
  }
  // Run triton-ctl; returns its exit status and stdout.
  int run_ctl(std::vector<std::string> words, std::string* out) {
    out->clear();
    return run_capture(ctl(std::move(words)), out, 30);
  }
  // Wait (bounded) until ctl status reports the tether up.
  bool wait_link_up() {
    std::string out;
    for (int i = 0; i < 50; ++i) {
      if (run_ctl({"status"}, &out) == 0 && out.find("link tether: UP") != std::string::npos)
        return true;
    }
    return false;
  }
  std::string log(const std::string& name) { return slurp(log_dir_ + "/" + name); }

  Ports p_;
  std::string log_dir_;
  std::unique_ptr<Subprocess> vehicle_;
  std::unique_ptr<Subprocess> gateway_;
};

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1))
    ++n;
  return n;
}

}  // namespace

TEST_F(ThreeProcesses, StatusCommandsAndGatewayRestart) {
  ASSERT_TRUE(wait_link_up()) << log("gateway.log");
  std::string out;
  ASSERT_EQ(run_ctl({"status"}, &out), 0);
  EXPECT_NE(out.find("phase IDLE"), std::string::npos) << out;
  EXPECT_NE(out.find("process triton-vehicle: STATE_OK"), std::string::npos) << out;
  EXPECT_NE(out.find("process triton-gateway: STATE_OK"), std::string::npos) << out;

  // A watcher that sends nothing sees every ack on tlm.ack.
  zmq::context_t watch_ctx;
  msg::Subscriber watcher(watch_ctx);
  std::vector<cmd::Ack> watched;
  watcher.on(msg::topics::kAck, [&](const cmd::Ack& a) { watched.push_back(a); });
  bool joined = false;
  watcher.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { joined = true; });
  watcher.connect(p_.g_tlm);
  for (int i = 0; i < 300 && !joined; ++i)
    watcher.poll(10ms);
  ASSERT_TRUE(joined);

  EXPECT_EQ(run_ctl({"start"}, &out), 0) << out;
  EXPECT_NE(out.find("start: ACCEPTED"), std::string::npos) << out;
  for (int i = 0; i < 200 && watched.empty(); ++i)
    watcher.poll(10ms);
  ASSERT_EQ(watched.size(), 1u);
  EXPECT_EQ(watched[0].result(), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(watched[0].issuer(), "operator");
  EXPECT_GT(watched[0].round_trip_s(), 0.0);
  EXPECT_EQ(run_ctl({"start"}, &out), 1) << out;  // wrong phase: rejected with a reason
  EXPECT_NE(out.find("TEMPORARILY_REJECTED"), std::string::npos) << out;
  // Started without a simulator: the mission waits in NAV_INIT for a navigation fix.
  EXPECT_NE(out.find("NAV_INIT"), std::string::npos) << out;
  ASSERT_EQ(run_ctl({"--json", "status"}, &out), 0);
  EXPECT_NE(out.find("\"phase\":\"PHASE_NAV_INIT\""), std::string::npos) << out;

  // A command sent while the gateway is down is retried with the same id;
  // the vehicle must execute it once.
  gateway_->signal(SIGKILL);
  ASSERT_TRUE(gateway_->wait(5).has_value());
  EXPECT_TRUE(vehicle_->running());
  zmq::context_t ctx;
  msg::CommandClient client(ctx, p_.g_cmd, "it-operator");
  cmd::Command abort_cmd = client.make(WallClock().now_s());
  abort_cmd.mutable_abort();
  ASSERT_TRUE(client.send(abort_cmd));  // queued toward the dead gateway
  start_gateway();
  std::optional<cmd::Ack> ack;
  for (int i = 0; i < 40 && !(ack && ack->result() == cmd::RESULT_ACCEPTED); ++i) {
    msg::CommandClient::Options o;
    o.ack_timeout_s = 0.5;
    o.retries = 0;
    ack = client.request(abort_cmd, o);  // resend: same id
  }
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->result(), cmd::RESULT_ACCEPTED) << ack->reason();
  EXPECT_GE(ack->round_trip_s(), 0.0);
  // The retry after the first accept is answered as a duplicate.
  msg::CommandClient::Options o;
  o.ack_timeout_s = 2.0;
  auto dup = client.request(abort_cmd, o);
  ASSERT_TRUE(dup.has_value());
  EXPECT_TRUE(dup->duplicate());

  ASSERT_TRUE(wait_link_up());
  ASSERT_EQ(run_ctl({"status"}, &out), 0);
  EXPECT_NE(out.find("phase ABORT"), std::string::npos) << out;
  EXPECT_TRUE(vehicle_->running());

  EXPECT_EQ(vehicle_->stop(), 0);
  EXPECT_EQ(gateway_->stop(), 0);
  const std::string vlog = log("vehicle.log");
  // Executed once each; every other arrival was answered as a duplicate.
  EXPECT_EQ(count(vlog, "abort from it-operator -> ACCEPTED: "), 1) << vlog;
  EXPECT_GE(count(vlog, "abort from it-operator -> ACCEPTED (duplicate"), 1) << vlog;
  EXPECT_EQ(count(vlog, "start from operator -> ACCEPTED: "), 1) << vlog;
  EXPECT_NE(vlog.find("stopping on signal 15"), std::string::npos) << vlog;
}

TEST_F(ThreeProcesses, CtlExitStatusReflectsTheAck) {
  ASSERT_TRUE(wait_link_up());
  std::string out;
  EXPECT_EQ(run_ctl({"abort"}, &out), 1) << out;  // nothing to abort in IDLE
  EXPECT_EQ(run_ctl({"ping"}, &out), 0) << out;
  EXPECT_EQ(run_ctl({"--json", "step-mode", "on"}, &out), 0) << out;
  EXPECT_NE(out.find("\"result\":\"RESULT_DONE\""), std::string::npos) << out;
  EXPECT_EQ(run_ctl({"heading", "abc"}, &out), 2) << out;  // bad usage
  EXPECT_EQ(run_ctl({"launch"}, &out), 2) << out;
}

TEST(Processes, BadConfigExitsNonZeroBeforeOpeningSockets) {
  const int port = free_tcp_port();
  std::string out;
  const std::string bad = testing::TempDir() + "/bad_vehicle.pbtxt";
  std::ofstream(bad) << "telemetry_bind: \"tcp://127.0.0.1:" << port << "\"\nstatus_rate_hz: -3\n";
  EXPECT_EQ(run_capture({bin("triton-vehicle"), "--config", bad}, &out), 2);
  EXPECT_EQ(run_capture({bin("triton-gateway"), "--config", "/nonexistent.pbtxt"}, &out), 2);
  EXPECT_EQ(run_capture({bin("triton-vehicle"), "--set", "nosuch=1"}, &out), 2);
  // The port the bad config named was never bound: we can bind it now.
  zmq::context_t ctx;
  zmq::socket_t s(ctx, zmq::socket_type::pub);
  EXPECT_NO_THROW(s.bind("tcp://127.0.0.1:" + std::to_string(port)));
}

TEST(Processes, NoGatewayMeansCtlReportsNoAnswer) {
  std::string out;
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  EXPECT_EQ(run_capture({bin("triton-ctl"), "--set", "gateway_command_connect=" + ep, "--set",
                         "ack_timeout_s=0.1", "--set", "retries=1", "ping"},
                        &out),
            3);
  EXPECT_EQ(run_capture({bin("triton-ctl"), "--set", "gateway_telemetry_connect=" + ep, "--timeout",
                         "0.3", "status"},
                        &out),
            3);
}

// The tether with CURVE: the vehicle's telemetry and command sockets admit only the gateway's
// key. Through the gateway, commands are answered; a client that connects to the vehicle
// itself, plain or with a key of its own, gets no answer and no telemetry, and the vehicle
// logs the refusal. (Before, anyone on the tether network could command the vehicle, bypass
// the gateway's authority and reset the link-loss timer with a forged link ping.)
TEST(TetherCurve, OnlyTheGatewaysKeyReachesTheVehicle) {
  std::string tmpl = testing::TempDir() + "/triton-curve-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
  const std::string dir = tmpl;
  std::string out;
  std::string gateway_allowed, console_allowed;
  ASSERT_EQ(run_capture({bin("triton-keygen"), dir + "/vehicle"}, &out), 0) << out;
  out.clear();
  ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", "gateway", dir + "/gateway"}, &out), 0);
  gateway_allowed = out;
  out.clear();
  ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", "alice", dir + "/alice"}, &out), 0);
  console_allowed = out;
  std::ofstream(dir + "/vehicle_allowed") << gateway_allowed;
  std::ofstream(dir + "/gateway_allowed") << console_allowed;
  Ports p;
  Subprocess vehicle({bin("triton-vehicle"), "--set", "telemetry_bind=" + p.v_tlm, "--set",
                      "command_bind=" + p.v_cmd, "--set", "heartbeat.period_s=0.1", "--set",
                      "curve_secret_key_file=" + dir + "/vehicle.key", "--set",
                      "curve_allowed_keys_file=" + dir + "/vehicle_allowed"},
                     dir + "/vehicle.log");
  Subprocess gateway(
      {bin("triton-gateway"), "--set", "require_control=false", "--set",
       "vehicle_telemetry_connect=" + p.v_tlm, "--set", "vehicle_command_connect=" + p.v_cmd,
       "--set", "client_telemetry_bind=" + p.g_tlm, "--set", "client_command_bind=" + p.g_cmd,
       "--set", "heartbeat.period_s=0.1", "--set", "curve_secret_key_file=" + dir + "/gateway.key",
       "--set", "curve_allowed_keys_file=" + dir + "/gateway_allowed", "--set",
       "vehicle_public_key_file=" + dir + "/vehicle.pub"},
      dir + "/gateway.log");
  auto ctl = [&](std::vector<std::string> words, std::string* o) {
    std::vector<std::string> a{bin("triton-ctl"),
                               "--set",
                               "gateway_telemetry_connect=" + p.g_tlm,
                               "--set",
                               "gateway_command_connect=" + p.g_cmd,
                               "--set",
                               "curve_key_file=" + dir + "/alice.key",
                               "--set",
                               "gateway_public_key_file=" + dir + "/gateway.pub",
                               "--set",
                               "issuer=alice",
                               "--set",
                               "ack_timeout_s=0.5"};
    a.insert(a.end(), words.begin(), words.end());
    o->clear();
    return run_capture(a, o, 30);
  };
  bool up = false;
  for (int i = 0; i < 50 && !up; ++i)
    up = ctl({"status"}, &out) == 0 && out.find("link tether: UP") != std::string::npos;
  ASSERT_TRUE(up) << out << "\n" << slurp(dir + "/gateway.log");
  EXPECT_EQ(ctl({"ping"}, &out), 0) << out;
  EXPECT_NE(out.find("DONE"), std::string::npos) << out;

  // Straight to the vehicle: plain, and with a key the vehicle does not list.
  zmq::context_t ctx(1);
  msg::curve::Security rogue;
  rogue.own = msg::curve::generate();
  rogue.server_public_z85 = msg::curve::load_public_key_file(dir + "/vehicle.pub");
  for (const bool with_key : {false, true}) {
    auto client = msg::curve::make_command_client(ctx, p.v_cmd, "triton-gateway/link",
                                                  with_key ? rogue : msg::curve::Security{});
    msg::CommandClient::Options opt;
    opt.ack_timeout_s = 1.0;
    opt.retries = 1;
    auto c = client->make(WallClock().now_s());
    c.mutable_ping();  // a link ping would reset the vehicle's link-loss timer
    EXPECT_FALSE(client->request(c, opt).has_value()) << (with_key ? "a foreign key" : "plain");
    auto abort = client->make(WallClock().now_s());
    abort.mutable_abort();
    EXPECT_FALSE(client->request(abort, opt).has_value()) << (with_key ? "a foreign key" : "plain");
  }
  msg::Subscriber sub(ctx);
  int heard = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { ++heard; });
  msg::curve::connect_subscriber(sub, p.v_tlm, rogue);
  const double until = monotonic_s() + 1.5;
  while (monotonic_s() < until)
    sub.poll(std::chrono::milliseconds(50));
  EXPECT_EQ(heard, 0) << "telemetry reached a foreign key";
  // The gateway still gets through.
  EXPECT_EQ(ctl({"ping"}, &out), 0) << out;
  EXPECT_EQ(gateway.stop(), 0);
  EXPECT_EQ(vehicle.stop(), 0);
  const std::string vlog = slurp(dir + "/vehicle.log");
  EXPECT_NE(vlog.find("triton-vehicle: CURVE on, 1 allowed client key(s)"), std::string::npos)
      << vlog;
  EXPECT_NE(vlog.find("refused"), std::string::npos) << vlog;
  EXPECT_EQ(vlog.find("abort from triton-gateway/link"), std::string::npos)
      << "an abort reached the vehicle:\n"
      << vlog;
}

namespace {

// A triton-vehicle that a test kills and starts again on the same ports and files (`set`: the
// file it keeps, e.g. "command_ledger_path=..."), logging to dir/log.
std::unique_ptr<Subprocess> restartable_vehicle(const Ports& p, const std::string& dir,
                                                const std::string& set, const std::string& log) {
  return std::make_unique<Subprocess>(
      std::vector<std::string>{bin("triton-vehicle"), "--set", "telemetry_bind=" + p.v_tlm, "--set",
                               "command_bind=" + p.v_cmd, "--set", "heartbeat.period_s=0.1",
                               "--set", "status_rate_hz=10", "--set", set},
      dir + "/" + log);
}

// A client that keeps resending for 20 s (a vehicle restarting meanwhile).
msg::CommandClient::Options patient() {
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 1;
  opt.retries = 20;
  return opt;
}

}  // namespace

// The vehicle's ledger survives a restart: a start answered before a SIGKILL, sent again with
// the same id to the restarted vehicle (a retry that crossed the restart), is answered from the
// ledger, marked duplicate, and the mission does not start again; a new start does.
TEST(Processes, ACommandResentAfterAVehicleRestartIsAnsweredNotRunAgain) {
  std::string tmpl = testing::TempDir() + "/triton-ledger-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
  const std::string dir = tmpl;
  Ports p;
  auto start_vehicle = [&](const std::string& log) {
    return restartable_vehicle(p, dir, "command_ledger_path=" + dir + "/ledger.bin", log);
  };
  zmq::context_t ctx(1);
  msg::CommandClient client(ctx, p.v_cmd, "alice");
  const auto opt = patient();
  auto vehicle = start_vehicle("vehicle.log");
  auto start = client.make(WallClock().now_s());
  start.mutable_start();
  const auto first = client.request(start, opt);
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->result(), cmd::RESULT_ACCEPTED) << first->reason();
  EXPECT_FALSE(first->duplicate());
  vehicle->signal(SIGKILL);
  ASSERT_TRUE(vehicle->wait(5).has_value());

  vehicle = start_vehicle("vehicle2.log");
  const auto again = client.request(start, opt);  // the same id
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->duplicate());
  EXPECT_EQ(again->result(), cmd::RESULT_ACCEPTED);
  // Still IDLE: the resend did not start a mission.
  msg::Subscriber sub(ctx);
  std::optional<telemetry::MissionStatus> status;
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) { status = m; });
  sub.connect(p.v_tlm);
  const double deadline = monotonic_s() + 10;
  while (!status && monotonic_s() < deadline)
    sub.poll(std::chrono::milliseconds(50));
  ASSERT_TRUE(status.has_value());
  EXPECT_EQ(status->phase(), telemetry::PHASE_IDLE);
  auto fresh = client.make(WallClock().now_s());
  fresh.mutable_start();
  const auto started = client.request(fresh, opt);
  ASSERT_TRUE(started.has_value());
  EXPECT_EQ(started->result(), cmd::RESULT_ACCEPTED);
  EXPECT_FALSE(started->duplicate());
  EXPECT_EQ(vehicle->stop(), 0);
  const std::string log2 = slurp(dir + "/vehicle2.log");
  EXPECT_NE(log2.find("1 answered command(s) restored"), std::string::npos) << log2;
  EXPECT_NE(log2.find("(duplicate, not executed again)"), std::string::npos) << log2;
}

// The vehicle's mission state survives a SIGKILL: a vehicle killed in NAV_INIT comes up in
// NAV_INIT held ("stop and hold station") and waits; a Resume continues, an Abort ends it, and
// a vehicle killed in ABORT comes up in ABORT. A file that is there but cannot be taken up
// stops the start with its name and the field.
TEST(Processes, AVehicleKilledMidMissionComesUpHeldInItsPhase) {
  std::string tmpl = testing::TempDir() + "/triton-mission-XXXXXX";
  ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
  const std::string dir = tmpl;
  const std::string state = dir + "/var/mission.pbtxt";
  Ports p;
  auto start_vehicle = [&](const std::string& log) {
    return restartable_vehicle(p, dir, "mission_state_path=" + state, log);
  };
  zmq::context_t ctx(1);
  msg::CommandClient client(ctx, p.v_cmd, "alice");
  const auto opt = patient();
  auto send = [&](auto set) {
    auto c = client.make(WallClock().now_s());
    set(c);
    return client.request(c, opt);
  };
  msg::Subscriber sub(ctx);
  std::optional<telemetry::MissionStatus> status;
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) { status = m; });
  sub.connect(p.v_tlm);
  auto status_where = [&](const std::function<bool(const telemetry::MissionStatus&)>& pred) {
    status.reset();
    const double deadline = monotonic_s() + 10;
    while (monotonic_s() < deadline) {
      sub.poll(std::chrono::milliseconds(50));
      if (status && pred(*status))
        return true;
    }
    return false;
  };

  auto vehicle = start_vehicle("vehicle.log");
  const auto started = send([](cmd::Command& c) { c.mutable_start(); });
  ASSERT_TRUE(started.has_value());
  EXPECT_EQ(started->result(), cmd::RESULT_ACCEPTED) << started->reason();
  ASSERT_TRUE(status_where([](const auto& m) { return m.phase() == telemetry::PHASE_NAV_INIT; }));
  EXPECT_NE(slurp(state).find("phase: PHASE_NAV_INIT"), std::string::npos) << slurp(state);
  vehicle->signal(SIGKILL);
  ASSERT_TRUE(vehicle->wait(5).has_value());

  vehicle = start_vehicle("vehicle2.log");
  ASSERT_TRUE(status_where([](const auto& m) { return m.phase() != telemetry::PHASE_UNSPECIFIED; }))
      << slurp(dir + "/vehicle2.log");
  EXPECT_EQ(status->phase(), telemetry::PHASE_NAV_INIT) << status->DebugString();
  EXPECT_TRUE(status->paused());
  EXPECT_EQ(status->failsafe(), "stop and hold station");
  EXPECT_TRUE(status->resume_blocked().empty());
  const auto resumed = send([](cmd::Command& c) { c.mutable_resume(); });
  ASSERT_TRUE(resumed.has_value());
  EXPECT_EQ(resumed->result(), cmd::RESULT_DONE) << resumed->reason();
  const auto aborted = send([](cmd::Command& c) { c.mutable_abort(); });
  ASSERT_TRUE(aborted.has_value());
  EXPECT_EQ(aborted->result(), cmd::RESULT_ACCEPTED) << aborted->reason();
  ASSERT_TRUE(status_where([](const auto& m) { return m.phase() == telemetry::PHASE_ABORT; }));
  vehicle->signal(SIGKILL);
  ASSERT_TRUE(vehicle->wait(5).has_value());
  const std::string log2 = slurp(dir + "/vehicle2.log");
  EXPECT_NE(log2.find("mission state " + state + ": phase NAV_INIT before the restart"),
            std::string::npos)
      << log2;
  EXPECT_NE(log2.find("restarted free-swimming in NAV_INIT"), std::string::npos) << log2;

  vehicle = start_vehicle("vehicle3.log");
  ASSERT_TRUE(
      status_where([](const auto& m) { return m.phase() != telemetry::PHASE_UNSPECIFIED; }));
  EXPECT_EQ(status->phase(), telemetry::PHASE_ABORT);
  EXPECT_EQ(vehicle->stop(), 0);

  // A record that cannot be taken up: the start stops, naming the file and the field.
  { std::ofstream(state) << "phase: PHASE_VALVE_TURN\nseated: true\n"; }
  vehicle = start_vehicle("vehicle4.log");
  const auto rc = vehicle->wait(10);
  ASSERT_TRUE(rc.has_value());
  EXPECT_NE(*rc, 0);
  const std::string log4 = slurp(dir + "/vehicle4.log");
  EXPECT_NE(log4.find(state + ": MissionRecord.docked_push"), std::string::npos) << log4;
  { std::ofstream(state) << "phase: 3 seated: maybe\n"; }
  vehicle = start_vehicle("vehicle5.log");
  const auto rc5 = vehicle->wait(10);
  ASSERT_TRUE(rc5.has_value());
  EXPECT_NE(*rc5, 0);
  EXPECT_NE(slurp(dir + "/vehicle5.log").find(state), std::string::npos)
      << slurp(dir + "/vehicle5.log");
}
