// The actuator drivers' watchdog: a set-point older than its timeout is replaced by zero, once
// per silence; a fresh set-point re-arms it; zero commands and a timeout of 0 never trip.
#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

#include "triton/sim/actuator_watchdog.hpp"

using triton::sim::ActuatorWatchdog;

namespace {
triton::hw::ThrusterSetpoints thrust(double s) {
  triton::hw::ThrusterSetpoints sp;
  for (int i = 0; i < 5; ++i)
    sp.add_setpoint(i < 2 ? s : 0.0);
  return sp;
}
triton::hw::ArmJointVelocityCommand qdot(double v) {
  triton::hw::ArmJointVelocityCommand c;
  for (int i = 0; i < 4; ++i)
    c.add_qdot_radps(i == 1 ? v : 0.0);
  return c;
}
}  // namespace

TEST(ActuatorWatchdog, ZeroesAStaleSetpointOnceAndReArmsOnTheNext) {
  ActuatorWatchdog wd({0.5, 0.5});
  wd.thrusters_set(thrust(0.6), 10.0);
  for (int i = 0; i < 50; ++i)
    EXPECT_FALSE(wd.update(10.0 + 0.01 * i).zero_thrusters) << i;
  EXPECT_FALSE(wd.update(10.5).zero_thrusters);  // at the timeout exactly: still held
  auto o = wd.update(10.51);
  EXPECT_TRUE(o.zero_thrusters);
  EXPECT_FALSE(o.zero_arm);
  ASSERT_EQ(o.events.size(), 1U);
  EXPECT_EQ(o.events[0], "thrusters zeroed: no set-point for 0.51 s");
  // Once: the zero is applied and stays until a new set-point.
  EXPECT_FALSE(wd.update(11.0).zero_thrusters);
  EXPECT_FALSE(wd.update(100.0).zero_thrusters);
  EXPECT_EQ(wd.thruster_trips(), 1U);
  wd.thrusters_set(thrust(0.3), 100.0);
  EXPECT_FALSE(wd.update(100.4).zero_thrusters);
  EXPECT_TRUE(wd.update(100.6).zero_thrusters);
  EXPECT_EQ(wd.thruster_trips(), 2U);
}

TEST(ActuatorWatchdog, SetpointsThatKeepComingNeverTrip) {
  ActuatorWatchdog wd({0.5, 0.5});
  for (double t = 0; t < 600; t += 0.1) {
    wd.thrusters_set(thrust(0.6), t);
    wd.arm_set(qdot(0.2), t);
    const auto o = wd.update(t + 0.05);
    ASSERT_FALSE(o.zero_thrusters || o.zero_arm) << t;
  }
  EXPECT_EQ(wd.thruster_trips() + wd.arm_trips(), 0U);
}

TEST(ActuatorWatchdog, ArmHasItsOwnTimeoutAndZeroCommandsNeverTrip) {
  ActuatorWatchdog wd({0.5, 0.2});
  wd.thrusters_set(thrust(0.0), 0.0);  // already still: nothing to zero
  wd.arm_set(qdot(0.2), 0.0);
  const auto o = wd.update(0.25);
  EXPECT_TRUE(o.zero_arm);
  EXPECT_FALSE(o.zero_thrusters);
  ASSERT_EQ(o.events.size(), 1U);
  EXPECT_EQ(o.events[0], "arm joint velocities zeroed: no command for 0.25 s");
  EXPECT_FALSE(wd.update(10).zero_thrusters);
  wd.arm_set(qdot(0.0), 20.0);
  EXPECT_FALSE(wd.update(30).zero_arm);
  EXPECT_EQ(wd.arm_trips(), 1U);
  EXPECT_EQ(wd.thruster_trips(), 0U);
}

TEST(ActuatorWatchdog, OffAtZeroAndABadTimeoutRefused) {
  ActuatorWatchdog off({0, 0});
  off.thrusters_set(thrust(0.6), 0);
  off.arm_set(qdot(0.2), 0);
  const auto o = off.update(1e6);
  EXPECT_FALSE(o.zero_thrusters || o.zero_arm);
  try {
    ActuatorWatchdog bad({-1, 0.5});
    ADD_FAILURE() << "accepted a negative timeout";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "ActuatorWatchdog: thruster_timeout_s must be >= 0 (0 = off), got -1.000000");
  }
  EXPECT_THROW(ActuatorWatchdog({0.5, std::numeric_limits<double>::quiet_NaN()}),
               std::invalid_argument);
}
