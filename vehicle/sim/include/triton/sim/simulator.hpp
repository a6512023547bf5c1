// The lock-step simulator: world, vehicle, sensors, cameras. Deterministic
// for a given config and seed. No I/O: assets (calibrations, template image)
// are loaded beforehand by load_assets() (assets.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"
#include "triton/sim.pb.h"
#include "triton/sim/camera.hpp"
#include "triton/sim/dynamics.hpp"
#include "triton/sim/sensor_faults.hpp"
#include "triton/sim/sensors.hpp"
#include "triton/sim/world.hpp"

namespace triton::sim {

// The render style of a camera of `c` mounted at T_b_c (its lamps are given in B): the water's
// attenuation, backscatter, glare and snow, the camera's noise, blur, exposure and lamps. `name`
// appears in errors. Throws std::invalid_argument on a lamp with no direction.
RenderStyle render_style(const triton::config::SimConfig& c, const triton::config::SimCamera& cam,
                         const Pose& T_b_c, const std::string& name);

struct SimAssets {
  CameraModel front;
  StereoModel stereo;
  cv::Mat panel_template;  // BGR
};

// Everything the hardware interface produced during one step().
struct SensorOutputs {
  std::vector<triton::hw::DvlVelocity> dvl;
  std::vector<triton::hw::AhrsAttitude> ahrs;
  std::vector<triton::hw::Depth> depth;
  std::vector<triton::hw::ArmJointState> arm_state;
  std::vector<triton::hw::ArmMotorCurrents> arm_currents;
  std::vector<triton::hw::LeakStatus> leak;
  std::vector<triton::hw::BatteryStatus> battery;
  std::vector<triton::hw::CameraImage> images;
  // Fixes measured by the surface USBL head in this step (stamp = measurement time).
  std::vector<triton::hw::UsblFix> usbl_surface;
  // Fixes delivered to the vehicle by the delay stand-in (received_s set).
  std::vector<triton::hw::UsblFix> usbl_delivered;
  // Injected sensor faults that began or ended in this step ("fault dvl:off@120 begins ...").
  std::vector<std::string> fault_events;
};

struct DrawnWorld;

// The world a Simulator(cfg, assets, seed) runs: cfg and assets as given in a nominal world, or
// drawn from the seed as built (as_built.hpp). Throws std::invalid_argument on a bad cfg.
DrawnWorld trial_world(const triton::config::SimConfig& cfg, const SimAssets& assets,
                       uint64_t seed);

class Simulator {
 public:
  // cfg.world() WORLD_AS_BUILT: the world is drawn from seed around cfg and assets
  // (as_built.hpp); the simulator runs that world and reports it in truth().as_built.
  Simulator(const triton::config::SimConfig& cfg, const SimAssets& assets, uint64_t seed);

  // Advance simulated time by dt_s (sub-stepped at the physics rate).
  SensorOutputs step(double dt_s);

  bool set_thrusters(const triton::hw::ThrusterSetpoints& sp);
  void set_arm_velocity(const triton::hw::ArmJointVelocityCommand& cmd);
  void set_gripper(const triton::hw::GripperCommand& cmd);
  void set_cameras_enabled(bool on) { cameras_on_ = on; }
  // Sensor faults (the scenario's SimConfig.fault, and these): applied to every step's outputs.
  // Throws std::invalid_argument on a bad fault.
  void add_fault(const triton::config::SimFault& f) { faults_.add(f); }
  const SensorFaults& faults() const { return faults_; }

  double time_s() const { return t_s_; }
  // The world it runs (as built: the drawn one) and what was drawn.
  const triton::config::SimConfig& config() const { return cfg_; }
  const triton::sim::AsBuiltWorld& as_built() const { return as_built_; }
  uint64_t steps() const { return steps_; }
  triton::hw::SimClock clock(double rate) const;
  // Ground truth (simulator only: tests, scoring, the truth overlay).
  triton::sim::GroundTruth truth();
  // The sensor error constants drawn for this run (simulator only: tests, scoring).
  triton::sim::SensorDeviations sensor_deviations() const;

  // Direct access for tests.
  BodyState& body() { return body_.state(); }
  const Pose& T_w_p() const { return T_w_p_; }
  Pose T_p_b() const { return T_w_p_.inverse() * body_.state().pose(); }
  // The vehicle's true pose at t = 0 (with the scenario's random start offset).
  const Pose& T_w_b_start() const { return T_w_b_start_; }
  Pose T_w_e() const;
  bool docked() const { return docked_; }
  uint32_t collisions() const { return collisions_; }
  // Arm link / gripper body contacts with the panel, the valve and the stab (docs/simulator.md
  // "Contacts"); V tool slips off the valve handle; both counted since start.
  uint32_t arm_collisions() const { return arm_collisions_; }
  uint32_t valve_slips() const { return valve_slips_; }
  // Force of the tool's compliance on the arm at the last physics step, N.
  double tool_force_n() const { return tool_force_n_; }
  // How deep the arm's links and gripper body are in the panel, the valve or the stab (the
  // largest capsule overlap, m; < 0: the smallest clearance) for joints q and the arm base
  // T_p_a; hit_p (optional): the deepest point, P.
  double arm_depth_m(const Pose& T_p_a, const JointVec& q, Vec3* hit_p) const;
  const Thrusters& thrusters() const { return thr_; }
  // The battery's charge left, 0..1 (SimConfig.battery), and whether water has entered.
  double state_of_charge() const;
  bool leaking() const { return cfg_.leak_at_s() > 0 && t_s_ >= cfg_.leak_at_s(); }
  const WaterCurrents& currents() const { return water_; }
  const Panel& panel() const { return panel_; }
  const Valve& valve() const { return valve_; }
  const HotStab& hotstab() const { return stab_; }
  const Arm& arm() const { return arm_; }
  DvlSensor& dvl() { return dvl_; }
  AhrsSensor& ahrs() { return ahrs_; }
  DepthSensor& depth_sensor() { return depth_; }
  UsblHead& usbl() { return usbl_; }
  const DvlSensor& dvl() const { return dvl_; }
  const AhrsSensor& ahrs() const { return ahrs_; }
  const DepthSensor& depth_sensor() const { return depth_; }
  const UsblHead& usbl() const { return usbl_; }
  Renderer& front_renderer() { return *front_; }
  Renderer& stereo_left_renderer() { return *left_; }
  // Render now (tests, benchmarks): front, stereo left, stereo right.
  cv::Mat render_front();
  std::pair<cv::Mat, cv::Mat> render_stereo();
  Pose T_w_front() const;
  Pose T_w_stereo_left() const;
  // Vehicle hull sample points in B (for contact checks).
  const std::vector<Vec3>& hull_points_b() const { return hull_b_; }

 private:
  Simulator(const DrawnWorld& world, uint64_t seed);
  Simulator(const triton::config::SimConfig& cfg, const SimAssets& assets, uint64_t seed,
            const triton::sim::AsBuiltWorld& as_built);
  void physics(double h);
  void contacts();
  void build_scene(bool stereo);
  CameraMotion motion_of(const Pose& T_b_c) const;
  triton::hw::CameraImage to_msg(const cv::Mat& img, triton::common::CameraId id, uint64_t* seq);

  triton::config::SimConfig cfg_;
  triton::sim::AsBuiltWorld as_built_;
  std::mt19937_64 rng_;
  double t_s_ = 0, h_s_;
  uint64_t steps_ = 0;
  Pose T_w_p_, T_w_b_start_;
  Thrusters thr_;
  WaterCurrents water_;
  VehicleBody body_;
  DvlSensor dvl_;
  AhrsSensor ahrs_;
  DepthSensor depth_;
  UsblHead usbl_;
  UsblDelay usbl_delay_;
  Arm arm_;
  Panel panel_;
  Valve valve_;
  HotStab stab_;
  RateSchedule arm_sched_, front_sched_, stereo_sched_, power_sched_;
  double energy_used_j_ = 0;  // drawn from the battery since t = 0, J
  double power_w_ = 0;        // the load of the last physics step, W
  std::unique_ptr<Renderer> front_, left_, right_;
  StereoModel stereo_;
  Pose T_b_front_, T_b_left_;
  bool cameras_on_ = true;
  SensorFaults faults_;
  bool docked_ = false, in_contact_ = false, valve_engaged_ = false, on_seabed_ = false,
       at_wall_ = false, tool_in_contact_ = false, arm_in_contact_ = false;
  double grip_stop_ = -1;
  uint32_t collisions_ = 0, docking_count_ = 0, arm_collisions_ = 0, valve_slips_ = 0;
  double tool_force_n_ = 0;
  Pose seat_ = Pose::Identity();
  std::vector<Vec3> hull_b_;
  std::vector<triton::sim::Contact> contacts_;
  std::vector<Primitive> scene_;
  Environment env_;
  std::shared_ptr<Texture> face_tex_, marker_tex_, grip_marker_tex_;
  uint64_t seq_front_ = 0, seq_left_ = 0, seq_right_ = 0, seq_truth_ = 0;
  double last_surge_force_n_ = 0;
};

}  // namespace triton::sim
