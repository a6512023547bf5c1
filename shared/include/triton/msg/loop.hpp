// A small event loop for node shells: sockets with callbacks, periodic timers
// on a Clock (wall or simulated), stops on SIGINT/SIGTERM.
#pragma once

#include <chrono>
#include <functional>
#include <vector>
#include <zmq.hpp>

#include "triton/clock.hpp"

namespace triton::msg {

class Loop {
 public:
  explicit Loop(const Clock& clock) : clock_(clock) {}

  // Call on_readable whenever `s` has input.
  void add(zmq::socket_t& s, std::function<void()> on_readable);
  // Call fn(now_s) every period_s of the loop's clock (wall or simulated),
  // first at the next turn; now_s is the loop clock's time. Paced by the clock's pace_s():
  // on the wall clock the monotonic clock, so a backward step of the system clock does not
  // hold the timers back.
  void every(double period_s, std::function<void(double now_s)> fn);
  // Same, but paced by the monotonic wall clock whatever the loop's clock
  // (liveness: heartbeats promise wall-clock periods). fn still gets the
  // loop clock's time.
  void every_wall(double period_s, std::function<void(double now_s)> fn);

  // One turn: wait up to max_wait (less if a timer is due) and dispatch.
  void run_once(std::chrono::milliseconds max_wait);
  // Turn until stop() or a shutdown signal.
  void run(std::chrono::milliseconds max_wait = std::chrono::milliseconds(20));
  void stop() { stopped_ = true; }
  // Rounds whose handlers a signal interrupted (a ZeroMQ call threw EINTR), count.
  unsigned long interrupted() const { return interrupted_; }

 private:
  struct Timer {
    double period_s;
    double next_s;
    bool wall;
    std::function<void(double)> fn;
  };
  const Clock& clock_;
  std::vector<zmq::pollitem_t> items_;
  std::vector<std::function<void()>> handlers_;
  std::vector<Timer> timers_;
  bool stopped_ = false;
  unsigned long interrupted_ = 0;
};

}  // namespace triton::msg
