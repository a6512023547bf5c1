// The CURVE helper: key files, allowed keys, loopback rule, and a real CURVE
// handshake on loopback with the ZAP handler admitting one key and refusing another.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <zmq.h>

#include <fstream>

#include "triton/clock.hpp"
#include "triton/msg/curve.hpp"
#include "triton/process.hpp"
#include "triton_test_handshake.hpp"

using namespace triton;
namespace curve = triton::msg::curve;

namespace {

std::string temp_base(const std::string& name) {
  return testing::TempDir() + "/curve-" + std::to_string(::getpid()) + "-" + name;
}

}  // namespace

TEST(Curve, KeyFilesRoundTripAndSecretFileModeIsChecked) {
  ASSERT_TRUE(curve::available());
  const auto pair = curve::generate();
  EXPECT_TRUE(curve::valid_key(pair.public_z85));
  EXPECT_TRUE(curve::valid_key(pair.secret_z85));
  const std::string base = temp_base("rt");
  curve::write_key_files(base, pair);
  struct stat st {};
  ASSERT_EQ(::stat((base + ".key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0600U);
  const auto loaded = curve::load_secret_key_file(base + ".key");
  EXPECT_EQ(loaded.public_z85, pair.public_z85);
  EXPECT_EQ(loaded.secret_z85, pair.secret_z85);
  EXPECT_EQ(curve::load_public_key_file(base + ".pub"), pair.public_z85);
  EXPECT_EQ(curve::load_public_key_file(base + ".key"), pair.public_z85);
  // The public file has no secret.
  EXPECT_THROW(curve::load_secret_key_file(base + ".pub"), std::runtime_error);

  ::chmod((base + ".key").c_str(), 0640);
  try {
    curve::load_secret_key_file(base + ".key");
    FAIL() << "a group-readable secret key file was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("mode 0640"), std::string::npos) << e.what();
  }
  // A public key that is not the secret's is refused.
  const auto other = curve::generate();
  {
    std::ofstream out(base + "-mixed.key");
    out << "curve\n    public-key = \"" << other.public_z85 << "\"\n    secret-key = \""
        << pair.secret_z85 << "\"\n";
  }
  ::chmod((base + "-mixed.key").c_str(), 0600);
  EXPECT_THROW(curve::load_secret_key_file(base + "-mixed.key"), std::runtime_error);
  EXPECT_THROW(curve::load_secret_key_file(base + "-missing.key"), std::runtime_error);
}

TEST(Curve, AllowedKeysFile) {
  const std::string path = temp_base("allowed.txt");
  // Z85 keys may contain '#': only a line starting with '#' is a comment.
  const std::string k1 = "rc^=Y=KtO)d<IG5.-lS^ao7*xdJdTTkW&trW%7y%";
  const std::string k2 = "#c^=Y=KtO)d<IG5.-lS^ao7*xdJdTTkW&trW%7y%";
  {
    std::ofstream out(path);
    out << "# consoles\n\n"
        << k1 << " alice\n  " << k1.substr(0, 39) + "#"
        << "\n";
  }
  auto keys = curve::load_allowed_keys(path);
  ASSERT_EQ(keys.size(), 2U);
  EXPECT_EQ(keys.at(k1), "alice");
  EXPECT_EQ(keys.at(k1.substr(0, 39) + "#"), k1.substr(0, 8));
  (void)k2;
  {
    std::ofstream out(path);
    out << k1 << " alice\nnot-a-key bob\n";
  }
  try {
    curve::load_allowed_keys(path);
    FAIL() << "a malformed key was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":2:"), std::string::npos) << e.what();
  }
}

TEST(Curve, PlainOnlyOnLoopback) {
  EXPECT_TRUE(curve::is_loopback_endpoint("tcp://127.0.0.1:5700"));
  EXPECT_TRUE(curve::is_loopback_endpoint("tcp://127.1.2.3:*"));
  EXPECT_TRUE(curve::is_loopback_endpoint("tcp://localhost:5700"));
  EXPECT_TRUE(curve::is_loopback_endpoint("tcp://[::1]:5700"));
  EXPECT_TRUE(curve::is_loopback_endpoint("ipc:///tmp/x"));
  EXPECT_TRUE(curve::is_loopback_endpoint("inproc://x"));
  EXPECT_FALSE(curve::is_loopback_endpoint("tcp://0.0.0.0:5700"));
  EXPECT_FALSE(curve::is_loopback_endpoint("tcp://*:5700"));
  EXPECT_FALSE(curve::is_loopback_endpoint("tcp://192.168.1.5:5700"));
  EXPECT_FALSE(curve::is_loopback_endpoint("tcp://127.0.0.1.evil.com:5700"));
  zmq::context_t ctx(1);
  zmq::socket_t s(ctx, zmq::socket_type::pub);
  curve::Security plain;
  EXPECT_THROW(curve::secure_server(s, "tcp://0.0.0.0:5700", plain), std::runtime_error);
  EXPECT_NE(curve::secure_server(s, "tcp://127.0.0.1:5700", plain).find("plain TCP"),
            std::string::npos);
}

TEST(Curve, ZapAdmitsAllowedKeyAndRefusesOthersAtTheHandshake) {
  zmq::context_t ctx(1);
  const auto server = curve::generate();
  const auto alice = curve::generate();
  const auto mallory = curve::generate();
  curve::ZapAuthenticator zap(ctx, {{alice.public_z85, "alice"}});
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  curve::Security srv;
  srv.own = server;
  auto cmd_server = curve::make_command_server(ctx, ep, srv);

  auto security = [&](const curve::KeyPair& k) {
    curve::Security c;
    c.own = k;
    c.server_public_z85 = server.public_z85;
    return c;
  };
  test::WatchedCurveClient good(ctx, ep, security(alice));
  EXPECT_EQ(good.wait_handshake(5), ZMQ_EVENT_HANDSHAKE_SUCCEEDED);
  test::WatchedCurveClient bad(ctx, ep, security(mallory));
  EXPECT_EQ(bad.wait_handshake(5), ZMQ_EVENT_HANDSHAKE_FAILED_AUTH);

  // The good client's command arrives with its ZAP user id; the bad one's never does. After a
  // refused handshake libzmq tears the bad client's session down asynchronously, so its send may
  // be queued or refused at once; either way nothing may reach the server. A command sent just
  // as the good session is attached can be dropped on a loaded machine: the good client resends,
  // as triton-ctl and the console do, until one arrives (at most 5 tries, 2 s apart).
  cmd::Command cmd;
  cmd.set_command_id("curve-test-1");
  cmd.mutable_ping();
  (void)bad.send(cmd);
  zmq::pollitem_t item{cmd_server->socket().handle(), 0, ZMQ_POLLIN, 0};
  int from_alice = 0, from_others = 0;
  auto drain = [&](int wait_ms) {
    zmq::poll(&item, 1, std::chrono::milliseconds(wait_ms));
    zmq::message_t first;
    while (cmd_server->socket().recv(first, zmq::recv_flags::dontwait)) {
      std::vector<zmq::message_t> rest;
      ASSERT_TRUE(msg::read_frames(cmd_server->socket(), std::move(first), 3, &rest));
      ++(curve::peer_user_id(rest[1]) == "alice" ? from_alice : from_others);
    }
  };
  for (int k = 0; k < 5 && from_alice == 0; ++k) {
    ASSERT_TRUE(good.send(cmd));
    drain(2000);
  }
  drain(300);
  EXPECT_GE(from_alice, 1);
  EXPECT_EQ(from_others, 0);
  EXPECT_EQ(zap.accepted(), 1U);
  EXPECT_GE(zap.refused(), 1U);
}
