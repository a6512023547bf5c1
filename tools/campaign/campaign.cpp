#include "campaign.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <stdexcept>

#include "heading_run.hpp"
#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/dynamics.hpp"
#include "triton/calibration/hand_eye.hpp"
#include "triton/calibration/heading.hpp"
#include "triton/calibration/mounting.hpp"
#include "triton/config.hpp"
#include "triton/control/allocation.hpp"
#include "triton/geometry.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton/phase.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/calibration_views.hpp"
#include "triton/sim/geometry.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::campaign {

namespace {

// A number as a short text ("50", "2.5").
std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// The whole of text as a finite number, or nothing.
std::optional<double> parse_number(const std::string& text) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used != text.size() || !std::isfinite(v))
      return std::nullopt;
    return v;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

// The pipeline's actuator outputs to the simulator: thrusters, arm joint velocities when
// filled, the gripper when it changes.
void apply_outputs(triton::sim::Simulator& sim, const autonomy::Outputs& out) {
  sim.set_thrusters(out.thrusters);
  if (out.arm_qdot.qdot_radps_size() > 0)
    sim.set_arm_velocity(out.arm_qdot);
  if (out.gripper)
    sim.set_gripper(*out.gripper);
}

// The simulator's sensor data as the pipeline's inputs (the USBL fixes as delivered to the
// vehicle), appended to *in.
void append_inputs(const triton::sim::SensorOutputs& so, autonomy::Inputs* in) {
  auto append = [](auto* to, const auto& from) { to->insert(to->end(), from.begin(), from.end()); };
  append(&in->ahrs, so.ahrs);
  append(&in->dvl, so.dvl);
  append(&in->depth, so.depth);
  append(&in->usbl, so.usbl_delivered);
  append(&in->images, so.images);
  append(&in->arm_state, so.arm_state);
  append(&in->arm_currents, so.arm_currents);
  append(&in->leak, so.leak);
  append(&in->battery, so.battery);
}

// The campaign shell's side of the vehicle's loop: it times each Autonomy::update on the
// wall clock (the autonomy core keeps no clock) and steps the simulator as the latency mode
// says, lock-step for kNone.
class VehicleLoop {
 public:
  VehicleLoop(const LatencySpec& latency, double dt_s) : latency_(latency), dt_s_(dt_s) {
    stats_.latency = latency.name();
  }

  autonomy::Outputs update(autonomy::Autonomy& a, const autonomy::Inputs& in, double t_s) {
    const auto t0 = std::chrono::steady_clock::now();
    autonomy::Outputs o = a.update(in, t_s);
    const double compute_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    compute_ms_.push_back(compute_s * 1e3);
    latency_s_ = latency_.latency_s(compute_s);
    return o;
  }

  // The exchange after the last update: its outputs to the simulator, and the inputs of the
  // next update.
  autonomy::Inputs step(triton::sim::Simulator& sim, const autonomy::Outputs& o) {
    if (latency_.mode == LatencySpec::Mode::kNone)
      return step_sim(sim, o, dt_s_);
    DelayedExchange ex = step_sim_delayed(sim, o, dt_s_, latency_s_);
    stats_.latency_max_ms = std::max(stats_.latency_max_ms, latency_s_ * 1e3);
    if (ex.periods > 1)
      ++stats_.overruns;
    stats_.frames_skipped += static_cast<std::uint32_t>(ex.frames_skipped);
    return std::move(ex.inputs);
  }

  TimingStats stats() const {
    TimingStats s = stats_;
    compute_percentiles(compute_ms_, &s);
    return s;
  }

 private:
  LatencySpec latency_;
  double dt_s_;
  double latency_s_ = 0;  // charged to the last update
  std::vector<double> compute_ms_;
  TimingStats stats_;
};

}  // namespace

double LatencySpec::latency_s(double compute_s) const {
  switch (mode) {
    case Mode::kMeasured:
      return compute_s * scale;
    case Mode::kFixed:
      return fixed_s;
    case Mode::kNone:
      break;
  }
  return 0.0;
}

std::string LatencySpec::name() const {
  switch (mode) {
    case Mode::kMeasured:
      return scale == 1 ? "measured" : "measured x" + short_number(scale);
    case Mode::kFixed:
      return "fixed " + short_number(fixed_s * 1e3) + " ms";
    case Mode::kNone:
      break;
  }
  return "none";
}

LatencySpec parse_latency(const std::string& value, const std::string& scale_text) {
  LatencySpec l;
  const auto parsed_scale = parse_number(scale_text);
  if (!parsed_scale || !(*parsed_scale > 0))
    throw std::invalid_argument("--latency-scale: '" + scale_text + "' is not a factor > 0");
  const double scale = *parsed_scale;
  if (value == "none") {
    l.mode = LatencySpec::Mode::kNone;
  } else if (value == "measured") {
    l.mode = LatencySpec::Mode::kMeasured;
    l.scale = scale;
  } else {
    const auto ms = parse_number(value);
    if (!ms || *ms < 0)
      throw std::invalid_argument("--latency: '" + value +
                                  "' is neither none, measured nor a latency in ms (>= 0)");
    l.mode = LatencySpec::Mode::kFixed;
    l.fixed_s = *ms * 1e-3;
  }
  if (scale != 1 && l.mode != LatencySpec::Mode::kMeasured)
    throw std::invalid_argument("--latency-scale " + scale_text +
                                ": scales the measured compute time only, not --latency " + value);
  return l;
}

void compute_percentiles(std::vector<double> compute_ms, TimingStats* stats) {
  stats->updates = static_cast<std::uint32_t>(compute_ms.size());
  if (compute_ms.empty()) {
    stats->compute_p50_ms = stats->compute_p99_ms = stats->compute_max_ms = 0;
    return;
  }
  std::sort(compute_ms.begin(), compute_ms.end());
  const auto rank = [&](double p) {
    const auto n = static_cast<double>(compute_ms.size());
    const auto k = static_cast<std::size_t>(std::max(1.0, std::ceil(p * n)));
    return compute_ms[std::min(k, compute_ms.size()) - 1];
  };
  stats->compute_p50_ms = rank(0.50);
  stats->compute_p99_ms = rank(0.99);
  stats->compute_max_ms = compute_ms.back();
}

cmd::Command make_command(const std::string& id, std::uint32_t seq, double t_s) {
  cmd::Command c;
  c.set_command_id(id);
  c.set_sequence(seq);
  c.set_issuer("campaign");
  c.set_issued_s(t_s);
  return c;
}

triton::config::SimConfig load_trial_scenario(const std::string& root, const std::string& scenario,
                                              triton::config::SimWorld world) {
  auto scfg = triton::sim::load_scenario(root + "/config/scenarios/" + scenario + ".pbtxt");
  scfg.set_world(world);
  return scfg;
}

autonomy::AutonomyConfig vehicle_config(const std::string& root, const triton::sim::Simulator& sim,
                                        std::uint64_t seed) {
  autonomy::AutonomyConfig acfg = autonomy::load_config(root);
  const auto& ops = sim.config().operators();
  if (ops.start() == triton::config::SimOperators::USBL_START) {
    acfg.nav.set_init_mode(triton::config::NavConfig::INIT_USBL);
    return acfg;
  }
  // The operators put the vehicle at a start they measured (paper: the tank); the panel
  // comes from the first detection. In the exact world they measured it exactly.
  Eigen::Vector3d p = sim.T_w_b_start().translation();
  if (sim.as_built().as_built()) {
    std::mt19937_64 rng(seed * 7919u + 3u);
    std::normal_distribution<double> n(0.0, ops.start_sigma_m());
    p += Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  acfg.nav.set_init_mode(triton::config::NavConfig::INIT_TANK);
  acfg.nav.set_init_x_m(p.x());
  acfg.nav.set_init_y_m(p.y());
  acfg.nav.set_init_z_m(p.z());
  return acfg;
}

std::vector<cmd::Command> operator_commands(const triton::sim::Simulator& sim, std::uint64_t seed,
                                            std::uint32_t* seq) {
  std::vector<cmd::Command> out;
  const auto& ops = sim.config().operators();
  if (ops.panel_heading_prior()) {
    // The operator's heading prior for the panel, from the deployment.
    const double yaw_w_p = triton::geometry::rpy_zyx(sim.T_w_p().linear())(2);
    std::mt19937_64 rng(seed * 104729u + 7u);
    std::normal_distribution<double> n01(0.0, 1.0);
    cmd::Command c = make_command("prior", ++*seq, 0.0);
    c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(
        triton::geometry::wrap_pi(yaw_w_p + ops.panel_heading_error_sigma_rad() * n01(rng)));
    c.mutable_set_panel_heading_prior()->set_sigma_rad(ops.panel_heading_declared_sigma_rad());
    out.push_back(c);
  }
  return out;
}

std::vector<cmd::Command> mission_start(const triton::sim::Simulator& sim, std::uint64_t seed,
                                        std::uint32_t* seq) {
  std::vector<cmd::Command> out = operator_commands(sim, seed, seq);
  cmd::Command c = make_command("start", ++*seq, 0.0);
  c.mutable_start();
  out.push_back(c);
  return out;
}

autonomy::Inputs step_sim(triton::sim::Simulator& sim, const autonomy::Outputs& out, double dt_s) {
  apply_outputs(sim, out);
  autonomy::Inputs in;
  append_inputs(sim.step(dt_s), &in);
  return in;
}

DelayedExchange step_sim_delayed(triton::sim::Simulator& sim, const autonomy::Outputs& out,
                                 double dt_s, double latency_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s))
    throw std::invalid_argument("step_sim_delayed: exchange period " + short_number(dt_s) +
                                " s is not > 0");
  if (!(latency_s >= 0) || !std::isfinite(latency_s))
    throw std::invalid_argument("step_sim_delayed: latency " + short_number(latency_s) +
                                " s is not >= 0");
  DelayedExchange ex;
  // The vehicle is busy until latency_s; its next update is at the first tick after that
  // (a latency of exactly k periods lands on the k-th tick).
  constexpr double kTickEpsilon = 1e-9;
  ex.periods = std::max(1, static_cast<int>(std::ceil(latency_s / dt_s - kTickEpsilon)));
  const double span_s = ex.periods * dt_s;
  autonomy::Inputs& in = ex.inputs;
  if (latency_s > 0)  // the world keeps moving on the outputs the simulator holds
    append_inputs(sim.step(latency_s), &in);
  apply_outputs(sim, out);
  if (span_s - latency_s > kTickEpsilon)
    append_inputs(sim.step(span_s - latency_s), &in);
  if (ex.periods > 1) {
    // Of the frames queued while the vehicle was busy, the newest of each camera.
    std::map<int, std::size_t> newest;
    for (std::size_t i = 0; i < in.images.size(); ++i)
      newest[in.images[i].camera_id()] = i;
    std::vector<triton::hw::CameraImage> kept;
    for (std::size_t i = 0; i < in.images.size(); ++i)
      if (newest[in.images[i].camera_id()] == i)
        kept.push_back(std::move(in.images[i]));
    ex.frames_skipped = static_cast<int>(in.images.size() - kept.size());
    in.images = std::move(kept);
  }
  return ex;
}

bool true_target(const std::string& name, const triton::sim::Simulator& sim,
                 const autonomy::ManipulationConfig& mc, Eigen::Vector3d* p) {
  const Eigen::Vector3d up(0, 0, -1);  // -z_P
  const Eigen::Vector3d cross = sim.valve().cross_p();
  const Eigen::Vector3d seat = sim.hotstab().socket_top_p();
  const auto& a = mc.arm;
  const Eigen::Vector3d push = seat - mc.plug_push_m * up;
  if (name == "valve_pre" || name == "valve_post")
    *p = cross + a.valve_approach_height_m() * up;
  else if (name == "valve_manipulation")
    *p = cross;
  else if (name == "connector_pre" || name == "connector_touch_pre")
    *p = seat + a.connector_approach_height_m() * up;
  else if (name == "connector_manipulation" || name == "connector_touch")
    *p = seat;
  else if (name == "connector_unplug")
    *p = seat + a.unplug_lift_m() * up;
  else if (name == "connector_plug_pre")
    *p = push + a.unplug_lift_m() * up;
  else if (name == "connector_plug")
    *p = push;
  else if (name == "connector_post")
    *p = push + a.connector_approach_height_m() * up;
  else
    return false;
  return true;
}

void HullContacts::update(triton::sim::Simulator& sim) {
  auto at = [&](const std::string& what) {
    char t[32];
    std::snprintf(t, sizeof t, " at %.1f s", sim.time_s());
    seen_.push_back(what + t);
  };
  const auto truth = sim.truth();
  for (const auto& c : truth.recent_contacts())
    if (c.what() == "panel" || c.what() == "structure" || c.what() == "shelf" ||
        c.what() == "seabed" || c.what() == "wall")
      at(c.what());
  const bool surface = sim.body().p_w.z() <= 0.0;
  if (surface && !at_surface_)
    at("surface");
  at_surface_ = surface;
}

std::string HullContacts::refusal() const {
  if (seen_.empty())
    return "";
  std::string list;
  for (std::size_t i = 0; i < seen_.size() && i < 4; ++i)
    list += (i ? ", " : "") + seen_[i];
  if (seen_.size() > 4)
    list += ", ...";
  return "the hull touched the tank " + std::to_string(seen_.size()) + " times (" + list + ")";
}

triton::config::SimConfig calibration_tank(const std::string& root,
                                           const triton::config::SimConfig& trial) {
  auto tank = triton::sim::load_scenario(root + "/config/scenarios/tank.pbtxt");
  *tank.mutable_vehicle() = trial.vehicle();
  *tank.mutable_thruster() = trial.thruster();
  *tank.mutable_dvl() = trial.dvl();
  *tank.mutable_ahrs() = trial.ahrs();
  *tank.mutable_depth() = trial.depth();
  // The trial's sensors keep their drawn errors; the tank itself is as drawn.
  tank.set_world(triton::config::WORLD_NOMINAL);
  tank.clear_as_built();
  return tank;
}

DynamicsRun fly_dynamics_run(const std::string& root, const triton::config::SimConfig& scfg,
                             std::uint64_t seed, const triton::config::ControlConfig& control) {
  using triton::config::load;
  const auto drawn = triton::sim::trial_world(scfg, triton::sim::load_assets(scfg, root), seed);
  auto tank = calibration_tank(root, drawn.cfg);
  // Mid-tank, 7.5 m from the panel and 7 m from the back wall: open loop, the vehicle's true
  // drag and reverse thrust are not the drawing's, and it drifts metres along the steps.
  tank.mutable_initial_pose_w()->set_x(-1.0);
  DynamicsRun run;
  run.world = tank;
  triton::sim::Simulator sim(tank, triton::sim::load_assets(tank, root), seed);
  sim.set_cameras_enabled(false);
  const auto program_cfg =
      load<triton::config::DynamicsRunConfig>(root + "/config/calibration/dynamics_run.pbtxt");
  triton::calibration::ManoeuvreProgram program(program_cfg, control);
  triton::calibration::ManoeuvreInputs in;
  const double dt = 0.1, limit = program.duration_s() + 60.0;
  while (sim.time_s() < limit) {
    const auto out = program.update(in, sim.time_s());
    if (out.done)
      break;
    sim.set_thrusters(out.thrusters);
    run.thrusters.push_back(out.thrusters);
    const auto so = sim.step(dt);
    const double z = sim.body().p_w.z();
    run.min_depth_m = run.thrusters.size() == 1 ? z : std::min(run.min_depth_m, z);
    run.max_depth_m = run.thrusters.size() == 1 ? z : std::max(run.max_depth_m, z);
    in.dvl = so.dvl;
    in.ahrs = so.ahrs;
    in.depth = so.depth;
    run.dvl.insert(run.dvl.end(), so.dvl.begin(), so.dvl.end());
    run.ahrs.insert(run.ahrs.end(), so.ahrs.begin(), so.ahrs.end());
    run.depth.insert(run.depth.end(), so.depth.begin(), so.depth.end());
    // The hull against the panel, the tank's walls, floor or surface: the motion was not free.
    run.contacts.update(sim);
  }
  run.duration_s = sim.time_s();
  return run;
}

triton::calibration::DynamicsRecording recording_of(const DynamicsRun& run) {
  triton::calibration::DynamicsRecording rec;
  for (const auto& m : run.dvl)
    rec.add(m);
  for (const auto& m : run.ahrs)
    rec.add(m);
  for (const auto& m : run.thrusters)
    rec.add(m);
  return rec;
}

triton::config::DynamicsCalibration dynamics_truth(const triton::config::SimConfig& world,
                                                   const triton::config::ControlConfig& control) {
  const triton::control::ThrusterAllocator alloc(triton::control::thrusters_from_config(control));
  if (static_cast<int>(alloc.size()) != world.thruster_size())
    throw std::invalid_argument("dynamics_truth: the world has " +
                                std::to_string(world.thruster_size()) + " thrusters, control " +
                                std::to_string(alloc.size()));
  const Eigen::MatrixXd& B = alloc.matrix();
  const auto n_thr = alloc.size();
  std::vector<double> ratio(n_thr), reverse(n_thr);
  for (std::size_t i = 0; i < n_thr; ++i) {
    ratio[i] =
        world.thruster(static_cast<int>(i)).max_thrust_n() / alloc.thrusters()[i].max_thrust_n;
    reverse[i] = world.thruster(static_cast<int>(i)).reverse_ratio();
  }
  // Thrusters that act alike on the four axes cannot be told apart by the motion: their mean.
  auto tied_mean = [&](std::vector<double> x) {
    std::vector<double> out(n_thr);
    for (std::size_t i = 0; i < n_thr; ++i) {
      double sum = 0;
      int n = 0;
      for (std::size_t j = 0; j < n_thr; ++j)
        if ((B.col(static_cast<Eigen::Index>(i)) - B.col(static_cast<Eigen::Index>(j))).norm() <
            1e-6)
          sum += x[j], ++n;
      out[i] = sum / n;
    }
    return out;
  };
  ratio = tied_mean(ratio);
  reverse = tied_mean(reverse);
  // Each axis's scale: the mean true/drawn forward thrust of the thrusters that drive it.
  std::array<double, 4> g{};
  for (int a = 0; a < 4; ++a) {
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < alloc.size(); ++i)
      if (std::abs(B(a, static_cast<Eigen::Index>(i))) > 1e-9)
        sum += ratio[i], ++n;
    g[static_cast<std::size_t>(a)] = n ? sum / n : 1.0;
  }
  const auto& v = world.vehicle();
  triton::config::DynamicsCalibration d;
  auto* m = d.mutable_model();
  m->set_mu_kg(v.mu_kg() / g[0]);
  m->set_xu(v.xu() / g[0]);
  m->set_xuu(v.xuu() / g[0]);
  m->set_mv_kg(v.mv_kg() / g[1]);
  m->set_yv(v.yv() / g[1]);
  m->set_yvv(v.yvv() / g[1]);
  m->set_mw_kg(v.mw_kg() / g[2]);
  m->set_zw(v.zw() / g[2]);
  m->set_zww(v.zww() / g[2]);
  m->set_w_minus_b_n(v.w_minus_b_n() / g[2]);
  m->set_ir_kgm2(v.ir_kgm2() / g[3]);
  m->set_nr(v.nr() / g[3]);
  m->set_nrr(v.nrr() / g[3]);
  for (std::size_t i = 0; i < alloc.size(); ++i) {
    // The group's scale: every axis the thruster drives has the same one.
    double gi = 1.0;
    for (int a = 0; a < 4; ++a)
      if (std::abs(B(a, static_cast<Eigen::Index>(i))) > 1e-9)
        gi = g[static_cast<std::size_t>(a)];
    auto* t = d.add_thruster();
    t->set_name(alloc.thrusters()[i].name);
    t->set_max_thrust_n(alloc.thrusters()[i].max_thrust_n * ratio[i] / gi);
    t->set_reverse_ratio(reverse[i]);
  }
  d.set_calibration_date("1970-01-01");
  d.set_calibration_source("the simulator's drawn world (truth)");
  return d;
}

void score_dynamics(const triton::config::DynamicsCalibration& d,
                    const triton::config::DynamicsCalibration& truth, CalibrationDay* day) {
  const auto& a = d.model();
  const auto& b = truth.model();
  auto rel = [](double x, double y) { return std::abs(x / y - 1); };
  day->dynamics = true;
  day->dyn_mass_rel = std::max({rel(a.mu_kg(), b.mu_kg()), rel(a.mv_kg(), b.mv_kg()),
                                rel(a.mw_kg(), b.mw_kg()), rel(a.ir_kgm2(), b.ir_kgm2())});
  day->dyn_damping_rel = std::max(
      {rel(a.xu(), b.xu()), rel(a.xuu(), b.xuu()), rel(a.yv(), b.yv()), rel(a.yvv(), b.yvv()),
       rel(a.zw(), b.zw()), rel(a.zww(), b.zww()), rel(a.nr(), b.nr()), rel(a.nrr(), b.nrr())});
  day->dyn_buoyancy_rel = rel(a.w_minus_b_n(), b.w_minus_b_n());
  for (int i = 0; i < d.thruster_size() && i < truth.thruster_size(); ++i) {
    day->dyn_thrust_rel = std::max(
        day->dyn_thrust_rel, rel(d.thruster(i).max_thrust_n(), truth.thruster(i).max_thrust_n()));
    if (d.thruster(i).reverse_fitted())
      day->dyn_reverse_rel = std::max(day->dyn_reverse_rel, rel(d.thruster(i).reverse_ratio(),
                                                                truth.thruster(i).reverse_ratio()));
  }
  for (const auto& f : d.fit())
    day->dyn_fit_ratio = std::max(day->dyn_fit_ratio, f.fit_ratio());
}

CalibrationDay calibrate_vehicle(const std::string& root, const triton::config::SimConfig& scfg,
                                 std::uint64_t seed, bool stereo, autonomy::AutonomyConfig* acfg,
                                 bool dynamics, bool heading) {
  namespace cal = triton::calibration;
  using triton::config::load;
  CalibrationDay day;
  const auto world = triton::sim::trial_world(scfg, triton::sim::load_assets(scfg, root), seed);
  const std::string c = root + "/config/";
  // The dynamics run: the vehicle sees its own sensors only; the truth is for the report.
  if (dynamics) {
    const DynamicsRun run = fly_dynamics_run(root, scfg, seed, acfg->control);
    // A refused run or fit leaves the drawing's model, as triton-calibrate leaves the old file.
    if (!run.contacts.empty()) {
      day.dynamics_refused = run.contacts.refusal();
    } else {
      try {
        const auto d = cal::DynamicsIdentifier(load<triton::config::DynamicsIdentificationConfig>(
                                                   c + "calibration/dynamics.pbtxt"),
                                               acfg->control)
                           .identify(recording_of(run));
        score_dynamics(d, dynamics_truth(run.world, acfg->control), &day);
        autonomy::apply_dynamics(d, &acfg->control);
      } catch (const cal::CalibrationError& e) {
        day.dynamics_refused = e.what();
      }
    }
  }
  // The vehicle's side sees the images only; the truth below is for the report.
  {
    const auto board = load<triton::config::CalibrationBoard>(c + "calibration/front_board.pbtxt");
    const auto views =
        load<triton::config::CalibrationViewsConfig>(c + "sim/calibration_views_front.pbtxt");
    // The day is held in the calibration tank's water, with the world's own cameras.
    const auto place = triton::sim::calibration_world(world, views.water_scenario(), root);
    const auto shots = triton::sim::render_front_board_views(place, board, views, seed);
    const auto front_cfg =
        load<triton::config::CameraCalibrationConfig>(c + "calibration/front.pbtxt");
    const auto jig = load<triton::config::CalibrationJig>(c + "calibration/front_mount_jig.pbtxt");
    cal::IntrinsicsCalibrator ic(front_cfg, board);
    for (size_t i = 0; i < shots.size(); ++i)
      ic.add(std::to_string(i), shots[i].image);
    cal::IntrinsicsResult r;
    try {
      r = ic.calibrate();
    } catch (const cal::CalibrationError& e) {
      day.failure = std::string("front camera: ") + e.what();
      return day;
    }
    acfg->front_camera.k = r.k;
    acfg->front_camera.dist = cal::distortion_row(r.dist);
    acfg->front_camera.width_px = r.image_size.width;
    acfg->front_camera.height_px = r.image_size.height;
    // The mounting jig, with the intrinsics just made.
    cal::MountingCalibrator mc(front_cfg, board, jig, r.k, acfg->front_camera.dist);
    const auto jig_shots = triton::sim::render_jig_views(place, board, jig, seed);
    for (size_t i = 0; i < jig_shots.size(); ++i)
      mc.add(std::to_string(i), jig_shots[i].image);
    cal::MountingResult m;
    try {
      m = mc.calibrate();
    } catch (const cal::CalibrationError& e) {
      day.failure = std::string("front camera mount: ") + e.what();
      return day;
    }
    triton::config::FrontCameraMount fm;
    *fm.mutable_mount() = m.mount;
    fm.set_position_sigma_m(m.position_sigma_m);
    fm.set_rotation_sigma_rad(m.rotation_sigma_rad);
    autonomy::apply_camera_mount(fm, &acfg->nav);
    const triton::sim::Pose T_true = triton::sim::to_pose(world.cfg.front_camera().pose_b());
    day.mount_rotation_deg =
        Eigen::AngleAxisd(m.T_b_c.linear() * T_true.linear().transpose()).angle() * 180 / M_PI;
    day.mount_position_m = (m.T_b_c.translation() - T_true.translation()).norm();
    const cv::Matx33d& K = world.assets.front.K;
    day.front_fx_rel = r.k(0, 0) / K(0, 0) - 1;
    day.front_fy_rel = r.k(1, 1) / K(1, 1) - 1;
    day.front_cx_px = r.k(0, 2) - K(0, 2);
    day.front_cy_px = r.k(1, 2) - K(1, 2);
    day.front_rms_px = r.rms_px;
    day.front_views = r.views_used;
    // The heading run before the tank's panel, the detector with the camera just calibrated.
    if (heading) {
      const auto hcfg =
          load<triton::config::HeadingCalibrationConfig>(c + "calibration/heading.pbtxt");
      const HeadingRun run =
          fly_heading_run(root, scfg, seed, acfg->control, *acfg, hcfg.heading_max_range_m());
      if (!run.contacts.empty()) {
        day.heading_refused = run.contacts.refusal();
      } else {
        try {
          const auto est = cal::HeadingCalibrator(hcfg, acfg->nav.camera(), m.rotation_sigma_rad)
                               .estimate(heading_recording_of(run));
          const auto& a = est.calibration.alignment();
          constexpr double kDeg = 180.0 / M_PI;
          day.heading = true;
          day.dvl_yaw_err_deg = (a.dvl_yaw_rad() - run.dvl_yaw_rad) * kDeg;
          day.ahrs_offset_err_deg = (a.ahrs_heading_offset_rad() - run.ahrs_offset_rad) * kDeg;
          day.ahrs_lumped_err_deg = (a.ahrs_heading_offset_rad() - run.ahrs_lumped_rad()) * kDeg;
          day.dvl_yaw_sigma_deg = est.calibration.dvl_yaw_sigma_rad() * kDeg;
          day.ahrs_offset_sigma_deg = est.calibration.ahrs_heading_offset_sigma_rad() * kDeg;
          autonomy::apply_sensor_alignment(est.calibration, &acfg->nav);
        } catch (const cal::CalibrationError& e) {
          day.heading_refused = e.what();
        }
      }
    }
  }
  if (!stereo)
    return day;
  const auto board = load<triton::config::CalibrationBoard>(c + "calibration/stereo_board.pbtxt");
  const auto views =
      load<triton::config::CalibrationViewsConfig>(c + "sim/calibration_views_stereo.pbtxt");
  const auto shots = triton::sim::render_stereo_board_views(
      triton::sim::calibration_world(world, views.water_scenario(), root), board, views, seed);
  cal::StereoCalibrator sc(
      load<triton::config::StereoCalibrationConfig>(c + "calibration/stereo.pbtxt"), board);
  for (size_t i = 0; i < shots.size(); ++i)
    sc.add(std::to_string(i), shots[i].image, shots[i].right);
  cal::StereoResult r;
  try {
    r = sc.calibrate();
  } catch (const cal::CalibrationError& e) {
    day.failure = std::string("stereo pair: ") + e.what();
    return day;
  }
  auto& st = acfg->manipulation.stereo;
  st.left.k = r.left.k;
  st.left.dist = cal::distortion_row(r.left.dist);
  st.right.k = r.right.k;
  st.right.dist = cal::distortion_row(r.right.dist);
  st.r = r.r_r_l;
  st.t_m = r.t_r_l_m;
  const triton::sim::Pose T_r_l = world.assets.stereo.T_l_r.inverse();
  day.stereo_baseline_rel = cv::norm(r.t_r_l_m) / T_r_l.translation().norm() - 1;
  Eigen::Matrix3d R;
  cv::cv2eigen(r.r_r_l, R);
  day.stereo_rotation_deg = Eigen::AngleAxisd(R * T_r_l.linear().transpose()).angle() * 180 / M_PI;
  day.stereo_rms_px = r.rms_px;
  day.stereo_pairs = r.pairs_used;
  return day;
}

HandEyeRun fly_hand_eye_run(const std::string& root, const std::string& scenario,
                            triton::config::SimWorld world, std::uint64_t seed, int jpeg_quality,
                            const autonomy::ManipulationConfig* manipulation) {
  namespace topics = triton::msg::topics;
  HandEyeRun run;
  const auto scfg = load_trial_scenario(root, scenario, world);
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), seed);
  if (!sim.as_built().infeasible().empty()) {
    run.failure = "infeasible world: " + sim.as_built().infeasible();
    return run;
  }
  autonomy::AutonomyConfig acfg = vehicle_config(root, sim, seed);
  acfg.manipulation =
      manipulation != nullptr ? *manipulation : autonomy::load_manipulation_config(root);
  acfg.manipulation.enabled = true;
  autonomy::Autonomy a(acfg);
  autonomy::Inputs in;
  std::uint32_t seq = 0;
  in.commands = mission_start(sim, seed, &seq);
  VehicleLoop loop(LatencySpec{}, 0.1);
  const std::vector<int> jpeg{cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  bool recording = false, have_online = false;
  double t_start = 0;
  const double limit_s = 900;
  while (sim.time_s() < limit_s) {
    const auto* m = a.manipulation();
    const bool arm_init = m != nullptr && m->stage() == autonomy::ManipStage::kArmInit;
    if (arm_init && !recording) {
      recording = true;
      t_start = sim.time_s();
    }
    // The vehicle's calibration as it is made (the joint offset moves with each sighting after).
    if (recording && !have_online && m != nullptr && m->servo().calibrated()) {
      const auto& servo = m->servo();
      triton::calibration::HandEyeResult online;
      online.T_a_c = servo.T_a_c();
      online.homing_zero_rad = m->homing_zero();
      online.joint_offset_rad = servo.offset();
      online.length_correction_m = servo.length_corrections_m();
      online.rms_m = servo.calibration_rms_m();
      run.online = triton::calibration::hand_eye_message(online);
      have_online = true;
    }
    if (recording && !arm_init) {
      if (!have_online) {
        run.failure = "ARM_INIT ended without a calibration";
        return run;
      }
      // The truth, docked (the vehicle rigid on the panel).
      const auto& g = sim.arm().true_geometry();
      const auto& gn = sim.arm().nominal_geometry();
      triton::calibration::HandEyeResult truth;
      truth.T_a_c =
          (sim.T_p_b() * g.T_b_a).inverse() * sim.T_w_p().inverse() * sim.T_w_stereo_left();
      // In the vehicle's homed terms: its homing's zeros, and the true zeros' difference to them.
      const auto enc = sim.arm().encoder_offset();
      truth.homing_zero_rad = m->homing_zero();
      for (int j = 0; j < 4; ++j)
        truth.joint_offset_rad(j) = enc[static_cast<std::size_t>(j)] - truth.homing_zero_rad(j);
      // The marker sits on the tool at 0.3 of its length from the wrist (the renderer), so what
      // the vehicle's forearm + tool length sees is the forearm's and that part of the tool's.
      truth.length_correction_m =
          Eigen::Vector3d(g.a1 - gn.a1, g.l2 - gn.l2, g.l3 - gn.l3 + 0.3 * (g.lt - gn.lt));
      run.truth = triton::calibration::hand_eye_message(truth);
      run.duration_s = sim.time_s() - t_start;
      return run;
    }
    const autonomy::Outputs out = loop.update(a, in, sim.time_s());
    in = loop.step(sim, out);
    if (!recording)
      continue;
    run.events.insert(run.events.end(), out.events.begin(), out.events.end());
    // What the vehicle receives, in its order: the arm's messages, then the frames.
    for (const auto& j : in.arm_state)
      run.messages.push_back(
          {std::string(topics::kArmJoints.name), j.header().stamp_s(), j.SerializeAsString()});
    for (const auto& c : in.arm_currents)
      run.messages.push_back(
          {std::string(topics::kArmCurrents.name), c.header().stamp_s(), c.SerializeAsString()});
    for (const auto& im : in.images) {
      if (im.camera_id() != triton::common::CAMERA_STEREO_LEFT &&
          im.camera_id() != triton::common::CAMERA_STEREO_RIGHT)
        continue;
      triton::hw::CameraImage c = im;
      const cv::Mat bgr(static_cast<int>(im.height_px()), static_cast<int>(im.width_px()), CV_8UC3,
                        const_cast<char*>(im.data().data()), im.step_bytes());
      std::vector<std::uint8_t> bytes;
      cv::imencode(jpeg_quality > 0 ? ".jpg" : ".png", bgr, bytes,
                   jpeg_quality > 0 ? jpeg : std::vector<int>{});
      c.set_encoding(jpeg_quality > 0 ? triton::hw::ENCODING_JPEG : triton::hw::ENCODING_PNG);
      c.set_step_bytes(0);
      c.set_data(bytes.data(), bytes.size());
      run.messages.push_back(
          {std::string(topics::kCameraImage.name), c.header().stamp_s(), c.SerializeAsString()});
    }
  }
  run.failure = recording
                    ? "ARM_INIT did not end within " + std::to_string(limit_s) + " s"
                    : "the vehicle never reached ARM_INIT within " + std::to_string(limit_s) + " s";
  return run;
}

std::size_t write_hand_eye_recording(const std::string& path, const HandEyeRun& run) {
  namespace topics = triton::msg::topics;
  triton::mcap::Writer w(path);
  const auto joints = triton::mcap::add_topic(w, topics::kArmJoints),
             currents = triton::mcap::add_topic(w, topics::kArmCurrents),
             images = triton::mcap::add_topic(w, topics::kCameraImage);
  std::size_t bytes = 0;
  for (const auto& m : run.messages) {
    const auto ch = m.topic == topics::kArmJoints.name     ? joints
                    : m.topic == topics::kArmCurrents.name ? currents
                                                           : images;
    const auto ns = triton::mcap::to_ns(m.stamp_s);
    w.write(ch, ns, ns, m.bytes);
    bytes += m.bytes.size();
  }
  w.close();
  if (!w.ok())
    throw std::runtime_error(path + ": cannot write");
  return bytes;
}

// The arm in a tool operation, from the truth: what it is, or "" when it is not.
std::string tool_in_operation(const triton::sim::GroundTruth& g) {
  if (g.valve_engaged())
    return "the gripper engaged on the valve handle";
  if (g.hotstab_state() == triton::sim::HOTSTAB_IN_SOCKET)
    return "the hot stab part-way in its socket";
  if (g.hotstab_state() == triton::sim::HOTSTAB_DROPPED)
    return "the hot stab dropped";
  return "";
}

namespace {

// The vehicle's monitored sensor a simulated fault is on. The USBL is not monitored itself:
// its faults show as the navigation's.
health::Sensor fault_sensor(config::SimFault::Sensor s) {
  switch (s) {
    case config::SimFault::DVL:
      return health::Sensor::kDvl;
    case config::SimFault::AHRS:
      return health::Sensor::kAhrs;
    case config::SimFault::DEPTH:
      return health::Sensor::kDepth;
    case config::SimFault::STEREO_CAMERA:
      return health::Sensor::kStereoCamera;
    case config::SimFault::LEAK:
      return health::Sensor::kLeak;
    case config::SimFault::BATTERY:
      return health::Sensor::kBattery;
    case config::SimFault::USBL:
      return health::Sensor::kNavigation;
    default:
      return health::Sensor::kFrontCamera;
  }
}

// The fault a monitor line names after its sensor ("leak detector water detected: ..."); kLost
// when it names none (the table's reaction depends on it for the leak and the battery only).
health::Fault named_fault(const std::string& line, health::Sensor s) {
  const std::string head = std::string(health::sensor_name(s)) + " ";
  for (const auto f :
       {health::Fault::kLost, health::Fault::kStuck, health::Fault::kJump, health::Fault::kGate,
        health::Fault::kUncertain, health::Fault::kWater, health::Fault::kLow})
    if (line.rfind(head + health::fault_name(f), 0) == 0)
      return f;
  return health::Fault::kLost;
}

// The sensor a monitor line begins with ("DVL lost: ..."), if any.
std::optional<health::Sensor> named_sensor(const std::string& line) {
  for (int k = 0; k < health::kNumSensors; ++k) {
    const auto s = static_cast<health::Sensor>(k);
    if (line.rfind(std::string(health::sensor_name(s)) + " ", 0) == 0)
      return s;
  }
  return std::nullopt;
}

// "none", "abort" or the hold's name, as the faults protocol prints them.
std::string fault_table_word(FailsafeAction a) {
  return a == FailsafeAction::kNone ? "none" : a == FailsafeAction::kAbort ? "abort" : to_string(a);
}

// A trial's sensor faults (TrialSpec::faults) and what the vehicle made of them: the faults
// are injected as the mission enters their phase (or at their start_s), and the events give
// the monitor's line, the first reaction, and what the vehicle's table gives there (at the
// detection until a reaction says otherwise).
class FaultWatch {
 public:
  FaultWatch(const std::vector<TrialSpec::Fault>& faults, triton::sim::Simulator* sim,
             FaultOutcome* out)
      : faults_(faults), added_(faults.size(), false), sim_(sim), out_(out) {
    for (std::size_t i = 0; i < faults_.size(); ++i) {
      if (faults_[i].phase == telemetry::PHASE_UNSPECIFIED) {
        sim_->add_fault(faults_[i].fault);
        added_[i] = true;
        out_->begin_s = faults_[i].fault.start_s();
      }
    }
  }
  // The events of the update at t; `phase` is the phase they were made in, `seated` whether
  // the vehicle was seated in the dock.
  void observe(const std::vector<std::string>& events, double t, telemetry::Phase phase,
               bool seated) {
    if (faults_.empty() || out_->begin_s < 0 || t < out_->begin_s)
      return;
    for (const auto& e : events) {
      if (out_->detect_s < 0 && e.rfind("sensor health: ", 0) == 0 &&
          e.find("healthy again") == std::string::npos) {
        out_->detect_s = t;
        out_->detect_phase = phase;
        out_->detail = e.substr(15);
        if (out_->reaction.empty()) {
          // For the sensor the line names (a USBL fault is seen as the navigation's), else the
          // injected one.
          const auto s =
              named_sensor(out_->detail).value_or(fault_sensor(faults_.front().fault.sensor()));
          out_->table = fault_table_word(
              health::sensor_failsafe_for(s, phase, seated, named_fault(out_->detail, s)));
        }
      }
      std::string reaction;
      if (e.find("-> ABORT: sensor fault") != std::string::npos)
        reaction = "abort";
      else if (e.rfind("sensor failsafe: ", 0) == 0)
        reaction = e.substr(17, e.find(':', 17) - 17);
      if (reaction.empty() || !out_->reaction.empty())
        continue;
      out_->reaction = reaction;
      out_->reaction_s = t;
      out_->reaction_phase = phase;
      const std::string why = e.substr(e.find("sensor fault: ") + 14);
      if (const auto s = named_sensor(why)) {
        out_->reaction_sensor = health::sensor_name(*s);
        out_->table =
            fault_table_word(health::sensor_failsafe_for(*s, phase, seated, named_fault(why, *s)));
      }
    }
  }
  // The mission entered `phase` at t: the faults that wait for it begin.
  void entered(telemetry::Phase phase, double t) {
    for (std::size_t i = 0; i < faults_.size(); ++i) {
      if (added_[i] || faults_[i].phase != phase)
        continue;
      config::SimFault f = faults_[i].fault;
      f.set_start_s(t + f.start_s());
      sim_->add_fault(f);
      added_[i] = true;
      out_->begin_s = f.start_s();
      out_->arm_collisions_at_begin = sim_->arm_collisions();
    }
  }
  // Held by a failsafe (not the abort) for hold_after_s by t: long enough to see it is a hold.
  bool held(double t, double hold_after_s) const {
    return !out_->reaction.empty() && out_->reaction != "abort" &&
           t - out_->reaction_s >= hold_after_s;
  }

 private:
  const std::vector<TrialSpec::Fault>& faults_;
  std::vector<bool> added_;
  triton::sim::Simulator* sim_;
  FaultOutcome* out_;
};

}  // namespace

ManipTrialResult run_manipulation_trial(const std::string& root, std::uint64_t seed,
                                        double max_time_s, const std::string& scenario,
                                        triton::config::SimWorld world, const LatencySpec& latency,
                                        bool calibrated,
                                        const std::vector<TrialSpec::Fault>& faults,
                                        double hold_after_s) {
  const auto wall0 = std::chrono::steady_clock::now();
  ManipTrialResult r;
  r.scenario = scenario;
  r.seed = seed;
  r.timing.latency = latency.name();
  const auto scfg = load_trial_scenario(root, scenario, world);
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), seed);
  if (max_time_s <= 0)  // an open-water start (tens of metres away) takes longer
    max_time_s = scfg.operators().start() == triton::config::SimOperators::USBL_START ? 1500 : 900;
  r.as_built = sim.as_built();
  r.infeasible = sim.as_built().infeasible();
  if (!r.infeasible.empty()) {
    r.failure = "infeasible world: " + r.infeasible;
    return r;
  }
  autonomy::AutonomyConfig acfg = vehicle_config(root, sim, seed);
  acfg.manipulation = autonomy::load_manipulation_config(root);
  acfg.manipulation.enabled = true;
  if (calibrated) {
    r.calibration = calibrate_vehicle(root, scfg, seed, true, &acfg);
    if (!r.calibration->failure.empty()) {
      r.failure = "calibration: " + r.calibration->failure;
      return r;
    }
  }
  autonomy::Autonomy a(acfg);
  autonomy::Inputs in;
  std::uint32_t seq = 0;
  in.commands = mission_start(sim, seed, &seq);
  VehicleLoop loop(latency, 0.1);
  FaultWatch watch(faults, &sim, &r.fault);
  telemetry::Phase last_phase = telemetry::PHASE_UNSPECIFIED;
  bool docked_before = false;
  while (sim.time_s() < max_time_s) {
    const double t = sim.time_s();
    const autonomy::Outputs out = loop.update(a, in, t);
    watch.observe(out.events, t, last_phase, a.manoeuvre().step() == docking::Step::kDocked);
    if (watch.held(t, hold_after_s))
      break;
    if (out.mission.phase() != last_phase) {
      last_phase = out.mission.phase();
      watch.entered(last_phase, t);
    }
    for (const auto& e : out.events) {
      r.log += std::to_string(t) + " s: " + e + "\n";
      const std::string key = "manipulation: reached ";
      const auto k = e.find(key);
      Eigen::Vector3d target;
      if (k != std::string::npos &&
          true_target(e.substr(k + key.size()), sim, acfg.manipulation, &target)) {
        const Eigen::Vector3d tip = (sim.T_w_p().inverse() * sim.T_w_e()).translation();
        r.waypoint_errors_true_m.emplace_back(e.substr(k + key.size()), (tip - target).norm());
        const auto* m = a.manipulation();
        if (m != nullptr && !m->report().waypoints.empty()) {
          const auto& g = sim.arm().true_geometry();
          const Eigen::Isometry3d T_p_a = sim.T_p_b() * g.T_b_a;
          const Eigen::Isometry3d T_a_c_true =
              T_p_a.inverse() * sim.T_w_p().inverse() * sim.T_w_stereo_left();
          const Eigen::Isometry3d& T_a_c = m->servo().T_a_c();
          const Eigen::Vector3d target_a = m->report().waypoints.back().target_a;
          const Eigen::Vector3d p_c = T_a_c.inverse() * target_a;
          ManipTrialResult::WaypointSplit w;
          w.name = e.substr(k + key.size());
          w.error_est_m = m->report().waypoints.back().error_est_m;
          w.error_expected_m = m->report().waypoints.back().error_expected_m;
          w.error_p = tip - target;
          w.tip_p = tip - T_p_a * m->kinematics().fk(m->q()).translation();
          w.target_p = T_p_a * target_a - target;
          w.extrinsic_p = T_p_a.linear() * (T_a_c * p_c - T_a_c_true * p_c);
          if (m->T_c_h()) {
            const Eigen::Isometry3d T_p_c = sim.T_w_p().inverse() * sim.T_w_stereo_left();
            const Eigen::Vector3d truth_c = T_p_c.inverse() * sim.hotstab().socket_top_p();
            w.handle_p = T_p_c.linear() * (m->T_c_h()->translation() - truth_c);
            w.has_handle = true;
            if (const auto& hm = m->report().handle_marker_c) {
              w.handle_marker_p = T_p_c.linear() * (hm->translation() - truth_c);
              w.has_marker = true;
            }
            if (const auto& hv = m->report().handle_valve_c) {
              w.handle_valve_p = T_p_c.linear() * (hv->translation() - truth_c);
              w.has_valve = true;
            }
            if (const auto& hs = m->report().handle_seen_c) {
              w.handle_seen_p = T_p_c.linear() * (hs->translation() - truth_c);
              w.has_seen = true;
            }
          }
          {
            const auto& gn = sim.arm().nominal_geometry();
            const Eigen::Vector3d x_e = (T_p_a * g.fk(sim.arm().q())).linear().col(0);
            // What is left of it after the touch-off's tool correction.
            w.tool_p = (0.7 * (g.lt - gn.lt) - m->servo().tool_correction_m()) * x_e;
          }
          for (int j = 0; j < 4; ++j)
            w.joint_rad(j) = m->q_calibrated()(j) - sim.arm().q()[static_cast<std::size_t>(j)];
          r.waypoint_split.push_back(w);
        }
      }
    }
    const std::uint32_t hull_before = sim.collisions(), arm_before = sim.arm_collisions(),
                        slips_before = sim.valve_slips();
    const int jams_before = sim.hotstab().jams();
    in = loop.step(sim, out);
    // What the truth counted during this exchange, into the trial's log (for failure logs).
    if (sim.collisions() != hull_before || sim.arm_collisions() != arm_before ||
        sim.valve_slips() != slips_before || sim.hotstab().jams() != jams_before) {
      r.log += std::to_string(sim.time_s()) + " s: truth: in " + phase_name(a.phase()) +
               ", hull collisions " + std::to_string(sim.collisions()) + ", arm collisions " +
               std::to_string(sim.arm_collisions()) + ", valve slips " +
               std::to_string(sim.valve_slips()) + ", hot-stab jams " +
               std::to_string(sim.hotstab().jams()) + "\n";
    }
    // The unplug from the truth: the stab out of its socket, in the gripper.
    if (sim.hotstab().state() == triton::sim::HOTSTAB_FREE && sim.hotstab().grasped())
      r.unplugged = true;
    // Leaving the dock with the tool still in the panel tears at it: looked at as it leaves.
    if (docked_before && !sim.docked() && r.tool_left.empty()) {
      if (const auto why = tool_in_operation(sim.truth()); !why.empty())
        r.tool_left = why + " as the vehicle left the dock";
    }
    docked_before = sim.docked();
    if (a.phase() == telemetry::PHASE_DONE)
      break;
    // Without faults an abort ends the trial; with them, the abort's arm park and back-off are
    // what is scored: it ends when the back-off has.
    if (a.phase() == telemetry::PHASE_ABORT &&
        (faults.empty() || a.manoeuvre().step() == docking::Step::kAborted ||
         a.manoeuvre().step() == docking::Step::kIdle))
      break;
  }
  r.timing = loop.stats();
  const auto g = sim.truth();
  if (!faults.empty() && r.tool_left.empty())
    r.tool_left = tool_in_operation(g);
  r.final_phase = a.phase();
  r.valve_angle_true_rad = g.valve_angle_rad();
  r.valve_turned = std::abs(g.valve_angle_rad() - sim.config().valve().range_rad()) < 1e-3;
  r.plugged = g.hotstab_state() == triton::sim::HOTSTAB_PLUGGED;
  r.collisions = sim.collisions();
  r.arm_collisions = sim.arm_collisions();
  r.jams = static_cast<std::uint32_t>(sim.hotstab().jams());
  r.valve_slips = sim.valve_slips();
  r.sim_time_s = sim.time_s();
  if (r.final_phase != telemetry::PHASE_DONE)
    r.failure = std::string("ended in ") + phase_name(r.final_phase) +
                (a.manipulation() && !a.manipulation()->report().failure.empty()
                     ? ": " + a.manipulation()->report().failure
                     : "");
  else if (!r.valve_turned)
    r.failure = "valve not at its end stop";
  else if (!r.unplugged)
    r.failure = "hot stab never unplugged";
  else if (!r.plugged)
    r.failure = "hot stab not plugged";
  else if (r.jams > 0)
    r.failure = "hot stab jammed";
  else if (r.collisions > 0)
    r.failure = "collision";
  else if (r.arm_collisions > 0)
    r.failure = "arm collision";
  r.success = r.failure.empty();
  if (const auto* m = a.manipulation()) {
    r.disparity_offset_px = m->report().disparity_offset_px;
    r.final_stage = autonomy::stage_name(m->stage());
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

Repeatability run_static_repeatability(const std::string& root, const std::string& scenario,
                                       std::uint64_t seed, double duration_s,
                                       triton::config::SimWorld world) {
  auto scfg = load_trial_scenario(root, scenario, world);
  scfg.mutable_front_camera()->set_enabled(false);
  scfg.mutable_vehicle()->set_w_minus_b_n(0);
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), seed);
  const auto mc = autonomy::load_manipulation_config(root);
  const perception::ValveDetector vdet(mc.valve, mc.valve_histogram, mc.stereo);
  const perception::MarkerDetector mdet(mc.marker, mc.stereo.left);
  // Held at the docked pose (as the docked vehicle is: seated, still).
  const triton::sim::Pose T = sim.T_w_p() * sim.panel().T_p_b_dock();
  std::vector<Eigen::Vector3d> valve, marker;
  Repeatability out;
  Eigen::Vector3d valve_truth = Eigen::Vector3d::Zero(), marker_truth = Eigen::Vector3d::Zero();
  for (double t = 0; t < duration_s; t += 0.1) {
    sim.body().p_w = T.translation();
    sim.body().q_w_b = Eigen::Quaterniond(T.linear());
    sim.body().v_b.setZero();
    sim.body().w_b.setZero();
    const auto so = sim.step(0.1);
    const triton::hw::CameraImage *l = nullptr, *rt = nullptr;
    for (const auto& im : so.images) {
      if (im.camera_id() == common::CAMERA_STEREO_LEFT)
        l = &im;
      if (im.camera_id() == common::CAMERA_STEREO_RIGHT)
        rt = &im;
    }
    if (!l || !rt)
      continue;
    auto mat = [](const triton::hw::CameraImage& im) {
      return cv::Mat(static_cast<int>(im.height_px()), static_cast<int>(im.width_px()), CV_8UC3,
                     const_cast<char*>(im.data().data()), im.step_bytes());
    };
    ++out.frames;
    const triton::sim::Pose T_c_p = sim.T_w_stereo_left().inverse() * sim.T_w_p();
    valve_truth = T_c_p * sim.valve().cross_p();
    const auto& hs = sim.config().hotstab();
    marker_truth = T_c_p * Eigen::Vector3d(hs.marker_p_m().x(), hs.marker_p_m().y(),
                                           sim.config().panel().shelf_z_m() - 0.001);
    const auto d = vdet.detect(mat(*l), mat(*rt));
    if (d.found)
      valve.push_back(d.T_c_v.translation());
    // As the vehicle sees it: the pose from both images when the right one sees it too.
    if (const auto c = mdet.connector(mdet.detect_configured(mat(*l)))) {
      const auto cr = mdet.connector(mdet.detect_configured(mat(*rt)));
      marker.push_back(mdet.connector_pose(mc.stereo, *c, cr).T_c_m.translation());
    }
  }
  auto spread = [](const std::vector<Eigen::Vector3d>& v, const Eigen::Vector3d& truth,
                   double* mean, double* sd, double* bias) {
    if (v.empty())
      return;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : v)
      c += p / static_cast<double>(v.size());
    std::vector<double> d;
    for (const auto& p : v)
      d.push_back((p - c).norm());
    *mean = 0;
    for (double x : d)
      *mean += x / static_cast<double>(d.size());
    *sd = 0;
    for (double x : d)
      *sd += (x - *mean) * (x - *mean);
    *sd = d.size() > 1 ? std::sqrt(*sd / static_cast<double>(d.size() - 1)) : 0.0;
    *bias = (c - truth).norm();
  };
  out.valve_found = static_cast<int>(valve.size());
  out.marker_found = static_cast<int>(marker.size());
  spread(valve, valve_truth, &out.valve_mean_m, &out.valve_sd_m, &out.valve_bias_m);
  spread(marker, marker_truth, &out.marker_mean_m, &out.marker_sd_m, &out.marker_bias_m);
  return out;
}

std::pair<double, double> wilson95(int k, int n) {
  if (n <= 0)
    return {0.0, 1.0};
  const double z = 1.959963984540054;
  const double p = static_cast<double>(k) / n;
  const double d = 1 + z * z / n;
  const double c = (p + z * z / (2.0 * n)) / d;
  const double h = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / d;
  return {std::max(0.0, c - h), std::min(1.0, c + h)};
}

// 1-sigma of the vehicle's pose in P: x y z (m) from the filter's covariance of R_w_p^T (p - l),
// with or without the camera calibration's consider part, and yaw (rad) from the panel's
// heading variance and the AHRS's.
Eigen::Vector4d relative_sigma_p(const triton::nav::Ekf& ekf, bool with_calibration) {
  const Eigen::Matrix3d cov = ekf.p_p_b_covariance(with_calibration);
  const double yaw_var = ekf.covariance()(triton::nav::kA + 2, triton::nav::kA + 2);
  return Eigen::Vector4d(std::sqrt(std::max(0.0, cov(0, 0))), std::sqrt(std::max(0.0, cov(1, 1))),
                         std::sqrt(std::max(0.0, cov(2, 2))),
                         std::hypot(std::sqrt(std::max(0.0, yaw_var)), ekf.ahrs_sigma_yaw_rad()));
}

TrialResult run_trial(const std::string& root, const TrialSpec& spec) {
  const auto wall0 = std::chrono::steady_clock::now();
  TrialResult r;
  r.spec = spec;
  r.timing.latency = spec.latency.name();
  auto scfg = load_trial_scenario(root, spec.scenario, spec.world);
  scfg.mutable_stereo_camera()->set_enabled(false);  // docking uses the front camera only
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), spec.seed);
  r.as_built = sim.as_built();
  r.infeasible = sim.as_built().infeasible();
  if (!r.infeasible.empty()) {
    r.failure = "infeasible world: " + r.infeasible;
    return r;
  }

  autonomy::AutonomyConfig acfg = vehicle_config(root, sim, spec.seed);
  if (spec.calibrated) {
    r.calibration = calibrate_vehicle(root, scfg, spec.seed, false, &acfg, spec.calibrated_dynamics,
                                      spec.calibrated_heading);
    if (!r.calibration->failure.empty()) {
      r.failure = "calibration: " + r.calibration->failure;
      return r;
    }
  }
  autonomy::Autonomy a(acfg);
  const auto& dcfg = a.config().docking;
  const Eigen::Vector4d wp_near_p(a.manoeuvre().origin_x_p(dcfg.dock_near_m()), 0.0,
                                  dcfg.dock_z_offset_m(), 0.0);

  autonomy::Inputs in;
  std::uint32_t seq = 0;
  in.commands = mission_start(sim, spec.seed, &seq);
  bool declared = false;
  bool seated = false;
  std::uint32_t collisions_at_dock = 0;
  double next_sample_s = 0;
  telemetry::Phase last_phase = telemetry::PHASE_UNSPECIFIED;
  VehicleLoop loop(spec.latency, 0.1);
  FaultWatch faults(spec.faults, &sim, &r.fault);
  while (sim.time_s() < spec.max_time_s) {
    const double t = sim.time_s();
    const autonomy::Outputs o = loop.update(a, in, t);
    for (const auto& e : o.events)
      r.log += std::to_string(t) + " s: " + e + "\n";
    faults.observe(o.events, t, last_phase, a.manoeuvre().step() == docking::Step::kDocked);
    if (faults.held(t, spec.hold_after_s))
      break;
    for (const auto& d : o.detections) {
      ++r.detections;
      if (d.found())
        ++r.detections_found;
    }
    const telemetry::Phase ph = o.mission.phase();
    if (ph != last_phase) {
      r.phases.emplace_back(t, phase_name(ph));
      last_phase = ph;
      faults.entered(ph, t);
    }
    // Truth in P.
    const triton::sim::Pose T_p_b = sim.T_p_b();
    const Eigen::Vector3d pp = T_p_b.translation();
    const double yaw_p =
        triton::geometry::wrap_pi(triton::geometry::rpy_zyx(T_p_b.linear())(2) - M_PI);
    const Eigen::Vector4d true_p(pp.x(), pp.y(), pp.z(), yaw_p);
    if (o.docking.step == docking::Step::kDockNear) {
      r.predock_valid = true;
      r.predock_true = true_p - wp_near_p;
      r.predock_true(3) = triton::geometry::wrap_pi(r.predock_true(3));
      r.predock_est = o.docking.waypoint_error_p;
      r.predock_nav_sigma = relative_sigma_p(a.ekf(), false);
      r.predock_believed_sigma = relative_sigma_p(a.ekf(), true);
    }
    if (o.docking.docked && !declared) {
      declared = true;
      r.docking_time_s = t;
      collisions_at_dock = sim.collisions();
    }
    if (declared && !seated && sim.docked())
      seated = true;
    if (spec.record && t >= next_sample_s - 1e-9) {
      next_sample_s = t + 0.5;
      Sample s;
      s.t_s = t;
      s.true_p = true_p;
      s.phase = ph;
      const auto& pe = o.panel;
      if (pe.initialised() && o.nav.initialised()) {
        s.est_valid = true;
        s.est_p = Eigen::Vector4d(pe.p_p_b_m().x(), pe.p_p_b_m().y(), pe.p_p_b_m().z(),
                                  triton::geometry::wrap_pi(pe.yaw_p_b_rad() - M_PI));
      }
      r.samples.push_back(s);
    }
    r.attempts = std::max(r.attempts, o.docking.attempt);
    if (ph == telemetry::PHASE_DONE ||
        (ph == telemetry::PHASE_ABORT && (a.manoeuvre().step() == docking::Step::kAborted ||
                                          a.manoeuvre().step() == docking::Step::kIdle)))
      break;
    in = loop.step(sim, o);
  }
  r.timing = loop.stats();
  r.final_phase = a.phase();
  r.sim_time_s = sim.time_s();
  r.collisions = sim.collisions();
  r.fault.false_dock = declared && !seated;
  if (!declared) {
    if (a.phase() == telemetry::PHASE_ABORT)
      r.failure = "aborted: " + a.executive().last_event();
    else
      r.failure = "timeout in " + phase_name(a.phase());
  } else if (!seated) {
    r.failure = "false dock (the vehicle decided docked, the probes never seated)";
  } else if (collisions_at_dock > 0) {
    r.failure = "collision before docking";
  } else if (r.final_phase != telemetry::PHASE_DONE) {
    r.failure = "docked, then " + (a.phase() == telemetry::PHASE_ABORT
                                       ? "aborted: " + a.executive().last_event()
                                       : "timeout in " + phase_name(a.phase()));
  } else if (r.collisions > 0) {
    r.failure = "collision after docking";
  } else {
    r.success = true;
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return r;
}

bool write_plot(const TrialResult& r, const std::string& png_path) {
  const int w = 1000, h_row = 180, rows = 4, left = 70, top = 30;
  cv::Mat img(top + rows * h_row + 30, w, CV_8UC3, cv::Scalar(255, 255, 255));
  if (r.samples.empty())
    return false;
  const double t0 = r.samples.front().t_s, t1 = std::max(r.samples.back().t_s, t0 + 1);
  auto X = [&](double t) {
    return left + static_cast<int>((t - t0) / (t1 - t0) * (w - left - 20));
  };
  const char* names[4] = {"x_P (m)", "y_P (m)", "z_P (m)", "yaw (deg)"};
  cv::putText(img,
              "trial " + r.spec.scenario + " seed " + std::to_string(r.spec.seed) +
                  ": true (blue), estimated (red)",
              {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1);
  for (int k = 0; k < rows; ++k) {
    const double sc = k == 3 ? 180 / M_PI : 1.0;
    double lo = 1e9, hi = -1e9;
    for (const auto& s : r.samples) {
      lo = std::min(lo, s.true_p(k) * sc);
      hi = std::max(hi, s.true_p(k) * sc);
    }
    if (hi - lo < 1e-3) {
      lo -= 0.5;
      hi += 0.5;
    }
    const int y0 = top + k * h_row, y1 = y0 + h_row - 20;
    auto Y = [&](double v) {
      v = std::clamp(v, lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo));
      return y1 - static_cast<int>((v - lo) / (hi - lo) * (y1 - y0 - 10));
    };
    cv::rectangle(img, {left, y0}, {w - 20, y1}, {0, 0, 0}, 1);
    cv::putText(img, names[k], {5, y0 + 15}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1);
    cv::putText(img, cv::format("%.2f", hi), {5, y0 + 35}, cv::FONT_HERSHEY_SIMPLEX, 0.35,
                {80, 80, 80}, 1);
    cv::putText(img, cv::format("%.2f", lo), {5, y1}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {80, 80, 80},
                1);
    int label = 0;
    for (const auto& [tp, name] : r.phases) {
      cv::line(img, {X(tp), y0}, {X(tp), y1}, {160, 160, 160}, 1);
      if (k == 0)
        cv::putText(img, name, {X(tp) + 2, y0 + 12 + 12 * (label++ % 3)}, cv::FONT_HERSHEY_SIMPLEX,
                    0.33, {0, 120, 0}, 1);
    }
    for (std::size_t i = 1; i < r.samples.size(); ++i) {
      const auto& a = r.samples[i - 1];
      const auto& b = r.samples[i];
      cv::line(img, {X(a.t_s), Y(a.true_p(k) * sc)}, {X(b.t_s), Y(b.true_p(k) * sc)}, {200, 0, 0},
               1, cv::LINE_AA);
      if (a.est_valid && b.est_valid)
        cv::line(img, {X(a.t_s), Y(a.est_p(k) * sc)}, {X(b.t_s), Y(b.est_p(k) * sc)}, {0, 0, 220},
                 1, cv::LINE_AA);
    }
  }
  cv::putText(img, cv::format("time (s) %.0f .. %.0f", t0, t1), {left, top + rows * h_row + 15},
              cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1);
  return cv::imwrite(png_path, img);
}

}  // namespace triton::campaign
