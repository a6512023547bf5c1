// Socket monitors: the connection events ZeroMQ reports for a socket (zmq_socket_monitor on a
// private inproc PAIR), read without blocking. SocketMonitor is the mechanism (the command
// client's "is a peer there" uses it too); ConnectionCount counts the peers connected to a
// bound socket now: each accepted TCP/IPC connection counts until it disconnects (a peer
// refused at the CURVE handshake counts for the moment between the two). For a node's health:
// how many consoles watch the gateway.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <set>
#include <zmq.hpp>

namespace triton::msg {

class SocketMonitor {
 public:
  // Starts monitoring `socket` (which must outlive this) for `events` (ZMQ_EVENT_* bits);
  // throws zmq::error_t.
  SocketMonitor(zmq::context_t& ctx, zmq::socket_t& socket, int events);
  ~SocketMonitor();
  SocketMonitor(const SocketMonitor&) = delete;
  SocketMonitor& operator=(const SocketMonitor&) = delete;

  // on_event(event, value) for each event waiting, oldest first; the value is the
  // connection's file descriptor for connection events.
  void drain(const std::function<void(std::uint16_t event, std::uint32_t value)>& on_event);
  // The monitor's own socket, to poll for events.
  zmq::socket_t& events_socket() { return *pair_; }

 private:
  zmq::socket_t& socket_;
  std::unique_ptr<zmq::socket_t> pair_;
};

class ConnectionCount {
 public:
  // Starts monitoring `socket` (which must outlive this); throws zmq::error_t.
  ConnectionCount(zmq::context_t& ctx, zmq::socket_t& socket);

  // Reads the events waiting, then the connections open now.
  std::size_t count();

 private:
  SocketMonitor monitor_;
  std::set<std::uint32_t> open_;  // file descriptors of the accepted connections
};

}  // namespace triton::msg
