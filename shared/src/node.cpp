#include "triton/node.hpp"

#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "triton/version.hpp"

namespace triton {

NodeArgs parse_node_args(int argc, char** argv, const std::vector<std::string>& value_flags) {
  NodeArgs a;
  a.program = argc > 0 ? argv[0] : "triton";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto need_value = [&](const std::string& name) {
      if (i + 1 >= argc)
        throw config::ConfigError(name + " needs a value");
      return std::string(argv[++i]);
    };
    if (arg == "--help" || arg == "-h") {
      a.help = true;
    } else if (arg == "--config") {
      a.config_path = need_value(arg);
    } else if (arg.rfind("--config=", 0) == 0) {
      a.config_path = arg.substr(9);
    } else if (arg == "--set") {
      a.overrides.push_back(need_value(arg));
    } else if (arg.rfind("--set=", 0) == 0) {
      a.overrides.push_back(arg.substr(6));
    } else if (std::find(value_flags.begin(), value_flags.end(), arg) != value_flags.end()) {
      a.flags.push_back(arg + "=" + need_value(arg));
    } else if (arg.rfind("--", 0) == 0 && arg.size() > 2) {
      a.flags.push_back(arg);
    } else {
      a.positional.push_back(arg);
    }
  }
  return a;
}

bool has_flag(const NodeArgs& args, const std::string& flag, std::string* value) {
  for (const auto& f : args.flags) {
    if (f == flag)
      return true;
    if (f.rfind(flag + "=", 0) == 0) {
      if (value != nullptr)
        *value = f.substr(flag.size() + 1);
      return true;
    }
  }
  return false;
}

void load_node_config(const NodeArgs& args, google::protobuf::Message* msg) {
  if (!args.config_path.empty()) {
    config::load_file(args.config_path, msg);
  } else {
    config::validate(*msg, "<defaults>");
  }
  for (const auto& o : args.overrides)
    config::apply_override(o, "--set", msg);
}

}  // namespace triton

namespace triton {

NodeClock::NodeClock(const config::ClockConfig& cfg, zmq::context_t& ctx) {
  if (cfg.source() == config::ClockConfig::SIM) {
    sub_ = std::make_unique<msg::Subscriber>(ctx);
    sub_->on(msg::topics::kClock, [this](const hw::SimClock& c) {
      stepped_.set(c.sim_time_s());
      ++ticks_;
    });
    sub_->connect(cfg.sim_connect());
  }
}

const Clock& NodeClock::clock() const {
  return sub_ ? static_cast<const Clock&>(stepped_) : static_cast<const Clock&>(wall_);
}

void NodeClock::attach(msg::Loop& loop) {
  if (sub_)
    loop.add(sub_->socket(), [this] { sub_->dispatch_pending(); });
}

}  // namespace triton

namespace triton {

int node_main(int argc, char** argv, const std::string& name, const char* usage,
              const std::function<int(const NodeArgs&)>& fn,
              const std::vector<std::string>& value_flags) {
  try {
    const auto args = parse_node_args(argc, argv, value_flags);
    if (args.help) {
      std::cout << usage;
      return 0;
    }
    return fn(args);
  } catch (const config::ConfigError& e) {
    std::cerr << name << ": config error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << name << ": fatal: " << e.what() << std::endl;
    return 1;
  }
}

std::optional<std::string> take_flag(NodeArgs* args, const std::string& name) {
  std::optional<std::string> value;
  const std::string prefix = name + "=";
  for (auto it = args->flags.begin(); it != args->flags.end();) {
    if (it->rfind(prefix, 0) == 0) {
      value = it->substr(prefix.size());
      it = args->flags.erase(it);
    } else {
      ++it;
    }
  }
  return value;
}

void reject_unexpected_args(const NodeArgs& args) {
  if (!args.positional.empty() || !args.flags.empty()) {
    throw config::ConfigError("unexpected argument '" +
                              (args.positional.empty() ? args.flags[0] : args.positional[0]) +
                              "' (see --help)");
  }
}

telemetry::Heartbeat make_heartbeat(msg::Publisher& pub, const std::string& process,
                                    telemetry::Heartbeat::State state, double period_s,
                                    double uptime_s, double now_s) {
  telemetry::Heartbeat hb;
  *hb.mutable_header() = pub.header(msg::topics::kHeartbeat.name, now_s);
  hb.set_process(process);
  hb.set_pid(static_cast<unsigned>(::getpid()));
  hb.set_state(state);
  hb.set_uptime_s(uptime_s);
  hb.set_period_s(period_s);
  hb.set_version(kVersion);
  return hb;
}

}  // namespace triton
