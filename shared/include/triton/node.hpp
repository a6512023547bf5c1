// Start-up of a node shell: command-line flags, config loading, the clock.
// Config problems are reported (file, line, field, value) and the process
// exits with status 2 before it opens any socket.
#pragma once

#include <google/protobuf/message.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "triton/clock.hpp"
#include "triton/config.hpp"

namespace triton {

struct NodeArgs {
  std::string program;
  std::string config_path;              // --config PATH ("" = schema defaults)
  std::vector<std::string> overrides;   // --set FIELD=VALUE, in order
  std::vector<std::string> positional;  // everything else that is not a flag
  std::vector<std::string> flags;       // other --flags (with =value if given)
  bool help = false;
};

// Parses --config, --set (repeatable), --help; other "--x" / "--x=v" go to
// flags, the rest to positional. Flags named in value_flags take the next
// argument as their value ("--x V" is stored as "--x=V"). Throws ConfigError
// on a flag missing its value.
NodeArgs parse_node_args(int argc, char** argv, const std::vector<std::string>& value_flags = {});

// True if `flag` (e.g. "--json") is in args.flags; "--flag=value" sets value.
bool has_flag(const NodeArgs& args, const std::string& flag, std::string* value = nullptr);

// Load args.config_path (if any) into msg, then apply the overrides, then
// validate. Throws ConfigError.
void load_node_config(const NodeArgs& args, google::protobuf::Message* msg);

}  // namespace triton

#include <zmq.hpp>

#include <functional>

#include "triton/config/common.pb.h"
#include "triton/msg/loop.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/telemetry.pb.h"

namespace triton {

// A node's main(): parse the flags (value_flags as in parse_node_args),
// print `usage` on --help, else run fn. A ConfigError prints
// "NAME: config error: ..." and returns 2; any other exception prints
// "NAME: fatal: ..." and returns 1.
int node_main(int argc, char** argv, const std::string& name, const char* usage,
              const std::function<int(const NodeArgs&)>& fn,
              const std::vector<std::string>& value_flags = {});

// Throws ConfigError naming the first positional or unknown flag argument.
void reject_unexpected_args(const NodeArgs& args);

// A node's own flag: removes every "NAME=VALUE" (NAME e.g. "--record") from args->flags
// and returns the last VALUE, or nullopt when it was not given.
std::optional<std::string> take_flag(NodeArgs* args, const std::string& name);

// A heartbeat of this process with the publisher's next header.
telemetry::Heartbeat make_heartbeat(msg::Publisher& pub, const std::string& process,
                                    telemetry::Heartbeat::State state, double period_s,
                                    double uptime_s, double now_s);

// The clock a node runs on: the wall clock, or the simulator's clock topic.
class NodeClock {
 public:
  NodeClock(const config::ClockConfig& cfg, zmq::context_t& ctx);
  const Clock& clock() const;
  bool simulated() const { return sub_ != nullptr; }
  // Register the clock subscription with the node's loop (no-op on wall time).
  void attach(msg::Loop& loop);
  // With a simulated clock: true once a clock message arrived.
  bool running() const { return !simulated() || ticks_ > 0; }

 private:
  WallClock wall_;
  SteppedClock stepped_;
  std::unique_ptr<msg::Subscriber> sub_;
  unsigned long ticks_ = 0;
};

}  // namespace triton
