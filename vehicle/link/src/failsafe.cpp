#include "triton/link/failsafe.hpp"

#include <cmath>
#include <stdexcept>

namespace triton::link {

FailsafeAction failsafe_for(telemetry::Phase phase) {
  using telemetry::Phase;
  switch (phase) {
    case telemetry::PHASE_NAV_INIT:
      return FailsafeAction::kAbort;  // nothing started yet: do not begin blind
    case telemetry::PHASE_APPROACH:
    case telemetry::PHASE_CENTER:
    case telemetry::PHASE_DOCK_APPROACH:
    case telemetry::PHASE_UNDOCK:
      return FailsafeAction::kStopAndHold;
    case telemetry::PHASE_DOCK_PUSH:
    case telemetry::PHASE_REDOCK:
    case telemetry::PHASE_DETECT:
      return FailsafeAction::kStayDockedHold;
    case telemetry::PHASE_ARM_INIT:
    case telemetry::PHASE_VALVE_TURN:
    case telemetry::PHASE_CONNECTOR_UNPLUG:
    case telemetry::PHASE_CONNECTOR_PLUG:
    case telemetry::PHASE_ARM_PARK:
      return FailsafeAction::kFinishSafePark;
    case telemetry::PHASE_RUNNING:
      return FailsafeAction::kStopAndHold;
    default:
      return FailsafeAction::kNone;  // idle, done, abort, unspecified
  }
}

LinkLossFailsafe::LinkLossFailsafe(FailsafeConfig cfg) : cfg_(cfg) {
  if (!std::isfinite(cfg_.link_loss_s) || cfg_.link_loss_s <= 0)
    throw std::invalid_argument("failsafe link_loss_s must be > 0, got " +
                                std::to_string(cfg_.link_loss_s));
  if (!std::isfinite(cfg_.escalate_after_s) || cfg_.escalate_after_s < 0)
    throw std::invalid_argument("failsafe escalate_after_s must be >= 0 (0 = never), got " +
                                std::to_string(cfg_.escalate_after_s));
}

LinkLossFailsafe::Output LinkLossFailsafe::update(double now_s, telemetry::Phase phase,
                                                  double last_heard_s) {
  Output o;
  const double silent_s = now_s - last_heard_s;
  if (silent_s < cfg_.link_loss_s) {
    o.recovered = lost_;
    lost_ = false;
    escalated_ = false;
    action_ = FailsafeAction::kNone;
    return o;
  }
  o.lost = true;
  if (!lost_) {
    // The action is chosen once, in the phase the loss was detected in.
    lost_ = true;
    o.triggered = true;
    action_ = failsafe_for(phase);
  }
  const bool holding = action_ == FailsafeAction::kStayDockedHold ||
                       action_ == FailsafeAction::kStopAndHold ||
                       action_ == FailsafeAction::kFinishSafePark;
  std::string held;
  if (holding && cfg_.escalate_after_s > 0 && !escalated_ &&
      silent_s >= cfg_.link_loss_s + cfg_.escalate_after_s) {
    escalated_ = true;
    o.escalated = true;
    held = std::string(" after ") + to_string(action_) + " for " +
           std::to_string(silent_s - cfg_.link_loss_s) + " s (escalate_after_s " +
           std::to_string(cfg_.escalate_after_s) + " s)";
    action_ = FailsafeAction::kAbort;
  }
  o.action = action_;
  o.reason = "no surface message on any link for " + std::to_string(silent_s) + " s (limit " +
             std::to_string(cfg_.link_loss_s) + " s): " + to_string(action_) + held;
  return o;
}

}  // namespace triton::link
