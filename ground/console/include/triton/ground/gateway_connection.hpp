// The console's node shell toward the gateway: a SUB on its telemetry PUB and
// a DEALER on its command ROUTER, both serviced in the Qt event loop through
// QSocketNotifier on ZMQ_FD (no polling thread, no busy loop). Telemetry goes
// into the ConsoleModel; commands are sent with a fresh id, resent with the
// same id when no ack comes within ack_timeout_s (the vehicle never runs a
// resend twice), and reported "no answer" after the retries.
#pragma once

#include <QObject>
#include <QSocketNotifier>
#include <QTimer>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "triton/config/ground.pb.h"
#include "triton/ground/console_model.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/pubsub.hpp"

namespace triton::ground {

class GatewayConnection : public QObject {
  Q_OBJECT

 public:
  // clock: the console clock (monotonic s) used for every time in the model.
  GatewayConnection(const config::GroundConfig& cfg, ConsoleModel& model,
                    std::function<double()> clock, QObject* parent = nullptr);
  ~GatewayConnection() override;

  // Send a new command whose action `fill` sets. Returns its id, or "" if it
  // could not be queued (then the model has an event saying so).
  std::string send(const std::function<void(cmd::Command&)>& fill);

  std::uint64_t telemetry_received() const { return sub_.received(); }
  // How each socket is secured, for the log ("...: CURVE" / "...: plain TCP (loopback only)").
  const std::vector<std::string>& security_log() const { return security_log_; }

 signals:
  // After each batch of telemetry taken off the socket.
  void telemetryDrained();

 private:
  void drain_telemetry();
  void drain_acks();
  void on_timer();

  config::GroundConfig cfg_;
  ConsoleModel& model_;
  std::function<double()> clock_;
  zmq::context_t ctx_;
  msg::Subscriber sub_;
  std::unique_ptr<msg::CommandClient> client_;
  std::unique_ptr<QSocketNotifier> tlm_notifier_;
  std::unique_ptr<QSocketNotifier> cmd_notifier_;
  QTimer timer_;
  struct Pending {
    std::string payload;
    double first_s = 0;      // console time of send(), s
    double last_send_s = 0;  // last time it was queued, s
    unsigned sends = 0;      // times queued to the gateway
  };
  std::map<std::string, Pending> pending_;  // commands with no ack yet
  std::vector<std::string> security_log_;
};

}  // namespace triton::ground
