#include "triton/sim/sensor_faults.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "triton/geometry.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::sim {
namespace {

using triton::config::SimFault;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::pair<const char*, SimFault::Sensor> kSensors[] = {
    {"dvl", SimFault::DVL},
    {"ahrs", SimFault::AHRS},
    {"depth", SimFault::DEPTH},
    {"usbl", SimFault::USBL},
    {"front_camera", SimFault::FRONT_CAMERA},
    {"stereo_camera", SimFault::STEREO_CAMERA},
    {"leak", SimFault::LEAK},
    {"battery", SimFault::BATTERY}};
const std::pair<const char*, SimFault::Mode> kModes[] = {{"off", SimFault::OFF},
                                                         {"stuck", SimFault::STUCK},
                                                         {"garbage", SimFault::GARBAGE},
                                                         {"delayed", SimFault::DELAYED},
                                                         {"intermittent", SimFault::INTERMITTENT},
                                                         {"biased", SimFault::BIASED}};

const char* sensor_word(SimFault::Sensor s) {
  for (const auto& [w, v] : kSensors)
    if (v == s)
      return w;
  return "?";
}
const char* mode_word(SimFault::Mode m) {
  for (const auto& [w, v] : kModes)
    if (v == m)
      return w;
  return "?";
}

// Whether t_s falls in the fault's window (duration 0: to the end).
bool in_window(const SimFault& f, double t_s) {
  return t_s >= f.start_s() && (f.duration_s() <= 0 || t_s < f.start_s() + f.duration_s());
}

bool is_camera(SimFault::Sensor s) {
  return s == SimFault::FRONT_CAMERA || s == SimFault::STEREO_CAMERA;
}

double number(const std::string& spec, const std::string& text, const char* what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty() || !std::isfinite(v))
    throw std::invalid_argument("fault '" + spec + "': " + what + " '" + text +
                                "' is not a number");
  return v;
}

// The mode's alteration of one sample's values (garbage, biased); the header is kept.
void alter(triton::hw::DvlVelocity* m, SimFault::Mode mode, double value, std::uint64_t n) {
  auto* v = m->mutable_v_b_mps();
  if (mode == SimFault::GARBAGE) {
    v->set_x(n % 2 ? kNaN : 1e6);
    v->set_y(n % 2 ? -1e6 : kNaN);
    v->set_z(1e6);
  } else {
    v->set_x(v->x() + value);
  }
}
void alter(triton::hw::AhrsAttitude* m, SimFault::Mode mode, double value, std::uint64_t n) {
  if (mode == SimFault::GARBAGE) {
    m->set_yaw_rad(n % 2 ? kNaN : 1e3);
    m->set_roll_rad(n % 2 ? 1e3 : kNaN);
    m->set_pitch_rad(-1e3);
  } else {
    m->set_yaw_rad(triton::geometry::wrap_pi(m->yaw_rad() + value));
  }
}
void alter(triton::hw::Depth* m, SimFault::Mode mode, double value, std::uint64_t n) {
  if (mode == SimFault::GARBAGE)
    m->set_depth_m(n % 2 ? kNaN : -1e4);
  else
    m->set_depth_m(m->depth_m() + value);
}
void alter(triton::hw::UsblFix* m, SimFault::Mode mode, double value, std::uint64_t n) {
  auto* p = m->mutable_p_w_m();
  if (mode == SimFault::GARBAGE) {
    p->set_x(n % 2 ? kNaN : 1e7);
    p->set_y(-1e7);
  } else {
    p->set_x(p->x() + value);
  }
}
void alter(triton::hw::LeakStatus* m, SimFault::Mode mode, double value, std::uint64_t n) {
  if (mode == SimFault::GARBAGE) {
    // Contradicts itself: dry, and a housing named wet.
    m->set_water_detected(false);
    m->clear_wet_housings();
    m->add_wet_housings("garbage-" + std::to_string(n));
  } else if (value != 0) {
    m->set_water_detected(true);
    m->clear_wet_housings();
    m->add_wet_housings("main");
  }
}
void alter(triton::hw::BatteryStatus* m, SimFault::Mode mode, double value, std::uint64_t n) {
  if (mode == SimFault::GARBAGE) {
    m->set_state_of_charge(n % 2 ? kNaN : 7.5);
    m->set_voltage_v(n % 2 ? -1e3 : kNaN);
  } else {
    m->set_state_of_charge(std::clamp(m->state_of_charge() + value, 0.0, 1.0));
  }
}
void alter(triton::hw::CameraImage* m, SimFault::Mode /*garbage only*/, double, std::uint64_t n) {
  std::string junk(64, '\0');
  for (std::size_t i = 0; i < junk.size(); ++i)
    junk[i] = static_cast<char>((i * 37 + n * 11) & 0xFF);
  m->set_data(junk);
}

}  // namespace

void validate_fault(const SimFault& f) {
  const std::string name = fault_name(f);
  if (f.sensor() == SimFault::SENSOR_UNSPECIFIED || !SimFault::Sensor_IsValid(f.sensor()))
    throw std::invalid_argument("fault '" + name + "': no sensor");
  if (f.mode() == SimFault::MODE_UNSPECIFIED || !SimFault::Mode_IsValid(f.mode()))
    throw std::invalid_argument("fault '" + name + "': no mode");
  if (!(f.start_s() >= 0) || !(f.duration_s() >= 0))
    throw std::invalid_argument("fault '" + name + "': start and duration must be >= 0 s");
  if ((f.mode() == SimFault::DELAYED || f.mode() == SimFault::INTERMITTENT) && !(f.value() >= 0))
    throw std::invalid_argument("fault '" + name + "': " + mode_word(f.mode()) +
                                " needs a value >= 0 s, got " + std::to_string(f.value()));
  if (f.mode() == SimFault::BIASED && is_camera(f.sensor()))
    throw std::invalid_argument("fault '" + name + "': a camera cannot be biased");
  if (!std::isfinite(f.value()))
    throw std::invalid_argument("fault '" + name + "': value is not finite");
}

SimFault parse_fault(const std::string& spec) {
  const auto colon = spec.find(':');
  const auto at = spec.find('@');
  if (colon == std::string::npos || at == std::string::npos || at < colon)
    throw std::invalid_argument("fault '" + spec +
                                "': expected SENSOR:MODE[=VALUE]@START[+DURATION], e.g. "
                                "dvl:off@120");
  SimFault f;
  const std::string sensor = spec.substr(0, colon);
  std::string mode = spec.substr(colon + 1, at - colon - 1);
  std::string when = spec.substr(at + 1);
  for (const auto& [w, v] : kSensors)
    if (sensor == w)
      f.set_sensor(v);
  if (f.sensor() == SimFault::SENSOR_UNSPECIFIED)
    throw std::invalid_argument(
        "fault '" + spec + "': unknown sensor '" + sensor +
        "' (dvl, ahrs, depth, usbl, front_camera, stereo_camera, leak, battery)");
  if (const auto eq = mode.find('='); eq != std::string::npos) {
    f.set_value(number(spec, mode.substr(eq + 1), "value"));
    mode = mode.substr(0, eq);
  }
  for (const auto& [w, v] : kModes)
    if (mode == w)
      f.set_mode(v);
  if (f.mode() == SimFault::MODE_UNSPECIFIED)
    throw std::invalid_argument("fault '" + spec + "': unknown mode '" + mode +
                                "' (off, stuck, garbage, delayed, intermittent, biased)");
  if (const auto plus = when.find('+'); plus != std::string::npos) {
    f.set_duration_s(number(spec, when.substr(plus + 1), "duration"));
    when = when.substr(0, plus);
  }
  f.set_start_s(number(spec, when, "start"));
  validate_fault(f);
  return f;
}

std::string fault_name(const SimFault& f) {
  std::string s = std::string(sensor_word(f.sensor())) + ":" + mode_word(f.mode());
  char buf[64];
  if (f.value() != 0) {
    std::snprintf(buf, sizeof buf, "=%g", f.value());
    s += buf;
  }
  std::snprintf(buf, sizeof buf, "@%g", f.start_s());
  s += buf;
  if (f.duration_s() > 0) {
    std::snprintf(buf, sizeof buf, "+%g", f.duration_s());
    s += buf;
  }
  return s;
}

SensorFaults::SensorFaults(const std::vector<SimFault>& faults) {
  for (const auto& f : faults)
    add(f);
}

void SensorFaults::add(const SimFault& f) {
  validate_fault(f);
  faults_.push_back(f);
  state_.push_back({});
}

const SimFault* SensorFaults::in_force(SimFault::Sensor sensor, double t_s) const {
  for (const auto& f : faults_)
    if (f.sensor() == sensor && in_window(f, t_s))
      return &f;
  return nullptr;
}

template <class M>
void SensorFaults::run(const SimFault* f, std::vector<M>* samples, Channel<M>* ch, double t_s) {
  std::vector<M> out;
  // Samples a delay held back, due now (also after the fault ended: nothing is lost).
  while (!ch->held.empty() && ch->release.front() <= t_s) {
    out.push_back(std::move(ch->held.front()));
    ch->held.pop_front();
    ch->release.erase(ch->release.begin());
  }
  if (f == nullptr) {
    for (auto& m : *samples) {
      ch->last = m;
      ch->have_last = true;
      out.push_back(std::move(m));
    }
    *samples = std::move(out);
    return;
  }
  for (auto& m : *samples) {
    const std::uint64_t n = m.header().seq();
    switch (f->mode()) {
      case SimFault::OFF:
        break;
      case SimFault::STUCK:
        if (ch->have_last) {
          M frozen = ch->last;
          *frozen.mutable_header() = m.header();
          out.push_back(std::move(frozen));
        } else {
          ch->last = m;
          ch->have_last = true;
          out.push_back(std::move(m));
        }
        break;
      case SimFault::GARBAGE:
        alter(&m, SimFault::GARBAGE, f->value(), n);
        out.push_back(std::move(m));
        break;
      case SimFault::DELAYED:
        ch->held.push_back(std::move(m));
        ch->release.push_back(t_s + f->value());
        break;
      case SimFault::INTERMITTENT: {
        const double turn = f->value() > 0 ? f->value() : 1.0;
        if (static_cast<long long>(std::floor((t_s - f->start_s()) / turn)) % 2 == 0)
          out.push_back(std::move(m));
        break;
      }
      case SimFault::BIASED:
        alter(&m, SimFault::BIASED, f->value(), n);
        out.push_back(std::move(m));
        break;
      default:
        out.push_back(std::move(m));
    }
  }
  *samples = std::move(out);
}

std::vector<std::string> SensorFaults::apply(SensorOutputs* out, double t_s) {
  std::vector<std::string> events;
  for (std::size_t i = 0; i < faults_.size(); ++i) {
    const SimFault& f = faults_[i];
    const bool on = in_window(f, t_s);
    if (on != state_[i].was_active) {
      char buf[48];
      std::snprintf(buf, sizeof buf, " at %.1f s", t_s);
      events.push_back("fault " + fault_name(f) + (on ? " begins" : " ends") + buf);
      state_[i].was_active = on;
    }
  }
  if (faults_.empty())
    return events;
  run(in_force(SimFault::DVL, t_s), &out->dvl, &dvl_, t_s);
  run(in_force(SimFault::AHRS, t_s), &out->ahrs, &ahrs_, t_s);
  run(in_force(SimFault::DEPTH, t_s), &out->depth, &depth_, t_s);
  run(in_force(SimFault::USBL, t_s), &out->usbl_delivered, &usbl_, t_s);
  run(in_force(SimFault::LEAK, t_s), &out->leak, &leak_, t_s);
  run(in_force(SimFault::BATTERY, t_s), &out->battery, &battery_, t_s);
  // Cameras: split by camera, altered, merged back (front first, then the pair).
  std::vector<triton::hw::CameraImage> front, left, right;
  for (auto& im : out->images) {
    if (im.camera_id() == triton::common::CAMERA_FRONT)
      front.push_back(std::move(im));
    else if (im.camera_id() == triton::common::CAMERA_STEREO_LEFT)
      left.push_back(std::move(im));
    else
      right.push_back(std::move(im));
  }
  const SimFault* cam = in_force(SimFault::FRONT_CAMERA, t_s);
  run(cam, &front, &front_, t_s);
  const SimFault* pair = in_force(SimFault::STEREO_CAMERA, t_s);
  run(pair, &left, &stereo_left_, t_s);
  run(pair, &right, &stereo_right_, t_s);
  out->images.clear();
  for (auto* v : {&front, &left, &right})
    for (auto& im : *v)
      out->images.push_back(std::move(im));
  return events;
}

}  // namespace triton::sim
