// Shared rig of the intervention tests: the full intervention through triton::autonomy::Autonomy on
// the lock-step simulator: dock, detect the valve and the connector, home and calibrate
// the arm, turn the valve, unplug the hot stab, undock, redock, plug it back, park, undock. The
// autonomy sees only the hardware-interface messages; the tests score with the simulator's ground
// truth.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <iostream>
#include <string>

#include "campaign.hpp"
#include "triton/phase.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::autonomy::testing {

using telemetry::Phase;

struct Rig {
  triton::config::SimConfig scfg;
  triton::sim::Simulator sim;
  Autonomy a;
  Inputs in;
  Outputs last;
  std::uint32_t seq = 0;
  std::string log;

  // sim_tweak changes the tank world before the simulator is built (a leak, the battery).
  Rig(std::uint64_t seed, const std::function<void(AutonomyConfig&)>& tweak = {},
      const std::function<void(triton::config::SimConfig&)>& sim_tweak = {})
      : scfg(tank(sim_tweak)),
        sim(scfg, triton::sim::load_assets(scfg, triton::test::source_dir()), seed),
        a(make(sim, seed, tweak)) {}

  static triton::config::SimConfig tank(
      const std::function<void(triton::config::SimConfig&)>& sim_tweak) {
    auto c =
        triton::sim::load_scenario(triton::test::source_dir() + "/config/scenarios/tank.pbtxt");
    if (sim_tweak)
      sim_tweak(c);
    return c;
  }
  static AutonomyConfig make(const triton::sim::Simulator& s, std::uint64_t seed,
                             const std::function<void(AutonomyConfig&)>& tweak) {
    AutonomyConfig c = campaign::vehicle_config(triton::test::source_dir(), s, seed);
    c.manipulation = load_manipulation_config(triton::test::source_dir());
    c.manipulation.enabled = true;
    if (tweak)
      tweak(c);
    return c;
  }
  cmd::Command& command() {
    in.commands.push_back(
        campaign::make_command("c" + std::to_string(seq + 1), seq + 1, sim.time_s()));
    ++seq;
    return in.commands.back();
  }
  const Outputs& step() {
    const double t = sim.time_s();
    last = a.update(in, t);
    for (const auto& e : last.events) {
      log += std::to_string(t) + " s: " + e + "\n";
      if (e.find("reached ") != std::string::npos) {
        const triton::sim::Pose T_p_e = sim.T_w_p().inverse() * sim.T_w_e();
        const Eigen::Vector3d tip = T_p_e.translation();
        char buf[256];
        std::snprintf(
            buf, sizeof buf,
            "    truth: tip %.4f %.4f %.4f; cross %.4f %.4f %.4f; handle %.4f %.4f %.4f\n", tip.x(),
            tip.y(), tip.z(), sim.valve().cross_p().x(), sim.valve().cross_p().y(),
            sim.valve().cross_p().z(), sim.hotstab().handle_p().x(), sim.hotstab().handle_p().y(),
            sim.hotstab().handle_p().z());
        log += buf;
      }
    }
    in = campaign::step_sim(sim, last, 0.1);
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
  Phase phase() const { return a.phase(); }
};

}  // namespace triton::autonomy::testing
