#include "triton/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace triton::sim {

namespace {
Mat3 Rz(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix();
}
Mat3 Ry(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix();
}
Mat3 Rx(double a) {
  return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix();
}
std::size_t u(int j) {
  return static_cast<std::size_t>(j);
}
}  // namespace

Pose ArmGeometry::fk(const JointVec& q) const {
  const Mat3 R1 = Rz(q[0]);
  const Mat3 R23 = R1 * Ry(q[1] + q[2]);
  const Vec3 p = R1 * Vec3(a1, 0, 0) + R1 * Ry(q[1]) * Vec3(l2, 0, 0) + R23 * Vec3(l3 + lt, 0, 0);
  Pose T = Pose::Identity();
  T.linear() = R23 * Rx(q[3]);
  T.translation() = p;
  return T;
}

std::array<Vec3, 4> ArmGeometry::points(const JointVec& q) const {
  const Mat3 R1 = Rz(q[0]);
  const Mat3 R23 = R1 * Ry(q[1] + q[2]);
  const Vec3 s = R1 * Vec3(a1, 0, 0);
  const Vec3 e = s + R1 * Ry(q[1]) * Vec3(l2, 0, 0);
  const Vec3 w = e + R23 * Vec3(l3, 0, 0);
  return {Vec3::Zero(), s, e, w};
}

Arm::Arm(const triton::config::SimArm& cfg, uint64_t seed) : cfg_(cfg), rng_(seed) {
  if (cfg.joint_size() != kArmJoints) {
    throw std::invalid_argument("arm.joint: need 4 joints (slew, shoulder, elbow, wrist), got " +
                                std::to_string(cfg.joint_size()));
  }
  nominal_.T_b_a = to_pose(cfg.base_b());
  nominal_.a1 = cfg.shoulder_offset_m();
  nominal_.l2 = cfg.upper_arm_m();
  nominal_.l3 = cfg.forearm_m();
  nominal_.lt = cfg.tool_m();
  std::normal_distribution<double> dl(0.0, cfg.length_error_sigma_m());
  std::normal_distribution<double> dz(0.0, cfg.zero_error_sigma_rad());
  truth_ = nominal_;
  truth_.a1 += dl(rng_);
  truth_.l2 += dl(rng_);
  truth_.l3 += dl(rng_);
  truth_.lt += dl(rng_);
  for (int j = 0; j < kArmJoints; ++j) {
    const auto& jc = cfg.joint(j);
    if (jc.min_rad() >= jc.max_rad()) {
      throw std::invalid_argument("arm.joint[" + std::to_string(j) + "].min_rad: " +
                                  std::to_string(jc.min_rad()) + " is not below max_rad");
    }
    // Miscalibration: the true mechanical limits sit off the nominal ones.
    const double err = dz(rng_);
    lo_[u(j)] = jc.min_rad() + err;
    hi_[u(j)] = jc.max_rad() + err;
    vmax_[u(j)] = jc.max_speed_radps();
    q_[u(j)] = std::clamp(jc.initial_rad(), lo_[u(j)], hi_[u(j)]);
    q0_[u(j)] = q_[u(j)];  // relative encoders read 0 at power-up
    current_[u(j)] = jc.free_current_a();
  }
  grip_rate_ = 1.0 / cfg.gripper_time_s();
}

void Arm::command(const triton::hw::ArmJointVelocityCommand& cmd, double /*t_s*/) {
  for (int j = 0; j < kArmJoints; ++j) {
    const double v = j < cmd.qdot_radps_size() ? cmd.qdot_radps(j) : 0.0;
    cmd_[u(j)] = std::isfinite(v) ? std::clamp(v, -vmax_[u(j)], vmax_[u(j)]) : 0.0;
  }
}

void Arm::gripper(const triton::hw::GripperCommand& cmd) {
  const double speed = cmd.speed() > 0 ? std::min(cmd.speed(), 1.0) : 1.0;
  grip_rate_ = speed / cfg_.gripper_time_s();
  switch (cmd.action()) {
    case triton::hw::GripperCommand::ACTION_OPEN:
      grip_target_ = 1.0;
      break;
    case triton::hw::GripperCommand::ACTION_CLOSE:
      grip_target_ = 0.0;
      break;
    default:
      grip_target_ = grip_;
  }
}

void Arm::step(double dt_s, const std::array<bool, kArmJoints>& blocked, double grip_stop) {
  for (int j = 0; j < kArmJoints; ++j) {
    const auto& jc = cfg_.joint(j);
    const std::size_t k = u(j);
    const double before = q_[k];
    double target_i = jc.free_current_a();
    if (!blocked[k]) {
      q_[k] = std::clamp(q_[k] + cmd_[k] * dt_s, lo_[k], hi_[k]);
    }
    qdot_[k] = (q_[k] - before) / dt_s;
    const bool pushing = std::abs(cmd_[k]) > 1e-6 && std::abs(qdot_[k]) < 0.5 * std::abs(cmd_[k]);
    if (pushing) {
      target_i = jc.stall_current_a();
    } else {
      // Moving: friction in the joint; a load torque (a contact) adds in proportion to the
      // torque, up to the stall current (the motor's torque there is max_torque_nm).
      target_i +=
          jc.moving_current_a_per_radps() * std::abs(qdot_[k]) +
          (jc.stall_current_a() - jc.free_current_a()) * std::abs(load_nm_[k]) / jc.max_torque_nm();
      target_i = std::min(target_i, std::max(jc.stall_current_a(), jc.free_current_a()));
    }
    const double a = 1.0 - std::exp(-dt_s / jc.stall_rise_tau_s());
    current_[k] += (target_i - current_[k]) * a;
  }
  const double lo = grip_stop >= 0 ? grip_stop : 0.0;
  const double before = grip_;
  if (grip_target_ > grip_) {
    grip_ = std::min(grip_target_, grip_ + grip_rate_ * dt_s);
  } else if (grip_target_ < grip_) {
    grip_ = std::max({grip_target_, lo, grip_ - grip_rate_ * dt_s});
  }
  const bool stalled = grip_target_ < grip_ - 1e-6 && std::abs(grip_ - before) < 1e-9;
  const double gi = stalled ? 1.5 : (std::abs(grip_ - before) > 0 ? 0.5 : 0.1);
  grip_current_ += (gi - grip_current_) * (1.0 - std::exp(-dt_s / 0.2));
}

JointVec Arm::predict(double dt_s, const std::array<bool, kArmJoints>& blocked) const {
  JointVec q = q_;
  for (std::size_t k = 0; k < kArmJoints; ++k) {
    if (!blocked[k]) {
      q[k] = std::clamp(q_[k] + cmd_[k] * dt_s, lo_[k], hi_[k]);
    }
  }
  return q;
}

std::array<Vec3, 2> Arm::jaw_ends_a(const JointVec& q) const {
  const Pose T_a_e = truth_.fk(q);
  const Vec3 off = T_a_e.linear().col(1) * jaw_offset_m();
  return {T_a_e.translation() + off, T_a_e.translation() - off};
}

JointVec Arm::encoder_offset() const {
  return q0_;
}

triton::hw::ArmJointState Arm::joint_state(double t_s) {
  triton::hw::ArmJointState m;
  m.mutable_header()->set_stamp_s(t_s);
  m.mutable_header()->set_seq(seq_state_++);
  m.mutable_header()->set_source("arm");
  const double res = cfg_.encoder_resolution_rad();
  for (std::size_t k = 0; k < kArmJoints; ++k) {
    const double rel = q_[k] - q0_[k];
    m.add_position_rad(res > 0 ? std::round(rel / res) * res : rel);
    m.add_velocity_radps(qdot_[k]);
  }
  m.set_gripper_opening(grip_);
  return m;
}

triton::hw::ArmMotorCurrents Arm::currents(double t_s) {
  triton::hw::ArmMotorCurrents m;
  m.mutable_header()->set_stamp_s(t_s);
  m.mutable_header()->set_seq(seq_current_++);
  m.mutable_header()->set_source("arm");
  std::normal_distribution<double> n(0.0, cfg_.current_noise_a());
  for (std::size_t k = 0; k < kArmJoints; ++k) {
    m.add_current_a(std::max(0.0, current_[k] + n(rng_)));
  }
  m.set_gripper_current_a(std::max(0.0, grip_current_ + n(rng_)));
  return m;
}

Panel::Panel(const triton::config::SimPanel& panel, const triton::config::SimDocking& docking)
    : cfg_(panel), dcfg_(docking), dock_(to_pose(docking.docked_pose_p())) {
  if (docking.probe_b_m_size() == 0) {
    throw std::invalid_argument("docking.probe_b_m: at least one probe is required");
  }
  for (const auto& p : docking.probe_b_m()) {
    probes_b_.push_back(to_vec(p));
    funnels_.push_back(dock_ * probes_b_.back());
  }
}

std::vector<Vec3> Panel::probes_p(const Pose& T_p_b) const {
  std::vector<Vec3> out;
  for (const auto& p : probes_b_) {
    out.push_back(T_p_b * p);
  }
  return out;
}

Panel::Capture Panel::capture(const Pose& T_p_b) const {
  Capture c;
  c.lateral_m = 0;
  c.axial_m = -1e9;
  bool all = true;
  const auto probes = probes_p(T_p_b);
  for (std::size_t i = 0; i < probes.size(); ++i) {
    const Vec3 d = probes[i] - funnels_[i];
    c.mean_err_p += d / static_cast<double>(probes.size());
    const double lat = std::hypot(d.y(), d.z());
    c.lateral_m = std::max(c.lateral_m, lat);
    c.axial_m = std::max(c.axial_m, d.x());
    if (!(d.x() > -0.02 && d.x() < dcfg_.capture_depth_m() && lat < dcfg_.capture_radius_m())) {
      all = false;
    }
  }
  c.in_capture = all;
  return c;
}

bool Panel::penetration(const Vec3& p, double* depth_m, Vec3* normal_p, std::string* what) const {
  struct Box {
    Vec3 lo, hi;
    const char* name;
  };
  const double hw = 0.5 * cfg_.structure_width_m();
  const Box boxes[2] = {{Vec3(-cfg_.structure_depth_m(), -hw, cfg_.structure_top_m()),
                         Vec3(0, hw, cfg_.structure_bottom_m()), "structure"},
                        {Vec3(0, -hw, cfg_.shelf_z_m()),
                         Vec3(cfg_.shelf_length_m(), hw, cfg_.structure_bottom_m()), "shelf"}};
  for (const auto& b : boxes) {
    if ((p.array() > b.lo.array()).all() && (p.array() < b.hi.array()).all()) {
      // Exit along the face of least penetration.
      double best = 1e9;
      Vec3 n = Vec3::Zero();
      for (int k = 0; k < 3; ++k) {
        const double dlo = p[k] - b.lo[k], dhi = b.hi[k] - p[k];
        if (dlo < best) {
          best = dlo;
          n = -Vec3::Unit(k);
        }
        if (dhi < best) {
          best = dhi;
          n = Vec3::Unit(k);
        }
      }
      *depth_m = best;
      *normal_p = n;
      *what = b.name;
      return true;
    }
  }
  return false;
}

double Panel::distance_m(const Vec3& p) const {
  return std::max(0.0, signed_distance_m(p));
}

double Panel::signed_distance_m(const Vec3& p) const {
  const double hw = 0.5 * cfg_.structure_width_m();
  const Vec3 lo[2] = {Vec3(-cfg_.structure_depth_m(), -hw, cfg_.structure_top_m()),
                      Vec3(0, -hw, cfg_.shelf_z_m())};
  const Vec3 hi[2] = {Vec3(0, hw, cfg_.structure_bottom_m()),
                      Vec3(cfg_.shelf_length_m(), hw, cfg_.structure_bottom_m())};
  double best = 1e300;
  for (int k = 0; k < 2; ++k) {
    const Vec3 d = (lo[k] - p).cwiseMax(p - hi[k]);  // per axis: > 0 outside that slab
    const double out = d.cwiseMax(0.0).norm();
    best = std::min(best, out > 0 ? out : d.maxCoeff());
  }
  return best;
}

Valve::Valve(const triton::config::SimValve& cfg)
    : cfg_(cfg), angle_(std::clamp(cfg.initial_rad(), 0.0, cfg.range_rad())) {}

Vec3 Valve::cross_p() const {
  return to_vec(cfg_.position_p_m());
}

std::array<Vec3, 3> Valve::ends_p() const {
  const Mat3 R = Rz(angle_);
  const Vec3 c = cross_p();
  return {c + R * Vec3(0, cfg_.bar_half_length_m(), 0),
          c + R * Vec3(0, -cfg_.bar_half_length_m(), 0), c + R * Vec3(cfg_.stem_length_m(), 0, 0)};
}

Valve::ToolContact Valve::contact(const Pose& T_p_e) const {
  ToolContact c;
  const Vec3 e = T_p_e.translation() - cross_p();  // P, z down
  c.lateral_m = std::hypot(e.x(), e.y());
  c.above_m = std::max(0.0, -e.z());
  c.press_m = std::max(0.0, e.z());
  c.misalignment_m = std::hypot(c.lateral_m, c.above_m);
  const double tol = cfg_.engage_tolerance_m();
  // On the bar's height: lower than the engagement's top by 1 mm. Lifting straight off with a
  // lateral offset e leaves the engagement's sphere at sqrt(tol^2 - e^2) above the cross, just
  // under tol: that is a release, not a slip.
  constexpr double kLiftReleaseM = 0.001;
  c.at_bar = c.above_m <= tol - kLiftReleaseM;
  // Over the handle (the V's flanks on the bar), pressing down past the spring's travel is a
  // rigid stop whatever the tool's angles.
  if (c.lateral_m <= tol) {
    c.beyond_m = c.press_m - cfg_.axial_travel_m();
  }
  if (c.misalignment_m > tol) {
    return c;
  }
  // Approach axis x_E must point down (+z_P) into the handle.
  const Vec3 xe = T_p_e.linear().col(0);
  if (std::acos(std::clamp(xe.z(), -1.0, 1.0)) > cfg_.engage_angle_tolerance_rad()) {
    return c;
  }
  // The V notch (along y_E) must lie along the crossbar (y of the handle), modulo pi.
  const Vec3 ye = T_p_e.linear().col(1);
  const Vec3 bar = Rz(angle_) * Vec3::UnitY();
  const double cr = std::abs(ye.dot(bar)) / std::max(1e-9, std::hypot(ye.x(), ye.y()));
  if (std::acos(std::clamp(cr, -1.0, 1.0)) >= cfg_.engage_angle_tolerance_rad()) {
    return c;
  }
  c.engaged = true;
  // The V centres the tool on the bar: the mount's spring takes the lateral error, the axial
  // spring the press onto the handle (up to its travel; past it the stop holds the arm).
  c.force_p_n = Vec3(-cfg_.compliance_n_per_m() * e.x(), -cfg_.compliance_n_per_m() * e.y(),
                     -cfg_.axial_stiffness_n_per_m() * std::min(c.press_m, cfg_.axial_travel_m()));
  return c;
}

bool Valve::blocks(double sign) const {
  if (cfg_.friction_torque_nm() > cfg_.wrist_torque_nm()) {
    return true;
  }
  return (sign > 0 && angle_ >= cfg_.range_rad() - 1e-9) || (sign < 0 && angle_ <= 1e-9);
}

void Valve::turn(double dq_rad) {
  angle_ = std::clamp(angle_ + dq_rad, 0.0, cfg_.range_rad());
}

HotStab::HotStab(const triton::config::SimHotStab& cfg, double shelf_z_m)
    : cfg_(cfg), shelf_z_(shelf_z_m) {
  handle_ = socket_top_p();
  state_ = cfg.initially_plugged() ? triton::sim::HOTSTAB_PLUGGED : triton::sim::HOTSTAB_DROPPED;
  if (!cfg.initially_plugged()) {
    handle_ = socket_top_p() + Vec3(0.3, 0, cfg.handle_height_m());
  }
}

Vec3 HotStab::socket_top_p() const {
  const Vec3 s = to_vec(cfg_.socket_p_m());
  return Vec3(s.x(), s.y(), shelf_z_ - cfg_.handle_height_m());
}

void HotStab::jam(const Vec3& handle_p) {
  if (!jammed_) {
    ++jams_;
  }
  jammed_ = true;
  state_ = triton::sim::HOTSTAB_IN_SOCKET;
  handle_ = handle_p;
}

double HotStab::beyond_m(const Pose& T_p_e) const {
  if (!grasped_ || !(state_ == triton::sim::HOTSTAB_PLUGGED || jammed_)) {
    return -1e9;
  }
  return (T_p_e.translation().z() - handle_.z()) - cfg_.axial_travel_m();
}

double HotStab::update(const Pose& T_p_e, double opening, bool closing) {
  force_p_n_.setZero();
  const Vec3 tip = T_p_e.translation();
  const Vec3 seat = socket_top_p();
  if (!grasped_ && closing && opening < 0.6 && state_ != triton::sim::HOTSTAB_DROPPED &&
      (tip - handle_).norm() < cfg_.grasp_tolerance_m()) {
    grasped_ = true;
  }
  if (grasped_ && !closing && opening > 0.5) {
    grasped_ = false;
    if (state_ == triton::sim::HOTSTAB_FREE) {
      state_ = triton::sim::HOTSTAB_DROPPED;
    }
  }
  if (!grasped_) {
    return -1;
  }
  const double lift = seat.z() - tip.z();  // > 0: pulled up out of the socket
  // The stab hangs along the approach axis x_E; the socket's axis is +z_P.
  const double tilt =
      std::acos(std::clamp(T_p_e.linear().col(0).z(), -1.0, 1.0));  // stab axis vs socket, rad
  // In the socket the stab sits on its axis (jammed: where it bound); the handle's springs
  // take the gripper's error to it.
  auto spring = [&](const Vec3& axis_p, bool stopped) {
    const Vec3 d = tip - axis_p;
    force_p_n_ =
        Vec3(-cfg_.handle_stiffness_n_per_m() * d.x(), -cfg_.handle_stiffness_n_per_m() * d.y(),
             stopped ? -cfg_.axial_stiffness_n_per_m() *
                           std::clamp(tip.z() - handle_.z(), 0.0, cfg_.axial_travel_m())
                     : 0.0);
  };
  switch (state_) {
    case triton::sim::HOTSTAB_PLUGGED:
    case triton::sim::HOTSTAB_IN_SOCKET: {
      const Vec3 axis = jammed_ ? handle_ : seat;
      const double lateral = std::hypot(tip.x() - axis.x(), tip.y() - axis.y());
      if (lateral > cfg_.handle_travel_m() + cfg_.jam_tolerance_m()) {
        // Pulled sideways past the handle's spring and the socket's play: the stab binds in
        // its socket and slips out of the gripper.
        grasped_ = false;
        ++jams_;
        jammed_ = state_ == triton::sim::HOTSTAB_IN_SOCKET;
        return -1;
      }
      if (jammed_) {
        if (lift <= seat.z() - handle_.z()) {
          spring(axis, true);  // stuck where it bound: it does not go deeper
          break;
        }
        // Pulled back up along its axis: it comes out of the binding with the gripper.
        jammed_ = false;
        state_ = triton::sim::HOTSTAB_FREE;
        handle_ = tip;
        break;
      }
      if (lift <= 0) {
        state_ = triton::sim::HOTSTAB_PLUGGED;
        handle_ = seat;
        spring(seat, true);
      } else if (lift >= cfg_.insert_depth_m()) {
        state_ = triton::sim::HOTSTAB_FREE;
        handle_ = tip;
      } else {
        state_ = triton::sim::HOTSTAB_IN_SOCKET;
        handle_ = Vec3(seat.x(), seat.y(), seat.z() - lift);
        spring(seat, false);
      }
      break;
    }
    case triton::sim::HOTSTAB_FREE:
      handle_ = tip;
      if (lift < cfg_.insert_depth_m() && lift > -0.01) {
        const double lateral = std::hypot(tip.x() - seat.x(), tip.y() - seat.y());
        if (lateral <= cfg_.plug_tolerance_m() && tilt <= cfg_.tilt_tolerance_rad()) {
          // The funnel captures it: guided onto the socket's axis.
          state_ = triton::sim::HOTSTAB_IN_SOCKET;
          handle_ = Vec3(seat.x(), seat.y(), seat.z() - std::max(lift, 0.0));
          spring(seat, false);
        } else if (lateral < cfg_.funnel_mouth_radius_m()) {
          // In the funnel's mouth but beyond its capture (or tilted): it binds half-way.
          if (lift <= cfg_.jam_lift_m()) {
            jam(Vec3(tip.x(), tip.y(), seat.z() - cfg_.jam_lift_m()));
            spring(handle_, true);
          }
        } else if (lift < cfg_.insert_depth_m() - 0.01) {
          // Misaligned: the stab tip rests on the shelf beside the socket.
          handle_.z() = std::min(handle_.z(), seat.z() - cfg_.insert_depth_m() + 0.01);
        }
      }
      break;
    default:
      break;
  }
  return 0.3;  // the handle stops the gripper jaws
}

}  // namespace triton::sim
