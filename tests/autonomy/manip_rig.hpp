// Rig of the Manipulation component tests: the real lock-step simulator (tank), docked by the
// docking-only Autonomy (manipulation disabled, holding the push), then the component under
// test drives the arm and the gripper directly (the vehicle stays seated: the simulator latches
// it while the push is kept). Scored with the simulator's ground truth.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "campaign.hpp"
#include "triton/autonomy/manipulation.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::autonomy::testing {

struct ManipRig {
  triton::config::SimConfig scfg;
  triton::sim::Simulator sim;
  ManipulationConfig mc;
  Manipulation m;
  ManipInputs in;
  ManipOutputs last;
  std::string log;
  // The gripper was commanded open while a free hot stab was in the jaws (never allowed).
  bool opened_with_free_stab = false;
  // Pin the vehicle on the docking seat every step (perception tests: no docking run).
  bool pin_on_seat = false;

  // adjust (optional) changes the vehicle's manipulation config before it is built.
  explicit ManipRig(std::uint64_t seed,
                    const std::function<void(ManipulationConfig&)>& adjust = nullptr)
      : scfg(triton::sim::load_scenario(triton::test::source_dir() +
                                        "/config/scenarios/tank.pbtxt")),
        sim(scfg, triton::sim::load_assets(scfg, triton::test::source_dir()), seed),
        mc(enabled(load_manipulation_config(triton::test::source_dir()), adjust)),
        m(mc) {}

  static ManipulationConfig enabled(ManipulationConfig c,
                                    const std::function<void(ManipulationConfig&)>& adjust) {
    c.enabled = true;
    if (adjust)
      adjust(c);
    return c;
  }

  // Dock with the docking-only mission (it keeps pushing on the seat); the last thruster
  // setpoints (the push) stay applied afterwards.
  bool dock(double max_s = 300) {
    AutonomyConfig ac = campaign::vehicle_config(triton::test::source_dir(), sim, 0);
    ac.manipulation.enabled = false;
    ac.docked_hold_s = 36000;
    Autonomy a(ac);
    Inputs ain;
    ain.commands.push_back(campaign::make_command("start", 1, sim.time_s()));
    ain.commands.back().mutable_start();
    const double end = sim.time_s() + max_s;
    while (sim.time_s() < end) {
      const Outputs o = a.update(ain, sim.time_s());
      ain = campaign::step_sim(sim, o, 0.1);
      if (sim.docked()) {
        for (int k = 0; k < 10; ++k)  // settle on the seat
          ain = campaign::step_sim(sim, a.update(ain, sim.time_s()), 0.1);
        return sim.docked();
      }
    }
    return false;
  }

  const ManipOutputs& step() {
    const double t = sim.time_s();
    last = m.update(in, t);
    for (const auto& e : last.events)
      log += std::to_string(t) + " s: " + e + "\n";
    sim.set_arm_velocity(last.arm_qdot);
    if (last.gripper) {
      const auto g0 = sim.truth();
      if (last.gripper->action() == triton::hw::GripperCommand::ACTION_OPEN &&
          g0.hotstab_state() == triton::sim::HOTSTAB_FREE && g0.hotstab_grasped())
        opened_with_free_stab = true;
      sim.set_gripper(*last.gripper);
    }
    if (pin_on_seat) {
      const triton::sim::Pose T = sim.T_w_p() * sim.panel().T_p_b_dock();
      sim.body().p_w = T.translation();
      sim.body().q_w_b = Eigen::Quaterniond(T.linear());
      sim.body().v_b.setZero();
      sim.body().w_b.setZero();
    }
    const triton::sim::SensorOutputs so = sim.step(0.1);
    in = ManipInputs();
    in.arm_state = so.arm_state;
    in.arm_currents = so.arm_currents;
    in.images = so.images;
    return last;
  }
  bool run_until(const std::function<bool()>& pred, double max_s) {
    const double end = sim.time_s() + max_s;
    while (sim.time_s() < end) {
      step();
      if (pred())
        return true;
    }
    return false;
  }
  bool targeting(const std::string& name) const {
    return m.target().has_value() && m.target()->name == name;
  }
  // Largest joint distance of the estimate from the park pose, rad.
  double from_park_rad() const {
    const arm::JointVec park = arm::joints_of(mc.arm.park_pose_rad(), "park_pose_rad");
    return (m.q() - park).cwiseAbs().maxCoeff();
  }
};

}  // namespace triton::autonomy::testing
