// The vehicle's command ledger on disk, so that a command resent after a restart (the gateway's
// or a console's retry of the same id) is answered from it instead of being run again. An
// append-only file of the acks given, each a varint length and a serialized triton.cmd.Ack,
// fsynced at each append (commands are rare); rewritten through PATH.tmp, fsync and rename
// when it holds more than twice the ledger's capacity. Node-side helper: it does file I/O.
#pragma once

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include "triton/command.pb.h"

namespace triton {

class LedgerFile {
 public:
  // Opens PATH (creating it and its folder) and reads the acks it holds, oldest first. Throws
  // std::runtime_error naming the file when it cannot be opened or a record in it is not an
  // ack; a torn last record (a power loss during an append) is cut off and said in torn().
  LedgerFile(std::string path, std::size_t capacity);
  ~LedgerFile();
  LedgerFile(const LedgerFile&) = delete;
  LedgerFile& operator=(const LedgerFile&) = delete;

  // The newest `capacity` acks read at start, oldest first.
  std::vector<cmd::Ack> loaded() const { return {recent_.begin(), recent_.end()}; }
  bool torn() const { return torn_; }
  // Appends one ack and syncs it to the disk. False, with *why, when that fails (the ack is
  // then only in memory: a restart would not know it).
  bool append(const cmd::Ack& ack, std::string* why = nullptr);
  std::size_t records() const { return records_; }  // in the file now
  const std::string& path() const { return path_; }

 private:
  bool compact(std::string* why);

  std::string path_;
  std::size_t capacity_;
  int fd_ = -1;
  std::size_t records_ = 0;
  bool torn_ = false;
  std::deque<cmd::Ack> recent_;  // the newest `capacity` acks, for compaction
};

}  // namespace triton
