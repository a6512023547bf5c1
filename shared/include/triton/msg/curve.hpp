// ZeroMQ CURVE for the surface sockets (ground <-> gateway): key files made by
// triton-keygen, server/client socket set-up, and a ZAP handler that admits
// only the client public keys listed in an allowed-keys file. Plain TCP is
// allowed only on loopback endpoints (and the set-up says so, for the log).
//
// Key file (the czmq "zcert" text layout, so czmq certificates load too):
//   curve
//       public-key = "<40 Z85 characters>"
//       secret-key = "<40 Z85 characters>"     (secret files only; mode 0600/0400)
// Allowed-keys file: one client per line, "<40-char Z85 public key> [name]";
// a line starting with '#' is a comment ('#' is also a Z85 character, so
// not elsewhere), blank lines are ignored. The name (default: the first
// 8 key characters) is the ZAP user id: a server reads it from every message
// of that client as the "User-Id" property (see peer_user_id).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "triton/msg/command.hpp"
#include "triton/msg/pubsub.hpp"

namespace triton::msg::curve {

struct KeyPair {
  std::string public_z85;  // 40 characters
  std::string secret_z85;  // 40 characters; empty for a public-only key
};

// True if libzmq was built with CURVE.
bool available();
// A fresh key pair (zmq_curve_keypair). Throws std::runtime_error without CURVE.
KeyPair generate();
// Write `<base>.key` (public + secret, mode 0600) and `<base>.pub` (public,
// mode 0644). Throws std::runtime_error naming the path on failure.
void write_key_files(const std::string& base, const KeyPair& pair);
// Load a secret key file. Refuses (std::runtime_error naming path and reason)
// a missing file, a mode allowing group/other access, a missing or malformed key,
// a public key that does not match the secret one.
KeyPair load_secret_key_file(const std::string& path);
// Load the public key of a key file (.pub or .key).
std::string load_public_key_file(const std::string& path);
// Allowed client keys: public key -> name. Throws on a malformed line (path:line).
std::map<std::string, std::string> load_allowed_keys(const std::string& path);
// True for a Z85 key of 40 characters.
bool valid_key(const std::string& z85);

// True for endpoints that never leave the host: inproc://, ipc://,
// tcp://127.x.x.x, tcp://localhost, tcp://[::1].
bool is_loopback_endpoint(const std::string& endpoint);

// How one socket is secured. `own` empty = plain. A client also needs the
// server's public key.
struct Security {
  std::optional<KeyPair> own;
  std::string server_public_z85;  // clients only
  std::string zap_domain = "triton";
};

// Apply before bind (server) / connect (client). Plain on a non-loopback
// endpoint throws std::runtime_error; otherwise returns a line for the log,
// e.g. "tcp://127.0.0.1:5700: plain TCP (loopback only)".
std::string secure_server(zmq::socket_t& s, const std::string& endpoint, const Security& sec);
std::string secure_client(zmq::socket_t& s, const std::string& endpoint, const Security& sec);

// The project's socket classes, secured (they bind/connect in their
// constructors, so these create them on a private inproc endpoint first, drop
// it, then secure and bind/connect the real one). `log` gets the line above.
std::unique_ptr<Publisher> make_publisher(zmq::context_t& ctx, const std::string& endpoint,
                                          const Security& sec, int send_hwm = 10000,
                                          std::string* log = nullptr);
std::unique_ptr<CommandServer> make_command_server(zmq::context_t& ctx, const std::string& endpoint,
                                                   const Security& sec, std::string* log = nullptr,
                                                   const std::string& responder = "command-server");
std::unique_ptr<CommandClient> make_command_client(zmq::context_t& ctx, const std::string& endpoint,
                                                   std::string issuer, const Security& sec,
                                                   bool immediate = false,
                                                   std::string* log = nullptr);
// Subscriber connects after construction: secure it, then connect.
void connect_subscriber(Subscriber& sub, const std::string& endpoint, const Security& sec,
                        std::string* log = nullptr);

// The ZAP user id ZeroMQ attached to a received message ("" if none / plain).
// On a ROUTER the routing-id frame carries none: ask a frame after it.
std::string peer_user_id(zmq::message_t& m);

// ZAP handler (RFC 27) on inproc://zeromq.zap.01 of `ctx`, on its own thread:
// CURVE clients whose public key is in `allowed` are accepted (user id = the
// name), all others refused (400). Other mechanisms (NULL on loopback sockets
// that did not set a domain never reach ZAP) are refused unless allow_null.
// Create it before the secured sockets bind; it stops in its destructor.
class ZapAuthenticator {
 public:
  using Log = std::function<void(const std::string&)>;
  // `reload_path`: the allowed-keys file, read again when it changes (checked every
  // kReloadPeriodS): keys taken out are refused from the next handshake on, keys added
  // admitted; a file that does not load keeps the keys in use (logged). "" = never.
  ZapAuthenticator(zmq::context_t& ctx, std::map<std::string, std::string> allowed, Log log = {},
                   bool allow_null = false, std::string reload_path = "");
  static constexpr double kReloadPeriodS = 1.0;
  // The name is still one of an allowed key (for sessions opened before a revocation).
  bool allows_user(const std::string& name) const;
  std::uint64_t reloads() const { return reloads_.load(); }
  ~ZapAuthenticator();
  ZapAuthenticator(const ZapAuthenticator&) = delete;
  ZapAuthenticator& operator=(const ZapAuthenticator&) = delete;

  std::uint64_t accepted() const { return accepted_.load(); }
  std::uint64_t refused() const { return refused_.load(); }

 private:
  void run();
  void reload_if_changed();

  zmq::socket_t socket_;
  mutable std::mutex mu_;  // allowed_, read by allows_user from the node's thread
  std::map<std::string, std::string> allowed_;
  std::string reload_path_;
  std::string file_stamp_;  // mtime and size last seen
  double next_check_s_ = 0;
  std::atomic<std::uint64_t> reloads_{0};
  Log log_;
  bool allow_null_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> accepted_{0};
  std::atomic<std::uint64_t> refused_{0};
  std::thread thread_;
};

// A node's bound sockets secured from its config fields: with `secret_key_file`, CURVE and a
// ZAP handler admitting only the keys of `allowed_keys_file` (required then; its absence is a
// config::ConfigError naming both fields); without, plain (loopback only, as secure_server
// checks). `node` prefixes the log lines (e.g. "triton-vehicle").
struct ServerSecurity {
  Security security;
  std::unique_ptr<ZapAuthenticator> zap;
};
ServerSecurity server_security(zmq::context_t& ctx, const std::string& secret_key_file,
                               const std::string& allowed_keys_file, const std::string& node);

}  // namespace triton::msg::curve
