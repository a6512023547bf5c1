#include "triton/sim/actuator_watchdog.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace triton::sim {

namespace {
void check_timeout(const char* name, double v) {
  if (!std::isfinite(v) || v < 0)
    throw std::invalid_argument(std::string("ActuatorWatchdog: ") + name +
                                " must be >= 0 (0 = off), got " + std::to_string(v));
}
template <class Values>
bool any_nonzero(const Values& values) {
  for (double v : values) {
    if (v != 0)
      return true;
  }
  return false;
}
std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f s", s);
  return b;
}
}  // namespace

ActuatorWatchdog::ActuatorWatchdog(ActuatorWatchdogConfig config) : config_(config) {
  check_timeout("thruster_timeout_s", config_.thruster_timeout_s);
  check_timeout("arm_timeout_s", config_.arm_timeout_s);
}

void ActuatorWatchdog::thrusters_set(const hw::ThrusterSetpoints& sp, double now_s) {
  thruster_.set_s = now_s;
  thruster_.moving = any_nonzero(sp.setpoint());
}

void ActuatorWatchdog::arm_set(const hw::ArmJointVelocityCommand& cmd, double now_s) {
  arm_.set_s = now_s;
  arm_.moving = any_nonzero(cmd.qdot_radps());
}

bool ActuatorWatchdog::trip(Channel* c, double timeout_s, double now_s) {
  if (timeout_s <= 0 || !c->moving || now_s - c->set_s <= timeout_s)
    return false;
  c->moving = false;
  ++c->trips;
  return true;
}

ActuatorWatchdog::Outputs ActuatorWatchdog::update(double now_s) {
  Outputs o;
  const double thruster_age_s = now_s - thruster_.set_s;
  const double arm_age_s = now_s - arm_.set_s;
  o.zero_thrusters = trip(&thruster_, config_.thruster_timeout_s, now_s);
  o.zero_arm = trip(&arm_, config_.arm_timeout_s, now_s);
  if (o.zero_thrusters)
    o.events.push_back("thrusters zeroed: no set-point for " + seconds(thruster_age_s));
  if (o.zero_arm)
    o.events.push_back("arm joint velocities zeroed: no command for " + seconds(arm_age_s));
  return o;
}

}  // namespace triton::sim
