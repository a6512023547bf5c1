#include "triton/gateway/recorder.hpp"

#include <filesystem>
#include <system_error>

#include "triton/msg/topics.hpp"

namespace triton::gateway {

const google::protobuf::Descriptor* topic_descriptor(std::string_view topic) {
  using namespace msg::topics;
  static const std::map<std::string_view, const google::protobuf::Descriptor*> table = [] {
    std::map<std::string_view, const google::protobuf::Descriptor*> t;
    auto add = [&t](const auto& topic_decl) {
      using M = typename std::decay_t<decltype(topic_decl)>::Message;
      t[topic_decl.name] = M::descriptor();
    };
    add(kDvl);
    add(kAhrs);
    add(kDepth);
    add(kUsbl);
    add(kCameraImage);
    add(kArmJoints);
    add(kArmCurrents);
    add(kThrusters);
    add(kArmVelocity);
    add(kGripper);
    add(kClock);
    add(kHeartbeat);
    add(kMissionStatus);
    add(kNavState);
    add(kPanelEstimate);
    add(kNavHealth);
    add(kControlStatus);
    add(kArmState);
    add(kDetection);
    add(kCameraFrame);
    add(kLinkStatus);
    add(kAck);
    add(kAuthority);
    t[Recorder::kCommandTopic] = cmd::Command::descriptor();
    t["surface.usbl"] = hw::UsblFix::descriptor();  // fixes the gateway parsed from the USBL head
    return t;
  }();
  auto it = table.find(topic);
  return it != table.end() ? it->second : nullptr;
}

namespace {
std::string prepare(const std::string& path) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
  }
  return path;
}
}  // namespace

Recorder::Recorder(const std::string& path) : writer_(prepare(path)) {}

void Recorder::record(std::string_view topic, std::string_view payload, double receive_s,
                      const char* direction, const char* link) {
  auto key = std::make_pair(std::string(topic), std::string(direction) + "/" + link);
  auto it = channels_.find(key);
  if (it == channels_.end()) {
    const auto* d = topic_descriptor(topic);
    const std::uint16_t schema = d != nullptr ? writer_.add_schema(d) : 0;
    std::map<std::string, std::string> meta{{"direction", direction}};
    if (link[0] != '\0')
      meta["link"] = link;
    it = channels_.emplace(key, writer_.add_channel(key.first, schema, meta)).first;
  }
  const auto t = mcap::to_ns(receive_s);
  writer_.write(it->second, t, t, payload);
}

}  // namespace triton::gateway
