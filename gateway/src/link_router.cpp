#include "triton/gateway/link_router.hpp"

#include <cmath>
#include <stdexcept>

#include "triton/msg/command.hpp"

namespace triton::gateway {

LinkRouter::LinkRouter(const LinkRouterConfig& cfg) : cfg_(cfg) {
  if (!(cfg.acoustic_lost_s > 0) || !std::isfinite(cfg.acoustic_lost_s))
    throw std::invalid_argument("LinkRouterConfig.acoustic_lost_s: " +
                                std::to_string(cfg.acoustic_lost_s) + " must be > 0 s");
  if (!(cfg.acoustic_keepalive_s >= 0) || !std::isfinite(cfg.acoustic_keepalive_s))
    throw std::invalid_argument(
        "LinkRouterConfig.acoustic_keepalive_s: " + std::to_string(cfg.acoustic_keepalive_s) +
        " must be >= 0 s (0: off)");
}

bool LinkRouter::acoustic_up(const Links& l, double pace_s) const {
  return acoustic_ready(l) && l.acoustic_heard_pace_s &&
         pace_s - *l.acoustic_heard_pace_s < cfg_.acoustic_lost_s;
}

LinkRouter::Intake LinkRouter::intake(const Links& l, bool acoustic_carries,
                                      bool in_flight_on_tether) const {
  if (l.acoustic && acoustic_carries)
    return Intake::kAcoustic;
  if (in_flight_on_tether && !tether_up(l))
    return Intake::kHold;
  return Intake::kAdmit;
}

LinkRouter::Route LinkRouter::route(const Links& l) const {
  if (tether_up(l))
    return Route::kTether;
  if (acoustic_ready(l))
    return Route::kAcoustic;  // the tether is down
  return Route::kUnreachable;
}

std::string LinkRouter::unreachable_reason(const Links& l) {
  return l.acoustic ? "vehicle not reachable on the tether nor the acoustic modem"
                    : "vehicle not reachable on the tether";
}

cmd::Command LinkRouter::make_ping(const char* id_prefix, double wall_s) {
  cmd::Command c;
  c.set_command_id(id_prefix + std::to_string(++pings_));
  c.set_sequence(static_cast<std::uint32_t>(pings_));
  c.set_issuer(std::string(msg::kLinkPingIssuer));
  c.set_issued_s(wall_s);
  c.mutable_ping();
  return c;
}

void LinkRouter::ping_sent(const std::string& command_id, double pace_s) {
  ping_id_ = command_id;
  ping_sent_s_ = pace_s;
}

bool LinkRouter::on_ack(const cmd::Ack& ack, double pace_s) {
  if (ack.issuer() != msg::kLinkPingIssuer)
    return false;
  if (!ping_id_.empty() && ack.command_id() == ping_id_)
    ping_rtt_s_ = pace_s - ping_sent_s_;
  return true;
}

bool LinkRouter::keepalive_due(const Links& l, double pace_s) const {
  return cfg_.acoustic_keepalive_s > 0 && !tether_up(l) && acoustic_ready(l) &&
         pace_s - acoustic_command_s_ >= cfg_.acoustic_keepalive_s;
}

telemetry::LinkStatus LinkRouter::status(const Links& l, double pace_s, const LinkFigures& tether,
                                         const std::optional<LinkFigures>& acoustic,
                                         unsigned clients) const {
  telemetry::LinkStatus ls;
  auto* t = ls.add_links();
  t->set_name(kTetherLink);
  t->set_up(tether_up(l));
  t->set_last_heard_s(tether.last_heard_s);
  t->set_latency_s(ping_rtt_s_ >= 0 ? ping_rtt_s_ : tether.round_trip_s);
  t->set_queue_depth(tether.queue_depth);
  t->set_delivered(tether.delivered);
  t->set_failed(tether.failed);
  if (l.acoustic && acoustic) {
    auto* a = ls.add_links();
    a->set_name(kAcousticLink);
    a->set_up(acoustic_up(l, pace_s));
    a->set_last_heard_s(acoustic->last_heard_s);
    a->set_latency_s(acoustic->round_trip_s);
    a->set_queue_depth(acoustic->queue_depth);
    a->set_delivered(acoustic->delivered);
    a->set_failed(acoustic->failed);
  }
  ls.set_clients(clients);
  return ls;
}

}  // namespace triton::gateway
