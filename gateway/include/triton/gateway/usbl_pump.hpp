// The surface USBL head's USBLLONG text stream, line by line: each complete
// line is parsed (acoustic::UsblParser) into a fix; a rejected line is counted
// and named for the log the first three times and every hundredth; 4 kB without
// a line end is not a USBLLONG stream and is dropped. A component: no I/O; the
// node shell passes the bytes its TCP stream read.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "triton/acoustic/usbl.hpp"
#include "triton/hw.pb.h"

namespace triton::gateway {

class UsblLinePump {
 public:
  // Bytes kept waiting for a line end at most; more is not a USBLLONG stream.
  static constexpr std::size_t kMaxLineBytes = 4096;

  struct Output {
    std::vector<hw::UsblFix> fixes;  // in the order their lines came
    std::vector<std::string> log;    // what to say of rejected lines
  };

  explicit UsblLinePump(const config::UsblParserConfig& cfg) : parser_(cfg) {}

  // `bytes`: what the stream read since the last call; `clock_s`: the receiver's clock on
  // the head's time base (the gateway's wall clock), for the parser's clock-offset check.
  Output update(std::string_view bytes, double clock_s);

  const acoustic::UsblParserCounts& counts() const { return parser_.counts(); }
  std::size_t waiting_bytes() const { return buffer_.size(); }

 private:
  acoustic::UsblParser parser_;
  std::string buffer_;
};

}  // namespace triton::gateway
