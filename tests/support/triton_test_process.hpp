// Run a command line in a shell (a real subprocess) and collect its exit status and output.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace triton::test {

struct ProcResult {
  int rc = -1;      // exit status (-1: did not exit normally)
  std::string out;  // stdout, and stderr too when asked
};

inline ProcResult run_command(const std::string& cmd, bool with_stderr = true) {
  ProcResult r;
  FILE* p = popen((cmd + (with_stderr ? " 2>&1" : " 2>/dev/null")).c_str(), "r");
  if (!p)
    return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p))
    r.out.append(buf, n);
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace triton::test
