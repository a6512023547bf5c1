// The simulator's surface USBL head output as an Evologics USBL gives it: one
// USBLLONG line per fix over TCP (SimNodeConfig.usbllong_listen), for the
// gateway's USBL relay (docs/acoustic.md), written by the one USBLLONG formatter
// (acoustic::format_usbllong, shared/acoustic). Field layout:
//   USBLLONG,<current time>,<measurement time>,<remote address>,<X>,<Y>,<Z>,<E>,<N>,<U>,
//            <roll>,<pitch>,<yaw>,<propagation time>,<rssi>,<integrity>,<accuracy>
// positions relative to the head (E, N, U in m; X/Y/Z = E/N/U: head aligned with the
// geographic frame), times in s (simulated clock), attitude 0, accuracy = sigma, m.
#pragma once

#include <string>
#include <vector>

#include "triton/config/acoustic.pb.h"
#include "triton/config/sim.pb.h"
#include "triton/hw.pb.h"

namespace triton::sim {

class UsbllongServer {
 public:
  // endpoint "" = off. Throws std::runtime_error if it cannot listen.
  UsbllongServer(const std::string& endpoint, const config::SimVec3& head_w_m,
                 double sound_speed_mps);
  ~UsbllongServer();
  UsbllongServer(const UsbllongServer&) = delete;
  UsbllongServer& operator=(const UsbllongServer&) = delete;

  // Accept waiting clients, write one line per fix to each; clients that are gone are dropped.
  void publish(const std::vector<hw::UsblFix>& fixes, double now_s);
  std::size_t clients() const { return clients_.size(); }
  unsigned long lines() const { return lines_; }

 private:
  int listen_fd_ = -1;
  std::vector<int> clients_;
  config::UsblParserConfig head_;  // the head's position in W (the formatter's input)
  double sound_speed_mps_;
  unsigned long lines_ = 0;
};

}  // namespace triton::sim
