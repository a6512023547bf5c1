#include "triton/autonomy/manipulation.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "triton/calibration/hand_eye.hpp"
#include "triton/proto_eigen.hpp"

namespace triton::autonomy {

using arm::JointVec;
using hw::GripperCommand;

namespace {

ManipulationConfig checked(ManipulationConfig c) {
  auto bad = [](const std::string& field, double v) {
    throw std::invalid_argument("ManipulationConfig." + field +
                                " out of range: " + std::to_string(v));
  };
  if (c.detect_frames < 1 || c.detect_frames > 100)
    bad("detect_frames", c.detect_frames);
  for (const auto& [name, v] :
       {std::pair<const char*, double>{"detect_timeout_s", c.detect_timeout_s},
        {"arm_init_timeout_s", c.arm_init_timeout_s},
        {"valve_timeout_s", c.valve_timeout_s},
        {"unplug_timeout_s", c.unplug_timeout_s},
        {"plug_timeout_s", c.plug_timeout_s},
        {"park_timeout_s", c.park_timeout_s}}) {
    if (!(v > 0) || v > 36000)
      bad(name, v);
  }
  if (c.max_retries < 0 || c.max_retries > 20)
    bad("max_retries", c.max_retries);
  if (!(c.turn_stall_current_a > 0))
    bad("turn_stall_current_a", c.turn_stall_current_a);
  if (!(c.plug_push_m >= 0) || c.plug_push_m > 0.05)
    bad("plug_push_m", c.plug_push_m);
  if (!(c.handle_agree_m > 0) || c.handle_agree_m > 0.1)
    bad("handle_agree_m", c.handle_agree_m);
  if (!(c.hand_eye_agree_m > 0))
    bad("hand_eye_agree_m", c.hand_eye_agree_m);
  if (!(c.handle_marker_weight >= 0) || c.handle_marker_weight > 1)
    bad("handle_marker_weight", c.handle_marker_weight);
  if (c.handle.min_agreeing() > c.handle.frames())
    bad("handle.min_agreeing (more than handle.frames)", c.handle.min_agreeing());
  if (c.arm.calibration_pose_rad_size() < arm::kJoints)
    throw std::invalid_argument("ManipulationConfig.arm.calibration_pose_rad: no pose");
  arm::joints_of(c.arm.park_pose_rad(), "ManipulationConfig.arm.park_pose_rad");
  if (c.arm.touch_off() && !c.arm.touch_on_valve() && !c.arm.has_touch_point_v())
    throw std::invalid_argument(
        "ManipulationConfig.arm.touch_point_v: required with touch_off on the pad (the touch "
        "pad's top in V; touch_on_valve touches the valve instead)");
  return c;
}

cv::Mat as_mat(const hw::CameraImage& im) {
  return cv::Mat(static_cast<int>(im.height_px()), static_cast<int>(im.width_px()), CV_8UC3,
                 const_cast<char*>(im.data().data()), im.step_bytes());
}

bool usable(const hw::CameraImage& im) {
  return im.encoding() == hw::ENCODING_BGR8 && im.width_px() > 0 &&
         im.data().size() >= static_cast<size_t>(im.step_bytes()) * im.height_px();
}

constexpr double kAxesLengthM = 0.05;  // axes drawn in the detection reports, m
constexpr const char* kFrameLeft = "C_left";
constexpr const char* kFrameRight = "C_right";

// CPU time of this thread, ms (the detections' cost for the reports).
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

void add_px(google::protobuf::RepeatedPtrField<common::Pixel>* f, const cv::Point2d& p) {
  auto* px = f->Add();
  px->set_u_px(p.x);
  px->set_v_px(p.y);
}

// A detection report on one camera image; with a pose, t_c_o and the axes drawn with the
// camera's model.
telemetry::DetectionReport detection(telemetry::DetectionTarget target, const hw::CameraImage& im,
                                     const char* frame, const char* source, double time_ms,
                                     const std::string& detail) {
  telemetry::DetectionReport r;
  r.mutable_header()->set_stamp_s(im.header().stamp_s());
  r.mutable_header()->set_frame_id(frame);
  r.mutable_header()->set_source(source);
  r.set_target(target);
  r.set_camera_id(im.camera_id());
  r.set_time_ms(time_ms);
  r.set_detail(detail);
  return r;
}

void set_pose(telemetry::DetectionReport* r, const perception::CameraModel& cam,
              const Eigen::Isometry3d& T_c_o) {
  triton::set_pose(r->mutable_t_c_o(), T_c_o);
  for (const auto& a : perception::project_axes(cam, T_c_o, kAxesLengthM))
    add_px(r->mutable_axes_px(), a);
  r->set_axes_length_m(kAxesLengthM);
}

// A marker (connector or gripper) seen in the left image.
telemetry::DetectionReport marker_report(telemetry::DetectionTarget target,
                                         const hw::CameraImage& left,
                                         const perception::CameraModel& cam,
                                         const perception::MarkerPose& m,
                                         const Eigen::Isometry3d& T_c_m, double time_ms,
                                         const std::string& detail) {
  auto r = detection(target, left, kFrameLeft, "marker_detector", time_ms, detail);
  r.set_found(true);
  r.set_inliers(4);
  r.set_residual(m.reprojection_px);
  for (const auto& c : m.corners_px)
    add_px(r.mutable_outline_px(), cv::Point2d(c.x, c.y));
  set_pose(&r, cam, T_c_m);
  return r;
}

// kSafePark's steps (sub_).
enum SafeStep : int {
  kSafeTurn = 1,    // finish the valve turn (end stop)
  kSafeValvePost,   // lift to valve_post
  kSafeGraspCheck,  // jaws closing on the handle: holding?
  kSafePull,        // pull the stab out to connector_unplug, grip kept
  kSafeInsertPre,   // holding the free stab: to connector_plug_pre
  kSafeInsert,      // down to connector_plug
  kSafeRelease,     // open on the seated stab
  kSafePlugPost,    // up to connector_post
  kSafeOpen,        // open (only without a free stab), then lift
  kSafeLift,        // lift clear (transition), then park
  kSafeParkMove,    // joint move to park_pose_rad
};

}  // namespace

const char* stage_name(ManipStage s) {
  switch (s) {
    case ManipStage::kIdle:
      return "idle";
    case ManipStage::kDetect:
      return "detect";
    case ManipStage::kArmInit:
      return "arm init";
    case ManipStage::kValveTurn:
      return "valve turn";
    case ManipStage::kUnplug:
      return "connector unplug";
    case ManipStage::kUndockRequested:
      return "undock requested";
    case ManipStage::kPlug:
      return "connector plug";
    case ManipStage::kPark:
      return "arm park";
    case ManipStage::kDone:
      return "done";
    case ManipStage::kAbortArm:
      return "abort arm";
    case ManipStage::kAbortDone:
      return "abort done";
    case ManipStage::kSafePark:
      return "failsafe park";
    case ManipStage::kHeld:
      return "held";
  }
  return "?";
}

telemetry::Phase phase_of(ManipStage s) {
  switch (s) {
    case ManipStage::kIdle:
      return telemetry::PHASE_DOCK_PUSH;
    case ManipStage::kDetect:
      return telemetry::PHASE_DETECT;
    case ManipStage::kArmInit:
      return telemetry::PHASE_ARM_INIT;
    case ManipStage::kValveTurn:
      return telemetry::PHASE_VALVE_TURN;
    case ManipStage::kUnplug:
      return telemetry::PHASE_CONNECTOR_UNPLUG;
    case ManipStage::kUndockRequested:
      return telemetry::PHASE_UNDOCK;
    case ManipStage::kPlug:
      return telemetry::PHASE_CONNECTOR_PLUG;
    case ManipStage::kPark:
      return telemetry::PHASE_ARM_PARK;
    case ManipStage::kDone:
      return telemetry::PHASE_UNDOCK;
    case ManipStage::kAbortArm:
    case ManipStage::kAbortDone:
      return telemetry::PHASE_ABORT;
    case ManipStage::kSafePark:
    case ManipStage::kHeld:
      return telemetry::PHASE_ARM_PARK;
  }
  return telemetry::PHASE_UNSPECIFIED;
}

Manipulation::Manipulation(ManipulationConfig cfg)
    : cfg_(checked(std::move(cfg))),
      kin_(cfg_.arm),
      homing_(cfg_.arm),
      servo_(cfg_.arm, kin_),
      ctl_(cfg_.arm, kin_),
      planner_(cfg_.arm, kin_),
      settle_(cfg_.arm),
      touch_(cfg_.arm, kin_),
      centre_(cfg_.arm, kin_),
      stereo_(cfg_.stereo),
      valve_det_(cfg_.valve, cfg_.valve_histogram, stereo_),
      marker_det_(cfg_.marker, stereo_.left),
      handle_det_(cfg_.handle, stereo_),
      valve_angle_rad_(cfg_.valve_initial_rad) {}

void Manipulation::enter(ManipStage s, double t_s, const std::string& why, ManipOutputs* out) {
  if (out)
    out->events.push_back("manipulation: " + why);
  if (s != stage_)
    retries_ = 0;
  stage_ = s;
  sub_ = 0;
  stage_start_s_ = sub_start_s_ = t_s;
  wp_ = 0;
  stall_since_s_ = -1;
  settle_.reset();  // a retry settles again
  if (s == ManipStage::kDetect || s == ManipStage::kPlug) {
    // Fresh detections only: after a redock the camera sees the panel from elsewhere, so
    // samples from before it (DETECT's, in the old camera pose, the valve not yet turned)
    // would plan the plug where the socket was (the earlier clear at the first 0.05 s of the
    // stage never ran: the first update came 0.1 s after the redock).
    valve_samples_.clear();
    marker_samples_.clear();
    valve_seen_.clear();
    connector_seen_.clear();
    handle_fits_.clear();
  }
}

void Manipulation::start(double t_s) {
  report_ = ManipReport();
  valve_samples_.clear();
  marker_samples_.clear();
  // A new intervention calibrates afresh: the pair as its files give it.
  stereo_ = cfg_.stereo;
  valve_det_ = perception::ValveDetector(cfg_.valve, cfg_.valve_histogram, stereo_);
  T_c_v_.reset();
  T_c_h_.reset();
  handle_seen_ = HandleSeen();
  handle_missed_.clear();
  handle_fits_.clear();
  socket_learned_.reset();
  connector_touch_done_ = false;
  connector_centred_ = false;
  disparity_tried_ = false;
  handle_det_ = perception::HandleDetector(cfg_.handle, stereo_);
  enter(ManipStage::kDetect, t_s, "start", nullptr);
}

void Manipulation::redocked(double t_s) {
  if (stage_ == ManipStage::kUndockRequested)
    enter(ManipStage::kPlug, t_s, "redocked: plug from fresh detections", nullptr);
}

void Manipulation::abort(double t_s, const std::string& why) {
  if (stage_ == ManipStage::kAbortArm || stage_ == ManipStage::kAbortDone)
    return;
  aborted_from_ = stage_;
  report_.failure = why;
  // Without homing the joint angles are unknown: stop the arm where it is.
  const bool can_move = homing_.state() == arm::Homing::State::kDone;
  enter(can_move ? ManipStage::kAbortArm : ManipStage::kAbortDone, t_s, "abort: " + why, nullptr);
}

ManipSnapshot Manipulation::snapshot() const {
  ManipSnapshot m;
  m.stage = stage_;
  m.homed = homing_.state() == arm::Homing::State::kDone;
  m.zero = zero_;
  m.gripper_closed = grip_action_ == GripperCommand::ACTION_CLOSE;
  m.holding_free_stab = holding_free_stab_;
  return m;
}

void Manipulation::restore_held(const ManipSnapshot& m, double t_s) {
  if (m.homed) {
    homing_.restore(m.zero);
    zero_ = m.zero;
    report_.homed = true;
  }
  grip_action_ = m.gripper_closed ? GripperCommand::ACTION_CLOSE : GripperCommand::ACTION_OPEN;
  holding_free_stab_ = m.holding_free_stab;
  restored_ = true;
  enter(ManipStage::kHeld, t_s,
        std::string("restarted in ") + stage_name(m.stage) + ": the arm stopped where it is",
        nullptr);
}

void Manipulation::fail_or_retry(double t_s, const std::string& why, ManipOutputs* out) {
  out->events.push_back("manipulation: " + why);
  if (retries_ >= cfg_.max_retries) {
    abort(t_s, why + " (after " + std::to_string(retries_) + " retries)");
    return;
  }
  const int r = retries_ + 1;
  enter(stage_, t_s, "retry " + std::to_string(r), out);
  retries_ = r;
}

void Manipulation::grip(GripperCommand::Action a, ManipOutputs* out) {
  if (a == grip_action_)
    return;
  GripperCommand g;
  g.set_action(a);
  g.set_speed(1.0);
  out->gripper = g;
  grip_action_ = a;
  gripper_changed_s_ = sub_start_s_;
}

bool Manipulation::gripper_settled(double t_s) const {
  return t_s - gripper_changed_s_ > 0.6;
}

std::optional<Eigen::Isometry3d> Manipulation::average(
    const std::vector<Eigen::Isometry3d>& v) const {
  if (v.empty())
    return std::nullopt;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d qs = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond ref(v.front().linear());
  for (const auto& T : v) {
    t += T.translation();
    Eigen::Quaterniond q(T.linear());
    if (q.dot(ref) < 0)
      q.coeffs() = -q.coeffs();
    qs += q.coeffs();
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = t / static_cast<double>(v.size());
  out.linear() = Eigen::Quaterniond(qs.normalized()).toRotationMatrix();
  return out;
}

void Manipulation::perceive(const ManipInputs& in, double t_s, ManipOutputs* out) {
  for (const auto& s : in.arm_state) {
    if (s.position_rad_size() < arm::kJoints)
      continue;
    for (int j = 0; j < arm::kJoints; ++j)
      reading_(j) = s.position_rad(j);
    if (std::abs(s.gripper_opening() - last_opening_) > 1e-3)
      gripper_changed_s_ = t_s;
    last_opening_ = gripper_opening_ = s.gripper_opening();
    have_state_ = true;
  }
  for (const auto& c : in.arm_currents) {
    if (c.current_a_size() < arm::kJoints)
      continue;
    for (int j = 0; j < arm::kJoints; ++j)
      current_(j) = c.current_a(j);
  }
  // The newest stereo pair with matching stamps.
  const hw::CameraImage *left = nullptr, *right = nullptr;
  for (const auto& im : in.images) {
    if (!usable(im))
      continue;
    if (im.camera_id() == common::CAMERA_STEREO_LEFT)
      left = &im;
    if (im.camera_id() == common::CAMERA_STEREO_RIGHT)
      right = &im;
  }
  gripper_T_c_m_.reset();
  if (left == nullptr)
    return;
  const cv::Mat l = as_mat(*left);
  double t0 = thread_cpu_ms();
  const auto markers = marker_det_.detect_configured(l);
  double marker_ms = thread_cpu_ms() - t0;
  const bool pair =
      right != nullptr && std::abs(right->header().stamp_s() - left->header().stamp_s()) < 1e-6;
  // The right image's markers, when the pair is usable and a marker is seen in the left one.
  std::vector<perception::MarkerPose> right_markers;
  const auto g = marker_det_.gripper(markers);
  const auto c = marker_det_.connector(markers);
  if (pair && (g || c)) {
    t0 = thread_cpu_ms();
    right_markers = marker_det_.detect_configured(as_mat(*right));
    marker_ms += thread_cpu_ms() - t0;
  }
  if (g) {
    // Orientation from the left image, centre triangulated in the pair.
    if (const auto gr = marker_det_.gripper(right_markers)) {
      gripper_T_c_m_ = g->T_c_m;
      gripper_T_c_m_->translation() =
          perception::MarkerDetector::triangulate_centre(stereo_, *g, *gr);
      ++report_.gripper_detections;
    }
    out->detections.push_back(marker_report(
        telemetry::DETECTION_TARGET_GRIPPER_MARKER, *left, stereo_.left, *g,
        gripper_T_c_m_ ? *gripper_T_c_m_ : g->T_c_m, marker_ms,
        gripper_T_c_m_ ? "ok (centre triangulated in the stereo pair)" : "ok (single-image pose)"));
  }
  // The connector marker's pose from both images when the right one sees it too.
  std::optional<perception::MarkerPose> cs, cr;
  if (c) {
    bool stereo = false;
    cr = marker_det_.connector(right_markers);
    cs = marker_det_.connector_pose(stereo_, *c, cr, &stereo);
    out->detections.push_back(marker_report(
        telemetry::DETECTION_TARGET_CONNECTOR, *left, stereo_.left, *c, cs->T_c_m, marker_ms,
        stereo ? "ok (pose from the stereo pair)" : "ok (single-image pose)"));
  }
  const bool want_objects =
      stage_ == ManipStage::kDetect || (stage_ == ManipStage::kPlug && sub_ == 0);
  if (!want_objects)
    return;
  if (pair) {
    t0 = thread_cpu_ms();
    const auto d = valve_det_.detect(l, as_mat(*right));
    const double valve_ms = thread_cpu_ms() - t0;
    if (d.found) {
      valve_samples_.push_back(d.T_c_v);
      if (stage_ == ManipStage::kDetect)
        valve_seen_.push_back(d);
      ++report_.valve_detections;
    }
    // One report per camera when found; a single (left) one when not.
    for (const bool is_left : {true, false}) {
      if (!is_left && !d.found)
        break;
      auto r = detection(telemetry::DETECTION_TARGET_VALVE, is_left ? *left : *right,
                         is_left ? kFrameLeft : kFrameRight, "valve_detector", valve_ms, d.detail);
      r.set_found(d.found);
      r.set_inliers(static_cast<uint32_t>(std::max(0, d.matches)));
      r.set_residual(d.residual_m);
      if (d.found) {
        for (const auto& p : is_left ? d.left_px : d.right_px)
          add_px(r.mutable_outline_px(), p);
        if (is_left)
          set_pose(&r, stereo_.left, d.T_c_v);
        else
          set_pose(&r, stereo_.right, perception::T_right_left(stereo_) * d.T_c_v);
      }
      out->detections.push_back(std::move(r));
    }
  }
  if (c) {
    ++report_.marker_detections;
    marker_samples_.push_back(cs->T_c_m);
    if (stage_ == ManipStage::kDetect)
      connector_seen_.emplace_back(*c, cr);
  }
  // DETECT: the handle seen directly, around the estimate from this stage's samples so far.
  const auto n = static_cast<std::size_t>(cfg_.detect_frames);
  if (stage_ == ManipStage::kDetect && cfg_.handle.enabled() && !disparity_pending() &&
      handle_fits_.size() < cfg_.handle.frames() &&
      (marker_samples_.size() >= n || valve_samples_.size() >= n)) {
    HandleSeen s;
    if (marker_samples_.size() >= n)
      s.T_c_m = average(marker_samples_);
    if (valve_samples_.size() >= n)
      s.T_c_v = average(valve_samples_);
    s.valve_angle_rad = valve_angle_rad_;
    const HandleChoice prior = choose_handle(s, false);
    if (prior.T_a_h) {
      const auto f =
          handle_det_.fit(l, pair && cfg_.handle.use_right_image() ? as_mat(*right) : cv::Mat(),
                          servo_.T_a_c().inverse() * *prior.T_a_h);
      if (f.found)
        handle_fits_.push_back(f);
      handle_fit_detail_ = f.detail;
    }
  }
}

void Manipulation::correct_disparity(ManipOutputs* out) {
  disparity_tried_ = true;  // once per intervention, whatever comes of it
  std::vector<double> offsets;
  for (const auto& d : valve_seen_)
    offsets.push_back(valve_det_.disparity_offset_px(d));
  if (offsets.empty())
    return;
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
  const double dd = offsets[offsets.size() / 2];
  auto fmt = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%+.2f", v);
    return std::string(b);
  };
  if (std::abs(dd) > cfg_.valve.max_disparity_offset_px()) {
    out->events.push_back(
        "manipulation: warning: the valve's geometry says the stereo pair's "
        "disparities are " +
        fmt(dd) + " px off, beyond max_disparity_offset_px " +
        fmt(cfg_.valve.max_disparity_offset_px()) + ": the calibration is kept (check it)");
    return;
  }
  const perception::StereoModel fixed = perception::with_disparity_offset(stereo_, dd);
  perception::ValveDetector fixed_det(cfg_.valve, cfg_.valve_histogram, fixed);
  std::vector<Eigen::Isometry3d> valve;
  for (const auto& seen : valve_seen_)
    if (const auto d = fixed_det.refit(seen); d.found)
      valve.push_back(d.T_c_v);
  if (static_cast<int>(valve.size()) < cfg_.detect_frames) {
    out->events.push_back("manipulation: warning: with the disparity offset " + fmt(dd) +
                          " px only " + std::to_string(valve.size()) +
                          " valve fits pass: the calibration is kept");
    return;
  }
  stereo_ = fixed;
  valve_det_ = std::move(fixed_det);
  handle_det_ = perception::HandleDetector(cfg_.handle, stereo_);
  report_.disparity_offset_px = dd;
  valve_samples_ = std::move(valve);
  marker_samples_.clear();
  for (const auto& [l, r] : connector_seen_)
    marker_samples_.push_back(marker_det_.connector_pose(stereo_, l, r).T_c_m);
  out->events.push_back("manipulation: stereo disparity offset from the valve's geometry " +
                        fmt(dd) + " px (median of " + std::to_string(offsets.size()) +
                        " pairs), corrected");
}

std::optional<Eigen::Isometry3d> Manipulation::estimate_handle(bool marker_ok, bool valve_ok,
                                                               ManipOutputs* out) {
  handle_seen_ = HandleSeen();
  if (marker_ok)
    handle_seen_.T_c_m = average(marker_samples_);
  if (valve_ok)
    handle_seen_.T_c_v = average(valve_samples_);
  handle_seen_.valve_angle_rad = valve_angle_rad_;
  return fuse_handle(out);
}

void Manipulation::take_handle_fits(ManipOutputs* out) {
  // The fits that agree with their median (a frame whose body was partly hidden or smeared
  // fits elsewhere), averaged; too few agreeing and the handle is not seen.
  std::vector<Eigen::Isometry3d> agree;
  double iou = 0;
  if (!handle_fits_.empty()) {
    Eigen::Vector3d med;
    for (int k = 0; k < 3; ++k) {
      std::vector<double> v;
      for (const auto& f : handle_fits_)
        v.push_back(f.T_c_h.translation()(k));
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      med(k) = v[v.size() / 2];
    }
    for (const auto& f : handle_fits_) {
      iou += f.iou / static_cast<double>(handle_fits_.size());
      if ((f.T_c_h.translation() - med).norm() <= cfg_.handle.fit_agree_m())
        agree.push_back(f.T_c_h);
    }
  }
  if (!agree.empty() && agree.size() >= cfg_.handle.min_agreeing()) {
    handle_seen_.T_c_s = average(agree);
    handle_seen_.depth_seen = handle_fits_.front().depth_fitted;
    report_.handle_seen_c = handle_seen_.T_c_s;
    char b[160];
    std::snprintf(b, sizeof b,
                  "manipulation: handle seen directly in %zu frames (%zu of %zu fits agree, "
                  "overlap %.2f)",
                  agree.size(), agree.size(), handle_fits_.size(), iou);
    out->events.push_back(b);
  } else if (!handle_fits_.empty()) {
    out->events.push_back(
        "manipulation: handle not seen directly (" + std::to_string(agree.size()) + " of " +
        std::to_string(handle_fits_.size()) + " fits agree, min_agreeing " +
        std::to_string(cfg_.handle.min_agreeing()) + "): from the marker and the valve");
  } else if (cfg_.handle.enabled()) {
    out->events.push_back("manipulation: handle not seen directly (" + handle_fit_detail_ +
                          "): from the marker and the valve");
  }
}

bool Manipulation::disparity_pending() const {
  return cfg_.valve.estimate_disparity_offset() && !report_.calibrated && !disparity_tried_;
}

bool Manipulation::missed_with(const std::string& source) const {
  return std::find(handle_missed_.begin(), handle_missed_.end(), source) != handle_missed_.end();
}

Manipulation::HandleChoice Manipulation::choose_handle(const HandleSeen& seen, bool level) const {
  HandleChoice c;
  const Eigen::Isometry3d T_a_c = servo_.T_a_c();
  if (seen.T_c_m) {
    const Eigen::Isometry3d T_a_m = T_a_c * *seen.T_c_m;
    const Eigen::Isometry3d& T_m_h = marker_det_.T_m_h();
    c.marker_a = T_a_m * T_m_h;
    if (level) {
      // The stab's axis along z_A; the marker turned about its own centre to match, so its
      // fitted tilt no longer swings the 17 cm to the handle.
      Eigen::Isometry3d T_a_m_lev = T_a_m;
      T_a_m_lev.linear() = level_in_arm(*c.marker_a).linear() * T_m_h.linear().transpose();
      c.marker_a = T_a_m_lev * T_m_h;
    }
  }
  if (seen.T_c_v) {
    Eigen::Isometry3d T_a_v = T_a_c * *seen.T_c_v;
    if (level)
      T_a_v = level_in_arm(T_a_v);
    c.valve_a = marker_det_.handle_from_valve(T_a_v, seen.valve_angle_rad);
  }
  // Where the handle was seen directly, each source's offset to it (the panel as built).
  if (level && socket_learned_) {
    if (c.marker_a)
      c.marker_a->translation() += c.marker_a->linear() * socket_learned_->from_marker_h;
    if (c.valve_a)
      c.valve_a->translation() += c.valve_a->linear() * socket_learned_->from_valve_h;
  }
  const auto& m = c.marker_a;
  const auto& v = c.valve_a;
  if (m && v) {
    const double d = (m->translation() - v->translation()).norm();
    // The orientation from the valve: the marker's tilts by up to ~1 deg (2 mm at the
    // waypoints 8-12 cm up the stab's axis), the valve's four triangulated points span 16 cm.
    Eigen::Isometry3d fused = *v;
    const double w = cfg_.handle_marker_weight;
    fused.translation() = w * m->translation() + (1 - w) * v->translation();
    // By preference: fused when they agree, else the valve's (the marker may be partly
    // hidden); then whichever a grasp has not yet missed with.
    std::vector<std::pair<const char*, Eigen::Isometry3d>> order;
    if (d <= cfg_.handle_agree_m)
      order = {{"marker+valve", fused}, {"marker", *m}, {"valve", *v}};
    else
      order = {{"valve", *v}, {"marker", *m}};
    std::size_t k = 0;
    while (k + 1 < order.size() && missed_with(order[k].first))
      ++k;
    if (d > cfg_.handle_agree_m)
      c.note = "the handle from the marker and from the valve " + std::to_string(d * 1e3) +
               " mm apart: the " +
               (k == 0 ? std::string("valve's used (the marker may be partly hidden)")
                       : std::string("marker's used (a grasp missed with the valve's)"));
    else if (k > 0)
      c.note = std::string("a grasp missed with the handle from ") + order[0].first + ": the " +
               order[k].first + " estimate used";
    c.source = order[k].first;
    c.T_a_h = order[k].second;
  } else if (m || v) {
    c.source = m ? "marker" : "valve";
    c.T_a_h = m ? m : v;
  }
  return c;
}

std::optional<Eigen::Isometry3d> Manipulation::fuse_handle(ManipOutputs* out) {
  const Eigen::Isometry3d T_a_c = servo_.T_a_c();
  const Eigen::Isometry3d T_c_a = T_a_c.inverse();
  // Levelled only in a calibrated A (before ARM_INIT T_a_c is the identity: no z_A to use).
  const bool level = cfg_.arm.handle_axis_from_drawing() && report_.calibrated;
  HandleChoice c = choose_handle(handle_seen_, level);
  if (!c.note.empty() && out != nullptr)
    out->events.push_back("manipulation: " + c.note);
  report_.handle_marker_c.reset();
  report_.handle_valve_c.reset();
  report_.handle_seen_c.reset();
  if (c.marker_a)
    report_.handle_marker_c = T_c_a * *c.marker_a;
  if (c.valve_a)
    report_.handle_valve_c = T_c_a * *c.valve_a;
  report_.connector_from_marker = c.marker_a.has_value() && c.source != "valve";
  if (c.T_a_h && handle_seen_.T_c_s && level && !missed_with("seen") && !connector_centred_) {
    // The body seen directly: where the pair's fit put it when it fitted the depth too;
    // otherwise its place across the axis from the image, on its camera ray at the height
    // the marker and the valve give.
    const Eigen::Vector3d ray_a = T_a_c.linear() * handle_seen_.T_c_s->translation();
    const double dz = c.T_a_h->translation().z() - T_a_c.translation().z();
    if (handle_seen_.depth_seen || (std::abs(ray_a.z()) > 1e-6 && dz / ray_a.z() > 0)) {
      const Eigen::Vector3d p_seen =
          handle_seen_.depth_seen ? Eigen::Vector3d(T_a_c * handle_seen_.T_c_s->translation())
                                  : Eigen::Vector3d(T_a_c.translation() + (dz / ray_a.z()) * ray_a);
      Eigen::Vector3d p = p_seen;
      // The seat's height measured by the press holds over the pair's depth fit.
      if (connector_touch_done_)
        p.z() = c.T_a_h->translation().z();
      Eigen::Isometry3d T_a_s = *c.T_a_h;
      T_a_s.translation() = p;
      report_.handle_seen_c = T_c_a * T_a_s;
      if (!socket_learned_) {
        // Each source's offset to the handle seen, in H, for the plug after the redock (the
        // stab is then in the gripper: the socket has nothing orange to see).
        SocketLearned l;
        if (c.marker_a)
          l.from_marker_h = c.marker_a->linear().transpose() * (p - c.marker_a->translation());
        if (c.valve_a)
          l.from_valve_h = c.valve_a->linear().transpose() * (p - c.valve_a->translation());
        socket_learned_ = l;
        if (out != nullptr) {
          char b[200];
          std::snprintf(b, sizeof b,
                        "manipulation: handle seen directly: %.1f mm from the %s estimate "
                        "(the panel as built), used",
                        (p - c.T_a_h->translation()).norm() * 1e3, c.source.c_str());
          out->events.push_back(b);
        }
      }
      c.T_a_h->translation() = p;
      c.source = "seen";
    }
  }
  report_.handle_source = c.source;
  T_c_h_.reset();
  if (c.T_a_h)
    T_c_h_ = T_c_a * *c.T_a_h;
  return c.T_a_h;
}

void Manipulation::learn_seat(const Eigen::Vector3d& seat_a, bool height,
                              const std::vector<Eigen::Vector3d>& across, ManipOutputs* out) {
  const bool level = cfg_.arm.handle_axis_from_drawing() && report_.calibrated;
  const HandleChoice c = choose_handle(handle_seen_, level);
  SocketLearned l = socket_learned_.value_or(SocketLearned());
  std::string detail;
  auto take = [&](const std::optional<Eigen::Isometry3d>& x, Eigen::Vector3d* from_h,
                  const char* name) {
    if (!x)
      return;
    const Eigen::Vector3d d = seat_a - x->translation();
    const Eigen::Vector3d z = x->linear().col(2);
    Eigen::Vector3d learnt = height ? Eigen::Vector3d(z.dot(d) * z)  // up the axis: the press
                                    : Eigen::Vector3d::Zero();
    for (const auto& a : across)
      learnt += a.dot(d) * a;  // across it, from the centring
    *from_h += x->linear().transpose() * learnt;
    char b[96];
    std::snprintf(b, sizeof b, "%s%s %.1f mm (%.1f up)", detail.empty() ? "" : ", ", name,
                  learnt.norm() * 1e3, -z.dot(learnt) * 1e3);
    detail += b;
  };
  take(c.marker_a, &l.from_marker_h, "the marker's");
  take(c.valve_a, &l.from_valve_h, "the valve's");
  socket_learned_ = l;
  connector_touch_done_ = true;
  connector_centred_ = connector_centred_ || across.size() == 2;
  const char* what = height && !across.empty() ? "the press and the centring"
                     : height                  ? "the press"
                     : !across.empty()         ? "the centring"
                                               : "neither the press nor the centring";
  out->events.push_back(
      std::string("manipulation: the seat taken from ") + what +
      " (the estimates moved: " + (detail.empty() ? std::string("none") : detail) + ")");
}

Eigen::Vector3d Manipulation::centred_seat(const arm::CentreScan::Output& o,
                                           const Eigen::Vector3d& seat_a,
                                           std::vector<Eigen::Vector3d>* across,
                                           ManipOutputs* out) const {
  out->events.push_back("manipulation: " + o.detail);
  Eigen::Vector3d seat = seat_a;
  for (const auto& a : o.across_a) {  // the axis at the scan's height, moved to the seat's
    seat += a.dot(o.axis_a - seat_a) * a;
    across->push_back(a);
  }
  return seat;
}

arm::Waypoint Manipulation::press_lift(const arm::Waypoint& at, const char* name) const {
  arm::Waypoint lift = at;
  lift.name = name;
  lift.p_a = touch_p_a_ + cfg_.arm.connector_touch_lift_m() * touch_n_a_;
  // Precise (settled): the press goes straight down from here, and the centring's offsets
  // are read from here.
  lift.tolerance_m = cfg_.arm.position_tolerance_m();
  return lift;
}

bool Manipulation::start_press(double roll_rad, ManipOutputs* out) {
  const double deep = cfg_.arm.touch_max_correction_m() + cfg_.arm.connector_spring_travel_m() +
                      cfg_.arm.touch_spring_check_m();
  if (!kin_.ik(touch_p_a_ - deep * touch_n_a_, roll_rad)) {
    out->events.push_back(
        "manipulation: the press on the handle's spring is out of the arm's reach (skipped): "
        "the estimate kept");
    return false;
  }
  touch_.start(touch_p_a_, touch_n_a_, roll_rad, deep, cfg_.arm.connector_spring_travel_m());
  return true;
}

std::optional<double> Manipulation::update_press(double t_s, ManipOutputs* out) {
  const auto o = touch_.update(q(), current_, t_s);
  qdot_ = o.qdot_radps;
  if (o.state == arm::TouchOff::State::kDone) {
    char b[96];
    std::snprintf(b, sizeof b, "the seat %.1f mm above the estimate", o.height_m * 1e3);
    out->events.push_back("manipulation: the press on the handle's spring: " + std::string(b) +
                          " (" + o.detail + ")");
    return o.height_m;
  }
  if (o.state == arm::TouchOff::State::kFailed) {
    out->events.push_back("manipulation: the press on the handle's spring: " + o.detail +
                          ": the estimate kept");
    return std::numeric_limits<double>::quiet_NaN();
  }
  return std::nullopt;
}

bool Manipulation::connector_touch_pending() const {
  return cfg_.arm.connector_touch() && !connector_touch_done_ && report_.calibrated;
}

Eigen::Isometry3d Manipulation::level_in_arm(const Eigen::Isometry3d& T_a_x) {
  // z_X along z_A; the turn about it from x_X's horizontal part.
  Eigen::Isometry3d T = T_a_x;
  Eigen::Vector3d x = T.linear().col(0);
  x.z() = 0;
  if (x.norm() < 0.5)
    return T;  // x_X nearly vertical: not a frame drawn with z along z_A, keep it
  x.normalize();
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  return T;
}

Eigen::Isometry3d Manipulation::valve_in_arm(const Eigen::Isometry3d& T_c_v) const {
  const Eigen::Isometry3d T = servo_.T_a_c() * T_c_v;
  // The valve's shaft along z_A (the docked seat and the arm's mounting, both drawn level);
  // its turn about it (x_V, the stem) from the stereo fit, which resolves that well.
  return cfg_.arm.valve_axis_from_drawing() ? level_in_arm(T) : T;
}

std::string Manipulation::hand_eye_event() const {
  calibration::HandEyeResult online;
  online.T_a_c = servo_.T_a_c();
  online.joint_offset_rad = servo_.offset();
  online.length_correction_m = servo_.length_corrections_m();
  const auto g =
      calibration::hand_eye_agreement(online, calibration::hand_eye_of(*cfg_.hand_eye), cfg_.arm);
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "manipulation: hand-eye: ARM_INIT's calibration puts the gripper marker %.1f mm "
                "RMS (max %.1f) from hand_eye.pbtxt's (%s)%s",
                1e3 * g.rms_m, 1e3 * g.max_m, cfg_.hand_eye->calibration_date().c_str(),
                g.rms_m > cfg_.hand_eye_agree_m
                    ? ": over the bound, the stereo pair or the arm may have moved since"
                    : "");
  return buf;
}

bool Manipulation::start_touch_off(double t_s, ManipOutputs* out) {
  if (!T_c_v_) {
    abort(t_s, "touch-off: valve pose unknown");
    return false;
  }
  const bool on_valve = cfg_.arm.touch_on_valve();
  const Eigen::Isometry3d T_a_v_now = valve_in_arm(*T_c_v_);
  // A point of the panel drawing given in V with the valve closed (V turns with the handle).
  const Eigen::Isometry3d T_a_v_closed =
      T_a_v_now * Eigen::AngleAxisd(-valve_angle_rad_, Eigen::Vector3d::UnitZ());
  auto drawn_in_arm = [&](const triton::config::PoseConfig& p) -> Eigen::Vector3d {
    return T_a_v_closed * Eigen::Vector3d(p.x_m(), p.y_m(), p.z_m());
  };
  sight_.reset();
  arm::Waypoint hover;
  hover.name = "touch_pre";
  hover.roll_rad = q()(3);
  if (on_valve) {
    // The valve's cross, the V along the crossbar as for the turn, its normal up the shaft.
    const auto plan = planner_.valve(T_a_v_now);
    if (plan.size() < 2) {
      abort(t_s, "touch-off: valve out of the arm's reach");
      return false;
    }
    touch_p_a_ = plan[1].p_a;
    hover.roll_rad = plan[1].roll_rad;
    if (cfg_.arm.has_touch_sight_point_v()) {
      arm::Waypoint sight;
      sight.name = "touch_sight";
      sight.p_a = drawn_in_arm(cfg_.arm.touch_sight_point_v());
      sight.roll_rad = q()(3);
      sight.tolerance_m = 2 * cfg_.arm.position_tolerance_m();
      if (kin_.ik(sight.p_a, sight.roll_rad))
        sight_ = sight;
      else
        out->events.push_back(
            "manipulation: touch-off: the sighting point is out of the arm's reach (skipped)");
    }
  } else {
    touch_p_a_ = drawn_in_arm(cfg_.arm.touch_point_v());  // the touch pad's top
  }
  touch_n_a_ = -T_a_v_now.linear().col(2);  // out of the pad or up the shaft (-z_V, z_P down)
  hover.p_a = touch_p_a_ + cfg_.arm.touch_hover_m() * touch_n_a_;
  hover.tolerance_m = 2 * cfg_.arm.position_tolerance_m();  // passes through, no settle
  const auto q_hover = kin_.ik(hover.p_a, hover.roll_rad);
  // The deepest point of the descent the arm reaches, up to touch_overtravel_m below the top
  // (on the valve: past the spring's stop for a cross up to touch_max_correction_m higher).
  auto reaches = [&](double o) {
    return kin_.ik(touch_p_a_ - o * touch_n_a_, hover.roll_rad).has_value();
  };
  double deep = on_valve ? cfg_.arm.touch_max_correction_m() + cfg_.arm.touch_spring_travel_m() +
                               cfg_.arm.touch_spring_check_m()
                         : cfg_.arm.touch_overtravel_m();
  const double wanted = deep;
  if (!reaches(deep)) {
    if (!reaches(0)) {
      deep = -1;  // not even the pad's top
    } else {
      double lo = 0, hi = deep;  // lo reached, hi not
      for (int k = 0; k < 12; ++k)
        (reaches(0.5 * (lo + hi)) ? lo : hi) = 0.5 * (lo + hi);
      deep = lo;
    }
  }
  const char* what = on_valve ? "the valve's cross" : "the pad";
  // On the valve the descent must reach the spring's stop: the whole depth.
  const double least = on_valve ? wanted : cfg_.arm.touch_min_overtravel_m();
  if (!q_hover || deep < least - 1e-9) {
    abort(t_s, std::string("touch-off point out of the arm's reach (") +
                   std::to_string(std::max(deep, 0.0) * 1e3) + " mm of descent below " + what +
                   " reachable, " + std::to_string(least * 1e3) + " mm needed)");
    return false;
  }
  touch_overtravel_m_ = deep;
  if (deep < wanted)
    out->events.push_back("manipulation: touch-off: the arm reaches " + std::to_string(deep * 1e3) +
                          " mm below the pad (not touch_overtravel_m): the descent stops there");
  plan_ = {hover};
  // On the pad the closed jaws' ends together on the axis; on the valve the V tool as it turns.
  if (!on_valve)
    grip(GripperCommand::ACTION_CLOSE, out);
  gripper_changed_s_ = t_s;
  return true;
}

bool Manipulation::move_to(const arm::Waypoint& w, double t_s, ManipOutputs* out) {
  target_ = w;
  const auto o = ctl_.update(q(), w);
  qdot_ = o.qdot_radps;
  const bool reached = settle_.update(w, o, t_s);
  if (reached) {
    qdot_.setZero();
    ManipReport::Reached r;
    r.name = w.name;
    r.t_s = t_s;
    r.error_est_m = o.error_m;
    const auto& a = cfg_.arm;
    const double ref_m = w.name.rfind("connector", 0) != 0 ? a.budget_valve_m()
                         : connector_touch_done_ && report_.connector_touched
                             ? a.budget_handle_touched_m()
                             : a.budget_handle_m();
    const double cal_m = servo_.calibration_rms_m();
    r.error_expected_m = std::sqrt(o.error_m * o.error_m + cal_m * cal_m + ref_m * ref_m);
    r.target_a = w.p_a;
    report_.waypoints.push_back(r);
    out->events.push_back("manipulation: reached " + w.name);
  }
  return reached;
}

Manipulation::Turn Manipulation::turn_valve(double t_s, ManipOutputs* out) {
  arm::Waypoint turn = plan_[1];
  turn.name = "valve_turn";
  const double dir = cfg_.arm.valve_turn_rad() >= 0 ? 1.0 : -1.0;
  turn.roll_rad = plan_[1].roll_rad + cfg_.arm.valve_turn_rad() + dir * cfg_.turn_overshoot_rad;
  target_ = turn;
  const auto o = ctl_.update(q(), turn);
  qdot_ = o.qdot_radps;
  if (current_(3) > cfg_.turn_stall_current_a) {
    if (stall_since_s_ < 0)
      stall_since_s_ = t_s;
  } else {
    stall_since_s_ = -1;
  }
  const double turned = q()(3) - plan_[1].roll_rad;
  if (stall_since_s_ >= 0 && t_s - stall_since_s_ >= cfg_.turn_stall_s &&
      std::abs(turned) > 0.8 * std::abs(cfg_.arm.valve_turn_rad())) {
    report_.valve_turned = true;
    valve_angle_rad_ = cfg_.valve_initial_rad + turned;
    out->events.push_back("manipulation: valve at its end stop (wrist turned " +
                          std::to_string(turned) + " rad)");
    qdot_.setZero();
    plan_[2].roll_rad = q()(3);
    return Turn::kAtStop;
  }
  if (std::abs(turned) > std::abs(cfg_.arm.valve_turn_rad()) + 0.5 * cfg_.turn_overshoot_rad)
    return Turn::kFreeTurn;
  if (stall_since_s_ >= 0 && t_s - stall_since_s_ >= cfg_.turn_stall_s)
    return Turn::kStuck;
  return Turn::kTurning;
}

arm::Waypoint Manipulation::plug_post() const {
  arm::Waypoint up = plan_[0];
  up.name = "connector_post";
  up.p_a = plan_[1].p_a +
           cfg_.arm.connector_approach_height_m() * (plan_[0].p_a - plan_[1].p_a).normalized();
  return up;
}

double Manipulation::stage_timeout_s(ManipStage s) const {
  switch (s) {
    case ManipStage::kDetect:
      return cfg_.detect_timeout_s;
    case ManipStage::kArmInit:
      return cfg_.arm_init_timeout_s;
    case ManipStage::kValveTurn:
      return cfg_.valve_timeout_s;
    case ManipStage::kUnplug:
      return cfg_.unplug_timeout_s;
    case ManipStage::kPlug:
      return cfg_.plug_timeout_s;
    case ManipStage::kPark:
      return cfg_.park_timeout_s;
    default:
      return 0;
  }
}

void Manipulation::safe_park(double t_s, const std::string& why) {
  using S = ManipStage;
  switch (stage_) {
    case S::kIdle:
    case S::kDone:
    case S::kUndockRequested:
    case S::kAbortArm:
    case S::kAbortDone:
    case S::kSafePark:
    case S::kHeld:
      return;
    default:
      break;
  }
  const S from = stage_;
  const int from_sub = sub_;
  const bool homed = homing_.state() == arm::Homing::State::kDone;
  safe_from_ = from;
  safe_retries_ = retries_;
  resume_stage_ = from;  // afresh, unless the safe step finishes a task (below)
  finishing_ = resume_pending_ = false;
  int step = kSafeParkMove;
  std::string what = "the park";
  switch (from) {
    case S::kDetect:
      step = 0;
      what = "nothing (the arm is still)";
      break;
    case S::kArmInit:
      if (!homed) {
        step = 0;
        what = "nothing (not homed: the arm stops where it is)";
      }
      break;
    case S::kValveTurn:
      if (from_sub >= 3) {  // the tool is on the valve: finish the turn and the lift to post
        step = from_sub == 3 ? kSafeTurn : kSafeValvePost;
        what =
            from_sub == 3 ? "the valve turn and the lift to valve_post" : "the lift to valve_post";
        resume_stage_ = S::kUnplug;
        finishing_ = true;
      } else {
        step = kSafeLift;
        what = "the lift clear";
        safe_lift_ = planner_.transition(kin_.fk(q()).translation(), q()(3));
        safe_lift_.name = "failsafe_lift";
      }
      break;
    case S::kUnplug:
      if (from_sub == 3) {
        step = kSafeGraspCheck;
        what = "the grasp (then the pull-out to connector_unplug, grip kept)";
        resume_stage_ = S::kUndockRequested;
        finishing_ = true;
      } else if (from_sub >= 4 && from_sub < 10) {  // 10-13: the press, the stab in its socket
        step = kSafePull;
        what = "the pull-out to connector_unplug (grip kept)";
        resume_stage_ = S::kUndockRequested;
        finishing_ = true;
      } else {
        step = kSafeOpen;
        what = "the release and the lift clear";
      }
      break;
    case S::kPlug:
      if (from_sub == 0) {
        what = "the park (the stab kept in the jaws)";
      } else {
        step = from_sub == 1                     ? kSafeInsertPre
               : from_sub == 2 || from_sub >= 10 ? kSafeInsert  // 10-11: the press
               : from_sub == 3                   ? kSafeRelease
                                                 : kSafePlugPost;
        what = "the plug (insert, release, lift to connector_post)";
        resume_stage_ = S::kPark;
        finishing_ = true;
      }
      break;
    default:
      break;
  }
  pending_events_.push_back("manipulation: failsafe: " + why + ": finishing " + what);
  if (step == 0) {
    enter(S::kHeld, t_s, "failsafe", nullptr);
    qdot_.setZero();
    pending_events_.push_back("manipulation: failsafe: arm still, holding");
    return;
  }
  enter(S::kSafePark, t_s, "failsafe", nullptr);
  sub_ = step;
}

ManipStage Manipulation::resume_stage() const {
  return stage_ == ManipStage::kSafePark || stage_ == ManipStage::kHeld ? resume_stage_ : stage_;
}

void Manipulation::resume(double t_s) {
  if (stage_ != ManipStage::kHeld && stage_ != ManipStage::kSafePark)
    return;
  if (restored_)
    return;  // the stage's own progress went with the restart: only an abort is left
  if (stage_ == ManipStage::kSafePark && finishing_) {
    if (!resume_pending_)
      pending_events_.push_back("manipulation: resume: finishing the safe step first");
    resume_pending_ = true;
    return;
  }
  const ManipStage to = resume_stage_;
  resume_pending_ = finishing_ = false;
  if (to == ManipStage::kDetect) {
    valve_samples_.clear();
    marker_samples_.clear();
  }
  enter(to, t_s, "resumed", nullptr);
  if (to == safe_from_)
    retries_ = safe_retries_;
  pending_events_.push_back(std::string("manipulation: resumed: ") + stage_name(to));
}

void Manipulation::safe_step(double t_s, ManipOutputs* out) {
  using S = ManipStage;
  auto next = [&](int s) {
    sub_ = s;
    sub_start_s_ = t_s;
  };
  auto lift = [&]() {
    safe_lift_ = planner_.transition(kin_.fk(q()).translation(), q()(3));
    safe_lift_.name = "failsafe_lift";
    next(kSafeLift);
  };
  // The safe part is done: resume if the operator already asked, else park.
  auto finished = [&](S then) {
    finishing_ = false;
    resume_stage_ = then;
    if (resume_pending_) {
      resume(t_s);
      return;
    }
    next(kSafeParkMove);
  };
  // The safe part failed: back to where it can be done afresh.
  auto failed = [&](const std::string& why, S afresh) {
    out->events.push_back("manipulation: failsafe: " + why);
    finishing_ = resume_pending_ = false;
    resume_stage_ = afresh;
  };
  const double limit_s = cfg_.park_timeout_s + stage_timeout_s(safe_from_);
  if (t_s - stage_start_s_ > limit_s) {
    qdot_.setZero();
    if (finishing_) {
      // Not finished: resume where the task can start again; a stab in the jaws stays there
      // (the owner undocks with it, then plugs it from fresh detections).
      resume_stage_ =
          holding_free_stab_ && safe_from_ == S::kUnplug ? S::kUndockRequested : safe_from_;
      finishing_ = resume_pending_ = false;
    }
    enter(S::kHeld, t_s,
          "failsafe: timeout after " + std::to_string(limit_s) + " s: arm stopped, holding", out);
    return;
  }
  switch (sub_) {
    case kSafeTurn: {
      const Turn r = turn_valve(t_s, out);
      if (r == Turn::kAtStop) {
        next(kSafeValvePost);
      } else if (r != Turn::kTurning) {
        failed(r == Turn::kFreeTurn ? "the wrist turned freely: lifting clear"
                                    : "the valve is stuck: lifting clear",
               S::kValveTurn);
        lift();
      }
      break;
    }
    case kSafeValvePost:
      if (move_to(plan_[2], t_s, out))
        finished(S::kUnplug);
      break;
    case kSafeGraspCheck:
      if (gripper_settled(t_s)) {
        if (gripper_opening_ > cfg_.grasp_min_opening) {
          next(kSafePull);
        } else {
          failed("grasp missed the handle: opening, lifting clear", S::kUnplug);
          next(kSafeOpen);
        }
      }
      break;
    case kSafePull:
      holding_free_stab_ = true;  // as in CONNECTOR_UNPLUG: never open from here
      if (move_to(plan_[2], t_s, out)) {
        report_.unplugged = true;
        finished(S::kUndockRequested);
      }
      break;
    case kSafeInsertPre:
      if (move_to(plan_[0], t_s, out))
        next(kSafeInsert);
      break;
    case kSafeInsert:
      if (move_to(plan_[1], t_s, out)) {
        grip(GripperCommand::ACTION_OPEN, out);
        gripper_changed_s_ = t_s;
        next(kSafeRelease);
      }
      break;
    case kSafeRelease:
      if (gripper_settled(t_s)) {
        holding_free_stab_ = false;
        report_.plugged = true;
        next(kSafePlugPost);
      }
      break;
    case kSafePlugPost:
      if (move_to(plug_post(), t_s, out))
        finished(S::kPark);
      break;
    case kSafeOpen:
      if (!holding_free_stab_ && grip_action_ == GripperCommand::ACTION_CLOSE) {
        grip(GripperCommand::ACTION_OPEN, out);
        gripper_changed_s_ = t_s;
      }
      if (gripper_settled(t_s))
        lift();
      break;
    case kSafeLift:
      if (move_to(safe_lift_, t_s, out) || t_s - sub_start_s_ > 0.5 * cfg_.park_timeout_s)
        next(kSafeParkMove);
      break;
    case kSafeParkMove: {
      const auto o =
          ctl_.joint_move(q(), arm::joints_of(cfg_.arm.park_pose_rad(), "park_pose_rad"), 0.01);
      qdot_ = o.qdot_radps;
      if (o.reached) {
        qdot_.setZero();
        if (resume_stage_ == S::kPark) {  // the intervention's own park: done
          resume_stage_ = S::kDone;
          report_.parked = true;
        }
        enter(S::kHeld, t_s, "failsafe: arm parked, holding", out);
      }
      break;
    }
    default:
      break;
  }
}

ManipOutputs Manipulation::update(const ManipInputs& in, double t_s) {
  ManipOutputs out;
  perceive(in, t_s, &out);
  qdot_.setZero();
  target_.reset();
  const JointVec q_int = reading_ + zero_;
  // On the valve's spring the touch-off reads the tip's height from the encoders while it
  // moves; the marker's sightings arrive late (the frame's age, the offset's low-pass) and
  // would shift the believed height under the descent: the offset is held for it.
  const bool touching_spring =
      (stage_ == ManipStage::kArmInit && sub_ >= 5 && sub_ <= 6 && cfg_.arm.touch_on_valve()) ||
      ((stage_ == ManipStage::kUnplug || stage_ == ManipStage::kPlug) &&
       (sub_ == 11 || sub_ == 15));
  if (servo_.calibrated() && !touching_spring)
    servo_.update(q_int, gripper_T_c_m_);
  const double in_stage = t_s - stage_start_s_;
  const double in_sub = t_s - sub_start_s_;
  auto next = [&](int s) {
    sub_ = s;
    sub_start_s_ = t_s;
  };

  switch (stage_) {
    case ManipStage::kIdle:
    case ManipStage::kDone:
    case ManipStage::kAbortDone:
    case ManipStage::kUndockRequested:
      break;

    case ManipStage::kDetect: {
      const int n = cfg_.detect_frames;
      // The disparity offset is estimated once per intervention, as soon as enough valve
      // frames are in and before ARM_INIT's calibration (a retried DETECT after it keeps the
      // pair the arm was calibrated with); the handle is fitted in the corrected pair.
      if (disparity_pending() &&
          valve_samples_.size() >= std::max<std::size_t>(n, cfg_.valve.disparity_frames()))
        correct_disparity(&out);
      const bool estimate = disparity_pending();
      const int nv = estimate ? std::max(n, static_cast<int>(cfg_.valve.disparity_frames())) : n;
      const bool late = in_stage > 0.5 * cfg_.detect_timeout_s;
      const bool valve_ok = static_cast<int>(valve_samples_.size()) >= nv ||
                            (static_cast<int>(valve_samples_.size()) >= n && late);
      const bool marker_ok = static_cast<int>(marker_samples_.size()) >= n;
      const bool handle_ok = !cfg_.handle.enabled() || handle_fits_.size() >= cfg_.handle.frames();
      if (valve_ok && (marker_ok || late) && (handle_ok || late)) {
        if (estimate)  // late: from the frames there are
          correct_disparity(&out);
        T_c_v_ = average(valve_samples_);
        report_.valve_detected = true;
        estimate_handle(marker_ok, true, &out);
        take_handle_fits(&out);
        report_.connector_detected = true;
        enter(report_.calibrated ? ManipStage::kValveTurn : ManipStage::kArmInit, t_s,
              std::string("valve and connector detected (connector from ") +
                  (report_.connector_from_marker ? "the marker)" : "the valve, less accurate)"),
              &out);
      } else if (in_stage > cfg_.detect_timeout_s) {
        const std::string why = "detect timeout: valve frames " +
                                std::to_string(valve_samples_.size()) + ", marker frames " +
                                std::to_string(marker_samples_.size());
        valve_samples_.clear();
        marker_samples_.clear();
        fail_or_retry(t_s, why, &out);
      }
      break;
    }

    case ManipStage::kArmInit: {
      if (in_stage > cfg_.arm_init_timeout_s) {
        std::string why = sub_ <= 1 ? "homing timeout" : sub_ <= 3 ? "calibration timeout" : "";
        if (sub_ >= 4) {  // where the touch-off stuck
          const auto o = ctl_.update(q(), plan_[0]);
          why = "touch-off timeout (step " + std::to_string(sub_) + ", " +
                std::to_string(o.error_m * 1e3) + " mm from touch_pre; q " +
                std::to_string(q()(0)) + " " + std::to_string(q()(1)) + " " +
                std::to_string(q()(2)) + ")";
        }
        fail_or_retry(t_s, why, &out);
        break;
      }
      if (sub_ == 0) {
        homing_.start(t_s);
        servo_.reset();
        cal_pose_ = 0;
        next(1);
      }
      if (sub_ == 1) {
        if (!have_state_)
          break;
        const auto h = homing_.update(reading_, current_, t_s);
        qdot_ = h.qdot_radps;
        if (h.state == arm::Homing::State::kDone) {
          zero_ = homing_.zero();
          report_.homed = true;
          out.events.push_back("manipulation: homed");
          next(2);
        } else if (h.state == arm::Homing::State::kFailed) {
          fail_or_retry(t_s, h.detail, &out);
        }
        break;
      }
      const auto& poses = cfg_.arm.calibration_pose_rad();
      const int n_poses = poses.size() / arm::kJoints;
      if (sub_ == 2) {  // move to the calibration pose (joint space, homed estimate)
        const int k = cal_pose_ * arm::kJoints;
        const JointVec target(poses.Get(k), poses.Get(k + 1), poses.Get(k + 2), poses.Get(k + 3));
        const auto o = ctl_.joint_move(q_int, target, 0.003);
        qdot_ = o.qdot_radps;
        if (o.reached) {
          qdot_.setZero();
          cal_frames_ = 0;
          next(3);
        }
        break;
      }
      if (sub_ == 3) {  // collect gripper-marker detections at the pose
        if (gripper_T_c_m_ && in_sub > 0.3) {
          servo_.add_calibration(q_int, *gripper_T_c_m_);
          ++cal_frames_;
        }
        if (cal_frames_ >= 3 || in_sub > 3.0) {
          if (++cal_pose_ < n_poses) {
            next(2);
          } else if (servo_.finish_calibration()) {
            report_.calibrated = true;
            if (cfg_.hand_eye)
              out.events.push_back(hand_eye_event());
            if (!cfg_.arm.touch_off()) {
              enter(ManipStage::kValveTurn, t_s, "arm initialised (homed, T_a_c calibrated)", &out);
            } else if (start_touch_off(t_s, &out)) {
              next(sight_ ? 9 : 4);
            }
          } else {
            fail_or_retry(t_s,
                          "calibration: " + std::to_string(servo_.calibration_size()) +
                              " gripper-marker detections",
                          &out);
          }
        }
        break;
      }
      if (sub_ == 9) {  // to where the stereo pair sees the gripper marker
        if (move_to(*sight_, t_s, &out)) {
          sight_accepted_ = servo_.accepted();
          next(10);
        }
      } else if (sub_ == 10) {  // the joint offset refreshed from the marker, then the touch
        const int seen = servo_.accepted() - sight_accepted_;
        if (seen >= static_cast<int>(cfg_.arm.touch_sight_frames()) ||
            in_sub > cfg_.arm.touch_sight_max_s()) {
          out.events.push_back("manipulation: touch-off: the gripper marker sighted " +
                               std::to_string(seen) + " times before the touch (joint offset " +
                               (seen > 0 ? "refreshed)" : "as calibrated)"));
          next(4);
        }
      } else if (sub_ == 4) {  // touch-off: above the pad (the jaws closing) or the valve's cross
        if (move_to(plan_[0], t_s, &out))
          next(5);
      } else if (sub_ == 5) {  // the jaws closed: down
        if (gripper_settled(t_s)) {
          touch_.start(touch_p_a_, touch_n_a_, plan_[0].roll_rad, touch_overtravel_m_,
                       cfg_.arm.touch_on_valve() ? cfg_.arm.touch_spring_travel_m() : 0.0);
          next(6);
        }
      } else if (sub_ == 6) {  // down onto the pad until the currents say it stopped the arm
        const auto o = touch_.update(q(), current_, t_s);
        qdot_ = o.qdot_radps;
        if (o.state == arm::TouchOff::State::kDone) {
          servo_.set_tool_correction(servo_.tool_correction_m() + o.correction_m);
          report_.touched = true;
          report_.tool_correction_m = servo_.tool_correction_m();
          out.events.push_back("manipulation: " + o.detail);
          if (!cfg_.arm.touch_on_valve())
            grip(GripperCommand::ACTION_OPEN, &out);
          gripper_changed_s_ = t_s;
          next(7);
        } else if (o.state == arm::TouchOff::State::kFailed) {
          fail_or_retry(t_s, o.detail, &out);
        }
      } else if (sub_ == 7) {  // back up to the hover point, the jaws opening
        if (move_to(plan_[0], t_s, &out))
          next(8);
      } else if (sub_ == 8 && gripper_settled(t_s)) {
        enter(ManipStage::kValveTurn, t_s,
              "arm initialised (homed, T_a_c calibrated, tool touched off)", &out);
      }
      break;
    }

    case ManipStage::kValveTurn: {
      if (in_stage > cfg_.valve_timeout_s) {
        std::string why = "valve turn timeout";
        if (sub_ >= 1 && sub_ <= 4 && sub_ != 3 && plan_.size() >= 3) {
          // Where it stuck: the waypoint and its remaining tip / roll error.
          const auto& w = plan_[static_cast<size_t>(sub_ == 4 ? 2 : sub_ - 1)];
          const auto o = ctl_.update(q(), w);
          why += " (at " + w.name + ": tip " + std::to_string(o.error_m * 1e3) + " mm, roll " +
                 std::to_string(o.roll_error_rad) + " rad; q " + std::to_string(q()(0)) + " " +
                 std::to_string(q()(1)) + " " + std::to_string(q()(2)) + " qdot " +
                 std::to_string(o.qdot_radps(0)) + " " + std::to_string(o.qdot_radps(1)) + " " +
                 std::to_string(o.qdot_radps(2)) + ")";
        } else if (sub_ == 3) {
          why += " (turning)";
        }
        fail_or_retry(t_s, why, &out);
        break;
      }
      if (sub_ == 0) {
        if (!T_c_v_) {
          abort(t_s, "valve pose unknown");
          break;
        }
        plan_ = planner_.valve(valve_in_arm(*T_c_v_));
        if (plan_.empty()) {
          abort(t_s, "valve out of the arm's reach");
          break;
        }
        next(1);
      }
      if (sub_ == 1 && move_to(plan_[0], t_s, &out))
        next(2);
      else if (sub_ == 2 && move_to(plan_[1], t_s, &out))
        next(3);
      else if (sub_ == 3) {
        const Turn r = turn_valve(t_s, &out);
        if (r == Turn::kAtStop)
          next(4);
        else if (r == Turn::kFreeTurn)
          fail_or_retry(t_s, "the wrist turned freely: valve not engaged", &out);
        else if (r == Turn::kStuck)
          fail_or_retry(t_s, "the valve is stuck (wrist blocked early)", &out);
      } else if (sub_ == 4 && move_to(plan_[2], t_s, &out)) {
        enter(ManipStage::kUnplug, t_s, "valve turned", &out);
      }
      break;
    }

    case ManipStage::kUnplug: {
      if (in_stage > cfg_.unplug_timeout_s) {
        fail_or_retry(t_s, "unplug timeout", &out);
        break;
      }
      if (sub_ == 0) {
        // DETECT's sightings again, with the arm's calibrated T_a_c.
        const auto T_a_h = fuse_handle(&out);
        if (!T_a_h) {
          abort(t_s, "connector pose unknown");
          break;
        }
        plan_ = planner_.connector_unplug(*T_a_h);
        if (plan_.empty()) {
          abort(t_s, "connector out of the arm's reach");
          break;
        }
        if (connector_touch_pending()) {
          // The first grasp presses on the handle's spring (below): its waypoints are the
          // press's, the grasp's own come after it from the seat it finds.
          plan_[0].name = "connector_touch_pre";
          plan_[1].name = "connector_touch";
        }
        grip(GripperCommand::ACTION_OPEN, &out);
        gripper_changed_s_ = t_s;
        next(1);
      }
      if (sub_ == 1 && move_to(plan_[0], t_s, &out) && gripper_settled(t_s))
        next(2);
      else if (sub_ == 2 && move_to(plan_[1], t_s, &out)) {
        grip(GripperCommand::ACTION_CLOSE, &out);
        gripper_changed_s_ = t_s;
        next(3);
      } else if (sub_ == 3 && gripper_settled(t_s)) {
        if (gripper_opening_ > cfg_.grasp_min_opening) {
          if (connector_touch_pending()) {
            touch_p_a_ = plan_[1].p_a;  // the seat believed, and up the stab's axis
            touch_n_a_ = (plan_[0].p_a - plan_[1].p_a).normalized();
            next(10);
          } else {
            next(4);
          }
        } else {
          grip(GripperCommand::ACTION_OPEN, &out);
          if (!report_.handle_source.empty())
            handle_missed_.push_back(report_.handle_source);
          // A sighting the grasp missed is wrong: the offsets learnt from it go too (else the
          // marker's and the valve's estimates would point back at it).
          if (report_.handle_source == "seen") {
            socket_learned_.reset();
            connector_touch_done_ = false;  // and the seat's height with them: pressed again
          }
          fail_or_retry(t_s, "grasp missed the handle (from " + report_.handle_source + ")", &out);
        }
      } else if (sub_ == 4) {
        holding_free_stab_ = true;  // from here on the stab may be out of its socket
        if (move_to(plan_[2], t_s, &out)) {
          report_.unplugged = true;
          enter(ManipStage::kUndockRequested, t_s, "connector unplugged: undock and redock", &out);
        }
      } else if (sub_ == 10) {  // up with the stab (it slides in its socket), then the centring
        const arm::Waypoint lift = press_lift(plan_[1], "connector_touch_lift");
        if (move_to(lift, t_s, &out)) {
          centre_across_.clear();
          if (cfg_.arm.centre_scan()) {
            centre_.start(lift.p_a, touch_n_a_, lift.roll_rad, q());
            next(15);
          } else {
            next(16);
          }
        }
      } else if (sub_ == 15) {  // the handle's lateral spring read across the believed axis
        const auto o = centre_.update(q(), current_, t_s);
        qdot_ = o.qdot_radps;
        if (o.state == arm::CentreScan::State::kDone) {
          touch_p_a_ = centred_seat(o, touch_p_a_, &centre_across_, &out);
          report_.connector_centred = centre_across_.size() == 2;
          next(16);
        }
      } else if (sub_ == 16) {  // over the axis found, the press from above the seat
        const arm::Waypoint lift = press_lift(plan_[1], "connector_touch_lift_centred");
        if (move_to(lift, t_s, &out)) {
          if (start_press(lift.roll_rad, &out)) {
            next(11);
          } else {
            learn_seat(touch_p_a_, false, centre_across_, &out);
            next(12);
          }
        }
      } else if (sub_ == 11) {  // down through the handle's spring to its stop
        if (const auto h = update_press(t_s, &out)) {
          const bool found = std::isfinite(*h);
          if (found) {
            report_.connector_touched = true;
            report_.connector_touch_height_m = *h;
            touch_p_a_ += *h * touch_n_a_;  // the seat found
          }
          // Not tried again either way: the grasp from what was found.
          learn_seat(touch_p_a_, found, centre_across_, &out);
          next(12);
        }
      } else if (sub_ == 12) {  // back up to the seat, holding, and let go there
        arm::Waypoint seat = plan_[1];
        seat.name = "connector_touch_release";
        seat.p_a = touch_p_a_;
        if (move_to(seat, t_s, &out)) {
          grip(GripperCommand::ACTION_OPEN, &out);
          gripper_changed_s_ = t_s;
          next(13);
        }
      } else if (sub_ == 13 && gripper_settled(t_s)) {
        next(0);  // approach and grasp again, from the seat found
      }
      break;
    }

    case ManipStage::kPlug: {
      if (in_stage > cfg_.plug_timeout_s) {
        fail_or_retry(t_s, "plug timeout", &out);
        break;
      }
      if (sub_ == 0) {  // fresh detections: the arm base moved relative to the panel
        const int n = cfg_.detect_frames;
        const bool marker_ok = static_cast<int>(marker_samples_.size()) >= n;
        const bool valve_ok = static_cast<int>(valve_samples_.size()) >= n;
        if ((marker_ok && valve_ok) || ((marker_ok || valve_ok) && in_sub > 4.0)) {
          Eigen::Isometry3d seat = *estimate_handle(marker_ok, valve_ok, &out);
          seat.translation() += cfg_.plug_push_m * seat.linear().col(2);  // into the socket
          plan_ = planner_.connector_plug(seat);
          if (plan_.empty()) {
            abort(t_s, "socket out of the arm's reach");
            break;
          }
          out.events.push_back("manipulation: socket from " + report_.handle_source);
          next(1);
        }
        break;
      }
      if (sub_ == 1 && move_to(plan_[0], t_s, &out)) {
        if (cfg_.arm.connector_touch()) {
          // The stab into its funnel, then pressed home through the handle's spring: the
          // plug waypoint from the seat found.
          touch_n_a_ = (plan_[0].p_a - plan_[1].p_a).normalized();
          touch_p_a_ = plan_[1].p_a + cfg_.plug_push_m * touch_n_a_;  // the seat believed
          next(10);
        } else {
          next(2);
        }
      } else if (sub_ == 2 && move_to(plan_[1], t_s, &out)) {
        grip(GripperCommand::ACTION_OPEN, &out);
        gripper_changed_s_ = t_s;
        next(3);
      } else if (sub_ == 10) {  // into the funnel above the seat, then the centring
        const arm::Waypoint lift = press_lift(plan_[1], "connector_plug_lift");
        if (move_to(lift, t_s, &out)) {
          if (cfg_.arm.centre_scan()) {
            centre_.start(lift.p_a, touch_n_a_, lift.roll_rad, q());
            next(15);
          } else {
            next(16);
          }
        }
      } else if (sub_ == 15) {
        const auto o = centre_.update(q(), current_, t_s);
        qdot_ = o.qdot_radps;
        if (o.state == arm::CentreScan::State::kDone) {
          std::vector<Eigen::Vector3d> across;
          const Eigen::Vector3d shift = centred_seat(o, touch_p_a_, &across, &out) - touch_p_a_;
          touch_p_a_ += shift;
          plan_[1].p_a += shift;
          next(16);
        }
      } else if (sub_ == 16) {  // over the axis found, the press home from above the seat
        const arm::Waypoint lift = press_lift(plan_[1], "connector_plug_lift_centred");
        if (move_to(lift, t_s, &out))
          next(start_press(lift.roll_rad, &out) ? 11 : 2);
      } else if (sub_ == 11) {
        if (const auto h = update_press(t_s, &out)) {
          if (std::isfinite(*h))
            plan_[1].p_a += *h * touch_n_a_;  // the plug waypoint from the seat found
          next(2);
        }
      } else if (sub_ == 3 && gripper_settled(t_s)) {
        holding_free_stab_ = false;
        report_.plugged = true;
        next(4);
      } else if (sub_ == 4) {
        if (move_to(plug_post(), t_s, &out))
          enter(ManipStage::kPark, t_s, "connector plugged", &out);
      }
      break;
    }

    case ManipStage::kPark: {
      const auto o =
          ctl_.joint_move(q(), arm::joints_of(cfg_.arm.park_pose_rad(), "park_pose_rad"), 0.01);
      qdot_ = o.qdot_radps;
      if (o.reached) {
        qdot_.setZero();
        report_.parked = true;
        enter(ManipStage::kDone, t_s, "arm parked", &out);
      } else if (in_stage > cfg_.park_timeout_s) {
        fail_or_retry(t_s, "park timeout", &out);
      }
      break;
    }

    case ManipStage::kAbortArm: {
      if (sub_ == 0 && !have_state_)
        break;  // restarted: no joint reading yet to plan the lift from
      if (sub_ == 0) {
        // Open only where it is safe: never with a free hot stab in the jaws.
        if (!holding_free_stab_ && grip_action_ == GripperCommand::ACTION_CLOSE) {
          grip(GripperCommand::ACTION_OPEN, &out);
          gripper_changed_s_ = t_s;
        }
        plan_ = {planner_.transition(kin_.fk(q()).translation(), q()(3))};
        plan_[0].name = "abort_lift";
        next(1);
      }
      if (sub_ == 1) {
        if ((gripper_settled(t_s) && move_to(plan_[0], t_s, &out)) ||
            in_sub > 0.5 * cfg_.park_timeout_s)
          next(2);
      } else if (sub_ == 2) {
        const auto o =
            ctl_.joint_move(q(), arm::joints_of(cfg_.arm.park_pose_rad(), "park_pose_rad"), 0.01);
        qdot_ = o.qdot_radps;
        if (o.reached || in_sub > cfg_.park_timeout_s) {
          qdot_.setZero();
          report_.parked = o.reached;
          enter(ManipStage::kAbortDone, t_s,
                o.reached ? "arm parked after the abort" : "arm park timeout after the abort",
                &out);
        }
      }
      break;
    }

    case ManipStage::kSafePark:
      safe_step(t_s, &out);
      break;
    case ManipStage::kHeld:  // parked (or stopped) by the failsafe: wait for resume()
      break;
  }
  for (auto& e : pending_events_)
    out.events.push_back(std::move(e));
  pending_events_.clear();
  out.arm_qdot.mutable_header()->set_stamp_s(t_s);
  for (int j = 0; j < arm::kJoints; ++j)
    out.arm_qdot.add_qdot_radps(qdot_(j));
  return out;
}

}  // namespace triton::autonomy
