#include "triton/msg/connections.hpp"

#include <unistd.h>
#include <zmq.h>

#include <atomic>
#include <cstring>
#include <string>

namespace triton::msg {

SocketMonitor::SocketMonitor(zmq::context_t& ctx, zmq::socket_t& socket, int events)
    : socket_(socket) {
  static std::atomic<unsigned> monitors{0};
  const std::string addr = "inproc://triton-socket-monitor-" + std::to_string(::getpid()) + "-" +
                           std::to_string(++monitors);
  if (zmq_socket_monitor(socket_.handle(), addr.c_str(), events) != 0)
    throw zmq::error_t();
  pair_ = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::pair);
  pair_->connect(addr);
}

SocketMonitor::~SocketMonitor() {
  zmq_socket_monitor(socket_.handle(), nullptr, 0);
  // The C call: a destructor must not throw.
  const int zero = 0;
  zmq_setsockopt(pair_->handle(), ZMQ_LINGER, &zero, sizeof zero);
}

void SocketMonitor::drain(
    const std::function<void(std::uint16_t event, std::uint32_t value)>& on_event) {
  // Each event is [uint16 event, uint32 value][endpoint].
  zmq::message_t event;
  while (pair_->recv(event, zmq::recv_flags::dontwait)) {
    std::uint16_t id = 0;
    std::uint32_t value = 0;
    if (event.size() >= sizeof id + sizeof value) {
      std::memcpy(&id, event.data(), sizeof id);
      std::memcpy(&value, static_cast<const char*>(event.data()) + sizeof id, sizeof value);
    }
    while (pair_->get(zmq::sockopt::rcvmore)) {
      zmq::message_t rest;
      (void)pair_->recv(rest, zmq::recv_flags::none);
    }
    on_event(id, value);
  }
}

ConnectionCount::ConnectionCount(zmq::context_t& ctx, zmq::socket_t& socket)
    : monitor_(ctx, socket, ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_CLOSED) {}

std::size_t ConnectionCount::count() {
  monitor_.drain([this](std::uint16_t id, std::uint32_t fd) {
    if (id == ZMQ_EVENT_ACCEPTED)
      open_.insert(fd);
    else if (id == ZMQ_EVENT_DISCONNECTED || id == ZMQ_EVENT_CLOSED)
      open_.erase(fd);
  });
  return open_.size();
}

}  // namespace triton::msg
