#include "triton/process.hpp"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <random>
#include <set>
#include <stdexcept>

#include "triton/clock.hpp"

extern char** environ;

namespace triton {
namespace {

int decode(int status) {
  if (WIFEXITED(status))
    return WEXITSTATUS(status);
  if (WIFSIGNALED(status))
    return 128 + WTERMSIG(status);
  return -1;
}

pid_t spawn(const std::vector<std::string>& argv, posix_spawn_file_actions_t* actions) {
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const auto& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], actions, nullptr, args.data(), environ);
  if (rc != 0) {
    throw std::runtime_error("cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  return pid;
}

}  // namespace

Subprocess::Subprocess(const std::vector<std::string>& argv, const std::string& log_path) {
  if (argv.empty())
    throw std::invalid_argument("Subprocess: empty argv");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!log_path.empty()) {
    posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND,
                                     0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
  }
  try {
    pid_ = spawn(argv, &actions);
  } catch (...) {
    posix_spawn_file_actions_destroy(&actions);
    throw;
  }
  posix_spawn_file_actions_destroy(&actions);
}

Subprocess::~Subprocess() {
  if (pid_ > 0 && !status_) {
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
  }
}

bool Subprocess::running() {
  if (status_)
    return false;
  int st = 0;
  const pid_t r = ::waitpid(pid_, &st, WNOHANG);
  if (r == pid_) {
    status_ = decode(st);
    return false;
  }
  return true;
}

void Subprocess::signal(int sig) {
  if (running())
    ::kill(pid_, sig);
}

std::optional<int> Subprocess::wait(double timeout_s) {
  const double deadline = monotonic_s() + timeout_s;
  while (running()) {
    if (monotonic_s() > deadline)
      return std::nullopt;
    ::usleep(5000);  // reaping a child: the OS offers no portable blocking wait with timeout
  }
  return status_;
}

int Subprocess::stop(double grace_s) {
  signal(SIGTERM);
  if (auto st = wait(grace_s))
    return *st;
  signal(SIGKILL);
  return wait(5.0).value_or(-1);
}

namespace {
// Binds a TCP socket to 127.0.0.1:port (0: the kernel picks); the port bound, or -1.
int try_bind_port(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0)
    throw std::runtime_error("free_tcp_port: socket() failed");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  int bound = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    bound = ntohs(addr.sin_port);
  }
  ::close(fd);
  return bound;
}

// The lowest port of the kernel's ephemeral range (the source ports of outgoing connections).
int ephemeral_low() {
  int lo = 32768;  // the Linux default
  if (FILE* f = std::fopen("/proc/sys/net/ipv4/ip_local_port_range", "r")) {
    if (std::fscanf(f, "%d", &lo) != 1)
      lo = 32768;
    std::fclose(f);
  }
  return lo;
}
}  // namespace

int free_tcp_port() {
  // Below the ephemeral range: a port the kernel hands out (bind to 0) can be taken as the
  // source port of any process's outgoing connection before the caller binds it (parallel
  // tests full of ZeroMQ connections did). Ports below it are taken only by explicit binds.
  const int first = 10000, last = std::min(ephemeral_low(), 65536) - 1;
  if (last - first > 100) {
    static std::mt19937 rng(
        static_cast<std::uint32_t>(::getpid()) * 2654435761u ^
        static_cast<std::uint32_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
    // A port is only checked, not held, until the caller binds it: never hand the same one
    // out twice (a demo draws eight before any process binds; two equal draws collided).
    static std::set<int> given;
    static std::mutex given_mutex;
    std::uniform_int_distribution<int> pick(first, last);
    std::lock_guard<std::mutex> lock(given_mutex);
    for (int k = 0; k < 64; ++k) {
      const int candidate = pick(rng);
      if (given.count(candidate) > 0)
        continue;
      const int port = try_bind_port(candidate);
      if (port > 0) {
        given.insert(port);
        return port;
      }
    }
  }
  const int port = try_bind_port(0);
  if (port < 0)
    throw std::runtime_error("free_tcp_port: bind() failed");
  return port;
}

int run_capture(const std::vector<std::string>& argv, std::string* out, double timeout_s) {
  int pipefd[2];
  if (::pipe(pipefd) != 0)
    throw std::runtime_error("run_capture: pipe() failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipefd[1], 1);
  posix_spawn_file_actions_addclose(&actions, pipefd[0]);
  pid_t pid = -1;
  try {
    pid = spawn(argv, &actions);
  } catch (...) {
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipefd[0]);
    ::close(pipefd[1]);
    throw;
  }
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipefd[1]);
  ::fcntl(pipefd[0], F_SETFL, O_NONBLOCK);
  const double deadline = monotonic_s() + timeout_s;
  char buf[4096];
  int st = 0;
  bool done = false;
  while (!done) {
    const ssize_t n = ::read(pipefd[0], buf, sizeof buf);
    if (n > 0) {
      if (out != nullptr)
        out->append(buf, static_cast<std::size_t>(n));
      continue;
    }
    if (::waitpid(pid, &st, WNOHANG) == pid) {
      done = true;
      while (true) {  // what is left in the pipe
        const ssize_t m = ::read(pipefd[0], buf, sizeof buf);
        if (m <= 0)
          break;
        if (out != nullptr)
          out->append(buf, static_cast<std::size_t>(m));
      }
      break;
    }
    if (monotonic_s() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      ::close(pipefd[0]);
      return -1;
    }
    ::usleep(2000);
  }
  ::close(pipefd[0]);
  return decode(st);
}

}  // namespace triton
