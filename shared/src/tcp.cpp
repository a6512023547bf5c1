#include "triton/tcp.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ostream>
#include <stdexcept>

namespace triton::tcp {
namespace {

void nonblocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
}
void nodelay(int fd) {
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}
// A peer that vanishes without closing (a cable cut, a modem that lost power) is found by the
// kernel's keepalive probes on an idle connection and by the user timeout on unacknowledged
// writes; reads then fail, the node closes the socket and reconnects.
void keepalive(int fd) {
  int one = 1;
  int idle = kKeepaliveIdleS, interval = kKeepaliveIntervalS, count = kKeepaliveProbes;
  unsigned user_timeout_ms = 1000U * kDeadPeerS;
  ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPIDLE, &idle, sizeof idle);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPINTVL, &interval, sizeof interval);
  ::setsockopt(fd, IPPROTO_TCP, TCP_KEEPCNT, &count, sizeof count);
  ::setsockopt(fd, IPPROTO_TCP, TCP_USER_TIMEOUT, &user_timeout_ms, sizeof user_timeout_ms);
}
bool resolve(const std::string& host, int port, sockaddr_in* addr) {
  std::memset(addr, 0, sizeof *addr);
  addr->sin_family = AF_INET;
  addr->sin_port = htons(static_cast<std::uint16_t>(port));
  const std::string h = host == "*" ? "0.0.0.0" : (host == "localhost" ? "127.0.0.1" : host);
  return ::inet_pton(AF_INET, h.c_str(), &addr->sin_addr) == 1;
}

}  // namespace

void parse_endpoint(const std::string& endpoint, std::string* host, int* port) {
  std::string e = endpoint;
  if (e.rfind("tcp://", 0) == 0)
    e = e.substr(6);
  const auto colon = e.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw std::invalid_argument("TCP endpoint '" + endpoint + "': expected tcp://HOST:PORT");
  *host = e.substr(0, colon);
  char* end = nullptr;
  const long p = std::strtol(e.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || p < 0 || p > 65535)
    throw std::invalid_argument("TCP endpoint '" + endpoint + "': bad port");
  *port = static_cast<int>(p);
}

int listen(const std::string& endpoint) {
  std::string host;
  int port = 0;
  parse_endpoint(endpoint, &host, &port);
  sockaddr_in addr{};
  if (!resolve(host, port, &addr))
    throw std::runtime_error("TCP endpoint '" + endpoint + "': host must be an IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0)
    throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 8) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw std::runtime_error("cannot listen on " + endpoint + ": " + why);
  }
  nonblocking(fd);
  return fd;
}

int accept(int listen_fd) {
  const int fd = ::accept(listen_fd, nullptr, nullptr);
  if (fd < 0)
    return -1;
  nonblocking(fd);
  nodelay(fd);
  keepalive(fd);
  return fd;
}

int connect(const std::string& endpoint) {
  std::string host;
  int port = 0;
  parse_endpoint(endpoint, &host, &port);
  sockaddr_in addr{};
  if (!resolve(host, port, &addr))
    return -1;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0)
    return -1;
  nonblocking(fd);
  nodelay(fd);
  keepalive(fd);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 && errno != EINPROGRESS) {
    ::close(fd);
    return -1;
  }
  return fd;
}

int connect_result(int fd) {
  pollfd p{fd, POLLOUT, 0};
  if (::poll(&p, 1, 0) <= 0)
    return 0;
  int err = 0;
  socklen_t len = sizeof err;
  if (::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0 || err != 0)
    return -1;
  return 1;
}

bool write_all(int fd, const std::string& bytes, int timeout_ms) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, timeout_ms) <= 0)
        return false;
      continue;
    }
    if (n < 0 && errno == EINTR)
      continue;
    return false;
  }
  return true;
}

long read_some(int fd, std::string* out) {
  char buf[4096];
  long total = 0;
  while (true) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n > 0) {
      out->append(buf, static_cast<std::size_t>(n));
      total += n;
      continue;
    }
    if (n == 0)
      return total > 0 ? total : 0;
    if (errno == EINTR)
      continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK)
      return total > 0 ? total : -1;
    return total > 0 ? total : -2;
  }
}

void close(int fd) {
  if (fd >= 0)
    ::close(fd);
}

bool wait_readable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0;
}

DeviceStream::DeviceStream(std::string endpoint, std::string name, std::ostream* log,
                           std::string log_prefix, double retry_s)
    : endpoint_(std::move(endpoint)),
      name_(std::move(name)),
      log_(log),
      log_prefix_(std::move(log_prefix)),
      retry_s_(retry_s) {}

DeviceStream::~DeviceStream() {
  close(fd_);
}

bool DeviceStream::pump(double now_s, std::string* in, bool* dropped) {
  *dropped = false;
  if (fd_ < 0) {
    if (now_s < next_try_s_)
      return false;
    next_try_s_ = now_s + retry_s_;
    fd_ = connect(endpoint_);
    connected_ = false;
    return false;
  }
  if (!connected_) {
    const int r = connect_result(fd_);
    if (r < 0)
      close_now();
    if (r <= 0)
      return false;
    connected_ = true;
    if (log_ != nullptr)
      *log_ << log_prefix_ << ": " << name_ << " connected at " << endpoint_ << std::endl;
  }
  const long n = read_some(fd_, in);
  if (n == 0 || n == -2) {
    if (log_ != nullptr)
      *log_ << log_prefix_ << ": " << name_ << " at " << endpoint_ << " disconnected" << std::endl;
    close_now();
    *dropped = true;
    return false;
  }
  return true;
}

bool DeviceStream::write(const std::string& bytes, int timeout_ms) {
  return connected_ && write_all(fd_, bytes, timeout_ms);
}

void DeviceStream::close_now() {
  close(fd_);
  fd_ = -1;
  connected_ = false;
}

}  // namespace triton::tcp
