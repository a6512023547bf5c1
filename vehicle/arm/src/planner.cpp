#include <algorithm>
#include <cmath>

#include "triton/arm/config.hpp"
#include "triton/arm/controller.hpp"
#include "triton/arm/planner.hpp"
#include "triton/arm/settle.hpp"

namespace triton::arm {

Controller::Controller(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin) {
  validate(cfg_);
}

JointVec Controller::limit_speeds(JointVec qdot) const {
  double scale = 1.0;
  for (int j = 0; j < kJoints; ++j) {
    const double vmax = cfg_.joint(j).max_speed_radps();
    if (std::abs(qdot(j)) > vmax) {
      scale = std::min(scale, vmax / std::abs(qdot(j)));
    }
  }
  return qdot * scale;
}

Controller::Output Controller::update(const JointVec& q, const Waypoint& w) const {
  Output out;
  const Eigen::Vector3d e = w.p_a - kin_->fk(q).translation();
  out.error_m = e.norm();
  out.roll_error_rad = w.roll_rad - q(3);
  // x_e: proportional, limited to the tip speed.
  Eigen::Vector3d xe = cfg_.position_gain_per_s() * e;
  if (xe.norm() > cfg_.max_tip_speed_mps()) {
    xe *= cfg_.max_tip_speed_mps() / xe.norm();
  }
  Eigen::Matrix<double, 6, kJoints> J = kin_->jacobian(q);
  J.bottomRows<3>().setZero();  // orientation rows zeroed
  Eigen::Matrix<double, 6, 1> x6 = Eigen::Matrix<double, 6, 1>::Zero();
  x6.head<3>() = xe;
  // Damped pseudo-inverse; a joint at a (soft) limit pushed outwards is frozen
  // and the rest re-solved.
  std::array<bool, kJoints> frozen{};
  JointVec qdot = JointVec::Zero();
  for (int pass = 0; pass < kJoints; ++pass) {
    Eigen::Matrix<double, 6, kJoints> Jf = J;
    for (int j = 0; j < kJoints; ++j) {
      if (frozen[static_cast<size_t>(j)]) {
        Jf.col(j).setZero();
      }
    }
    const double l2 = cfg_.damping_m() * cfg_.damping_m();
    const Eigen::Matrix<double, 6, 6> JJt =
        Jf * Jf.transpose() + l2 * Eigen::Matrix<double, 6, 6>::Identity();
    qdot = Jf.transpose() * JJt.ldlt().solve(x6);
    bool changed = false;
    for (int j = 0; j < 3; ++j) {
      const double m = cfg_.joint(j).limit_margin_rad();
      if (!frozen[static_cast<size_t>(j)] &&
          ((q(j) <= kin_->lo(j) + m && qdot(j) < 0) || (q(j) >= kin_->hi(j) - m && qdot(j) > 0))) {
        frozen[static_cast<size_t>(j)] = true;
        changed = true;
      }
    }
    if (!changed) {
      break;
    }
  }
  // Wrist roll in joint space.
  const double m3 = cfg_.joint(3).limit_margin_rad();
  const double roll_target = std::clamp(w.roll_rad, kin_->lo(3) + m3, kin_->hi(3) - m3);
  qdot(3) = cfg_.wrist_gain_per_s() * (roll_target - q(3));
  out.qdot_radps = limit_speeds(qdot);
  out.reached =
      out.error_m <= w.tolerance_m && std::abs(out.roll_error_rad) <= cfg_.roll_tolerance_rad();
  return out;
}

Controller::Output Controller::joint_move(const JointVec& q, const JointVec& target,
                                          double tolerance_rad) const {
  Output out;
  JointVec t = target;
  for (int j = 0; j < kJoints; ++j) {
    const double m = cfg_.joint(j).limit_margin_rad();
    t(j) = std::clamp(t(j), kin_->lo(j) + m, kin_->hi(j) - m);
  }
  const JointVec e = t - q;
  out.qdot_radps = limit_speeds(2.0 * e);
  out.error_m = (kin_->fk(t).translation() - kin_->fk(q).translation()).norm();
  out.roll_error_rad = e(3);
  out.reached = e.cwiseAbs().maxCoeff() <= tolerance_rad;
  return out;
}

WaypointSettle::WaypointSettle(const triton::config::ArmConfig& cfg)
    : tolerance_m_(cfg.position_tolerance_m()),
      settle_tolerance_m_(cfg.settle_tolerance_m()),
      settle_max_s_(cfg.settle_max_s()) {}

void WaypointSettle::reset() {
  name_.clear();
  since_s_ = -1;
  settled_ = false;
}

bool WaypointSettle::update(const Waypoint& w, const Controller::Output& o, double t_s) {
  if (w.name != name_) {
    reset();
    name_ = w.name;
  }
  bool reached = o.reached;
  if (reached && !settled_ && settle_max_s_ > 0 && w.tolerance_m <= tolerance_m_) {
    if (since_s_ < 0) {
      since_s_ = t_s;
    }
    reached = o.error_m <= settle_tolerance_m_ || t_s - since_s_ >= settle_max_s_;
  }
  if (reached) {
    settled_ = true;
  }
  return reached;
}

GraspPlanner::GraspPlanner(const triton::config::ArmConfig& cfg, const Kinematics& kin)
    : cfg_(cfg), kin_(&kin) {
  validate(cfg_);
}

std::optional<Waypoint> GraspPlanner::at(const std::string& name, const Eigen::Vector3d& p_a,
                                         const Eigen::Vector3d& y_dir_a, double extra_rad) const {
  auto q = kin_->ik(p_a, 0.0);
  if (!q || !kin_->within_limits(JointVec((*q)(0), (*q)(1), (*q)(2), 0.0))) {
    return std::nullopt;
  }
  Waypoint w;
  w.name = name;
  w.p_a = p_a;
  w.roll_rad = kin_->roll_for(*q, y_dir_a, 0.0, extra_rad);
  w.tolerance_m = cfg_.position_tolerance_m();
  return w;
}

std::vector<Waypoint> GraspPlanner::valve(const Eigen::Isometry3d& T_a_v) const {
  const Eigen::Vector3d c = T_a_v.translation();
  const Eigen::Vector3d up = -T_a_v.linear().col(2);  // out of the panel (-z_V)
  const Eigen::Vector3d bar = T_a_v.linear().col(1);
  const double turn = cfg_.valve_turn_rad();
  // Room for the quarter turn plus the push past it at the end stop.
  const double room = turn + std::copysign(0.3, turn);
  auto manip = at("valve_manipulation", c, bar, room);
  auto pre = at("valve_pre", c + cfg_.valve_approach_height_m() * up, bar, room);
  if (!manip || !pre) {
    return {};
  }
  pre->roll_rad = manip->roll_rad;
  Waypoint post = *pre;
  post.name = "valve_post";
  post.roll_rad = manip->roll_rad + turn;
  return {*pre, *manip, post};
}

Waypoint GraspPlanner::transition(const Eigen::Vector3d& p_a, double roll_rad) const {
  Waypoint w;
  w.name = "transition";
  w.p_a = p_a - Eigen::Vector3d(0, 0, cfg_.transition_height_m());  // up = -z_A
  w.roll_rad = roll_rad;
  w.tolerance_m = 4 * cfg_.position_tolerance_m();
  return w;
}

std::vector<Waypoint> GraspPlanner::connector_unplug(const Eigen::Isometry3d& T_a_h) const {
  const Eigen::Vector3d h = T_a_h.translation();
  const Eigen::Vector3d up = -T_a_h.linear().col(2);
  const Eigen::Vector3d jaw = T_a_h.linear().col(1);
  auto manip = at("connector_manipulation", h, jaw, 0);
  auto pre = at("connector_pre", h + cfg_.connector_approach_height_m() * up, jaw, 0);
  auto unplug = at("connector_unplug", h + cfg_.unplug_lift_m() * up, jaw, 0);
  if (!manip || !pre || !unplug) {
    return {};
  }
  pre->roll_rad = unplug->roll_rad = manip->roll_rad;
  return {*pre, *manip, *unplug};
}

std::vector<Waypoint> GraspPlanner::connector_plug(const Eigen::Isometry3d& T_a_h) const {
  const Eigen::Vector3d h = T_a_h.translation();
  const Eigen::Vector3d up = -T_a_h.linear().col(2);
  const Eigen::Vector3d jaw = T_a_h.linear().col(1);
  auto pre = at("connector_plug_pre", h + cfg_.unplug_lift_m() * up, jaw, 0);
  auto plug = at("connector_plug", h, jaw, 0);
  if (!pre || !plug) {
    return {};
  }
  pre->roll_rad = plug->roll_rad;
  return {*pre, *plug};
}

}  // namespace triton::arm
