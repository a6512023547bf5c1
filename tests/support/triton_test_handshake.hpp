// A CURVE client socket whose handshake outcome a test can wait for without a race.
//
// libzmq reports a handshake once, on the socket's monitor, and does not retry one refused for
// authentication; a monitor attached after connect() misses an outcome that came first (seen on
// a loaded CI machine). Here the monitor and its reader are attached before the connect.
#pragma once

#include <zmq.h>

#include <chrono>
#include <cstdint>
#include <string>
#include <zmq.hpp>

#include "triton/clock.hpp"
#include "triton/command.pb.h"
#include "triton/msg/command.hpp"
#include "triton/msg/connections.hpp"
#include "triton/msg/curve.hpp"

namespace triton::test {

class WatchedCurveClient {
 public:
  WatchedCurveClient(zmq::context_t& ctx, const std::string& endpoint,
                     const msg::curve::Security& sec)
      : socket_(ctx, zmq::socket_type::dealer), monitor_(ctx, socket_, ZMQ_EVENT_ALL) {
    socket_.set(zmq::sockopt::linger, 0);
    (void)msg::curve::secure_client(socket_, endpoint, sec);
    socket_.connect(endpoint);
  }

  // The first ZMQ_EVENT_HANDSHAKE_* event (succeeded or failed), 0 if none within timeout_s.
  int wait_handshake(double timeout_s) {
    const double deadline = monotonic_s() + timeout_s;
    int outcome = 0;
    while (outcome == 0 && monotonic_s() < deadline) {
      zmq::pollitem_t item{monitor_.events_socket().handle(), 0, ZMQ_POLLIN, 0};
      zmq::poll(&item, 1, std::chrono::milliseconds(100));
      monitor_.drain([&](std::uint16_t e, std::uint32_t) {
        if (outcome == 0 &&
            (e == ZMQ_EVENT_HANDSHAKE_SUCCEEDED || e == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH ||
             e == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL || e == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL))
          outcome = e;
      });
    }
    return outcome;
  }

  // Sends `c` as a command client does ([kind][payload]); false if it could not be queued.
  bool send(const cmd::Command& c) {
    return msg::send_command_frames(socket_, c.SerializeAsString());
  }

  // True if any message arrives within timeout_s.
  bool hears_anything(double timeout_s) {
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
    return (item.revents & ZMQ_POLLIN) != 0;
  }

 private:
  zmq::socket_t socket_;
  msg::SocketMonitor monitor_;
};

}  // namespace triton::test
