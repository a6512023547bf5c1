// Integration: the real triton-gateway process on loopback. CURVE: a console
// whose key is in the allowed-keys file gets telemetry and acks, a console with
// another key is refused at the handshake; plain TCP off loopback is refused.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zmq.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <google/protobuf/descriptor.pb.h>

#include <set>

#include <sys/stat.h>

#include <atomic>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "triton/acoustic/at_driver.hpp"
#include "triton/acoustic/auth.hpp"
#include "triton/clock.hpp"
#include "triton/config.hpp"
#include "triton/gateway/acoustic_link.hpp"
#include "triton/link/acoustic_endpoint.hpp"
#include "triton/link/acoustic_port.hpp"
#include "triton/mcap/mcap.hpp"
#include "triton/msg/curve.hpp"
#include "triton/process.hpp"
#include "triton/tcp.hpp"
#include "triton_test_files.hpp"
#include "triton_test_handshake.hpp"
#include "triton_test_paths.hpp"
#include "usbllong_server.hpp"

using namespace triton;
namespace curve = triton::msg::curve;
using triton::test::bin;

namespace {

std::string tcp_port() {
  return "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
}

using triton::test::slurp;

std::string make_dir() {
  std::string tmpl = testing::TempDir() + "/triton-gw-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr)
    return {};
  return tmpl;
}

}  // namespace

namespace {
// The gateway with CURVE on its client sockets (dir/gateway.key, dir/allowed_keys) and no
// vehicle behind it.
std::vector<std::string> curve_gateway_args(const std::string& dir, const std::string& tlm,
                                            const std::string& cmd) {
  return {bin("triton-gateway"),
          "--set",
          "require_control=false",
          "--set",
          "vehicle_telemetry_connect=" + tcp_port(),
          "--set",
          "vehicle_command_connect=" + tcp_port(),
          "--set",
          "client_telemetry_bind=" + tlm,
          "--set",
          "client_command_bind=" + cmd,
          "--set",
          "heartbeat.period_s=0.1",
          "--set",
          "curve_secret_key_file=" + dir + "/gateway.key",
          "--set",
          "curve_allowed_keys_file=" + dir + "/allowed_keys"};
}
}  // namespace

TEST(GatewayCurve, AllowedConsoleServedWrongKeyRefusedAtHandshake) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  std::string out;
  ASSERT_EQ(run_capture({bin("triton-keygen"), dir + "/gateway"}, &out), 0);
  out.clear();
  ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", "alice", dir + "/alice"}, &out), 0);
  {
    std::ofstream allowed(dir + "/allowed_keys");
    allowed << "# consoles allowed to connect\n" << out;
  }
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  Subprocess gw(curve_gateway_args(dir, tlm, cmd), dir + "/gateway.log");

  zmq::context_t ctx(1);
  const std::string server_pub = curve::load_public_key_file(dir + "/gateway.pub");
  curve::Security alice;
  alice.own = curve::load_secret_key_file(dir + "/alice.key");
  alice.server_public_z85 = server_pub;
  curve::Security mallory;
  mallory.own = curve::generate();  // a valid key pair the gateway does not list
  mallory.server_public_z85 = server_pub;

  // Alice: telemetry (the gateway's own heartbeat) and an ack to her command.
  msg::Subscriber sub(ctx);
  int heartbeats = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { ++heartbeats; });
  curve::connect_subscriber(sub, tlm, alice);
  const double deadline = monotonic_s() + 10;
  while (heartbeats == 0 && monotonic_s() < deadline)
    sub.poll(std::chrono::milliseconds(100));
  EXPECT_GT(heartbeats, 0) << slurp(dir + "/gateway.log");
  auto client = curve::make_command_client(ctx, cmd, "alice", alice);
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 1;
  opt.retries = 5;
  auto c = client->make(0);
  c.mutable_ping();
  auto ack = client->request(c, opt);
  ASSERT_TRUE(ack.has_value());
  // No vehicle behind this gateway: the gateway itself answers.
  EXPECT_EQ(ack->result(), cmd::RESULT_TEMPORARILY_REJECTED) << ack->reason();

  // Mallory: refused at the handshake on both sockets, never served.
  msg::Subscriber bad_sub(ctx);
  int bad_heartbeats = 0;
  bad_sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { ++bad_heartbeats; });
  triton::test::WatchedCurveClient bad_client(ctx, cmd, mallory);
  EXPECT_EQ(bad_client.wait_handshake(10), ZMQ_EVENT_HANDSHAKE_FAILED_AUTH);
  curve::connect_subscriber(bad_sub, tlm, mallory);
  const double until = monotonic_s() + 1.0;
  while (monotonic_s() < until)
    bad_sub.poll(std::chrono::milliseconds(100));
  EXPECT_EQ(bad_heartbeats, 0);
  cmd::Command bc;
  bc.set_command_id("mallory-1");
  bc.mutable_ping();
  (void)bad_client.send(bc);
  EXPECT_FALSE(bad_client.hears_anything(1.0));

  EXPECT_EQ(gw.stop(), 0);
  const std::string log = slurp(dir + "/gateway.log");
  EXPECT_NE(log.find("CURVE on, 1 allowed client key(s)"), std::string::npos) << log;
  EXPECT_NE(log.find("refused CURVE client " + mallory.own->public_z85), std::string::npos) << log;
}

// A key taken out of the allowed-keys file is revoked without a restart: the gateway reads
// the file again when it changes; a new handshake with the key is refused, and a session
// opened before gets DENIED for its commands; the other operators go on as before. A file
// that no longer loads keeps the keys in use.
TEST(GatewayCurve, RevokedKeyRefusedWithoutARestart) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  std::string out, alice_line, bob_line;
  ASSERT_EQ(run_capture({bin("triton-keygen"), dir + "/gateway"}, &out), 0);
  ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", "alice", dir + "/alice"}, &alice_line), 0);
  ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", "bob", dir + "/bob"}, &bob_line), 0);
  std::ofstream(dir + "/allowed_keys") << alice_line << bob_line;
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  Subprocess gw(curve_gateway_args(dir, tlm, cmd), dir + "/gateway.log");
  zmq::context_t ctx(1);
  const std::string server_pub = curve::load_public_key_file(dir + "/gateway.pub");
  auto security = [&](const std::string& who) {
    curve::Security s;
    s.own = curve::load_secret_key_file(dir + "/" + who + ".key");
    s.server_public_z85 = server_pub;
    return s;
  };
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 1;
  opt.retries = 5;
  auto ping = [&](msg::CommandClient& c) {
    auto p = c.make(0);
    p.mutable_ping();
    return c.request(p, opt);
  };
  auto alice = curve::make_command_client(ctx, cmd, "alice", security("alice"));
  auto bob = curve::make_command_client(ctx, cmd, "bob", security("bob"));
  auto a0 = ping(*alice), b0 = ping(*bob);
  ASSERT_TRUE(a0 && b0);
  EXPECT_EQ(b0->result(), cmd::RESULT_TEMPORARILY_REJECTED);  // no vehicle: the relay answers

  auto wait_log = [&](const std::string& what) {
    const double deadline = monotonic_s() + 10;
    while (slurp(dir + "/gateway.log").find(what) == std::string::npos && monotonic_s() < deadline)
      tcp::wait_readable(-1, 50);
    return slurp(dir + "/gateway.log").find(what) != std::string::npos;
  };
  // A broken edit keeps the keys in use.
  std::ofstream(dir + "/allowed_keys") << "not a key\n";
  ASSERT_TRUE(wait_log("allowed-keys file changed but does not load"))
      << slurp(dir + "/gateway.log");
  auto b1 = ping(*bob);
  ASSERT_TRUE(b1.has_value());
  EXPECT_EQ(b1->result(), cmd::RESULT_TEMPORARILY_REJECTED);
  // Bob taken out.
  std::ofstream(dir + "/allowed_keys") << alice_line;
  ASSERT_TRUE(wait_log("0 added, 1 revoked")) << slurp(dir + "/gateway.log");
  auto b2 = ping(*bob);
  ASSERT_TRUE(b2.has_value());
  EXPECT_EQ(b2->result(), cmd::RESULT_DENIED);
  EXPECT_NE(b2->reason().find("the key of 'bob' was revoked"), std::string::npos) << b2->reason();
  triton::test::WatchedCurveClient bob_again(ctx, cmd, security("bob"));
  EXPECT_EQ(bob_again.wait_handshake(10), ZMQ_EVENT_HANDSHAKE_FAILED_AUTH);
  auto a2 = ping(*alice);
  ASSERT_TRUE(a2.has_value());
  EXPECT_EQ(a2->result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_EQ(gw.stop(), 0);
  EXPECT_NE(slurp(dir + "/gateway.log").find("ping from 'bob' refused: its key was revoked"),
            std::string::npos);
}

TEST(GatewayCurve, PlainTcpOnlyOnLoopbackAndLogged) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  {
    Subprocess gw({bin("triton-gateway"), "--set", "require_control=false", "--set",
                   "client_telemetry_bind=tcp://0.0.0.0:" + std::to_string(free_tcp_port()),
                   "--set", "client_command_bind=" + tcp_port()},
                  dir + "/open.log");
    auto status = gw.wait(10);
    ASSERT_TRUE(status.has_value());
    EXPECT_EQ(*status, 1);
  }
  EXPECT_NE(slurp(dir + "/open.log").find("plain TCP is allowed only on loopback"),
            std::string::npos)
      << slurp(dir + "/open.log");
  {
    const std::string tlm = tcp_port();
    Subprocess gw({bin("triton-gateway"), "--set", "require_control=false", "--set",
                   "client_telemetry_bind=" + tlm, "--set", "client_command_bind=" + tcp_port(),
                   "--set", "vehicle_telemetry_connect=" + tcp_port(), "--set",
                   "vehicle_command_connect=" + tcp_port(), "--set", "heartbeat.period_s=0.1"},
                  dir + "/loopback.log");
    // A plain console on loopback is served.
    zmq::context_t ctx(1);
    msg::Subscriber sub(ctx);
    int heartbeats = 0;
    sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat&) { ++heartbeats; });
    curve::connect_subscriber(sub, tlm, curve::Security{});
    const double deadline = monotonic_s() + 10;
    while (heartbeats == 0 && monotonic_s() < deadline)
      sub.poll(std::chrono::milliseconds(100));
    EXPECT_GT(heartbeats, 0);
    EXPECT_EQ(gw.stop(), 0);
  }
  EXPECT_NE(slurp(dir + "/loopback.log").find("plain TCP (loopback only"), std::string::npos)
      << slurp(dir + "/loopback.log");
}

// Command authority with the real gateway and triton-ctl over CURVE: the
// operator's name is the one of its key in the allowed-keys file, so a
// console cannot pass for another by writing its name into the issuer field.
TEST(GatewayAuthority, OneOperatorInControlOthersWatchOverCurve) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  std::string out;
  std::string allowed;
  ASSERT_EQ(run_capture({bin("triton-keygen"), dir + "/gateway"}, &out), 0);
  for (const std::string who : {"alice", "bob"}) {
    out.clear();
    ASSERT_EQ(run_capture({bin("triton-keygen"), "--name", who, dir + "/" + who}, &out), 0);
    allowed += out;
  }
  {
    std::ofstream f(dir + "/allowed_keys");
    f << allowed;
  }
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  Subprocess gw(curve_gateway_args(dir, tlm, cmd), dir + "/gateway.log");
  // triton-ctl as `key` with the issuer field `issuer`.
  auto ctl = [&](const std::string& key, const std::string& issuer, std::vector<std::string> words,
                 std::string* o) {
    std::vector<std::string> a{bin("triton-ctl"),
                               "--set",
                               "gateway_telemetry_connect=" + tlm,
                               "--set",
                               "gateway_command_connect=" + cmd,
                               "--set",
                               "curve_key_file=" + dir + "/" + key + ".key",
                               "--set",
                               "gateway_public_key_file=" + dir + "/gateway.pub",
                               "--set",
                               "issuer=" + issuer,
                               "--set",
                               "ack_timeout_s=1"};
    a.insert(a.end(), words.begin(), words.end());
    o->clear();
    return run_capture(a, o, 30);
  };
  zmq::context_t ctx(1);
  curve::Security watcher;
  watcher.own = curve::load_secret_key_file(dir + "/bob.key");
  watcher.server_public_z85 = curve::load_public_key_file(dir + "/gateway.pub");
  msg::Subscriber sub(ctx);
  std::string holder = "?";
  std::vector<cmd::Ack> acks;
  sub.on(msg::topics::kAuthority, [&](const cmd::ControlState& s) { holder = s.holder(); });
  sub.on(msg::topics::kAck, [&](const cmd::Ack& a) { acks.push_back(a); });
  curve::connect_subscriber(sub, tlm, watcher);
  auto wait_holder = [&](const std::string& want) {
    const double deadline = monotonic_s() + 10;
    while (holder != want && monotonic_s() < deadline)
      sub.poll(std::chrono::milliseconds(100));
    return holder;
  };
  EXPECT_EQ(wait_holder(""), "");

  EXPECT_EQ(ctl("alice", "alice", {"control", "request"}, &out), 0) << out;
  EXPECT_NE(out.find("control: DONE"), std::string::npos) << out;
  EXPECT_EQ(wait_holder("alice"), "alice");
  // Bob, even when he writes "alice" as issuer, is watching.
  EXPECT_EQ(ctl("bob", "alice", {"start"}, &out), 1) << out;
  EXPECT_NE(out.find("DENIED - 'bob' is watching: control is held by 'alice'"), std::string::npos)
      << out;
  EXPECT_EQ(ctl("bob", "bob", {"control", "request"}, &out), 1) << out;
  EXPECT_NE(out.find("DENIED - control is held by 'alice'"), std::string::npos) << out;
  EXPECT_EQ(ctl("bob", "bob", {"control", "release"}, &out), 1) << out;
  // An abort is free: Bob's passes authority and reaches the relay (no vehicle here).
  EXPECT_EQ(ctl("bob", "bob", {"abort"}, &out), 1) << out;
  EXPECT_NE(out.find("vehicle not reachable"), std::string::npos) << out;
  // Alice's command passes authority and reaches the relay (no vehicle here).
  EXPECT_EQ(ctl("alice", "alice", {"start"}, &out), 1) << out;
  EXPECT_NE(out.find("vehicle not reachable"), std::string::npos) << out;
  // Anyone may ping (it is then answered by the relay).
  EXPECT_EQ(ctl("bob", "bob", {"ping"}, &out), 1) << out;
  EXPECT_EQ(out.find("DENIED"), std::string::npos) << out;

  EXPECT_EQ(ctl("alice", "alice", {"control", "release"}, &out), 0) << out;
  EXPECT_EQ(wait_holder(""), "");
  EXPECT_EQ(ctl("bob", "bob", {"control", "request"}, &out), 0) << out;
  EXPECT_EQ(wait_holder("bob"), "bob");
  // Watchers saw the gateway's answers on tlm.ack, denials included.
  sub.poll(std::chrono::milliseconds(200));
  int denied = 0;
  for (const auto& a : acks)
    denied += a.result() == cmd::RESULT_DENIED ? 1 : 0;
  EXPECT_GE(denied, 3);
  EXPECT_EQ(gw.stop(), 0);
  const std::string log = slurp(dir + "/gateway.log");
  EXPECT_NE(log.find("control held by 'alice' (request_control from 'alice')"), std::string::npos)
      << log;
}

namespace {

std::string hex(const std::string& b) {
  static const char* d = "0123456789abcdef";
  std::string h;
  for (unsigned char c : b) {
    h.push_back(d[c >> 4]);
    h.push_back(d[c & 15]);
  }
  return h;
}
std::string unhex(const std::string& h) {
  std::string b;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2)
    b.push_back(static_cast<char>(std::stoi(h.substr(i, 2), nullptr, 16)));
  return b;
}

// The test plays the vehicle on the tether: its telemetry PUB and command
// ROUTER, so it knows every message the gateway had to bridge.
// The vehicle's heartbeat as triton-vehicle sends it (period 0.1 s).
telemetry::Heartbeat vehicle_heartbeat(std::uint32_t seq) {
  telemetry::Heartbeat hb;
  hb.mutable_header()->set_seq(seq);
  hb.set_process("triton-vehicle");
  hb.set_period_s(0.1);
  hb.set_state(telemetry::Heartbeat::STATE_OK);
  return hb;
}

struct TetherVehicle {
  zmq::context_t ctx{1};
  std::string tlm_ep = tcp_port();
  std::string cmd_ep = tcp_port();
  msg::Publisher pub{ctx, tlm_ep};
  msg::CommandServer cmd{ctx, cmd_ep};
  std::uint32_t hb_seq = 0;
  void heartbeat() { pub.publish(msg::topics::kHeartbeat, vehicle_heartbeat(++hb_seq)); }
  std::uint64_t link_pings = 0;  // the gateway's own link checks (not counted by answer())
  // Answer every command waiting with DONE; returns how many were the clients'.
  int answer() {
    int n = 0;
    while (auto r = cmd.receive()) {
      cmd.reply(r->identity, msg::ack_for(r->command, cmd::RESULT_DONE, "", 0, "test-vehicle"));
      if (r->command.issuer() == msg::kLinkPingIssuer)
        ++link_pings;
      else
        ++n;
    }
    return n;
  }
};

std::vector<std::string> gateway_args(const TetherVehicle& v, const std::string& tlm,
                                      const std::string& cmd) {
  return {bin("triton-gateway"),
          "--set",
          "require_control=false",
          "--set",
          "vehicle_telemetry_connect=" + v.tlm_ep,
          "--set",
          "vehicle_command_connect=" + v.cmd_ep,
          "--set",
          "client_telemetry_bind=" + tlm,
          "--set",
          "client_command_bind=" + cmd,
          "--set",
          "heartbeat.period_s=0.1"};
}

// Heartbeats until the client sees the vehicle's through the gateway (and the
// gateway sees the vehicle alive).
bool wait_bridged(TetherVehicle& v, msg::Subscriber& sub, int* vehicle_heartbeats) {
  const double deadline = monotonic_s() + 15;
  while (*vehicle_heartbeats < 3 && monotonic_s() < deadline) {
    v.heartbeat();
    sub.poll(std::chrono::milliseconds(50));
  }
  return *vehicle_heartbeats >= 3;
}

struct Recorded {
  std::string topic;
  std::string direction;
  std::uint64_t log_ns;
  std::string data;
};

std::vector<Recorded> read_recording(const std::string& path, bool* complete) {
  mcap::Reader r(path);
  std::vector<Recorded> out;
  mcap::Message m;
  while (r.next(&m)) {
    const auto& ch = r.channels().at(m.channel_id);
    out.push_back({ch.topic, ch.metadata.count("direction") ? ch.metadata.at("direction") : "",
                   m.log_time_ns, m.data});
  }
  *complete = r.complete();
  EXPECT_EQ(r.error(), "");
  return out;
}

}  // namespace

// Every message the gateway bridges, both directions, is in its MCAP file with
// its receive time and schema; the file reads back with our reader and with
// the independent @mcap/core reader (installed by ./triton setup).
TEST(GatewayRecording, EveryBridgedMessageRecordedAndReadByMcapCore) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  const std::string path = dir + "/run/surface.mcap";
  auto args = gateway_args(v, tlm, cmd);
  args.insert(args.end(), {"--record", path});
  const double t0 = WallClock().now_s();
  Subprocess gw(args, dir + "/gateway.log");

  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  int vehicle_hb = 0;
  std::multiset<std::string> nav_seen;
  int frames_seen = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    vehicle_hb += h.process() == "triton-vehicle" ? 1 : 0;
  });
  sub.on(msg::topics::kNavState,
         [&](const telemetry::NavState& n) { nav_seen.insert(n.SerializeAsString()); });
  sub.on(msg::topics::kCameraFrame, [&](const telemetry::CameraFrame&) { ++frames_seen; });
  sub.connect(tlm);
  ASSERT_TRUE(wait_bridged(v, sub, &vehicle_hb)) << slurp(dir + "/gateway.log");

  // Vehicle -> surface: 300 nav states and 10 camera frames of 64 kB.
  std::vector<std::string> nav_sent;
  std::vector<std::string> frames_sent;
  for (int i = 0; i < 300; ++i) {
    telemetry::NavState n;
    n.mutable_header()->set_seq(static_cast<unsigned>(i));
    n.mutable_header()->set_stamp_s(t0 + i * 0.01);
    n.mutable_p_w_b_m()->set_x(i * 0.5);
    nav_sent.push_back(n.SerializeAsString());
    v.pub.send_raw(msg::topics::kNavState.name, nav_sent.back());
    if (i % 30 == 0) {
      telemetry::CameraFrame f;
      f.mutable_header()->set_seq(static_cast<unsigned>(i));
      f.set_jpeg(std::string(65536, static_cast<char>('a' + i % 26)));
      frames_sent.push_back(f.SerializeAsString());
      v.pub.send_raw(msg::topics::kCameraFrame.name, frames_sent.back());
    }
  }
  // Surface -> vehicle: a command, answered by the vehicle.
  msg::CommandClient client(ctx, cmd, "alice");
  auto c = client.make(t0);
  c.mutable_ping();
  ASSERT_TRUE(client.send(c));
  std::optional<cmd::Ack> ack;
  const double deadline = monotonic_s() + 10;
  while ((!ack || nav_seen.size() < nav_sent.size()) && monotonic_s() < deadline) {
    v.answer();
    if (!ack)
      ack = client.receive(std::chrono::milliseconds(20));
    sub.poll(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->result(), cmd::RESULT_DONE);
  ASSERT_EQ(nav_seen.size(), nav_sent.size());
  EXPECT_EQ(gw.stop(), 0);
  const double t1 = WallClock().now_s();
  const std::string log = slurp(dir + "/gateway.log");
  EXPECT_NE(log.find("recording to " + path), std::string::npos) << log;

  // Our reader.
  bool complete = false;
  const auto rec = read_recording(path, &complete);
  EXPECT_TRUE(complete);
  std::multiset<std::string> nav_rec;
  std::multiset<std::string> frames_rec;
  std::vector<std::string> commands;
  std::vector<std::string> acks;
  for (const auto& r : rec) {
    EXPECT_GE(r.log_ns, mcap::to_ns(t0) - 1000000);
    EXPECT_LE(r.log_ns, mcap::to_ns(t1) + 1000000);
    if (r.topic == "tlm.nav") {
      EXPECT_EQ(r.direction, "vehicle->surface");
      nav_rec.insert(r.data);
    } else if (r.topic == "tlm.camera") {
      frames_rec.insert(r.data);
    } else if (r.topic == "surface.cmd") {
      EXPECT_EQ(r.direction, "surface->vehicle");
      commands.push_back(r.data);
    } else if (r.topic == "tlm.ack") {
      acks.push_back(r.data);
    }
  }
  EXPECT_EQ(nav_rec, std::multiset<std::string>(nav_sent.begin(), nav_sent.end()));
  EXPECT_EQ(frames_rec, std::multiset<std::string>(frames_sent.begin(), frames_sent.end()));
  ASSERT_EQ(commands.size(), 1U);
  cmd::Command rc;
  ASSERT_TRUE(rc.ParseFromString(commands[0]));
  EXPECT_EQ(rc.command_id(), c.command_id());
  ASSERT_EQ(acks.size(), 1U);
  cmd::Ack ra;
  ASSERT_TRUE(ra.ParseFromString(acks[0]));
  EXPECT_EQ(ra.command_id(), c.command_id());
  EXPECT_EQ(ra.result(), cmd::RESULT_DONE);

  // The independent reader: every message, same topic, time and bytes.
  const std::string mcap_core =
      triton::test::source_dir() + "/.deps/npm/node_modules/@mcap/core/package.json";
  if (!std::ifstream(mcap_core)) {
    GTEST_SKIP() << "@mcap/core not installed (./triton setup installs it into .deps/npm)";
  }
  std::string out;
  ASSERT_EQ(run_capture({"/usr/bin/env",
                         "NODE_PATH=" + triton::test::source_dir() + "/.deps/npm/node_modules",
                         "node", triton::test::source_dir() + "/tests/shared/mcap_dump.js", path},
                        &out, 60),
            0)
      << out;
  std::multiset<std::tuple<std::string, std::uint64_t, std::string>> ours;
  for (const auto& r : rec)
    ours.insert({r.topic, r.log_ns, hex(r.data)});
  std::multiset<std::tuple<std::string, std::uint64_t, std::string>> theirs;
  // Lines are flat JSON objects written by mcap_dump.js: string fields are
  // found by name (std::regex recurses too deep on the long hex strings).
  auto field = [](const std::string& l, const std::string& key) {
    const std::string k = "\"" + key + "\":";
    auto at = l.find(k);
    if (at == std::string::npos)
      return std::string();
    at += k.size();
    if (l[at] == '"') {
      const auto end = l.find('"', at + 1);
      return l.substr(at + 1, end - at - 1);
    }
    const auto end = l.find_first_of(",}", at);
    return l.substr(at, end - at);
  };
  std::istringstream lines(out);
  std::string line;
  bool nav_schema = false;
  bool summary = false;
  while (std::getline(lines, line)) {
    if (line.rfind("{\"message\":", 0) == 0) {
      theirs.insert(
          {field(line, "topic"), std::stoull(field(line, "log_time")), field(line, "data_hex")});
    } else if (line.rfind("{\"schema\":", 0) == 0) {
      google::protobuf::FileDescriptorSet fds;
      EXPECT_TRUE(fds.ParseFromString(unhex(field(line, "data_hex")))) << field(line, "name");
      nav_schema = nav_schema || field(line, "name") == "triton.telemetry.NavState";
    } else if (line.rfind("{\"summary\":", 0) == 0) {
      summary = true;
      EXPECT_EQ(field(line, "messages"), std::to_string(rec.size()));
      EXPECT_EQ(field(line, "stream_messages"), std::to_string(rec.size()));
      EXPECT_EQ(field(line, "complete"), "true");
    }
  }
  EXPECT_TRUE(nav_schema);
  EXPECT_TRUE(summary) << out.substr(out.size() > 400 ? out.size() - 400 : 0);
  EXPECT_EQ(theirs.size(), ours.size());
  EXPECT_TRUE(theirs == ours);
}

// SIGKILL: the file has everything up to the last flush (at most a second old)
// and reads back without its summary.
TEST(GatewayRecording, KilledGatewayLosesAtMostTheLastSecond) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string path = dir + "/crash.mcap";
  auto args = gateway_args(v, tlm, tcp_port());
  args.insert(args.end(), {"--record", path});
  Subprocess gw(args, dir + "/gateway.log");
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  int vehicle_hb = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    vehicle_hb += h.process() == "triton-vehicle" ? 1 : 0;
  });
  sub.connect(tlm);
  ASSERT_TRUE(wait_bridged(v, sub, &vehicle_hb));
  std::set<std::string> sent;
  for (int i = 0; i < 100; ++i) {
    telemetry::NavState n;
    n.mutable_header()->set_seq(static_cast<unsigned>(1000 + i));
    sent.insert(n.SerializeAsString());
    v.pub.publish(msg::topics::kNavState, n);
  }
  // Within the flush period (1 s) plus slack, all of them are on disk.
  std::set<std::string> on_disk;
  bool complete = true;
  const double deadline = monotonic_s() + 5;
  while (on_disk.size() < sent.size() && monotonic_s() < deadline) {
    sub.poll(std::chrono::milliseconds(100));
    on_disk.clear();
    for (const auto& r : read_recording(path, &complete)) {
      if (r.topic == "tlm.nav")
        on_disk.insert(r.data);
    }
  }
  EXPECT_EQ(on_disk, sent);
  gw.signal(SIGKILL);
  EXPECT_TRUE(gw.wait(5).has_value());
  on_disk.clear();
  for (const auto& r : read_recording(path, &complete)) {
    if (r.topic == "tlm.nav")
      on_disk.insert(r.data);
  }
  EXPECT_FALSE(complete);  // no summary: it was killed
  EXPECT_EQ(on_disk, sent);
}

// A full disk (here the kernel's file size limit on the gateway process, which fails a write
// as a full disk does) stops the recording cleanly: the gateway keeps bridging, says so in its
// heartbeat (DEGRADED, with the reason) and its log, and the file ends readable and complete
// with the messages that reached the disk whole.
TEST(GatewayRecording, FullDiskStopsTheRecordingCleanlyAndRaisesTheHeartbeat) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string path = dir + "/full.mcap";
  constexpr std::size_t kLimit = 200000;
  auto args = gateway_args(v, tlm, tcp_port());
  // Flushed often, so that many chunks reach the disk before it is full.
  args.insert(args.end(), {"--record", path, "--set", "record_flush_s=0.05"});
  args.insert(args.begin(), {"/usr/bin/prlimit", "--fsize=" + std::to_string(kLimit), "--"});
  Subprocess gw(args, dir + "/gateway.log");
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  int vehicle_hb = 0;
  std::string alarm;
  int frames_relayed = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    vehicle_hb += h.process() == "triton-vehicle" ? 1 : 0;
    if (h.process() == "triton-gateway" && h.state() == telemetry::Heartbeat::STATE_DEGRADED)
      alarm = h.detail();
  });
  sub.on(msg::topics::kCameraFrame, [&](const telemetry::CameraFrame&) { ++frames_relayed; });
  sub.connect(tlm);
  ASSERT_TRUE(wait_bridged(v, sub, &vehicle_hb));
  std::vector<std::string> sent;
  const double deadline = monotonic_s() + 20;
  while (alarm.empty() && monotonic_s() < deadline) {
    telemetry::CameraFrame f;
    f.mutable_header()->set_seq(static_cast<unsigned>(sent.size()));
    f.set_jpeg(std::string(10000, static_cast<char>(sent.size() % 251)));
    sent.push_back(f.SerializeAsString());
    v.pub.publish(msg::topics::kCameraFrame, f);
    v.heartbeat();
    // About one frame per flush (record_flush_s 0.05 s), so they reach the disk chunk by chunk.
    const double next = monotonic_s() + 0.06;
    while (monotonic_s() < next && alarm.empty())
      sub.poll(std::chrono::milliseconds(10));
  }
  EXPECT_NE(alarm.find("recording stopped"), std::string::npos) << alarm;
  EXPECT_NE(alarm.find("File too large"), std::string::npos) << alarm;
  // Still bridging after the recording stopped.
  const int relayed_at_alarm = frames_relayed;
  for (int i = 0; i < 20; ++i) {
    telemetry::CameraFrame f;
    f.mutable_header()->set_seq(900000 + static_cast<unsigned>(i));
    v.pub.publish(msg::topics::kCameraFrame, f);
    v.heartbeat();
    sub.poll(std::chrono::milliseconds(20));
  }
  EXPECT_GT(frames_relayed, relayed_at_alarm);
  EXPECT_EQ(gw.stop(), 0);

  bool complete = false;
  std::size_t kept = 0;
  for (const auto& r : read_recording(path, &complete)) {
    if (r.topic != "tlm.camera")
      continue;
    ASSERT_LT(kept, sent.size());
    EXPECT_EQ(r.data, sent[kept]) << "frame " << kept;
    ++kept;
  }
  EXPECT_TRUE(complete);
  EXPECT_GT(kept, 5U);
  EXPECT_LT(kept, sent.size());
  EXPECT_LE(std::filesystem::file_size(path), kLimit);
  const std::string log = slurp(dir + "/gateway.log");
  EXPECT_NE(log.find("triton-gateway: recording stopped: '" + path), std::string::npos) << log;
  EXPECT_NE(log.find("messages not recorded"), std::string::npos) << log;
}

// ---------------------------------------------------------------------------
// The acoustic link with real processes: triton-modem-emu between the real
// gateway and the test, which plays the vehicle (its tether sockets, and its
// modem end running the vehicle's link component, vehicle/link).

namespace {

struct VehicleSide {
  // Shared with the test thread.
  std::atomic<bool> tether{true};  // heartbeats and tether answers on/off
  // With the tether cut: commands already on their way still run, their acks are lost (the
  // cut came between delivery and answer); false: they are lost before reaching the vehicle.
  std::atomic<bool> cut_loses_acks_only{false};
  // Heading-prior commands executed, by the command's index (its yaw in 2 pi / 4096 steps),
  // over both links: a command run twice, once per link, shows here.
  std::map<long, int> executed_by_index;
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::map<std::string, int> tether_executed;    // by client command id
  std::map<std::string, int> acoustic_executed;  // by acoustic command id
  std::uint64_t link_pings = 0;                  // the gateway's tether link checks
  std::uint64_t replayed = 0;
  std::uint64_t status_sent = 0;
  std::vector<hw::UsblFix> fixes;  // delivered to the "EKF"
  link::EndpointCounts counts;
  std::atomic<bool> modem_connected{false};
};

constexpr double kPriorStep = 2 * M_PI / 4096;  // the acoustic frame's heading quantum
long prior_index(const cmd::Command& c) {
  return std::lround(c.set_panel_heading_prior().yaw_w_p_rad() / kPriorStep);
}

// A command on the tether, run as the vehicle runs it: once per (issuer, id); a resend gets
// the first answer again, marked duplicate.
cmd::Ack tether_execute(VehicleSide* vs, const cmd::Command& c, double now) {
  std::lock_guard<std::mutex> l(vs->mu);
  cmd::Ack a = msg::ack_for(c, cmd::RESULT_DONE, "", now, "test-vehicle");
  if (c.issuer() == msg::kLinkPingIssuer) {
    ++vs->link_pings;
    return a;
  }
  if (vs->tether_executed[c.command_id()]++ > 0 && c.has_set_panel_heading_prior()) {
    a.set_duplicate(true);
    return a;
  }
  if (c.has_set_panel_heading_prior())
    ++vs->executed_by_index[prior_index(c)];
  return a;
}

void run_vehicle(VehicleSide* vs, TetherVehicle* v, const config::VehicleLinkConfig& lcfg) {
  // The vehicle node's acoustic side: the helper the vehicle shell uses.
  link::VehicleAcousticPort port(lcfg);
  double next_hb = 0;
  double next_status = 0;
  while (!vs->stop) {
    const double now = WallClock().now_s();
    if (vs->tether) {
      if (monotonic_s() >= next_hb) {
        v->heartbeat();
        next_hb = monotonic_s() + 0.1;
      }
      while (auto r = v->cmd.receive())
        v->cmd.reply(r->identity, tether_execute(vs, r->command, now));
    } else if (vs->cut_loses_acks_only) {
      while (auto r = v->cmd.receive())
        tether_execute(vs, r->command, now);  // runs; its answer is lost with the cable
    } else {
      // Cable cut: whatever reaches the tether socket is lost.
      while (v->cmd.receive()) {
      }
    }
    const acoustic::LinkClock link_clock{monotonic_s(), now};
    port.poll(
        now, link_clock,
        [&](const cmd::Command& c) {
          {
            std::lock_guard<std::mutex> l(vs->mu);
            ++vs->acoustic_executed[c.command_id()];
            if (c.has_set_panel_heading_prior())
              ++vs->executed_by_index[prior_index(c)];
          }
          cmd::Ack a;
          a.set_command_id(c.command_id());
          a.set_sequence(c.sequence());
          a.set_issuer(c.issuer());
          a.set_result(cmd::RESULT_DONE);
          a.mutable_header()->set_stamp_s(now);
          port.ack(a, link_clock.pace_s);
        },
        [&](const hw::UsblFix& f) {
          std::lock_guard<std::mutex> l(vs->mu);
          vs->fixes.push_back(f);
        });
    {
      std::lock_guard<std::mutex> l(vs->mu);
      vs->replayed = port.endpoint().verifier_counts().replayed;
      vs->counts = port.endpoint().counts();
      vs->modem_connected = port.connected();
    }
    if (port.connected() && monotonic_s() >= next_status) {
      acoustic::VehicleStatus st;
      st.mission.set_phase(telemetry::PHASE_APPROACH);
      st.nav.mutable_header()->set_stamp_s(now);
      st.nav.mutable_p_w_b_m()->set_x(42.0);
      port.status(st, link_clock.pace_s);
      next_status = monotonic_s() + 1.0;
      std::lock_guard<std::mutex> l(vs->mu);
      ++vs->status_sent;
    }
    tcp::wait_readable(-1, 5);
  }
}

// The link `name` is up in the last LinkStatus seen (false before any).
bool is_up(const std::optional<telemetry::LinkStatus>& links, const std::string& name) {
  if (!links)
    return false;
  for (const auto& l : links->links()) {
    if (l.name() == name)
      return l.up();
  }
  return false;
}

// Poll sub until cond() or timeout_s (wall clock); cond() at the end.
bool poll_until(msg::Subscriber& sub, const std::function<bool()>& cond, double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (!cond() && monotonic_s() < deadline)
    sub.poll(std::chrono::milliseconds(50));
  return cond();
}

// Fresh acoustic HMAC keys, one per node, from the real triton-keygen: BASE_surface.key and
// BASE_vehicle.key.
bool make_acoustic_key(const std::string& base) {
  std::string out;
  return run_capture({bin("triton-keygen"), "--acoustic", base + "_surface.key"}, &out) == 0 &&
         run_capture({bin("triton-keygen"), "--acoustic", base + "_vehicle.key"}, &out) == 0;
}

config::VehicleLinkConfig vehicle_link(const std::string& modem_ep,
                                       const config::AcousticConfig& acfg,
                                       const std::string& key_path, const std::string& state) {
  config::VehicleLinkConfig c;
  c.set_modem_connect(modem_ep);
  *c.mutable_acoustic() = acfg;
  c.mutable_acoustic()->mutable_auth()->set_surface_key_file(key_path + "_surface.key");
  c.mutable_acoustic()->mutable_auth()->set_vehicle_key_file(key_path + "_vehicle.key");
  c.set_state_path(state);
  return c;
}

}  // namespace

// The tether is up only when the vehicle is heard AND its command port is connected: after a
// restart the telemetry can be back before the command connection is (contract.python once got
// "vehicle not reachable on the tether" after tlm.link had said up).
TEST(GatewayTether, VehicleHeardButItsCommandPortUnconnectedIsNotUp) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  zmq::context_t vctx(1);
  const std::string vtlm = tcp_port(), vcmd = tcp_port(), tlm = tcp_port(), cmd = tcp_port();
  msg::Publisher vehicle_pub(vctx, vtlm);  // the vehicle's telemetry, but no command port yet
  Subprocess gw({bin("triton-gateway"), "--set", "require_control=false", "--set",
                 "vehicle_telemetry_connect=" + vtlm, "--set", "vehicle_command_connect=" + vcmd,
                 "--set", "client_telemetry_bind=" + tlm, "--set", "client_command_bind=" + cmd,
                 "--set", "heartbeat.period_s=0.1"},
                dir + "/gateway.log");
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::optional<telemetry::LinkStatus> links;
  std::string gateway_detail;
  int vehicle_heartbeats = 0;
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& hb) {
    if (hb.process() == "triton-gateway")
      gateway_detail = hb.detail();
    else
      ++vehicle_heartbeats;
  });
  sub.connect(tlm);
  auto tether_up = [&] {
    if (!links)
      return false;
    for (const auto& l : links->links()) {
      if (l.name() == "tether")
        return l.up();
    }
    return false;
  };
  std::uint32_t seq = 0;
  // Keep the vehicle's heartbeats coming while waiting for cond.
  auto beat_until = [&](const std::function<bool()>& cond, double timeout_s) {
    const double deadline = monotonic_s() + timeout_s;
    while (!cond() && monotonic_s() < deadline) {
      vehicle_pub.publish(msg::topics::kHeartbeat, vehicle_heartbeat(++seq));
      sub.poll(std::chrono::milliseconds(50));
    }
    return cond();
  };
  const std::string half_up = "vehicle heard, but its command port is not connected";
  ASSERT_TRUE(beat_until([&] { return vehicle_heartbeats >= 3 && gateway_detail == half_up; }, 15))
      << "gateway heartbeat detail '" << gateway_detail << "'\n"
      << slurp(dir + "/gateway.log");
  links.reset();
  ASSERT_TRUE(beat_until([&] { return links.has_value(); }, 5));
  EXPECT_FALSE(tether_up()) << "heard is not enough: commands could not reach the vehicle";

  msg::CommandClient client(ctx, cmd, "alice");
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 2;
  opt.retries = 2;
  auto c = client.make(WallClock().now_s());
  c.mutable_ping();
  auto ack = client.request(c, opt);
  ASSERT_TRUE(ack.has_value());
  EXPECT_EQ(ack->result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_NE(ack->reason().find("not reachable on the tether"), std::string::npos) << ack->reason();

  // The command port comes up: the tether is up, and a command gets through at once.
  msg::CommandServer vehicle_cmd(vctx, vcmd);
  ASSERT_TRUE(beat_until([&] { return tether_up() && gateway_detail.empty(); }, 15));
  auto c2 = client.make(WallClock().now_s());
  c2.mutable_ping();
  client.send(c2);
  std::optional<msg::CommandServer::Request> got;
  beat_until(
      [&] {
        while (auto r = vehicle_cmd.receive()) {
          if (r->command.command_id() == c2.command_id())
            got = r;
          else if (r->command.issuer() == msg::kLinkPingIssuer)
            vehicle_cmd.reply(r->identity, msg::ack_for(r->command, cmd::RESULT_DONE, "", 0, "v"));
        }
        return got.has_value();
      },
      10);
  ASSERT_TRUE(got.has_value()) << "the command was not forwarded once the tether was up";
  vehicle_cmd.reply(got->identity, msg::ack_for(got->command, cmd::RESULT_DONE, "", 0, "v"));
  std::optional<cmd::Ack> done;
  for (int i = 0; i < 100 && !(done && done->command_id() == c2.command_id()); ++i)
    done = client.receive(std::chrono::milliseconds(50));
  ASSERT_TRUE(done.has_value());
  EXPECT_EQ(done->result(), cmd::RESULT_DONE);
}

// A command the vehicle receives but never answers (it ran, or not: the answer is lost) is
// reported by the gateway as UNKNOWN at command_timeout_s, not FAILED; triton-ctl says
// "outcome unknown" and exits 4, distinct from a refusal (1) and from no answer at all (3).
TEST(GatewayTether, AnUnansweredCommandIsOutcomeUnknownAndCtlExits4) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string cmd_ep = tcp_port();
  auto args = gateway_args(v, tlm, cmd_ep);
  args.insert(args.end(), {"--set", "command_timeout_s=0.5"});
  Subprocess gw(args, dir + "/gateway.log");
  std::atomic<bool> stop{false};
  std::atomic<int> received{0};
  std::thread vehicle([&] {  // heartbeats on; commands taken in and never answered
    while (!stop) {
      v.heartbeat();
      while (auto r = v.cmd.receive()) {
        if (r->command.issuer() != msg::kLinkPingIssuer)
          ++received;
      }
      tcp::wait_readable(-1, 50);
    }
  });
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  int vehicle_hb = 0;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    vehicle_hb += h.process() == "triton-vehicle" ? 1 : 0;
  });
  sub.connect(tlm);
  ASSERT_TRUE(poll_until(
      sub, [&] { return vehicle_hb >= 3; }, 15));
  std::string out;
  const int rc =
      run_capture({bin("triton-ctl"), "--set", "gateway_telemetry_connect=" + tlm, "--set",
                   "gateway_command_connect=" + cmd_ep, "--set", "ack_timeout_s=3", "ping"},
                  &out, 30);
  stop = true;
  vehicle.join();
  EXPECT_EQ(rc, 4) << out;
  EXPECT_NE(out.find("UNKNOWN"), std::string::npos) << out;
  EXPECT_NE(out.find("may or may not have run"), std::string::npos) << out;
  EXPECT_EQ(received, 1);  // sent once: the gateway did not resend it
  EXPECT_EQ(gw.stop(), 0);
}

// The gateway's answered memory survives a SIGKILL (answered_path): a command answered before
// the kill, resent with the same id to the restarted gateway, is answered from the file,
// duplicate, and never reaches the vehicle a second time.
TEST(GatewayTether, AResendAfterAGatewayRestartIsAnsweredFromItsFileNotSentAgain) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string cmd_ep = tcp_port();
  auto args = gateway_args(v, tlm, cmd_ep);
  args.insert(args.end(), {"--set", "answered_path=" + dir + "/var/answered"});
  std::atomic<bool> stop{false};
  std::atomic<int> received{0};
  std::thread vehicle([&] {
    while (!stop) {
      v.heartbeat();
      received += v.answer();
      tcp::wait_readable(-1, 20);
    }
  });
  zmq::context_t ctx(1);
  msg::CommandClient client(ctx, cmd_ep, "alice");
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 1;
  opt.retries = 20;
  auto gw = std::make_unique<Subprocess>(args, dir + "/gateway.log");
  auto c = client.make(WallClock().now_s());
  c.mutable_set_step_mode()->set_enabled(true);
  const auto first = client.request(c, opt);
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->result(), cmd::RESULT_DONE) << first->reason();
  EXPECT_FALSE(first->duplicate());
  EXPECT_EQ(received, 1);
  gw->signal(SIGKILL);
  ASSERT_TRUE(gw->wait(5).has_value());

  gw = std::make_unique<Subprocess>(args, dir + "/gateway2.log");
  const auto again = client.request(c, opt);  // the same id, as a retry across the restart
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->result(), cmd::RESULT_DONE);
  EXPECT_TRUE(again->duplicate());
  auto fresh = client.make(WallClock().now_s());
  fresh.mutable_set_step_mode()->set_enabled(false);
  const auto next = client.request(fresh, opt);
  ASSERT_TRUE(next.has_value());
  EXPECT_FALSE(next->duplicate());
  stop = true;
  vehicle.join();
  EXPECT_EQ(received, 2) << "the resend reached the vehicle";
  EXPECT_EQ(gw->stop(), 0);
  const std::string log = slurp(dir + "/gateway2.log");
  EXPECT_NE(log.find("answered commands " + dir + "/var/answered: 1 restored"), std::string::npos)
      << log;
}

// The gateway's answers as another language's client sees them: a malformed frame is answered
// at once with what is wrong; every answer of the gateway's own (malformed, not reachable,
// authority) is also on tlm.ack, stamped with wall time, source triton-gateway and a sequence
// that counts up; LinkStatus.clients counts the connected watchers; the vehicle's mission
// status carries the operator in control, and the vehicle's own acks pass unchanged.
TEST(GatewayProtocol, EveryAnswerOnTlmAckStampedMalformedFramesAnsweredControllerShown) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  TetherVehicle v;
  const std::string tlm = tcp_port();
  const std::string cmd_ep = tcp_port();
  Subprocess gw(gateway_args(v, tlm, cmd_ep), dir + "/gateway.log");
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx), second(ctx);
  std::vector<cmd::Ack> on_tlm;
  std::optional<telemetry::LinkStatus> links;
  std::optional<telemetry::MissionStatus> mission;
  int vehicle_hb = 0;
  sub.on(msg::topics::kAck, [&](const cmd::Ack& a) { on_tlm.push_back(a); });
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) { mission = m; });
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    vehicle_hb += h.process() == "triton-vehicle" ? 1 : 0;
  });
  sub.connect(tlm);
  second.connect(tlm);
  // cond() is called once per round (it may consume what it waits for).
  auto poll_until = [&](const std::function<bool()>& cond, double timeout_s, bool beat) {
    const double deadline = monotonic_s() + timeout_s;
    while (monotonic_s() < deadline) {
      if (cond())
        return true;
      if (beat)
        v.heartbeat();
      v.answer();
      sub.poll(std::chrono::milliseconds(20));
      second.poll(std::chrono::milliseconds(0));
    }
    return false;
  };
  EXPECT_TRUE(poll_until([&] { return links && links->clients() == 2; }, 10, false))
      << (links ? links->clients() : 0) << " clients";

  // A raw DEALER, as a client in another language would be.
  zmq::socket_t dealer(ctx, zmq::socket_type::dealer);
  dealer.connect(cmd_ep);
  auto read_answer = [&](int tries = 300) -> std::optional<cmd::Ack> {
    for (int i = 0; i < tries; ++i) {
      zmq::pollitem_t it{dealer.handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&it, 1, std::chrono::milliseconds(10));
      zmq::message_t kind, payload;
      if (!dealer.recv(kind, zmq::recv_flags::dontwait))
        continue;
      if (!kind.more() || !dealer.recv(payload))
        return std::nullopt;
      cmd::Ack a;
      if (kind.to_string() != "ack" || !a.ParseFromString(payload.to_string()))
        return std::nullopt;
      return a;
    }
    return std::nullopt;
  };
  auto send_command = [&](const cmd::Command& c) {
    dealer.send(zmq::str_buffer("cmd"), zmq::send_flags::sndmore);
    dealer.send(zmq::buffer(c.SerializeAsString()));
  };
  const double t0 = WallClock().now_s();
  dealer.send(zmq::str_buffer("junk"));  // one frame
  auto malformed = read_answer();
  ASSERT_TRUE(malformed.has_value()) << "no answer to a malformed frame";
  EXPECT_EQ(malformed->result(), cmd::RESULT_DENIED);
  EXPECT_EQ(malformed->reason(),
            "malformed command: a command is 2 frames (kind \"cmd\", payload), got 1");
  cmd::Command start;
  start.set_command_id("p-1");
  start.set_issuer("alice");
  start.set_sequence(1);
  start.mutable_start();
  send_command(start);  // the vehicle is not up on the tether yet
  auto unreachable = read_answer();
  ASSERT_TRUE(unreachable.has_value());
  EXPECT_EQ(unreachable->result(), cmd::RESULT_TEMPORARILY_REJECTED);
  EXPECT_NE(unreachable->reason().find("vehicle not reachable"), std::string::npos);
  for (const auto* a : {&*malformed, &*unreachable}) {
    EXPECT_EQ(a->header().source(), "triton-gateway");
    EXPECT_GE(a->header().stamp_s(), t0 - 1);
    EXPECT_LE(a->header().stamp_s(), WallClock().now_s() + 1);
  }
  EXPECT_GT(unreachable->header().seq(), malformed->header().seq());
  EXPECT_GT(malformed->header().seq(), 0U);
  ASSERT_TRUE(poll_until([&] { return on_tlm.size() >= 2; }, 5, false));
  EXPECT_EQ(on_tlm[0].reason(), malformed->reason());
  EXPECT_EQ(on_tlm[1].command_id(), "p-1");
  EXPECT_EQ(on_tlm[1].header().seq(), unreachable->header().seq());

  // Control taken (plain loopback: the issuer names the operator), then the vehicle up.
  cmd::Command take;
  take.set_command_id("p-2");
  take.set_issuer("alice");
  take.mutable_request_control();
  send_command(take);
  auto took = read_answer();
  ASSERT_TRUE(took.has_value());
  EXPECT_EQ(took->result(), cmd::RESULT_DONE);
  ASSERT_TRUE(wait_bridged(v, sub, &vehicle_hb));
  telemetry::MissionStatus st;
  st.set_phase(telemetry::PHASE_IDLE);
  mission.reset();
  ASSERT_TRUE(poll_until(
      [&] {
        v.pub.publish(msg::topics::kMissionStatus, st);
        return mission.has_value();
      },
      5, true));
  EXPECT_EQ(mission->controller(), "alice");
  EXPECT_EQ(mission->phase(), telemetry::PHASE_IDLE);
  // A command the vehicle answers: its ack passes as the vehicle stamped it.
  start.set_command_id("p-3");
  send_command(start);
  std::optional<cmd::Ack> done;
  ASSERT_TRUE(poll_until(
      [&] {
        done = read_answer(2);
        return done.has_value();
      },
      10, true));
  EXPECT_EQ(done->result(), cmd::RESULT_DONE);
  EXPECT_EQ(done->header().source(), "test-vehicle");
  ASSERT_TRUE(
      poll_until([&] { return !on_tlm.empty() && on_tlm.back().command_id() == "p-3"; }, 5, true));
  EXPECT_EQ(on_tlm.back().header().source(), "test-vehicle");
  EXPECT_EQ(gw.stop(), 0);
  EXPECT_NE(slurp(dir + "/gateway.log").find("malformed command from a client"), std::string::npos);
}

// Tether up -> tether cut (the acoustic link carries commands and status, at
// 30 % frame loss; the gateway is SIGKILLed and restarted in the middle) ->
// tether back. Every command is acknowledged DONE once and executed once.
TEST(GatewayAcoustic, TetherDropFallsBackToAcousticThroughARestartAndBackNothingLost) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  const std::string key_path = dir + "/acoustic";
  ASSERT_TRUE(make_acoustic_key(key_path));
  const std::string modem_s = tcp_port();
  const std::string modem_v = tcp_port();
  const std::string emu_settings =
      "emulator { bit_rate_bps: 2000 base_loss: 0.3 loss_per_km: 0 modem_retries: 1 seed: 5 }";
  Subprocess emu({bin("triton-modem-emu"), "--set", "surface_listen=" + modem_s, "--set",
                  "vehicle_listen=" + modem_v, "--set", "range_m=100", "--set",
                  "emulator.bit_rate_bps=2000", "--set", "emulator.base_loss=0.3", "--set",
                  "emulator.loss_per_km=0", "--set", "emulator.modem_retries=1"},
                 dir + "/emu.log");
  auto acfg = triton::config::parse<config::AcousticConfig>(
      emu_settings + " link { retry_interval_s: 1.5 command_ttl_s: 60 }", "test");

  TetherVehicle v;
  VehicleSide vs;
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  auto args = gateway_args(v, tlm, cmd);
  args.insert(args.end(),
              {"--set", "acoustic_modem_connect=" + modem_s, "--set",
               "acoustic.auth.surface_key_file=" + key_path + "_surface.key", "--set",
               "acoustic.auth.vehicle_key_file=" + key_path + "_vehicle.key", "--set",
               "acoustic.link.retry_interval_s=1.5", "--set",
               "acoustic_state_path=" + dir + "/acoustic.state", "--record", dir + "/surface.mcap",
               // No keep-alive pings: every acoustic command here is the client's.
               "--set", "acoustic_keepalive_s=0"});
  auto gw = std::make_unique<Subprocess>(args, dir + "/gateway.log");
  std::thread vehicle(run_vehicle, &vs, &v,
                      vehicle_link(modem_v, acfg, key_path, dir + "/vehicle.state"));

  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::atomic<int> acoustic_status{0};
  std::optional<telemetry::LinkStatus> links;
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) {
    acoustic_status += m.header().source() == "acoustic" ? 1 : 0;
  });
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.connect(tlm);
  auto link_up = [&](const std::string& name) { return is_up(links, name); };
  auto wait_for = [&](const std::function<bool()>& cond, double timeout_s) {
    return poll_until(sub, cond, timeout_s);
  };
  msg::CommandClient client(ctx, cmd, "alice");
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 45;  // the acoustic link retries by itself within its TTL
  opt.retries = 0;
  std::vector<std::string> ids;
  auto command = [&](const char* what) {
    auto c = client.make(WallClock().now_s());
    c.mutable_ping();
    ids.push_back(c.command_id());
    auto ack = client.request(c, opt);
    EXPECT_TRUE(ack.has_value()) << what;
    if (ack) {
      EXPECT_EQ(ack->result(), cmd::RESULT_DONE) << what << ": " << ack->reason();
      EXPECT_FALSE(ack->duplicate()) << what;
    }
  };

  // 1. Tether up.
  ASSERT_TRUE(wait_for([&] { return link_up("tether"); }, 15)) << slurp(dir + "/gateway.log");
  command("tether 1");
  command("tether 2");
  // 2. Cable cut: the gateway falls back to the acoustic link.
  vs.tether = false;
  ASSERT_TRUE(wait_for([&] { return links && !link_up("tether"); }, 10));
  command("acoustic 1");
  command("acoustic 2");
  EXPECT_TRUE(wait_for([&] { return link_up("acoustic") && acoustic_status > 0; }, 20))
      << "no acoustic status reached the console";
  // 3. The gateway dies mid-mission and comes back (state file: counter and sequence).
  gw->signal(SIGKILL);
  ASSERT_TRUE(gw->wait(5).has_value());
  gw = std::make_unique<Subprocess>(args, dir + "/gateway2.log");
  links.reset();
  // Back on its modem and hearing the vehicle's status frames again.
  ASSERT_TRUE(wait_for([&] { return link_up("acoustic"); }, 15));
  command("acoustic after restart 1");
  command("acoustic after restart 2");
  // 4. Tether back.
  vs.tether = true;
  ASSERT_TRUE(wait_for([&] { return link_up("tether"); }, 15));
  command("tether 3");

  EXPECT_EQ(gw->stop(), 0);
  vs.stop = true;
  vehicle.join();
  EXPECT_EQ(emu.stop(), 0);
  std::lock_guard<std::mutex> l(vs.mu);
  EXPECT_EQ(vs.tether_executed.size(), 3U);
  for (const auto& [id, n] : vs.tether_executed)
    EXPECT_EQ(n, 1) << id;
  EXPECT_EQ(vs.acoustic_executed.size(), 4U);  // four distinct acoustic commands
  for (const auto& [id, n] : vs.acoustic_executed)
    EXPECT_EQ(n, 1) << id;
  // (Replays the vehicle counted are the modem-level duplicates a lost modem ack causes;
  // had the restarted gateway reused counters, its commands would not have executed.)
  const std::string log2 = slurp(dir + "/gateway2.log");
  EXPECT_NE(log2.find("acoustic state restored"), std::string::npos) << log2;
  EXPECT_NE(slurp(dir + "/emu.log").find("frames sent"), std::string::npos)
      << slurp(dir + "/emu.log");
}

// The tether flaps: cut for 3 s, back for 3 s, for about 40 s, the cut falling between a
// command's delivery and its answer (it ran, its ack is lost). A client sends one command
// after another, resending each (same id) every 2 s until it has a final answer, as
// triton-ctl and the console do. No command is lost (each gets a final answer) and none runs
// twice, on one link or across the two: a resend of a command in flight on the cut tether is
// held for the tether's answer, one the acoustic link carries stays on it, and one already
// answered is answered again from the gateway's memory.
TEST(GatewayAcoustic, TetherFlappingForFortySecondsNoCommandRunsTwiceOrIsLost) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  const std::string key_path = dir + "/acoustic";
  ASSERT_TRUE(make_acoustic_key(key_path));
  const std::string modem_s = tcp_port();
  const std::string modem_v = tcp_port();
  Subprocess emu({bin("triton-modem-emu"), "--set", "surface_listen=" + modem_s, "--set",
                  "vehicle_listen=" + modem_v, "--set", "range_m=100", "--set",
                  "emulator.bit_rate_bps=4000", "--set", "emulator.base_loss=0.1", "--set",
                  "emulator.loss_per_km=0", "--set", "emulator.modem_retries=1"},
                 dir + "/emu.log");
  auto acfg = triton::config::parse<config::AcousticConfig>(
      "emulator { bit_rate_bps: 4000 base_loss: 0.1 loss_per_km: 0 modem_retries: 1 seed: 7 }"
      " link { retry_interval_s: 1.0 command_ttl_s: 60 }",
      "test");
  TetherVehicle v;
  VehicleSide vs;
  vs.cut_loses_acks_only = true;
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  auto args = gateway_args(v, tlm, cmd);
  args.insert(args.end(), {"--set", "acoustic_modem_connect=" + modem_s, "--set",
                           "acoustic.auth.surface_key_file=" + key_path + "_surface.key", "--set",
                           "acoustic.auth.vehicle_key_file=" + key_path + "_vehicle.key", "--set",
                           "acoustic.link.retry_interval_s=1.0", "--set",
                           "acoustic_state_path=" + dir + "/acoustic.state", "--set",
                           "acoustic_keepalive_s=0", "--set", "command_timeout_s=10"});
  Subprocess gw(args, dir + "/gateway.log");
  std::thread vehicle(run_vehicle, &vs, &v,
                      vehicle_link(modem_v, acfg, key_path, dir + "/vehicle.state"));
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::optional<telemetry::LinkStatus> links;
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.connect(tlm);
  auto link_up = [&](const std::string& name) { return is_up(links, name); };
  ASSERT_TRUE(poll_until(
      sub, [&] { return link_up("tether") && link_up("acoustic"); }, 20))
      << slurp(dir + "/gateway.log");
  // The flapper.
  std::atomic<bool> done{false};
  std::atomic<int> flaps{0};
  std::thread flapper([&] {
    while (!done) {
      const double until = monotonic_s() + 3.0;
      while (!done && monotonic_s() < until)
        tcp::wait_readable(-1, 20);
      if (done)
        break;
      vs.tether = !vs.tether;
      ++flaps;
    }
    vs.tether = true;
  });
  msg::CommandClient client(ctx, cmd, "alice");
  msg::CommandClient::Options opt;
  opt.ack_timeout_s = 2;
  opt.retries = 40;
  opt.done_timeout_s = 10;
  std::map<long, cmd::Result> answered;
  std::map<cmd::Result, int> results;
  int lost = 0;
  const double t_end = monotonic_s() + 40;
  long index = 0;
  while (monotonic_s() < t_end) {
    ++index;
    auto c = client.make(WallClock().now_s());
    c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(static_cast<double>(index) * kPriorStep);
    c.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
    const auto ack = client.request(c, opt);
    if (!ack || !msg::is_final(ack->result())) {
      ++lost;
      continue;
    }
    answered[index] = ack->result();
    ++results[ack->result()];
  }
  done = true;
  flapper.join();
  // Let late frames settle before counting.
  poll_until(
      sub, [&] { return link_up("tether"); }, 10);
  EXPECT_EQ(gw.stop(), 0);
  vs.stop = true;
  vehicle.join();
  EXPECT_EQ(emu.stop(), 0);
  std::lock_guard<std::mutex> l(vs.mu);
  int twice = 0, done_not_run = 0;
  for (const auto& [i, r] : answered) {
    const int runs = vs.executed_by_index.count(i) ? vs.executed_by_index.at(i) : 0;
    twice += runs > 1 ? 1 : 0;
    done_not_run += (r == cmd::RESULT_DONE && runs != 1) ? 1 : 0;
  }
  std::ostringstream figures;
  figures << index << " commands over " << flaps << " tether flaps: " << lost << " lost, " << twice
          << " run twice, " << done_not_run << " answered DONE but not run once;";
  for (const auto& [r, n] : results)
    figures << " " << msg::result_name(r) << " " << n;
  std::cout << "link-flap soak: " << figures.str() << std::endl;
  EXPECT_GE(flaps, 10) << figures.str();
  EXPECT_GE(index, 20) << figures.str();
  EXPECT_EQ(lost, 0) << figures.str();
  EXPECT_EQ(twice, 0) << figures.str();
  EXPECT_EQ(done_not_run, 0) << figures.str();
  EXPECT_GT(results[cmd::RESULT_DONE], index / 2) << figures.str();
}

// The gateway's link checks, which the vehicle's link-loss failsafe relies on: a Ping on the
// tether every link_ping_period_s (answered by the vehicle, never shown to the clients, its
// round trip the tether latency in tlm.link), and with the tether cut and the operator quiet,
// a keep-alive Ping over the acoustic link every acoustic_keepalive_s.
TEST(GatewayAcoustic, LinkPingsOnTheTetherAndKeepAlivesOverAcousticWhenItIsCut) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  const std::string key_path = dir + "/acoustic";
  ASSERT_TRUE(make_acoustic_key(key_path));
  const std::string modem_s = tcp_port();
  const std::string modem_v = tcp_port();
  Subprocess emu({bin("triton-modem-emu"), "--set", "surface_listen=" + modem_s, "--set",
                  "vehicle_listen=" + modem_v, "--set", "range_m=100", "--set",
                  "emulator.base_loss=0", "--set", "emulator.loss_per_km=0"},
                 dir + "/emu.log");
  auto acfg = triton::config::parse<config::AcousticConfig>("", "test");
  TetherVehicle v;
  VehicleSide vs;
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  auto args = gateway_args(v, tlm, cmd);
  args.insert(args.end(), {"--set", "acoustic_modem_connect=" + modem_s, "--set",
                           "acoustic.auth.surface_key_file=" + key_path + "_surface.key", "--set",
                           "acoustic.auth.vehicle_key_file=" + key_path + "_vehicle.key", "--set",
                           "link_ping_period_s=0.2", "--set", "acoustic_keepalive_s=1"});
  Subprocess gw(args, dir + "/gateway.log");
  std::thread vehicle(run_vehicle, &vs, &v,
                      vehicle_link(modem_v, acfg, key_path, dir + "/vehicle.state"));
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::optional<telemetry::LinkStatus> links;
  int acks_seen = 0;
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.on(msg::topics::kAck, [&](const cmd::Ack&) { ++acks_seen; });
  sub.connect(tlm);
  // The tether's state as last published (up = false, latency 0 before any).
  auto tether = [&]() {
    telemetry::Link t;
    if (links)
      for (const auto& l : links->links())
        if (l.name() == "tether")
          t = l;
    return t;
  };
  auto wait_for = [&](const std::function<bool()>& cond, double timeout_s) {
    return poll_until(sub, cond, timeout_s);
  };
  auto pings = [&] {
    std::lock_guard<std::mutex> l(vs.mu);
    return vs.link_pings;
  };
  auto acoustic_pings = [&] {
    std::lock_guard<std::mutex> l(vs.mu);
    return vs.acoustic_executed.size();
  };
  // 1. Tether up: pings about every 0.2 s, and the tether's latency is their round trip.
  ASSERT_TRUE(wait_for([&] { return tether().up() && pings() >= 5; }, 15))
      << slurp(dir + "/gateway.log");
  ASSERT_TRUE(wait_for([&] { return tether().latency_s() > 0; }, 5));
  EXPECT_LT(tether().latency_s(), 1.0);
  EXPECT_EQ(acoustic_pings(), 0U);  // the tether is up: nothing needed over the water
  // 2. Tether cut, nobody commanding: keep-alive pings cross the acoustic link.
  vs.tether = false;
  ASSERT_TRUE(wait_for([&] { return links && !tether().up(); }, 10));
  EXPECT_TRUE(wait_for([&] { return acoustic_pings() >= 2; }, 20)) << slurp(dir + "/gateway.log");
  EXPECT_EQ(gw.stop(), 0);
  vs.stop = true;
  vehicle.join();
  EXPECT_EQ(emu.stop(), 0);
  std::lock_guard<std::mutex> l(vs.mu);
  EXPECT_TRUE(vs.tether_executed.empty());  // no link check passed for a client's command
  EXPECT_EQ(acks_seen, 0);                  // and none of their acks reached the clients
}

// The USBL relay end to end: the simulator's USBLLONG server -> the gateway
// (usbl_connect, parser) -> acoustic link (triton-modem-emu) -> the vehicle's
// endpoint, which hands hw::UsblFix to the EKF with the measurement time kept.
TEST(GatewayAcoustic, UsblFixesRelayedToTheVehicle) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  const std::string key_path = dir + "/acoustic";
  for (const std::string node : {"_surface.key", "_vehicle.key"}) {
    {
      std::ofstream k(key_path + node);
      k << "0f1e2d3c4b5a69788796a5b4c3d2e1f00f1e2d3c4b5a69788796a5b4c3d2e1f"
        << (node == "_surface.key" ? "0" : "1") << "\n";
    }
    ::chmod((key_path + node).c_str(), 0600);
  }
  const std::string modem_s = tcp_port();
  const std::string modem_v = tcp_port();
  Subprocess emu(
      {bin("triton-modem-emu"), "--set", "surface_listen=" + modem_s, "--set",
       "vehicle_listen=" + modem_v, "--set", "range_m=200", "--set", "emulator.bit_rate_bps=2000"},
      dir + "/emu.log");
  auto acfg = triton::config::parse<config::AcousticConfig>(
      "emulator { bit_rate_bps: 2000 } usbl { vehicle_address: 1 panel_address: 2 }", "test");
  config::SimVec3 head;
  head.set_x(-10);
  head.set_y(5);
  head.set_z(0.5);
  const std::string usbl_ep = tcp_port();
  sim::UsbllongServer head_out(usbl_ep, head, 1500);

  TetherVehicle v;
  VehicleSide vs;
  vs.tether = false;  // the vehicle is only on the acoustic link
  auto args = gateway_args(v, tcp_port(), tcp_port());
  args.insert(
      args.end(),
      {"--set", "acoustic_modem_connect=" + modem_s,
       "--set", "acoustic.auth.surface_key_file=" + key_path + "_surface.key",
       "--set", "acoustic.auth.vehicle_key_file=" + key_path + "_vehicle.key",
       "--set", "acoustic.usbl.vehicle_address=1",
       "--set", "acoustic.usbl.panel_address=2",
       "--set", "acoustic.usbl.head_n_m=-10",
       "--set", "acoustic.usbl.head_e_m=5",
       "--set", "acoustic.usbl.head_d_m=0.5",
       "--set", "usbl_connect=" + usbl_ep,
       "--set", "acoustic.usbl.max_clock_offset_s=0"});  // the simulator's head: simulated time
  Subprocess gw(args, dir + "/gateway.log");
  std::thread vehicle(run_vehicle, &vs, &v, vehicle_link(modem_v, acfg, key_path, ""));
  // Wait for the gateway to connect to the head, then emit fixes at the sim's measurement times.
  const double deadline = monotonic_s() + 15;
  while (head_out.clients() == 0 && monotonic_s() < deadline) {
    head_out.publish({}, 0);
    tcp::wait_readable(-1, 20);
  }
  ASSERT_EQ(head_out.clients(), 1U) << slurp(dir + "/gateway.log");
  // A modem with no host drops what it receives: wait for the vehicle's connection.
  while (!vs.modem_connected && monotonic_s() < deadline)
    tcp::wait_readable(-1, 20);
  ASSERT_TRUE(vs.modem_connected);
  const double t0 = WallClock().now_s();
  std::vector<hw::UsblFix> sent;
  for (int i = 0; i < 4; ++i) {
    hw::UsblFix f;
    f.mutable_header()->set_stamp_s(t0 + i * 0.5);
    f.set_transponder_id(i == 2 ? 2 : 1);
    f.mutable_p_w_m()->set_x(20.0 + i);
    f.mutable_p_w_m()->set_y(-7.0);
    f.mutable_p_w_m()->set_z(12.0);
    f.set_sigma_m(1.0);
    sent.push_back(f);
    head_out.publish({f}, t0 + i * 0.5 + 0.1);
  }
  const double until = monotonic_s() + 20;
  while (monotonic_s() < until) {
    {
      std::lock_guard<std::mutex> l(vs.mu);
      if (vs.fixes.size() >= sent.size())
        break;
    }
    tcp::wait_readable(-1, 50);
  }
  EXPECT_EQ(gw.stop(), 0);
  vs.stop = true;
  vehicle.join();
  emu.stop();
  std::lock_guard<std::mutex> l(vs.mu);
  // Each fix once (a modem-level duplicate is dropped by the endpoint), in order.
  ASSERT_EQ(vs.fixes.size(), sent.size())
      << "vehicle frames " << vs.counts.frames << ", fixes " << vs.counts.usbl << ", duplicates "
      << vs.counts.usbl_duplicates << ", bad " << vs.counts.bad_frames << "\n"
      << slurp(dir + "/gateway.log");
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_NEAR(vs.fixes[i].p_w_m().x(), sent[i].p_w_m().x(), 0.03);
    EXPECT_NEAR(vs.fixes[i].p_w_m().y(), sent[i].p_w_m().y(), 0.03);
    EXPECT_NEAR(vs.fixes[i].p_w_m().z(), sent[i].p_w_m().z(), 0.03);
    EXPECT_NEAR(vs.fixes[i].header().stamp_s(), sent[i].header().stamp_s(), 2e-3);
    EXPECT_GT(vs.fixes[i].received_s(), sent[i].header().stamp_s());
    EXPECT_EQ(vs.fixes[i].role(), i == 2 ? hw::TRANSPONDER_PANEL : hw::TRANSPONDER_VEHICLE);
  }
  EXPECT_NE(slurp(dir + "/gateway.log").find("USBL lines: 4 accepted, 0 rejected"),
            std::string::npos)
      << slurp(dir + "/gateway.log");
}

// The real vehicle on the acoustic link only (its tether never reaches the
// gateway): triton-ctl -> triton-gateway -> triton-modem-emu -> triton-vehicle
// (--acoustic) -> the autonomy pipeline, acks and status back the same way.
TEST(GatewayAcoustic, RealVehicleCommandedOverTheAcousticLinkOnly) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  const std::string key_path = dir + "/acoustic";
  std::string out;
  ASSERT_TRUE(make_acoustic_key(key_path));
  const std::string modem_s = tcp_port();
  const std::string modem_v = tcp_port();
  Subprocess emu(
      {bin("triton-modem-emu"), "--set", "surface_listen=" + modem_s, "--set",
       "vehicle_listen=" + modem_v, "--set", "range_m=100", "--set", "emulator.bit_rate_bps=2000"},
      dir + "/emu.log");
  {
    std::ofstream f(dir + "/vehicle_link.pbtxt");
    f << "modem_connect: \"" << modem_v << "\"\n"
      << "acoustic { auth { surface_key_file: \"" << key_path << "_surface.key\" "
      << "vehicle_key_file: \"" << key_path << "_vehicle.key\" } }\n"
      << "state_path: \"" << dir << "/vehicle_acoustic.state\"\n"
      << "status_period_s: 1\n";
  }
  Subprocess vehicle({bin("triton-vehicle"), "--set", "telemetry_bind=" + tcp_port(), "--set",
                      "command_bind=" + tcp_port(), "--set", "heartbeat.period_s=0.1", "--acoustic",
                      dir + "/vehicle_link.pbtxt"},
                     dir + "/vehicle.log");
  const std::string tlm = tcp_port();
  const std::string cmd = tcp_port();
  // The gateway's tether endpoints lead nowhere: the acoustic link is all there is.
  Subprocess gw(
      {bin("triton-gateway"), "--set", "require_control=false", "--set",
       "vehicle_telemetry_connect=" + tcp_port(), "--set", "vehicle_command_connect=" + tcp_port(),
       "--set", "client_telemetry_bind=" + tlm, "--set", "client_command_bind=" + cmd, "--set",
       "heartbeat.period_s=0.1", "--set", "acoustic_modem_connect=" + modem_s, "--set",
       "acoustic.auth.surface_key_file=" + key_path + "_surface.key", "--set",
       "acoustic.auth.vehicle_key_file=" + key_path + "_vehicle.key"},
      dir + "/gateway.log");
  auto ctl = [&](std::vector<std::string> words, std::string* o) {
    std::vector<std::string> a{bin("triton-ctl"),
                               "--set",
                               "gateway_telemetry_connect=" + tlm,
                               "--set",
                               "gateway_command_connect=" + cmd,
                               "--set",
                               "ack_timeout_s=30",
                               "--set",
                               "retries=0"};
    a.insert(a.end(), words.begin(), words.end());
    o->clear();
    return run_capture(a, o, 60);
  };
  // Status first: the vehicle's acoustic status reaches the console.
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::optional<telemetry::MissionStatus> mission;
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) { mission = m; });
  sub.connect(tlm);
  const double deadline = monotonic_s() + 20;
  while (!mission && monotonic_s() < deadline)
    sub.poll(std::chrono::milliseconds(100));
  ASSERT_TRUE(mission.has_value()) << slurp(dir + "/vehicle.log") << slurp(dir + "/gateway.log");
  EXPECT_EQ(mission->header().source(), "acoustic");
  EXPECT_EQ(mission->phase(), telemetry::PHASE_IDLE);

  EXPECT_EQ(ctl({"ping"}, &out), 0) << out << slurp(dir + "/vehicle.log");
  EXPECT_NE(out.find("ping: DONE"), std::string::npos) << out;
  EXPECT_EQ(ctl({"start"}, &out), 0) << out;
  EXPECT_NE(out.find("start: ACCEPTED"), std::string::npos) << out;
  // The next acoustic status shows the mission running (NAV_INIT after start).
  mission.reset();
  const double until = monotonic_s() + 20;
  while ((!mission || mission->phase() == telemetry::PHASE_IDLE) && monotonic_s() < until)
    sub.poll(std::chrono::milliseconds(100));
  ASSERT_TRUE(mission.has_value());
  EXPECT_NE(mission->phase(), telemetry::PHASE_IDLE);
  EXPECT_EQ(gw.stop(), 0);
  EXPECT_EQ(vehicle.stop(), 0);
  emu.stop();
  const std::string vlog = slurp(dir + "/vehicle.log");
  EXPECT_NE(vlog.find("start (acoustic) -> ACCEPTED"), std::string::npos) << vlog;
}
