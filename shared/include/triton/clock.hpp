// Time sources. Components take time as an argument; nodes own a Clock.
#pragma once

#include <atomic>

namespace triton {

class Clock {
 public:
  virtual ~Clock() = default;
  // Current time, s. Wall clock: since the Unix epoch. Sim: simulated time.
  virtual double now_s() const = 0;
  // The time that paces timers and timeouts, s: it never steps back. A simulated clock's own
  // time; the wall clock's is the monotonic clock, so a step of the system clock (NTP, an
  // operator's `date`) moves the stamps but not the timers.
  virtual double pace_s() const { return now_s(); }
};

// The system clock.
class WallClock final : public Clock {
 public:
  double now_s() const override;
  double pace_s() const override;
};

// Time set from outside: by the simulator's clock topic in a node, or by a
// test stepping time. Never goes backwards: older values are ignored.
class SteppedClock final : public Clock {
 public:
  explicit SteppedClock(double start_s = 0.0) : t_s_(start_s) {}
  double now_s() const override { return t_s_.load(std::memory_order_acquire); }
  // Returns false (and keeps the time) if t_s is older than the current time.
  bool set(double t_s);
  void advance(double dt_s) { set(now_s() + dt_s); }

 private:
  std::atomic<double> t_s_;
};

// Monotonic wall time, s, for measuring durations (latency, CPU budgets).
double monotonic_s();

}  // namespace triton
