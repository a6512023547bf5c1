// The TCP streams of the modem and USBL-head links: both ends of a connection carry the
// keepalive and user-timeout settings that find a peer gone without closing within kDeadPeerS;
// the device stream connects, reads, writes and reconnects on its owner's clock.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <sstream>

#include "triton/process.hpp"
#include "triton/tcp.hpp"

using namespace triton;

namespace {
int option(int fd, int level, int name) {
  int v = -1;
  socklen_t n = sizeof v;
  EXPECT_EQ(::getsockopt(fd, level, name, &v, &n), 0);
  return v;
}
}  // namespace

TEST(Tcp, BothEndsProbeAnIdlePeerAndTimeOutUnacknowledgedData) {
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  const int listener = tcp::listen(ep);
  const int client = tcp::connect(ep);
  ASSERT_GE(client, 0);
  int server = -1;
  for (int i = 0; i < 200 && server < 0; ++i) {
    tcp::wait_readable(listener, 10);
    server = tcp::accept(listener);
  }
  ASSERT_GE(server, 0);
  for (int fd : {client, server}) {
    EXPECT_EQ(option(fd, SOL_SOCKET, SO_KEEPALIVE), 1);
    EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPIDLE), tcp::kKeepaliveIdleS);
    EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPINTVL), tcp::kKeepaliveIntervalS);
    EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_KEEPCNT), tcp::kKeepaliveProbes);
    EXPECT_EQ(option(fd, IPPROTO_TCP, TCP_USER_TIMEOUT), 1000 * tcp::kDeadPeerS);
  }
  EXPECT_EQ(tcp::kDeadPeerS, 25);
  tcp::close(server);
  tcp::close(client);
  tcp::close(listener);
}

TEST(Tcp, ADeviceStreamConnectsReadsWritesAndReconnectsAfterADrop) {
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  const int listener = tcp::listen(ep);
  std::ostringstream log;
  tcp::DeviceStream s(ep, "USBL head", &log, "triton-test", 1.0);
  std::string in;
  bool dropped = true;
  EXPECT_FALSE(s.pump(0.0, &in, &dropped));  // the connect starts
  EXPECT_FALSE(dropped);
  EXPECT_FALSE(s.connected());
  EXPECT_FALSE(s.write("x"));  // not connected: nothing written
  int server = -1;
  for (int i = 0; i < 200 && server < 0; ++i) {
    tcp::wait_readable(listener, 10);
    server = tcp::accept(listener);
  }
  ASSERT_GE(server, 0);
  ASSERT_TRUE(tcp::write_all(server, "hello\n"));
  for (int i = 0; i < 200 && in.empty(); ++i) {
    s.pump(0.1, &in, &dropped);
    if (in.empty())
      tcp::wait_readable(listener, 5);
  }
  EXPECT_TRUE(s.connected());
  EXPECT_EQ(in, "hello\n");
  EXPECT_NE(log.str().find("triton-test: USBL head connected at " + ep), std::string::npos)
      << log.str();
  ASSERT_TRUE(s.write("ack\n"));
  std::string got;
  for (int i = 0; i < 200 && got.empty(); ++i) {
    tcp::wait_readable(server, 5);
    tcp::read_some(server, &got);
  }
  EXPECT_EQ(got, "ack\n");
  // The device closes: the drop is said once and the stream is down.
  tcp::close(server);
  dropped = false;
  for (int i = 0; i < 200 && !dropped; ++i) {
    s.pump(0.2, &in, &dropped);
    if (!dropped)
      tcp::wait_readable(listener, 5);
  }
  EXPECT_TRUE(dropped);
  EXPECT_FALSE(s.connected());
  EXPECT_NE(log.str().find("USBL head at " + ep + " disconnected"), std::string::npos);
  // No new connect before retry_s has passed since the last one (at t = 0), then one.
  EXPECT_FALSE(s.pump(0.5, &in, &dropped));
  EXPECT_FALSE(tcp::wait_readable(listener, 50));
  EXPECT_FALSE(s.pump(1.0, &in, &dropped));
  EXPECT_TRUE(tcp::wait_readable(listener, 2000));
  server = tcp::accept(listener);
  EXPECT_GE(server, 0);
  tcp::close(server);
  tcp::close(listener);
}
