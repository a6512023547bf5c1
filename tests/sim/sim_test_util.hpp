// Helpers shared by the simulator tests: scenario loading from the source tree.
#pragma once

#include <cstdlib>
#include <string>

#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::sim::testing {

inline std::string source_dir() {
  const char* d = std::getenv("TRITON_SOURCE_DIR");
  return d ? d : TRITON_TEST_SOURCE_DIR;
}

inline triton::config::SimConfig scenario(const std::string& name) {
  return load_scenario(source_dir() + "/config/scenarios/" + name + ".pbtxt");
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
  return load_assets(cfg, source_dir());
}

inline triton::hw::ThrusterSetpoints setpoints(std::initializer_list<double> s) {
  triton::hw::ThrusterSetpoints sp;
  for (double v : s) {
    sp.add_setpoint(v);
  }
  return sp;
}

}  // namespace triton::sim::testing
