// Helpers shared by the simulator tests: scenario loading from the source tree.
#pragma once

#include <string>

#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::sim::testing {

inline triton::config::SimConfig scenario(const std::string& name) {
  return load_scenario(triton::test::source_dir() + "/config/scenarios/" + name + ".pbtxt");
}

// The tank with neutral buoyancy and no cameras: for the mechanics tests.
inline triton::config::SimConfig quiet_tank() {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  return cfg;
}

inline SimAssets assets(const triton::config::SimConfig& cfg) {
  return load_assets(cfg, triton::test::source_dir());
}

inline triton::hw::ThrusterSetpoints setpoints(std::initializer_list<double> s) {
  triton::hw::ThrusterSetpoints sp;
  for (double v : s) {
    sp.add_setpoint(v);
  }
  return sp;
}

}  // namespace triton::sim::testing
