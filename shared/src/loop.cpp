#include "triton/msg/loop.hpp"

#include <algorithm>
#include <cmath>

#include "triton/shutdown.hpp"

namespace triton::msg {

void Loop::add(zmq::socket_t& s, std::function<void()> on_readable) {
  items_.push_back({s.handle(), 0, ZMQ_POLLIN, 0});
  handlers_.push_back(std::move(on_readable));
}

void Loop::every(double period_s, std::function<void(double)> fn) {
  timers_.push_back({period_s, -INFINITY, false, std::move(fn)});
}

void Loop::every_wall(double period_s, std::function<void(double)> fn) {
  timers_.push_back({period_s, -INFINITY, true, std::move(fn)});
}

void Loop::run_once(std::chrono::milliseconds max_wait) {
  const double pace0 = clock_.pace_s();
  const double mono = monotonic_s();
  double wait_s = static_cast<double>(max_wait.count()) / 1000.0;
  for (const auto& t : timers_) {
    wait_s = std::min(wait_s, std::max(0.0, t.next_s - (t.wall ? mono : pace0)));
  }
  const auto wait = std::chrono::milliseconds(static_cast<long>(wait_s * 1000.0));
  try {
    if (items_.empty()) {
      zmq::poll(static_cast<zmq::pollitem_t*>(nullptr), 0, wait);
    } else {
      zmq::poll(items_.data(), items_.size(), wait);
    }
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR)
      throw;
    return;  // a signal: let the caller look at the shutdown flag
  }
  // A signal (SIGTERM, SIGINT) can interrupt any ZeroMQ call in a handler, even a
  // non-blocking one, which cppzmq throws as EINTR: that is the shutdown arriving, not a
  // failure; the caller looks at the shutdown flag (a readable socket is read next round).
  try {
    for (std::size_t i = 0; i < items_.size(); ++i) {
      if ((items_[i].revents & ZMQ_POLLIN) != 0)
        handlers_[i]();
    }
    const double t = clock_.now_s();
    const double pace = clock_.pace_s();
    const double tm = monotonic_s();
    for (auto& timer : timers_) {
      const double base = timer.wall ? tm : pace;
      if (base >= timer.next_s) {
        // Catch up without bursts after a long gap.
        timer.next_s = std::isinf(timer.next_s) || base - timer.next_s > timer.period_s
                           ? base + timer.period_s
                           : timer.next_s + timer.period_s;
        timer.fn(t);
      }
    }
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR)
      throw;
    ++interrupted_;
  }
}

void Loop::run(std::chrono::milliseconds max_wait) {
  while (!stopped_ && !shutdown_requested())
    run_once(max_wait);
}

}  // namespace triton::msg
