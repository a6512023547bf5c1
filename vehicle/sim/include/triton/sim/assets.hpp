// Loading the simulator's files (the only I/O of triton_sim): scenario
// config, camera calibrations and the panel template image.
#pragma once

#include <string>

#include "triton/sim/as_built.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::sim {

// Load config/scenarios/<name>.pbtxt or a path; validated by the schema.
triton::config::SimConfig load_scenario(const std::string& path);
// Read the calibration YAMLs and the template named in cfg, relative to root_dir.
SimAssets load_assets(const triton::config::SimConfig& cfg, const std::string& root_dir);
// The world where its calibration day is held: in the water and basin of
// root_dir/config/scenarios/<water_scenario>.pbtxt (calibration_views.hpp in_water_of), or the
// world itself when water_scenario is empty.
DrawnWorld calibration_world(const DrawnWorld& world, const std::string& water_scenario,
                             const std::string& root_dir);

}  // namespace triton::sim
