// The as-built world: a trial's vehicle, cameras and panel drawn around their drawings by the
// scenario's tolerances (SimConfig.as_built), as a real vehicle and panel differ from theirs.
// Pure: no I/O; deterministic for a config, assets and seed.
#pragma once

#include <cstdint>
#include <string>

#include "triton/config/sim.pb.h"
#include "triton/sim.pb.h"
#include "triton/sim/simulator.hpp"

namespace triton::sim {

struct DrawnWorld {
  triton::config::SimConfig cfg;  // the true world the simulator runs
  SimAssets assets;               // its true camera models (the template image is shared)
  AsBuiltWorld record;            // what was drawn (zeros and ones in a nominal world)
};

// cfg.world() == WORLD_NOMINAL: cfg and assets unchanged, record.as_built false.
// WORLD_AS_BUILT: every tolerance of cfg.as_built() drawn from `seed` (an independent stream,
// so the other components' noise is unchanged), the sensor overlay merged.
DrawnWorld draw_world(const triton::config::SimConfig& cfg, const SimAssets& assets, uint64_t seed);

// Why the world cannot be done ("" when it can): the heave thrusters cannot hold W - B with
// 20 % of their thrust to spare, or an object on the shelf is out of the arm's reach from the
// docked arm base.
std::string infeasible_reason(const triton::config::SimConfig& cfg);

}  // namespace triton::sim
