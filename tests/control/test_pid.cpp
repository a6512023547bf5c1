#include <gtest/gtest.h>

#include "triton/control/pid.hpp"

namespace triton::control {
namespace {

TEST(Pid, ProportionalIntegralSum) {
  Pid p({2.0, 0.5, 0.0, 10.0, 100.0}, "p");
  EXPECT_NEAR(p.update(1.0, 0.0, 0.0), 2.0, 1e-12);  // dt = 0: no integration
  EXPECT_NEAR(p.update(1.0, 0.0, 0.1), 2.0 + 0.05, 1e-12);
  EXPECT_NEAR(p.integral(), 0.05, 1e-12);
  EXPECT_NEAR(p.update(-1.0, 0.0, 0.1, 3.0), 3.0 - 2.0 + 0.0, 1e-12);  // integral back to 0
}

TEST(Pid, DerivativeActsOnTheMeasurementNotTheError) {
  Pid p({1.0, 0.0, 4.0, 0.0, 100.0}, "d");
  // A set-point step changes the error by 5 at once: no derivative kick, only kp * e.
  EXPECT_NEAR(p.update(0.0, 0.0, 0.1), 0.0, 1e-12);
  EXPECT_NEAR(p.update(5.0, 0.0, 0.1), 5.0, 1e-12);
  // A moving measurement (rate 0.5) is damped: -kd * rate.
  EXPECT_NEAR(p.update(5.0, 0.5, 0.1), 5.0 - 2.0, 1e-12);
}

TEST(Pid, IntegralClampedToItsLimit) {
  Pid p({0.0, 10.0, 0.0, 0.3, 100.0}, "i");
  for (int k = 0; k < 100; ++k)
    p.update(1.0, 0.0, 0.1);
  EXPECT_NEAR(p.integral(), 0.3, 1e-12);
}

TEST(Pid, NoWindupWhileSaturated) {
  // Output limit 1, large integral limit: a long saturated stretch must not fill the integral.
  Pid p({2.0, 1.0, 0.0, 50.0, 1.0}, "aw");
  for (int k = 0; k < 1000; ++k) {
    EXPECT_NEAR(p.update(5.0, 0.0, 0.1), 1.0, 1e-12);
    EXPECT_TRUE(p.saturated());
  }
  EXPECT_NEAR(p.integral(), 0.0, 1e-12);
  // When the error reverses, the output leaves saturation at once (no stored windup).
  const double u = p.update(-0.2, 0.0, 0.1);
  EXPECT_LT(u, 0.0);
  // A naive integrator would hold ~500 and stay saturated positive here.
}

TEST(Pid, IntegratesBackOutOfSaturation) {
  Pid p({0.0, 1.0, 0.0, 5.0, 1.0}, "aw2");
  p.set_integral(5.0);
  EXPECT_NEAR(p.update(-1.0, 0.0, 0.1), 1.0, 1e-12);  // saturated, but the error unwinds it
  EXPECT_NEAR(p.integral(), 4.9, 1e-12);
}

// The pose loops' gains (config/vehicle/control.pbtxt): kp 0.4, ki 0.02, i_limit 0.05 m/s,
// zone 5 cm.
TEST(Pid, IntegralIsNotFilledOutsideItsZoneAndKeepsHelpingThere) {
  Pid p({0.4, 0.02, 0.0, 0.05, 0.3, 0.05}, "z.pose");
  for (int k = 0; k < 1000; ++k)
    p.update(0.03, 0.0, 0.1);  // a steady 3 cm offset inside the zone fills it
  EXPECT_NEAR(p.integral(), 0.05, 1e-12);
  // A new waypoint 0.3 m further the same way: frozen, still pushing with the error.
  EXPECT_NEAR(p.update(0.3, 0.0, 0.1), 0.4 * 0.3 + 0.05, 1e-12);
  EXPECT_NEAR(p.integral(), 0.05, 1e-12);
  EXPECT_NEAR(p.update(0.2, 0.0, 0.1), 0.4 * 0.2 + 0.05, 1e-12);
}

TEST(Pid, IntegralThatWouldHoldTheErrorOutsideItsZoneIsDropped) {
  // Filled while seated: the vehicle pinned 3 cm from the set-point for minutes.
  Pid p({0.4, 0.02, 0.0, 0.05, 0.3, 0.05}, "z.pose");
  for (int k = 0; k < 1000; ++k)
    p.update(-0.03, 0.0, 0.1);
  EXPECT_NEAR(p.integral(), -0.05, 1e-12);
  // Then a waypoint 12.5 cm the other way: kept, the integral would cancel kp x error
  // (0.4 x 0.125 = 0.05) and the loop would ask for nothing, for ever.
  EXPECT_NEAR(p.update(0.125, 0.0, 0.1), 0.05, 1e-12);
  EXPECT_NEAR(p.integral(), 0.0, 1e-12);
  // Back inside the zone it integrates again, from zero.
  p.update(0.04, 0.0, 0.1);
  EXPECT_NEAR(p.integral(), 0.02 * 0.04 * 0.1, 1e-12);
}

TEST(Pid, RejectsBadGains) {
  EXPECT_THROW(Pid({-1.0, 0.0, 0.0, 0.0, 1.0}, "x.pose"), std::invalid_argument);
  EXPECT_THROW(Pid({1.0, 0.0, 0.0, 0.0, 0.0}, "x.pose"), std::invalid_argument);
  try {
    Pid({1.0, 0.0, -2.0, 0.0, 1.0}, "yaw.twist");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("yaw.twist.kd"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace triton::control
