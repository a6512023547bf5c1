// Integration: the real triton-gateway process on loopback. CURVE: a console
// whose key is in the allowed-keys file gets telemetry and acks, a console with
// another key is refused at the handshake; plain TCP off loopback is refused.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zmq.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "triton/clock.hpp"
#include "triton/msg/curve.hpp"
#include "triton/process.hpp"
#include "triton_test_paths.hpp"

using namespace triton;
namespace curve = triton::msg::curve;
using triton::test::bin;

namespace {

std::string tcp_port() {
  return "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::string make_dir() {
  std::string tmpl = testing::TempDir() + "/triton-gw-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr)
    return {};
  return tmpl;
}

// First handshake event of a socket's monitor (0 on timeout).
int handshake_event(zmq::context_t& ctx, zmq::socket_t& s, const std::string& name,
                    double timeout_s) {
  const std::string ep = "inproc://monitor-" + name;
  zmq_socket_monitor(s.handle(), ep.c_str(), ZMQ_EVENT_ALL);
  zmq::socket_t mon(ctx, zmq::socket_type::pair);
  mon.connect(ep);
  const double deadline = monotonic_s() + timeout_s;
  int result = 0;
  while (result == 0 && monotonic_s() < deadline) {
    zmq::pollitem_t item{mon.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(100));
    if ((item.revents & ZMQ_POLLIN) == 0)
      continue;
    zmq::message_t ev;
    zmq::message_t addr;
    (void)mon.recv(ev);
    (void)mon.recv(addr);
    std::uint16_t e = 0;
    std::memcpy(&e, ev.data(), sizeof(e));
    if (e == ZMQ_EVENT_HANDSHAKE_SUCCEEDED || e == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH ||
        e == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL || e == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL)
      result = e;
  }
  zmq_socket_monitor(s.handle(), nullptr, 0);
  return result;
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
  Subprocess gw({bin("triton-gateway"), "--set", "vehicle_telemetry_connect=" + tcp_port(), "--set",
                 "vehicle_command_connect=" + tcp_port(), "--set", "client_telemetry_bind=" + tlm,
                 "--set", "client_command_bind=" + cmd, "--set", "heartbeat.period_s=0.1", "--set",
                 "curve_secret_key_file=" + dir + "/gateway.key", "--set",
                 "curve_allowed_keys_file=" + dir + "/allowed_keys"},
                dir + "/gateway.log");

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
  auto bad_client = curve::make_command_client(ctx, cmd, "mallory", mallory);
  EXPECT_EQ(handshake_event(ctx, bad_client->socket(), "bad-cmd", 10),
            ZMQ_EVENT_HANDSHAKE_FAILED_AUTH);
  curve::connect_subscriber(bad_sub, tlm, mallory);
  const double until = monotonic_s() + 1.0;
  while (monotonic_s() < until)
    bad_sub.poll(std::chrono::milliseconds(100));
  EXPECT_EQ(bad_heartbeats, 0);
  opt.retries = 0;
  auto bc = bad_client->make(0);
  bc.mutable_ping();
  EXPECT_FALSE(bad_client->request(bc, opt).has_value());

  EXPECT_EQ(gw.stop(), 0);
  const std::string log = slurp(dir + "/gateway.log");
  EXPECT_NE(log.find("CURVE on, 1 allowed client key(s)"), std::string::npos) << log;
  EXPECT_NE(log.find("refused CURVE client " + mallory.own->public_z85), std::string::npos) << log;
}

TEST(GatewayCurve, PlainTcpOnlyOnLoopbackAndLogged) {
  const std::string dir = make_dir();
  ASSERT_FALSE(dir.empty());
  {
    Subprocess gw({bin("triton-gateway"), "--set",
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
    Subprocess gw(
        {bin("triton-gateway"), "--set", "client_telemetry_bind=" + tlm, "--set",
         "client_command_bind=" + tcp_port(), "--set", "vehicle_telemetry_connect=" + tcp_port(),
         "--set", "vehicle_command_connect=" + tcp_port(), "--set", "heartbeat.period_s=0.1"},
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
  Subprocess gw({bin("triton-gateway"), "--set", "vehicle_telemetry_connect=" + tcp_port(), "--set",
                 "vehicle_command_connect=" + tcp_port(), "--set", "client_telemetry_bind=" + tlm,
                 "--set", "client_command_bind=" + cmd, "--set", "heartbeat.period_s=0.1", "--set",
                 "curve_secret_key_file=" + dir + "/gateway.key", "--set",
                 "curve_allowed_keys_file=" + dir + "/allowed_keys"},
                dir + "/gateway.log");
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
