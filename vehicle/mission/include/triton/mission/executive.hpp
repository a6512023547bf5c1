// The mission executive: phases, the command rules of each phase, step mode,
// pause/resume and duplicate-safe command handling. A component: no I/O.
//
// Driven (the autonomy pipeline owns the phase logic), a started mission enters
// NAV_INIT; undriven (the command rules alone), it enters RUNNING.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "triton/command.pb.h"
#include "triton/command_ledger.hpp"
#include "triton/phase.hpp"
#include "triton/telemetry.pb.h"

namespace triton::mission {

struct ExecutiveConfig {
  std::size_t command_memory = 4096;    // commands remembered for duplicate detection, count
  std::string responder = "girona500";  // name put in acks' header.source
  // false: a started mission enters RUNNING (the executive without the autonomy
  // pipeline); true: start enters NAV_INIT and the owner (triton::autonomy::
  // Autonomy) drives the phases with advance().
  bool phases_driven = false;
};

class Executive {
 public:
  explicit Executive(ExecutiveConfig config);

  // Apply a command received at t_s. A command seen before (same issuer and
  // id) is not executed again: its earlier ack is returned, marked duplicate.
  cmd::Ack handle(const cmd::Command& command, double t_s);

  // The acks given before a restart (the node's ledger file), oldest first: those commands
  // are answered from them, marked duplicate, if they come again; nothing is executed.
  void restore(const std::vector<cmd::Ack>& acks) {
    for (const auto& a : acks)
      ledger_.record(a);
  }

  // Advance to t_s and return the status to publish.
  telemetry::MissionStatus update(double t_s);

  // Phase change decided by the owner of the mission logic (docking steps, timeouts).
  // In step mode the new phase waits for an explicit step (as for every phase).
  void advance(telemetry::Phase p, double t_s, const std::string& why) { enter(p, t_s, why); }
  // The owner's own pause (the link-loss failsafe): as a Pause command, without one; a Resume
  // command releases it. False when nothing is running or already paused.
  bool hold(double t_s, const std::string& why);
  // A restarted vehicle: the mission as it was before the restart, in phase p (no step wait),
  // running since t_s; the owner then holds it (hold()) or leaves it in ABORT.
  void restore_phase(telemetry::Phase p, double t_s, const std::string& why);
  // While set, a Resume is rejected with it (MissionStatus.resume_blocked): a hold only an
  // abort can end, e.g. a restart with the arm out. "" = resumable.
  void set_resume_blocked(std::string why) { resume_blocked_ = std::move(why); }
  const std::string& resume_blocked() const { return resume_blocked_; }
  // The owner's own abort (the link-loss failsafe): as an Abort command, without one. False
  // when nothing is running.
  bool abort(double t_s, const std::string& why);
  // A mission is running (not IDLE, DONE or ABORT).
  bool active() const;
  // Record an event without a phase change (shown as MissionStatus.last_event).
  void note(const std::string& event) { last_event_ = event; }
  void set_phase_attempt(unsigned a) { phase_attempt_ = a; }
  // The owner's manoeuvre that the phase still runs (e.g. "abort back-off"); "" = settled.
  // While set, a Start is rejected with it (MissionStatus.settling, triton/mission_rules.hpp).
  void set_settling(std::string what) { settling_ = std::move(what); }
  const std::string& settling() const { return settling_; }

  telemetry::Phase phase() const { return phase_; }
  bool waiting_for_step() const { return waiting_for_step_; }
  bool has_heading_prior() const { return have_heading_prior_; }
  double heading_prior_rad() const { return heading_prior_rad_; }
  double heading_prior_sigma_rad() const { return heading_prior_sigma_rad_; }
  // Incremented each time a heading prior command is accepted.
  unsigned long heading_prior_count() const { return heading_prior_count_; }
  bool step_mode() const { return step_mode_; }
  bool paused() const { return paused_; }
  // Commands executed (not counting duplicates), for tests and health.
  unsigned long executed() const { return executed_; }
  const std::string& last_event() const { return last_event_; }

 private:
  cmd::Ack execute(const cmd::Command& c, double t_s);
  void observe_time(double t_s);
  void enter(telemetry::Phase p, double t_s, const std::string& why);

  ExecutiveConfig config_;
  CommandLedger ledger_;
  telemetry::Phase phase_ = telemetry::PHASE_IDLE;
  double phase_start_s_ = 0;
  double mission_start_s_ = 0;
  bool started_ = false;
  bool step_mode_ = false;
  bool waiting_for_step_ = false;
  bool paused_ = false;
  std::string settling_;
  std::string resume_blocked_;
  bool have_heading_prior_ = false;
  double heading_prior_rad_ = 0;
  double heading_prior_sigma_rad_ = 0;
  unsigned long heading_prior_count_ = 0;
  unsigned phase_attempt_ = 1;
  unsigned long executed_ = 0;
  std::string last_event_ = "power on";
  double now_s_ = 0;
  bool have_time_ = false;
};

}  // namespace triton::mission
