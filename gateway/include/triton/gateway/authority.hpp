// Command authority at the gateway: one operator in control at a time, the
// others watch. A component: no I/O, time passed in (the gateway's monotonic clock, s, so that
// a step of the wall clock neither lapses control at once nor holds it for the step).
//
// Operators are named by the gateway, not by themselves: with CURVE the name is
// the ZAP user id of the client's key (allowed-keys file), on plain loopback
// sockets it is the command's issuer.
#pragma once

#include <optional>
#include <string>

#include "triton/command.pb.h"

namespace triton::gateway {

struct AuthorityConfig {
  bool require_control = false;  // true: nobody in control -> commands (but ping) DENIED
  double lapse_s =
      0;  // control lapses after this long without a command from the holder, s; 0 = never
};

class Authority {
 public:
  explicit Authority(AuthorityConfig config);  // throws std::invalid_argument on lapse_s < 0

  // A command from operator `who`. Returns the ack the gateway answers with
  // itself (request/release control, or a denial with its reason), or nullopt:
  // forward the command to the vehicle. Ping and Abort are forwarded from anyone: an abort
  // from someone not in control is an emergency abort, counted with who sent it.
  std::optional<cmd::Ack> check(const std::string& who, const cmd::Command& c, double now_s);
  // Lapse control after lapse_s of silence. True if the holder changed.
  bool update(double now_s);

  const std::string& holder() const { return holder_; }
  // Changes of holder since start (request, release, lapse).
  unsigned long changes() const { return changes_; }
  unsigned long denied() const { return denied_; }
  // Aborts from operators not in control (watchers, or nobody in control), and the last one's
  // sender.
  unsigned long emergency_aborts() const { return emergency_aborts_; }
  const std::string& last_abort_by() const { return last_abort_by_; }
  // The state for tlm.authority (header left for the publisher); since_s is moved by
  // stamp_offset_s into the clock of the stamps that leave (wall minus monotonic).
  cmd::ControlState state(double stamp_offset_s = 0) const;

 private:
  AuthorityConfig config_;
  std::string holder_;
  double since_s_ = 0;
  double last_heard_s_ = 0;
  unsigned long changes_ = 0;
  unsigned long denied_ = 0;
  unsigned long emergency_aborts_ = 0;
  std::string last_abort_by_;
};

}  // namespace triton::gateway
