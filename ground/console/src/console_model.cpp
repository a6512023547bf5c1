#include "triton/ground/console_model.hpp"

#include <Eigen/Dense>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "triton/geometry.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/topics.hpp"
#include "triton/phase.hpp"

namespace triton::ground {

namespace topics = msg::topics;

namespace {

constexpr const char* kGateway = "triton-gateway";
constexpr const char* kVehicle = "triton-vehicle";
// Commands as the gateway records them (gateway/include/triton/gateway/recorder.hpp).
constexpr std::string_view kRecordedCommandTopic = "surface.cmd";
// USBL fixes as parsed by the gateway from the surface head (recorded only).
constexpr std::string_view kSurfaceUsblTopic = "surface.usbl";
constexpr std::size_t kUsblKept = 30;
// Detection reports kept per (target, camera) for matching to frames, s of stamps.
constexpr double kDetectionKeptS = 5.0;

template <class T>
bool parse(std::string_view payload, T* out) {
  return out->ParseFromArray(payload.data(), static_cast<int>(payload.size()));
}

std::string fmt(double v, int prec) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(prec);
  s << v;
  return s.str();
}

}  // namespace

const char* ack_state_name(AckState s) {
  switch (s) {
    case AckState::kSent:
      return "sent";
    case AckState::kAccepted:
      return "accepted";
    case AckState::kInProgress:
      return "in progress";
    case AckState::kRejected:
      return "rejected";
    case AckState::kFailed:
      return "failed";
    case AckState::kDone:
      return "done";
    case AckState::kNoAnswer:
      return "no answer";
    case AckState::kUnknown:
      return "outcome unknown";
  }
  return "?";
}

ConsoleModel::ConsoleModel(const config::GroundConfig& config, double start_s)
    : config_(config),
      start_s_(start_s),
      now_s_(start_s),
      liveness_({config.missed_before_lost()}) {
  if (config_.plot_window_s() <= 0) {
    throw std::invalid_argument("ConsoleModel: plot_window_s must be > 0, got " +
                                std::to_string(config_.plot_window_s()));
  }
  if (config_.max_events() < 1) {
    throw std::invalid_argument("ConsoleModel: max_events must be >= 1");
  }
  update_alarm();
}

double ConsoleModel::rel_time(double stamp_s) {
  if (!have_t0_) {
    have_t0_ = true;
    t0_s_ = stamp_s;
  }
  return stamp_s - t0_s_;
}

void ConsoleModel::add_event(const std::string& kind, const std::string& text, double now_s) {
  events_.push_back({now_s, kind, text});
  ++events_total_;
  while (events_.size() > config_.max_events())
    events_.pop_front();
  emit eventAdded();
}

void ConsoleModel::note(const std::string& kind, const std::string& text, double now_s) {
  add_event(kind, text, now_s);
}

bool ConsoleModel::ingest(std::string_view topic, std::string_view payload, double now_s) {
  if (now_s > now_s_)
    now_s_ = now_s;
  ++received_;
  auto bad = [&] {
    ++malformed_;
    return false;
  };
  if (topic == topics::kHeartbeat.name) {
    telemetry::Heartbeat m;
    if (!parse(payload, &m))
      return bad();
    on_heartbeat(m, now_s);
  } else if (topic == topics::kMissionStatus.name) {
    telemetry::MissionStatus m;
    if (!parse(payload, &m))
      return bad();
    on_mission(m, now_s);
  } else if (topic == topics::kNavState.name) {
    telemetry::NavState m;
    if (!parse(payload, &m))
      return bad();
    nav_ = m;
    emit navChanged();
  } else if (topic == topics::kPanelEstimate.name) {
    telemetry::PanelEstimate m;
    if (!parse(payload, &m))
      return bad();
    on_panel(m);
  } else if (topic == topics::kNavHealth.name) {
    telemetry::NavHealth m;
    if (!parse(payload, &m))
      return bad();
    on_health(m, now_s);
  } else if (topic == topics::kControlStatus.name) {
    telemetry::ControlStatus m;
    if (!parse(payload, &m))
      return bad();
    control_ = m;
    emit navChanged();
  } else if (topic == topics::kArmState.name) {
    telemetry::ArmState m;
    if (!parse(payload, &m))
      return bad();
    on_arm(m);
  } else if (topic == topics::kDetection.name) {
    telemetry::DetectionReport m;
    if (!parse(payload, &m))
      return bad();
    auto& last = detections_[m.target()];
    if (last.found() != m.found() && m.target() == telemetry::DETECTION_TARGET_PANEL) {
      add_event("detection",
                std::string("panel ") + (m.found() ? "detected" : "lost") +
                    (m.found() ? " (" + std::to_string(m.inliers()) + " inliers)"
                               : (m.detail().empty() ? "" : ": " + m.detail())),
                now_s);
    }
    last = m;
    auto& hist = detection_history_[{m.target(), m.camera_id()}];
    hist.push_back(m);
    // The last few seconds (frames are matched within about 1 s) and at most 64.
    while (hist.size() > 64 ||
           (hist.size() > 1 &&
            hist.back().header().stamp_s() - hist.front().header().stamp_s() > kDetectionKeptS))
      hist.pop_front();
    emit detectionChanged();
  } else if (topic == topics::kCameraFrame.name) {
    telemetry::CameraFrame m;
    if (!parse(payload, &m))
      return bad();
    on_camera(m, now_s);
  } else if (topic == topics::kLinkStatus.name) {
    telemetry::LinkStatus m;
    if (!parse(payload, &m))
      return bad();
    on_links(m, now_s);
  } else if (topic == topics::kAuthority.name) {
    cmd::ControlState m;
    if (!parse(payload, &m))
      return bad();
    if (!authority_ || authority_->holder() != m.holder())
      add_event("command",
                m.holder().empty() ? std::string("nobody holds control")
                                   : "control held by " + m.holder(),
                now_s);
    authority_ = m;
    emit authorityChanged();
    emit missionChanged();  // legality depends on it
  } else if (topic == kRecordedCommandTopic) {
    cmd::Command m;
    if (!parse(payload, &m))
      return bad();
    add_event("command",
              msg::action_name(m) + " sent by " + m.issuer() + " (" + m.command_id() + ")", now_s);
    if (find(m.command_id()) == nullptr) {
      CommandRecord r;
      r.command_id = m.command_id();
      r.action = msg::action_name(m);
      r.issuer = m.issuer();
      r.mine = false;
      r.sent_s = now_s;
      r.sends = 1;
      add_command(std::move(r));
      emit commandsChanged();
    }
  } else if (topic == kSurfaceUsblTopic) {
    hw::UsblFix m;
    if (!parse(payload, &m))
      return bad();
    auto& q = usbl_[m.role()];
    q.push_back({m, now_s});
    while (q.size() > kUsblKept)
      q.pop_front();
    emit navChanged();
  } else if (topic == topics::kAck.name) {
    cmd::Ack m;
    if (!parse(payload, &m))
      return bad();
    ack_received(m, now_s);
  } else {
    return false;  // a topic this console does not know (a newer peer)
  }
  return true;
}

void ConsoleModel::on_heartbeat(const telemetry::Heartbeat& hb, double now_s) {
  for (const auto& t : liveness_.heard(hb.process(), hb.period_s(), now_s)) {
    add_event("process", t.peer + (t.alive ? " is up" : " lost"), now_s);
  }
  auto& p = peers_[hb.process()];
  if (p.state != hb.state() && p.beats > 0) {
    add_event("process",
              hb.process() + ": " + telemetry::Heartbeat::State_Name(hb.state()) +
                  (hb.detail().empty() ? "" : " (" + hb.detail() + ")"),
              now_s);
  }
  p.name = hb.process();
  p.state = hb.state();
  p.detail = hb.detail();
  p.uptime_s = hb.uptime_s();
  p.period_s = hb.period_s();
  p.last_heard_s = now_s;
  ++p.beats;
  update_alarm();
  emit linksChanged();
}

void ConsoleModel::on_mission(const telemetry::MissionStatus& m, double now_s) {
  const double t = rel_time(m.header().stamp_s());
  const bool phase_changed = !mission_ || mission_->phase() != m.phase();
  if (phase_changed) {
    phase_marks_.push_back({t, m.phase()});
    add_event("phase", "phase " + phase_name(m.phase()), now_s);
  }
  if (mission_ && mission_->last_event() != m.last_event() && !m.last_event().empty())
    add_event("mission", m.last_event(), now_s);
  if (!mission_ && !m.last_event().empty())
    add_event("mission", m.last_event(), now_s);
  const bool failsafe_changed = !mission_ || mission_->failsafe() != m.failsafe();
  mission_ = m;
  mission_received_s_ = now_s;
  if (failsafe_changed)
    update_alarm();
  emit missionChanged();
  if (phase_changed)
    emit phaseChanged(m.phase());
}

void ConsoleModel::on_panel(const telemetry::PanelEstimate& p) {
  panel_ = p;
  if (p.initialised()) {
    const double t = rel_time(p.header().stamp_s());
    relative_.push_back({t, p.p_p_b_m().x(), p.p_p_b_m().y(), p.p_p_b_m().z(), p.yaw_p_b_rad()});
    while (!relative_.empty() &&
           relative_.back().t_s - relative_.front().t_s > config_.plot_window_s())
      relative_.pop_front();
  }
  emit navChanged();
}

void ConsoleModel::on_health(const telemetry::NavHealth& h, double now_s) {
  for (const auto& s : h.sensors()) {
    const std::uint64_t total = s.accepted() + s.rejected_gate();
    auto it = sensor_totals_.find(s.sensor());
    if (it == sensor_totals_.end() || it->second != total) {
      if (it != sensor_totals_.end() || total > 0)
        sensor_last_s_[s.sensor()] = now_s;
      sensor_totals_[s.sensor()] = total;
    }
  }
  nav_health_ = h;
  emit navChanged();
}

double ConsoleModel::last_update_s(const std::string& sensor) const {
  auto it = sensor_last_s_.find(sensor);
  return it == sensor_last_s_.end() ? -1 : it->second;
}

void ConsoleModel::on_arm(const telemetry::ArmState& a) {
  const bool new_waypoint =
      !a.waypoint_name().empty() && (!arm_ || arm_->waypoint_name() != a.waypoint_name() ||
                                     arm_history_.empty() || arm_history_.back().waypoint.empty());
  arm_ = a;
  const double t = rel_time(a.header().stamp_s());
  arm_history_.push_back({t, a.t_a_e().p_m().x(), a.t_a_e().p_m().y(), a.t_a_e().p_m().z(),
                          a.waypoint_name().empty() ? 0.0 : a.waypoint_error_m(),
                          a.waypoint_name()});
  if (new_waypoint) {
    const auto& w = a.waypoint_p_a_m();
    arm_waypoints_.push_back({t, a.waypoint_name(), w.x(), w.y(), w.z()});
  } else if (!a.waypoint_name().empty() && !arm_waypoints_.empty()) {
    // The same waypoint can be re-planned (e.g. the valve turn target): follow it.
    const auto& w = a.waypoint_p_a_m();
    auto& last = arm_waypoints_.back();
    last.x_m = w.x();
    last.y_m = w.y();
    last.z_m = w.z();
  }
  while (!arm_history_.empty() &&
         arm_history_.back().t_s - arm_history_.front().t_s > config_.plot_window_s())
    arm_history_.pop_front();
  // Waypoints that began before the window, except the one still in force at its start.
  while (arm_waypoints_.size() > 1 && !arm_history_.empty() &&
         arm_waypoints_[1].t_s <= arm_history_.front().t_s)
    arm_waypoints_.pop_front();
  emit armChanged();
}

std::vector<FrameDetection> ConsoleModel::detections_for_frame(int camera_id,
                                                               double frame_stamp_s) const {
  std::vector<FrameDetection> out;
  for (const auto& [key, hist] : detection_history_) {
    if (key.second != camera_id || hist.empty())
      continue;
    const telemetry::DetectionReport* best = nullptr;
    double best_age = 0;
    for (const auto& r : hist) {
      const double age = frame_stamp_s - r.header().stamp_s();
      if (std::abs(age) < 1e-4) {  // made on this frame
        best = &r;
        best_age = 0;
        break;
      }
      if (!best)
        best = &r, best_age = age;
      else if (age >= 0 && (best_age < 0 || age < best_age))
        best = &r, best_age = age;  // the latest before the frame
      else if (age < 0 && best_age < 0 && age > best_age)
        best = &r, best_age = age;  // none before: the earliest after
    }
    out.push_back({*best, best_age});
  }
  return out;
}

void ConsoleModel::on_camera(const telemetry::CameraFrame& f, double now_s) {
  auto& c = cameras_[f.camera_id()];
  c.jpeg = f.jpeg();
  c.stamp_s = f.header().stamp_s();
  c.received_s = now_s;
  c.width_px = f.width_px();
  c.height_px = f.height_px();
  c.arrivals.push_back(now_s);
  while (c.arrivals.size() > 2 && c.arrivals.back() - c.arrivals.front() > 2.0)
    c.arrivals.pop_front();
  ++c.frames;
  emit cameraFrame(f.camera_id());
}

double ConsoleModel::frame_rate_hz(int camera_id) const {
  auto it = cameras_.find(camera_id);
  if (it == cameras_.end() || it->second.arrivals.size() < 2)
    return 0;
  const auto& a = it->second.arrivals;
  if (now_s_ - a.back() > 2.0)
    return 0;  // stalled
  const double span = a.back() - a.front();
  return span > 0 ? static_cast<double>(a.size() - 1) / span : 0;
}

void ConsoleModel::on_links(const telemetry::LinkStatus& l, double now_s) {
  auto up = [](const telemetry::LinkStatus& s, const std::string& name) {
    for (const auto& k : s.links())
      if (k.name() == name)
        return std::optional<bool>(k.up());
    return std::optional<bool>();
  };
  if (links_) {
    for (const auto& k : l.links()) {
      auto before = up(*links_, k.name());
      if (before && *before != k.up())
        add_event("link", k.name() + (k.up() ? " link up" : " link DOWN"), now_s);
    }
  }
  links_ = l;
  links_received_s_ = now_s;
  update_alarm();
  emit linksChanged();
}

void ConsoleModel::tick(double now_s) {
  if (now_s > now_s_)
    now_s_ = now_s;
  for (const auto& t : liveness_.update(now_s)) {
    add_event("process", t.peer + " lost (no heartbeat)", now_s);
  }
  for (auto& [name, p] : peers_)
    p.alive = liveness_.alive(name);
  const LinkAlarm before = alarm_;
  update_alarm();
  if (before.level != alarm_.level || before.text != alarm_.text)
    emit linksChanged();
}

bool ConsoleModel::gateway_alive() const {
  return liveness_.alive(kGateway);
}
bool ConsoleModel::vehicle_alive() const {
  return liveness_.alive(kVehicle);
}

bool ConsoleModel::tether_up() const {
  if (!gateway_alive() || !links_)
    return false;
  for (const auto& k : links_->links())
    if (k.name() == "tether")
      return k.up();
  return false;
}

bool ConsoleModel::acoustic_up() const {
  if (!gateway_alive() || !links_)
    return false;
  for (const auto& k : links_->links())
    if (k.name() == "acoustic")
      return k.up();
  return false;
}

std::vector<PeerState> ConsoleModel::peers() const {
  std::vector<PeerState> out;
  for (const auto& [name, p] : peers_) {
    PeerState s = p;
    s.alive = liveness_.alive(name);
    out.push_back(s);
  }
  return out;
}

void ConsoleModel::update_alarm() {
  LinkAlarm a;
  auto ago = [&](double t) {
    return t < 0 ? std::string("never heard") : "last heard " + fmt(now_s_ - t, 1) + " s ago";
  };
  const auto gw = peers_.find(kGateway);
  const double gw_heard = gw == peers_.end() ? -1 : gw->second.last_heard_s;
  if (!gateway_alive()) {
    if (gw_heard < 0 && now_s_ - start_s_ < config_.connect_timeout_s()) {
      a.level = LinkAlarm::Level::kDegraded;
      a.text = "Connecting to the gateway at " + config_.gateway_telemetry_connect() + " ...";
    } else {
      a.level = LinkAlarm::Level::kLost;
      a.text = "NO CONTACT WITH THE GATEWAY (" + config_.gateway_telemetry_connect() + ", " +
               ago(gw_heard) + ")";
    }
  } else if (!tether_up() && !acoustic_up()) {
    const auto v = peers_.find(kVehicle);
    a.level = LinkAlarm::Level::kLost;
    a.text = "VEHICLE LINK LOST: tether down, no acoustic link (vehicle " +
             ago(v == peers_.end() ? -1 : v->second.last_heard_s) + ")";
  } else if (!tether_up()) {
    a.level = LinkAlarm::Level::kDegraded;
    a.text = "TETHER DOWN: acoustic link only (status at low rate, no video)";
  } else if (!vehicle_alive()) {
    a.level = LinkAlarm::Level::kLost;
    a.text = "VEHICLE HEARTBEAT LOST";
  } else if (mission_ && !mission_->resume_blocked().empty()) {
    // Held where a Resume cannot continue (restarted with the arm out): only an abort leaves.
    a.level = LinkAlarm::Level::kDegraded;
    a.text =
        "VEHICLE HELD, RESUME NOT POSSIBLE: " + mission_->resume_blocked() + " - Abort to leave";
  } else if (mission_ && !mission_->failsafe().empty()) {
    // The links are back, but the vehicle holds in its link-loss failsafe until told.
    a.level = LinkAlarm::Level::kDegraded;
    a.text = "VEHICLE IN LINK-LOSS FAILSAFE: " + mission_->failsafe() +
             " - it holds until Resume (or Abort)";
  }
  const bool changed = a.level != alarm_.level || a.text != alarm_.text;
  alarm_ = a;
  if (changed) {
    if (a.level != LinkAlarm::Level::kOk)
      add_event("link", a.text, now_s_);
    else
      add_event("link", "links OK", now_s_);
    emit alarmChanged();
  }
}

bool ConsoleModel::in_control() const {
  return authority_ && !authority_->holder().empty() && authority_->holder() == config_.issuer();
}

bool ConsoleModel::keepalive_due(double now_s) const {
  return in_control() && authority_->lapse_s() > 0 &&
         now_s - last_sent_s_ >= authority_->lapse_s() / 3;
}

Legality ConsoleModel::legality(cmd::Command::ActionCase a) const {
  if (!read_only_.empty())
    return {false, read_only_};
  if (alarm_.level == LinkAlarm::Level::kLost)
    return {false, "no link to the vehicle"};
  if (a == cmd::Command::kRequestControl)
    return in_control() ? Legality{false, "this console holds control"} : Legality{true, ""};
  if (a == cmd::Command::kReleaseControl)
    return in_control() ? Legality{true, ""}
                        : Legality{false, "this console does not hold control"};
  if (!mission_)
    return {false, "no mission status heard yet"};
  if (authority_ && authority_->required() && !in_control() && a != cmd::Command::kPing &&
      a != cmd::Command::kAbort) {
    return {false, authority_->holder().empty() ? "request control first"
                                                : "control is held by " + authority_->holder()};
  }
  return command_legality(a, *mission_);
}

void ConsoleModel::reset(double start_s) {
  start_s_ = start_s;
  now_s_ = start_s;
  have_t0_ = false;
  t0_s_ = 0;
  mission_.reset();
  mission_received_s_ = -1;
  nav_.reset();
  panel_.reset();
  nav_health_.reset();
  control_.reset();
  arm_.reset();
  links_.reset();
  links_received_s_ = -1;
  authority_.reset();
  detections_.clear();
  detection_history_.clear();
  cameras_.clear();
  sensor_totals_.clear();
  sensor_last_s_.clear();
  usbl_.clear();
  relative_.clear();
  phase_marks_.clear();
  arm_history_.clear();
  arm_waypoints_.clear();
  commands_.clear();
  last_sent_s_ = -1e18;
  events_.clear();
  events_total_ = 0;
  liveness_ = Liveness({config_.missed_before_lost()});
  peers_.clear();
  alarm_ = LinkAlarm{};
  received_ = 0;
  malformed_ = 0;
  update_alarm();
  emit modelReset();
  emit missionChanged();
  emit linksChanged();
  emit alarmChanged();
  emit commandsChanged();
}

std::optional<std::array<Cov2, 2>> ConsoleModel::relative_covariance() const {
  if (!nav_ || !panel_ || !nav_->initialised() || !panel_->initialised() ||
      nav_->covariance_size() < 36 || panel_->covariance_size() < 36)
    return std::nullopt;
  Eigen::Matrix3d s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c)
      s(r, c) = nav_->covariance(r * 6 + c) + panel_->covariance(r * 6 + c);
  const Eigen::Matrix3d R =
      triton::geometry::rot_zyx(panel_->roll_rad(), panel_->pitch_rad(), panel_->yaw_rad());
  const Eigen::Matrix3d sp = R.transpose() * s * R;
  std::array<Cov2, 2> out;
  out[0] = {sp(0, 0), sp(0, 1), sp(1, 1)};
  out[1] = {sp(0, 0), sp(0, 2), sp(2, 2)};
  return out;
}

std::optional<std::array<double, 3>> ConsoleModel::to_panel(double x_w, double y_w,
                                                            double z_w) const {
  if (!panel_ || !panel_->initialised())
    return std::nullopt;
  const Eigen::Vector3d p_w_p(panel_->p_w_p_m().x(), panel_->p_w_p_m().y(), panel_->p_w_p_m().z());
  const Eigen::Matrix3d R =
      triton::geometry::rot_zyx(panel_->roll_rad(), panel_->pitch_rad(), panel_->yaw_rad());
  const Eigen::Vector3d q = R.transpose() * (Eigen::Vector3d(x_w, y_w, z_w) - p_w_p);
  return std::array<double, 3>{q.x(), q.y(), q.z()};
}

std::optional<std::array<double, 3>> ConsoleModel::setpoint_p_m() const {
  if (!control_ || !nav_ || !panel_ || !panel_->initialised() || control_->pose_error_size() < 3)
    return std::nullopt;
  const Eigen::Vector3d p_w_b(nav_->p_w_b_m().x(), nav_->p_w_b_m().y(), nav_->p_w_b_m().z());
  const Eigen::Vector3d sp_w =
      p_w_b +
      Eigen::Vector3d(control_->pose_error(0), control_->pose_error(1), control_->pose_error(2));
  const Eigen::Vector3d p_w_p(panel_->p_w_p_m().x(), panel_->p_w_p_m().y(), panel_->p_w_p_m().z());
  const Eigen::Matrix3d R =
      triton::geometry::rot_zyx(panel_->roll_rad(), panel_->pitch_rad(), panel_->yaw_rad());
  const Eigen::Vector3d sp_p = R.transpose() * (sp_w - p_w_p);
  return std::array<double, 3>{sp_p.x(), sp_p.y(), sp_p.z()};
}

CommandRecord* ConsoleModel::add_command(CommandRecord r) {
  commands_.push_back(std::move(r));
  // Bounded: a shift of commands must not grow the list (and each lookup) for ever. The oldest
  // answered ones go first; one still waiting for its answer stays.
  for (auto it = commands_.begin(); commands_.size() > kMaxCommands && it != commands_.end() - 1;) {
    if (it->state == AckState::kSent || it->state == AckState::kInProgress)
      ++it;
    else
      it = commands_.erase(it);
  }
  return &commands_.back();
}

CommandRecord* ConsoleModel::find(const std::string& id) {
  for (auto it = commands_.rbegin(); it != commands_.rend(); ++it)
    if (it->command_id == id)
      return &*it;
  return nullptr;
}

const CommandRecord* ConsoleModel::command(const std::string& id) const {
  for (auto it = commands_.rbegin(); it != commands_.rend(); ++it)
    if (it->command_id == id)
      return &*it;
  return nullptr;
}

void ConsoleModel::command_queued(const std::string& command_id, double now_s) {
  if (auto* r = find(command_id)) {
    r->sends = 1;
    add_event("command", r->action + " queued to the gateway", now_s);
    emit commandsChanged();
  }
}

void ConsoleModel::command_sent(const cmd::Command& c, double now_s, bool queued) {
  CommandRecord r;
  r.command_id = c.command_id();
  r.action = msg::action_name(c);
  r.issuer = c.issuer();
  r.mine = true;
  r.sent_s = now_s;
  r.sends = queued ? 1 : 0;
  last_sent_s_ = now_s;
  add_event("command", r.action + (queued ? " sent (" : " not sent yet (") + r.command_id + ")",
            now_s);
  add_command(std::move(r));
  emit commandsChanged();
}

void ConsoleModel::command_resent(const std::string& command_id, double now_s) {
  if (auto* r = find(command_id)) {
    ++r->sends;
    add_event("command", r->action + " resent, try " + std::to_string(r->sends), now_s);
    emit commandsChanged();
  }
}

void ConsoleModel::command_unanswered(const std::string& command_id, double now_s) {
  if (auto* r = find(command_id)) {
    if (r->state != AckState::kSent)
      return;
    r->state = AckState::kNoAnswer;
    r->reason = r->sends == 0 ? std::string("never reached the gateway (no connection)")
                              : "no ack after " + std::to_string(r->sends) + " tries";
    add_event("command", r->action + ": NO ANSWER (" + r->reason + ")", now_s);
    emit commandsChanged();
  }
}

void ConsoleModel::ack_received(const cmd::Ack& a, double now_s) {
  CommandRecord* r = find(a.command_id());
  if (r == nullptr) {
    // Someone else's command, seen on tlm.ack.
    CommandRecord o;
    o.command_id = a.command_id();
    o.issuer = a.issuer();
    o.action = "(" + a.issuer() + ")";
    o.mine = false;
    o.sent_s = now_s;
    r = add_command(std::move(o));
  }
  // The same ack arrives twice for my commands (socket + tlm.ack): keep the first.
  const bool repeat = r->result == a.result() && r->latency_s >= 0;
  if (repeat)
    return;
  if (r->latency_s < 0 && (r->mine || r->sends > 0))
    r->latency_s = now_s - r->sent_s;
  if (a.round_trip_s() > 0)
    r->round_trip_s = a.round_trip_s();
  // A later final result overrides an earlier one only moving forward
  // (ACCEPTED -> DONE/FAILED; the gateway's UNKNOWN -> the vehicle's late DONE/FAILED), never
  // back from DONE.
  if (r->state == AckState::kDone || r->state == AckState::kFailed ||
      r->state == AckState::kRejected)
    if (a.result() == cmd::RESULT_ACCEPTED || a.result() == cmd::RESULT_IN_PROGRESS ||
        a.result() == cmd::RESULT_UNKNOWN)
      return;
  r->result = a.result();
  r->reason = a.reason();
  r->progress = a.progress();
  switch (a.result()) {
    case cmd::RESULT_ACCEPTED:
      r->state = AckState::kAccepted;
      break;
    case cmd::RESULT_IN_PROGRESS:
      r->state = AckState::kInProgress;
      break;
    case cmd::RESULT_DONE:
      r->state = AckState::kDone;
      break;
    case cmd::RESULT_FAILED:
      r->state = AckState::kFailed;
      break;
    case cmd::RESULT_UNKNOWN:
      r->state = AckState::kUnknown;
      break;
    default:
      r->state = AckState::kRejected;
      break;
  }
  add_event("command",
            r->action + ": " + msg::result_name(a.result()) +
                (a.reason().empty() ? "" : " - " + a.reason()) +
                (r->latency_s >= 0 ? " (" + fmt(r->latency_s * 1000.0, 1) + " ms)" : ""),
            now_s);
  emit commandsChanged();
}

}  // namespace triton::ground
