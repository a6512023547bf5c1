#include "triton/control/pid.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace triton::control {

void validate_gains(const PidGains& g, const std::string& name) {
  auto check = [&](double v, const char* field, bool strictly_positive) {
    if (!std::isfinite(v) || v < 0.0 || (strictly_positive && v == 0.0)) {
      std::ostringstream os;
      os << name << "." << field << ": value " << v << " must be "
         << (strictly_positive ? "positive" : "non-negative") << " and finite";
      throw std::invalid_argument(os.str());
    }
  };
  check(g.kp, "kp", false);
  check(g.ki, "ki", false);
  check(g.kd, "kd", false);
  check(g.i_limit, "i_limit", false);
  check(g.out_limit, "out_limit", true);
  check(g.i_zone, "i_zone", false);
}

Pid::Pid(PidGains gains, const std::string& name) : gains_(gains) {
  validate_gains(gains_, name);
}

double Pid::update(double error, double measured_rate, double dt_s, double feedforward,
                   double limit) {
  if (!std::isfinite(error) || !std::isfinite(measured_rate) || !std::isfinite(feedforward)) {
    saturated_ = false;
    return 0.0;
  }
  const double lim =
      limit > 0.0 && std::isfinite(limit) ? std::min(limit, gains_.out_limit) : gains_.out_limit;
  const double base = feedforward + gains_.kp * error - gains_.kd * measured_rate;
  const bool in_zone = gains_.i_zone <= 0.0 || std::abs(error) <= gains_.i_zone;
  if (dt_s > 0.0 && std::isfinite(dt_s) && gains_.ki > 0.0 && in_zone) {
    const double candidate =
        std::clamp(integral_ + gains_.ki * error * dt_s, -gains_.i_limit, gains_.i_limit);
    const double u = base + candidate;
    // Conditional integration: only let the integral move if that does not drive an
    // already saturated output further into saturation.
    const bool winding = (u > lim && candidate > integral_) || (u < -lim && candidate < integral_);
    if (!winding)
      integral_ = candidate;
  } else if (!in_zone && integral_ * error < 0.0) {
    // Outside its zone the integral is frozen; one that opposes the error would hold the
    // error out there for good (the frozen integral balanced by kp x error), so it goes.
    integral_ = 0.0;
  }
  const double u = base + integral_;
  saturated_ = std::abs(u) > lim;
  return std::clamp(u, -lim, lim);
}

void Pid::set_integral(double value) {
  integral_ = std::isfinite(value) ? std::clamp(value, -gains_.i_limit, gains_.i_limit) : 0.0;
}

void Pid::reset() {
  integral_ = 0.0;
  saturated_ = false;
}

}  // namespace triton::control
