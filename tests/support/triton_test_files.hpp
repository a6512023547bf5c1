// Reading a file whole in a test (a process's log, a file a tool wrote).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace triton::test {

// The file's bytes; "" when it cannot be opened.
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

}  // namespace triton::test
