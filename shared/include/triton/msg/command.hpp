// Commands and acks over ZeroMQ DEALER (client) <-> ROUTER (server).
// Wire: the DEALER sends [kind "cmd"][Command]; the server answers with one
// or more [kind "ack"][Ack] frames (the ROUTER adds/strips the identity).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "triton/command.pb.h"

namespace triton::msg {

class SocketMonitor;

// True for every result but IN_PROGRESS: the request/ack exchange is over.
// (A long action that was ACCEPTED may later report DONE or FAILED on the
// tlm.ack telemetry topic.)
bool is_final(cmd::Result r);
// Short upper-case name, e.g. "ACCEPTED", "TEMPORARILY_REJECTED".
std::string result_name(cmd::Result r);
// Name of the command's action, e.g. "start", or "unknown".
std::string action_name(const cmd::Command& c);
// The ack of `c` (its id, sequence and issuer) with a result and reason, stamped by `source`.
cmd::Ack ack_for(const cmd::Command& c, cmd::Result result, const std::string& reason,
                 double stamp_s, std::string_view source);

// A command's frames [kind "cmd"][payload] from a DEALER; false when it cannot be queued now
// (nothing sent).
bool send_command_frames(zmq::socket_t& dealer, const std::string& payload);
// A message [identity][kind][payload] as a ROUTER received it (`frames`, `count` frames in
// all): "" and *c filled when it is a command, else why it is not, for the sender's answer.
std::string check_command_frames(const std::vector<zmq::message_t>& frames, std::size_t count,
                                 cmd::Command* c);
// The answer to a message that is not a command: DENIED with the reason, carrying the
// command's id, sequence and issuer as far as its payload parsed.
cmd::Ack malformed_command_ack(const cmd::Command& parsed, const std::string& why, double stamp_s,
                               std::string_view source);

// Server side: a ROUTER that receives commands and replies to their sender.
class CommandServer {
 public:
  struct Request {
    std::string identity;  // ROUTER routing id of the sender
    cmd::Command command;
    std::string payload;  // the command as received (for forwarding)
  };

  // `responder` signs the answers the server gives itself (malformed requests).
  CommandServer(zmq::context_t& ctx, const std::string& endpoint,
                std::string responder = "command-server");

  // Next well-formed request waiting, without blocking; malformed ones are
  // counted, answered DENIED with the reason (malformed_command_ack) and skipped.
  std::optional<Request> receive();
  // Send an ack to a sender. Returns false if the peer is gone.
  bool reply(const std::string& identity, const cmd::Ack& ack);

  std::uint64_t malformed() const { return malformed_; }
  std::string endpoint() const;
  zmq::socket_t& socket() { return socket_; }

 private:
  zmq::socket_t socket_;
  std::string responder_;
  std::uint64_t malformed_ = 0;
};

// The gateway's tether link checks: Ping commands from this issuer (one per
// GatewayConfig.link_ping_period_s) that the vehicle node answers itself, outside the
// mission, as proof that the surface is there (its link-loss failsafe).
inline constexpr std::string_view kLinkPingIssuer = "triton-gateway/link";

// Client side: a DEALER that sends commands and collects their acks.
class CommandClient {
 public:
  struct Options {
    double ack_timeout_s = 2.0;  // wait for the first ack before resending, s
    unsigned retries = 3;        // resends (same id) after a timeout
    double done_timeout_s = 10;  // wait for the final ack after a non-final one, s
  };

  // immediate = true: commands are only queued to a connected peer; send()
  // fails at once when there is none (the gateway uses this toward the
  // vehicle so that no stale command is delivered after a link comes back).
  // Such a client also watches its connection: see connected().
  CommandClient(zmq::context_t& ctx, const std::string& endpoint, std::string issuer,
                bool immediate = false);
  // Commands still queued when the client goes are dropped, not delivered
  // late: a command nobody waits for any more must not run.
  ~CommandClient();
  CommandClient(const CommandClient&) = delete;
  CommandClient& operator=(const CommandClient&) = delete;

  // A new command from this issuer: fresh id, next sequence number, issued_s.
  cmd::Command make(double issued_s);

  // Queue a command (non-blocking). False if it could not be queued.
  bool send(const cmd::Command& c);
  bool send_payload(const std::string& payload);
  // Next ack, waiting up to `timeout`; malformed frames are counted and skipped.
  std::optional<cmd::Ack> receive(std::chrono::milliseconds timeout);

  // Send `c` and wait for its final ack, resending the same command after
  // ack_timeout_s without any ack, up to `retries` times. on_ack sees every
  // ack of this command. Returns the final ack, or the last non-final ack if
  // done_timeout_s ran out after it, or nullopt if nothing came back.
  std::optional<cmd::Ack> request(const cmd::Command& c, const Options& options,
                                  const std::function<void(const cmd::Ack&)>& on_ack = {});

  const std::string& issuer() const { return issuer_; }
  std::uint64_t malformed() const { return malformed_; }
  zmq::socket_t& socket() { return socket_; }

  // (immediate clients) True while a peer is connected with its handshake
  // done, so that send() can queue to it: telemetry on another socket can
  // arrive before this one has (re)connected. Always true otherwise.
  bool connected();
  // Wait up to `timeout` until connected() == want; returns whether it is.
  bool await_connected(bool want, std::chrono::milliseconds timeout);

 private:
  zmq::socket_t socket_;
  // ZMQ socket monitor of socket_ (immediate clients): handshakes minus disconnects.
  std::unique_ptr<SocketMonitor> monitor_;
  int peers_ = 0;
  std::string issuer_;
  std::string id_prefix_;
  std::uint32_t sequence_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace triton::msg
