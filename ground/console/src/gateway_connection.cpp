#include "triton/ground/gateway_connection.hpp"

#include "triton/config.hpp"
#include "triton/msg/curve.hpp"

namespace triton::ground {

namespace {

QSocketNotifier* notifier_for(zmq::socket_t& s, QObject* parent) {
  const auto fd = s.get(zmq::sockopt::fd);
  return new QSocketNotifier(static_cast<qintptr>(fd), QSocketNotifier::Read, parent);
}

msg::curve::Security security(const config::GroundConfig& cfg) {
  msg::curve::Security sec;
  if (cfg.curve_secret_key_file().empty() != cfg.curve_server_public_key_file().empty()) {
    throw config::ConfigError(
        "curve_secret_key_file and curve_server_public_key_file: set both or neither");
  }
  if (!cfg.curve_secret_key_file().empty()) {
    sec.own = msg::curve::load_secret_key_file(cfg.curve_secret_key_file());
    sec.server_public_z85 = msg::curve::load_public_key_file(cfg.curve_server_public_key_file());
  }
  return sec;
}

}  // namespace

GatewayConnection::GatewayConnection(const config::GroundConfig& cfg, ConsoleModel& model,
                                     std::function<double()> clock, QObject* parent)
    : QObject(parent),
      cfg_(cfg),
      model_(model),
      clock_(std::move(clock)),
      ctx_(1),
      sub_(ctx_),
      security_log_(2) {
  const msg::curve::Security sec = security(cfg);
  client_ = msg::curve::make_command_client(ctx_, cfg.gateway_command_connect(), cfg.issuer(), sec,
                                            /*immediate=*/true, &security_log_[1]);
  sub_.on_any([this](std::string_view topic, std::string_view payload) {
    model_.ingest(topic, payload, clock_());
  });
  msg::curve::connect_subscriber(sub_, cfg.gateway_telemetry_connect(), sec, &security_log_[0]);

  // ZMQ_FD is edge-triggered: each wake-up drains until the socket is empty.
  tlm_notifier_.reset(notifier_for(sub_.socket(), nullptr));
  connect(tlm_notifier_.get(), &QSocketNotifier::activated, this, [this] { drain_telemetry(); });
  cmd_notifier_.reset(notifier_for(client_->socket(), nullptr));
  connect(cmd_notifier_.get(), &QSocketNotifier::activated, this, [this] { drain_acks(); });

  // Liveness deadlines, resends; also drains in case an edge was consumed by
  // a send (ZMQ_EVENTS must be re-read after a send on the same socket).
  connect(&timer_, &QTimer::timeout, this, [this] { on_timer(); });
  timer_.start(100);
  QTimer::singleShot(0, this, [this] {
    drain_telemetry();
    drain_acks();
  });
}

GatewayConnection::~GatewayConnection() {
  tlm_notifier_.reset();
  cmd_notifier_.reset();
}

void GatewayConnection::drain_telemetry() {
  int total = 0;
  for (;;) {
    const int n = sub_.dispatch_pending(1000);
    total += n;
    if (n < 1000)
      break;
  }
  if (total > 0)
    emit telemetryDrained();
}

void GatewayConnection::drain_acks() {
  while (auto ack = client_->receive(std::chrono::milliseconds(0))) {
    if (msg::is_final(ack->result()) || ack->result() == cmd::RESULT_IN_PROGRESS)
      pending_.erase(ack->command_id());
    model_.ack_received(*ack, clock_());
  }
}

std::string GatewayConnection::send(const std::function<void(cmd::Command&)>& fill) {
  const double now = clock_();
  cmd::Command c = client_->make(now);
  fill(c);
  std::string payload;
  c.SerializeToString(&payload);
  // ZMQ_IMMEDIATE: queued only to a live connection, so a command is never
  // delivered late after the console has reported it unanswered.
  const bool queued = client_->send_payload(payload);
  pending_[c.command_id()] = {payload, now, now, queued ? 1u : 0u};
  model_.command_sent(c, now, queued);
  if (!queued) {
    model_.note("command",
                msg::action_name(c) + ": no connection to the gateway, retrying for " +
                    std::to_string(static_cast<int>(cfg_.ack_timeout_s() * (cfg_.retries() + 1))) +
                    " s",
                now);
  }
  drain_acks();  // a send can consume the fd edge
  return c.command_id();
}

void GatewayConnection::on_timer() {
  const double now = clock_();
  drain_telemetry();
  drain_acks();
  const double give_up_s = cfg_.ack_timeout_s() * (cfg_.retries() + 1);
  for (auto it = pending_.begin(); it != pending_.end();) {
    Pending& p = it->second;
    // Not queued yet (no connection): try at every tick. Queued: resend
    // after ack_timeout_s without an ack.
    const bool due = p.sends == 0 || now - p.last_send_s >= cfg_.ack_timeout_s();
    if (!due) {
      ++it;
      continue;
    }
    if (now - p.first_s >= give_up_s || p.sends > cfg_.retries()) {
      model_.command_unanswered(it->first, now);
      it = pending_.erase(it);
      continue;
    }
    if (client_->send_payload(p.payload)) {  // same id: never executed twice
      ++p.sends;
      p.last_send_s = now;
      if (p.sends > 1)
        model_.command_resent(it->first, now);
      else
        model_.command_queued(it->first, now);
    }
    ++it;
  }
  if (model_.keepalive_due(now))
    send([](cmd::Command& c) { c.mutable_ping(); });  // keeps control from lapsing
  model_.tick(now);
}

}  // namespace triton::ground
