// The gateway's end of the acoustic link (a component: no I/O, time passed in).
// Commands from surface clients (when the tether is down) are renumbered with
// the gateway's own acoustic sequence (clients' sequences collide: every
// triton-ctl run starts at 1), queued by priority (abort first) and retried
// until their application ack or their TTL; acks come back with the client's
// command id restored; status frames are decoded for the console; USBL fixes
// are queued for the vehicle. Every frame out is sealed as it leaves the queue
// (the surface key, a fresh counter: auth.hpp); every frame in is opened with
// the vehicle's key and its modem source address checked, and refused frames
// are counted by kind. The counter reservation and the sequence are the state
// a restart must keep (state()/the constructor), so the vehicle neither takes
// the restarted gateway's frames for replays nor its new commands for
// duplicates. Its TTLs, retries and the time it last heard the vehicle run on the
// pacing clock, its seals and the stamps it sends on the wall clock (acoustic::LinkClock).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/codec.hpp"
#include "triton/acoustic/link.hpp"
#include "triton/config/acoustic.pb.h"

namespace triton::gateway {

// The issuer every acoustic command carries (the client's name stays at the gateway).
inline constexpr const char* kAcousticIssuer = "gateway";

struct AcousticState {
  std::uint64_t counter_reserved = 0;  // every counter sealed so far is below this
  std::uint32_t next_sequence = 1;     // next acoustic command sequence
  bool operator==(const AcousticState& o) const {
    return counter_reserved == o.counter_reserved && next_sequence == o.next_sequence;
  }
  bool operator!=(const AcousticState& o) const { return !(*this == o); }
};

class SurfaceAcousticLink {
 public:
  // `surface_key`: this node's own key (seals); `vehicle_key`: the vehicle's (opens). The
  // modem addresses are cfg.emulator()'s surface_address and vehicle_address.
  SurfaceAcousticLink(const config::AcousticConfig& cfg, const acoustic::Bytes& surface_key,
                      const acoustic::Bytes& vehicle_key, AcousticState state);

  struct Ack {
    std::string client;  // routing id of the client that sent the command
    cmd::Ack ack;        // with the client's command id, sequence, issuer and round trip
  };
  struct Output {
    std::vector<Ack> acks;
    std::vector<acoustic::VehicleStatus> status;
  };

  // Send a command over the link. False (and why) if it cannot be carried. A client's resend
  // of a command the link already carries (same issuer and command id, until the entry is
  // forgotten) is not a second acoustic command: whoever sent it last gets the answers, and
  // when the final one was already passed on, *repeat (if given) gets a copy of it, marked
  // duplicate, to answer the resend with.
  // The command's issued_s is t.wall_s (the vehicle checks its age against its wall clock).
  bool submit(const std::string& client, const cmd::Command& c, acoustic::LinkClock t,
              std::string* why, std::optional<Ack>* repeat = nullptr);
  bool submit_usbl(const hw::UsblFix& f, double pace_s);
  // The link carries (or recently carried) this client command (issuer, command id).
  bool carries(const cmd::Command& c) const {
    return by_id_.count({c.issuer(), c.command_id()}) != 0;
  }
  // A frame the surface modem received from modem address `source`. The seal's freshness is
  // checked against t.wall_s; round trips and last_heard() run on t.pace_s. The frames' modular
  // stamps are unwrapped against `vehicle_time_s` (the vehicle's clock as best known: it may
  // run on the simulator's clock). Returns whether the seal opened (refusals are counted by
  // kind in opener_counts()).
  acoustic::VerifyResult on_frame(const acoustic::Bytes& frame, std::uint32_t source,
                                  acoustic::LinkClock t, Output* out, double vehicle_time_s);
  // The next frame for the modem (call when it is free), sealed at t.wall_s; runs retries and
  // TTLs on t.pace_s (a command given up gets an UNKNOWN ack in out, stamped t.wall_s: it may
  // have run, its ack lost). When state() changed, persist it before the frame leaves.
  std::optional<acoustic::Bytes> next_frame(acoustic::LinkClock t, Output* out);

  AcousticState state() const;
  std::size_t queued() const { return queue_.size(); }
  std::size_t pending() const { return retry_.pending(); }
  // When an authentic status or ack was last heard, on both clocks (zeros: never).
  const acoustic::LinkClock& last_heard() const { return last_heard_; }
  bool heard() const { return heard_; }
  double last_round_trip_s() const { return last_round_trip_s_; }
  std::uint64_t delivered() const { return delivered_; }
  std::uint64_t failed() const { return failed_; }
  // Frames that opened but did not decode, count.
  std::uint64_t bad_frames() const { return bad_frames_; }
  const acoustic::VerifierCounts& opener_counts() const { return opener_.counts(); }
  std::uint64_t transmissions() const { return retry_.transmissions(); }
  // Client resends taken as the command already carried, count.
  std::uint64_t resends() const { return resends_; }

 private:
  struct Pending {
    std::string client;
    cmd::Command original;  // as the client sent it
    cmd::Command wire;      // issuer kAcousticIssuer, acoustic sequence
    double first_s = 0;     // pacing clock
    double forget_s = 0;    // drop the entry after this, pacing clock (late acks map until then)
    bool final = false;
    cmd::Result last_result = cmd::RESULT_UNSPECIFIED;  // last result passed on to the client
    std::optional<cmd::Ack> last_ack;                   // the last ack passed on, as passed
  };
  void on_body(const acoustic::Bytes& frame, acoustic::LinkClock t, Output* out,
               double vehicle_time_s);
  // An ack for the client of `p` (its own id, sequence and issuer restored), kept as p's last.
  Ack to_client(Pending& p, cmd::Ack a);

  config::AcousticConfig cfg_;
  acoustic::IssuerTable issuers_;
  acoustic::FrameSealer sealer_;
  acoustic::FrameOpener opener_;
  acoustic::LinkQueue queue_;
  acoustic::CommandRetry retry_;
  std::uint32_t next_sequence_;
  std::map<std::uint32_t, Pending> pending_;  // by acoustic sequence mod 4096
  std::map<std::pair<std::string, std::string>, std::uint32_t> by_id_;  // (issuer, id) -> seq
  acoustic::LinkClock last_heard_;
  bool heard_ = false;
  double last_round_trip_s_ = 0;
  std::uint64_t delivered_ = 0;
  std::uint64_t failed_ = 0;
  std::uint64_t bad_frames_ = 0;
  std::uint64_t resends_ = 0;
};

// The state file: "reserved sequence\n" (triton/state_file.hpp: synced to the disk and renamed
// into place). load: nullopt if there is none; throws std::runtime_error naming the file when it
// is there but unreadable, or not a 48-bit and a 32-bit number (a restart at 0 could reuse
// counters).
std::optional<AcousticState> load_acoustic_state(const std::string& path);
bool save_acoustic_state(const std::string& path, const AcousticState& s,
                         std::string* why = nullptr);

}  // namespace triton::gateway
