// The vehicle's end of the acoustic link (a component: frames in, frames and
// messages out, time passed in; the node owns the modem connection).
//  - command frames: HMAC + counter + age verified (forged, replayed, stale,
//    malformed rejected and counted), then the duplicate filter: a resend of a
//    command already executed is answered with the same result and not executed;
//  - USBL fix frames -> hw::UsblFix (received_s = now) for the EKF, the same
//    hardware-interface message the tether/simulator delivers on hw.usbl; the
//    same fix twice (a modem-level duplicate) is dropped, never fused twice;
//  - status and acks out through a priority queue with TTL (acks first, status
//    newest-first, stale status dropped).
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <utility>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/codec.hpp"
#include "triton/acoustic/link.hpp"
#include "triton/config/acoustic.pb.h"

namespace triton::link {

struct EndpointCounts {
  std::uint64_t frames = 0;           // frames received
  std::uint64_t commands = 0;         // new commands handed to the executive
  std::uint64_t duplicates = 0;       // resends answered from the duplicate filter
  std::uint64_t rejected = 0;         // forged + replayed + stale + malformed commands
  std::uint64_t usbl = 0;             // fixes decoded and handed on
  std::uint64_t usbl_duplicates = 0;  // the same fix again (a lost modem ack): dropped
  std::uint64_t bad_frames = 0;       // undecodable non-command frames
  std::uint64_t status_sent = 0;      // status frames queued
};

class AcousticEndpoint {
 public:
  // `last_accepted_counter`: restored from the node's persisted state (0 = none).
  AcousticEndpoint(const config::AcousticConfig& cfg, acoustic::Bytes key,
                   acoustic::IssuerTable issuers, std::uint32_t last_accepted_counter = 0);

  struct Received {
    std::optional<cmd::Command> command;  // new: execute it, then pass its ack to ack()
    std::optional<hw::UsblFix> usbl;      // for the EKF
    acoustic::VerifyResult verify = acoustic::VerifyResult::kAccepted;  // command frames
    bool duplicate = false;  // a resend: its ack was queued again, nothing to execute
  };
  // `now_s`: the vehicle's clock (USBL stamps unwrap against it, received_s is set from it);
  // `command_clock_s`: the gateway's time base (wall clock) for the commands' age check. The
  // two differ when the vehicle runs on the simulator's clock.
  Received on_frame(const acoustic::Bytes& frame, double now_s, double command_clock_s);
  Received on_frame(const acoustic::Bytes& frame, double now_s) {
    return on_frame(frame, now_s, now_s);
  }
  // The executive's (final) ack of a command from on_frame: remembered for
  // duplicates and queued. False if it cannot be encoded.
  bool ack(const cmd::Ack& a, double now_s);
  // Queue a status frame (superseding older queued ones). False if it cannot be encoded.
  bool status(const acoustic::VehicleStatus& s, double now_s);
  // The next frame to hand to the modem when it is free.
  std::optional<acoustic::Bytes> next_frame(double now_s);

  std::uint32_t last_counter() const { return verifier_.last_counter(); }
  const acoustic::VerifierCounts& verifier_counts() const { return verifier_.counts(); }
  const EndpointCounts& counts() const { return counts_; }
  std::size_t queued() const { return queue_.size(); }

 private:
  acoustic::IssuerTable issuers_;
  acoustic::CommandVerifier verifier_;
  acoustic::DuplicateFilter dedup_;
  acoustic::LinkQueue queue_;
  EndpointCounts counts_;
  std::deque<std::pair<std::int64_t, std::uint32_t>> recent_fixes_;  // (stamp ms, transponder)
};

}  // namespace triton::link
