// MCAP (https://mcap.dev/spec, format version 0) writer and reader for
// protobuf messages, so recordings open in Foxglove Studio and PlotJuggler.
//
// Writer: header (profile ""), schemas (encoding "protobuf", data = the
// FileDescriptorSet of the message's file and its dependencies), channels
// (message encoding "protobuf"), messages in uncompressed chunks each followed
// by its message indexes, then data end, summary (schemas, channels,
// statistics, chunk indexes), summary offsets and footer. flush() closes the
// open chunk and hands it to the OS: call it at least once a second and a
// crash loses at most that second (the reader reads a file cut anywhere up to
// its last complete chunk). CRC-32 of every chunk, the data section and the
// summary is written.
//
// Reader: reads the data section in file order (it does not need the summary),
// so it also reads the file of a process that crashed.
#pragma once

#include <google/protobuf/descriptor.h>

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace triton::mcap {

struct Schema {
  std::uint16_t id = 0;
  std::string name;      // e.g. "triton.telemetry.NavState"
  std::string encoding;  // "protobuf"
  std::string data;      // serialized google.protobuf.FileDescriptorSet
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  // 0 = no schema
  std::string topic;
  std::string message_encoding;  // "protobuf"
  std::map<std::string, std::string> metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;      // receive time, ns since the Unix epoch
  std::uint64_t publish_time_ns = 0;  // sender's time, ns since the Unix epoch
  std::string data;                   // the serialized message
};

// The FileDescriptorSet of d's file and every file it depends on
// (dependencies first), serialized.
std::string file_descriptor_set(const google::protobuf::Descriptor* d);

// Seconds (double) -> MCAP nanoseconds (0 for negative / non-finite).
std::uint64_t to_ns(double t_s);

class Writer {
 public:
  struct Options {
    std::size_t chunk_size = 1 << 20;  // close a chunk once its records reach this, bytes
    std::string library = "triton-mcap";
  };

  // Opens (truncates) path and writes the magic and header. Throws
  // std::runtime_error naming the path.
  explicit Writer(const std::string& path);
  Writer(const std::string& path, Options options);
  ~Writer();  // close()
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // A schema for protobuf message type d (one per type; the same id again).
  std::uint16_t add_schema(const google::protobuf::Descriptor* d);
  // A channel (schema_id 0 = no schema).
  std::uint16_t add_channel(const std::string& topic, std::uint16_t schema_id,
                            const std::map<std::string, std::string>& metadata = {});
  // Append a message to the open chunk. Sequence is per channel, +1 per message.
  void write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             std::string_view data);
  // Close the open chunk (if any) and flush it to the OS. Returns false on a write error.
  bool flush();
  // Flush, write data end, summary and footer; the file is complete. Idempotent.
  void close();

  const std::string& path() const { return path_; }
  std::uint64_t messages() const { return message_count_; }
  std::uint64_t bytes_written() const { return offset_; }
  bool ok() const { return ok_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length, size;
  };
  void put(const std::string& bytes);  // to the file, updating the data CRC and offset
  void close_chunk();

  std::string path_;
  Options options_;
  std::FILE* file_ = nullptr;
  bool ok_ = true;
  bool closed_ = false;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;  // running CRC-32 state of the data section
  std::map<std::string, std::uint16_t> schema_ids_;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  // Open chunk.
  std::string chunk_;
  std::uint64_t chunk_start_ns_ = 0;
  std::uint64_t chunk_end_ns_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::uint64_t message_count_ = 0;
  std::uint64_t start_ns_ = 0;
  std::uint64_t end_ns_ = 0;
};

class Reader {
 public:
  // Reads the whole file. Throws std::runtime_error if it does not start with
  // the MCAP magic and header.
  explicit Reader(const std::string& path);

  // Next message in file order, false at the end (or at a truncated or
  // corrupt record: see complete()/error()).
  bool next(Message* m);
  // Topic of a message's channel ("" if unknown).
  const std::string& topic(const Message& m) const;

  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  // After next() returned false: true if the file ended with footer and
  // magic (closed properly), false if it was cut (e.g. a crash).
  bool complete() const { return complete_; }
  // A description of the first problem ("" if none): CRC mismatch, bad record.
  const std::string& error() const { return error_; }

 private:
  bool parse_record(std::uint8_t op, std::string_view body, Message* m, bool* got);

  std::string file_;
  std::size_t pos_ = 0;
  std::string chunk_;  // records of the chunk being read
  std::size_t chunk_pos_ = 0;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  bool complete_ = false;
  bool done_ = false;
  std::string error_;
};

// CRC-32 (ISO-HDLC, as zlib's crc32): crc32_update(0, data) for a whole buffer.
std::uint32_t crc32_update(std::uint32_t crc, std::string_view data);

}  // namespace triton::mcap
