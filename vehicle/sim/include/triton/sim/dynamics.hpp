// Vehicle dynamics: thrusters, water currents and the 6-DoF rigid body with
// the paper's identified surge/sway/heave/yaw model (eqs. 8-11).
#pragma once

#include <array>
#include <random>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/sim/geometry.hpp"

namespace triton::sim {

using Vec6 = Eigen::Matrix<double, 6, 1>;

// The thruster set: first-order response, saturation, F = F_max s|s|.
class Thrusters {
 public:
  explicit Thrusters(const google::protobuf::RepeatedPtrField<triton::config::SimThruster>& cfg);
  // Set-points, unitless, clamped to [-1, 1]. Wrong size: returns false, keeps the old ones.
  bool set(const std::vector<double>& setpoints);
  void step(double dt_s);
  // Body wrench [X Y Z K M N] (N, N m) of the current thruster forces.
  Vec6 wrench_b() const;
  // Steady-state force for a set-point, N.
  double steady_force_n(std::size_t i, double setpoint) const;
  const std::vector<double>& force_n() const { return force_n_; }
  const std::vector<double>& setpoints() const { return setpoint_; }
  std::size_t size() const { return cfg_.size(); }

 private:
  struct One {
    Vec3 p_b, d_b;
    double max_n, tau_s, reverse, dead_band;
  };
  std::vector<One> cfg_;
  std::vector<double> setpoint_, force_n_;
};

// Water velocity field in W: constant + Gauss-Markov gusts + the tank jet.
class WaterCurrents {
 public:
  WaterCurrents(const triton::config::SimCurrent& current, const triton::config::SimJet& jet,
                const Pose& T_w_p, uint64_t seed);
  void step(double dt_s, double t_s);
  // Water velocity at a point in W, m/s.
  Vec3 at(const Vec3& p_w) const;
  double jet_level() const { return jet_level_; }

 private:
  triton::config::SimCurrent cur_;
  triton::config::SimJet jet_;
  Vec3 mean_w_, gust_w_ = Vec3::Zero();
  Vec3 jet_p_w_, jet_d_w_;
  double jet_u0_mps_per_sqrt_level_ = 0;
  double jet_level_ = 0, next_level_change_s_ = 0;
  std::mt19937_64 rng_;
};

struct BodyState {
  Vec3 p_w = Vec3::Zero();  // position of B in W, m
  Eigen::Quaterniond q_w_b = Eigen::Quaterniond::Identity();
  Vec3 v_b = Vec3::Zero();  // velocity over ground in B, m/s
  Vec3 w_b = Vec3::Zero();  // angular rate in B, rad/s
  Pose pose() const;
};

// 6-DoF rigid body. Surge, sway, heave, yaw: m vdot = tau + D(v_r) v_r + g with
// v_r the velocity relative to the water (paper eqs. 8-11, decoupled as
// identified). Roll, pitch: passive restoring moment of CG below CB.
class VehicleBody {
 public:
  explicit VehicleBody(const triton::config::SimVehicleModel& cfg);
  // Advance by dt with the body wrench and the water velocity at the vehicle (W).
  void step(double dt_s, const Vec6& tau_b, const Vec3& water_w_mps);
  BodyState& state() { return s_; }
  const BodyState& state() const { return s_; }
  // Body acceleration [u v w p q r]dot of the last step.
  const Vec6& accel() const { return acc_; }

 private:
  triton::config::SimVehicleModel m_;
  BodyState s_;
  Vec6 acc_ = Vec6::Zero();
};

}  // namespace triton::sim
