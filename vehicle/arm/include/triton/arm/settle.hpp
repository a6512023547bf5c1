// The final settle at a precise waypoint (implemented in planner.cpp).
#pragma once

#include <string>

#include "triton/arm/controller.hpp"
#include "triton/config/arm.pb.h"

namespace triton::arm {

// The final settle at a precise waypoint (tolerance <= ArmConfig.position_tolerance_m): the
// controller's `reached` is the moment the tip enters the tolerance, ~position_tolerance_m off
// along the approach; the settle keeps servoing until the believed error is within
// settle_tolerance_m or settle_max_s has passed since the tip first came inside (encoder
// counts may keep the believed error above a tight tolerance). Waypoints with a looser
// tolerance (transition, abort lift) pass straight through. Once settled, a waypoint stays
// reached while the controller says so; a new waypoint name (or reset()) settles afresh.
class WaypointSettle {
 public:
  explicit WaypointSettle(const triton::config::ArmConfig& cfg);
  bool update(const Waypoint& w, const Controller::Output& o, double t_s);
  void reset();

 private:
  double tolerance_m_, settle_tolerance_m_, settle_max_s_;
  std::string name_;
  double since_s_ = -1;
  bool settled_ = false;
};

}  // namespace triton::arm
