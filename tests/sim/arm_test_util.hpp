// Arm helpers shared by the simulator's manipulation tests: inverse kinematics on the true
// geometry (tests may use ground truth; the vehicle never does) and joint servoing.
#pragma once

#include <algorithm>
#include <cmath>

#include "triton/sim/simulator.hpp"

namespace triton::sim::testing {

namespace ts = triton::sim;

// Tool tip and approach axis in P for joint angles q.
inline ts::Pose T_p_e(ts::Simulator& sim, const ts::JointVec& q) {
  const auto& g = sim.arm().true_geometry();
  return sim.T_w_p().inverse() * sim.body().pose() * g.T_b_a * g.fk(q);
}

// Joint angles putting the tip at target (P) with the forearm pointing down
// (+z_P): grid search then coordinate descent.
inline ts::JointVec solve(ts::Simulator& sim, const ts::Vec3& target, double q4) {
  auto cost = [&](const ts::JointVec& q) {
    const ts::Pose T = T_p_e(sim, q);
    const double down = 1.0 - T.linear().col(0).z();
    return (T.translation() - target).squaredNorm() + 0.05 * down * down;
  };
  ts::JointVec best{0, 0, 0, q4};
  double bc = 1e9;
  for (double a = -0.8; a <= 0.8; a += 0.02) {
    for (double b = -1.2; b <= 0.6; b += 0.02) {
      for (double d = -0.2; d <= 0.2; d += 0.05) {
        const ts::JointVec q{a, b, -M_PI / 2 - b + d, q4};
        const double c = cost(q);
        if (c < bc) {
          bc = c;
          best = q;
        }
      }
    }
  }
  for (double step = 0.01; step > 1e-5; step *= 0.5) {
    bool improved = true;
    while (improved) {
      improved = false;
      for (int j = 0; j < 3; ++j) {
        for (double s : {-step, step}) {
          ts::JointVec q = best;
          q[static_cast<std::size_t>(j)] += s;
          const double c = cost(q);
          if (c < bc) {
            bc = c;
            best = q;
            improved = true;
          }
        }
      }
    }
  }
  return best;
}

// Servo the joints to q (P control on the velocity command), stepping the sim.
inline void drive(ts::Simulator& sim, const ts::JointVec& q, double max_s) {
  triton::hw::ArmJointVelocityCommand cmd;
  for (double t = 0; t < max_s; t += 0.02) {
    cmd.clear_qdot_radps();
    double err = 0;
    for (std::size_t j = 0; j < ts::kArmJoints; ++j) {
      const double e = q[j] - sim.arm().q()[j];
      err = std::max(err, std::abs(e));
      cmd.add_qdot_radps(std::clamp(3.0 * e, -0.5, 0.5));
    }
    sim.set_arm_velocity(cmd);
    sim.step(0.02);
    if (err < 1e-4) {
      break;
    }
  }
}

inline void wrist(ts::Simulator& sim, double rate, double seconds) {
  triton::hw::ArmJointVelocityCommand cmd;
  for (double r : {0.0, 0.0, 0.0, rate}) {
    cmd.add_qdot_radps(r);
  }
  sim.set_arm_velocity(cmd);
  sim.step(seconds);
}

inline void grip(ts::Simulator& sim, triton::hw::GripperCommand::Action a) {
  triton::hw::GripperCommand g;
  g.set_action(a);
  g.set_speed(1.0);
  sim.set_gripper(g);
  sim.step(2.5);
}

}  // namespace triton::sim::testing
