// Bookkeeping of commands relayed from surface clients to the vehicle: who
// sent what, when, and where each ack goes back. A component: no I/O, time
// passed in (monotonic seconds).
#pragma once

#include <cstddef>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "triton/command.pb.h"

namespace triton::gateway {

struct CommandRelayConfig {
  double command_timeout_s = 10;   // no ack at all within this -> UNKNOWN to the client, s
  std::size_t max_pending = 1024;  // commands in flight at once, count
  // Final answers kept to answer a client's resend (on any link) without sending the command
  // again: for this long, s, and at most this many.
  double answered_memory_s = 300;
  std::size_t answered_max = 4096;
};

// header.source of the gateway's messages and of the answers it gives itself.
inline constexpr const char* kGatewaySource = "triton-gateway";

// An ack the gateway gives itself (refusals, authority answers, failures at the timeout):
// the command's id, sequence and issuer, stamped now_s, source "triton-gateway".
cmd::Ack make_gateway_ack(const cmd::Command& c, cmd::Result r, const std::string& why,
                          double now_s);

class CommandRelay {
 public:
  struct Reply {
    std::string client;  // routing identity of the client
    cmd::Ack ack;
  };

  explicit CommandRelay(CommandRelayConfig config);

  // A command from `client`. Returns an immediate reply when it must not be
  // forwarded (too many in flight); otherwise nullopt: forward it, then call
  // forwarded() (or forward_failed() if the vehicle link refused it).
  std::optional<Reply> admit(const std::string& client, const cmd::Command& c, double now_s);
  void forwarded(const std::string& client, const cmd::Command& c, double now_s);
  Reply forward_failed(const std::string& client, const cmd::Command& c, const std::string& why,
                       double now_s);

  // An ack from the vehicle. Returns where it goes (with round_trip_s set),
  // or nullopt if no client is waiting for it (e.g. sent before a restart).
  std::optional<Reply> on_ack(const cmd::Ack& ack, double now_s);

  // Commands with no ack within command_timeout_s get an UNKNOWN reply (the vehicle may have
  // run it and its ack been lost); entries
  // that already had an ack are forgotten after the same time without more.
  std::vector<Reply> expire(double now_s);

  // Exactly-once across links and resends: a command whose final answer was given (on the
  // tether, over the acoustic link via remember(), or UNKNOWN at the timeout) is answered
  // again from memory, marked duplicate, instead of being sent again.
  std::optional<Reply> repeat(const std::string& client, const cmd::Command& c) const;
  // A final answer given on another path (the acoustic link's), for repeat().
  void remember(const cmd::Ack& final_ack, double now_s);
  // The answers that entered the memory, or replaced one in it (a DONE after an ACCEPTED),
  // since the last call, oldest first: for the node to keep on disk (answered_path).
  std::vector<cmd::Ack> take_recorded();
  // The answers kept before a restart, oldest first (a later one for the same command
  // replaces an earlier): remembered as of now_s, so they are kept answered_memory_s from the
  // restart. Not handed back by take_recorded().
  void restore(const std::vector<cmd::Ack>& acks, double now_s);
  // Forwarded on the tether and not answered yet.
  bool in_flight(const cmd::Command& c) const;
  std::size_t answered() const { return answered_.size(); }

  std::size_t pending() const { return pending_.size(); }
  double last_round_trip_s() const { return last_round_trip_s_; }
  unsigned long delivered() const { return delivered_; }
  unsigned long failed() const { return failed_; }

 private:
  struct Entry {
    std::string client;
    cmd::Command command;
    double forwarded_s;
    double last_ack_s;
    bool acked;
  };
  using Key = std::pair<std::string, std::string>;  // issuer, command id

  CommandRelayConfig config_;
  std::map<Key, Entry> pending_;
  std::map<Key, std::pair<cmd::Ack, double>> answered_;  // final ack, when given
  std::deque<Key> answered_order_;
  std::vector<cmd::Ack> recorded_;  // for take_recorded()
  double last_round_trip_s_ = 0;
  unsigned long delivered_ = 0;
  unsigned long failed_ = 0;
};

}  // namespace triton::gateway
