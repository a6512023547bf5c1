// triton-ctl: the command-line supervisor client, for scripts and for the
// acoustic-link operator. See --help and docs/tools.md.
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>

#include "triton/clock.hpp"
#include "triton/config/ctl.pb.h"
#include "triton/msg/command.hpp"
#include "triton/msg/curve.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/node.hpp"
#include "triton/phase.hpp"

namespace {

constexpr const char* kUsage = R"(usage: triton-ctl [OPTIONS] COMMAND [ARGS]

commands:
  status                    print the vehicle's mission status, heartbeats and links
  start | abort | pause | resume | step | ping
  step-mode on|off          make each phase wait for an explicit step (or not)
  heading YAW_DEG [SIGMA_DEG]  set the panel heading prior (default sigma 5 deg)
  control request|release   take or give back command authority at the gateway

options:
  --json                    machine-readable output (one JSON object per line)
  --timeout S               status: how long to wait for telemetry (default 3 s)
  --config FILE             triton.config.CtlConfig text file (proto/triton/config/ctl.proto)
  --set FIELD=VALUE         override a config field, e.g.
                            --set gateway_command_connect=tcp://127.0.0.1:5701

exit status: 0 accepted/done, 1 rejected/denied/unsupported/failed,
             2 bad usage or config, 3 no answer (timeout after retries),
             4 outcome unknown (the gateway lost track: it may or may not have run)
)";

constexpr int kExitOk = 0;
constexpr int kExitRejected = 1;
constexpr int kExitUsage = 2;
constexpr int kExitNoAnswer = 3;
constexpr int kExitUnknown = 4;

std::string to_json(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

// CURVE keys from the config, or plain (loopback only).
triton::msg::curve::Security security(const triton::config::CtlConfig& cfg) {
  triton::msg::curve::Security sec;
  if (!cfg.curve_key_file().empty()) {
    if (cfg.gateway_public_key_file().empty())
      throw triton::config::ConfigError("gateway_public_key_file: required with curve_key_file");
    sec.own = triton::msg::curve::load_secret_key_file(cfg.curve_key_file());
    sec.server_public_z85 = triton::msg::curve::load_public_key_file(cfg.gateway_public_key_file());
  }
  return sec;
}

int status(const triton::config::CtlConfig& cfg, bool json, double timeout_s) {
  using namespace triton;
  zmq::context_t ctx(1);
  msg::Subscriber sub(ctx);
  std::optional<telemetry::MissionStatus> mission;
  std::optional<telemetry::LinkStatus> links;
  std::map<std::string, telemetry::Heartbeat> beats;
  sub.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) { mission = m; });
  sub.on(msg::topics::kLinkStatus, [&](const telemetry::LinkStatus& l) { links = l; });
  sub.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) { beats[h.process()] = h; });
  std::optional<cmd::ControlState> authority;
  sub.on(msg::topics::kAuthority, [&](const cmd::ControlState& a) { authority = a; });
  msg::curve::connect_subscriber(sub, cfg.gateway_telemetry_connect(), security(cfg));
  const double deadline = monotonic_s() + timeout_s;
  while (monotonic_s() < deadline && !(mission && links && beats.size() >= 2)) {
    sub.poll(std::chrono::milliseconds(50));
  }
  if (!mission) {
    std::cerr << "triton-ctl: no mission status from " << cfg.gateway_telemetry_connect()
              << " within " << timeout_s << " s (gateway or vehicle down?)" << std::endl;
    return kExitNoAnswer;
  }
  if (json) {
    std::cout << "{\"mission\":" << to_json(*mission);
    if (links)
      std::cout << ",\"links\":" << to_json(*links);
    if (authority)
      std::cout << ",\"authority\":" << to_json(*authority);
    std::cout << ",\"heartbeats\":[";
    bool first = true;
    for (const auto& [name, hb] : beats) {
      std::cout << (first ? "" : ",") << to_json(hb);
      first = false;
    }
    std::cout << "]}" << std::endl;
    return kExitOk;
  }
  std::cout << "phase " << phase_name(mission->phase()) << " for " << mission->time_in_phase_s()
            << " s" << (mission->paused() ? ", PAUSED" : "")
            << (mission->step_mode() ? ", step mode" : "")
            << (mission->waiting_for_step() ? " (waiting for step)" : "") << "\n"
            << "last event: " << mission->last_event() << "\n";
  for (const auto& [name, hb] : beats) {
    std::cout << "process " << name << ": " << telemetry::Heartbeat::State_Name(hb.state())
              << ", up " << hb.uptime_s() << " s" << (hb.detail().empty() ? "" : ", " + hb.detail())
              << "\n";
  }
  if (authority) {
    std::cout << "control: "
              << (authority->holder().empty() ? "free" : "held by " + authority->holder())
              << (authority->required() ? " (required to command)" : "") << "\n";
  }
  if (links) {
    for (const auto& l : links->links()) {
      std::cout << "link " << l.name() << ": " << (l.up() ? "UP" : "DOWN") << ", latency "
                << l.latency_s() * 1000.0 << " ms, delivered " << l.delivered() << ", failed "
                << l.failed() << ", queued " << l.queue_depth() << "\n";
    }
  }
  std::cout.flush();
  return kExitOk;
}

int command(const triton::config::CtlConfig& cfg, const std::vector<std::string>& words,
            bool json) {
  using namespace triton;
  zmq::context_t ctx(1);
  auto client_ptr = msg::curve::make_command_client(ctx, cfg.gateway_command_connect(),
                                                    cfg.issuer(), security(cfg));
  msg::CommandClient& client = *client_ptr;
  cmd::Command c = client.make(WallClock().now_s());
  const std::string& verb = words[0];
  auto need_args = [&](std::size_t lo, std::size_t hi) {
    if (words.size() - 1 < lo || words.size() - 1 > hi) {
      throw config::ConfigError("'" + verb + "' takes " + std::to_string(lo) +
                                (lo == hi ? "" : "-" + std::to_string(hi)) + " argument(s)");
    }
  };
  auto number = [&](const std::string& s) {
    std::size_t used = 0;
    double v = std::nan("");
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size() || !std::isfinite(v)) {
      throw config::ConfigError("'" + verb + "': '" + s + "' is not a number");
    }
    return v;
  };
  if (verb == "start") {
    need_args(0, 0);
    c.mutable_start();
  } else if (verb == "abort") {
    need_args(0, 0);
    c.mutable_abort();
  } else if (verb == "pause") {
    need_args(0, 0);
    c.mutable_pause();
  } else if (verb == "resume") {
    need_args(0, 0);
    c.mutable_resume();
  } else if (verb == "step") {
    need_args(0, 0);
    c.mutable_step();
  } else if (verb == "ping") {
    need_args(0, 0);
    c.mutable_ping();
  } else if (verb == "step-mode") {
    need_args(1, 1);
    if (words[1] != "on" && words[1] != "off") {
      throw config::ConfigError("'step-mode' takes on or off, got '" + words[1] + "'");
    }
    c.mutable_set_step_mode()->set_enabled(words[1] == "on");
  } else if (verb == "control") {
    need_args(1, 1);
    if (words[1] == "request") {
      c.mutable_request_control();
    } else if (words[1] == "release") {
      c.mutable_release_control();
    } else {
      throw config::ConfigError("'control' takes request or release, got '" + words[1] + "'");
    }
  } else if (verb == "heading") {
    need_args(1, 2);
    auto* h = c.mutable_set_panel_heading_prior();
    h->set_yaw_w_p_rad(number(words[1]) * M_PI / 180.0);
    h->set_sigma_rad((words.size() > 2 ? number(words[2]) : 5.0) * M_PI / 180.0);
  } else {
    throw config::ConfigError("unknown command '" + verb + "' (see --help)");
  }

  msg::CommandClient::Options o;
  o.ack_timeout_s = cfg.ack_timeout_s();
  o.retries = cfg.retries();
  o.done_timeout_s = cfg.done_timeout_s();
  auto final_ack = client.request(c, o, [&](const cmd::Ack& a) {
    if (json) {
      std::cout << to_json(a) << std::endl;
    } else {
      std::cout << verb << ": " << msg::result_name(a.result())
                << (a.duplicate() ? " (duplicate)" : "")
                << (a.reason().empty() ? "" : " - " + a.reason()) << " ("
                << a.round_trip_s() * 1000.0 << " ms)" << std::endl;
    }
  });
  if (!final_ack) {
    std::cerr << "triton-ctl: no ack for " << verb << " from " << cfg.gateway_command_connect()
              << " after " << (o.retries + 1) << " tries of " << o.ack_timeout_s << " s"
              << std::endl;
    return kExitNoAnswer;
  }
  switch (final_ack->result()) {
    case cmd::RESULT_ACCEPTED:
    case cmd::RESULT_IN_PROGRESS:
    case cmd::RESULT_DONE:
      return kExitOk;
    case cmd::RESULT_UNKNOWN:
      return kExitUnknown;
    default:
      return kExitRejected;
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const auto args = triton::parse_node_args(argc, argv, {"--timeout"});
    if (args.help) {
      std::cout << kUsage;
      return kExitOk;
    }
    triton::config::CtlConfig cfg;
    triton::load_node_config(args, &cfg);
    bool json = false;
    double timeout_s = 3.0;
    for (const auto& f : args.flags) {
      std::string v;
      if (f == "--json") {
        json = true;
      } else if (f.rfind("--timeout=", 0) == 0) {
        timeout_s = std::stod(f.substr(10));
      } else {
        throw triton::config::ConfigError("unknown option '" + f + "' (see --help)");
      }
    }
    if (args.positional.empty()) {
      std::cerr << kUsage;
      return kExitUsage;
    }
    if (args.positional[0] == "status") {
      if (args.positional.size() != 1)
        throw triton::config::ConfigError("'status' takes no argument");
      return status(cfg, json, timeout_s);
    }
    return command(cfg, args.positional, json);
  } catch (const triton::config::ConfigError& e) {
    std::cerr << "triton-ctl: " << e.what() << std::endl;
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "triton-ctl: fatal: " << e.what() << std::endl;
    return kExitUsage;
  }
}
