// Plain TCP byte streams for text-protocol devices (the acoustic modem's AT
// interface, the USBL head's USBLLONG lines): non-blocking sockets, for node
// shells that poll them. Endpoints are "tcp://HOST:PORT" like ZeroMQ's.
#pragma once

#include <iosfwd>
#include <string>

namespace triton::tcp {

// Connected and accepted sockets probe an idle peer after kKeepaliveIdleS, every
// kKeepaliveIntervalS, kKeepaliveProbes times (TCP keepalive), and give up on unacknowledged
// data after kDeadPeerS (TCP_USER_TIMEOUT): a peer gone without closing is found within
// kDeadPeerS and the socket's reads fail, as for a closed one.
inline constexpr int kKeepaliveIdleS = 10;
inline constexpr int kKeepaliveIntervalS = 5;
inline constexpr int kKeepaliveProbes = 3;
inline constexpr int kDeadPeerS = kKeepaliveIdleS + kKeepaliveIntervalS * kKeepaliveProbes;

// Split "tcp://HOST:PORT" (or "HOST:PORT"); throws std::invalid_argument.
void parse_endpoint(const std::string& endpoint, std::string* host, int* port);

// A listening socket (SO_REUSEADDR, non-blocking). Throws std::runtime_error.
int listen(const std::string& endpoint);
// Accept one waiting connection (non-blocking, TCP_NODELAY): fd or -1.
int accept(int listen_fd);
// Start a non-blocking connect: fd (connected or in progress) or -1.
int connect(const std::string& endpoint);
// For a connect in progress: 1 connected, 0 still in progress, -1 failed.
int connect_result(int fd);

// Write everything (waits for the socket as needed, up to timeout_ms). False if the peer is gone.
bool write_all(int fd, const std::string& bytes, int timeout_ms = 1000);
// Read what is waiting into *out (appended): bytes read, 0 if the peer closed, -1 if nothing
// was waiting, -2 on error.
long read_some(int fd, std::string* out);
void close(int fd);

// Wait up to timeout_ms for fd to become readable.
bool wait_readable(int fd, int timeout_ms);

// A TCP byte stream to a device (the acoustic modem, the USBL head), connected
// and reconnected by polling: a connect is tried at most every retry_s while the
// stream is down. Node-side I/O; the owner calls pump() from its loop with its
// monotonic clock. With a log stream, connects and drops are said there as
// "<prefix>: <name> connected at <endpoint>" / "... disconnected".
class DeviceStream {
 public:
  DeviceStream(std::string endpoint, std::string name, std::ostream* log = nullptr,
               std::string log_prefix = {}, double retry_s = 1.0);
  ~DeviceStream();
  DeviceStream(const DeviceStream&) = delete;
  DeviceStream& operator=(const DeviceStream&) = delete;

  // Connects as needed and appends what is waiting to *in. True while connected;
  // *dropped is set when the connection was lost in this call.
  bool pump(double now_s, std::string* in, bool* dropped);
  // Writes everything, waiting up to timeout_ms; false when not connected or the peer is gone.
  bool write(const std::string& bytes, int timeout_ms = 200);
  bool connected() const { return connected_; }
  const std::string& endpoint() const { return endpoint_; }

 private:
  void close_now();
  std::string endpoint_;
  std::string name_;
  std::ostream* log_;
  std::string log_prefix_;
  double retry_s_;
  int fd_ = -1;
  bool connected_ = false;
  double next_try_s_ = 0;
};

}  // namespace triton::tcp
