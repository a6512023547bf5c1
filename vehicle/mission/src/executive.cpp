#include "triton/mission/executive.hpp"

#include <cmath>
#include <stdexcept>

#include "triton/geometry.hpp"
#include "triton/mission_rules.hpp"
#include "triton/msg/command.hpp"

namespace triton::mission {

using telemetry::Phase;

Executive::Executive(ExecutiveConfig config)
    : config_(std::move(config)), ledger_(config_.command_memory) {
  if (config_.responder.empty()) {
    throw std::invalid_argument("Executive: responder name must not be empty");
  }
}

void Executive::enter(Phase p, double t_s, const std::string& why) {
  last_event_ = phase_name(phase_) + " -> " + phase_name(p) + ": " + why;
  phase_ = p;
  phase_start_s_ = t_s;
  waiting_for_step_ = step_mode_ && p != telemetry::PHASE_IDLE && p != telemetry::PHASE_DONE &&
                      p != telemetry::PHASE_ABORT;
}

void Executive::observe_time(double t_s) {
  if (!have_time_) {
    have_time_ = true;
    phase_start_s_ = t_s;
    now_s_ = t_s;
  }
  if (t_s > now_s_)
    now_s_ = t_s;
}

cmd::Ack Executive::handle(const cmd::Command& command, double t_s) {
  observe_time(t_s);
  if (auto seen = ledger_.find(command.issuer(), command.command_id())) {
    seen->set_duplicate(true);
    return *seen;
  }
  const cmd::Ack result = execute(command, t_s);
  cmd::Ack ack = msg::ack_for(command, result.result(), result.reason(), t_s, config_.responder);
  ledger_.record(ack);
  return ack;
}

bool Executive::active() const {
  return phase_active(phase_);
}

bool Executive::hold(double t_s, const std::string& why) {
  observe_time(t_s);
  if (!active() || paused_)
    return false;
  paused_ = true;
  last_event_ = why;
  return true;
}

void Executive::restore_phase(Phase p, double t_s, const std::string& why) {
  observe_time(t_s);
  started_ = p != telemetry::PHASE_IDLE;
  mission_start_s_ = t_s;
  paused_ = false;
  phase_attempt_ = 1;
  enter(p, t_s, why);
  waiting_for_step_ = false;  // taken up as it was, not begun again
}

bool Executive::abort(double t_s, const std::string& why) {
  observe_time(t_s);
  if (!active())
    return false;
  paused_ = false;
  resume_blocked_.clear();
  enter(telemetry::PHASE_ABORT, t_s, why);
  return true;
}

cmd::Ack Executive::execute(const cmd::Command& c, double t_s) {
  cmd::Ack ack;
  auto reject = [&](cmd::Result r, const std::string& why) {
    ack.set_result(r);
    ack.set_reason(msg::action_name(c) + " " + why);
    last_event_ = "rejected " + ack.reason();
    return ack;
  };
  auto accept = [&](cmd::Result r, const std::string& note) {
    ack.set_result(r);
    ack.set_reason(note);
    ++executed_;
    return ack;
  };
  // The phase rules are the consoles' table (triton/mission_rules.hpp), so that a console
  // never offers a command this rejects for its state.
  if (c.action_case() != cmd::Command::ACTION_NOT_SET) {
    telemetry::MissionStatus state;
    state.set_phase(phase_);
    state.set_paused(paused_);
    state.set_step_mode(step_mode_);
    state.set_waiting_for_step(waiting_for_step_);
    state.set_settling(settling_);
    state.set_resume_blocked(resume_blocked_);
    const Legality rule = command_legality(c.action_case(), state);
    if (!rule.legal) {
      return reject(cmd::RESULT_TEMPORARILY_REJECTED,
                    "not allowed in phase " + phase_name(phase_) + ": " + rule.why);
    }
  }

  switch (c.action_case()) {
    case cmd::Command::kStart:
      started_ = true;
      mission_start_s_ = t_s;
      paused_ = false;
      resume_blocked_.clear();
      phase_attempt_ = 1;
      enter(config_.phases_driven ? telemetry::PHASE_NAV_INIT : telemetry::PHASE_RUNNING, t_s,
            "start by " + c.issuer());
      return accept(cmd::RESULT_ACCEPTED, "mission started");
    case cmd::Command::kAbort:
      abort(t_s, "abort by " + c.issuer());
      return accept(cmd::RESULT_ACCEPTED, "aborting: release, reverse thrust, back off, hold");
    case cmd::Command::kPause:
      hold(t_s, "paused by " + c.issuer());  // legal: active and not paused
      return accept(cmd::RESULT_DONE, "paused");
    case cmd::Command::kResume:
      paused_ = false;
      last_event_ = "resumed by " + c.issuer();
      return accept(cmd::RESULT_DONE, "resumed");
    case cmd::Command::kStep:
      waiting_for_step_ = false;
      last_event_ = "step: " + phase_name(phase_) + " begins";
      return accept(cmd::RESULT_DONE, phase_name(phase_) + " begins");
    case cmd::Command::kSetStepMode:
      step_mode_ = c.set_step_mode().enabled();
      if (!step_mode_)
        waiting_for_step_ = false;
      last_event_ = std::string("step mode ") + (step_mode_ ? "on" : "off");
      return accept(cmd::RESULT_DONE, last_event_);
    case cmd::Command::kSetPanelHeadingPrior: {
      const auto& p = c.set_panel_heading_prior();
      if (!std::isfinite(p.yaw_w_p_rad()) || std::abs(p.yaw_w_p_rad()) > 2 * M_PI) {
        return reject(cmd::RESULT_DENIED,
                      "denied: yaw_w_p_rad must be finite within [-2 pi, 2 pi], got " +
                          std::to_string(p.yaw_w_p_rad()));
      }
      if (!std::isfinite(p.sigma_rad()) || p.sigma_rad() <= 0) {
        return reject(cmd::RESULT_DENIED,
                      "denied: sigma_rad must be > 0, got " + std::to_string(p.sigma_rad()));
      }
      have_heading_prior_ = true;
      heading_prior_rad_ = triton::geometry::wrap_pi(p.yaw_w_p_rad());
      heading_prior_sigma_rad_ = p.sigma_rad();
      ++heading_prior_count_;
      last_event_ = "panel heading prior set to " + std::to_string(heading_prior_rad_) + " rad";
      return accept(cmd::RESULT_DONE, last_event_);
    }
    case cmd::Command::kPing:
      return accept(cmd::RESULT_DONE, "pong");
    case cmd::Command::kRequestControl:
    case cmd::Command::kReleaseControl:
      // Command authority is held at the surface gateway, which answers these itself.
      return reject(cmd::RESULT_DENIED, "denied: " + msg::action_name(c) +
                                            " is answered by the gateway, not the vehicle");
    case cmd::Command::ACTION_NOT_SET:
      break;
  }
  ack.set_result(cmd::RESULT_UNSUPPORTED);
  ack.set_reason("command has no action this vehicle knows (newer client?)");
  last_event_ = "rejected unsupported command " + c.command_id();
  return ack;
}

telemetry::MissionStatus Executive::update(double t_s) {
  observe_time(t_s);
  telemetry::MissionStatus s;
  s.mutable_header()->set_stamp_s(now_s_);
  s.mutable_header()->set_source(config_.responder);
  s.set_phase(phase_);
  s.set_step_mode(step_mode_);
  s.set_waiting_for_step(waiting_for_step_);
  s.set_paused(paused_);
  s.set_time_in_phase_s(now_s_ - phase_start_s_);
  s.set_mission_time_s(started_ ? now_s_ - mission_start_s_ : 0.0);
  s.set_last_event(last_event_);
  s.set_phase_attempt(phase_attempt_);
  s.set_settling(settling_);
  s.set_resume_blocked(resume_blocked_);
  return s;
}

}  // namespace triton::mission
