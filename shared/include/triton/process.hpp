// Child processes for the demo, benchmarks and integration tests: spawn a
// real binary, signal it, wait for it with a timeout.
#pragma once

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace triton {

class Subprocess {
 public:
  // Start argv[0] (a path) with the arguments. Output goes to log_path
  // (stdout and stderr, appended) or is inherited when log_path is empty.
  // Throws std::runtime_error if it cannot be started.
  explicit Subprocess(const std::vector<std::string>& argv, const std::string& log_path = "");
  ~Subprocess();  // SIGKILL and reap if still running
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  void signal(int sig);
  // Wait up to timeout_s; the exit status (or 128+signal), nullopt on timeout.
  std::optional<int> wait(double timeout_s);
  // SIGTERM, wait up to grace_s, then SIGKILL. Returns the exit status.
  int stop(double grace_s = 5.0);

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
};

// A TCP port on 127.0.0.1 that was free a moment ago: drawn below the kernel's ephemeral
// range (where outgoing connections take their source ports), else the kernel's pick.
int free_tcp_port();

// Run a command to completion, capturing stdout; returns the exit status.
int run_capture(const std::vector<std::string>& argv, std::string* out, double timeout_s = 30);

}  // namespace triton
