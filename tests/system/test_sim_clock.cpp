// A process on simulated time follows the simulator's clock topic: its
// heartbeats and status are stamped with simulated time, and before the
// first clock message it says it is waiting for the simulator.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "triton/clock.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/process.hpp"
#include "triton_test_paths.hpp"

using namespace triton;
using namespace std::chrono_literals;

TEST(SimClock, VehicleStampsTelemetryWithSimulatedTime) {
  const std::string clock_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  const std::string tlm_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  zmq::context_t ctx;
  msg::Publisher sim(ctx, clock_ep);  // plays triton-sim's clock
  Subprocess vehicle({test::bin("triton-vehicle"), "--set", "clock.source=SIM", "--set",
                      "clock.sim_connect=" + clock_ep, "--set", "hardware_connect=" + clock_ep,
                      "--set", "telemetry_bind=" + tlm_ep, "--set",
                      "command_bind=tcp://127.0.0.1:" + std::to_string(free_tcp_port()), "--set",
                      "heartbeat.period_s=0.5", "--set", "status_rate_hz=2"},
                     "/dev/null");
  msg::Subscriber sub(ctx);
  std::optional<telemetry::Heartbeat> waiting;
  std::vector<double> status_stamps;
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    if (h.state() == telemetry::Heartbeat::STATE_STARTING)
      waiting = h;
  });
  sub.on(msg::topics::kMissionStatus,
         [&](const telemetry::MissionStatus& s) { status_stamps.push_back(s.header().stamp_s()); });
  sub.connect(tlm_ep);
  // Before any clock: no status, a heartbeat that says why.
  for (int i = 0; i < 300 && !waiting; ++i)
    sub.poll(10ms);
  ASSERT_TRUE(waiting.has_value());
  EXPECT_EQ(waiting->detail(), "waiting for the simulator clock on " + clock_ep);
  EXPECT_TRUE(status_stamps.empty());
  // Simulated time runs from 1000 s at 20x: 0.05 s of simulated time per
  // message sent every 2.5 ms of wall time.
  double t = 1000.0;
  for (int i = 0; i < 2000 && status_stamps.size() < 6; ++i) {
    hw::SimClock c;
    c.set_sim_time_s(t);
    c.set_rate(20);
    sim.publish(msg::topics::kClock, c);
    t += 0.05;
    sub.poll(2ms);
  }
  ASSERT_GE(status_stamps.size(), 6u);
  for (double s : status_stamps) {
    EXPECT_GE(s, 1000.0);
    EXPECT_LE(s, t);
  }
  // Status at 2 Hz of simulated time: on average 0.5 s of simulated time
  // apart (a single interval can stretch by the clock ticks the vehicle
  // read in one turn, and the next one shrinks: the schedule is kept).
  for (std::size_t i = 1; i < status_stamps.size(); ++i) {
    EXPECT_GT(status_stamps[i], status_stamps[i - 1]);
  }
  const double mean =
      (status_stamps.back() - status_stamps[1]) / static_cast<double>(status_stamps.size() - 2);
  EXPECT_NEAR(mean, 0.5, 0.06);
  EXPECT_EQ(vehicle.stop(), 0);
}

// The vehicle reads hw.clock on its hardware socket; a different clock endpoint is a
// configuration error, and so is a config_root without the onboard files. Both exit 2
// with a message naming the field, before any socket is bound.
TEST(SimClock, VehicleRejectsBadClockAndConfigRoot) {
  // Exit status and stderr of the vehicle with these overrides.
  auto run_vehicle = [](std::vector<std::string> sets, std::string* log) {
    const std::string path = testing::TempDir() + "/vehicle-bad-config.log";
    std::remove(path.c_str());
    std::vector<std::string> argv{test::bin("triton-vehicle")};
    for (auto& s : sets)
      argv.insert(argv.end(), {"--set", s});
    Subprocess p(argv, path);
    const auto rc = p.wait(30);
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    *log = ss.str();
    return rc.value_or(-1);
  };
  std::string log;
  const std::string a = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  const std::string b = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  EXPECT_EQ(
      run_vehicle({"clock.source=SIM", "clock.sim_connect=" + a, "hardware_connect=" + b}, &log),
      2);
  EXPECT_NE(log.find("field 'clock.sim_connect'"), std::string::npos) << log;
  EXPECT_NE(log.find(b), std::string::npos) << log;
  EXPECT_EQ(run_vehicle({"config_root=/nonexistent/tree"}, &log), 2);
  EXPECT_NE(log.find("field 'config_root' ('/nonexistent/tree')"), std::string::npos) << log;
  EXPECT_NE(log.find("/nonexistent/tree/config/vehicle/nav/ekf.pbtxt"), std::string::npos) << log;
}
