// The hardware-interface messages that arrive between two autonomy updates, bounded: camera
// frames by their bytes, every other stream by its count. When an update falls behind (a
// stalled loop, a slow detector run) the oldest go first and are counted, so a node never
// holds more than the budget however long it waits. A component: no I/O.
#pragma once

#include <cstddef>

#include "triton/autonomy/autonomy.hpp"

namespace triton::autonomy {

struct InputBufferConfig {
  std::size_t max_image_bytes = std::size_t{64} << 20;  // camera frames held, bytes (pixels)
  std::size_t max_samples = 4096;  // per stream (AHRS, DVL, depth, USBL, arm joints, currents)
};

class InputBuffer {
 public:
  // Throws std::invalid_argument naming a zero field.
  explicit InputBuffer(InputBufferConfig cfg);

  void add(const hw::AhrsAttitude& m) { push(&in_.ahrs, m); }
  void add(const hw::DvlVelocity& m) { push(&in_.dvl, m); }
  void add(const hw::Depth& m) { push(&in_.depth, m); }
  void add(const hw::UsblFix& m) { push(&in_.usbl, m); }
  void add(const hw::ArmJointState& m) { push(&in_.arm_state, m); }
  void add(const hw::ArmMotorCurrents& m) { push(&in_.arm_currents, m); }
  void add(const hw::LeakStatus& m) { push(&in_.leak, m); }
  void add(const hw::BatteryStatus& m) { push(&in_.battery, m); }
  // A frame larger than the whole budget is dropped at once (counted).
  void add(const hw::CameraImage& m);
  // Commands and the surface flag ride along unbounded (they are few and never dropped).
  Inputs& unbounded() { return in_; }

  // What arrived since the last take, oldest first; the buffer is empty after it.
  Inputs take();

  std::size_t image_bytes() const { return image_bytes_; }
  unsigned long dropped_images() const { return dropped_images_; }
  unsigned long dropped_samples() const { return dropped_samples_; }

 private:
  template <class T>
  void push(std::vector<T>* v, const T& m) {
    if (v->size() >= cfg_.max_samples) {
      v->erase(v->begin());
      ++dropped_samples_;
    }
    v->push_back(m);
  }

  InputBufferConfig cfg_;
  Inputs in_;
  std::size_t image_bytes_ = 0;
  unsigned long dropped_images_ = 0;
  unsigned long dropped_samples_ = 0;
};

}  // namespace triton::autonomy
