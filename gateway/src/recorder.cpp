#include "triton/gateway/recorder.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>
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

Recorder::Recorder(RecorderConfig config) : config_(std::move(config)) {
  if (config_.path.empty())
    throw std::invalid_argument("Recorder: path is empty");
  if (config_.split_bytes < config_.writer.chunk_size)
    throw std::invalid_argument("Recorder: split_bytes (" + std::to_string(config_.split_bytes) +
                                ") is below the chunk size (" +
                                std::to_string(config_.writer.chunk_size) + ")");
  if (config_.keep_bytes != 0 && config_.keep_bytes < config_.split_bytes)
    throw std::invalid_argument("Recorder: keep_bytes (" + std::to_string(config_.keep_bytes) +
                                ") is below split_bytes (" + std::to_string(config_.split_bytes) +
                                "): no file would fit");
  const auto parent = std::filesystem::path(config_.path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
  }
  open_next();
}

std::string Recorder::file_path(const std::string& first, unsigned n) {
  if (n == 0)
    return first;
  const std::filesystem::path p(first);
  auto name = p.stem().string() + "." + std::to_string(n) + p.extension().string();
  return (p.parent_path() / name).string();
}

void Recorder::open_next() {
  // A full file as it ended (data, summary): the size the next one will reach.
  std::uint64_t full_bytes = config_.split_bytes;
  if (writer_) {
    writer_->close();
    if (!writer_->ok()) {
      error_ = writer_->error();
      return;
    }
    closed_messages_ += writer_->messages();
    std::error_code ec;
    const auto size = std::filesystem::file_size(path_, ec);
    if (!ec)
      full_bytes = std::max<std::uint64_t>(full_bytes, size);
  }
  path_ = file_path(config_.path, next_file_++);
  writer_ = std::make_unique<mcap::Writer>(path_, config_.writer);
  channels_.clear();
  files_.push_back(path_);
  if (config_.keep_bytes == 0)
    return;
  // Keep the newest files whose sizes add up to the budget, the new one counted as full.
  std::uint64_t total = full_bytes;
  std::size_t keep_from = files_.size() - 1;
  while (keep_from > 0) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(files_[keep_from - 1], ec);
    if (!ec && total + size > config_.keep_bytes)
      break;
    total += ec ? 0 : size;
    --keep_from;
  }
  for (std::size_t i = 0; i < keep_from; ++i) {
    std::error_code ec;
    std::filesystem::remove(files_[i], ec);
    ++deleted_;
  }
  files_.erase(files_.begin(), files_.begin() + static_cast<std::ptrdiff_t>(keep_from));
}

void Recorder::after_write() {
  if (!writer_->ok()) {
    error_ = writer_->error();
    return;
  }
  // The next file opens with the next message, so a recording never ends on an empty one.
  split_due_ = writer_->bytes_written() >= config_.split_bytes;
}

void Recorder::record(std::string_view topic, std::string_view payload, double receive_s,
                      const char* direction, const char* link) {
  if (split_due_) {
    split_due_ = false;
    open_next();
  }
  if (failed()) {
    ++dropped_;
    return;
  }
  auto key = std::make_pair(std::string(topic), std::string(direction) + "/" + link);
  auto it = channels_.find(key);
  if (it == channels_.end()) {
    const auto* d = topic_descriptor(topic);
    const std::uint16_t schema = d != nullptr ? writer_->add_schema(d) : 0;
    std::map<std::string, std::string> meta{{"direction", direction}};
    if (link[0] != '\0')
      meta["link"] = link;
    it = channels_.emplace(key, writer_->add_channel(key.first, schema, meta)).first;
  }
  const auto t = mcap::to_ns(receive_s);
  writer_->write(it->second, t, t, payload);
  after_write();
}

bool Recorder::flush() {
  if (failed())
    return false;
  writer_->flush();
  after_write();
  return !failed();
}

void Recorder::close() {
  if (!writer_)
    return;
  writer_->close();
  if (!writer_->ok() && error_.empty())
    error_ = writer_->error();
}

std::uint64_t Recorder::messages() const {
  return closed_messages_ + (writer_ ? writer_->messages() : 0);
}

}  // namespace triton::gateway
