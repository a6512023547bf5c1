#include "triton/msg/connections.hpp"

#include <unistd.h>
#include <zmq.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <string>

namespace triton::msg {

ConnectionCount::ConnectionCount(zmq::context_t& ctx, zmq::socket_t& socket) : socket_(socket) {
  static std::atomic<unsigned> monitors{0};
  const std::string addr = "inproc://triton-connection-count-" + std::to_string(::getpid()) + "-" +
                           std::to_string(++monitors);
  if (zmq_socket_monitor(socket_.handle(), addr.c_str(),
                         ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_CLOSED) != 0)
    throw zmq::error_t();
  monitor_ = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::pair);
  monitor_->connect(addr);
}

ConnectionCount::~ConnectionCount() {
  zmq_socket_monitor(socket_.handle(), nullptr, 0);
  monitor_->set(zmq::sockopt::linger, 0);
}

std::size_t ConnectionCount::count() {
  // Each event is [uint16 event, uint32 value][endpoint]; the value is the connection's fd.
  zmq::message_t event;
  while (monitor_->recv(event, zmq::recv_flags::dontwait)) {
    std::uint16_t id = 0;
    std::uint32_t fd = 0;
    if (event.size() >= sizeof id + sizeof fd) {
      std::memcpy(&id, event.data(), sizeof id);
      std::memcpy(&fd, static_cast<const char*>(event.data()) + sizeof id, sizeof fd);
    }
    while (monitor_->get(zmq::sockopt::rcvmore)) {
      zmq::message_t rest;
      (void)monitor_->recv(rest, zmq::recv_flags::none);
    }
    if (id == ZMQ_EVENT_ACCEPTED)
      open_.insert(fd);
    else if (id == ZMQ_EVENT_DISCONNECTED || id == ZMQ_EVENT_CLOSED)
      open_.erase(fd);
  }
  return open_.size();
}

}  // namespace triton::msg
