// The actuator drivers' watchdog, as the simulator plays the drivers: a thruster set-point or
// an arm joint-velocity command older than its timeout is replaced by zero until the next one
// arrives, as an ESC stops on signal loss. A vehicle process that crashes or stalls then leaves
// the thrusters and the arm still, not pushing on its last command for ever. A component: no
// I/O; time passed in (the simulator's time, which stands for the drivers' own clock).
#pragma once

#include <string>
#include <vector>

#include "triton/hw.pb.h"

namespace triton::sim {

struct ActuatorWatchdogConfig {
  double thruster_timeout_s = 0.5;  // set-point age at which thrust goes to zero, s; 0 = off
  double arm_timeout_s = 0.5;       // command age at which joint velocities go to zero, s; 0 = off
};

class ActuatorWatchdog {
 public:
  // Throws std::invalid_argument for a negative or non-finite timeout.
  explicit ActuatorWatchdog(ActuatorWatchdogConfig config);

  void thrusters_set(const hw::ThrusterSetpoints& sp, double now_s);
  void arm_set(const hw::ArmJointVelocityCommand& cmd, double now_s);

  struct Outputs {
    // Apply zero now (each once per silence: a zero command already applied is not re-sent).
    bool zero_thrusters = false;
    bool zero_arm = false;
    std::vector<std::string> events;  // what was zeroed and after how long
  };
  Outputs update(double now_s);

  unsigned long thruster_trips() const { return thruster_.trips; }
  unsigned long arm_trips() const { return arm_.trips; }

 private:
  struct Channel {
    double set_s = 0;
    bool moving = false;  // the last command applied is not all zero
    unsigned long trips = 0;
  };
  static bool trip(Channel* c, double timeout_s, double now_s);

  ActuatorWatchdogConfig config_;
  Channel thruster_, arm_;
};

}  // namespace triton::sim
