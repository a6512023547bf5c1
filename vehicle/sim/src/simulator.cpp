#include "triton/sim/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "triton/config.hpp"
#include "triton/sim/as_built.hpp"

namespace triton::sim {

namespace {
// Radii of the valve's and the stab's parts as drawn (build_scene) and as the arm meets them, m.
constexpr double kValveShaftRadiusM = 0.012, kValveBarRadiusM = 0.01;
constexpr double kStabBodyRadiusM = 0.02, kStabBarRadiusM = 0.012, kStabBarHalfM = 0.04;

// Distance between segments [p0, p1] and [q0, q1] (closest points, clamped to both).
double segment_distance_m(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a < 1e-18 && e < 1e-18) {
    return r.norm();
  }
  if (a < 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e < 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), den = a * e - b * b;
      s = den > 1e-18 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + d1 * s) - (q0 + d2 * t)).norm();
}

// Independent, reproducible streams per component (SplitMix64 of seed + index).
uint64_t sub_seed(uint64_t seed, uint64_t k) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (k + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

const triton::config::SimConfig& checked(const triton::config::SimConfig& cfg) {
  try {
    triton::config::validate(cfg, "SimConfig");
  } catch (const triton::config::ConfigError& e) {
    throw std::invalid_argument(e.what());
  }
  if (!(cfg.battery().empty_v() < cfg.battery().full_v()))
    throw std::invalid_argument("SimConfig.battery.empty_v " +
                                std::to_string(cfg.battery().empty_v()) + " must be below full_v " +
                                std::to_string(cfg.battery().full_v()));
  return cfg;
}

Primitive quad(const Vec3& c, const Vec3& up, const Vec3& right, double hw, double hh,
               std::shared_ptr<const Texture> tex, int group) {
  Primitive p;
  p.kind = Primitive::kQuad;
  p.p_w = {c + up * hh - right * hw, c + up * hh + right * hw, c - up * hh + right * hw,
           c - up * hh - right * hw};
  p.tex = std::move(tex);
  p.two_sided = false;
  p.group = group;
  return p;
}

Primitive disc(const Vec3& c, const Vec3& a, const Vec3& b, double r, const cv::Scalar& col,
               int group) {
  Primitive p;
  p.kind = Primitive::kPolygon;
  for (int i = 0; i < 16; ++i) {
    const double t = 2 * M_PI * i / 16;
    p.p_w.push_back(c + r * (std::cos(t) * a + std::sin(t) * b));
  }
  p.bgr = col;
  p.group = group;
  return p;
}

Primitive cyl(const Vec3& a, const Vec3& b, double r, const cv::Scalar& col, int group) {
  Primitive p;
  p.kind = Primitive::kCylinder;
  p.p_w = {a, b};
  p.radius_m = r;
  p.bgr = col;
  p.group = group;
  return p;
}

void box_faces(const Pose& T, const Vec3& lo, const Vec3& hi, const cv::Scalar& col, int group,
               std::vector<Primitive>* out) {
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      Primitive p;
      p.kind = Primitive::kPolygon;
      p.group = group;
      // Shade faces a little differently so edges read in the image.
      p.bgr = col * (0.75 + 0.1 * axis + 0.05 * side);
      for (int k = 0; k < 4; ++k) {
        Vec3 v;
        v[axis] = side ? hi[axis] : lo[axis];
        v[a1] = (k == 1 || k == 2) ? hi[a1] : lo[a1];
        v[a2] = (k >= 2) ? hi[a2] : lo[a2];
        p.p_w.push_back(T * v);
      }
      out->push_back(std::move(p));
    }
  }
}
}  // namespace

RenderStyle render_style(const triton::config::SimConfig& c, const triton::config::SimCamera& cam,
                         const Pose& T_b_c, const std::string& name) {
  RenderStyle s;
  s.attenuation_per_m = c.water().attenuation_per_m();
  const auto& b = c.water().backscatter_bgr();
  s.backscatter_bgr = cv::Scalar(b.x(), b.y(), b.z());
  s.glare_amplitude = c.water().glare_amplitude();
  s.glare_frequency_hz = c.water().glare_frequency_hz();
  s.glare_depth_scale_m = c.water().glare_depth_scale_m();
  s.noise_sigma_dn = cam.noise_sigma_dn();
  s.blur_sigma_px = cam.blur_sigma_px();
  s.drop_probability = cam.drop_probability();
  s.drop_burst_mean_frames = cam.drop_burst_mean_frames();
  s.auto_exposure = cam.auto_exposure();
  s.ae_target_dn = cam.ae_target_dn();
  s.ae_time_constant_s = cam.ae_time_constant_s();
  s.ae_min_gain = cam.ae_min_gain();
  s.ae_max_gain = cam.ae_max_gain();
  s.gain_step_rate_hz = cam.gain_step_rate_hz();
  s.gain_step_sigma = cam.gain_step_sigma();
  s.gain_flicker_sigma = cam.gain_flicker_sigma();
  const Pose T_c_b = T_b_c.inverse();
  for (int i = 0; i < cam.lamp_size(); ++i) {
    const auto& l = cam.lamp(i);
    const Vec3 dir_b = to_vec(l.direction_b());
    if (!(dir_b.norm() > 1e-9)) {
      throw std::invalid_argument(name + ".lamp[" + std::to_string(i) +
                                  "].direction_b: must not be zero");
    }
    Lamp lamp;
    lamp.p_c_m = T_c_b * to_vec(l.position_b_m());
    lamp.dir_c = T_c_b.linear() * dir_b.normalized();
    lamp.half_angle_rad = l.half_angle_rad();
    lamp.intensity_1m = l.intensity_1m();
    s.lamps.push_back(lamp);
  }
  s.lamp_ambient = cam.lamp_ambient();
  s.vignetting = cam.vignetting();
  s.snow_density_per_m3 = c.water().snow_density_per_m3();
  s.snow_diameter_m = c.water().snow_diameter_m();
  s.snow_brightness_dn = c.water().snow_brightness_dn();
  s.snow_max_range_m = c.water().snow_max_range_m();
  s.exposure_time_s = cam.exposure_time_s();
  return s;
}

DrawnWorld trial_world(const triton::config::SimConfig& cfg, const SimAssets& assets,
                       uint64_t seed) {
  return draw_world(checked(cfg), assets, sub_seed(seed, 100));
}

Simulator::Simulator(const triton::config::SimConfig& cfg, const SimAssets& assets, uint64_t seed)
    : Simulator(trial_world(cfg, assets, seed), seed) {}

Simulator::Simulator(const DrawnWorld& world, uint64_t seed)
    : Simulator(world.cfg, world.assets, seed, world.record) {}

Simulator::Simulator(const triton::config::SimConfig& cfg, const SimAssets& assets, uint64_t seed,
                     const AsBuiltWorld& as_built)
    : cfg_(checked(cfg)),
      as_built_(as_built),
      rng_(sub_seed(seed, 0)),
      h_s_(1.0 / cfg.physics_rate_hz()),
      T_w_p_(to_pose(cfg.panel().pose_w())),
      thr_(cfg.thruster()),
      water_(cfg.current(), cfg.jet(), T_w_p_, sub_seed(seed, 1)),
      body_(cfg.vehicle()),
      dvl_(cfg.dvl(), sub_seed(seed, 2)),
      ahrs_(cfg.ahrs(), sub_seed(seed, 3)),
      depth_(cfg.depth(), sub_seed(seed, 4)),
      usbl_(cfg.usbl(), sub_seed(seed, 5)),
      usbl_delay_(cfg.usbl().min_delay_s(), cfg.usbl().max_delay_s(), sub_seed(seed, 6)),
      arm_(cfg.arm(), sub_seed(seed, 7)),
      panel_(cfg.panel(), cfg.docking()),
      valve_(cfg.valve()),
      stab_(cfg.hotstab(), cfg.panel().shelf_z_m()),
      arm_sched_(cfg.arm().state_rate_hz()),
      front_sched_(cfg.front_camera().rate_hz()),
      stereo_sched_(cfg.stereo_camera().rate_hz()),
      power_sched_(cfg.battery().rate_hz()),
      stereo_(assets.stereo),
      T_b_front_(to_pose(cfg.front_camera().pose_b())),
      T_b_left_(to_pose(cfg.stereo_camera().pose_b())),
      faults_({cfg.fault().begin(), cfg.fault().end()}) {
  if (assets.panel_template.empty()) {
    throw std::invalid_argument("assets.panel_template: empty image");
  }
  Pose start = to_pose(cfg.initial_pose_w());
  if (cfg.initial_position_sigma_m() > 0) {
    std::normal_distribution<double> n(0.0, cfg.initial_position_sigma_m());
    start.translation() += Vec3(n(rng_), n(rng_), 0);
  }
  body_.state().p_w = start.translation();
  body_.state().q_w_b = Eigen::Quaterniond(start.linear());
  T_w_b_start_ = start;
  as_built_.set_seed(seed);
  *as_built_.mutable_sensors() = sensor_deviations();
  const auto& v = cfg.vehicle();
  const double L = 0.5 * v.hull_length_m(), W = 0.5 * v.hull_width_m(), H = 0.5 * v.hull_height_m();
  for (int i = 0; i < 8; ++i) {
    hull_b_.emplace_back(i & 1 ? L : -L, i & 2 ? W : -W, i & 4 ? H : -H);
  }
  for (double y : {-W, 0.0, W}) {
    for (double z : {-H, 0.0, H}) {
      if (y != 0 || z != 0 || true) {
        hull_b_.emplace_back(L, y, z);
      }
    }
  }
  hull_b_.emplace_back(0, 0, H);
  for (const auto& p : cfg.docking().probe_b_m()) {
    hull_b_.push_back(to_vec(p));
  }
  front_ = std::make_unique<Renderer>(
      assets.front, render_style(cfg, cfg.front_camera(), T_b_front_, "front_camera"),
      sub_seed(seed, 8));
  left_ = std::make_unique<Renderer>(
      assets.stereo.left, render_style(cfg, cfg.stereo_camera(), T_b_left_, "stereo_camera"),
      sub_seed(seed, 9));
  right_ = std::make_unique<Renderer>(
      assets.stereo.right,
      render_style(cfg, cfg.stereo_camera(), T_b_left_ * assets.stereo.T_l_r, "stereo_camera"),
      sub_seed(seed, 10));
  right_->share_snow_of(left_.get());  // one water volume seen by both cameras of the pair
  face_tex_ = Texture::make(assets.panel_template);
  marker_tex_ = Texture::make(make_marker(static_cast<int>(cfg.hotstab().marker_id()), 256));
  grip_marker_tex_ =
      Texture::make(make_marker(static_cast<int>(cfg.arm().gripper_marker_id()), 256));
  env_.seabed_depth_m = cfg.seabed_depth_m();
  env_.tank_length_m = cfg.tank_length_m();
  env_.tank_width_m = cfg.tank_width_m();
  env_.seabed = Texture::make(make_seabed_texture(cfg.seabed_texture(), 512, 77));
}

bool Simulator::set_thrusters(const triton::hw::ThrusterSetpoints& sp) {
  return thr_.set(std::vector<double>(sp.setpoint().begin(), sp.setpoint().end()));
}

void Simulator::set_arm_velocity(const triton::hw::ArmJointVelocityCommand& cmd) {
  arm_.command(cmd, t_s_);
}

void Simulator::set_gripper(const triton::hw::GripperCommand& cmd) {
  arm_.gripper(cmd);
}

Pose Simulator::T_w_e() const {
  const auto& g = arm_.true_geometry();
  return body_.state().pose() * g.T_b_a * g.fk(arm_.q());
}

Pose Simulator::T_w_front() const {
  return body_.state().pose() * T_b_front_;
}
Pose Simulator::T_w_stereo_left() const {
  return body_.state().pose() * T_b_left_;
}

void Simulator::physics(double h) {
  water_.step(h, t_s_);
  thr_.step(h);
  const Vec6 tau = thr_.wrench_b();
  last_surge_force_n_ = tau[0];
  BodyState& s = body_.state();
  if (docked_) {
    if (tau[0] < -cfg_.docking().release_threshold_n()) {
      docked_ = false;
    }
    const Pose T = T_w_p_ * seat_;
    s.p_w = T.translation();
    s.q_w_b = Eigen::Quaterniond(T.linear());
    s.v_b.setZero();
    s.w_b.setZero();
  } else {
    const Mat3 R = s.q_w_b.toRotationMatrix();
    const double l = 0.3 * cfg_.vehicle().hull_length_m();
    const Vec3 water = (water_.at(s.p_w) + water_.at(s.p_w + R * Vec3(l, 0, 0)) +
                        water_.at(s.p_w - R * Vec3(l, 0, 0))) /
                       3.0;
    body_.step(h, tau, water);
    contacts();
  }
  // Arm, valve and hot stab.
  const Pose T_p_w = T_w_p_.inverse();
  const ArmGeometry& g = arm_.true_geometry();
  const Pose T_p_a = T_p_w * body_.state().pose() * g.T_b_a;
  const Valve::ToolContact vc = valve_.contact(T_p_a * g.fk(arm_.q()));
  const bool engaged = vc.engaged;
  const double wrist_cmd = arm_.commanded(3);
  std::array<bool, kArmJoints> blocked{false, false, false, false};
  blocked[3] = engaged && std::abs(wrist_cmd) > 0 && valve_.blocks(wrist_cmd > 0 ? 1.0 : -1.0);
  // The jaws on the touch pad or the shelf top (the touch-off): they stop any motion that would
  // take a jaw end deeper into them (the commanded joints stall, their currents rise as at a
  // limit). The pad is a post from its top down to the shelf.
  auto jaw_depth = [&](const JointVec& q) {  // deepest jaw end below a top, m
    double depth = -1e9;
    for (const Vec3& p_a : arm_.jaw_ends_a(q)) {
      const Vec3 p = T_p_a * p_a;
      double d = 0;
      Vec3 n;
      std::string what;
      if (panel_.penetration(p, &d, &n, &what) && what == "shelf") {
        depth = std::max(depth, p.z() - cfg_.panel().shelf_z_m());
      }
      if (cfg_.has_touch_pad()) {
        const Vec3 top = to_vec(cfg_.touch_pad().top_p_m());
        if (std::hypot(p.x() - top.x(), p.y() - top.y()) <= cfg_.touch_pad().radius_m() &&
            p.z() < cfg_.panel().shelf_z_m()) {
          depth = std::max(depth, p.z() - top.z());
        }
      }
    }
    return depth;
  };
  // Rigid stops, each a depth (> 0: in): the jaw ends, the V tool pressed past its spring's
  // travel onto the handle, the held stab pushed past its handle spring's travel, and the arm
  // links and gripper body in the panel. A step that would take one of them deeper is not
  // taken by the commanded joints, which stall as at a limit; motion out of it is free.
  Vec3 arm_hit_p = Vec3::Zero();
  // Far from the panel no link can touch it: every point of the arm is within its reach of
  // the base, and the valve's and the stab's capsules lie within kPartsAboveM of the panel
  // (radius included: they stand ~0.1 m above the shelf, radii under 5 cm), so the links'
  // depth is at most r + reach + kPartsAboveM - the base's distance. Below
  // -clearance that bound decides every test below as the full check would (and costs
  // nothing: the check samples each link every centimetre against the panel).
  constexpr double kPartsAboveM = 0.3;
  const auto& ac = cfg_.arm_contact();
  const double arm_bound_m = std::max(ac.link_radius_m(), ac.gripper_radius_m()) + g.a1 + g.l2 +
                             g.l3 + g.lt + kPartsAboveM -
                             panel_.signed_distance_m(T_p_a.translation());
  const bool arm_far = arm_bound_m < -ac.clearance_m() - 0.01;
  auto depths = [&](const JointVec& q, Vec3* hit_p) -> std::array<double, 4> {
    const Pose T_p_e = T_p_a * g.fk(q);
    return {jaw_depth(q), valve_.contact(T_p_e).beyond_m, stab_.beyond_m(T_p_e),
            arm_far ? arm_bound_m : arm_depth_m(T_p_a, q, hit_p)};
  };
  const auto now = depths(arm_.q(), &arm_hit_p);
  const auto next = depths(arm_.predict(h, blocked), nullptr);
  bool stop = false;
  for (std::size_t k = 0; k < now.size(); ++k) {
    stop = stop || (next[k] > 0 && next[k] > now[k]);
  }
  const bool touching = next[0] > 0 && next[0] > now[0];
  if (stop) {
    for (int j = 0; j < kArmJoints; ++j) {
      blocked[static_cast<std::size_t>(j)] =
          blocked[static_cast<std::size_t>(j)] || std::abs(arm_.commanded(j)) > 0;
    }
  }
  const bool in_contact = touching || now[0] > -1e-4;
  if (in_contact && !tool_in_contact_) {
    triton::sim::Contact c;
    c.set_stamp_s(t_s_);
    c.set_what("tool");
    fill(Vec3(T_w_p_ * (T_p_a * g.fk(arm_.q()).translation())), c.mutable_p_w_m());
    contacts_.push_back(c);
  }
  tool_in_contact_ = in_contact;
  // In contact, or stopped at the surface by the step that would have gone in.
  const bool arm_hit =
      now[3] > -cfg_.arm_contact().clearance_m() || (next[3] > 0 && next[3] > now[3]);
  if (arm_hit && !arm_in_contact_) {
    ++arm_collisions_;
    triton::sim::Contact c;
    c.set_stamp_s(t_s_);
    c.set_what("arm");
    fill(Vec3(T_w_p_ * arm_hit_p), c.mutable_p_w_m());
    contacts_.push_back(c);
  }
  arm_in_contact_ = arm_hit;
  // Contact forces on the tool (the V tool's and the stab handle's compliance) load the joints
  // through the arm's Jacobian (tau = J^T F, tip position in A); turning the handle loads the
  // wrist with its running torque.
  const Vec3 force_p = (engaged ? vc.force_p_n : Vec3::Zero()) + stab_.force_p_n();
  tool_force_n_ = force_p.norm();
  JointVec load{};
  if (tool_force_n_ > 0) {
    const Vec3 f_a = T_p_a.linear().transpose() * force_p;
    const Vec3 tip = g.fk(arm_.q()).translation();
    for (std::size_t k = 0; k < kArmJoints; ++k) {
      JointVec dq = arm_.q();
      dq[k] += 1e-6;
      load[k] = ((g.fk(dq).translation() - tip) / 1e-6).dot(f_a);
    }
  }
  if (engaged && std::abs(wrist_cmd) > 0 && !blocked[3]) {
    load[3] += cfg_.valve().running_torque_nm();
  }
  arm_.set_load(load);
  const double q4 = arm_.q()[3];
  arm_.step(h, blocked, grip_stop_);
  if (engaged) {
    valve_.turn(arm_.q()[3] - q4);
  }
  // Lost while still at the bar's height (moved off sideways or turned across it): a slip.
  const Valve::ToolContact after = valve_.contact(T_p_a * g.fk(arm_.q()));
  if (valve_engaged_ && !after.engaged && after.at_bar) {
    ++valve_slips_;
    triton::sim::Contact c;
    c.set_stamp_s(t_s_);
    c.set_what("valve slip");
    fill(Vec3(T_w_p_ * valve_.cross_p()), c.mutable_p_w_m());
    contacts_.push_back(c);
  }
  valve_engaged_ = after.engaged;
  const int jams_before = stab_.jams();
  grip_stop_ = stab_.update(T_p_w * T_w_e(), arm_.gripper_opening(), arm_.gripper_closing());
  if (stab_.jams() > jams_before) {
    triton::sim::Contact c;
    c.set_stamp_s(t_s_);
    c.set_what("jam");
    fill(Vec3(T_w_p_ * stab_.handle_p()), c.mutable_p_w_m());
    contacts_.push_back(c);
  }
  t_s_ += h;
  ++steps_;
}

double Simulator::arm_depth_m(const Pose& T_p_a, const JointVec& q, Vec3* hit_p) const {
  const auto& ac = cfg_.arm_contact();
  const ArmGeometry& g = arm_.true_geometry();
  const auto pts = g.points(q);
  const Vec3 x_e = g.fk(q).linear().col(0);
  struct Capsule {
    Vec3 a, b;
    double r;
  };
  // The links joint to joint; the gripper body from the wrist, its rounded end reaching
  // gripper_body_m along x_E (the jaws beyond it are the tool).
  const double rg = ac.gripper_radius_m();
  const Capsule arm[4] = {
      {T_p_a * pts[0], T_p_a * pts[1], ac.link_radius_m()},
      {T_p_a * pts[1], T_p_a * pts[2], ac.link_radius_m()},
      {T_p_a * pts[2], T_p_a * pts[3], ac.link_radius_m()},
      {T_p_a * pts[3], T_p_a * (pts[3] + x_e * std::max(0.0, ac.gripper_body_m() - rg)), rg}};
  // The valve's shaft, crossbar and stem; the stab's body and T handle unless it is in the
  // gripper (then it moves with the hand and its contacts are the socket's).
  std::vector<Capsule> parts;
  const Vec3 cross = valve_.cross_p();
  parts.push_back(
      {cross, Vec3(cross.x(), cross.y(), cfg_.panel().shelf_z_m()), kValveShaftRadiusM});
  for (const auto& e : valve_.ends_p()) {
    parts.push_back({cross, e, kValveBarRadiusM});
  }
  if (!stab_.grasped() && stab_.state() != triton::sim::HOTSTAB_DROPPED) {
    const Vec3 hp = stab_.handle_p();
    parts.push_back({hp, hp + Vec3(0, 0, cfg_.hotstab().handle_height_m()), kStabBodyRadiusM});
    parts.push_back(
        {hp - Vec3(kStabBarHalfM, 0, 0), hp + Vec3(kStabBarHalfM, 0, 0), kStabBarRadiusM});
  }
  double deepest = -1e9;
  for (const Capsule& c : arm) {
    // Against the structure and the shelf: sampled along the axis every centimetre.
    const double len = (c.b - c.a).norm();
    const int n = 1 + static_cast<int>(std::ceil(len / 0.01));
    for (int i = 0; i <= n; ++i) {
      const Vec3 p = c.a + (c.b - c.a) * (static_cast<double>(i) / n);
      const double d = c.r - panel_.signed_distance_m(p);
      if (d > deepest) {
        deepest = d;
        if (hit_p != nullptr) {
          *hit_p = p;
        }
      }
    }
    for (const Capsule& o : parts) {
      const double d = c.r + o.r - segment_distance_m(c.a, c.b, o.a, o.b);
      if (d > deepest) {
        deepest = d;
        if (hit_p != nullptr) {
          *hit_p = 0.5 * (o.a + o.b);
        }
      }
    }
  }
  return deepest;
}

void Simulator::contacts() {
  BodyState& s = body_.state();
  const Pose T_p_w = T_w_p_.inverse();
  const Pose T_p_b = T_p_w * s.pose();
  const auto cap = panel_.capture(T_p_b);
  const Mat3 R_w_p = T_w_p_.linear();
  const auto& dk = cfg_.docking();
  auto add_contact = [&](const char* what, const Vec3& p_w) {
    triton::sim::Contact c;
    c.set_stamp_s(t_s_);
    c.set_what(what);
    fill(p_w, c.mutable_p_w_m());
    contacts_.push_back(c);
  };
  if (cap.in_capture) {
    // Funnel walls guide the probes toward the seat as they go in.
    const double axial = cap.mean_err_p.x();
    const double allowed =
        std::max(0.004, dk.capture_radius_m() * std::clamp(axial / dk.capture_depth_m(), 0.0, 1.0));
    Vec3 shift_p = Vec3::Zero();
    if (cap.lateral_m > allowed) {
      const double k = 1.0 - allowed / cap.lateral_m;
      shift_p.y() = -cap.mean_err_p.y() * k;
      shift_p.z() = -cap.mean_err_p.z() * k;
    }
    Vec3 v_p = R_w_p.transpose() * (s.q_w_b * s.v_b);
    if (axial < 0) {
      shift_p.x() = -axial;  // the seat stops the probes
      if (v_p.x() < 0) {
        v_p.x() = 0;
      }
    }
    s.p_w += R_w_p * shift_p;
    s.v_b = s.q_w_b.conjugate() * (R_w_p * v_p);
    if (axial < 0.01 && cap.lateral_m < 0.02 && last_surge_force_n_ > dk.push_threshold_n()) {
      std::normal_distribution<double> n(0.0, dk.seat_sigma_m());
      std::normal_distribution<double> ny(0.0, dk.seat_sigma_yaw_rad());
      Pose off = Pose::Identity();
      off.translation() = Vec3(n(rng_), n(rng_), n(rng_));
      off.linear() = Eigen::AngleAxisd(ny(rng_), Vec3::UnitZ()).toRotationMatrix();
      seat_ = panel_.T_p_b_dock() * off;
      docked_ = true;
      ++docking_count_;
      add_contact("docked", s.p_w);
    }
    in_contact_ = false;
    return;
  }
  bool hit = false;
  for (const auto& pb : hull_b_) {
    const Vec3 pp = T_p_b * pb;
    double depth = 0;
    Vec3 n_p;
    std::string what;
    if (panel_.penetration(pp, &depth, &n_p, &what)) {
      const Vec3 n_w = R_w_p * n_p;
      s.p_w += n_w * depth;
      Vec3 v_w = s.q_w_b * s.v_b;
      if (v_w.dot(n_w) < 0) {
        v_w -= v_w.dot(n_w) * n_w;
      }
      s.v_b = s.q_w_b.conjugate() * v_w;
      if (!hit && !in_contact_) {
        ++collisions_;
        add_contact(what == "shelf" ? "shelf" : "structure", T_w_p_ * pp);
      }
      hit = true;
    }
  }
  in_contact_ = hit;
  // Seabed, tank walls and the surface.
  const Mat3 R = s.q_w_b.toRotationMatrix();
  double below = 0;
  for (const auto& pb : hull_b_) {
    below = std::max(below, (s.p_w + R * pb).z() - cfg_.seabed_depth_m());
  }
  if (below > 0) {
    s.p_w.z() -= below;
    Vec3 v_w = s.q_w_b * s.v_b;
    v_w.z() = std::min(v_w.z(), 0.0);
    s.v_b = s.q_w_b.conjugate() * v_w;
    if (!on_seabed_) {
      add_contact("seabed", s.p_w);
    }
  }
  on_seabed_ = below > 0;
  if (s.p_w.z() < 0) {
    s.p_w.z() = 0;
    Vec3 v_w = s.q_w_b * s.v_b;
    v_w.z() = std::max(v_w.z(), 0.0);
    s.v_b = s.q_w_b.conjugate() * v_w;
  }
  bool wall = false;
  for (int k = 0; k < 2; ++k) {
    const double half = 0.5 * (k == 0 ? cfg_.tank_length_m() : cfg_.tank_width_m());
    if (half <= 0) {
      continue;
    }
    const double r = 0.5 * cfg_.vehicle().hull_length_m();
    if (std::abs(s.p_w[k]) > half - r) {
      s.p_w[k] = std::copysign(half - r, s.p_w[k]);
      Vec3 v_w = s.q_w_b * s.v_b;
      if (v_w[k] * s.p_w[k] > 0) {
        v_w[k] = 0;
      }
      s.v_b = s.q_w_b.conjugate() * v_w;
      wall = true;
    }
  }
  if (wall && !at_wall_) {
    add_contact("wall", s.p_w);
  }
  at_wall_ = wall;
}

double Simulator::state_of_charge() const {
  const auto& b = cfg_.battery();
  return std::clamp(b.initial_state_of_charge() - energy_used_j_ / (b.capacity_wh() * 3600.0), 0.0,
                    1.0);
}

SensorOutputs Simulator::step(double dt_s) {
  SensorOutputs out;
  if (!(dt_s > 0) || !std::isfinite(dt_s)) {
    return out;
  }
  const double end = t_s_ + dt_s;
  while (t_s_ < end - 1e-12) {
    const double h = std::min(h_s_, end - t_s_);
    physics(h);
    const BodyState& s = body_.state();
    if (auto m = dvl_.sample(t_s_, s, cfg_.seabed_depth_m(), T_w_p_, panel_)) {
      out.dvl.push_back(std::move(*m));
    }
    if (auto m = ahrs_.sample(t_s_, s, T_w_p_, panel_)) {
      out.ahrs.push_back(std::move(*m));
    }
    if (auto m = depth_.sample(t_s_, s)) {
      out.depth.push_back(std::move(*m));
    }
    for (auto& f : usbl_.sample(t_s_, s.p_w, T_w_p_.translation())) {
      usbl_delay_.push(f);
      out.usbl_surface.push_back(std::move(f));
    }
    for (auto& f : usbl_delay_.pop_due(t_s_)) {
      out.usbl_delivered.push_back(std::move(f));
    }
    if (arm_sched_.due(t_s_)) {
      out.arm_state.push_back(arm_.joint_state(t_s_));
      out.arm_currents.push_back(arm_.currents(t_s_));
    }
    // The pack: hotel load and each thruster's power (~|u|^1.5 of its set-point).
    const auto& bat = cfg_.battery();
    power_w_ = bat.hotel_w();
    for (double u : thr_.setpoints())
      power_w_ += bat.thruster_max_w() * std::pow(std::min(std::abs(u), 1.0), 1.5);
    energy_used_j_ += power_w_ * h;
    if (power_sched_.due(t_s_)) {
      const double soc = state_of_charge();
      const double ocv = bat.empty_v() + (bat.full_v() - bat.empty_v()) * soc;
      const double current = power_w_ / ocv;
      triton::hw::BatteryStatus b;
      b.mutable_header()->set_stamp_s(t_s_);
      b.mutable_header()->set_frame_id("battery");
      b.set_voltage_v(ocv - current * bat.internal_ohm());
      b.set_current_a(current);
      b.set_state_of_charge(soc);
      out.battery.push_back(std::move(b));
      triton::hw::LeakStatus l;
      l.mutable_header()->set_stamp_s(t_s_);
      l.mutable_header()->set_frame_id("leak");
      l.set_water_detected(leaking());
      if (leaking())
        l.add_wet_housings("main");
      out.leak.push_back(std::move(l));
    }
    const bool front_due = front_sched_.due(t_s_);
    const bool stereo_due = stereo_sched_.due(t_s_);
    // A dropped frame is not rendered; header.seq counts exposed frames, so it leaves a gap.
    if (cameras_on_ && front_due && cfg_.front_camera().enabled()) {
      if (front_->drop_frame()) {
        ++seq_front_;
      } else {
        out.images.push_back(to_msg(render_front(), triton::common::CAMERA_FRONT, &seq_front_));
      }
    }
    if (cameras_on_ && stereo_due && cfg_.stereo_camera().enabled()) {
      // The pair comes in one transfer (Bumblebee2): both images are lost together.
      if (left_->drop_frame()) {
        ++seq_left_;
        ++seq_right_;
      } else {
        auto lr = render_stereo();
        out.images.push_back(to_msg(lr.first, triton::common::CAMERA_STEREO_LEFT, &seq_left_));
        out.images.push_back(to_msg(lr.second, triton::common::CAMERA_STEREO_RIGHT, &seq_right_));
      }
    }
  }
  out.fault_events = faults_.apply(&out, t_s_);
  return out;
}

void Simulator::build_scene(bool stereo) {
  scene_.clear();
  const Pose& T = T_w_p_;
  const Mat3 R = T.linear();
  const auto& pc = cfg_.panel();
  const double hw = 0.5 * pc.structure_width_m();
  const cv::Scalar steel(40, 165, 205);  // yellow painted steel, BGR
  box_faces(T, Vec3(-pc.structure_depth_m(), -hw, pc.structure_top_m()),
            Vec3(0, hw, pc.structure_bottom_m()), steel, 0, &scene_);
  // Docking face: seen from +x_P, image up = -z_P, image right = -y_P.
  const Vec3 ex = R.col(0), ey = R.col(1), ez = R.col(2);
  scene_.push_back(quad(T * Vec3(0.001, 0, 0), -ez, -ey, 0.5 * pc.face_width_m(),
                        0.5 * pc.face_height_m(), face_tex_, 1));
  for (const auto& f : panel_.funnels_p()) {
    const Vec3 c = T * Vec3(0.002, f.y(), f.z());
    scene_.push_back(disc(c, ey, ez, cfg_.docking().capture_radius_m(), cv::Scalar(30, 30, 30), 2));
    scene_.push_back(disc(T * Vec3(0.003, f.y(), f.z()), ey, ez,
                          0.3 * cfg_.docking().capture_radius_m(), cv::Scalar(5, 5, 5), 3));
  }
  box_faces(T, Vec3(0, -hw, pc.shelf_z_m()), Vec3(pc.shelf_length_m(), hw, pc.structure_bottom_m()),
            cv::Scalar(120, 120, 115), 4, &scene_);
  const double top = pc.shelf_z_m() - 0.001;
  const auto& hs = cfg_.hotstab();
  // Marker on the shelf: seen from above, image up = -x_P, right = -y_P; side incl. white border.
  const Vec3 mc = to_vec(hs.marker_p_m());
  scene_.push_back(quad(T * Vec3(mc.x(), mc.y(), top), -ex, -ey, hs.marker_size_m() * 4.0 / 6.0,
                        hs.marker_size_m() * 4.0 / 6.0, marker_tex_, 5));
  const Vec3 sock = stab_.socket_top_p();
  scene_.push_back(
      disc(T * Vec3(sock.x(), sock.y(), top), ex, ey, 0.05, cv::Scalar(50, 50, 50), 5));
  scene_.push_back(
      disc(T * Vec3(sock.x(), sock.y(), top - 0.0005), ex, ey, 0.03, cv::Scalar(15, 15, 15), 6));
  // Valve: shaft, T bars, red markers at the three ends.
  const Vec3 cross = valve_.cross_p();
  const cv::Scalar dark(45, 45, 45), red(30, 30, 210);
  scene_.push_back(
      cyl(T * cross, T * Vec3(cross.x(), cross.y(), pc.shelf_z_m()), kValveShaftRadiusM, dark, 7));
  for (const auto& e : valve_.ends_p()) {
    scene_.push_back(cyl(T * cross, T * e, kValveBarRadiusM, dark, 7));
    scene_.push_back(
        disc(T * (e - Vec3(0, 0, 0.011)), ex, ey, cfg_.valve().marker_radius_m(), red, 8));
  }
  // Touch pad: a grey post.
  if (cfg_.has_touch_pad()) {
    const Vec3 pad = to_vec(cfg_.touch_pad().top_p_m());
    scene_.push_back(cyl(T * pad, T * Vec3(pad.x(), pad.y(), pc.shelf_z_m()),
                         cfg_.touch_pad().radius_m(), cv::Scalar(95, 95, 95), 7));
    scene_.push_back(
        disc(T * pad, ex, ey, cfg_.touch_pad().radius_m(), cv::Scalar(110, 110, 110), 8));
  }
  // Hot stab: body and T handle.
  const Vec3 hp = stab_.handle_p();
  const cv::Scalar orange(20, 120, 230);
  scene_.push_back(
      cyl(T * hp, T * (hp + Vec3(0, 0, hs.handle_height_m())), kStabBodyRadiusM, orange, 7));
  scene_.push_back(cyl(T * (hp + Vec3(-kStabBarHalfM, 0, 0)), T * (hp + Vec3(kStabBarHalfM, 0, 0)),
                       kStabBarRadiusM, dark, 8));
  if (!stereo) {
    return;
  }
  // The arm (occludes what is below it): links, gripper, gripper marker.
  const auto& g = arm_.true_geometry();
  const Pose T_w_a = body_.state().pose() * g.T_b_a;
  const auto pts = g.points(arm_.q());
  const Pose T_w_e = T_w_a * g.fk(arm_.q());
  const cv::Scalar arm_col(60, 60, 60);
  for (int i = 0; i < 3; ++i) {
    scene_.push_back(cyl(T_w_a * pts[static_cast<std::size_t>(i)],
                         T_w_a * pts[static_cast<std::size_t>(i + 1)], 0.04, arm_col, 9));
  }
  const Vec3 wrist = T_w_a * pts[3];
  const Mat3 Re = T_w_e.linear();
  const Vec3 xe = Re.col(0), ye = Re.col(1), ze = Re.col(2);
  scene_.push_back(cyl(wrist, wrist + xe * 0.6 * g.lt, 0.045, cv::Scalar(80, 80, 80), 10));
  const double open = arm_.jaw_offset_m();
  for (double sgn : {-1.0, 1.0}) {
    scene_.push_back(cyl(wrist + xe * 0.5 * g.lt + ye * sgn * open,
                         T_w_e.translation() + ye * sgn * open, 0.008, cv::Scalar(150, 150, 150),
                         10));
  }
  const double ms = cfg_.arm().gripper_marker_size_m() * 4.0 / 6.0;
  scene_.push_back(
      quad(wrist + xe * 0.3 * g.lt - ze * 0.046, -xe, -ye, ms, ms, grip_marker_tex_, 11));
}

CameraMotion Simulator::motion_of(const Pose& T_b_c) const {
  // Velocity over ground of the camera's centre and the angular rate, in C; the water at it.
  const BodyState& s = body_.state();
  const Mat3 R_c_b = T_b_c.linear().transpose();
  CameraMotion m;
  m.v_c_mps = R_c_b * (s.v_b + s.w_b.cross(T_b_c.translation()));
  m.w_c_radps = R_c_b * s.w_b;
  m.water_w_mps = water_.at(s.pose() * T_b_c.translation());
  return m;
}

cv::Mat Simulator::render_front() {
  build_scene(false);
  return front_->render(scene_, env_, T_w_front(), t_s_, motion_of(T_b_front_));
}

std::pair<cv::Mat, cv::Mat> Simulator::render_stereo() {
  build_scene(true);
  const Pose L = T_w_stereo_left();
  cv::Mat l = left_->render(scene_, env_, L, t_s_, motion_of(T_b_left_));
  cv::Mat r =
      right_->render(scene_, env_, L * stereo_.T_l_r, t_s_, motion_of(T_b_left_ * stereo_.T_l_r));
  return {l, r};
}

triton::hw::CameraImage Simulator::to_msg(const cv::Mat& img, triton::common::CameraId id,
                                          uint64_t* seq) {
  triton::hw::CameraImage m;
  m.mutable_header()->set_stamp_s(t_s_);
  m.mutable_header()->set_seq((*seq)++);
  m.mutable_header()->set_source("triton-sim");
  m.mutable_header()->set_frame_id(id == triton::common::CAMERA_FRONT         ? "C_front"
                                   : id == triton::common::CAMERA_STEREO_LEFT ? "C_left"
                                                                              : "C_right");
  m.set_camera_id(id);
  m.set_encoding(triton::hw::ENCODING_BGR8);
  m.set_width_px(static_cast<uint32_t>(img.cols));
  m.set_height_px(static_cast<uint32_t>(img.rows));
  m.set_step_bytes(static_cast<uint32_t>(img.step[0]));
  m.set_data(reinterpret_cast<const char*>(img.data), img.total() * img.elemSize());
  return m;
}

triton::hw::SimClock Simulator::clock(double rate) const {
  triton::hw::SimClock c;
  c.set_sim_time_s(t_s_);
  c.set_rate(rate);
  c.set_step(steps_);
  return c;
}

triton::sim::SensorDeviations Simulator::sensor_deviations() const {
  triton::sim::SensorDeviations d;
  d.set_ahrs_mount_roll_rad(ahrs_.mount_rpy_rad().x());
  d.set_ahrs_mount_pitch_rad(ahrs_.mount_rpy_rad().y());
  d.set_ahrs_mount_yaw_rad(ahrs_.mount_rpy_rad().z());
  d.set_ahrs_yaw_bias_rad(ahrs_.yaw_bias_rad());
  d.set_ahrs_magnetic_amplitude_rad(ahrs_.magnetic_amplitude_rad());
  d.set_ahrs_magnetic_r0_m(ahrs_.magnetic_amplitude_rad() != 0 ? cfg_.ahrs().magnetic_r0_m() : 0);
  d.set_dvl_scale_factor_error(dvl_.scale_factor_error());
  d.set_dvl_misalignment_yaw_rad(dvl_.misalignment_yaw_rad());
  fill(dvl_.bias(), d.mutable_dvl_bias_b_mps());
  d.set_depth_bias_m(depth_.bias_m());
  d.set_usbl_head_yaw_bias_rad(usbl_.head_yaw_bias_rad());
  fill(usbl_.head_offset_w_m(), d.mutable_usbl_head_offset_w_m());
  d.set_usbl_true_sound_speed_mps(usbl_.true_sound_speed_mps());
  d.set_usbl_assumed_sound_speed_mps(cfg_.usbl().sound_speed_mps());
  d.set_usbl_range_scale(usbl_.range_scale());
  return d;
}

triton::sim::GroundTruth Simulator::truth() {
  triton::sim::GroundTruth g;
  g.mutable_header()->set_stamp_s(t_s_);
  g.mutable_header()->set_seq(seq_truth_++);
  g.mutable_header()->set_source("triton-sim");
  g.mutable_header()->set_frame_id("W");
  *g.mutable_as_built() = as_built_;
  const BodyState& s = body_.state();
  fill(s.pose(), g.mutable_t_w_b());
  fill(s.v_b, g.mutable_v_b_mps());
  fill(s.w_b, g.mutable_omega_b_radps());
  fill(T_w_p_, g.mutable_t_w_p());
  fill(water_.at(s.p_w), g.mutable_current_w_mps());
  for (double f : thr_.force_n()) {
    g.add_thrust_n(f);
  }
  g.set_docked(docked_);
  fill(seat_, g.mutable_t_p_b_seat());
  const auto off = arm_.encoder_offset();
  for (std::size_t k = 0; k < kArmJoints; ++k) {
    g.add_arm_q_rad(arm_.q()[k]);
    g.add_arm_encoder_offset_rad(off[k]);
  }
  fill(T_w_e(), g.mutable_t_w_e());
  g.set_gripper_opening(arm_.gripper_opening());
  g.set_valve_angle_rad(valve_.angle_rad());
  g.set_valve_engaged(valve_engaged_);
  g.set_hotstab_state(stab_.state());
  g.set_hotstab_grasped(stab_.grasped());
  fill(Vec3(T_w_p_ * stab_.handle_p()), g.mutable_hotstab_p_w_m());
  g.set_collisions(collisions_);
  for (auto& c : contacts_) {
    *g.add_recent_contacts() = c;
  }
  contacts_.clear();
  g.set_step(steps_);
  g.set_docking_count(docking_count_);
  g.set_tool_in_contact(tool_in_contact_);
  g.set_arm_collisions(arm_collisions_);
  g.set_valve_slips(valve_slips_);
  g.set_hotstab_jams(static_cast<uint32_t>(stab_.jams()));
  g.set_tool_force_n(tool_force_n_);
  return g;
}

}  // namespace triton::sim
