#include "triton/sim/sensors.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "triton/geometry.hpp"

namespace triton::sim {

namespace {
void header(triton::common::Header* h, double t_s, uint64_t* seq, const char* source,
            const char* frame) {
  h->set_stamp_s(t_s);
  h->set_seq((*seq)++);
  h->set_source(source);
  h->set_frame_id(frame);
}
bool lost(std::mt19937_64& rng, double p) {
  if (p <= 0) {
    return false;
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return u(rng) < p;
}
bool happens(std::mt19937_64& rng, double p) {
  return lost(rng, p);
}

// The error models' own generators, one per model: the sensor's seed mixed with the
// model's constant by SplitMix64. A model that is off draws nothing, and no model draws
// from the sensor's original stream, so outputs with every model off are unchanged and
// switching one model on leaves the others' draws as they were.
enum Stream : uint64_t {
  kDvlSpike = 1,
  kDvlNear,
  kDvlScale,
  kDvlMisalign,
  kAhrsGaussMarkov,
  kAhrsMagnetic,
  kAhrsMount,
  kDepthSpike,
  kUsblOutlier,
  kUsblHeadYaw,
  kUsblHeadPosition,
  kUsblSoundSpeed,
};
std::mt19937_64 stream(uint64_t seed, Stream model) {
  uint64_t z = (seed ^ (0xd1b54a32d192ed03ULL * model)) + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return std::mt19937_64(z ^ (z >> 31));
}

// N(0, sigma); 0 without a draw for sigma 0 (e.g. no time since the last sample).
double gauss(std::mt19937_64& g, double sigma) {
  if (!(sigma > 0)) {
    return 0;
  }
  std::normal_distribution<double> n(0.0, sigma);
  return n(g);
}

// Spike size: size * U(0.5, 1.5), so a spike is never a small error.
double spike_size(std::mt19937_64& g, double size) {
  std::uniform_real_distribution<double> u(0.5, 1.5);
  return size * u(g);
}

// A spike in a random direction (uniform on the sphere), with probability p; else zero.
Vec3 spike3(std::mt19937_64& g, double p, double size) {
  if (!happens(g, p)) {
    return Vec3::Zero();
  }
  std::normal_distribution<double> n(0.0, 1.0);
  Vec3 d(n(g), n(g), n(g));
  while (d.norm() < 1e-9) {
    d = Vec3(n(g), n(g), n(g));
  }
  return d.normalized() * spike_size(g, size);
}

Mat3 Rz(double yaw_rad) {
  return Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()).toRotationMatrix();
}
}  // namespace

RateSchedule::RateSchedule(double rate_hz, double phase_s)
    : period_s_(1.0 / rate_hz), next_s_(phase_s) {
  if (!(rate_hz > 0)) {
    throw std::invalid_argument("rate_hz: " + std::to_string(rate_hz) + " must be > 0");
  }
}

bool RateSchedule::due(double t_s) {
  // Half a microsecond of slack absorbs floating-point step sums.
  if (t_s + 5e-7 < next_s_) {
    return false;
  }
  next_s_ += period_s_;
  if (next_s_ < t_s) {
    next_s_ = t_s + period_s_;  // fell behind (large step): re-phase, no bursts
  }
  return true;
}

DvlSensor::DvlSensor(const triton::config::SimDvl& cfg, uint64_t seed)
    : cfg_(cfg),
      rng_(seed),
      sched_(cfg.rate_hz()),
      spike_rng_(stream(seed, kDvlSpike)),
      near_rng_(stream(seed, kDvlNear)) {
  std::normal_distribution<double> n(0.0, cfg.bias_sigma_mps());
  bias_ = Vec3(n(rng_), n(rng_), n(rng_));
  if (cfg.scale_factor_sigma() > 0) {
    auto g = stream(seed, kDvlScale);
    scale_error_ = gauss(g, cfg.scale_factor_sigma());
  }
  if (cfg.misalignment_yaw_sigma_rad() > 0) {
    auto g = stream(seed, kDvlMisalign);
    misalign_yaw_ = gauss(g, cfg.misalignment_yaw_sigma_rad());
    R_mis_ = Rz(misalign_yaw_);
  }
}

std::optional<triton::hw::DvlVelocity> DvlSensor::sample(double t_s, const BodyState& s,
                                                         double seabed_depth_m, const Pose& T_w_p,
                                                         const Panel& panel) {
  if (!sched_.due(t_s) || !cfg_.enabled()) {
    return std::nullopt;
  }
  triton::hw::DvlVelocity m;
  header(m.mutable_header(), t_s, &seq_, "dvl", "B");
  const Vec3 r = to_vec(cfg_.position_b_m());
  const Vec3 head_w = s.p_w + s.q_w_b * r;
  const double altitude = seabed_depth_m - head_w.z();
  bool lock = altitude >= cfg_.min_altitude_m() && altitude <= cfg_.max_altitude_m() &&
              !lost(rng_, cfg_.dropout_probability());
  // Beams on the structure: bad returns, lock lost (drawn only when near).
  if (cfg_.structure_dropout_distance_m() > 0 && cfg_.structure_dropout_probability() > 0 &&
      panel.distance_m(T_w_p.inverse() * head_w) <= cfg_.structure_dropout_distance_m() &&
      lost(near_rng_, cfg_.structure_dropout_probability())) {
    lock = false;
  }
  std::normal_distribution<double> n(0.0, cfg_.sigma_mps());
  Vec3 v;
  if (scale_error_ != 0 || misalign_yaw_ != 0) {
    const Vec3 v_true = s.v_b + s.w_b.cross(r);
    v = (1 + scale_error_) * (R_mis_ * v_true) + bias_ + Vec3(n(rng_), n(rng_), n(rng_));
  } else {
    v = s.v_b + s.w_b.cross(r) + bias_ + Vec3(n(rng_), n(rng_), n(rng_));
  }
  if (cfg_.spike_probability() > 0) {
    v += spike3(spike_rng_, cfg_.spike_probability(), cfg_.spike_mps());
  }
  m.set_bottom_lock(lock);
  if (lock) {
    fill(v, m.mutable_v_b_mps());
    m.set_altitude_m(altitude);
  }
  m.set_sigma_mps(cfg_.sigma_mps());
  return m;
}

AhrsSensor::AhrsSensor(const triton::config::SimAhrs& cfg, uint64_t seed)
    : cfg_(cfg), rng_(seed), sched_(cfg.rate_hz()), gm_stream_(stream(seed, kAhrsGaussMarkov)) {
  std::normal_distribution<double> n(0.0, cfg.bias_yaw_sigma_rad());
  yaw_bias_ = n(rng_);
  if (cfg.heading_gm_sigma_rad() > 0) {
    gm_rad_ = gauss(gm_stream_, cfg.heading_gm_sigma_rad());  // starts stationary
  }
  if (cfg.magnetic_amplitude_rad() > 0) {
    auto g = stream(seed, kAhrsMagnetic);
    std::bernoulli_distribution sign(0.5);
    mag_amp_rad_ = sign(g) ? cfg.magnetic_amplitude_rad() : -cfg.magnetic_amplitude_rad();
  }
  if (cfg.mount_sigma_rad() > 0) {
    auto g = stream(seed, kAhrsMount);
    for (int k = 0; k < 3; ++k) {
      mount_rpy_[k] = gauss(g, cfg.mount_sigma_rad());
    }
    R_b_s_ = triton::geometry::rot_zyx(mount_rpy_.x(), mount_rpy_.y(), mount_rpy_.z());
    mounted_off_ = true;
  }
}

double AhrsSensor::magnetic_offset_rad(double distance_m) const {
  const double r0 = cfg_.magnetic_r0_m();
  return mag_amp_rad_ * std::pow(r0 / std::max(distance_m, r0), 3);
}

std::optional<triton::hw::AhrsAttitude> AhrsSensor::sample(double t_s, const BodyState& s,
                                                           const Pose& T_w_p, const Panel& panel) {
  const bool due = sched_.due(t_s);
  if (due && cfg_.heading_gm_sigma_rad() > 0) {
    // Exact discretisation over the time since the last sample: stationary for any rate.
    const double a = std::exp(-(t_s - gm_last_s_) / cfg_.heading_gm_tau_s());
    gm_rad_ = a * gm_rad_ + gauss(gm_stream_, cfg_.heading_gm_sigma_rad() * std::sqrt(1 - a * a));
    gm_last_s_ = t_s;
  }
  if (!due || !cfg_.enabled() || lost(rng_, cfg_.dropout_probability())) {
    return std::nullopt;
  }
  triton::hw::AhrsAttitude m;
  header(m.mutable_header(), t_s, &seq_, "ahrs", "W");
  // A misaligned AHRS reports the attitude and rates of its own frame S as B's.
  const Vec3 e = mounted_off_ ? triton::geometry::rpy_zyx(s.q_w_b.toRotationMatrix() * R_b_s_)
                              : triton::geometry::rpy_zyx(s.q_w_b.toRotationMatrix());
  const Vec3 w_b = mounted_off_ ? Vec3(R_b_s_.transpose() * s.w_b) : s.w_b;
  if (mag_amp_rad_ != 0) {
    mag_offset_rad_ = magnetic_offset_rad(panel.distance_m(T_w_p.inverse() * s.p_w));
  }
  std::normal_distribution<double> rp(0.0, cfg_.sigma_rp_rad());
  std::normal_distribution<double> yw(0.0, cfg_.sigma_yaw_rad());
  std::normal_distribution<double> gr(0.0, cfg_.sigma_rate_radps());
  m.set_roll_rad(triton::geometry::wrap_pi(e.x() + rp(rng_)));
  m.set_pitch_rad(e.y() + rp(rng_));
  double yaw = e.z() + yaw_bias_ + yw(rng_);
  if (cfg_.heading_gm_sigma_rad() > 0 || mag_amp_rad_ != 0) {
    yaw += gm_rad_ + mag_offset_rad_;
  }
  m.set_yaw_rad(triton::geometry::wrap_pi(yaw));
  fill(Vec3(w_b + Vec3(gr(rng_), gr(rng_), gr(rng_))), m.mutable_omega_b_radps());
  m.set_sigma_yaw_rad(cfg_.sigma_yaw_rad());
  return m;
}

DepthSensor::DepthSensor(const triton::config::SimDepth& cfg, uint64_t seed)
    : cfg_(cfg), rng_(seed), sched_(cfg.rate_hz()), spike_rng_(stream(seed, kDepthSpike)) {
  std::normal_distribution<double> n(0.0, cfg.bias_sigma_m());
  bias_ = n(rng_);
}

std::optional<triton::hw::Depth> DepthSensor::sample(double t_s, const BodyState& s) {
  if (!sched_.due(t_s) || !cfg_.enabled() || lost(rng_, cfg_.dropout_probability())) {
    return std::nullopt;
  }
  triton::hw::Depth m;
  header(m.mutable_header(), t_s, &seq_, "depth", "W");
  std::normal_distribution<double> n(0.0, cfg_.sigma_m());
  double depth = s.p_w.z() + bias_ + n(rng_);
  if (happens(spike_rng_, cfg_.spike_probability())) {
    std::bernoulli_distribution up(0.5);
    const double size = spike_size(spike_rng_, cfg_.spike_m());
    depth += up(spike_rng_) ? -size : size;
  }
  m.set_depth_m(depth);
  m.set_sigma_m(cfg_.sigma_m());
  return m;
}

UsblHead::UsblHead(const triton::config::SimUsbl& cfg, uint64_t seed)
    : cfg_(cfg),
      rng_(seed),
      veh_(1.0 / cfg.vehicle_period_s(), cfg.vehicle_period_s()),
      pan_(1.0 / cfg.panel_period_s(), 0.5 * cfg.vehicle_period_s()),
      outlier_rng_(stream(seed, kUsblOutlier)),
      true_c_(cfg.sound_speed_mps()) {
  if (cfg.min_delay_s() > cfg.max_delay_s()) {
    throw std::invalid_argument("usbl.min_delay_s: " + std::to_string(cfg.min_delay_s()) +
                                " is above usbl.max_delay_s");
  }
  if (cfg.head_yaw_sigma_rad() > 0) {
    auto g = stream(seed, kUsblHeadYaw);
    yaw_bias_ = gauss(g, cfg.head_yaw_sigma_rad());
    geometry_off_ = true;
  }
  if (cfg.head_position_sigma_m() > 0) {
    auto g = stream(seed, kUsblHeadPosition);
    for (int k = 0; k < 3; ++k) {
      head_offset_[k] = gauss(g, cfg.head_position_sigma_m());
    }
    geometry_off_ = true;
  }
  const double c_lo = cfg.true_sound_speed_min_mps(), c_hi = cfg.true_sound_speed_max_mps();
  if (c_lo > 0 || c_hi > 0) {
    if (c_lo < 1300 || c_lo > c_hi) {
      throw std::invalid_argument(
          "usbl.true_sound_speed_min_mps: " + std::to_string(c_lo) +
          " must be in [1300, usbl.true_sound_speed_max_mps = " + std::to_string(c_hi) + "]");
    }
    auto g = stream(seed, kUsblSoundSpeed);
    std::uniform_real_distribution<double> u(c_lo, c_hi);
    true_c_ = u(g);
    range_scale_ = cfg.sound_speed_mps() / true_c_;
    geometry_off_ = true;
  }
}

std::optional<triton::hw::UsblFix> UsblHead::fix(double t_s, const Vec3& p_w, uint32_t id,
                                                 triton::hw::TransponderRole role) {
  if (lost(rng_, cfg_.dropout_probability())) {
    return std::nullopt;
  }
  const Vec3 head_w = to_vec(cfg_.head_w_m());
  Vec3 p_seen_w = p_w;  // where the head places the transponder, before noise
  double range;
  if (geometry_off_) {
    // The head measures from where it really is, with its own heading error and the
    // assumed sound speed, and refers the fix to where it is believed to be.
    const Vec3 rel_w = p_w - (head_w + head_offset_);
    range = rel_w.norm();
    p_seen_w = head_w + range_scale_ * (Rz(yaw_bias_) * rel_w);
  } else {
    range = (p_w - head_w).norm();
  }
  const double sigma = cfg_.sigma_m() + cfg_.sigma_per_range() * range;
  std::normal_distribution<double> n(0.0, sigma);
  triton::hw::UsblFix f;
  f.mutable_header()->set_stamp_s(t_s);
  f.mutable_header()->set_seq(seq_++);
  f.mutable_header()->set_source("usbl_head");
  f.mutable_header()->set_frame_id("W");
  f.set_transponder_id(id);
  f.set_role(role);
  Vec3 q_w = p_seen_w + Vec3(n(rng_), n(rng_), n(rng_));
  if (cfg_.outlier_probability() > 0) {
    q_w += spike3(outlier_rng_, cfg_.outlier_probability(), cfg_.outlier_m());  // multipath
  }
  fill(q_w, f.mutable_p_w_m());
  f.set_sigma_m(sigma);
  return f;
}

std::vector<triton::hw::UsblFix> UsblHead::sample(double t_s, const Vec3& vehicle_w,
                                                  const Vec3& panel_w) {
  std::vector<triton::hw::UsblFix> out;
  const bool v = veh_.due(t_s);
  const bool p = pan_.due(t_s);
  if (!cfg_.enabled()) {
    return out;
  }
  if (v) {
    if (auto f = fix(t_s, vehicle_w, cfg_.vehicle_id(), triton::hw::TRANSPONDER_VEHICLE)) {
      out.push_back(*f);
    }
  }
  if (p) {
    if (auto f = fix(t_s, panel_w, cfg_.panel_id(), triton::hw::TRANSPONDER_PANEL)) {
      out.push_back(*f);
    }
  }
  return out;
}

UsblDelay::UsblDelay(double min_delay_s, double max_delay_s, uint64_t seed)
    : min_s_(min_delay_s), max_s_(max_delay_s), rng_(seed) {
  if (min_delay_s < 0 || min_delay_s > max_delay_s) {
    throw std::invalid_argument("usbl delay: min_delay_s " + std::to_string(min_delay_s) +
                                " must be in [0, max_delay_s]");
  }
}

void UsblDelay::push(const triton::hw::UsblFix& fix) {
  std::uniform_real_distribution<double> u(min_s_, max_s_);
  const double at = std::max(fix.header().stamp_s() + u(rng_), last_delivery_s_);
  last_delivery_s_ = at;
  q_.push_back(fix);
  q_.back().set_received_s(at);
}

std::vector<triton::hw::UsblFix> UsblDelay::pop_due(double t_s) {
  std::vector<triton::hw::UsblFix> out;
  while (!q_.empty() && q_.front().received_s() <= t_s + 1e-9) {
    out.push_back(q_.front());
    q_.pop_front();
  }
  return out;
}

}  // namespace triton::sim
