// Sensor fault injection: the spec parser, and each mode on the real simulator's streams.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "sim_test_util.hpp"
#include "triton/sim/sensor_faults.hpp"

using namespace triton;
using namespace triton::sim;
using triton::config::SimFault;

namespace {

// Runs the tank for `seconds` with `faults` and returns every step's outputs.
std::vector<SensorOutputs> run(const std::vector<std::string>& faults, double seconds,
                               bool cameras = false) {
  auto cfg = triton::sim::testing::quiet_tank();
  cfg.mutable_front_camera()->set_enabled(cameras);
  for (const auto& f : faults)
    *cfg.add_fault() = parse_fault(f);
  Simulator sim(cfg, triton::sim::testing::assets(cfg), 7);
  std::vector<SensorOutputs> out;
  for (double t = 0; t < seconds - 1e-9; t += 0.1)
    out.push_back(sim.step(0.1));
  return out;
}

}  // namespace

TEST(SensorFaults, SpecsParseAndBadOnesAreRefusedWithTheReason) {
  const SimFault f = parse_fault("depth:biased=0.5@100+30");
  EXPECT_EQ(f.sensor(), SimFault::DEPTH);
  EXPECT_EQ(f.mode(), SimFault::BIASED);
  EXPECT_DOUBLE_EQ(f.value(), 0.5);
  EXPECT_DOUBLE_EQ(f.start_s(), 100);
  EXPECT_DOUBLE_EQ(f.duration_s(), 30);
  EXPECT_EQ(fault_name(f), "depth:biased=0.5@100+30");
  EXPECT_EQ(fault_name(parse_fault("dvl:off@120")), "dvl:off@120");
  const std::pair<const char*, const char*> bad[] = {
      {"dvl:off", "expected SENSOR:MODE"},
      {"sonar:off@1", "unknown sensor 'sonar'"},
      {"dvl:melted@1", "unknown mode 'melted'"},
      {"dvl:off@soon", "start 'soon' is not a number"},
      {"dvl:delayed=-2@1", "needs a value >= 0"},
      {"front_camera:biased=1@1", "a camera cannot be biased"},
      {"dvl:off@1+x", "duration 'x' is not a number"}};
  for (const auto& [spec, want] : bad) {
    try {
      parse_fault(spec);
      ADD_FAILURE() << spec << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(spec), std::string::npos) << e.what();
    }
  }
}

TEST(SensorFaults, OffStopsTheStreamInItsWindowAndReportsBeginAndEnd) {
  const auto steps = run({"dvl:off@2+3"}, 8);
  std::map<int, int> per_second;
  std::vector<std::string> events;
  for (const auto& s : steps) {
    for (const auto& m : s.dvl)
      ++per_second[static_cast<int>(std::floor(m.header().stamp_s()))];
    events.insert(events.end(), s.fault_events.begin(), s.fault_events.end());
  }
  EXPECT_GE(per_second[1], 4);  // 5 Hz before
  for (int sec = 2; sec < 5; ++sec)
    EXPECT_EQ(per_second[sec], 0) << sec;
  EXPECT_GE(per_second[6], 4);  // and after
  ASSERT_EQ(events.size(), 2u);
  // At the end of the step it begins or ends in (0.1 s here).
  EXPECT_NE(events[0].find("fault dvl:off@2+3 begins at 2."), std::string::npos) << events[0];
  EXPECT_NE(events[1].find("ends at 5."), std::string::npos) << events[1];
}

TEST(SensorFaults, StuckRepeatsTheLastReadingWithFreshStamps) {
  const auto steps = run({"ahrs:stuck@2"}, 5);
  std::vector<hw::AhrsAttitude> after;
  for (const auto& s : steps)
    for (const auto& m : s.ahrs)
      if (m.header().stamp_s() >= 2.0)
        after.push_back(m);
  ASSERT_GT(after.size(), 40u);  // 20 Hz for 3 s
  for (const auto& m : after) {
    EXPECT_EQ(m.yaw_rad(), after[0].yaw_rad());
    EXPECT_EQ(m.roll_rad(), after[0].roll_rad());
  }
  EXPECT_GT(after.back().header().stamp_s(), after[0].header().stamp_s() + 2.5);
}

TEST(SensorFaults, GarbageDelayedIntermittentAndBiased) {
  // Garbage: not finite or far out of range.
  for (const auto& s : run({"depth:garbage@1"}, 3))
    for (const auto& m : s.depth)
      if (m.header().stamp_s() >= 1.0) {
        EXPECT_TRUE(!std::isfinite(m.depth_m()) || m.depth_m() < -1000) << m.depth_m();
      }
  // Delayed: every sample 2 s late, none lost, stamps kept.
  const auto late = run({"dvl:delayed=2@1"}, 8);
  const auto clean = run({}, 8);
  std::size_t n_late = 0, n_clean = 0;
  double worst_delay = 0;
  double step_t = 0;
  for (const auto& s : late) {
    step_t += 0.1;
    for (const auto& m : s.dvl) {
      ++n_late;
      worst_delay = std::max(worst_delay, step_t - m.header().stamp_s());
    }
  }
  for (const auto& s : clean)
    n_clean += s.dvl.size();
  EXPECT_NEAR(worst_delay, 2.1, 0.15);
  EXPECT_GE(n_late + 12, n_clean);  // only the last 2 s are still held at the end
  // Intermittent: off and on in 1 s turns.
  std::map<int, int> per_second;
  for (const auto& s : run({"dvl:intermittent=1@2"}, 8))
    for (const auto& m : s.dvl)
      ++per_second[static_cast<int>(std::floor(m.header().stamp_s()))];
  EXPECT_GE(per_second[2], 4);
  EXPECT_EQ(per_second[3], 0);
  EXPECT_GE(per_second[4], 4);
  EXPECT_EQ(per_second[5], 0);
  // Biased: the same stream plus the value.
  const auto biased = run({"depth:biased=0.5@0"}, 2);
  const auto plain = run({}, 2);
  ASSERT_EQ(biased.size(), plain.size());
  int compared = 0;
  for (std::size_t i = 0; i < biased.size(); ++i)
    for (std::size_t k = 0; k < biased[i].depth.size() && k < plain[i].depth.size();
         ++k, ++compared)
      EXPECT_NEAR(biased[i].depth[k].depth_m() - plain[i].depth[k].depth_m(), 0.5, 1e-9);
  EXPECT_GT(compared, 5);
}

TEST(SensorFaults, FrozenAndUndecodableCameraFrames) {
  const auto steps = run({"front_camera:stuck@1"}, 2.5, true);
  std::vector<std::string> frames;
  for (const auto& s : steps)
    for (const auto& im : s.images)
      if (im.camera_id() == common::CAMERA_FRONT && im.header().stamp_s() >= 1.0)
        frames.push_back(im.data());
  ASSERT_GE(frames.size(), 10u);
  for (const auto& f : frames)
    EXPECT_EQ(f, frames[0]);
  for (const auto& s : run({"front_camera:garbage@0"}, 0.5, true))
    for (const auto& im : s.images)
      EXPECT_EQ(im.data().size(), 64u);
}

// The leak detectors and the battery monitor take the same modes: biased is the hazard (water
// in the main housing; the charge moved by the value), garbage a reading that cannot be right.
TEST(SensorFaults, LeakAndBatteryHazardsAndGarbage) {
  const SimFault water = parse_fault("leak:biased=1@2");
  EXPECT_EQ(water.sensor(), SimFault::LEAK);
  EXPECT_EQ(fault_name(parse_fault("battery:garbage@3+1")), "battery:garbage@3+1");
  int dry = 0, wet = 0;
  for (const auto& s : run({"leak:biased=1@2"}, 5))
    for (const auto& m : s.leak) {
      if (m.header().stamp_s() < 2.0) {
        EXPECT_FALSE(m.water_detected());
        ++dry;
      } else {
        EXPECT_TRUE(m.water_detected());
        ASSERT_EQ(m.wet_housings_size(), 1);
        EXPECT_EQ(m.wet_housings(0), "main");
        ++wet;
      }
    }
  EXPECT_GE(dry, 1);
  EXPECT_GE(wet, 2);  // 1 Hz
  int garbled = 0;
  for (const auto& s : run({"leak:garbage@1"}, 3))
    for (const auto& m : s.leak)
      if (m.header().stamp_s() >= 1.0) {
        EXPECT_FALSE(m.water_detected());
        EXPECT_GT(m.wet_housings_size(), 0);  // dry, with a housing named wet
        ++garbled;
      }
  EXPECT_GE(garbled, 1);
  const auto low = run({"battery:biased=-0.9@1"}, 3);
  const auto full = run({}, 3);
  int compared = 0;
  for (std::size_t i = 0; i < low.size(); ++i)
    for (std::size_t k = 0; k < low[i].battery.size() && k < full[i].battery.size(); ++k) {
      const double t = low[i].battery[k].header().stamp_s();
      const double d = low[i].battery[k].state_of_charge() - full[i].battery[k].state_of_charge();
      EXPECT_NEAR(d, t >= 1.0 ? -0.9 : 0.0, 1e-9) << t;
      ++compared;
    }
  EXPECT_GE(compared, 2);
  for (const auto& s : run({"battery:garbage@1"}, 3))
    for (const auto& m : s.battery)
      if (m.header().stamp_s() >= 1.0) {
        const double soc = m.state_of_charge();
        EXPECT_TRUE(!std::isfinite(soc) || soc > 1) << soc;
      }
}
