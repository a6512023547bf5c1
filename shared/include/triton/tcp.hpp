// Plain TCP byte streams for text-protocol devices (the acoustic modem's AT
// interface, the USBL head's USBLLONG lines): non-blocking sockets, for node
// shells that poll them. Endpoints are "tcp://HOST:PORT" like ZeroMQ's.
#pragma once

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

}  // namespace triton::tcp
