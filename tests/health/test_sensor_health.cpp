// The sensor-health monitor driven directly: healthy noisy streams raise nothing; each fault
// (lost, stuck, garbage, jumps, spikes, late, frozen or undecodable frames, the filter's gate,
// the filter's uncertainty) is seen once, its samples kept out, and recovery is reported; the
// reaction table per phase.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "triton/health/sensor_health.hpp"

using namespace triton;
using namespace triton::health;

namespace {

struct Streams {
  std::mt19937_64 rng{11};
  std::normal_distribution<double> n{0.0, 1.0};
  double t = 0;
  std::uint64_t seq = 0;
  // One 0.05 s step: AHRS every step (20 Hz), DVL and depth every 4th (5 Hz), camera every 2nd.
  Readings step(bool dvl = true, bool ahrs = true, bool depth = true, bool camera = false) {
    Readings r;
    t += 0.05;
    ++seq;
    if (ahrs) {
      hw::AhrsAttitude a;
      a.mutable_header()->set_stamp_s(t);
      a.set_yaw_rad(0.5 + 0.01 * n(rng));
      a.set_roll_rad(0.01 * n(rng));
      a.set_pitch_rad(0.01 * n(rng));
      r.ahrs.push_back(a);
    }
    if (seq % 4 == 0 && dvl) {
      hw::DvlVelocity d;
      d.mutable_header()->set_stamp_s(t);
      d.mutable_v_b_mps()->set_x(0.2 + 0.005 * n(rng));
      d.set_bottom_lock(true);
      d.set_altitude_m(3 + 0.01 * n(rng));
      r.dvl.push_back(d);
    }
    if (seq % 4 == 0 && depth) {
      hw::Depth z;
      z.mutable_header()->set_stamp_s(t);
      z.set_depth_m(2 + 0.01 * n(rng));
      r.depth.push_back(z);
    }
    if (seq % 2 == 0 && camera) {
      hw::CameraImage im;
      im.mutable_header()->set_stamp_s(t);
      im.set_camera_id(common::CAMERA_FRONT);
      im.set_encoding(hw::ENCODING_MONO8);
      im.set_width_px(4);
      im.set_height_px(2);
      im.set_step_bytes(4);
      std::string px(8, '\0');
      for (auto& c : px)
        c = static_cast<char>(rng() & 0xFF);  // sensor noise: no two frames alike
      im.set_data(px);
      r.images.push_back(im);
    }
    return r;
  }
};

config::SensorHealthConfig defaults() {
  return config::SensorHealthConfig();
}

}  // namespace

TEST(SensorHealth, HealthyNoisyStreamsRaiseNothingAndPassEverySample) {
  SensorHealthMonitor m(defaults());
  Streams s;
  std::size_t in = 0, out = 0;
  for (int i = 0; i < 2000; ++i) {  // 100 s
    const Readings r = s.step(true, true, true, true);
    in += r.ahrs.size() + r.dvl.size() + r.depth.size() + r.images.size();
    const auto o = m.update(r, {}, s.t);
    out +=
        o.usable.ahrs.size() + o.usable.dvl.size() + o.usable.depth.size() + o.usable.images.size();
    EXPECT_TRUE(o.new_faults.empty()) << o.events.front();
  }
  EXPECT_EQ(in, out);
  EXPECT_TRUE(m.faults().empty());
}

TEST(SensorHealth, ALostDvlIsSeenOnceAfterItsTimeoutAndItsReturnReported) {
  SensorHealthMonitor m(defaults());
  Streams s;
  for (int i = 0; i < 100; ++i)
    m.update(s.step(), {}, s.t);
  int faults = 0;
  double seen_at = -1;
  for (int i = 0; i < 200; ++i) {  // 10 s without the DVL
    const auto o = m.update(s.step(false), {}, s.t);
    for (const auto f : o.new_faults) {
      EXPECT_EQ(f, Sensor::kDvl);
      ++faults;
      seen_at = s.t;
    }
  }
  EXPECT_EQ(faults, 1);
  EXPECT_NEAR(seen_at - 5.0, 3.0, 0.25);  // dvl_timeout_s after the last sample at 5.0 s
  EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kLost);
  ASSERT_EQ(m.faults().size(), 1u);
  EXPECT_NE(m.faults()[0].find("DVL lost: no usable sample for"), std::string::npos)
      << m.faults()[0];
  bool recovered = false;
  for (int i = 0; i < 10; ++i)
    for (const auto r : m.update(s.step(), {}, s.t).recovered)
      recovered = recovered || r == Sensor::kDvl;
  EXPECT_TRUE(recovered);
  EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kNone);
}

TEST(SensorHealth, StuckGarbageAndLateSamplesAreKeptOutAndNamed) {
  {  // AHRS stuck: the same reading to the bit.
    SensorHealthMonitor m(defaults());
    Streams s;
    for (int i = 0; i < 20; ++i)
      m.update(s.step(), {}, s.t);
    const auto frozen = s.step().ahrs.at(0);
    std::size_t passed = 0;
    for (int i = 0; i < 80; ++i) {  // 4 s
      Readings r = s.step();
      r.ahrs[0] = frozen;
      r.ahrs[0].mutable_header()->set_stamp_s(s.t);
      passed += m.update(r, {}, s.t).usable.ahrs.size();
    }
    EXPECT_EQ(m.status(Sensor::kAhrs).fault, Fault::kStuck);
    EXPECT_NE(m.status(Sensor::kAhrs).detail.find("the same reading for"), std::string::npos);
    EXPECT_LE(passed, 21u);  // the first stuck_s (1 s) of it only
  }
  {  // Depth garbage: none reaches the filter, then lost.
    SensorHealthMonitor m(defaults());
    Streams s;
    for (int i = 0; i < 20; ++i)
      m.update(s.step(), {}, s.t);
    std::size_t passed = 0;
    for (int i = 0; i < 100; ++i) {
      Readings r = s.step();
      for (auto& z : r.depth)
        z.set_depth_m(i % 2 ? std::nan("") : -1e4);
      passed += m.update(r, {}, s.t).usable.depth.size();
    }
    EXPECT_EQ(passed, 0u);
    EXPECT_EQ(m.status(Sensor::kDepth).fault, Fault::kLost);
    EXPECT_NE(m.status(Sensor::kDepth).detail.find("not finite or out of range"), std::string::npos)
        << m.status(Sensor::kDepth).detail;
  }
  {  // DVL samples 10 s late: not used, then lost.
    SensorHealthMonitor m(defaults());
    Streams s;
    for (int i = 0; i < 20; ++i)
      m.update(s.step(), {}, s.t);
    std::size_t passed = 0;
    for (int i = 0; i < 100; ++i) {
      Readings r = s.step();
      for (auto& d : r.dvl)
        d.mutable_header()->set_stamp_s(s.t - 10);
      passed += m.update(r, {}, s.t).usable.dvl.size();
    }
    EXPECT_EQ(passed, 0u);
    EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kLost);
    EXPECT_NE(m.status(Sensor::kDvl).detail.find("late"), std::string::npos);
  }
}

TEST(SensorHealth, HeadingJumpsAndDepthSpikesAreDroppedWithoutAFault) {
  SensorHealthMonitor m(defaults());
  Streams s;
  for (int i = 0; i < 20; ++i)
    m.update(s.step(), {}, s.t);
  Readings r = s.step();
  r.ahrs[0].set_yaw_rad(-2.5);  // 3 rad away in 50 ms
  auto o = m.update(r, {}, s.t);
  EXPECT_TRUE(o.usable.ahrs.empty());
  r = s.step();
  r.ahrs[0].set_yaw_rad(0.5);
  EXPECT_EQ(m.update(r, {}, s.t).usable.ahrs.size(), 1u);  // the stream goes on
  // A 2 m depth spike.
  do {
    r = s.step();
  } while (r.depth.empty());
  r.depth[0].set_depth_m(4.0);
  EXPECT_TRUE(m.update(r, {}, s.t).usable.depth.empty());
  for (int i = 0; i < 10; ++i)
    m.update(s.step(), {}, s.t);
  EXPECT_TRUE(m.faults().empty());
  EXPECT_EQ(m.status(Sensor::kAhrs).dropped, 1u);
  EXPECT_EQ(m.status(Sensor::kDepth).dropped, 1u);
}

// A heading that steps by 0.5 rad and stays there (a biased or re-zeroed AHRS) is "jumped":
// two samples are dropped, the third agrees with them and the fault is raised; the stream is
// used again at its new level.
TEST(SensorHealth, AHeadingThatStepsAndStaysIsAJump) {
  SensorHealthMonitor m(defaults());
  Streams s;
  for (int i = 0; i < 20; ++i)
    m.update(s.step(), {}, s.t);
  std::vector<Sensor> faults;
  std::size_t used = 0;
  for (int i = 0; i < 10; ++i) {
    Readings r = s.step();
    r.ahrs[0].set_yaw_rad(r.ahrs[0].yaw_rad() + 0.5);
    const auto o = m.update(r, {}, s.t);
    used += o.usable.ahrs.size();
    faults.insert(faults.end(), o.new_faults.begin(), o.new_faults.end());
  }
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0], Sensor::kAhrs);
  EXPECT_EQ(m.status(Sensor::kAhrs).fault, Fault::kJump);
  EXPECT_NE(m.status(Sensor::kAhrs).detail.find("stepped by 0.5"), std::string::npos)
      << m.status(Sensor::kAhrs).detail;
  EXPECT_EQ(used, 8u);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kAhrs, telemetry::PHASE_DOCK_PUSH, false),
            FailsafeAction::kAbort);  // pushing, not yet seated
  EXPECT_EQ(sensor_failsafe_for(Sensor::kAhrs, telemetry::PHASE_DOCK_PUSH, true),
            FailsafeAction::kNone);
}

TEST(SensorHealth, FrozenAndUndecodableFramesAndANeverSeenCamera) {
  SensorHealthMonitor m(defaults());
  Streams s;
  for (int i = 0; i < 40; ++i)  // 2 s, no camera at all: not monitored
    m.update(s.step(), {}, s.t);
  EXPECT_EQ(m.status(Sensor::kFrontCamera).fault, Fault::kNone);
  for (int i = 0; i < 20; ++i)
    m.update(s.step(true, true, true, true), {}, s.t);
  Readings still = s.step(true, true, true, true);
  while (still.images.empty())
    still = s.step(true, true, true, true);
  const std::string frame = still.images[0].data();
  for (int i = 0; i < 80; ++i) {
    Readings r = s.step(true, true, true, true);
    for (auto& im : r.images)
      im.set_data(frame);
    m.update(r, {}, s.t);
  }
  EXPECT_EQ(m.status(Sensor::kFrontCamera).fault, Fault::kStuck);
  SensorHealthMonitor m2(defaults());
  Streams s2;
  for (int i = 0; i < 20; ++i)
    m2.update(s2.step(true, true, true, true), {}, s2.t);
  for (int i = 0; i < 80; ++i) {
    Readings r = s2.step(true, true, true, true);
    for (auto& im : r.images)
      im.set_data("junk");  // not MONO8 of 4 x 2
    EXPECT_TRUE(m2.update(r, {}, s2.t).usable.images.empty());
  }
  EXPECT_EQ(m2.status(Sensor::kFrontCamera).fault, Fault::kLost);
  EXPECT_NE(m2.status(Sensor::kFrontCamera).detail.find("undecodable"), std::string::npos);
}

TEST(SensorHealth, TheFiltersGateAndUncertainty) {
  SensorHealthMonitor m(defaults());
  Streams s;
  FilterView f;
  f.initialised = true;
  f.position_sigma_m = 0.5;
  for (int i = 0; i < 100; ++i) {
    f.dvl_accepted += i % 4 == 0;
    m.update(s.step(), f, s.t);
  }
  // The DVL refused by the gate, none accepted: not a fault at 25 s (a transient), one at 32 s.
  for (int i = 0; i < 640; ++i) {
    f.dvl_rejected_gate += i % 4 == 0;
    m.update(s.step(), f, s.t);
    if (i == 500) {
      EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kNone);
    }
  }
  EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kGate);
  f.dvl_accepted += 1;
  m.update(s.step(), f, s.t);
  EXPECT_EQ(m.status(Sensor::kDvl).fault, Fault::kNone);
  // Position sigma over 3 m for 10 s.
  f.position_sigma_m = 4.0;
  bool seen = false;
  for (int i = 0; i < 220; ++i)
    for (const auto n : m.update(s.step(), f, s.t).new_faults)
      seen = seen || n == Sensor::kNavigation;
  EXPECT_TRUE(seen);
  EXPECT_NE(m.status(Sensor::kNavigation).detail.find("position 1-sigma 4.00 m over 3.00 m"),
            std::string::npos)
      << m.status(Sensor::kNavigation).detail;
}

TEST(SensorHealth, ReactionTablePerPhase) {
  using telemetry::Phase;
  EXPECT_EQ(sensor_failsafe_for(Sensor::kDvl, telemetry::PHASE_NAV_INIT), FailsafeAction::kAbort);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kDvl, telemetry::PHASE_APPROACH),
            FailsafeAction::kStopAndHold);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kAhrs, telemetry::PHASE_DOCK_APPROACH),
            FailsafeAction::kAbort);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kFrontCamera, telemetry::PHASE_CENTER),
            FailsafeAction::kAbort);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kFrontCamera, telemetry::PHASE_APPROACH),
            FailsafeAction::kNone);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kDvl, telemetry::PHASE_VALVE_TURN),
            FailsafeAction::kNone);  // seated
  EXPECT_EQ(sensor_failsafe_for(Sensor::kStereoCamera, telemetry::PHASE_VALVE_TURN),
            FailsafeAction::kFinishSafePark);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kStereoCamera, telemetry::PHASE_DETECT),
            FailsafeAction::kStayDockedHold);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kNavigation, telemetry::PHASE_ABORT),
            FailsafeAction::kNone);
}

// Water in a housing and the battery under its reserve: each seen once, latched, the mission's
// safe abort in every running phase; the two detectors merely silent: lost, no reaction.
TEST(SensorHealth, WaterInAHousingAndALowBatteryAreLatchedAndAbortASilentDetectorDoesNot) {
  SensorHealthMonitor m(defaults());
  Streams s;
  auto with = [&](bool water, double soc, bool leak = true, bool battery = true) {
    Readings r = s.step();
    if (leak && s.seq % 20 == 0) {  // 1 Hz
      hw::LeakStatus l;
      l.mutable_header()->set_stamp_s(s.t);
      l.set_water_detected(water);
      if (water)
        l.add_wet_housings("main");
      r.leak.push_back(l);
    }
    if (battery && s.seq % 20 == 0) {
      hw::BatteryStatus b;
      b.mutable_header()->set_stamp_s(s.t);
      b.set_state_of_charge(soc);
      b.set_voltage_v(24.5);
      r.battery.push_back(b);
    }
    return m.update(r, {}, s.t);
  };
  for (int i = 0; i < 100; ++i)
    EXPECT_TRUE(with(false, 0.8).new_faults.empty());
  std::vector<Sensor> seen;
  for (int i = 0; i < 100; ++i)
    for (auto f : with(i >= 40, 0.8).new_faults)
      seen.push_back(f);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0], Sensor::kLeak);
  EXPECT_EQ(m.status(Sensor::kLeak).fault, Fault::kWater);
  EXPECT_EQ(m.status(Sensor::kLeak).detail, "water in main");
  for (int i = 0; i < 100; ++i)  // dry again: still latched
    EXPECT_TRUE(with(false, 0.8).new_faults.empty());
  EXPECT_EQ(m.status(Sensor::kLeak).fault, Fault::kWater);
  // A charge out of range is dropped, not believed; under the reserve: low, once.
  seen.clear();
  for (int i = 0; i < 100; ++i)
    for (auto f : with(false, i < 40 ? 1.7 : 0.19).new_faults)
      seen.push_back(f);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0], Sensor::kBattery);
  EXPECT_EQ(m.status(Sensor::kBattery).fault, Fault::kLow);
  EXPECT_GT(m.status(Sensor::kBattery).dropped, 0u);
  EXPECT_NE(m.status(Sensor::kBattery).detail.find("charge 19.00 % under the reserve of 20 %"),
            std::string::npos)
      << m.status(Sensor::kBattery).detail;
  for (const auto ph :
       {telemetry::PHASE_NAV_INIT, telemetry::PHASE_APPROACH, telemetry::PHASE_DOCK_PUSH,
        telemetry::PHASE_VALVE_TURN, telemetry::PHASE_REDOCK}) {
    EXPECT_EQ(sensor_failsafe_for(Sensor::kLeak, ph, true, Fault::kWater), FailsafeAction::kAbort);
    EXPECT_EQ(sensor_failsafe_for(Sensor::kBattery, ph, true, Fault::kLow), FailsafeAction::kAbort);
    EXPECT_EQ(sensor_failsafe_for(Sensor::kLeak, ph, true, Fault::kLost), FailsafeAction::kNone);
  }
  EXPECT_EQ(sensor_failsafe_for(Sensor::kLeak, telemetry::PHASE_IDLE, true, Fault::kWater),
            FailsafeAction::kNone);
  EXPECT_EQ(sensor_failsafe_for(Sensor::kBattery, telemetry::PHASE_ABORT, true, Fault::kLow),
            FailsafeAction::kNone);

  // A fresh monitor whose leak detector goes silent: lost after leak_timeout_s.
  SensorHealthMonitor q(defaults());
  Streams u;
  auto leak_only = [&](bool on) {
    Readings r = u.step();
    if (on && u.seq % 20 == 0) {
      hw::LeakStatus l;
      l.mutable_header()->set_stamp_s(u.t);
      r.leak.push_back(l);
    }
    return q.update(r, {}, u.t);
  };
  for (int i = 0; i < 100; ++i)
    leak_only(true);
  double lost_at = -1;
  for (int i = 0; i < 200 && lost_at < 0; ++i)
    for (auto f : leak_only(false).new_faults)
      if (f == Sensor::kLeak)
        lost_at = u.t;
  EXPECT_EQ(q.status(Sensor::kLeak).fault, Fault::kLost);
  EXPECT_NEAR(lost_at - 5.0, 5.0, 0.1);  // the last sample at 5.0 s, leak_timeout_s 5

  // A detector that says dry and names a wet housing cannot be read: dropped, then lost; water
  // with no housing named is water.
  SensorHealthMonitor g(defaults());
  Streams w;
  auto leak_says = [&](bool water, const char* housing) {
    Readings r = w.step();
    if (w.seq % 20 == 0) {
      hw::LeakStatus l;
      l.mutable_header()->set_stamp_s(w.t);
      l.set_water_detected(water);
      if (housing != nullptr)
        l.add_wet_housings(housing);
      r.leak.push_back(l);
    }
    return g.update(r, {}, w.t);
  };
  for (int i = 0; i < 100; ++i)
    leak_says(false, nullptr);
  for (int i = 0; i < 200; ++i)
    leak_says(false, "garbage-3");
  EXPECT_EQ(g.status(Sensor::kLeak).fault, Fault::kLost);
  EXPECT_GT(g.status(Sensor::kLeak).dropped, 0u);
  for (int i = 0; i < 40; ++i)
    leak_says(true, nullptr);
  EXPECT_EQ(g.status(Sensor::kLeak).fault, Fault::kWater);
}

TEST(SensorHealth, ConfigIsValidated) {
  auto c = defaults();
  c.set_stuck_s(0);
  try {
    SensorHealthMonitor m(c);
    ADD_FAILURE() << "stuck_s 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SensorHealthConfig.stuck_s"), std::string::npos);
  }
}
