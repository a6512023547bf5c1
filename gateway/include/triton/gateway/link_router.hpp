// The gateway's link policy: whether the tether and the acoustic link are up,
// which of them carries a client's command (failover to the acoustic link when
// the tether is down), the tether's round trip from the gateway's own link
// pings, when the acoustic keep-alive is due, and the LinkStatus that says it
// all to the clients. A component: no I/O; the node shell passes the links'
// facts of the moment (Links) and its clocks.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "triton/command.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::gateway {

struct LinkRouterConfig {
  double acoustic_lost_s = 30;       // the acoustic link is down after this long unheard, s
  double acoustic_keepalive_s = 20;  // a keep-alive after this long without a command, s; 0 off
};

// What the shell knows of the links at one moment.
struct Links {
  bool vehicle_heard = false;              // the vehicle's heartbeats arrive on the tether
  bool vehicle_command_connected = false;  // the vehicle's command socket is connected
  bool acoustic = false;                   // the gateway has an acoustic link at all
  bool modem_connected = false;            // the surface modem's TCP stream is connected
  // When an authentic frame was last heard from the vehicle's modem, on the pacing
  // (monotonic) clock; empty: never.
  std::optional<double> acoustic_heard_pace_s;
};

// The tether's and the acoustic link's figures for the LinkStatus.
struct LinkFigures {
  double last_heard_s = 0;  // wall clock, s
  double round_trip_s = 0;  // the last command round trip, s (-1: none yet)
  unsigned queue_depth = 0;
  std::uint64_t delivered = 0;
  std::uint64_t failed = 0;
};

inline constexpr const char* kTetherLink = "tether";
inline constexpr const char* kAcousticLink = "acoustic";

class LinkRouter {
 public:
  // Where a command goes before the relay admits it.
  enum class Intake {
    kAcoustic,  // the acoustic link carries it already (a resend): it stays there
    kHold,      // in flight on the tether, which is down: its answer comes when it is back
    kAdmit,     // new: the relay admits it (or refuses it), then route() says where
  };
  // Where an admitted command goes.
  enum class Route { kTether, kAcoustic, kUnreachable };

  explicit LinkRouter(const LinkRouterConfig& cfg);

  // The tether is up when the vehicle's heartbeats arrive and the command socket is
  // connected (after a restart the telemetry can be back before the command connection is).
  static bool tether_up(const Links& l) { return l.vehicle_heard && l.vehicle_command_connected; }
  // The acoustic link can take a command: configured and the modem connected.
  static bool acoustic_ready(const Links& l) { return l.acoustic && l.modem_connected; }
  // The acoustic link is up: ready and the vehicle heard within acoustic_lost_s.
  bool acoustic_up(const Links& l, double pace_s) const;

  Intake intake(const Links& l, bool acoustic_carries, bool in_flight_on_tether) const;
  Route route(const Links& l) const;
  // The reason given to the client for kUnreachable.
  static std::string unreachable_reason(const Links& l);

  // The gateway's link checks: a Ping the vehicle node answers itself (issuer
  // msg::kLinkPingIssuer), ids "<prefix><n>" with one counter for the tether's pings and the
  // acoustic keep-alives.
  cmd::Command make_ping(const char* id_prefix, double wall_s);
  // A tether ping left at pace_s.
  void ping_sent(const std::string& command_id, double pace_s);
  // An ack from the vehicle: true if it answers one of the gateway's link pings (then it is
  // not a client's business); the answer to the last tether ping sets the round trip.
  bool on_ack(const cmd::Ack& ack, double pace_s);
  double ping_round_trip_s() const { return ping_rtt_s_; }  // -1 until a ping is answered

  // The acoustic link took a command at pace_s (a client's or a keep-alive).
  void acoustic_command(double pace_s) { acoustic_command_s_ = pace_s; }
  // A quiet operator with the tether down: a keep-alive keeps the vehicle hearing the surface.
  bool keepalive_due(const Links& l, double pace_s) const;

  // The links as the clients see them. The tether's round trip is the last ping's when there
  // is one, else the relay's last command round trip. No acoustic entry without a link.
  telemetry::LinkStatus status(const Links& l, double pace_s, const LinkFigures& tether,
                               const std::optional<LinkFigures>& acoustic, unsigned clients) const;

  const LinkRouterConfig& config() const { return cfg_; }

 private:
  LinkRouterConfig cfg_;
  std::uint64_t pings_ = 0;
  std::string ping_id_;
  double ping_sent_s_ = 0;
  double ping_rtt_s_ = -1;
  double acoustic_command_s_ = 0;
};

}  // namespace triton::gateway
