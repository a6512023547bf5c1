// Link-loss failsafe of the vehicle (a component): when no message from the
// surface has arrived on any link (tether or acoustic) for link_loss_s, the
// vehicle takes the action the table in docs/acoustic.md defines for its
// phase. The node applies the action to the executive; this decides it.
#pragma once

#include <string>

#include "triton/failsafe_action.hpp"
#include "triton/telemetry.pb.h"

namespace triton::link {

// The actions and their names are shared with the surface (triton/failsafe_action.hpp).
using triton::FailsafeAction;
using triton::to_string;

// The table: what loss of every link does in each phase.
FailsafeAction failsafe_for(telemetry::Phase phase);

struct FailsafeConfig {
  double link_loss_s = 60;  // no surface message on any link for this long -> failsafe, s
  // A hold (stay docked, stop and hold station, finish and park) with still no surface for
  // this much longer becomes the mission's safe abort, s; 0 = hold until the surface is back.
  double escalate_after_s = 0;
};

class LinkLossFailsafe {
 public:
  explicit LinkLossFailsafe(FailsafeConfig cfg);  // throws std::invalid_argument

  struct Output {
    bool lost = false;       // all links lost for link_loss_s
    bool triggered = false;  // this update is the one that crossed the threshold
    bool recovered = false;  // a link came back after a loss
    bool escalated = false;  // this update turned the hold into the safe abort
    FailsafeAction action = FailsafeAction::kNone;
    std::string reason;
  };
  // `last_heard_s`: time of the last surface message on any link (vehicle clock).
  Output update(double now_s, telemetry::Phase phase, double last_heard_s);

 private:
  FailsafeConfig cfg_;
  bool lost_ = false;
  bool escalated_ = false;
  FailsafeAction action_ = FailsafeAction::kNone;
};

}  // namespace triton::link
