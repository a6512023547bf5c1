// Typed recordings: protobuf messages on typed topics (anything with a `name` and a `Message`
// type, as triton::msg::Topic) written to and read from MCAP without each caller repeating the
// schema, stamp and parse steps.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "triton/mcap/mcap.hpp"

namespace triton::mcap {

// A channel on the topic, its schema the topic's message descriptor.
template <class TopicT>
std::uint16_t add_topic(Writer& w, const TopicT& topic) {
  using T = typename TopicT::Message;
  return w.add_channel(std::string(topic.name), w.add_schema(T::descriptor()));
}

// Every message on the channel at its header stamp (log and publish time alike).
template <class T>
void write_stamped(Writer& w, std::uint16_t channel, const std::vector<T>& msgs) {
  for (const auto& m : msgs) {
    const auto ns = to_ns(m.header().stamp_s());
    w.write(channel, ns, ns, m.SerializeAsString());
  }
}

// One topic's messages for write_topics.
template <class TopicT>
struct Stamped {
  const TopicT& topic;
  const std::vector<typename TopicT::Message>& msgs;
};
template <class TopicT>
Stamped<TopicT> stamped(const TopicT& topic, const std::vector<typename TopicT::Message>& msgs) {
  return {topic, msgs};
}

// A recording of each topic's messages at their stamps, one channel per topic, closed.
// Throws std::runtime_error naming the file when it cannot be written.
template <class... Streams>
void write_topics(const std::string& path, const Streams&... streams) {
  Writer w(path);
  (write_stamped(w, add_topic(w, streams.topic), streams.msgs), ...);
  w.close();
  if (!w.ok())
    throw std::runtime_error(path + ": cannot write");
}

// What read_topics does with one topic's messages: parse them as the topic's type and pass each
// to `handle`.
template <class T, class F>
struct OnTopic {
  std::string_view topic;
  F handle;
};
template <class TopicT, class F>
OnTopic<typename TopicT::Message, F> on(const TopicT& topic, F handle) {
  return {topic.name, std::move(handle)};
}

namespace detail {
template <class T, class F>
bool dispatch(const std::string& path, const std::string& topic, const Message& m,
              OnTopic<T, F>& on) {
  if (topic != on.topic)
    return false;
  T msg;
  if (!msg.ParseFromString(m.data))
    throw std::runtime_error("recording '" + path + "': a " + topic +
                             " message does not parse as " + msg.GetTypeName());
  on.handle(std::move(msg));
  return true;
}
}  // namespace detail

// Reads the recording in file order, each message on one of the handlers' topics parsed and
// handed on; messages on other topics are skipped. Throws std::runtime_error naming the file:
// it does not open or is not MCAP, a message does not parse as its topic's type (naming both),
// or the file's first corrupt record.
template <class... Handlers>
void read_topics(const std::string& path, Handlers... handlers) {
  Reader reader(path);
  Message m;
  while (reader.next(&m)) {
    const std::string& topic = reader.topic(m);
    (detail::dispatch(path, topic, m, handlers) || ...);
  }
  if (!reader.error().empty())
    throw std::runtime_error("recording '" + path + "': " + reader.error());
}

}  // namespace triton::mcap
