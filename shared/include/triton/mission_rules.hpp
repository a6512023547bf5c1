// Which supervisor commands are legal in which mission state: one table for
// the executive (vehicle/mission) and the consoles, so a console never
// offers a command the vehicle would reject for its phase.
#pragma once

#include <string>

#include "triton/command.pb.h"
#include "triton/phase.hpp"
#include "triton/telemetry.pb.h"

namespace triton {

// A mission is active (something runs that can be paused or aborted) in
// every phase but IDLE, DONE and ABORT (and the unknown UNSPECIFIED).
inline bool phase_active(telemetry::Phase p) {
  return p != telemetry::PHASE_UNSPECIFIED && p != telemetry::PHASE_IDLE &&
         p != telemetry::PHASE_DONE && p != telemetry::PHASE_ABORT;
}

struct Legality {
  bool legal = false;
  std::string why;  // when not legal: the rule, e.g. "start is legal in IDLE, DONE or ABORT"
};

// The executive's rules (docs/protocol.md, "Command rules of the vehicle").
inline Legality command_legality(cmd::Command::ActionCase action,
                                 const telemetry::MissionStatus& s) {
  const bool active = phase_active(s.phase());
  switch (action) {
    case cmd::Command::kStart:
      if (s.phase() == telemetry::PHASE_UNSPECIFIED)
        return {false, "phase unknown"};
      if (active)
        return {false, "start is legal in IDLE, DONE or ABORT"};
      if (!s.settling().empty())
        return {false, "the " + s.settling() + " is still under way"};
      return {true, ""};
    case cmd::Command::kAbort:
      return active ? Legality{true, ""} : Legality{false, "nothing is running to abort"};
    case cmd::Command::kPause:
      if (!active)
        return {false, "pause is legal in a running phase"};
      return s.paused() ? Legality{false, "already paused"} : Legality{true, ""};
    case cmd::Command::kResume:
      if (!s.paused())
        return {false, "mission is not paused"};
      if (!s.resume_blocked().empty())
        return {false, s.resume_blocked()};
      return {true, ""};
    case cmd::Command::kStep:
      if (!s.step_mode())
        return {false, "step mode is off"};
      return s.waiting_for_step() ? Legality{true, ""}
                                  : Legality{false, "no phase is waiting for a step"};
    case cmd::Command::ACTION_NOT_SET:
      return {false, "command has no action"};
    default:
      // No phase rule: set_step_mode, set_panel_heading_prior, ping and the
      // gateway-level commands (parameters and authority are checked on receipt).
      return {true, ""};
  }
}

}  // namespace triton
