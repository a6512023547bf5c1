#include "triton/mcap/mcap.hpp"

#include <google/protobuf/descriptor.pb.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <functional>
#include <set>
#include <stdexcept>

#include <fcntl.h>
#include <unistd.h>

namespace triton::mcap {
namespace {

constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Little-endian primitives of the MCAP spec.
void u8(std::string* o, std::uint8_t v) {
  o->push_back(static_cast<char>(v));
}
template <class T>
void le(std::string* o, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    o->push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFFU));
}
void str(std::string* o, std::string_view s) {
  le<std::uint32_t>(o, static_cast<std::uint32_t>(s.size()));
  o->append(s);
}
std::string record(std::uint8_t op, const std::string& body) {
  std::string r;
  r.reserve(body.size() + 9);
  u8(&r, op);
  le<std::uint64_t>(&r, body.size());
  r += body;
  return r;
}

std::string schema_record(const Schema& s) {
  std::string b;
  le<std::uint16_t>(&b, s.id);
  str(&b, s.name);
  str(&b, s.encoding);
  str(&b, s.data);  // uint32-length-prefixed bytes
  return record(kSchema, b);
}

std::string channel_record(const Channel& c) {
  std::string b;
  le<std::uint16_t>(&b, c.id);
  le<std::uint16_t>(&b, c.schema_id);
  str(&b, c.topic);
  str(&b, c.message_encoding);
  std::string m;
  for (const auto& [k, v] : c.metadata) {
    str(&m, k);
    str(&m, v);
  }
  str(&b, m);  // Map: uint32 byte length + entries
  return record(kChannel, b);
}

// Bounds-checked little-endian reading of one record body.
class Cursor {
 public:
  explicit Cursor(std::string_view s) : s_(s) {}
  template <class T>
  bool le(T* v) {
    if (s_.size() - p_ < sizeof(T))
      return false;
    std::uint64_t x = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i)
      x |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(s_[p_ + i])) << (8 * i);
    *v = static_cast<T>(x);
    p_ += sizeof(T);
    return true;
  }
  bool bytes(std::size_t n, std::string_view* v) {
    if (s_.size() - p_ < n)
      return false;
    *v = s_.substr(p_, n);
    p_ += n;
    return true;
  }
  bool str(std::string* v) {
    std::uint32_t n = 0;
    std::string_view b;
    if (!le(&n) || !bytes(n, &b))
      return false;
    *v = std::string(b);
    return true;
  }
  std::string_view rest() {
    auto r = s_.substr(p_);
    p_ = s_.size();
    return r;
  }

 private:
  std::string_view s_;
  std::size_t p_ = 0;
};

}  // namespace

std::uint32_t crc32_update(std::uint32_t crc, std::string_view data) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k)
        c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (char ch : data)
    crc = table[(crc ^ static_cast<std::uint8_t>(ch)) & 0xFFU] ^ (crc >> 8);
  return ~crc;
}

std::string file_descriptor_set(const google::protobuf::Descriptor* d) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  // Dependencies first (post-order), each file once.
  std::function<void(const google::protobuf::FileDescriptor*)> add =
      [&](const google::protobuf::FileDescriptor* f) {
        if (!seen.insert(f->name()).second)
          return;
        for (int i = 0; i < f->dependency_count(); ++i)
          add(f->dependency(i));
        f->CopyTo(set.add_file());
      };
  add(d->file());
  return set.SerializeAsString();
}

std::uint64_t to_ns(double t_s) {
  if (!std::isfinite(t_s) || t_s <= 0)
    return 0;
  return static_cast<std::uint64_t>(std::llround(t_s * 1e9));
}

Writer::Writer(const std::string& path) : Writer(path, Options{}) {}

Writer::Writer(const std::string& path, Options options)
    : path_(path), options_(std::move(options)) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("MCAP: cannot open '" + path +
                             "' for writing: " + std::strerror(errno));
  put(std::string(kMagic));
  std::string h;
  str(&h, "");  // profile: none (protobuf messages as they are)
  str(&h, options_.library);
  put(record(kHeader, h));
  if (!drain()) {
    const std::string why = error_;
    throw std::runtime_error("MCAP: " + why);
  }
}

Writer::~Writer() {
  close();
}

void Writer::put(const std::string& bytes) {
  out_ += bytes;
  data_crc_ = crc32_update(data_crc_, bytes);
  offset_ += bytes.size();
}

bool Writer::drain() {
  if (fd_ < 0)
    return ok_;
  std::size_t done = 0;
  while (done < out_.size()) {
    const auto n = ::pwrite(fd_, out_.data() + done, out_.size() - done,
                            static_cast<off_t>(written_offset_ + done));
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      fail("writing " + std::to_string(out_.size() - done) + " bytes at offset " +
               std::to_string(written_offset_ + done),
           err, written_offset_, written_crc_, written_messages_);
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  out_.clear();
  written_offset_ = offset_;
  written_crc_ = data_crc_;
  written_messages_ = put_messages_;
  return true;
}

bool Writer::sync() {
  if (fd_ < 0)
    return ok_;
  if (options_.sync && ::fsync(fd_) != 0) {
    // What reached the disk since the last good fsync is unknown: keep only what was synced.
    fail("fsync", errno, synced_offset_, synced_crc_, synced_messages_);
    return false;
  }
  synced_offset_ = written_offset_;
  synced_crc_ = written_crc_;
  synced_messages_ = written_messages_;
  return true;
}

void Writer::fail(const std::string& what, int err, std::uint64_t keep_offset,
                  std::uint32_t keep_crc, std::uint64_t keep_messages) {
  ok_ = false;
  closed_ = true;
  error_ = "'" + path_ + "': " + what + " failed: " + std::strerror(err) + "; the file ends at " +
           std::to_string(keep_offset) + " bytes with " + std::to_string(keep_messages) +
           " messages";
  out_.clear();
  chunk_.clear();
  chunk_index_.clear();
  dropped_ += message_count_ - keep_messages;
  message_count_ = keep_messages;
  written_messages_ = keep_messages;
  // Cut what may be torn (freeing its space), then end the file there: data end and a
  // footer without summary. If even those do not fit, the file stays cut at a record
  // boundary, which the reader reads up to as it would a crash's file.
  if (::ftruncate(fd_, static_cast<off_t>(keep_offset)) == 0) {
    std::string tail;
    std::string de;
    le<std::uint32_t>(&de, keep_crc);
    tail += record(kDataEnd, de);
    u8(&tail, kFooter);
    le<std::uint64_t>(&tail, 20);
    le<std::uint64_t>(&tail, 0);  // summary start: none
    le<std::uint64_t>(&tail, 0);  // summary offset start: none
    le<std::uint32_t>(&tail, 0);  // summary CRC: not computed
    tail += kMagic;
    const auto n = ::pwrite(fd_, tail.data(), tail.size(), static_cast<off_t>(keep_offset));
    if (n != static_cast<ssize_t>(tail.size()) || (options_.sync && ::fsync(fd_) != 0)) {
      if (::ftruncate(fd_, static_cast<off_t>(keep_offset)) != 0) {
        // Nothing more can be done: the reader stops at the torn record.
      }
    }
  }
  ::close(fd_);
  fd_ = -1;
  offset_ = keep_offset;
  written_offset_ = keep_offset;
}

std::uint16_t Writer::add_schema(const google::protobuf::Descriptor* d) {
  auto it = schema_ids_.find(d->full_name());
  if (it != schema_ids_.end())
    return it->second;
  Schema s;
  s.id = static_cast<std::uint16_t>(schemas_.size() + 1);
  s.name = d->full_name();
  s.encoding = "protobuf";
  s.data = file_descriptor_set(d);
  put(schema_record(s));
  drain();
  schema_ids_[s.name] = s.id;
  schemas_.push_back(s);
  return s.id;
}

std::uint16_t Writer::add_channel(const std::string& topic, std::uint16_t schema_id,
                                  const std::map<std::string, std::string>& metadata) {
  Channel c;
  c.id = static_cast<std::uint16_t>(channels_.size() + 1);
  c.schema_id = schema_id;
  c.topic = topic;
  c.message_encoding = "protobuf";
  c.metadata = metadata;
  put(channel_record(c));
  drain();
  channels_.push_back(c);
  channel_counts_[c.id] = 0;
  return c.id;
}

void Writer::write(std::uint16_t channel_id, std::uint64_t log_time_ns,
                   std::uint64_t publish_time_ns, std::string_view data) {
  if (closed_) {
    if (!ok_)
      ++dropped_;
    return;
  }
  std::string b;
  b.reserve(22 + data.size());
  le<std::uint16_t>(&b, channel_id);
  le<std::uint32_t>(&b, ++sequence_[channel_id]);
  le<std::uint64_t>(&b, log_time_ns);
  le<std::uint64_t>(&b, publish_time_ns);
  b.append(data);
  if (chunk_.empty()) {
    chunk_start_ns_ = log_time_ns;
    chunk_end_ns_ = log_time_ns;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += record(kMessage, b);
  if (message_count_ == 0 || log_time_ns < start_ns_)
    start_ns_ = log_time_ns;
  if (message_count_ == 0 || log_time_ns > end_ns_)
    end_ns_ = log_time_ns;
  ++message_count_;
  ++chunk_messages_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size)
    close_chunk();
}

void Writer::close_chunk() {
  if (chunk_.empty())
    return;
  ChunkIndex ci{};
  ci.start_ns = chunk_start_ns_;
  ci.end_ns = chunk_end_ns_;
  ci.offset = offset_;
  std::string b;
  le<std::uint64_t>(&b, chunk_start_ns_);
  le<std::uint64_t>(&b, chunk_end_ns_);
  le<std::uint64_t>(&b, chunk_.size());  // uncompressed size
  le<std::uint32_t>(&b, crc32_update(0, chunk_));
  str(&b, "");  // compression: none
  le<std::uint64_t>(&b, chunk_.size());
  b += chunk_;
  const std::string rec = record(kChunk, b);
  ci.length = rec.size();
  ci.size = chunk_.size();
  put(rec);
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string mi;
    le<std::uint16_t>(&mi, channel);
    std::string arr;
    for (const auto& [t, off] : entries) {
      le<std::uint64_t>(&arr, t);
      le<std::uint64_t>(&arr, off);
    }
    str(&mi, arr);  // Array: uint32 byte length + tuples
    ci.index_offsets[channel] = offset_;
    put(record(kMessageIndex, mi));
  }
  ci.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_index_.clear();
  put_messages_ += chunk_messages_;
  chunk_messages_ = 0;
  drain();
}

bool Writer::flush() {
  if (fd_ < 0)
    return ok_;
  close_chunk();
  return ok_ && sync();
}

void Writer::close() {
  if (closed_ || fd_ < 0)
    return;
  close_chunk();
  if (!ok_)
    return;
  closed_ = true;
  std::string de;
  le<std::uint32_t>(&de, data_crc_);
  put(record(kDataEnd, de));

  // Summary: one group per record kind, then the offsets of the groups.
  const std::uint64_t summary_start = offset_;
  std::uint32_t summary_crc = 0;
  auto sput = [&](const std::string& bytes) {
    summary_crc = crc32_update(summary_crc, bytes);
    put(bytes);
  };
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t op, const std::vector<std::string>& records) {
    if (records.empty())
      return;
    const std::uint64_t start = offset_;
    for (const auto& r : records)
      sput(r);
    groups.push_back({op, start, offset_ - start});
  };
  std::vector<std::string> recs;
  for (const auto& s : schemas_)
    recs.push_back(schema_record(s));
  group(kSchema, recs);
  recs.clear();
  for (const auto& c : channels_)
    recs.push_back(channel_record(c));
  group(kChannel, recs);
  {
    std::string st;
    le<std::uint64_t>(&st, message_count_);
    le<std::uint16_t>(&st, static_cast<std::uint16_t>(schemas_.size()));
    le<std::uint32_t>(&st, static_cast<std::uint32_t>(channels_.size()));
    le<std::uint32_t>(&st, 0);  // attachments
    le<std::uint32_t>(&st, 0);  // metadata
    le<std::uint32_t>(&st, static_cast<std::uint32_t>(chunk_indexes_.size()));
    le<std::uint64_t>(&st, start_ns_);
    le<std::uint64_t>(&st, end_ns_);
    std::string counts;
    for (const auto& [id, n] : channel_counts_) {
      le<std::uint16_t>(&counts, id);
      le<std::uint64_t>(&counts, n);
    }
    str(&st, counts);
    group(kStatistics, {record(kStatistics, st)});
  }
  recs.clear();
  for (const auto& ci : chunk_indexes_) {
    std::string b;
    le<std::uint64_t>(&b, ci.start_ns);
    le<std::uint64_t>(&b, ci.end_ns);
    le<std::uint64_t>(&b, ci.offset);
    le<std::uint64_t>(&b, ci.length);
    std::string m;
    for (const auto& [ch, off] : ci.index_offsets) {
      le<std::uint16_t>(&m, ch);
      le<std::uint64_t>(&m, off);
    }
    str(&b, m);
    le<std::uint64_t>(&b, ci.index_length);
    str(&b, "");
    le<std::uint64_t>(&b, ci.size);  // compressed size = uncompressed (no compression)
    le<std::uint64_t>(&b, ci.size);
    recs.push_back(record(kChunkIndex, b));
  }
  group(kChunkIndex, recs);
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) {
    std::string b;
    u8(&b, g.op);
    le<std::uint64_t>(&b, g.start);
    le<std::uint64_t>(&b, g.length);
    sput(record(kSummaryOffset, b));
  }
  // Footer: the summary CRC covers the summary through summary_offset_start.
  std::string footer;
  u8(&footer, kFooter);
  le<std::uint64_t>(&footer, 20);
  le<std::uint64_t>(&footer, summary_start);
  le<std::uint64_t>(&footer, summary_offset_start);
  summary_crc = crc32_update(summary_crc, footer);
  le<std::uint32_t>(&footer, summary_crc);
  put(footer);
  put(std::string(kMagic));
  // A summary that does not fit (a full disk) fails here, and fail() ends the file after
  // its data without one.
  if (drain() && sync()) {
    ::close(fd_);
    fd_ = -1;
  }
}

Reader::Reader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr)
    throw std::runtime_error("MCAP: cannot open '" + path + "': " + std::strerror(errno));
  if (std::fseek(file_, 0, SEEK_END) == 0) {
    const long end = std::ftell(file_);
    size_ = end > 0 ? static_cast<std::uint64_t>(end) : 0;
  }
  std::string magic(kMagic.size(), '\0');
  if (std::fseek(file_, 0, SEEK_SET) != 0 || size_ < kMagic.size() ||
      std::fread(magic.data(), 1, magic.size(), file_) != magic.size() || magic != kMagic) {
    std::fclose(file_);
    throw std::runtime_error("MCAP: '" + path + "' does not start with the MCAP magic");
  }
  pos_ = kMagic.size();
  char op = 0;
  if (std::fread(&op, 1, 1, file_) != 1 || static_cast<std::uint8_t>(op) != kHeader) {
    std::fclose(file_);
    throw std::runtime_error("MCAP: '" + path + "' has no header record");
  }
  // The header itself is not needed; a file cut inside it (a crash at once) reads as empty.
  std::uint8_t header_op = 0;
  if (read_record(pos_, &header_op, &body_))
    pos_ += 9 + body_.size();
  else
    done_ = true;
}

Reader::~Reader() {
  std::fclose(file_);
}

bool Reader::read_record(std::uint64_t at, std::uint8_t* op, std::string* body) {
  if (at > size_ || size_ - at < 9 || std::fseek(file_, static_cast<long>(at), SEEK_SET) != 0)
    return false;
  std::array<char, 9> head{};
  if (std::fread(head.data(), 1, head.size(), file_) != head.size())
    return false;
  *op = static_cast<std::uint8_t>(head[0]);
  Cursor lc(std::string_view(head.data() + 1, 8));
  std::uint64_t len = 0;
  lc.le(&len);
  if (len > size_ - at - 9)
    return false;
  body->resize(len);
  return std::fread(body->data(), 1, len, file_) == len;
}

const std::string& Reader::topic(const Message& m) const {
  static const std::string none;
  auto it = channels_.find(m.channel_id);
  return it != channels_.end() ? it->second.topic : none;
}

bool Reader::chunk_records(std::string_view body, std::string* records) {
  Cursor c(body);
  std::uint64_t start = 0;
  std::uint64_t end = 0;
  std::uint64_t size = 0;
  std::uint32_t crc = 0;
  std::string compression;
  std::uint64_t n = 0;
  std::string_view recs;
  if (!c.le(&start) || !c.le(&end) || !c.le(&size) || !c.le(&crc) || !c.str(&compression) ||
      !c.le(&n) || !c.bytes(n, &recs))
    return false;
  if (!compression.empty()) {
    error_ = "chunk compression '" + compression + "' is not supported";
    return false;
  }
  if (crc != 0 && crc32_update(0, recs) != crc) {
    error_ = "chunk CRC mismatch";
    return false;
  }
  records->assign(recs);
  return true;
}

namespace {
bool parse_message(std::string_view body, Message* m) {
  Cursor c(body);
  if (!c.le(&m->channel_id) || !c.le(&m->sequence) || !c.le(&m->log_time_ns) ||
      !c.le(&m->publish_time_ns))
    return false;
  m->data = std::string(c.rest());
  return true;
}

// The record at `at` in a chunk's records: opcode and body; false if cut.
bool record_in(std::string_view records, std::size_t at, std::uint8_t* op, std::string_view* body) {
  if (at > records.size() || records.size() - at < 9)
    return false;
  *op = static_cast<std::uint8_t>(records[at]);
  Cursor lc(records.substr(at + 1, 8));
  std::uint64_t len = 0;
  lc.le(&len);
  if (len > records.size() - at - 9)
    return false;
  *body = records.substr(at + 9, len);
  return true;
}
}  // namespace

bool Reader::parse_record(std::uint8_t op, std::string_view body, Message* m, bool* got) {
  Cursor c(body);
  *got = false;
  switch (op) {
    case kSchema: {
      Schema s;
      if (!c.le(&s.id) || !c.str(&s.name) || !c.str(&s.encoding) || !c.str(&s.data))
        return false;
      schemas_[s.id] = std::move(s);
      return true;
    }
    case kChannel: {
      Channel ch;
      std::string map;
      if (!c.le(&ch.id) || !c.le(&ch.schema_id) || !c.str(&ch.topic) ||
          !c.str(&ch.message_encoding) || !c.str(&map))
        return false;
      Cursor mc(map);
      std::string k;
      std::string v;
      while (mc.str(&k)) {
        if (!mc.str(&v))
          return false;
        ch.metadata[k] = v;
      }
      channels_[ch.id] = std::move(ch);
      return true;
    }
    case kMessage:
      *got = parse_message(body, m);
      return *got;
    case kChunk:
      if (!chunk_records(body, &chunk_))
        return false;
      chunk_pos_ = 0;
      return true;
    default:
      return true;  // indexes, statistics, data end, summary offsets: not needed to iterate
  }
}

bool Reader::next(Message* m, Location* where) {
  while (!done_) {
    // Inside a chunk first.
    while (chunk_pos_ < chunk_.size()) {
      std::uint8_t op = 0;
      std::string_view body;
      if (!record_in(chunk_, chunk_pos_, &op, &body)) {
        error_ = "truncated record inside a chunk";
        done_ = true;
        return false;
      }
      const std::size_t at = chunk_pos_;
      chunk_pos_ += 9 + body.size();
      bool got = false;
      if (!parse_record(op, body, m, &got)) {
        if (error_.empty())
          error_ = "malformed record in a chunk";
        done_ = true;
        return false;
      }
      if (got) {
        if (where != nullptr)
          *where = Location{chunk_offset_, at};
        return true;
      }
    }
    chunk_.clear();
    chunk_pos_ = 0;
    std::uint8_t op = 0;
    const std::uint64_t at = pos_;
    if (!read_record(at, &op, &body_)) {
      done_ = true;  // cut between records or inside the last one (a crash); complete_ false
      return false;
    }
    pos_ = at + 9 + body_.size();
    if (op == kFooter) {
      std::string magic(kMagic.size(), '\0');
      complete_ = size_ - pos_ == kMagic.size() &&
                  std::fread(magic.data(), 1, magic.size(), file_) == magic.size() &&
                  magic == kMagic;
      if (!complete_)
        error_ = "no closing magic after the footer";
      done_ = true;
      return false;
    }
    chunk_offset_ = op == kChunk ? at : Location::kNoChunk;
    bool got = false;
    if (!parse_record(op, body_, m, &got)) {
      if (error_.empty())
        error_ = "malformed record (opcode " + std::to_string(op) + ")";
      done_ = true;
      return false;
    }
    if (got) {
      if (where != nullptr)
        *where = Location{Location::kNoChunk, at};
      return true;
    }
  }
  return false;
}

bool Reader::read(const Location& at, Message* m) {
  std::uint8_t op = 0;
  std::string_view body;
  if (at.chunk_offset == Location::kNoChunk) {
    if (!read_record(at.record_offset, &op, &body_) || op != kMessage) {
      error_ = "no message record at offset " + std::to_string(at.record_offset);
      return false;
    }
    body = body_;
  } else {
    const std::string* records = &cache_;
    if (at.chunk_offset == chunk_offset_ && !chunk_.empty()) {
      records = &chunk_;
    } else if (at.chunk_offset != cache_offset_) {
      cache_offset_ = Location::kNoChunk;
      std::string chunk;
      if (!read_record(at.chunk_offset, &op, &chunk) || op != kChunk ||
          !chunk_records(chunk, &cache_)) {
        error_ = "no chunk at offset " + std::to_string(at.chunk_offset);
        return false;
      }
      cache_offset_ = at.chunk_offset;
    }
    if (!record_in(*records, at.record_offset, &op, &body) || op != kMessage) {
      error_ = "no message record at offset " + std::to_string(at.record_offset) +
               " of the chunk at " + std::to_string(at.chunk_offset);
      return false;
    }
  }
  if (!parse_message(body, m)) {
    error_ = "malformed message record";
    return false;
  }
  return true;
}

}  // namespace triton::mcap
