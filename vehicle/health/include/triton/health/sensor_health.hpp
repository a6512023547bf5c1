// Sensor-health monitor of the vehicle (a component, no I/O): it watches what the hardware
// interface delivers (DVL, AHRS, depth, front camera, stereo pair) and the navigation filter's
// own figures, keeps samples that cannot be right out of the filter (not finite, out of range,
// jumps, spikes, late, frozen), and says which sensor is faulty since when and why: lost (no
// usable sample for its timeout), stuck (the same reading to the bit), refused by the filter's
// gate, or the navigation uncertain (position sigma over its bound). The reaction to a fault is
// the table sensor_failsafe_for(sensor, phase), in the spirit of the link-loss table
// (docs/navigation.md "Sensor health"); Autonomy applies it as it applies a link loss.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "triton/config/nav.pb.h"
#include "triton/failsafe_action.hpp"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::health {

enum class Sensor : int {
  kDvl = 0,
  kAhrs,
  kDepth,
  kFrontCamera,
  kStereoCamera,
  kNavigation,
  kLeak,     // the housings' water detectors (hw.leak)
  kBattery,  // the pack (hw.battery)
};
inline constexpr int kNumSensors = 8;
const char* sensor_name(Sensor s);  // "DVL", "AHRS", "depth", "front camera", ...

enum class Fault { kNone, kLost, kStuck, kJump, kGate, kUncertain, kWater, kLow };
// "lost", "stuck", "jumped", "refused by the filter", "uncertain", "water detected",
// "below its reserve"
const char* fault_name(Fault f);

// What to do when `s` turns faulty (fault `f`) in `phase` (docs/navigation.md has the table);
// `seated`: the docking manoeuvre has the vehicle docked (in DOCK_PUSH the push begins before
// it is). Water in a housing or the battery below its reserve: the mission's safe abort in
// every running phase; those two sensors merely silent: reported, no reaction.
FailsafeAction sensor_failsafe_for(Sensor s, telemetry::Phase phase, bool seated = true,
                                   Fault f = Fault::kLost);

// The samples of one update, as the hardware interface delivered them.
struct Readings {
  std::vector<hw::DvlVelocity> dvl;
  std::vector<hw::AhrsAttitude> ahrs;
  std::vector<hw::Depth> depth;
  std::vector<hw::CameraImage> images;
  std::vector<hw::LeakStatus> leak;
  std::vector<hw::BatteryStatus> battery;
};

// What the filter said after the previous update (Ekf counters and covariance).
struct FilterView {
  bool initialised = false;
  double position_sigma_m = 0;  // sqrt(max(P_xx, P_yy)) of the vehicle's position, m
  std::uint64_t dvl_accepted = 0, dvl_rejected_gate = 0;
  std::uint64_t depth_accepted = 0, depth_rejected_gate = 0;
};

struct SensorStatus {
  Fault fault = Fault::kNone;
  double since_s = 0;         // when the fault began (or the sensor was last healthy), s
  std::string detail;         // "no usable sample for 3.1 s (12 not finite)"
  std::uint64_t dropped = 0;  // samples kept out of the filter, since start
};

class SensorHealthMonitor {
 public:
  // Throws std::invalid_argument naming a bad field.
  explicit SensorHealthMonitor(const triton::config::SensorHealthConfig& cfg);

  struct Output {
    Readings usable;  // the samples the filter and the detectors may use
    // Sensors that turned faulty in this update (each once per fault), with the status.
    std::vector<Sensor> new_faults;
    std::vector<Sensor> recovered;  // sensors healthy again in this update
    std::vector<std::string> events;
  };
  // `in` arrived since the last update; t_s is the vehicle's clock; `filter` is what the filter
  // said after the last update.
  Output update(Readings in, const FilterView& filter, double t_s);

  const SensorStatus& status(Sensor s) const { return status_[static_cast<int>(s)]; }
  bool enabled() const { return cfg_.enabled(); }
  // One line per faulty sensor ("DVL lost: no usable sample for 3.1 s"), for telemetry.
  std::vector<std::string> faults() const;

 private:
  struct Track {
    bool seen = false;         // a sample ever arrived
    double last_usable_s = 0;  // arrival time of the last usable sample
    double last_stamp_s = -1e18;
    std::string last_bytes;    // the last usable reading, for the stuck test
    double same_since_s = -1;  // the reading has not changed since (stamp), or -1
    bool stuck_now = false;    // the latest well-formed sample was the same reading too long
    double ref_value = 0;      // the last usable heading / depth (jump test)
    double ref_stamp_s = -1e18;
    // Samples dropped as jumps that agree with each other: the sensor's level moved (a step,
    // not an outlier) when jump_run reaches 3.
    double jump_value = 0;
    int jump_run = 0;
    double jumped_s = -1;  // the last step, s (kJump is held stuck_s x 5 after it)
    std::string jump_detail;
    std::uint64_t not_finite = 0, jumps = 0, late = 0, undecodable = 0;
  };
  bool stuck(Track* tr, const std::string& reading, double stamp_s);
  // The jump test of a heading (angle) or depth `value`: true for an outlier to keep out, beyond
  // jump + max_rate x the time since the last usable sample. Not one when it and the two
  // dropped before it agree within jump / 2: the reading stepped and stays, the step is
  // recorded (kJump) and the sample is used, the reference then moving to it.
  bool outlier(Track* tr, double value, double stamp_s, double jump, double max_rate, bool angle,
               double t_s, const char* unit);
  void judge(Sensor s, const Track& tr, double timeout_s, double t_s, Output* out);
  void set(Sensor s, Fault f, const std::string& detail, double t_s, Output* out);

  triton::config::SensorHealthConfig cfg_;
  std::array<Track, kNumSensors> track_{};
  std::array<SensorStatus, kNumSensors> status_{};
  double uncertain_since_s_ = -1;
  double gate_since_s_[2] = {-1, -1};  // DVL, depth: refused with none accepted since
  FilterView last_filter_;
};

}  // namespace triton::health
