// The gateway's recording: every message it bridges, both directions, with
// its receive time, to an MCAP file (shared/mcap) with the protobuf schemas
// of the topics embedded. One channel per (topic, direction); the channel
// metadata says which ("vehicle->surface", "surface->vehicle", "gateway").
// Node-side helper (it writes a file); the gateway calls flush() once a second
// so a crash loses at most the last second.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "triton/mcap/mcap.hpp"

namespace triton::gateway {

// The protobuf type of a topic of the system (shared/include/triton/msg/topics.hpp,
// plus "surface.cmd" = triton.cmd.Command); nullptr if unknown.
const google::protobuf::Descriptor* topic_descriptor(std::string_view topic);

class Recorder {
 public:
  static constexpr const char* kVehicleToSurface = "vehicle->surface";
  static constexpr const char* kSurfaceToVehicle = "surface->vehicle";
  static constexpr const char* kGateway = "gateway";
  // Topic of the commands the gateway receives from surface clients.
  static constexpr const char* kCommandTopic = "surface.cmd";

  // Creates the parent directory if needed; throws std::runtime_error.
  explicit Recorder(const std::string& path);

  void record(std::string_view topic, std::string_view payload, double receive_s,
              const char* direction, const char* link = "");
  bool flush() { return writer_.flush(); }
  void close() { writer_.close(); }
  std::uint64_t messages() const { return writer_.messages(); }
  const std::string& path() const { return writer_.path(); }

 private:
  mcap::Writer writer_;
  std::map<std::pair<std::string, std::string>, std::uint16_t, std::less<>> channels_;
};

}  // namespace triton::gateway
