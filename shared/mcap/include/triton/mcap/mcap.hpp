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
// Reader: reads the data section in file order from disk (it does not need the
// summary), so it also reads the file of a process that crashed; a message's
// location can be kept and the message read again (a replay's index).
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
    bool sync = true;  // fsync at every flush() and close(): a power loss loses one flush period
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
  // Close the open chunk (if any), write it and fsync the file (Options::sync). Returns false
  // once a write or sync has failed: see error().
  bool flush();
  // Flush, write data end, summary and footer; the file is complete. Idempotent.
  void close();

  const std::string& path() const { return path_; }
  // Messages accepted by write() (those after a failure are counted in dropped() instead).
  std::uint64_t messages() const { return message_count_; }
  // Bytes of the file so far, including those still buffered (the open chunk excluded).
  std::uint64_t bytes_written() const { return offset_; }
  bool ok() const { return ok_; }
  // After a failed write or sync (a full disk, an I/O error, the file size limit): what failed.
  // The writer then stops: it cuts the file back to the last record that reached the disk
  // whole, ends it there with a data end and a footer (no summary) if those still fit, and
  // closes it, so the file reads to that point. Later messages are counted, not written.
  const std::string& error() const { return error_; }
  std::uint64_t dropped() const { return dropped_; }
  // Messages in the file as kept (after a failure: those before the cut).
  std::uint64_t messages_kept() const { return written_messages_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length, size;
  };
  void put(const std::string& bytes);  // to the output buffer, updating the data CRC and offset
  bool drain();                        // the output buffer to the file; false on failure
  bool sync();                         // fsync (Options::sync); false on failure
  void fail(const std::string& what, int err, std::uint64_t keep_offset, std::uint32_t keep_crc,
            std::uint64_t keep_messages);
  void close_chunk();

  std::string path_;
  Options options_;
  int fd_ = -1;
  bool ok_ = true;
  bool closed_ = false;
  std::string error_;
  std::uint64_t dropped_ = 0;
  std::uint64_t offset_ = 0;    // file offset after everything put so far
  std::uint32_t data_crc_ = 0;  // running CRC-32 state of the data section
  std::string out_;             // put but not yet written
  // The last point where the file ended on a whole record on disk, and the data CRC and
  // message count there: after a successful write, and after a successful fsync.
  std::uint64_t written_offset_ = 0, synced_offset_ = 0;
  std::uint32_t written_crc_ = 0, synced_crc_ = 0;
  std::uint64_t written_messages_ = 0, synced_messages_ = 0;
  std::uint64_t chunk_messages_ = 0;  // messages in the open chunk
  std::uint64_t put_messages_ = 0;    // messages in chunks put so far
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

// Where a message lies in its file, to read it again later (Reader::read).
struct Location {
  static constexpr std::uint64_t kNoChunk = ~std::uint64_t{0};
  std::uint64_t chunk_offset = kNoChunk;  // file offset of its chunk record; kNoChunk: none
  std::uint64_t record_offset = 0;        // offset of its record in the chunk's records (or file)
};

class Reader {
 public:
  // Opens the file and reads its magic and header; the rest is read from disk as next() and
  // read() need it (one chunk in memory at a time). Throws std::runtime_error naming the
  // path if it cannot be opened or does not start with the MCAP magic and header.
  explicit Reader(const std::string& path);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // Next message in file order, false at the end (or at a truncated or
  // corrupt record: see complete()/error()). `where`, if given, receives its location.
  bool next(Message* m, Location* where = nullptr);
  // The message at a location next() gave; false (and error()) if it is not one.
  bool read(const Location& at, Message* m);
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
  // The record at file offset `at`: its opcode and body; false if the file ends inside it.
  bool read_record(std::uint64_t at, std::uint8_t* op, std::string* body);
  // A chunk record's records (CRC checked) into *records; false and error_ if bad.
  bool chunk_records(std::string_view body, std::string* records);
  bool parse_record(std::uint8_t op, std::string_view body, Message* m, bool* got);

  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t size_ = 0;  // file size at open, bytes
  std::uint64_t pos_ = 0;   // file offset of the next record outside chunks
  std::string body_;        // the record being read
  std::string chunk_;       // records of the chunk being read
  std::size_t chunk_pos_ = 0;
  std::uint64_t chunk_offset_ = Location::kNoChunk;
  std::string cache_;  // records of the chunk read() used last
  std::uint64_t cache_offset_ = Location::kNoChunk;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  bool complete_ = false;
  bool done_ = false;
  std::string error_;
};

// CRC-32 (ISO-HDLC, as zlib's crc32): crc32_update(0, data) for a whole buffer.
std::uint32_t crc32_update(std::uint32_t crc, std::string_view data);

}  // namespace triton::mcap
