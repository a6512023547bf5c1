#include "triton/ledger_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "triton/state_file.hpp"

namespace triton {
namespace {

std::string error_text(int err) {
  return std::strerror(err);
}

bool write_all(int fd, const std::string& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const auto n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
      return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

void varint(std::string* out, std::uint64_t v) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

std::string record_of(const cmd::Ack& ack) {
  const std::string body = ack.SerializeAsString();
  std::string r;
  varint(&r, body.size());
  return r + body;
}

}  // namespace

LedgerFile::LedgerFile(std::string path, std::size_t capacity)
    : path_(std::move(path)), capacity_(capacity) {
  if (capacity_ == 0)
    throw std::invalid_argument("LedgerFile: capacity must be > 0");
  const auto parent = std::filesystem::path(path_).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
  }
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("command ledger '" + path_ + "': cannot open: " + error_text(errno));
  std::string bytes;
  char buf[65536];
  for (ssize_t n; (n = ::read(fd_, buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR)
      continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd_);
      throw std::runtime_error("command ledger '" + path_ + "': cannot read: " + error_text(err));
    }
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  std::size_t at = 0;
  while (at < bytes.size()) {
    std::uint64_t len = 0;
    int shift = 0;
    std::size_t p = at;
    bool have_len = false;
    while (p < bytes.size() && shift < 64) {
      const auto b = static_cast<std::uint8_t>(bytes[p++]);
      len |= static_cast<std::uint64_t>(b & 0x7F) << shift;
      shift += 7;
      if ((b & 0x80) == 0) {
        have_len = true;
        break;
      }
    }
    if (!have_len || len > bytes.size() - p) {
      // The last append was cut by a power loss: what is before it is whole.
      torn_ = true;
      break;
    }
    cmd::Ack ack;
    if (!ack.ParseFromArray(bytes.data() + p, static_cast<int>(len))) {
      ::close(fd_);
      throw std::runtime_error("command ledger '" + path_ + "': record at byte " +
                               std::to_string(at) + " is not a triton.cmd.Ack");
    }
    recent_.push_back(std::move(ack));
    if (recent_.size() > capacity_)
      recent_.pop_front();
    ++records_;
    at = p + len;
  }
  if (torn_ && ::ftruncate(fd_, static_cast<off_t>(at)) != 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("command ledger '" + path_ +
                             "': cannot cut its torn end: " + error_text(err));
  }
  ::lseek(fd_, static_cast<off_t>(at), SEEK_SET);
}

LedgerFile::~LedgerFile() {
  if (fd_ >= 0)
    ::close(fd_);
}

bool LedgerFile::append(const cmd::Ack& ack, std::string* why) {
  recent_.push_back(ack);
  if (recent_.size() > capacity_)
    recent_.pop_front();
  if (records_ + 1 > 2 * capacity_)
    return compact(why);
  if (fd_ < 0 || !write_all(fd_, record_of(ack)) || ::fsync(fd_) != 0) {
    if (why != nullptr)
      *why = "command ledger '" + path_ + "': cannot append: " + error_text(errno);
    return false;
  }
  ++records_;
  return true;
}

bool LedgerFile::compact(std::string* why) {
  std::string bytes;
  for (const auto& a : recent_)
    bytes += record_of(a);
  if (!write_file_durably(path_, bytes, why))
    return false;
  if (fd_ >= 0)
    ::close(fd_);
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) {
    if (why != nullptr)
      *why = "command ledger '" + path_ + "': cannot reopen: " + error_text(errno);
    return false;
  }
  records_ = recent_.size();
  return true;
}

}  // namespace triton
