// The peers connected to a bound ZeroMQ socket now, from the socket's monitor: each accepted
// TCP/IPC connection counts until it disconnects (a peer refused at the CURVE handshake counts
// for the moment between the two). For a node's health: how many consoles watch the gateway.
#pragma once

#include <cstddef>
#include <memory>
#include <set>
#include <zmq.hpp>

namespace triton::msg {

class ConnectionCount {
 public:
  // Starts monitoring `socket` (which must outlive this); throws zmq::error_t.
  ConnectionCount(zmq::context_t& ctx, zmq::socket_t& socket);
  ~ConnectionCount();
  ConnectionCount(const ConnectionCount&) = delete;
  ConnectionCount& operator=(const ConnectionCount&) = delete;

  // Reads the events waiting, then the connections open now.
  std::size_t count();

 private:
  zmq::socket_t& socket_;
  std::unique_ptr<zmq::socket_t> monitor_;
  std::set<std::uint32_t> open_;  // file descriptors of the accepted connections
};

}  // namespace triton::msg
