// Sensor fault injection (a component of the simulator): what the hardware interface carries
// is altered after the sensors sampled it, per SimFault (off, stuck, garbage, delayed,
// intermittent, biased) on the DVL, AHRS, depth sensor, the USBL fixes delivered to the
// vehicle, a camera, the leak detectors or the battery monitor, for a window of simulated
// time. The faults come from the scenario (SimConfig.fault), `triton-sim --fault SPEC` and the
// sim.fault topic, and each change is reported once as an event ("fault dvl off from 120.0 s").
#pragma once

#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"

namespace triton::sim {

struct SensorOutputs;

// "SENSOR:MODE[=VALUE]@START[+DURATION]", e.g. "dvl:off@120", "ahrs:stuck@60+30",
// "depth:biased=0.5@100", "front_camera:delayed=2@40", "leak:biased=1@200" (water),
// "battery:biased=-0.9@100". Sensors: dvl, ahrs, depth, usbl, front_camera, stereo_camera,
// leak, battery; modes: off, stuck, garbage, delayed, intermittent, biased.
// Throws std::invalid_argument naming the spec and what is wrong with it.
triton::config::SimFault parse_fault(const std::string& spec);
// The spec back ("dvl:off@120"), for logs.
std::string fault_name(const triton::config::SimFault& f);
// Throws std::invalid_argument naming the problem: no sensor or mode, a negative delay or
// turn, biased on a camera.
void validate_fault(const triton::config::SimFault& f);

class SensorFaults {
 public:
  explicit SensorFaults(const std::vector<triton::config::SimFault>& faults = {});
  // Adds a fault (validated; throws std::invalid_argument).
  void add(const triton::config::SimFault& f);
  // Alters `out` (everything the hardware interface produced in the step ending at t_s) and
  // returns the events of faults that began or ended.
  std::vector<std::string> apply(SensorOutputs* out, double t_s);
  const std::vector<triton::config::SimFault>& faults() const { return faults_; }

 private:
  template <class M>
  struct Channel {
    bool have_last = false;
    M last;                       // the last sample before the fault (for stuck)
    std::deque<M> held;           // delayed samples
    std::vector<double> release;  // their delivery times
  };
  struct State {
    bool was_active = false;
  };
  // The fault in force on `sensor` at t_s (the first listed), or nullptr.
  const triton::config::SimFault* in_force(triton::config::SimFault::Sensor sensor,
                                           double t_s) const;
  template <class M>
  void run(const triton::config::SimFault* f, std::vector<M>* samples, Channel<M>* ch, double t_s);

  std::vector<triton::config::SimFault> faults_;
  std::vector<State> state_;
  Channel<triton::hw::DvlVelocity> dvl_;
  Channel<triton::hw::AhrsAttitude> ahrs_;
  Channel<triton::hw::Depth> depth_;
  Channel<triton::hw::UsblFix> usbl_;
  Channel<triton::hw::LeakStatus> leak_;
  Channel<triton::hw::BatteryStatus> battery_;
  Channel<triton::hw::CameraImage> front_, stereo_left_, stereo_right_;
};

}  // namespace triton::sim
