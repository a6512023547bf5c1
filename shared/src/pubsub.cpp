#include "triton/msg/pubsub.hpp"

#include <cerrno>

namespace triton::msg {

void apply_common_options(zmq::socket_t& s, int linger_ms) {
  s.set(zmq::sockopt::linger, linger_ms);
  s.set(zmq::sockopt::maxmsgsize, kMaxMessageBytes);
}

bool read_frames(zmq::socket_t& s, zmq::message_t first, std::size_t n,
                 std::vector<zmq::message_t>* frames, std::size_t* count_out) {
  frames->clear();
  bool more = first.more();
  frames->push_back(std::move(first));
  std::size_t count = 1;
  while (more) {
    zmq::message_t m;
    (void)s.recv(m, zmq::recv_flags::none);
    more = m.more();
    if (++count <= n)
      frames->push_back(std::move(m));
  }
  if (count_out != nullptr)
    *count_out = count;
  return count == n;
}

Publisher::Publisher(zmq::context_t& ctx, const std::string& endpoint, Mode mode, int send_hwm)
    : socket_(ctx, zmq::socket_type::pub) {
  apply_common_options(socket_);
  socket_.set(zmq::sockopt::sndhwm, send_hwm);
  if (mode == Mode::kBind) {
    socket_.bind(endpoint);
  } else {
    socket_.connect(endpoint);
  }
}

bool Publisher::send(std::string_view topic, const google::protobuf::Message& msg) {
  buffer_.clear();
  msg.SerializeToString(&buffer_);
  return send_raw(topic, buffer_);
}

bool Publisher::send_raw(std::string_view topic, std::string_view payload) {
  // PUB never blocks: at the high-water mark ZeroMQ drops, and we count it.
  auto r1 = socket_.send(zmq::buffer(topic.data(), topic.size()),
                         zmq::send_flags::sndmore | zmq::send_flags::dontwait);
  if (!r1) {
    ++dropped_;
    return false;
  }
  socket_.send(zmq::buffer(payload.data(), payload.size()), zmq::send_flags::dontwait);
  ++sent_;
  return true;
}

common::Header Publisher::header(std::string_view topic, double stamp_s,
                                 std::string_view frame_id) {
  common::Header h;
  h.set_stamp_s(stamp_s);
  auto it = seq_.find(topic);
  if (it == seq_.end())
    it = seq_.emplace(std::string(topic), 0).first;
  h.set_seq(++it->second);
  h.set_source(source_);
  h.set_frame_id(std::string(frame_id));
  return h;
}

std::string Publisher::endpoint() const {
  return socket_.get(zmq::sockopt::last_endpoint);
}

Subscriber::Subscriber(zmq::context_t& ctx, int recv_hwm) : socket_(ctx, zmq::socket_type::sub) {
  apply_common_options(socket_, 0);
  socket_.set(zmq::sockopt::rcvhwm, recv_hwm);
}

void Subscriber::connect(const std::string& endpoint) {
  socket_.connect(endpoint);
}
void Subscriber::bind(const std::string& endpoint) {
  socket_.bind(endpoint);
}

void Subscriber::add_handler(std::string_view topic, std::function<void(std::string_view)> fn) {
  auto it = handlers_.find(topic);
  if (it == handlers_.end()) {
    it = handlers_.emplace(std::string(topic), std::vector<std::function<void(std::string_view)>>{})
             .first;
    // ZeroMQ filters by prefix; exact matching happens in dispatch.
    if (raw_.empty())
      socket_.set(zmq::sockopt::subscribe, topic);
  }
  it->second.push_back(std::move(fn));
}

void Subscriber::on_any(RawHandler fn) {
  if (raw_.empty())
    socket_.set(zmq::sockopt::subscribe, "");
  raw_.push_back(std::move(fn));
}

int Subscriber::dispatch_pending(int max) {
  int n = 0;
  zmq::message_t first;
  std::vector<zmq::message_t> frames;
  while (n < max) {
    if (!socket_.recv(first, zmq::recv_flags::dontwait))
      break;
    ++n;
    ++received_;
    if (!read_frames(socket_, std::move(first), 2, &frames)) {
      ++malformed_;  // not [topic][payload]
      continue;
    }
    const std::string_view t(static_cast<const char*>(frames[0].data()), frames[0].size());
    const std::string_view p(static_cast<const char*>(frames[1].data()), frames[1].size());
    for (auto& fn : raw_)
      fn(t, p);
    auto it = handlers_.find(t);
    if (it != handlers_.end()) {
      for (auto& fn : it->second)
        fn(p);
    }
  }
  return n;
}

int Subscriber::poll(std::chrono::milliseconds timeout) {
  zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
  try {
    zmq::poll(&item, 1, timeout);
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR)
      throw;
    return 0;  // a signal (shutdown): let the caller look at shutdown_requested()
  }
  if ((item.revents & ZMQ_POLLIN) == 0)
    return 0;
  return dispatch_pending();
}

}  // namespace triton::msg
