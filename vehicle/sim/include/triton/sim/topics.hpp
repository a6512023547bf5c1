// Simulator-only topics. Ground truth travels on its own socket
// (SimNodeConfig.truth_bind), never on the hardware interface.
#pragma once

#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"
#include "triton/msg/topics.hpp"
#include "triton/sim.pb.h"

namespace triton::sim::topics {

inline constexpr msg::Topic<triton::sim::GroundTruth> kGroundTruth{"sim.truth"};
// Fixes of the surface USBL head at measurement time (for the gateway).
inline constexpr msg::Topic<triton::hw::UsblFix> kSurfaceUsbl{"surface.usbl"};
// A sensor fault to inject (triton-sim subscribes to it on its actuator socket; tests and
// campaign tools publish it). start_s is simulated time; one in the past begins now.
inline constexpr msg::Topic<triton::config::SimFault> kFault{"sim.fault"};

}  // namespace triton::sim::topics
