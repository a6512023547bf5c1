// The console assembled: model, gateway connection (or a replay) and window,
// as the app, the tests and the bench use it.
#pragma once

#include <memory>
#include <string>

#include "triton/clock.hpp"
#include "triton/config/ground.pb.h"
#include "triton/ground/console_model.hpp"
#include "triton/ground/gateway_connection.hpp"
#include "triton/ground/main_window.hpp"
#include "triton/ground/replay.hpp"

namespace triton::ground {

class Console {
 public:
  // Live: connects to the gateway of cfg (throws ConfigError /
  // std::runtime_error on bad keys). The console clock is the wall clock (s
  // since the epoch), the same as the gateway's. Replay (replay_path set):
  // no sockets; the recording's time is the clock and nothing is commanded.
  explicit Console(const config::GroundConfig& cfg, const std::string& replay_path = "")
      : model_(cfg, wall_.now_s()) {
    CommandSink sink;
    if (replay_path.empty()) {
      link_ = std::make_unique<GatewayConnection>(cfg, model_, [this] { return wall_.now_s(); });
      sink = [this](const std::function<void(cmd::Command&)>& fill) { return link_->send(fill); };
    } else {
      replay_ = std::make_unique<Replay>(replay_path, model_);
      sink = [this](const std::function<void(cmd::Command&)>&) {
        model_.note("command", "replay: commands are not sent", model_.now_s());
        return std::string();
      };
    }
    window_ = std::make_unique<MainWindow>(model_, sink, [this] { return wall_.now_s(); });
    if (replay_)
      window_->add_replay_bar(*replay_);
  }

  ConsoleModel& model() { return model_; }
  GatewayConnection* link() { return link_.get(); }
  Replay* replay() { return replay_.get(); }
  MainWindow& window() { return *window_; }
  double now_s() const { return wall_.now_s(); }

 private:
  WallClock wall_;
  ConsoleModel model_;
  std::unique_ptr<GatewayConnection> link_;
  std::unique_ptr<Replay> replay_;
  std::unique_ptr<MainWindow> window_;
};

}  // namespace triton::ground
