#include "triton/state_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace triton {

std::optional<std::vector<std::uint64_t>> read_state_numbers(const std::string& path,
                                                             std::size_t count) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && !ec)
    return std::nullopt;
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error(path + ": cannot read the state file: " + std::strerror(errno));
  std::stringstream text;
  text << in.rdbuf();
  std::vector<std::uint64_t> out;
  std::string word;
  while (text >> word) {
    std::size_t used = 0;
    std::uint64_t v = 0;
    try {
      if (word[0] == '-')
        throw std::invalid_argument(word);
      v = std::stoull(word, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != word.size())
      throw std::runtime_error(path + ": state file: '" + word + "' is not an unsigned integer");
    out.push_back(v);
  }
  if (out.size() != count)
    throw std::runtime_error(path + ": state file holds " + std::to_string(out.size()) +
                             " numbers, " + std::to_string(count) + " expected");
  return out;
}

bool write_state_numbers(const std::string& path, const std::vector<std::uint64_t>& numbers,
                         std::string* why) {
  std::string text;
  for (std::size_t i = 0; i < numbers.size(); ++i)
    text += (i ? " " : "") + std::to_string(numbers[i]);
  text += "\n";
  return write_file_durably(path, text, why);
}

bool write_file_durably(const std::string& path, const std::string& text, std::string* why) {
  auto fail = [&](const std::string& what) {
    if (why != nullptr)
      *why = path + ": " + what + ": " + std::strerror(errno);
    return false;
  };
  const std::filesystem::path p(path);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : ".";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    return fail("cannot create " + tmp);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      errno = e;
      return fail("cannot write " + tmp);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return fail("cannot sync " + tmp);
  }
  if (::close(fd) != 0)
    return fail("cannot close " + tmp);
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    return fail("cannot rename " + tmp + " over it");
  // The rename is durable once the folder's entry is.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return true;
}

}  // namespace triton
