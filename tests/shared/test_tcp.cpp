// The TCP streams of the modem and USBL-head links: both ends of a connection carry the
// keepalive and user-timeout settings that find a peer gone without closing within kDeadPeerS.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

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
