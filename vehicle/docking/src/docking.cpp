#include "triton/docking/docking.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/telemetry.pb.h"

namespace triton::docking {
namespace {

using control::Request;

std::string fmt(double v, int precision = 3) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

bool in_contact(Step s) {
  return s == Step::kPush || s == Step::kDocked || s == Step::kUndockReverse;
}

bool is_active(Step s) {
  return s != Step::kIdle && s != Step::kUndocked && s != Step::kAborted;
}

}  // namespace

PanelEstimate panel_from(const triton::telemetry::PanelEstimate& msg) {
  PanelEstimate p;
  p.valid = msg.initialised();
  p.p_w_p_m = Eigen::Vector3d(msg.p_w_p_m().x(), msg.p_w_p_m().y(), msg.p_w_p_m().z());
  p.yaw_rad = msg.yaw_rad();
  if (msg.covariance_size() == 36) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        p.cov_p_m2(r, c) = msg.covariance(r * 6 + c);
    }
  }
  return p;
}

const char* to_string(Step s) {
  switch (s) {
    case Step::kIdle:
      return "idle";
    case Step::kApproach:
      return "approach";
    case Step::kCenter:
      return "center";
    case Step::kBackoff:
      return "backoff";
    case Step::kDockFar:
      return "dock_far";
    case Step::kDockNear:
      return "dock_near";
    case Step::kPush:
      return "push";
    case Step::kDocked:
      return "docked";
    case Step::kUndockReverse:
      return "undock_reverse";
    case Step::kUndockBackoff:
      return "undock_backoff";
    case Step::kUndocked:
      return "undocked";
    case Step::kAbortReverse:
      return "abort_reverse";
    case Step::kAbortBackoff:
      return "abort_backoff";
    case Step::kAborted:
      return "aborted";
  }
  return "?";
}

DockingManoeuvre::DockingManoeuvre(const triton::config::DockingConfig& cfg) : cfg_(cfg) {
  try {
    triton::config::validate(cfg_, "DockingConfig");
  } catch (const triton::config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  if (!(cfg_.dock_near_m() < cfg_.dock_far_m())) {
    throw std::invalid_argument("DockingConfig: field 'dock_near_m': value " +
                                fmt(cfg_.dock_near_m()) + " must be below dock_far_m (" +
                                fmt(cfg_.dock_far_m()) + ")");
  }
  if (!(cfg_.dock_far_m() <= cfg_.approach_standoff_m())) {
    throw std::invalid_argument("DockingConfig: field 'approach_standoff_m': value " +
                                fmt(cfg_.approach_standoff_m()) + " must be at least dock_far_m (" +
                                fmt(cfg_.dock_far_m()) + ")");
  }
  if (!(cfg_.search_min_standoff_m() >= cfg_.dock_far_m() &&
        cfg_.search_min_standoff_m() <= cfg_.approach_standoff_m())) {
    throw std::invalid_argument("DockingConfig: field 'search_min_standoff_m': value " +
                                fmt(cfg_.search_min_standoff_m()) + " must be within [dock_far_m " +
                                fmt(cfg_.dock_far_m()) + ", approach_standoff_m " +
                                fmt(cfg_.approach_standoff_m()) + "]");
  }
  if (!(cfg_.docked_x_p_m() < origin_x_p(cfg_.dock_near_m()))) {
    throw std::invalid_argument(
        "DockingConfig: field 'docked_x_p_m': value " + fmt(cfg_.docked_x_p_m()) +
        " must be below the near waypoint (dock_near_m + reference_x_b_m = " +
        fmt(origin_x_p(cfg_.dock_near_m())) + ")");
  }
}

double DockingManoeuvre::origin_x_p(double d_m) const {
  return d_m + cfg_.reference_x_b_m();
}

Eigen::Vector4d DockingManoeuvre::waypoint_w(const PanelEstimate& panel, double d_m) const {
  const double c = std::cos(panel.yaw_rad);
  const double s = std::sin(panel.yaw_rad);
  const Eigen::Vector3d off_p(d_m, 0.0, cfg_.dock_z_offset_m());
  const Eigen::Vector3d p =
      panel.p_w_p_m +
      Eigen::Vector3d(c * off_p.x() - s * off_p.y(), s * off_p.x() + c * off_p.y(), off_p.z());
  return Eigen::Vector4d(p.x(), p.y(), p.z(), triton::geometry::wrap_pi(panel.yaw_rad + M_PI));
}

void DockingManoeuvre::enter(Step s, double t_s, const std::string& why) {
  events_.push_back(std::string(to_string(step_)) + " -> " + to_string(s) + ": " + why);
  step_ = s;
  step_start_s_ = t_s;
  settled_since_s_ = -1.0;
  vision_base_set_ = false;
  hold_pose_set_ = false;
}

bool DockingManoeuvre::begin(Step s, double t_s, const std::string& why) {
  if (is_active(step_))
    return false;
  attempt_ = 1;
  failed_ = false;
  failure_.clear();
  center_standoff_m_ = cfg_.approach_standoff_m();
  look_ = 0;
  enter(s, t_s, why);
  return true;
}

bool DockingManoeuvre::start(double t_s) {
  return begin(Step::kApproach, t_s, "start");
}

bool DockingManoeuvre::restore_docked(double t_s) {
  return begin(Step::kDocked, t_s, "restarted seated");
}

bool DockingManoeuvre::undock(double t_s) {
  if (step_ != Step::kDocked && step_ != Step::kPush)
    return false;
  enter(Step::kUndockReverse, t_s, "undock");
  return true;
}

void DockingManoeuvre::abort(double t_s, const std::string& reason) {
  if (!is_active(step_) || step_ == Step::kAbortReverse || step_ == Step::kAbortBackoff)
    return;
  enter(in_contact(step_) ? Step::kAbortReverse : Step::kAbortBackoff, t_s, "abort: " + reason);
}

void DockingManoeuvre::fail_and_abort(double t_s, const std::string& why) {
  failed_ = true;
  failure_ = why;
  abort(t_s, why);
}

void DockingManoeuvre::recover(double t_s, const std::string& why, double current_x_p) {
  ++attempt_;
  if (attempt_ > cfg_.max_retries() + 1) {
    fail_and_abort(t_s,
                   why + " (no retries left after " + std::to_string(cfg_.max_retries()) + ")");
    return;
  }
  backoff_d_m_ = std::max(current_x_p, origin_x_p(cfg_.dock_near_m())) + cfg_.backoff_m();
  look_ = 0;
  enter(Step::kBackoff, t_s,
        why + "; backing off to " + fmt(backoff_d_m_) + " m, attempt " + std::to_string(attempt_));
}

Request DockingManoeuvre::hold_here(const Inputs& in, const std::string& name) const {
  Eigen::Vector4d pose(in.vehicle.p_w_b_m.x(), in.vehicle.p_w_b_m.y(), in.vehicle.p_w_b_m.z(),
                       in.vehicle.yaw_rad);
  if (hold_pose_set_)
    pose = hold_pose_w_;
  return Request::pose_4dof(pose, name);
}

Output DockingManoeuvre::update(const Inputs& in, double t_s) {
  Output out;
  const auto& v = in.vehicle;
  if (in.panel.valid)
    last_panel_ = in.panel;
  const PanelEstimate& panel = in.panel.valid ? in.panel : last_panel_;
  const bool panel_known = in.panel.valid || last_panel_.valid;

  // Vehicle in P: position, and yaw relative to facing the panel (-x_P).
  Eigen::Vector4d v_p = Eigen::Vector4d::Zero();
  if (panel_known) {
    const double c = std::cos(panel.yaw_rad);
    const double s = std::sin(panel.yaw_rad);
    const Eigen::Vector3d d = v.p_w_b_m - panel.p_w_p_m;
    v_p = Eigen::Vector4d(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z(),
                          triton::geometry::wrap_pi(v.yaw_rad - (panel.yaw_rad + M_PI)));
  }
  auto error_to = [&](double d_m) {
    return Eigen::Vector4d(v_p(0) - d_m, v_p(1), v_p(2) - cfg_.dock_z_offset_m(), v_p(3));
  };
  auto within = [&](const Eigen::Vector4d& e) {
    return std::abs(e(0)) <= cfg_.waypoint_tolerance_xy_m() &&
           std::abs(e(1)) <= cfg_.waypoint_tolerance_xy_m() &&
           std::abs(e(2)) <= cfg_.waypoint_tolerance_z_m() &&
           std::abs(e(3)) <= cfg_.waypoint_tolerance_yaw_rad();
  };
  Request req;
  // A step change re-evaluates the new step at once, so the request always belongs to the
  // step reported (bounded: a step entered this update is not left again by a timeout).
  for (int pass = 0; pass < 4; ++pass) {
    const Step before = step_;
    const double in_step = t_s - step_start_s_;
    const double since_detection = t_s - std::max(in.last_detection_s, step_start_s_);
    req.manoeuvre = to_string(step_);

    // Steps that need the panel wait, holding position, while the filter has no estimate.
    const bool needs_panel = step_ != Step::kIdle && step_ != Step::kAbortReverse &&
                             step_ != Step::kAbortBackoff && step_ != Step::kAborted &&
                             step_ != Step::kUndockReverse;
    if (needs_panel && !panel_known) {
      if (!hold_pose_set_) {
        hold_pose_w_ = Eigen::Vector4d(v.p_w_b_m.x(), v.p_w_b_m.y(), v.p_w_b_m.z(), v.yaw_rad);
        hold_pose_set_ = true;
      }
      req = hold_here(in, std::string(to_string(step_)) + " (waiting for the panel estimate)");
      if (step_ == Step::kApproach && in_step > cfg_.approach_timeout_s()) {
        fail_and_abort(t_s, "no panel estimate");
      }
    } else {
      switch (step_) {
        case Step::kIdle: {
          req.manoeuvre = "idle";
          break;
        }
        case Step::kApproach: {
          const Eigen::Vector4d wp = waypoint_w(panel, origin_x_p(cfg_.approach_standoff_m()));
          const Eigen::Vector2d d = wp.head<2>() - v.p_w_b_m.head<2>();
          const double dist = d.norm();
          if (dist <= cfg_.approach_tolerance_m()) {
            enter(Step::kCenter, t_s, "approach waypoint reached (" + fmt(dist) + " m)");
            req = Request::pose_4dof(wp, "center");
          } else if (in_step > cfg_.approach_timeout_s()) {
            fail_and_abort(t_s, "approach timeout (" + fmt(dist) + " m to go)");
          } else {
            const double bearing = std::atan2(d.y(), d.x());
            const double heading_error = triton::geometry::wrap_pi(bearing - v.yaw_rad);
            const double u =
                std::min(cfg_.approach_speed_mps(), cfg_.approach_speed_gain() * dist) *
                std::max(0.0, std::cos(heading_error));
            req = Request::approach(wp(2), bearing, u, "approach");
          }
          break;
        }
        case Step::kCenter: {
          if (!vision_base_set_) {
            vision_at_step_start_ = in.vision_updates;
            vision_base_set_ = true;
          }
          const std::uint64_t collected = in.vision_updates - vision_at_step_start_;
          Eigen::Vector4d wp = waypoint_w(panel, origin_x_p(center_standoff_m_));
          // Centre the panel in the camera's field of view: point at the panel centre (or,
          // looking around for it, to one side; once seen, its estimate is the vision's).
          if (collected > 0)
            look_ = 0;
          const Eigen::Vector3d to_panel = panel.p_w_p_m - v.p_w_b_m;
          const double look_rad[] = {0.0, cfg_.search_yaw_rad(), -cfg_.search_yaw_rad()};
          wp(3) =
              triton::geometry::wrap_pi(std::atan2(to_panel.y(), to_panel.x()) + look_rad[look_]);
          req = Request::pose_4dof(wp, "center");
          const double closer_m = center_standoff_m_ - cfg_.search_step_m();
          const bool unseen = since_detection > cfg_.panel_lost_s() && collected == 0;
          if (collected >= cfg_.min_vision_updates()) {
            enter(Step::kDockFar, t_s, std::to_string(collected) + " vision updates collected");
          } else if (unseen && cfg_.search_yaw_rad() > 0 && look_ < 2) {
            // Never seen this way: the panel may sit beside where it is believed (the USBL
            // fixes place the vehicle metres off). Look to either side before going closer.
            ++look_;
            enter(Step::kCenter, t_s,
                  "panel not seen in " + fmt(in_step) + " s at " + fmt(center_standoff_m_) +
                      " m; looking " + fmt(look_rad[look_]) + " rad beside it");
          } else if (unseen && cfg_.search_step_m() > 0 &&
                     closer_m >= cfg_.search_min_standoff_m() - 1e-9) {
            // Never seen here: out of the camera's range (turbid water), not lost. Closer.
            enter(Step::kCenter, t_s,
                  "panel not seen in " + fmt(in_step) + " s at " + fmt(center_standoff_m_) +
                      " m; searching closer, at " + fmt(closer_m) + " m");
            center_standoff_m_ = closer_m;
            look_ = 0;
          } else if (since_detection > cfg_.panel_lost_s()) {
            recover(t_s, "panel lost while centring (" + std::to_string(collected) + " updates)",
                    v_p(0));
          } else if (in_step > cfg_.center_timeout_s()) {
            recover(t_s, "centre timeout (" + std::to_string(collected) + " updates)", v_p(0));
          }
          break;
        }
        case Step::kBackoff: {
          const Eigen::Vector4d wp = waypoint_w(panel, backoff_d_m_);
          req = Request::pose_4dof(wp, "backoff");
          const double dist = (wp.head<3>() - v.p_w_b_m).norm();
          if (dist <= cfg_.backoff_tolerance_m()) {
            enter(Step::kCenter, t_s, "backed off; centring again");
          } else if (in_step > cfg_.backoff_timeout_s()) {
            fail_and_abort(t_s, "backoff timeout (" + fmt(dist) + " m to go)");
          }
          break;
        }
        case Step::kDockFar:
        case Step::kDockNear: {
          const bool far = step_ == Step::kDockFar;
          const double d = origin_x_p(far ? cfg_.dock_far_m() : cfg_.dock_near_m());
          req = Request::pose_4dof(waypoint_w(panel, d), far ? "dock_far" : "dock_near");
          out.waypoint_error_p = error_to(d);
          if (within(out.waypoint_error_p)) {
            if (settled_since_s_ < 0.0)
              settled_since_s_ = t_s;
          } else {
            settled_since_s_ = -1.0;
          }
          if (settled_since_s_ >= 0.0 && t_s - settled_since_s_ >= cfg_.waypoint_settle_s()) {
            const auto& e = out.waypoint_error_p;
            enter(far ? Step::kDockNear : Step::kPush, t_s,
                  std::string(far ? "far" : "near") + " waypoint reached (error x " + fmt(e(0)) +
                      " y " + fmt(e(1)) + " z " + fmt(e(2)) + " m, yaw " + fmt(e(3)) + " rad)");
          } else if (far && since_detection > cfg_.panel_lost_s()) {
            recover(t_s, "panel lost on the way to the far waypoint", v_p(0));
          } else if (in_step > cfg_.waypoint_timeout_s()) {
            recover(t_s, std::string(far ? "far" : "near") + " waypoint timeout", v_p(0));
          }
          break;
        }
        case Step::kPush:
        case Step::kDocked: {
          const Eigen::Vector4d wp = waypoint_w(panel, origin_x_p(cfg_.dock_near_m()));
          req =
              cfg_.push_speed_mps() > 0.0
                  ? Request::seat(wp(2), wp(3), cfg_.push_speed_mps(), cfg_.push_force_n(), "push")
                  : Request::push(wp(2), wp(3), cfg_.push_force_n(), "push");
          req.hold_pitch_trim = step_ == Step::kDocked;  // the seat holds the pitch
          if (step_ == Step::kPush && v_p(0) > cfg_.docked_x_p_m() + cfg_.push_hold_sway_m()) {
            // Far from the seat: hold the docking line against a cross current.
            req.mode[control::kY] = control::AxisMode::kPose;
            req.pose(0) = wp(0);
            req.pose(1) = wp(1);
          }
          // Seated: stopped while pushing, not farther out than the seat (+ tolerance), and on
          // the docking line. One-sided along x_P: an estimate inside the seat is physically
          // the seat (the filter can overshoot when contact stops the vehicle faster than
          // its velocity model); a stop beside the funnels is not.
          const bool seated =
              std::abs(v.twist_b(0)) < cfg_.docked_speed_mps() &&
              v_p(0) <= cfg_.docked_x_p_m() + cfg_.docked_tolerance_m() &&
              std::abs(v_p(1)) <= cfg_.docked_offset_tolerance_m() &&
              std::abs(v_p(2) - cfg_.dock_z_offset_m()) <= cfg_.docked_offset_tolerance_m();
          const bool want = step_ == Step::kPush ? seated : !seated;
          if (want) {
            if (settled_since_s_ < 0.0)
              settled_since_s_ = t_s;
          } else {
            settled_since_s_ = -1.0;
          }
          const bool held =
              settled_since_s_ >= 0.0 && t_s - settled_since_s_ >= cfg_.docked_hold_s();
          if (step_ == Step::kPush) {
            if (held) {
              enter(Step::kDocked, t_s,
                    "docked (x_P " + fmt(v_p(0)) + " m, u " + fmt(v.twist_b(0)) + " m/s)");
            } else if (in_step > cfg_.push_timeout_s()) {
              recover(t_s, "push timeout (x_P " + fmt(v_p(0)) + " m)", v_p(0));
            }
          } else {
            if (held)
              enter(Step::kPush, t_s, "lost the seat (x_P " + fmt(v_p(0)) + " m)");
          }
          break;
        }
        case Step::kUndockReverse:
        case Step::kAbortReverse: {
          const double yaw =
              panel_known ? triton::geometry::wrap_pi(panel.yaw_rad + M_PI) : v.yaw_rad;
          const double z =
              panel_known ? waypoint_w(panel, origin_x_p(cfg_.dock_near_m()))(2) : v.p_w_b_m.z();
          const bool undocking = step_ == Step::kUndockReverse;
          req = Request::push(z, yaw, -cfg_.reverse_force_n(), undocking ? "undock" : "abort");
          if (in_step >= cfg_.reverse_s()) {
            enter(undocking ? Step::kUndockBackoff : Step::kAbortBackoff, t_s, "reverse done");
          }
          break;
        }
        case Step::kUndockBackoff: {
          const Eigen::Vector4d wp = waypoint_w(panel, origin_x_p(cfg_.dock_far_m()));
          req = Request::pose_4dof(wp, "undock");
          const double dist = (wp.head<3>() - v.p_w_b_m).norm();
          if (dist <= cfg_.backoff_tolerance_m()) {
            enter(Step::kUndocked, t_s, "undocked");
          } else if (in_step > cfg_.backoff_timeout_s()) {
            fail_and_abort(t_s, "undock backoff timeout (" + fmt(dist) + " m to go)");
          }
          break;
        }
        case Step::kUndocked: {
          req = Request::pose_4dof(waypoint_w(panel, origin_x_p(cfg_.dock_far_m())), "undocked");
          break;
        }
        case Step::kAbortBackoff:
        case Step::kAborted: {
          if (!hold_pose_set_) {
            if (panel_known) {
              hold_pose_w_ = waypoint_w(panel, std::max(v_p(0), 0.0) + cfg_.backoff_m());
            } else {
              // No panel: back off along the vehicle's own heading.
              const double c = std::cos(v.yaw_rad), s = std::sin(v.yaw_rad);
              hold_pose_w_ =
                  Eigen::Vector4d(v.p_w_b_m.x() - c * cfg_.backoff_m(),
                                  v.p_w_b_m.y() - s * cfg_.backoff_m(), v.p_w_b_m.z(), v.yaw_rad);
            }
            hold_pose_set_ = true;
          }
          req = Request::pose_4dof(hold_pose_w_, step_ == Step::kAborted ? "aborted" : "abort");
          const double dist = (hold_pose_w_.head<3>() - v.p_w_b_m).norm();
          if (step_ == Step::kAbortBackoff &&
              (dist <= cfg_.backoff_tolerance_m() || in_step > cfg_.backoff_timeout_s())) {
            const Eigen::Vector4d keep = hold_pose_w_;
            enter(Step::kAborted, t_s,
                  dist <= cfg_.backoff_tolerance_m() ? "backed off" : "backoff timeout");
            hold_pose_w_ = keep;
            hold_pose_set_ = true;
          }
          break;
        }
      }
    }

    if (step_ == before)
      break;
  }
  out.request = req;
  out.step = step_;
  out.time_in_step_s = t_s - step_start_s_;
  out.attempt = attempt_;
  out.events = std::move(events_);
  events_.clear();
  out.docked = step_ == Step::kDocked;
  out.finished = step_ == Step::kUndocked || step_ == Step::kAborted;
  out.failed = failed_;
  out.failure = failure_;
  out.vehicle_p = v_p;
  return out;
}

}  // namespace triton::docking
