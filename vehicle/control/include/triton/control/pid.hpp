// A PID loop with the derivative on the measurement and anti-windup.
#pragma once

#include <string>

namespace triton::control {

struct PidGains {
  double kp = 0.0;         // output / error
  double ki = 0.0;         // output / (error s)
  double kd = 0.0;         // output / (error / s), applied to the measured rate
  double i_limit = 0.0;    // bound on the integral term, output units
  double out_limit = 1.0;  // bound on the output (feed-forward included), output units
  double i_zone = 0.0;     // integrate only while |error| <= i_zone, error units (0 = always)
};

// Throws std::invalid_argument naming `name` if a gain or limit is negative or not finite,
// or out_limit is not positive.
void validate_gains(const PidGains& g, const std::string& name);

// u = clamp(ff + kp e + I - kd * measured_rate, +-out_limit), with
//  - derivative on the measurement: a step of the set-point gives no derivative kick
//    (the caller passes the measured rate of the controlled quantity);
//  - anti-windup: I is clamped to +-i_limit, and it does not grow while the output is
//    saturated in the direction the error pushes (conditional integration), nor while
//    |error| > i_zone (integral separation; i_zone = 0 disables it). Outside the zone an
//    integral that opposes the error is dropped: frozen, it would balance kp x error and
//    keep the error outside the zone (e.g. a pose integral filled while seated against the
//    funnels, then a new waypoint).
class Pid {
 public:
  Pid() = default;
  Pid(PidGains gains, const std::string& name);

  // error = set-point - measurement; measured_rate = d(measurement)/dt; dt_s >= 0 (0: no
  // integration this step); feedforward in output units; limit > 0 lowers the output limit
  // for this call (min with out_limit).
  double update(double error, double measured_rate, double dt_s, double feedforward = 0.0,
                double limit = 0.0);
  void reset();
  // Overwrite the integral state (clamped to +-i_limit), e.g. to undo a step of integration
  // that an outer saturation (thruster allocation) made wind up.
  void set_integral(double value);

  double integral() const { return integral_; }
  bool saturated() const { return saturated_; }
  const PidGains& gains() const { return gains_; }

 private:
  PidGains gains_;
  double integral_ = 0.0;
  bool saturated_ = false;
};

}  // namespace triton::control
