// The USBL relay's first hop: the simulator's USBLLONG TCP output (vehicle/sim/apps) read by
// the gateway's parser (shared/acoustic): positions back in W, roles by address, the
// measurement time kept; a malformed line in the stream is counted and skipped.
#include <gtest/gtest.h>

#include <algorithm>

#include "triton/acoustic/usbl.hpp"
#include "triton/clock.hpp"
#include "triton/process.hpp"
#include "triton/tcp.hpp"
#include "usbllong_server.hpp"

using namespace triton;

TEST(UsbllongRelay, SimulatorLinesOverTcpParseBackIntoTheSameFixes) {
  config::SimVec3 head;
  head.set_x(5.0);
  head.set_y(-3.0);
  head.set_z(0.5);
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  sim::UsbllongServer server(ep, head, 1500);
  const int fd = tcp::connect(ep);
  ASSERT_GE(fd, 0);
  // Accept the client (bounded wait for the connection).
  const double deadline = monotonic_s() + 5;
  while (server.clients() == 0 && monotonic_s() < deadline) {
    server.publish({}, 0);
    tcp::wait_readable(fd, 10);
  }
  ASSERT_EQ(server.clients(), 1U);
  std::vector<hw::UsblFix> fixes;
  for (int i = 0; i < 20; ++i) {
    hw::UsblFix f;
    f.mutable_header()->set_stamp_s(100.0 + i);
    f.set_transponder_id(i % 2 == 0 ? 1 : 2);
    f.mutable_p_w_m()->set_x(10.0 + i);
    f.mutable_p_w_m()->set_y(-20.0 + 0.5 * i);
    f.mutable_p_w_m()->set_z(30.0 - i);
    f.set_sigma_m(1.0 + 0.1 * i);
    fixes.push_back(f);
  }
  server.publish(fixes, 100.0 + 20.5);
  EXPECT_EQ(server.lines(), 20U);

  std::string stream;
  while (std::count(stream.begin(), stream.end(), '\n') < 20 && tcp::wait_readable(fd, 2000))
    tcp::read_some(fd, &stream);
  stream.insert(stream.find('\n') + 1, "USBLLONG,garbage\r\n");  // one bad line in the stream
  tcp::close(fd);

  config::UsblParserConfig pc;
  pc.set_vehicle_address(1);
  pc.set_panel_address(2);
  pc.set_head_n_m(head.x());
  pc.set_head_e_m(head.y());
  pc.set_head_d_m(head.z());
  pc.set_min_sigma_m(0.1);
  acoustic::UsblParser parser(pc);
  std::vector<hw::UsblFix> parsed;
  std::size_t pos = 0;
  for (std::size_t eol; (eol = stream.find('\n', pos)) != std::string::npos; pos = eol + 1) {
    hw::UsblFix f;
    if (parser.parse(stream.substr(pos, eol - pos), &f) == acoustic::UsblLineError::kNone)
      parsed.push_back(f);
  }
  EXPECT_EQ(parser.counts().rejected, 1U);
  ASSERT_EQ(parsed.size(), fixes.size());
  for (std::size_t i = 0; i < fixes.size(); ++i) {
    EXPECT_NEAR(parsed[i].p_w_m().x(), fixes[i].p_w_m().x(), 1e-3);
    EXPECT_NEAR(parsed[i].p_w_m().y(), fixes[i].p_w_m().y(), 1e-3);
    EXPECT_NEAR(parsed[i].p_w_m().z(), fixes[i].p_w_m().z(), 1e-3);
    EXPECT_NEAR(parsed[i].sigma_m(), fixes[i].sigma_m(), 1e-3);
    EXPECT_DOUBLE_EQ(parsed[i].header().stamp_s(), fixes[i].header().stamp_s());
    EXPECT_EQ(parsed[i].role(), i % 2 == 0 ? hw::TRANSPONDER_VEHICLE : hw::TRANSPONDER_PANEL);
  }
}
