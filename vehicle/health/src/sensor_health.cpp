#include "triton/health/sensor_health.hpp"

#include "triton/geometry.hpp"
#include "triton/mission_rules.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <stdexcept>

namespace triton::health {
namespace {

using telemetry::Phase;

std::string seconds(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f s", s);
  return b;
}

bool finite_all(std::initializer_list<double> v) {
  for (double x : v)
    if (!std::isfinite(x))
      return false;
  return true;
}

// An image whose bytes can be what its encoding says (the detector decodes it).
bool image_bytes_ok(const hw::CameraImage& im) {
  const std::string& d = im.data();
  switch (im.encoding()) {
    case hw::ENCODING_JPEG:
      return d.size() > 4 && static_cast<unsigned char>(d[0]) == 0xFF &&
             static_cast<unsigned char>(d[1]) == 0xD8;
    case hw::ENCODING_PNG:
      return d.size() > 8 && d.compare(1, 3, "PNG") == 0;
    case hw::ENCODING_MONO8:
    case hw::ENCODING_BGR8: {
      const std::size_t ch = im.encoding() == hw::ENCODING_BGR8 ? 3 : 1;
      return im.width_px() > 0 && im.height_px() > 0 && im.step_bytes() >= im.width_px() * ch &&
             d.size() == static_cast<std::size_t>(im.step_bytes()) * im.height_px();
    }
    default:
      return false;
  }
}

std::string bits(std::initializer_list<double> v) {
  std::string s;
  for (double x : v)
    s.append(reinterpret_cast<const char*>(&x), sizeof x);
  return s;
}

}  // namespace

const char* sensor_name(Sensor s) {
  switch (s) {
    case Sensor::kDvl:
      return "DVL";
    case Sensor::kAhrs:
      return "AHRS";
    case Sensor::kDepth:
      return "depth sensor";
    case Sensor::kFrontCamera:
      return "front camera";
    case Sensor::kStereoCamera:
      return "stereo camera";
    case Sensor::kNavigation:
      return "navigation";
    case Sensor::kLeak:
      return "leak detector";
    case Sensor::kBattery:
      return "battery";
  }
  return "?";
}

const char* fault_name(Fault f) {
  switch (f) {
    case Fault::kNone:
      return "healthy";
    case Fault::kLost:
      return "lost";
    case Fault::kStuck:
      return "stuck";
    case Fault::kJump:
      return "jumped";
    case Fault::kGate:
      return "refused by the filter";
    case Fault::kUncertain:
      return "uncertain";
    case Fault::kWater:
      return "water detected";
    case Fault::kLow:
      return "below its reserve";
  }
  return "?";
}

FailsafeAction sensor_failsafe_for(Sensor s, Phase phase, bool seated, Fault f) {
  if (s == Sensor::kLeak || s == Sensor::kBattery) {
    // A flooding housing or a pack near empty: leave the panel while the vehicle still can
    // (the abort parks the arm first when it is out). Silent detectors only get reported.
    const bool hazard = f == Fault::kWater || f == Fault::kLow;
    return hazard && phase_active(phase) ? FailsafeAction::kAbort : FailsafeAction::kNone;
  }
  const bool nav =
      s == Sensor::kDvl || s == Sensor::kAhrs || s == Sensor::kDepth || s == Sensor::kNavigation;
  // Pushing but not yet seated: still the docking approach.
  if (phase == telemetry::PHASE_DOCK_PUSH && !seated)
    phase = telemetry::PHASE_DOCK_APPROACH;
  switch (phase) {
    case telemetry::PHASE_NAV_INIT:
      return nav ? FailsafeAction::kAbort : FailsafeAction::kNone;  // do not begin blind
    case telemetry::PHASE_APPROACH:
    case telemetry::PHASE_RUNNING:
      // Far from the panel: stop where it is and wait for the operator.
      return nav ? FailsafeAction::kStopAndHold : FailsafeAction::kNone;
    case telemetry::PHASE_CENTER:
    case telemetry::PHASE_DOCK_APPROACH:
    case telemetry::PHASE_REDOCK:
      // Near the panel, docking on a wrong estimate or a frozen view risks a collision or a
      // false dock: back off (the abort manoeuvre).
      return nav || s == Sensor::kFrontCamera ? FailsafeAction::kAbort : FailsafeAction::kNone;
    case telemetry::PHASE_UNDOCK:
      return nav ? FailsafeAction::kStopAndHold : FailsafeAction::kNone;
    case telemetry::PHASE_DOCK_PUSH:
      return FailsafeAction::kNone;  // seated: the seat holds the pose, the push goes on
    case telemetry::PHASE_DETECT:
      // Docked; the valve and markers are found on the stereo pair.
      return s == Sensor::kStereoCamera ? FailsafeAction::kStayDockedHold : FailsafeAction::kNone;
    case telemetry::PHASE_ARM_INIT:
    case telemetry::PHASE_VALVE_TURN:
    case telemetry::PHASE_CONNECTOR_UNPLUG:
    case telemetry::PHASE_CONNECTOR_PLUG:
    case telemetry::PHASE_ARM_PARK:
      // The arm servos on the stereo pair: finish the safe step, park, hold docked.
      return s == Sensor::kStereoCamera ? FailsafeAction::kFinishSafePark : FailsafeAction::kNone;
    default:
      return FailsafeAction::kNone;  // idle, done, abort (the back-off goes on), unspecified
  }
}

SensorHealthMonitor::SensorHealthMonitor(const triton::config::SensorHealthConfig& cfg)
    : cfg_(cfg) {
  const std::pair<const char*, double> positive[] = {
      {"dvl_timeout_s", cfg.dvl_timeout_s()},
      {"ahrs_timeout_s", cfg.ahrs_timeout_s()},
      {"depth_timeout_s", cfg.depth_timeout_s()},
      {"camera_timeout_s", cfg.camera_timeout_s()},
      {"stuck_s", cfg.stuck_s()},
      {"jump_yaw_rad", cfg.jump_yaw_rad()},
      {"max_yaw_rate_radps", cfg.max_yaw_rate_radps()},
      {"jump_depth_m", cfg.jump_depth_m()},
      {"max_depth_rate_mps", cfg.max_depth_rate_mps()},
      {"max_delay_s", cfg.max_delay_s()},
      {"max_position_sigma_m", cfg.max_position_sigma_m()},
      {"covariance_hold_s", cfg.covariance_hold_s()},
      {"gate_fail_s", cfg.gate_fail_s()},
      {"leak_timeout_s", cfg.leak_timeout_s()},
      {"battery_timeout_s", cfg.battery_timeout_s()}};
  for (const auto& [name, v] : positive)
    if (!(v > 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("SensorHealthConfig.") + name + " must be > 0, got " +
                                  std::to_string(v));
}

bool SensorHealthMonitor::outlier(Track* tr, double value, double stamp_s, double jump,
                                  double max_rate, bool angle, double t_s, const char* unit) {
  if (tr->ref_stamp_s <= -1e17)
    return false;  // nothing to compare with yet
  const double allowed = jump + max_rate * std::max(0.0, stamp_s - tr->ref_stamp_s);
  const double from_ref =
      angle ? triton::geometry::wrap_pi(value - tr->ref_value) : value - tr->ref_value;
  if (std::abs(from_ref) <= allowed)
    return false;
  // Beyond the test: an outlier, unless it and the two dropped before it agree (a step).
  const double d =
      angle ? triton::geometry::wrap_pi(value - tr->jump_value) : value - tr->jump_value;
  if (tr->jump_run > 0 && std::abs(d) <= jump / 2) {
    ++tr->jump_run;
  } else {
    tr->jump_value = value;
    tr->jump_run = 1;
  }
  if (tr->jump_run < 3) {
    ++tr->jumps;
    return true;
  }
  char b[96];
  std::snprintf(b, sizeof b, "the reading stepped by %.2f %s at %.1f s", from_ref, unit, t_s);
  tr->jump_detail = b;
  tr->jumped_s = t_s;
  tr->jump_run = 0;
  return false;
}

bool SensorHealthMonitor::stuck(Track* tr, const std::string& reading, double stamp_s) {
  if (tr->same_since_s < 0 || reading != tr->last_bytes) {
    tr->last_bytes = reading;
    tr->same_since_s = stamp_s;
    tr->stuck_now = false;
    return false;
  }
  tr->stuck_now = stamp_s - tr->same_since_s >= cfg_.stuck_s();
  return tr->stuck_now;
}

void SensorHealthMonitor::set(Sensor s, Fault f, const std::string& detail, double t_s,
                              Output* out) {
  SensorStatus& st = status_[static_cast<int>(s)];
  if (st.fault == f) {
    st.detail = detail;
    return;
  }
  const Fault before = st.fault;
  st.fault = f;
  st.since_s = t_s;
  st.detail = detail;
  if (f == Fault::kNone) {
    out->recovered.push_back(s);
    out->events.push_back(std::string("sensor health: ") + sensor_name(s) + " healthy again");
    return;
  }
  if (before == Fault::kNone)
    out->new_faults.push_back(s);
  out->events.push_back(std::string("sensor health: ") + sensor_name(s) + " " + fault_name(f) +
                        ": " + detail);
}

void SensorHealthMonitor::judge(Sensor s, const Track& tr, double timeout_s, double t_s,
                                Output* out) {
  if (!tr.seen)
    return;  // never heard: not fitted, or not yet on; not monitored
  const SensorStatus& st = status_[static_cast<int>(s)];
  const double silent = t_s - tr.last_usable_s;
  std::string why;
  if (tr.not_finite > 0)
    why += std::to_string(tr.not_finite) + " not finite or out of range, ";
  if (tr.jumps > 0)
    why += std::to_string(tr.jumps) + " jumps, ";
  if (tr.late > 0)
    why += std::to_string(tr.late) + " late, ";
  if (tr.undecodable > 0)
    why += std::to_string(tr.undecodable) + " undecodable, ";
  if (!why.empty())
    why = " (dropped so far: " + why.substr(0, why.size() - 2) + ")";
  if (tr.jumped_s >= 0 && t_s - tr.jumped_s < 5 * cfg_.stuck_s()) {
    set(s, Fault::kJump, tr.jump_detail, t_s, out);
  } else if (tr.stuck_now) {
    set(s, Fault::kStuck,
        "the same reading for " + seconds(tr.last_stamp_s - tr.same_since_s) + why, t_s, out);
  } else if (silent > timeout_s) {
    set(s, Fault::kLost, "no usable sample for " + seconds(silent) + why, t_s, out);
  } else if (st.fault == Fault::kLost || st.fault == Fault::kStuck || st.fault == Fault::kJump) {
    set(s, Fault::kNone, "", t_s, out);
  }
}

SensorHealthMonitor::Output SensorHealthMonitor::update(Readings in, const FilterView& filter,
                                                        double t_s) {
  Output out;
  if (!cfg_.enabled()) {
    out.usable = std::move(in);
    return out;
  }
  const double max_delay = cfg_.max_delay_s();
  auto arrive = [&](Track* tr, double stamp_s) {
    if (!tr->seen) {
      tr->seen = true;
      tr->last_usable_s = t_s;
    }
    tr->last_stamp_s = std::max(tr->last_stamp_s, stamp_s);
    if (t_s - stamp_s > max_delay) {
      ++tr->late;
      return false;
    }
    return true;
  };

  auto drop = [&](Sensor s) { ++status_[static_cast<int>(s)].dropped; };

  // DVL: finite, physical; a ping without bottom lock is the sensor alive without a velocity.
  {
    Track* tr = &track_[static_cast<int>(Sensor::kDvl)];
    for (auto& m : in.dvl) {
      const auto& v = m.v_b_mps();
      const double stamp = m.header().stamp_s();
      if (!arrive(tr, stamp)) {
        drop(Sensor::kDvl);
        continue;
      }
      if (!finite_all({v.x(), v.y(), v.z(), m.altitude_m(), stamp}) || std::abs(v.x()) > 10 ||
          std::abs(v.y()) > 10 || std::abs(v.z()) > 10) {
        ++tr->not_finite;
        drop(Sensor::kDvl);
        continue;
      }
      if (m.bottom_lock() && stuck(tr, bits({v.x(), v.y(), v.z(), m.altitude_m()}), stamp)) {
        drop(Sensor::kDvl);
        continue;
      }
      tr->last_usable_s = t_s;
      out.usable.dvl.push_back(std::move(m));
    }
  }
  // AHRS: finite, angles in range, no heading jump beyond what the vehicle can turn.
  {
    Track* tr = &track_[static_cast<int>(Sensor::kAhrs)];
    for (auto& m : in.ahrs) {
      const double stamp = m.header().stamp_s();
      if (!arrive(tr, stamp)) {
        drop(Sensor::kAhrs);
        continue;
      }
      if (!finite_all({m.roll_rad(), m.pitch_rad(), m.yaw_rad(), stamp}) ||
          std::abs(m.roll_rad()) > M_PI + 1e-6 || std::abs(m.pitch_rad()) > M_PI / 2 + 1e-6 ||
          std::abs(m.yaw_rad()) > M_PI + 1e-6) {
        ++tr->not_finite;
        drop(Sensor::kAhrs);
        continue;
      }
      if (outlier(tr, m.yaw_rad(), stamp, cfg_.jump_yaw_rad(), cfg_.max_yaw_rate_radps(), true, t_s,
                  "rad")) {
        drop(Sensor::kAhrs);
        continue;
      }
      if (stuck(tr, bits({m.roll_rad(), m.pitch_rad(), m.yaw_rad()}), stamp)) {
        drop(Sensor::kAhrs);
        continue;
      }
      tr->ref_value = m.yaw_rad();
      tr->ref_stamp_s = stamp;
      tr->last_usable_s = t_s;
      out.usable.ahrs.push_back(std::move(m));
    }
  }
  // Depth: finite, physical, no spike.
  {
    Track* tr = &track_[static_cast<int>(Sensor::kDepth)];
    for (auto& m : in.depth) {
      const double stamp = m.header().stamp_s();
      if (!arrive(tr, stamp)) {
        drop(Sensor::kDepth);
        continue;
      }
      if (!finite_all({m.depth_m(), stamp}) || m.depth_m() < -5 || m.depth_m() > 11000) {
        ++tr->not_finite;
        drop(Sensor::kDepth);
        continue;
      }
      if (outlier(tr, m.depth_m(), stamp, cfg_.jump_depth_m(), cfg_.max_depth_rate_mps(), false,
                  t_s, "m")) {
        drop(Sensor::kDepth);
        continue;
      }
      if (stuck(tr, bits({m.depth_m()}), stamp)) {
        drop(Sensor::kDepth);
        continue;
      }
      tr->ref_value = m.depth_m();
      tr->ref_stamp_s = stamp;
      tr->last_usable_s = t_s;
      out.usable.depth.push_back(std::move(m));
    }
  }
  // Cameras: bytes that can decode, not the same frame again.
  for (auto& im : in.images) {
    const Sensor s =
        im.camera_id() == common::CAMERA_FRONT ? Sensor::kFrontCamera : Sensor::kStereoCamera;
    Track* tr = &track_[static_cast<int>(s)];
    const double stamp = im.header().stamp_s();
    if (!arrive(tr, stamp)) {
      drop(s);
      continue;
    }
    if (!image_bytes_ok(im)) {
      ++tr->undecodable;
      drop(s);
      continue;
    }
    // The stereo pair: the left image decides (the right comes with it).
    if (s == Sensor::kFrontCamera || im.camera_id() == common::CAMERA_STEREO_LEFT) {
      const std::string h = std::to_string(std::hash<std::string>{}(im.data()));
      if (stuck(tr, h, stamp)) {
        drop(s);
        continue;
      }
      tr->last_usable_s = t_s;
    }
    out.usable.images.push_back(std::move(im));
  }

  judge(Sensor::kDvl, track_[0], cfg_.dvl_timeout_s(), t_s, &out);
  judge(Sensor::kAhrs, track_[1], cfg_.ahrs_timeout_s(), t_s, &out);
  judge(Sensor::kDepth, track_[2], cfg_.depth_timeout_s(), t_s, &out);
  judge(Sensor::kFrontCamera, track_[3], cfg_.camera_timeout_s(), t_s, &out);
  judge(Sensor::kStereoCamera, track_[4], cfg_.camera_timeout_s(), t_s, &out);

  // Leak detectors and the battery: lost when silent; water and a charge under the reserve
  // are latched (water does not leave a housing, a pack does not recharge on a dive).
  {
    const int k = static_cast<int>(Sensor::kLeak);
    Track* tr = &track_[k];
    for (const auto& m : in.leak) {
      if (!arrive(tr, m.header().stamp_s()))
        continue;
      if (!m.water_detected() && m.wet_housings_size() > 0) {
        // Dry, with a housing named wet: a detector that cannot be read. (Water with no
        // housing named is water.)
        ++tr->not_finite;
        drop(Sensor::kLeak);
        continue;
      }
      tr->last_usable_s = t_s;
      if (m.water_detected() && status_[k].fault != Fault::kWater) {
        std::string where;
        for (const auto& h : m.wet_housings())
          where += (where.empty() ? "" : ", ") + h;
        set(Sensor::kLeak, Fault::kWater, "water in " + (where.empty() ? "a housing" : where), t_s,
            &out);
      }
    }
    if (status_[k].fault != Fault::kWater)
      judge(Sensor::kLeak, *tr, cfg_.leak_timeout_s(), t_s, &out);
  }
  {
    const int k = static_cast<int>(Sensor::kBattery);
    Track* tr = &track_[k];
    for (const auto& m : in.battery) {
      if (!arrive(tr, m.header().stamp_s()))
        continue;
      const double soc = m.state_of_charge();
      if (!std::isfinite(soc) || soc < 0 || soc > 1) {
        ++tr->not_finite;
        drop(Sensor::kBattery);
        continue;
      }
      tr->last_usable_s = t_s;
      if (soc < cfg_.battery_reserve() && status_[k].fault != Fault::kLow) {
        char b[96];
        std::snprintf(b, sizeof b, "charge %.2f %% under the reserve of %.0f %% (%.1f V)",
                      100 * soc, 100 * cfg_.battery_reserve(), m.voltage_v());
        set(Sensor::kBattery, Fault::kLow, b, t_s, &out);
      }
    }
    if (status_[k].fault != Fault::kLow)
      judge(Sensor::kBattery, *tr, cfg_.battery_timeout_s(), t_s, &out);
  }

  // The filter's gate: DVL and depth refused with none accepted for gate_fail_s.
  const std::uint64_t acc[2] = {filter.dvl_accepted, filter.depth_accepted};
  const std::uint64_t rej[2] = {filter.dvl_rejected_gate, filter.depth_rejected_gate};
  const std::uint64_t acc0[2] = {last_filter_.dvl_accepted, last_filter_.depth_accepted};
  const std::uint64_t rej0[2] = {last_filter_.dvl_rejected_gate, last_filter_.depth_rejected_gate};
  const Sensor gated[2] = {Sensor::kDvl, Sensor::kDepth};
  for (int i = 0; i < 2; ++i) {
    if (acc[i] > acc0[i]) {
      gate_since_s_[i] = -1;
      if (status(gated[i]).fault == Fault::kGate)
        set(gated[i], Fault::kNone, "", t_s, &out);
    } else if (rej[i] > rej0[i] && gate_since_s_[i] < 0) {
      gate_since_s_[i] = t_s;
    }
    if (gate_since_s_[i] >= 0 && t_s - gate_since_s_[i] >= cfg_.gate_fail_s() &&
        status(gated[i]).fault == Fault::kNone) {
      set(gated[i], Fault::kGate,
          "every sample refused by the innovation gate for " + seconds(t_s - gate_since_s_[i]), t_s,
          &out);
    }
  }
  // The filter's own uncertainty.
  if (filter.initialised && filter.position_sigma_m > cfg_.max_position_sigma_m()) {
    if (uncertain_since_s_ < 0)
      uncertain_since_s_ = t_s;
    if (t_s - uncertain_since_s_ >= cfg_.covariance_hold_s()) {
      char b[96];
      std::snprintf(b, sizeof b, "position 1-sigma %.2f m over %.2f m for %s",
                    filter.position_sigma_m, cfg_.max_position_sigma_m(),
                    seconds(t_s - uncertain_since_s_).c_str());
      set(Sensor::kNavigation, Fault::kUncertain, b, t_s, &out);
    }
  } else {
    uncertain_since_s_ = -1;
    if (status(Sensor::kNavigation).fault != Fault::kNone)
      set(Sensor::kNavigation, Fault::kNone, "", t_s, &out);
  }
  last_filter_ = filter;
  return out;
}

std::vector<std::string> SensorHealthMonitor::faults() const {
  std::vector<std::string> v;
  for (int i = 0; i < kNumSensors; ++i) {
    if (status_[i].fault == Fault::kNone)
      continue;
    v.push_back(std::string(sensor_name(static_cast<Sensor>(i))) + " " +
                fault_name(status_[i].fault) + ": " + status_[i].detail);
  }
  return v;
}

}  // namespace triton::health
