// Typed publish/subscribe over ZeroMQ. Wire: two frames, [topic][payload],
// payload = serialized protobuf of the topic's type (docs/protocol.md).
#pragma once

#include <google/protobuf/message.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "triton/common.pb.h"
#include "triton/msg/topics.hpp"

namespace triton::msg {

enum class Mode { kBind, kConnect };

// The largest message a socket takes from a peer, bytes: the biggest we send is a raw camera
// frame (640 x 480 BGR, 0.9 MB; a 1280 x 960 one would be 3.7 MB). A peer sending more is
// disconnected by ZeroMQ before the message is allocated, so no peer can make a node buffer
// gigabytes.
inline constexpr std::int64_t kMaxMessageBytes = std::int64_t{16} << 20;

// Socket options shared by our sockets: bounded linger so shutdown flushes
// what was accepted, then gives up; messages from a peer bounded by kMaxMessageBytes.
void apply_common_options(zmq::socket_t& s, int linger_ms = 1000);

// Receive the rest of the multipart message whose first frame is `first`.
// True when it has exactly `n` frames (then in `frames`); a message of
// another length is read to its end (its first `n` frames kept) and false is
// returned. `count`, if given, receives the number of frames.
bool read_frames(zmq::socket_t& s, zmq::message_t first, std::size_t n,
                 std::vector<zmq::message_t>* frames, std::size_t* count = nullptr);

class Publisher {
 public:
  Publisher(zmq::context_t& ctx, const std::string& endpoint, Mode mode = Mode::kBind,
            int send_hwm = 10000);

  template <class T>
  void publish(const Topic<T>& topic, const T& msg) {
    send(topic.name, msg);
  }
  // Serialise and send. Returns false if ZeroMQ could not queue it (HWM).
  bool send(std::string_view topic, const google::protobuf::Message& msg);
  // Forward an already-serialised payload unchanged.
  bool send_raw(std::string_view topic, std::string_view payload);

  // A header for the next message on `topic`: seq counts per topic.
  common::Header header(std::string_view topic, double stamp_s, std::string_view frame_id = {});
  void set_source(std::string source) { source_ = std::move(source); }

  std::uint64_t sent() const { return sent_; }
  std::uint64_t dropped() const { return dropped_; }
  // The endpoint actually bound (resolves tcp://host:* to the chosen port).
  std::string endpoint() const;
  zmq::socket_t& socket() { return socket_; }

 private:
  zmq::socket_t socket_;
  std::string source_;
  std::map<std::string, std::uint64_t, std::less<>> seq_;
  std::string buffer_;
  std::uint64_t sent_ = 0;
  std::uint64_t dropped_ = 0;
};

class Subscriber {
 public:
  using RawHandler = std::function<void(std::string_view topic, std::string_view payload)>;

  explicit Subscriber(zmq::context_t& ctx, int recv_hwm = 10000);

  void connect(const std::string& endpoint);
  void bind(const std::string& endpoint);

  // Call fn for each message on exactly this topic. The payload is parsed
  // into T; a payload that does not parse is counted as malformed.
  template <class T, class Fn>
  void on(const Topic<T>& topic, Fn fn) {
    add_handler(topic.name, [fn = std::move(fn), this](std::string_view payload) {
      T msg;
      if (!msg.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
        ++malformed_;
        return;
      }
      fn(msg);
    });
  }
  // Every message on every topic, unparsed (for bridges and recorders).
  void on_any(RawHandler fn);

  // Dispatch what is waiting now, up to max messages; returns how many.
  int dispatch_pending(int max = 1000);
  // Wait up to `timeout` for a message, then dispatch everything waiting.
  int poll(std::chrono::milliseconds timeout);

  std::uint64_t received() const { return received_; }
  std::uint64_t malformed() const { return malformed_; }
  zmq::socket_t& socket() { return socket_; }

 private:
  void add_handler(std::string_view topic, std::function<void(std::string_view)> fn);

  zmq::socket_t socket_;
  std::map<std::string, std::vector<std::function<void(std::string_view)>>, std::less<>> handlers_;
  std::vector<RawHandler> raw_;
  std::uint64_t received_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace triton::msg
