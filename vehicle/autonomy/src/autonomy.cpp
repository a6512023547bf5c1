#include "triton/autonomy/autonomy.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace triton::autonomy {

using telemetry::Phase;
using Step = docking::Step;

namespace {

AutonomyConfig checked(AutonomyConfig c) {
  auto bad = [](const std::string& field, double v) {
    throw std::invalid_argument("AutonomyConfig." + field + " out of range: " + std::to_string(v));
  };
  if (!(c.detect_period_s >= 0) || c.detect_period_s > 10)
    bad("detect_period_s", c.detect_period_s);
  if (!(c.nav_init_timeout_s > 0) || c.nav_init_timeout_s > 36000)
    bad("nav_init_timeout_s", c.nav_init_timeout_s);
  if (!(c.docked_hold_s >= 0) || c.docked_hold_s > 36000)
    bad("docked_hold_s", c.docked_hold_s);
  if (!(c.seat_sigma_m >= 0) || c.seat_sigma_m > 1)
    bad("seat_sigma_m", c.seat_sigma_m);
  if (!(c.seat_sigma_rad >= 0) || c.seat_sigma_rad > 1)
    bad("seat_sigma_rad", c.seat_sigma_rad);
  if (!(c.link_loss_s >= 0) || c.link_loss_s > 86400)
    bad("link_loss_s", c.link_loss_s);
  if (!(c.link_loss_escalate_s >= 0) || c.link_loss_escalate_s > 86400)
    bad("link_loss_escalate_s", c.link_loss_escalate_s);
  if (c.panel_template.empty())
    throw std::invalid_argument("AutonomyConfig.panel_template is empty");
  c.executive.phases_driven = true;
  return c;
}

void to_record(const control::Request& q, state::ControlRequest* r) {
  for (int a = 0; a < control::kAxes; ++a) {
    r->add_mode(static_cast<std::uint32_t>(q.mode[a]));
    r->add_pose(q.pose(a));
    r->add_twist(q.twist(a));
    r->add_wrench(q.wrench(a));
    r->add_wrench_limit(q.wrench_limit(a));
  }
  r->set_hold_pitch_trim(q.hold_pitch_trim);
}

// Throws std::invalid_argument when the record's request is not one this code wrote.
control::Request from_record(const state::ControlRequest& r) {
  const int n = control::kAxes;
  if (r.mode_size() != n || r.pose_size() != n || r.twist_size() != n || r.wrench_size() != n ||
      r.wrench_limit_size() != n)
    throw std::invalid_argument("MissionRecord.docked_push: " + std::to_string(n) +
                                " values per field expected, got mode " +
                                std::to_string(r.mode_size()));
  control::Request q;
  for (int a = 0; a < n; ++a) {
    if (r.mode(a) > static_cast<std::uint32_t>(control::AxisMode::kWrench))
      throw std::invalid_argument("MissionRecord.docked_push.mode: value " +
                                  std::to_string(r.mode(a)) + " is not an axis mode");
    q.mode[a] = static_cast<control::AxisMode>(r.mode(a));
    q.pose(a) = r.pose(a);
    q.twist(a) = r.twist(a);
    q.wrench(a) = r.wrench(a);
    q.wrench_limit(a) = r.wrench_limit(a);
    if (!q.pose.allFinite() || !q.twist.allFinite() || !q.wrench.allFinite() ||
        !q.wrench_limit.allFinite())
      throw std::invalid_argument("MissionRecord.docked_push: a value is not finite");
  }
  q.hold_pitch_trim = r.hold_pitch_trim();
  q.manoeuvre = "restarted: docked push";
  return q;
}

ManipStage stage_from_name(const std::string& name) {
  for (int i = 0; i <= static_cast<int>(ManipStage::kHeld); ++i) {
    const auto st = static_cast<ManipStage>(i);
    if (name == stage_name(st))
      return st;
  }
  throw std::invalid_argument("MissionRecord.manipulation_stage: '" + name +
                              "' is not a manipulation stage");
}

}  // namespace

Phase Autonomy::phase_of(Step s) {
  switch (s) {
    case Step::kIdle:
      return telemetry::PHASE_NAV_INIT;
    case Step::kApproach:
      return telemetry::PHASE_APPROACH;
    case Step::kCenter:
    case Step::kBackoff:
      return telemetry::PHASE_CENTER;
    case Step::kDockFar:
    case Step::kDockNear:
      return telemetry::PHASE_DOCK_APPROACH;
    case Step::kPush:
    case Step::kDocked:
      return telemetry::PHASE_DOCK_PUSH;
    case Step::kUndockReverse:
    case Step::kUndockBackoff:
      return telemetry::PHASE_UNDOCK;
    case Step::kUndocked:
      return telemetry::PHASE_DONE;
    case Step::kAbortReverse:
    case Step::kAbortBackoff:
    case Step::kAborted:
      return telemetry::PHASE_ABORT;
  }
  return telemetry::PHASE_UNSPECIFIED;
}

Autonomy::Autonomy(AutonomyConfig cfg)
    : cfg_(checked(std::move(cfg))),
      ekf_(cfg_.nav),
      detector_(cfg_.detector, cfg_.panel_template, cfg_.front_camera),
      manoeuvre_(cfg_.docking),
      controller_(cfg_.control),
      exec_(cfg_.executive),
      health_(cfg_.nav.health()) {
  if (cfg_.manipulation.enabled)
    manip_.emplace(cfg_.manipulation);
  if (cfg_.link_loss_s > 0)
    link_loss_.emplace(link::FailsafeConfig{cfg_.link_loss_s, cfg_.link_loss_escalate_s});
}

state::MissionRecord Autonomy::record(double t_s) const {
  state::MissionRecord r;
  r.set_stamp_s(t_s);
  r.set_phase(exec_.phase());
  const bool seated = docked_request_valid_ &&
                      (restart_seated_ || manoeuvre_.step() == Step::kDocked ||
                       (manip_ && manip_started_ && (manip_->arm_active() || abort_after_arm_)));
  r.set_seated(seated);
  if (seated)
    to_record(docked_request_, r.mutable_docked_push());
  if (manip_ && manip_started_) {
    const ManipSnapshot m = manip_->snapshot();
    r.set_manipulation_started(true);
    r.set_manipulation_stage(stage_name(m.stage));
    r.set_arm_moved(m.stage != ManipStage::kIdle && m.stage != ManipStage::kDetect);
    r.set_homed(m.homed);
    for (int j = 0; j < arm::kJoints; ++j)
      r.add_joint_zero_rad(m.zero(j));
    r.set_gripper_closed(m.gripper_closed);
    r.set_holding_free_stab(m.holding_free_stab);
  }
  return r;
}

void Autonomy::check(const state::MissionRecord& r) {
  if (r.seated())
    (void)from_record(r.docked_push());
  if (r.manipulation_started() && r.arm_moved()) {
    (void)stage_from_name(r.manipulation_stage());
    if (r.homed() && r.joint_zero_rad_size() != arm::kJoints)
      throw std::invalid_argument("MissionRecord.joint_zero_rad: " + std::to_string(arm::kJoints) +
                                  " joints expected, got " +
                                  std::to_string(r.joint_zero_rad_size()));
  }
}

std::string Autonomy::restore(const state::MissionRecord& r, double t_s) {
  check(r);
  const Phase p = r.phase();
  if (p == telemetry::PHASE_UNSPECIFIED || p == telemetry::PHASE_IDLE ||
      p == telemetry::PHASE_DONE || p == telemetry::PHASE_RUNNING)
    return "the last mission had ended (" + phase_name(p) + "): IDLE";
  const bool arm_moved = manip_ && r.manipulation_started() && r.arm_moved();
  if (r.seated()) {
    docked_request_ = from_record(r.docked_push());
    docked_request_valid_ = true;
    restart_seated_ = true;
  } else {
    restart_free_ = true;
  }
  if (arm_moved) {
    ManipSnapshot m;
    m.stage = stage_from_name(r.manipulation_stage());
    m.homed = r.homed();
    for (int j = 0; j < arm::kJoints && m.homed; ++j)
      m.zero(j) = r.joint_zero_rad(j);
    m.gripper_closed = r.gripper_closed();
    m.holding_free_stab = r.holding_free_stab();
    manip_->restore_held(m, t_s);
    manip_started_ = true;
  }
  const std::string where = std::string(r.seated() ? "seated" : "free-swimming") + " in " +
                            phase_name(p) +
                            (arm_moved ? " (arm in " + r.manipulation_stage() + ")" : "");
  std::string did;
  if (p == telemetry::PHASE_ABORT) {
    exec_.restore_phase(p, t_s, "restarted " + where + ": the abort goes on");
    abort_reason_ = "restarted in ABORT";
    if (arm_moved && r.seated()) {
      manip_->abort(t_s, abort_reason_);
      abort_after_arm_ = true;
      did = "the arm's abort parking goes on, then the vehicle reverses out";
    } else {
      did = r.seated() ? "the abort reverses out once the panel estimate is back"
                       : "holding station once the filter is initialised";
    }
  } else {
    Phase shown = p;
    if (!arm_moved)
      shown = r.seated() ? telemetry::PHASE_DOCK_PUSH : telemetry::PHASE_NAV_INIT;
    if (shown == telemetry::PHASE_NAV_INIT)
      restart_free_ = false;  // NAV_INIT holds by itself
    exec_.restore_phase(shown, t_s, "restarted " + where);
    failsafe_action_ =
        r.seated() ? link::FailsafeAction::kStayDockedHold : link::FailsafeAction::kStopAndHold;
    exec_.hold(t_s, "restarted " + where + ": held, waiting for the operator");
    if (arm_moved) {
      exec_.set_resume_blocked("restarted " + where +
                               ": the stage's progress is lost, only an abort can follow (the "
                               "arm releases where safe and parks, then the vehicle leaves)");
      did = std::string(r.seated() ? "docked push kept" : "holding station") +
            ", arm stopped, jaws as they were; resume refused, abort to leave";
    } else {
      did = std::string(r.seated() ? "docked push kept" : "holding station") +
            "; resume continues from " + phase_name(shown) + ", abort leaves";
    }
  }
  std::string what = "restarted " + where + ": " + did;
  pending_events_.push_back(what);
  exec_.note(what);
  return what;
}

void Autonomy::begin_abort(double t_s, const std::string& why, Outputs* out) {
  if (frozen_) {
    frozen_total_s_ += t_s - frozen_since_s_;
    frozen_ = false;
  }
  hold_set_ = false;
  failsafe_action_ = link::FailsafeAction::kNone;
  restart_free_ = false;
  abort_reason_ = why;
  if (manip_ && manip_started_) {
    manip_->abort(t_s, why);
    out->events.push_back("manipulation: abort: " + why);
  }
  if (manip_ && manip_started_ && (manoeuvre_.step() == Step::kDocked || restart_seated_)) {
    // Docked with the arm out: release where safe and park first, then undock.
    abort_after_arm_ = true;
    exec_.advance(telemetry::PHASE_ABORT, t_s, why);
  } else if (manoeuvre_started_) {
    manoeuvre_.abort(t_s - frozen_total_s_, why);
  }
}

void Autonomy::link_failsafe(const Inputs& in, double t_s, Outputs* out) {
  if (!surface_seen_ || in.surface_heard || !in.commands.empty()) {
    surface_heard_s_ = t_s;  // the clock starts at power-on: a vehicle never commanded is idle
    surface_seen_ = true;
  }
  if (!link_loss_)
    return;
  const link::LinkLossFailsafe::Output f = link_loss_->update(t_s, exec_.phase(), surface_heard_s_);
  if (f.recovered && failsafe_action_ != link::FailsafeAction::kNone) {
    out->events.push_back(std::string("link-loss failsafe: the surface is heard again; still ") +
                          link::to_string(failsafe_action_) + " until a resume or an abort");
  }
  if (f.escalated && failsafe_action_ != link::FailsafeAction::kNone) {
    // Held long enough with nobody there: the safe abort, as the operator's would be.
    const std::string why = "link-loss failsafe: " + f.reason;
    out->events.push_back(why);
    const Phase before = exec_.phase();
    if (exec_.abort(t_s, why)) {
      out->events.push_back(phase_name(before) + " -> ABORT: " + why);
      begin_abort(t_s, why, out);
    }
    return;
  }
  if (!f.triggered)
    return;
  const std::string why = "link-loss failsafe: " + f.reason;
  out->events.push_back(why);
  exec_.note(why);
  apply_failsafe(f.action, why, t_s, out);
}

bool Autonomy::apply_failsafe(link::FailsafeAction action, const std::string& why, double t_s,
                              Outputs* out) {
  switch (action) {
    case link::FailsafeAction::kNone:
      return false;
    case link::FailsafeAction::kAbort: {
      const Phase before = exec_.phase();
      if (!exec_.abort(t_s, why))
        return false;
      out->events.push_back(phase_name(before) + " -> ABORT: " + why);
      begin_abort(t_s, why, out);
      return true;
    }
    case link::FailsafeAction::kStopAndHold:
    case link::FailsafeAction::kStayDockedHold:
    case link::FailsafeAction::kFinishSafePark:
      // Held as by a pause: a pose hold where it is, or the docked push when seated; the arm
      // meanwhile finishes its safe step and parks. One hold at a time.
      if (failsafe_action_ != link::FailsafeAction::kNone)
        return false;
      exec_.hold(t_s, why);
      failsafe_action_ = action;
      if (action == link::FailsafeAction::kFinishSafePark && manip_ && manip_started_)
        manip_->safe_park(t_s, why);
      return true;
  }
  return false;
}

void Autonomy::sensor_failsafe(const health::SensorHealthMonitor::Output& h, double t_s,
                               Outputs* out) {
  for (const auto& e : h.events)
    out->events.push_back(e);
  // A sensor turning faulty, and every sensor still faulty when the phase changes (what was
  // harmless in the last phase may not be in this one: a frozen camera met on the approach
  // matters when centring begins).
  std::vector<health::Sensor> react = h.new_faults;
  if (exec_.phase() != health_phase_) {
    health_phase_ = exec_.phase();
    for (int i = 0; i < health::kNumSensors; ++i) {
      const auto s = static_cast<health::Sensor>(i);
      if (health_.status(s).fault != health::Fault::kNone &&
          std::find(react.begin(), react.end(), s) == react.end())
        react.push_back(s);
    }
  }
  for (const health::Sensor s : react) {
    const auto& st = health_.status(s);
    const link::FailsafeAction action = health::sensor_failsafe_for(
        s, exec_.phase(), manoeuvre_.step() == Step::kDocked || docked_request_valid_, st.fault);
    const std::string why = std::string("sensor fault: ") + health::sensor_name(s) + " " +
                            health::fault_name(st.fault) + " (" + st.detail + ")";
    exec_.note(why);
    if (apply_failsafe(action, why, t_s, out) && action != link::FailsafeAction::kAbort)
      out->events.push_back(std::string("sensor failsafe: ") + link::to_string(action) + ": " +
                            why);
  }
}

void Autonomy::set_phase(Phase p, double t_s, const std::string& why, Outputs* out) {
  if (p == exec_.phase())
    return;
  const std::string from = phase_name(exec_.phase());
  exec_.advance(p, t_s, why);
  out->events.push_back(from + " -> " + phase_name(p) + ": " + why);
}

control::Request Autonomy::hold_request(const control::VehicleState& v, const std::string& name) {
  if (!hold_set_) {
    hold_pose_w_ = Eigen::Vector4d(v.p_w_b_m.x(), v.p_w_b_m.y(), v.p_w_b_m.z(), v.yaw_rad);
    hold_set_ = true;
  }
  return control::Request::pose_4dof(hold_pose_w_, name);
}

Outputs Autonomy::update(const Inputs& in, double t_s) {
  Outputs out;
  for (auto& e : pending_events_)
    out.events.push_back(std::move(e));
  pending_events_.clear();
  // 1. Commands.
  for (const auto& c : in.commands) {
    const Phase before = exec_.phase();
    const unsigned long executed = exec_.executed();
    cmd::Ack ack = exec_.handle(c, t_s);
    const bool ran = !ack.duplicate() && exec_.executed() > executed;
    if (ran && c.has_start()) {
      // A new mission (from IDLE, DONE or ABORT).
      manoeuvre_started_ = false;
      nav_init_start_s_ = t_s;
      frozen_total_s_ = 0;
      frozen_ = false;
      hold_set_ = false;
      docked_since_m_s_ = -1;
      undock_sent_ = false;
      if (manip_)
        manip_.emplace(cfg_.manipulation);
      manip_started_ = redock_undock_sent_ = redocking_ = abort_after_arm_ = false;
      docked_request_valid_ = restart_seated_ = restart_free_ = false;
      failsafe_action_ = link::FailsafeAction::kNone;
      out.events.push_back(phase_name(before) + " -> " + phase_name(exec_.phase()) + ": start");
    }
    if (ran && c.has_abort()) {
      out.events.push_back(phase_name(before) + " -> ABORT: operator abort by " + c.issuer());
      begin_abort(t_s, "operator abort by " + c.issuer(), &out);
    }
    if (ran && c.has_resume() && failsafe_action_ != link::FailsafeAction::kNone) {
      out.events.push_back(std::string("link-loss failsafe (") + link::to_string(failsafe_action_) +
                           ") released: resume by " + c.issuer());
      failsafe_action_ = link::FailsafeAction::kNone;
      if (manip_ && manip_started_)
        manip_->resume(t_s);  // the arm parked by the failsafe (a no-op otherwise)
    }
    if (ran && c.has_resume() && exec_.phase() == telemetry::PHASE_NAV_INIT)
      nav_init_start_s_ = t_s;  // its timeout does not run while held
    out.acks.push_back(std::move(ack));
  }
  link_failsafe(in, t_s, &out);
  if (exec_.heading_prior_count() != prior_count_) {
    prior_count_ = exec_.heading_prior_count();
    ekf_.set_panel_heading(exec_.heading_prior_rad(), exec_.heading_prior_sigma_rad());
  }

  // 2. Sensor health: samples that cannot be right stay out of the filter and the detectors;
  // a sensor turning faulty gets the reaction of its table.
  health::FilterView fv;
  fv.initialised = ekf_.initialised();
  fv.position_sigma_m = last_position_sigma_m_;
  fv.dvl_accepted = ekf_.counters(nav::kDvl).accepted();
  fv.dvl_rejected_gate = ekf_.counters(nav::kDvl).rejected_gate();
  fv.depth_accepted = ekf_.counters(nav::kDepth).accepted();
  fv.depth_rejected_gate = ekf_.counters(nav::kDepth).rejected_gate();
  health::SensorHealthMonitor::Output hm =
      health_.update({in.dvl, in.ahrs, in.depth, in.images, in.leak, in.battery}, fv, t_s);
  sensor_failsafe(hm, t_s, &out);
  const health::Readings& usable = hm.usable;

  // 3. Perception: the detector on front frames, at most every detect_period_s.
  nav::NavInputs ni;
  ni.ahrs = usable.ahrs;
  ni.dvl = usable.dvl;
  ni.depth = usable.depth;
  ni.usbl = in.usbl;
  arm_in_ = in.arm_state;
  currents_in_ = in.arm_currents;
  stereo_in_.clear();
  for (const auto& img : usable.images)
    if (img.camera_id() == common::CAMERA_STEREO_LEFT ||
        img.camera_id() == common::CAMERA_STEREO_RIGHT)
      stereo_in_.push_back(img);
  const bool docked_now = manoeuvre_.step() == Step::kDocked;
  for (const auto& img : usable.images) {
    if (img.camera_id() != common::CAMERA_FRONT || img.encoding() != hw::ENCODING_BGR8)
      continue;
    const double stamp = img.header().stamp_s();
    if (stamp - last_detect_s_ < cfg_.detect_period_s - 1e-9)
      continue;
    if (docked_now && !cfg_.detect_when_docked)
      continue;
    if (img.data().size() < static_cast<std::size_t>(img.step_bytes()) * img.height_px())
      continue;
    last_detect_s_ = stamp;
    const cv::Mat m(static_cast<int>(img.height_px()), static_cast<int>(img.width_px()), CV_8UC3,
                    const_cast<char*>(img.data().data()), img.step_bytes());
    const perception::PanelDetection d = detector_.detect(m);
    out.detections.push_back(detector_.report(d, stamp, 0.0));
    if (d.found && d.has_pose) {
      nav::VisionPanelMeasurement v;
      v.stamp_s = stamp;
      v.p_c_p_m = d.p_c_p_m;
      v.r_c_p = d.r_c_p;
      v.covariance = d.covariance;
      ni.vision.push_back(v);
    }
  }
  // Seated (docked, or held seated while the arm is out): the seat as a panel observation.
  const bool on_seat =
      docked_now || restart_seated_ ||
      (manip_ && manip_started_ && docked_request_valid_ &&
       exec_.phase() != telemetry::PHASE_UNDOCK && exec_.phase() != telemetry::PHASE_REDOCK);
  if (on_seat && cfg_.seat_sigma_m > 0 && cfg_.seat_sigma_rad > 0 &&
      t_s - last_seat_s_ >= cfg_.detect_period_s - 1e-9) {
    last_seat_s_ = t_s;
    // T_p_b at the seat: origin at docked_x_p_m on the docking line, facing -x_P.
    const Eigen::Matrix3d r_p_b = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).matrix();
    const Eigen::Vector3d p_p_b(cfg_.docking.docked_x_p_m(), 0.0, cfg_.docking.dock_z_offset_m());
    const Eigen::Matrix3d r_b_p = r_p_b.transpose();
    const Eigen::Vector3d p_b_p = -(r_b_p * p_p_b);
    nav::VisionPanelMeasurement v;
    v.stamp_s = t_s;
    v.r_c_p = ekf_.r_b_c().transpose() * r_b_p;
    v.p_c_p_m = ekf_.r_b_c().transpose() * (p_b_p - ekf_.t_b_c());
    v.covariance.setZero();
    v.covariance.topLeftCorner<3, 3>().diagonal().setConstant(cfg_.seat_sigma_m *
                                                              cfg_.seat_sigma_m);
    v.covariance.bottomRightCorner<3, 3>().diagonal().setConstant(cfg_.seat_sigma_rad *
                                                                  cfg_.seat_sigma_rad);
    ni.vision.push_back(v);
  }
  if (!usable.ahrs.empty()) {
    yaw_rate_radps_ = usable.ahrs.back().omega_b_radps().z();
    pitch_rate_radps_ = usable.ahrs.back().omega_b_radps().y();
  }

  // 4. Navigation.
  const nav::NavOutputs no = ekf_.update(ni, t_s);
  out.nav = no.nav;
  out.panel = no.panel;
  out.nav_health = no.health;
  for (const auto& f : health_.faults())
    out.nav_health.add_faults(f);
  if (no.nav.covariance_size() >= 36) {
    const double v = std::max(no.nav.covariance(0), no.nav.covariance(7));
    last_position_sigma_m_ = v >= 0 ? std::sqrt(v) : 0;
  }
  const control::VehicleState v =
      control::vehicle_state_from(no.nav, yaw_rate_radps_, pitch_rate_radps_);
  docking::Inputs din;
  din.vehicle = v;
  din.panel = docking::panel_from(no.panel);
  din.panel.valid = din.panel.valid && no.nav.initialised();
  const auto& vc = ekf_.counters(nav::kVisionPanel);
  if (vc.accepted() > vision_seen_)
    last_detection_s_ = t_s;
  vision_seen_ = vc.accepted();

  // 5. Mission phases.
  const bool paused_or_waiting = exec_.paused() || exec_.waiting_for_step();
  if (paused_or_waiting && !frozen_) {
    frozen_ = true;
    frozen_since_s_ = t_s;
    hold_set_ = false;
  } else if (!paused_or_waiting && frozen_) {
    frozen_ = false;
    frozen_total_s_ += t_s - frozen_since_s_;
  }
  const double tm = t_s - (frozen_ ? frozen_total_s_ + (t_s - frozen_since_s_) : frozen_total_s_);
  din.vision_updates = vision_seen_;
  // The manoeuvre clock is behind the mission clock by the frozen time.
  din.last_detection_s = last_detection_s_ - (t_s - tm);

  control::Request req;
  bool thrust = false;
  std::string manoeuvre_name = "off";
  const Phase ph = exec_.phase();
  if (ph == telemetry::PHASE_NAV_INIT) {
    if (!frozen_ && no.nav.initialised() && din.panel.valid) {
      hold_set_ = false;
      manoeuvre_.start(tm);
      manoeuvre_started_ = true;
    } else if (!exec_.paused() && t_s - nav_init_start_s_ > cfg_.nav_init_timeout_s) {
      set_phase(telemetry::PHASE_ABORT, t_s,
                std::string("nav init timeout: ") +
                    (no.nav.initialised() ? "no panel estimate" : "filter not initialised"),
                &out);
    } else if (no.nav.initialised()) {
      req = hold_request(v, "nav init hold");
      thrust = true;
      manoeuvre_name = req.manoeuvre;
    }
  }
  if (restart_seated_) {
    // Restarted seated: keep the push until the seat's observations give the panel back,
    // then take the docking manoeuvre up as docked.
    if (no.nav.initialised() && din.panel.valid) {
      restart_seated_ = false;
      manoeuvre_.restore_docked(tm);
      manoeuvre_started_ = true;
      if (exec_.phase() == telemetry::PHASE_ABORT && !abort_after_arm_)
        manoeuvre_.abort(tm, abort_reason_);
      out.events.push_back("restart: the panel estimate is back, the manoeuvre taken up docked");
    } else {
      req = docked_request_;
      if (!no.nav.initialised()) {
        // No estimate to hold a pose or a twist on: the push's wrench alone.
        for (auto& m : req.mode)
          if (m != control::AxisMode::kWrench)
            m = control::AxisMode::kOff;
      }
      thrust = true;  // named "restarted: docked push" by from_record
      manoeuvre_name = req.manoeuvre;
    }
  } else if (restart_free_ && !manoeuvre_started_ && no.nav.initialised()) {
    req = hold_request(v, "restarted: hold");
    thrust = true;
    manoeuvre_name = req.manoeuvre;
  }
  // Restarted with the arm out and no manoeuvre to step it: held, or its abort parking.
  if (manip_ && manip_started_ && !manoeuvre_started_)
    step_arm(t_s, &out);
  if (manoeuvre_started_ && !thrust) {
    if (frozen_ && exec_.phase() != telemetry::PHASE_ABORT) {
      // Held by the operator. Seated, the hold is the docked push: a pose hold would track
      // the filter's drift while docked and could pull the probes out of the funnels.
      // (Seated: docked, or the arm out on the panel; not swimming to or from it.)
      const bool seated =
          docked_request_valid_ && (manoeuvre_.step() == Step::kDocked ||
                                    (manip_ && manip_started_ && manip_->arm_active()));
      if (seated) {
        req = docked_request_;
        req.manoeuvre = exec_.paused() ? "paused, docked push" : "step hold, docked push";
        // The link-loss failsafe lets the arm finish its safe step and park meanwhile.
        if (manip_ && manip_started_ && manip_->stage() == ManipStage::kSafePark) {
          step_arm(t_s, &out);
          req.manoeuvre = "failsafe: docked push, arm parking";
        }
      } else {
        req = hold_request(v, exec_.paused() ? "paused hold" : "step hold");
      }
      thrust = true;
      manoeuvre_name = req.manoeuvre;
      out.docking.step = manoeuvre_.step();
    } else {
      const bool arm_out = manip_ && manip_started_ && (manip_->arm_active() || abort_after_arm_) &&
                           docked_request_valid_;
      if (arm_out) {
        // The arm is out on the panel: the vehicle stays seated and pushing whatever the
        // filter drifts to (no undock, re-push or backoff from the manoeuvre meanwhile).
        out.docking = docking::Output();
        out.docking.step = Step::kDocked;
        out.docking.docked = true;
        out.docking.request = docked_request_;
      } else {
        out.docking = manoeuvre_.update(din, tm);
      }
      if (out.docking.step == Step::kDocked && !arm_out) {
        docked_request_ = out.docking.request;
        docked_request_valid_ = true;
      }
      for (const auto& e : out.docking.events)
        out.events.push_back(e);
      if (out.docking.docked) {
        if (docked_since_m_s_ < 0)
          docked_since_m_s_ = tm;
        if (!manip_ && !undock_sent_ && tm - docked_since_m_s_ >= cfg_.docked_hold_s) {
          undock_sent_ = manoeuvre_.undock(tm);
          out.docking = manoeuvre_.update(din, tm);
        }
      }
      Phase want = phase_of(out.docking.step);
      if (manip_)
        want = intervention(din, tm, t_s, want, &out);
      std::string why = out.docking.events.empty()
                            ? std::string(docking::to_string(out.docking.step))
                            : out.docking.events.back();
      if (out.docking.failed)
        why = "failure: " + out.docking.failure;
      set_phase(want, t_s, why, &out);
      exec_.set_phase_attempt(manip_ && manip_started_ && manip_->arm_active()
                                  ? manip_->attempt()
                                  : out.docking.attempt);
      req = out.docking.request;
      thrust = true;
      manoeuvre_name = req.manoeuvre;
    }
  } else if (!thrust && exec_.phase() == telemetry::PHASE_ABORT && no.nav.initialised()) {
    req = hold_request(v, "abort hold");  // aborted before the manoeuvre began: hold
    thrust = true;
    manoeuvre_name = req.manoeuvre;
  }

  // 5. Control.
  if (thrust) {
    const control::Output c = controller_.update(req, v, t_s);
    control::to_setpoints(c, t_s, &out.thrusters);
    control::to_status(c, manoeuvre_name, t_s, &out.control);
  } else {
    // Thrusters off (IDLE, a filter not yet initialised, DONE/ABORT without a manoeuvre).
    out.thrusters.mutable_header()->set_stamp_s(t_s);
    out.control.mutable_header()->set_stamp_s(t_s);
    out.control.set_manoeuvre(manoeuvre_name);
    for (int i = 0; i < cfg_.control.thrusters_size(); ++i) {
      out.thrusters.add_setpoint(0.0);
      out.control.add_thruster_setpoints(0.0);
    }
  }
  if (manip_ && out.arm_qdot.qdot_radps_size() == 0) {
    out.arm_qdot.mutable_header()->set_stamp_s(t_s);
    for (int j = 0; j < arm::kJoints; ++j)
      out.arm_qdot.add_qdot_radps(0.0);
  }
  // ABORT is final, but its manoeuvre may still run: a start now would be undone by it.
  std::string settling;
  if (exec_.phase() == telemetry::PHASE_ABORT) {
    const Step st = manoeuvre_.step();
    if (st == Step::kAbortReverse || st == Step::kAbortBackoff)
      settling = "abort back-off";
    else if (manip_ && manip_started_ &&
             (manip_->stage() == ManipStage::kAbortArm || abort_after_arm_))
      settling = "arm's abort parking";
    else if (restart_seated_)
      settling = "abort from the seat after a restart (waiting for the panel estimate)";
  }
  exec_.set_settling(settling);
  out.mission = exec_.update(t_s);
  out.mission.set_failsafe(
      failsafe_action_ == link::FailsafeAction::kNone ? "" : link::to_string(failsafe_action_));
  out.mission.set_surface_silent_s(t_s - surface_heard_s_);
  return out;
}

ManipStage Autonomy::step_arm(double t_s, Outputs* out) {
  const ManipStage before = manip_->stage();
  ManipInputs mi;
  mi.arm_state = arm_in_;
  mi.arm_currents = currents_in_;
  mi.images = stereo_in_;
  ManipOutputs mo = manip_->update(mi, t_s);
  for (auto& e : mo.events)
    out->events.push_back(std::move(e));
  out->arm_qdot = mo.arm_qdot;
  out->gripper = mo.gripper;
  for (auto& d : mo.detections)
    out->detections.push_back(std::move(d));
  return before;
}

Phase Autonomy::intervention(const docking::Inputs& din, double tm, double t_s, Phase want,
                             Outputs* out) {
  using S = ManipStage;
  const Step step = out->docking.step;
  const bool docked = out->docking.docked;
  if (!manip_started_) {
    if (docked && exec_.phase() != telemetry::PHASE_ABORT) {
      manip_->start(t_s);
      manip_started_ = true;
    } else {
      return want;
    }
  }
  const S before = step_arm(t_s, out);
  const S s = manip_->stage();
  if (s != before && (s == S::kAbortArm || s == S::kAbortDone) && docked)
    abort_after_arm_ = true, abort_reason_ = manip_->report().failure;
  if (s == S::kAbortDone && abort_after_arm_ && step == Step::kDocked) {
    manoeuvre_.abort(tm, abort_reason_);
    out->docking = manoeuvre_.update(din, tm);
    abort_after_arm_ = false;
  }
  if (s == S::kUndockRequested) {
    if (!redock_undock_sent_ && step == Step::kDocked) {
      redock_undock_sent_ = manoeuvre_.undock(tm);
      out->docking = manoeuvre_.update(din, tm);
    } else if (redock_undock_sent_ && !redocking_ && step == Step::kUndocked) {
      redocking_ = manoeuvre_.start(tm);
      out->docking = manoeuvre_.update(din, tm);
    } else if (redocking_ && docked) {
      manip_->redocked(t_s);
      redocking_ = false;
    }
  }
  if (s == S::kDone && !undock_sent_ && step == Step::kDocked) {
    undock_sent_ = manoeuvre_.undock(tm);
    out->docking = manoeuvre_.update(din, tm);
  }
  const Phase dock_phase = phase_of(out->docking.step);
  if (dock_phase == telemetry::PHASE_ABORT || s == S::kAbortArm || s == S::kAbortDone ||
      abort_after_arm_)
    return telemetry::PHASE_ABORT;
  switch (manip_->stage()) {
    case S::kUndockRequested:
      return redocking_ || out->docking.step == Step::kUndocked ? telemetry::PHASE_REDOCK
                                                                : telemetry::PHASE_UNDOCK;
    case S::kDone:
      return dock_phase == telemetry::PHASE_DOCK_PUSH ? telemetry::PHASE_UNDOCK : dock_phase;
    default:
      return autonomy::phase_of(manip_->stage());
  }
}

}  // namespace triton::autonomy
