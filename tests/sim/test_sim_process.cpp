// The triton-sim process: sensors and the clock on the hardware-interface
// socket, actuator set-points accepted, ground truth only on its own socket;
// the drivers' watchdog stops thrusters and arm when the set-points stop.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sim_test_util.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/process.hpp"
#include "triton/sim/topics.hpp"
#include "triton_test_paths.hpp"

namespace {
std::string ep(int port) {
  return "tcp://127.0.0.1:" + std::to_string(port);
}
}  // namespace

TEST(SimProcess, PublishesSensorsClockAndTruthOnSeparateSockets) {
  const std::string bin = triton::test::bin_dir();
  const int hw = triton::free_tcp_port(), act = triton::free_tcp_port(),
            tr = triton::free_tcp_port(), su = triton::free_tcp_port();
  triton::Subprocess proc({std::string(bin) + "/triton-sim", "--root", triton::test::source_dir(),
                           "--rate", "4", "--duration", "8", "--set", "hw_bind=" + ep(hw), "--set",
                           "actuator_bind=" + ep(act), "--set", "truth_bind=" + ep(tr), "--set",
                           "surface_bind=" + ep(su)});
  zmq::context_t ctx(1);
  triton::msg::Subscriber hw_sub(ctx), truth_sub(ctx);
  std::set<std::string> hw_topics;
  hw_sub.on_any(
      [&](std::string_view topic, std::string_view) { hw_topics.insert(std::string(topic)); });
  double clock_s = 0;
  hw_sub.on(triton::msg::topics::kClock,
            [&](const triton::hw::SimClock& c) { clock_s = c.sim_time_s(); });
  hw_sub.connect(ep(hw));
  triton::sim::GroundTruth last;
  int truths = 0;
  truth_sub.on(triton::sim::topics::kGroundTruth, [&](const triton::sim::GroundTruth& g) {
    last = g;
    ++truths;
  });
  truth_sub.connect(ep(tr));
  triton::msg::Publisher cmd(ctx, ep(act), triton::msg::Mode::kConnect);
  triton::hw::ThrusterSetpoints sp;
  for (double s : {0.6, 0.6, 0.0, 0.0, 0.0}) {
    sp.add_setpoint(s);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(6) && clock_s < 7.5) {
    hw_sub.poll(std::chrono::milliseconds(20));
    truth_sub.poll(std::chrono::milliseconds(1));
    cmd.publish(triton::msg::topics::kThrusters, sp);
  }
  EXPECT_GT(clock_s, 5.0);
  for (const char* t : {"hw.dvl", "hw.ahrs", "hw.depth", "hw.camera", "hw.arm_joints",
                        "hw.arm_currents", "hw.leak", "hw.battery", "hw.clock"}) {
    EXPECT_TRUE(hw_topics.count(t)) << t;
  }
  EXPECT_FALSE(hw_topics.count("sim.truth")) << "ground truth must not be on the hardware socket";
  EXPECT_GT(truths, 10);
  // The set-points arrived: the surge thrusters are producing thrust.
  ASSERT_EQ(last.thrust_n_size(), 5);
  EXPECT_GT(last.thrust_n(0), 5.0);
  EXPECT_EQ(proc.wait(10).value_or(-1), 0);
}

TEST(SimProcess, LockStepWaitsForTheConsumersSetpointEveryTick) {
  const std::string bin = triton::test::bin_dir();
  const int hw = triton::free_tcp_port(), act = triton::free_tcp_port(),
            tr = triton::free_tcp_port(), su = triton::free_tcp_port();
  zmq::context_t ctx(1);
  triton::msg::Subscriber hw_sub(ctx);
  std::vector<double> clocks;
  triton::msg::Publisher cmd(ctx, ep(act), triton::msg::Mode::kConnect);
  hw_sub.on(triton::msg::topics::kClock, [&](const triton::hw::SimClock& c) {
    clocks.push_back(c.sim_time_s());
    triton::hw::ThrusterSetpoints sp;
    sp.mutable_header()->set_stamp_s(c.sim_time_s());  // "my set-point for this tick"
    for (int i = 0; i < 5; ++i) {
      sp.add_setpoint(0.1);
    }
    cmd.publish(triton::msg::topics::kThrusters, sp);
  });
  hw_sub.connect(ep(hw));
  triton::Subprocess proc({bin + "/triton-sim", "--root", triton::test::source_dir(), "--rate", "0",
                           "--duration", "3", "--set", "lockstep=true", "--set",
                           "lockstep_timeout_s=0.5", "--set", "hw_bind=" + ep(hw), "--set",
                           "actuator_bind=" + ep(act), "--set", "truth_bind=" + ep(tr), "--set",
                           "surface_bind=" + ep(su)});
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20) &&
         (clocks.empty() || clocks.back() < 3.0 - 1e-9)) {
    hw_sub.poll(std::chrono::milliseconds(5));
  }
  ASSERT_FALSE(clocks.empty());
  // Once connected, no tick is skipped: the simulator waited for each answer.
  std::size_t gaps = 0;
  for (std::size_t i = 1; i < clocks.size(); ++i) {
    gaps += clocks[i] - clocks[i - 1] > 0.015 ? 1 : 0;
  }
  EXPECT_EQ(gaps, 0u);
  EXPECT_GT(clocks.size(), 250u);  // 300 ticks of 10 ms; the first few may precede the connection
  EXPECT_EQ(proc.wait(10).value_or(-1), 0);
}

// The drivers' watchdog, through the process: a consumer that answers every tick with surge
// thrust and a shoulder velocity, then goes silent at t = 1 s (a crashed vehicle process),
// leaves the thrusters pushing and the arm moving for the watchdog's 0.5 s only; then both stop
// and the simulator's log says so.
TEST(SimProcess, WatchdogStopsThrustersAndArmHalfASecondAfterTheLastSetpoint) {
  const std::string bin = triton::test::bin_dir();
  const int hw = triton::free_tcp_port(), act = triton::free_tcp_port(),
            tr = triton::free_tcp_port(), su = triton::free_tcp_port();
  const std::string log = testing::TempDir() + "/sim-watchdog-" + std::to_string(hw) + ".log";
  std::remove(log.c_str());
  zmq::context_t ctx(1);
  triton::msg::Subscriber hw_sub(ctx), truth_sub(ctx);
  triton::msg::Publisher cmd(ctx, ep(act), triton::msg::Mode::kConnect);
  constexpr double kSilentFrom = 1.0;
  double clock_s = 0;
  hw_sub.on(triton::msg::topics::kClock, [&](const triton::hw::SimClock& c) {
    clock_s = c.sim_time_s();
    if (clock_s >= kSilentFrom - 1e-9)
      return;
    triton::hw::ThrusterSetpoints sp;
    sp.mutable_header()->set_stamp_s(clock_s);
    for (double s : {0.6, 0.6, 0.0, 0.0, 0.0})
      sp.add_setpoint(s);
    cmd.publish(triton::msg::topics::kThrusters, sp);
    triton::hw::ArmJointVelocityCommand q;
    for (double v : {0.0, 0.1, 0.0, 0.0})
      q.add_qdot_radps(v);
    cmd.publish(triton::msg::topics::kArmVelocity, q);
  });
  hw_sub.connect(ep(hw));
  std::vector<triton::sim::GroundTruth> truths;
  truth_sub.on(triton::sim::topics::kGroundTruth,
               [&](const triton::sim::GroundTruth& g) { truths.push_back(g); });
  truth_sub.connect(ep(tr));
  triton::Subprocess proc({bin + "/triton-sim",
                           "--root",
                           triton::test::source_dir(),
                           "--rate",
                           "0",
                           "--duration",
                           "3",
                           "--set",
                           "lockstep=true",
                           "--set",
                           "lockstep_timeout_s=0.05",
                           "--set",
                           "truth_rate_hz=100",
                           "--set",
                           "hw_bind=" + ep(hw),
                           "--set",
                           "actuator_bind=" + ep(act),
                           "--set",
                           "truth_bind=" + ep(tr),
                           "--set",
                           "surface_bind=" + ep(su)},
                          log);
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60) && clock_s < 3.0 - 1e-9) {
    hw_sub.poll(std::chrono::milliseconds(5));
    truth_sub.poll(std::chrono::milliseconds(0));
  }
  EXPECT_EQ(proc.wait(20).value_or(-1), 0);
  truth_sub.poll(std::chrono::milliseconds(50));
  auto at = [&](double t) -> const triton::sim::GroundTruth* {
    for (const auto& g : truths) {
      if (g.header().stamp_s() >= t - 1e-9)
        return &g;
    }
    return nullptr;
  };
  const auto* pushing = at(kSilentFrom + 0.4);  // the last set-point still held
  const auto* stopped = at(kSilentFrom + 1.5);  // zeroed at +0.5 s, thrust decayed since
  const auto* later = at(2.9);
  ASSERT_TRUE(pushing && stopped && later) << truths.size() << " truths";
  ASSERT_EQ(pushing->thrust_n_size(), 5);
  EXPECT_GT(pushing->thrust_n(0), 5.0);
  EXPECT_LT(std::abs(stopped->thrust_n(0)), 0.5);
  EXPECT_LT(std::abs(later->thrust_n(0)), 0.5);
  // The shoulder moved on while held, and stands still once zeroed.
  const auto* before = at(kSilentFrom);
  ASSERT_TRUE(before != nullptr);
  EXPECT_GT(pushing->arm_q_rad(1) - before->arm_q_rad(1), 0.03);
  EXPECT_NEAR(later->arm_q_rad(1), stopped->arm_q_rad(1), 1e-6);
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  EXPECT_NE(text.find("thrusters zeroed: no set-point for 0.5"), std::string::npos) << text;
  EXPECT_NE(text.find("arm joint velocities zeroed: no command for 0.5"), std::string::npos)
      << text;
  EXPECT_NE(text.find("watchdog zeroed the thrusters 1 time(s), the arm 1 time(s)"),
            std::string::npos)
      << text;
}

// Faults over the process boundary: --fault silences the DVL from 2 s of simulated time, and a
// fault published on sim.fault (the actuator socket) freezes the depth sensor while it runs; a
// bad --fault is refused at start with the spec and the reason.
TEST(SimProcess, FaultsFromTheCommandLineAndTheWire) {
  const std::string bin = triton::test::bin_dir();
  {
    std::string out;
    // run_capture keeps stdout: the shell brings the error line over.
    EXPECT_NE(triton::run_capture({"/bin/sh", "-c",
                                   "'" + bin + "/triton-sim' --root '" +
                                       triton::test::source_dir() + "' --fault dvl:melted@1 2>&1"},
                                  &out),
              0);
    EXPECT_NE(out.find("--fault: fault 'dvl:melted@1': unknown mode 'melted'"), std::string::npos)
        << out;
  }
  const int hw = triton::free_tcp_port(), act = triton::free_tcp_port(),
            tr = triton::free_tcp_port(), su = triton::free_tcp_port();
  triton::Subprocess proc({bin + "/triton-sim", "--root", triton::test::source_dir(), "--rate", "4",
                           "--duration", "10", "--fault", "dvl:off@2", "--set", "hw_bind=" + ep(hw),
                           "--set", "actuator_bind=" + ep(act), "--set", "truth_bind=" + ep(tr),
                           "--set", "surface_bind=" + ep(su)});
  zmq::context_t ctx(1);
  triton::msg::Subscriber hw_sub(ctx);
  double clock_s = 0, last_dvl_s = -1;
  std::vector<std::pair<double, double>> depth;  // (stamp, value)
  hw_sub.on(triton::msg::topics::kClock,
            [&](const triton::hw::SimClock& c) { clock_s = c.sim_time_s(); });
  hw_sub.on(triton::msg::topics::kDvl,
            [&](const triton::hw::DvlVelocity& m) { last_dvl_s = m.header().stamp_s(); });
  hw_sub.on(triton::msg::topics::kDepth, [&](const triton::hw::Depth& m) {
    depth.emplace_back(m.header().stamp_s(), m.depth_m());
  });
  hw_sub.connect(ep(hw));
  triton::msg::Publisher cmd(ctx, ep(act), triton::msg::Mode::kConnect);
  triton::config::SimFault stuck;
  stuck.set_sensor(triton::config::SimFault::DEPTH);
  stuck.set_mode(triton::config::SimFault::STUCK);
  stuck.set_start_s(0);  // in the past when it arrives: begins at once
  bool sent = false;
  double sent_at = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(8) && clock_s < 9.5) {
    hw_sub.poll(std::chrono::milliseconds(20));
    if (!sent && clock_s > 4.0) {
      cmd.publish(triton::sim::topics::kFault, stuck);
      sent = true;
      sent_at = clock_s;
    }
  }
  EXPECT_GT(clock_s, 8.0);
  EXPECT_GT(last_dvl_s, 1.0);
  EXPECT_LT(last_dvl_s, 2.05);  // nothing after 2 s
  std::vector<double> after;
  for (const auto& [stamp, v] : depth)
    if (stamp > sent_at + 1.0)
      after.push_back(v);
  ASSERT_GT(after.size(), 10u);
  for (double v : after)
    EXPECT_EQ(v, after.front());
  EXPECT_EQ(proc.wait(10).value_or(-1), 0);
}
