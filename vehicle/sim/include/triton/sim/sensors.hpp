// Navigation sensors (DVL, AHRS, depth), the surface USBL head and the
// acoustic delivery delay of its fixes. Each sensor has a rate, noise, bias
// and a dropout switch; each sample is stamped with its measurement time.
// The sea-trial error models (Gauss-Markov heading, the panel's magnetic
// disturbance, mounting misalignments, scale factor, spikes and outliers,
// near-structure DVL dropouts, USBL head calibration and sound speed) draw
// from their own generators, so with them off the original streams and
// outputs are unchanged.
#pragma once

#include <deque>
#include <optional>
#include <random>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"
#include "triton/sim/dynamics.hpp"
#include "triton/sim/world.hpp"

namespace triton::sim {

// Fixed-rate schedule: due(t) is true once per period.
class RateSchedule {
 public:
  explicit RateSchedule(double rate_hz, double phase_s = 0);
  bool due(double t_s);

 private:
  double period_s_, next_s_;
};

class DvlSensor {
 public:
  DvlSensor(const triton::config::SimDvl& cfg, uint64_t seed);
  // T_w_p and panel: where the structure is that the beams can hit.
  std::optional<triton::hw::DvlVelocity> sample(double t_s, const BodyState& s,
                                                double seabed_depth_m, const Pose& T_w_p,
                                                const Panel& panel);
  const Vec3& bias() const { return bias_; }
  // Drawn per run: v = (1 + scale_factor_error) Rz(misalignment_yaw) v_true + bias + noise.
  double scale_factor_error() const { return scale_error_; }
  double misalignment_yaw_rad() const { return misalign_yaw_; }
  void set_enabled(bool on) { cfg_.set_enabled(on); }

 private:
  triton::config::SimDvl cfg_;
  std::mt19937_64 rng_;
  RateSchedule sched_;
  Vec3 bias_;
  uint64_t seq_ = 0;
  std::mt19937_64 spike_rng_, near_rng_;
  double scale_error_ = 0, misalign_yaw_ = 0;
  Mat3 R_mis_ = Mat3::Identity();
};

class AhrsSensor {
 public:
  AhrsSensor(const triton::config::SimAhrs& cfg, uint64_t seed);
  // T_w_p and panel: where the steel structure is that deflects the compass.
  std::optional<triton::hw::AhrsAttitude> sample(double t_s, const BodyState& s, const Pose& T_w_p,
                                                 const Panel& panel);
  double yaw_bias_rad() const { return yaw_bias_; }
  // The Gauss-Markov heading error at the last sample, rad (0 when off).
  double heading_gm_rad() const { return gm_rad_; }
  // The magnetic heading offset at the last sample, rad (0 when off).
  double magnetic_offset_rad() const { return mag_offset_rad_; }
  // Signed offset within r0 of the structure, drawn per run, rad; offset at a distance.
  double magnetic_amplitude_rad() const { return mag_amp_rad_; }
  double magnetic_offset_rad(double distance_m) const;
  // Mounting misalignment (roll, pitch, yaw of the sensor frame in B), drawn per run, rad.
  const Vec3& mount_rpy_rad() const { return mount_rpy_; }
  void set_enabled(bool on) { cfg_.set_enabled(on); }

 private:
  triton::config::SimAhrs cfg_;
  std::mt19937_64 rng_;
  RateSchedule sched_;
  double yaw_bias_;
  uint64_t seq_ = 0;
  std::mt19937_64 gm_stream_;
  double gm_rad_ = 0, gm_last_s_ = 0, mag_amp_rad_ = 0, mag_offset_rad_ = 0;
  Vec3 mount_rpy_ = Vec3::Zero();
  Mat3 R_b_s_ = Mat3::Identity();
  bool mounted_off_ = false;
};

class DepthSensor {
 public:
  DepthSensor(const triton::config::SimDepth& cfg, uint64_t seed);
  std::optional<triton::hw::Depth> sample(double t_s, const BodyState& s);
  double bias_m() const { return bias_; }
  void set_enabled(bool on) { cfg_.set_enabled(on); }

 private:
  triton::config::SimDepth cfg_;
  std::mt19937_64 rng_;
  RateSchedule sched_;
  double bias_;
  uint64_t seq_ = 0;
  std::mt19937_64 spike_rng_;
};

// The surface USBL head: fixes of the vehicle and panel transponders in W,
// stamped with the measurement time (the ping's reply time at the head).
class UsblHead {
 public:
  UsblHead(const triton::config::SimUsbl& cfg, uint64_t seed);
  std::vector<triton::hw::UsblFix> sample(double t_s, const Vec3& vehicle_w, const Vec3& panel_w);
  void set_enabled(bool on) { cfg_.set_enabled(on); }
  // Drawn per run: the head is at head_w_m + head_offset_w (fixes are referred to
  // head_w_m), sees bearings rotated by head_yaw_bias about z_W and measures slant range
  // times range_scale = assumed / true sound speed.
  double head_yaw_bias_rad() const { return yaw_bias_; }
  const Vec3& head_offset_w_m() const { return head_offset_; }
  double true_sound_speed_mps() const { return true_c_; }
  double range_scale() const { return range_scale_; }

 private:
  std::optional<triton::hw::UsblFix> fix(double t_s, const Vec3& p_w, uint32_t id,
                                         triton::hw::TransponderRole role);
  triton::config::SimUsbl cfg_;
  std::mt19937_64 rng_;
  RateSchedule veh_, pan_;
  uint64_t seq_ = 0;
  std::mt19937_64 outlier_rng_;
  double yaw_bias_ = 0, true_c_, range_scale_ = 1;
  Vec3 head_offset_ = Vec3::Zero();
  bool geometry_off_ = false;
};

// Stand-in for the acoustic link until the gateway carries fixes: delivers
// each fix after a uniform [min, max] delay, in order (the link is a queue).
class UsblDelay {
 public:
  UsblDelay(double min_delay_s, double max_delay_s, uint64_t seed);
  void push(const triton::hw::UsblFix& fix);
  // Fixes whose delivery time is <= t_s, with received_s set.
  std::vector<triton::hw::UsblFix> pop_due(double t_s);
  std::size_t pending() const { return q_.size(); }

 private:
  double min_s_, max_s_;
  std::mt19937_64 rng_;
  std::deque<triton::hw::UsblFix> q_;
  double last_delivery_s_ = -1e300;
};

}  // namespace triton::sim
