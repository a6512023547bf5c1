// The vehicle's end of the acoustic link (a component: frames in, frames and
// messages out, time passed in; the node owns the modem connection).
//  - every frame in is opened with the surface's key (auth.hpp: modem source
//    address, tag, counter, freshness; each refusal counted by kind);
//  - command frames: also refused when issued too long ago, then the duplicate
//    filter: a resend of a command already executed is answered with the same
//    result and not executed;
//  - USBL fix frames -> hw::UsblFix (received_s = now) for the EKF, the same
//    hardware-interface message the tether/simulator delivers on hw.usbl; the
//    same fix twice (a modem-level duplicate) is dropped, never fused twice;
//  - status and acks out through a priority queue with TTL (acks first, status
//    newest-first, stale status dropped), sealed with the vehicle's own key as
//    they leave the queue.
// Three times: the vehicle's clock (the EKF's: fixes' stamps and received_s), the
// pacing clock (the queue's TTLs) and the wall clock (seals, the commands' age):
// acoustic::LinkClock carries the last two.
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
  std::uint64_t rejected = 0;         // frames refused by the seal + commands issued too long ago
  std::uint64_t usbl = 0;             // fixes decoded and handed on
  std::uint64_t usbl_duplicates = 0;  // the same fix again (a lost modem ack): dropped
  std::uint64_t bad_frames = 0;       // undecodable non-command frames
  std::uint64_t status_sent = 0;      // status frames queued
};

// What a restart must keep (the node's state file).
struct EndpointState {
  std::uint64_t last_accepted = 0;     // last counter accepted from the surface
  std::uint64_t counter_reserved = 0;  // every counter this node sealed is below this
  bool operator==(const EndpointState& o) const {
    return last_accepted == o.last_accepted && counter_reserved == o.counter_reserved;
  }
  bool operator!=(const EndpointState& o) const { return !(*this == o); }
};

class AcousticEndpoint {
 public:
  // `vehicle_key`: this node's own key (seals); `surface_key`: the surface's (opens). The modem
  // addresses are cfg.emulator()'s vehicle_address and surface_address.
  AcousticEndpoint(const config::AcousticConfig& cfg, const acoustic::Bytes& vehicle_key,
                   const acoustic::Bytes& surface_key, acoustic::IssuerTable issuers,
                   EndpointState state = {});

  struct Received {
    std::optional<cmd::Command> command;  // new: execute it, then pass its ack to ack()
    std::optional<hw::UsblFix> usbl;      // for the EKF
    acoustic::VerifyResult verify = acoustic::VerifyResult::kAccepted;  // the seal, or kStale
    bool duplicate = false;  // a resend: its ack was queued again, nothing to execute
  };
  // A frame from modem address `source`. `vehicle_s`: the vehicle's clock (USBL stamps unwrap
  // against it, received_s and a resent ack's stamp are set from it); t.wall_s: the surface's
  // time base for the seal's freshness and the commands' age; t.pace_s: the queue's. The
  // vehicle's clock differs from the wall clock when it runs on the simulator's clock.
  Received on_frame(const acoustic::Bytes& frame, std::uint32_t source, double vehicle_s,
                    acoustic::LinkClock t);
  // The executive's (final) ack of a command from on_frame: remembered for
  // duplicates and queued. False if it cannot be encoded.
  bool ack(const cmd::Ack& a, double pace_s);
  // Queue a status frame (superseding older queued ones). False if it cannot be encoded.
  bool status(const acoustic::VehicleStatus& s, double pace_s);
  // The next frame to hand to the modem when it is free, sealed at t.wall_s. When state()
  // changed, persist it before the frame leaves.
  std::optional<acoustic::Bytes> next_frame(acoustic::LinkClock t);

  EndpointState state() const { return {opener_.last_counter(), sealer_.reserved()}; }
  const acoustic::VerifierCounts& verifier_counts() const { return opener_.counts(); }
  const EndpointCounts& counts() const { return counts_; }
  std::size_t queued() const { return queue_.size(); }

 private:
  double max_age_s_;
  acoustic::IssuerTable issuers_;
  acoustic::FrameOpener opener_;
  acoustic::FrameSealer sealer_;
  acoustic::DuplicateFilter dedup_;
  acoustic::LinkQueue queue_;
  EndpointCounts counts_;
  std::deque<std::pair<std::int64_t, std::uint32_t>> recent_fixes_;  // (stamp ms, transponder)
};

}  // namespace triton::link
