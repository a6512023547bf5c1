// The gateway's recording: every message it bridges, both directions, with
// its receive time, to an MCAP file (shared/mcap) with the protobuf schemas
// of the topics embedded. One channel per (topic, direction); the channel
// metadata says which ("vehicle->surface", "surface->vehicle", "gateway").
// Node-side helper (it writes files); the gateway calls flush() once a second,
// which fsyncs, so a crash or a power loss loses at most the last second. The
// recording is split into files of a bounded size, and the oldest are deleted
// to keep the recording under a budget; a full disk stops it cleanly.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "triton/mcap/mcap.hpp"

namespace triton::gateway {

// The protobuf type of a topic of the system (shared/include/triton/msg/topics.hpp,
// plus "surface.cmd" = triton.cmd.Command); nullptr if unknown.
const google::protobuf::Descriptor* topic_descriptor(std::string_view topic);

struct RecorderConfig {
  std::string path;                                    // first file; the rest beside it
  std::uint64_t split_bytes = std::uint64_t{1} << 30;  // a new file once one reaches this, bytes
  std::uint64_t keep_bytes = 0;  // the files together under this (oldest deleted); 0 = all
  mcap::Writer::Options writer;  // chunking, fsync at each flush
};

class Recorder {
 public:
  static constexpr const char* kVehicleToSurface = "vehicle->surface";
  static constexpr const char* kSurfaceToVehicle = "surface->vehicle";
  static constexpr const char* kGateway = "gateway";
  // Topic of the commands the gateway receives from surface clients.
  static constexpr const char* kCommandTopic = "surface.cmd";

  // Creates the parent directory if needed and opens the first file; throws
  // std::invalid_argument for a bad config and std::runtime_error if the file cannot be made.
  explicit Recorder(RecorderConfig config);
  explicit Recorder(const std::string& path) : Recorder(with_path(path)) {}

  void record(std::string_view topic, std::string_view payload, double receive_s,
              const char* direction, const char* link = "");
  // Writes the open chunk and fsyncs. False once a write failed (a full disk, an I/O error):
  // the recorder has then stopped, its file ends readable where the disk stopped taking it
  // (mcap::Writer::error()), and later messages are counted in dropped().
  bool flush();
  void close();
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  // Messages kept in the files written (all files of this recording, deleted ones included).
  std::uint64_t messages() const;
  std::uint64_t dropped() const { return dropped_ + (writer_ ? writer_->dropped() : 0); }
  // The current file (the last one after a failure or close).
  const std::string& path() const { return path_; }
  // Every file this recording made that is still on disk, oldest first.
  const std::vector<std::string>& files() const { return files_; }
  unsigned long deleted_files() const { return deleted_; }
  // Path of the recording's file number n (0 = config.path): <stem>.<n><ext>.
  static std::string file_path(const std::string& first, unsigned n);

 private:
  static RecorderConfig with_path(const std::string& path) {
    RecorderConfig c;
    c.path = path;
    return c;
  }
  void open_next();
  void after_write();  // split, or note a failure

  RecorderConfig config_;
  std::unique_ptr<mcap::Writer> writer_;
  std::map<std::pair<std::string, std::string>, std::uint16_t, std::less<>> channels_;
  std::string path_;
  std::vector<std::string> files_;
  unsigned next_file_ = 0;
  bool split_due_ = false;
  unsigned long deleted_ = 0;
  std::uint64_t closed_messages_ = 0;  // messages in files already closed
  std::uint64_t dropped_ = 0;          // messages after a failure, once the writer is gone
  std::string error_;
};

}  // namespace triton::gateway
