#include "triton/clock.hpp"

#include <chrono>

namespace triton {

double WallClock::now_s() const {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

double WallClock::pace_s() const {
  return monotonic_s();
}

bool SteppedClock::set(double t_s) {
  double cur = t_s_.load(std::memory_order_acquire);
  while (t_s >= cur) {
    if (t_s_.compare_exchange_weak(cur, t_s, std::memory_order_acq_rel))
      return true;
  }
  return false;
}

double monotonic_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace triton
