#include "triton/sim/as_built.hpp"

#include <cmath>
#include <random>
#include <sstream>

#include "triton/geometry.hpp"
#include "triton/sim/geometry.hpp"

namespace triton::sim {

namespace {

// SplitMix64 of the seed and a constant of this stream: independent of every other
// component's generator.
uint64_t mix(uint64_t seed) {
  uint64_t z = seed + 0x9e3779b97f4a7c15ULL * 0x5a17b1u;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

class Draw {
 public:
  explicit Draw(uint64_t seed) : rng_(mix(seed)) {}
  // Gaussian with sigma, truncated at 3 sigma.
  double normal(double sigma) {
    if (!(sigma > 0))
      return 0.0;
    std::normal_distribution<double> n(0.0, 1.0);
    double z = n(rng_);
    while (std::abs(z) > 3)
      z = n(rng_);
    return sigma * z;
  }
  double uniform(double lo, double hi) {
    if (!(hi > lo))
      return lo;
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  Vec3 vec(double sigma) {
    const double x = normal(sigma), y = normal(sigma), z = normal(sigma);
    return {x, y, z};
  }

 private:
  std::mt19937_64 rng_;
};

void set(triton::common::Vector3* out, const Vec3& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void add(triton::config::SimVec3* p, const Vec3& d) {
  p->set_x(p->x() + d.x());
  p->set_y(p->y() + d.y());
  p->set_z(p->z() + d.z());
}

// Intrinsics of one camera: focal length relative errors, principal point, k1.
void perturb_camera(CameraModel* cam, double fx_rel, double fy_rel, double cx_px, double cy_px,
                    double k1, CameraDeviation* rec) {
  cam->K(0, 0) *= 1 + fx_rel;
  cam->K(1, 1) *= 1 + fy_rel;
  cam->K(0, 2) += cx_px;
  cam->K(1, 2) += cy_px;
  cam->D[0] += k1;
  rec->set_fx_rel(fx_rel);
  rec->set_fy_rel(fy_rel);
  rec->set_cx_px(cx_px);
  rec->set_cy_px(cy_px);
  rec->set_k1(k1);
}

void perturb_mount(triton::config::SimPose* pose, const Vec3& dp, const Vec3& drpy,
                   CameraDeviation* rec) {
  pose->set_x(pose->x() + dp.x());
  pose->set_y(pose->y() + dp.y());
  pose->set_z(pose->z() + dp.z());
  pose->set_roll(pose->roll() + drpy.x());
  pose->set_pitch(pose->pitch() + drpy.y());
  pose->set_yaw(pose->yaw() + drpy.z());
  set(rec->mutable_mount_p_m(), dp);
  set(rec->mutable_mount_rpy_rad(), drpy);
}

// The share of the vertical thrust that holding W - B may take: the rest is for manoeuvres.
constexpr double kHoldDepthMargin = 0.8;

}  // namespace

DrawnWorld draw_world(const triton::config::SimConfig& cfg, const SimAssets& assets,
                      uint64_t seed) {
  DrawnWorld w{cfg, assets, {}};
  w.record.set_seed(seed);
  if (cfg.world() != triton::config::WORLD_AS_BUILT) {
    w.record.set_infeasible(infeasible_reason(cfg));
    return w;
  }
  w.record.set_as_built(true);
  const auto& tol = cfg.as_built();
  auto& c = w.cfg;
  Draw d(seed);

  // Front camera: intrinsics as a calibration residual, then its mounting.
  {
    const double fx = d.normal(tol.front_focal_sigma()), fy = d.normal(tol.front_focal_sigma());
    const double cx = d.normal(tol.front_principal_point_sigma_px()),
                 cy = d.normal(tol.front_principal_point_sigma_px());
    const double k1 = d.normal(tol.front_k1_sigma());
    perturb_camera(&w.assets.front, fx, fy, cx, cy, k1, w.record.mutable_front());
    const Vec3 dp = d.vec(tol.camera_position_sigma_m());
    const Vec3 dr = d.vec(tol.camera_rotation_sigma_rad());
    perturb_mount(c.mutable_front_camera()->mutable_pose_b(), dp, dr, w.record.mutable_front());
  }
  // Stereo pair: each camera's focal length, the baseline and the pair's relative rotation,
  // then the pair's mounting (the left camera's pose in B).
  {
    const double fl = d.normal(tol.stereo_focal_sigma()), fr = d.normal(tol.stereo_focal_sigma());
    perturb_camera(&w.assets.stereo.left, fl, fl, 0, 0, 0, w.record.mutable_stereo_left());
    perturb_camera(&w.assets.stereo.right, fr, fr, 0, 0, 0, w.record.mutable_stereo_right());
    const double b = d.normal(tol.stereo_baseline_sigma());
    const Vec3 rr = d.vec(tol.stereo_rotation_sigma_rad());
    Pose& T_l_r = w.assets.stereo.T_l_r;
    T_l_r.translation() *= 1 + b;
    T_l_r.linear() = T_l_r.linear() * triton::geometry::rot_zyx(rr.x(), rr.y(), rr.z());
    w.record.set_stereo_baseline_rel(b);
    set(w.record.mutable_stereo_rotation_rpy_rad(), rr);
    const Vec3 dp = d.vec(tol.camera_position_sigma_m());
    const Vec3 dr = d.vec(tol.camera_rotation_sigma_rad());
    perturb_mount(c.mutable_stereo_camera()->mutable_pose_b(), dp, dr,
                  w.record.mutable_stereo_left());
  }
  // The panel as built: objects on the shelf (socket and marker lie on it: x, y only), the
  // docking seat, the printed face.
  {
    const double s = tol.panel_object_sigma_m();
    const Vec3 valve = d.vec(s);
    add(c.mutable_valve()->mutable_position_p_m(), valve);
    set(w.record.mutable_valve_p_m(), valve);
    const Vec3 socket(d.normal(s), d.normal(s), 0);
    add(c.mutable_hotstab()->mutable_socket_p_m(), socket);
    set(w.record.mutable_socket_p_m(), socket);
    const Vec3 marker(d.normal(s), d.normal(s), 0);
    add(c.mutable_hotstab()->mutable_marker_p_m(), marker);
    set(w.record.mutable_marker_p_m(), marker);
    const Vec3 pad = d.vec(s);
    if (c.has_touch_pad()) {
      add(c.mutable_touch_pad()->mutable_top_p_m(), pad);
      set(w.record.mutable_touch_pad_p_m(), pad);
    }
    const Vec3 seat = d.vec(tol.funnel_sigma_m());
    auto* dp = c.mutable_docking()->mutable_docked_pose_p();
    dp->set_x(dp->x() + seat.x());
    dp->set_y(dp->y() + seat.y());
    dp->set_z(dp->z() + seat.z());
    set(w.record.mutable_funnels_p_m(), seat);
    const double scale = d.normal(tol.template_scale_sigma());
    c.mutable_panel()->set_face_width_m(c.panel().face_width_m() * (1 + scale));
    c.mutable_panel()->set_face_height_m(c.panel().face_height_m() * (1 + scale));
    w.record.set_template_scale(scale);
  }
  // The plant against the identified model.
  {
    auto* v = c.mutable_vehicle();
    const double m[4] = {1 + d.normal(tol.mass_sigma()), 1 + d.normal(tol.mass_sigma()),
                         1 + d.normal(tol.mass_sigma()), 1 + d.normal(tol.mass_sigma())};
    v->set_mu_kg(v->mu_kg() * m[0]);
    v->set_mv_kg(v->mv_kg() * m[1]);
    v->set_mw_kg(v->mw_kg() * m[2]);
    v->set_ir_kgm2(v->ir_kgm2() * m[3]);
    double mean = 0;
    for (double f : m) {
      w.record.add_mass_factor(f);
      mean += std::abs(f - 1) / 4;
    }
    w.record.set_mass_rel(mean);
    double k[8];
    for (double& f : k)
      f = 1 + d.normal(tol.damping_sigma());
    v->set_xu(v->xu() * k[0]);
    v->set_xuu(v->xuu() * k[1]);
    v->set_yv(v->yv() * k[2]);
    v->set_yvv(v->yvv() * k[3]);
    v->set_zw(v->zw() * k[4]);
    v->set_zww(v->zww() * k[5]);
    v->set_nr(v->nr() * k[6]);
    v->set_nrr(v->nrr() * k[7]);
    for (double f : k)
      w.record.add_damping_factor(f);
    const double wb = d.normal(tol.buoyancy_sigma_n());
    v->set_w_minus_b_n(v->w_minus_b_n() + wb);
    w.record.set_w_minus_b_n(wb);
  }
  // Each thruster: gain, dead band, reverse ratio.
  for (auto& t : *c.mutable_thruster()) {
    const double g = 1 + d.normal(tol.thruster_gain_sigma());
    const double db = d.uniform(0, tol.thruster_dead_band_max());
    const double rv = d.uniform(tol.thruster_reverse_ratio_min(), 1.0);
    t.set_max_thrust_n(t.max_thrust_n() * g);
    t.set_dead_band(db);
    t.set_reverse_ratio(t.reverse_ratio() * rv);
    auto* r = w.record.add_thruster();
    r->set_gain(g);
    r->set_dead_band(db);
    r->set_reverse_ratio(t.reverse_ratio());
  }
  // The V tool's spring travel (drawn last: the draws above stay those of every seed before).
  {
    const double t = d.normal(tol.tool_spring_travel_sigma_m());
    c.mutable_valve()->set_axial_travel_m(c.valve().axial_travel_m() + t);
    w.record.set_tool_spring_travel_m(t);
  }
  // The stab handle's spring travel (after the V tool's, for the same reason).
  {
    const double t = d.normal(tol.stab_spring_travel_sigma_m());
    c.mutable_hotstab()->set_axial_travel_m(c.hotstab().axial_travel_m() + t);
    w.record.set_stab_spring_travel_m(t);
  }
  // The sea-trial sensor error models.
  const auto& o = tol.sensors();
  c.mutable_dvl()->MergeFrom(o.dvl());
  c.mutable_ahrs()->MergeFrom(o.ahrs());
  c.mutable_depth()->MergeFrom(o.depth());
  c.mutable_usbl()->MergeFrom(o.usbl());
  c.mutable_front_camera()->MergeFrom(o.front_camera());
  c.mutable_stereo_camera()->MergeFrom(o.stereo_camera());
  c.mutable_water()->MergeFrom(o.water());
  w.record.set_infeasible(infeasible_reason(c));
  return w;
}

std::string infeasible_reason(const triton::config::SimConfig& cfg) {
  // The arm base when docked: B in P at the seat, the base in B.
  const Pose T_p_b = to_pose(cfg.docking().docked_pose_p());
  const Pose T_p_a = T_p_b * to_pose(cfg.arm().base_b());
  // The arm's longest reach from its base: every link stretched out.
  const auto& a = cfg.arm();
  const double reach = a.shoulder_offset_m() + a.upper_arm_m() + a.forearm_m() + a.tool_m();
  const Vec3 base = T_p_a.translation();
  auto check = [&](const char* what, const Vec3& p) -> std::string {
    const double r = (p - base).norm();
    if (r <= reach)
      return "";
    std::ostringstream s;
    s.precision(3);
    s << what << " out of the arm's reach: " << r << " m from the arm base, reach " << reach
      << " m";
    return s.str();
  };
  // The heave thrusters must hold the vehicle's weight minus buoyancy with a margin left to
  // manoeuvre (a team re-ballasts a vehicle that cannot).
  {
    const double wb = cfg.vehicle().w_minus_b_n();
    double capacity = 0;
    for (const auto& t : cfg.thruster()) {
      const Vec3 d = to_vec(t.direction_b()).normalized();
      // Force along +z (down) against buoyancy, -z against weight.
      const bool forward = (wb < 0) == (d.z() > 0);
      capacity += std::abs(d.z()) * t.max_thrust_n() * (forward ? 1.0 : t.reverse_ratio());
    }
    if (std::abs(wb) > kHoldDepthMargin * capacity) {
      std::ostringstream s;
      s.precision(3);
      s << "the thrusters cannot hold depth: W - B " << wb << " N, vertical thrust " << capacity
        << " N";
      return s.str();
    }
  }
  const double shelf = cfg.panel().shelf_z_m();
  for (const auto& [what, p] :
       {std::pair<const char*, Vec3>{"valve", to_vec(cfg.valve().position_p_m())},
        {"hot-stab socket", Vec3(cfg.hotstab().socket_p_m().x(), cfg.hotstab().socket_p_m().y(),
                                 shelf - cfg.hotstab().handle_height_m())}}) {
    const std::string why = check(what, p);
    if (!why.empty())
      return why;
  }
  if (cfg.has_touch_pad())
    return check("touch pad", to_vec(cfg.touch_pad().top_p_m()));
  return "";
}

}  // namespace triton::sim
