#include "triton/msg/curve.hpp"

#include <sys/stat.h>
#include <zmq.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "triton/clock.hpp"
#include "triton/config.hpp"

namespace triton::msg::curve {
namespace {

constexpr std::size_t kKeyChars = 40;

std::string mode_text(unsigned mode) {
  std::ostringstream os;
  os << "0" << std::oct << (mode & 0777U);
  return os.str();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error("CURVE key file '" + path + "': cannot open (" + std::strerror(errno) +
                             ")");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The value of `name = "..."` (zcert layout) or `name = ...` in a key file.
std::string key_value(const std::string& text, const std::string& name) {
  const std::regex re(name + R"(\s*=\s*\"?([^\"\s]+)\"?)");
  std::smatch m;
  if (!std::regex_search(text, m, re))
    return {};
  return m[1].str();
}

std::string placeholder_endpoint() {
  static std::atomic<unsigned long> n{0};
  return "inproc://triton-curve-placeholder-" + std::to_string(++n);
}

std::string describe(const std::string& endpoint, const Security& sec, bool server) {
  if (sec.own)
    return endpoint + ": CURVE " + (server ? "server" : "client") + " (public key " +
           sec.own->public_z85.substr(0, 8) + "...)";
  return endpoint + ": plain TCP (loopback only, no encryption or client authentication)";
}

void check_plain(const std::string& endpoint, const Security& sec) {
  if (!sec.own && !is_loopback_endpoint(endpoint))
    throw std::runtime_error(endpoint +
                             ": plain TCP is allowed only on loopback; configure CURVE keys "
                             "(triton-keygen) for this endpoint");
}

}  // namespace

bool available() {
  return zmq_has("curve") != 0;
}

bool valid_key(const std::string& z85) {
  if (z85.size() != kKeyChars)
    return false;
  std::array<std::uint8_t, 32> raw{};
  return zmq_z85_decode(raw.data(), z85.c_str()) != nullptr;
}

KeyPair generate() {
  if (!available())
    throw std::runtime_error("libzmq was built without CURVE");
  std::array<char, kKeyChars + 1> pub{};
  std::array<char, kKeyChars + 1> sec{};
  if (zmq_curve_keypair(pub.data(), sec.data()) != 0)
    throw std::runtime_error(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()));
  return {pub.data(), sec.data()};
}

void write_key_files(const std::string& base, const KeyPair& pair) {
  auto write = [](const std::string& path, const std::string& text, mode_t mode) {
    std::remove(path.c_str());
    std::ofstream out(path);
    if (!out)
      throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
    // Tighten before the secret goes in.
    if (::chmod(path.c_str(), mode) != 0)
      throw std::runtime_error("cannot chmod '" + path + "': " + std::strerror(errno));
    out << text;
    if (!out.flush())
      throw std::runtime_error("cannot write '" + path + "'");
  };
  const std::string head =
      "#   TRITON CURVE certificate (triton-keygen)\ncurve\n    public-key = \"" + pair.public_z85 +
      "\"\n";
  write(base + ".key", head + "    secret-key = \"" + pair.secret_z85 + "\"\n", 0600);
  write(base + ".pub", head, 0644);
}

KeyPair load_secret_key_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw std::runtime_error("CURVE key file '" + path + "': " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error("CURVE key file '" + path + "' is not a regular file");
  if ((st.st_mode & 077U) != 0)
    throw std::runtime_error("CURVE key file '" + path + "' has mode " + mode_text(st.st_mode) +
                             ": it must be readable by its owner only (chmod 600)");
  const std::string text = read_file(path);
  KeyPair p{key_value(text, "public-key"), key_value(text, "secret-key")};
  if (!valid_key(p.secret_z85))
    throw std::runtime_error("CURVE key file '" + path + "': no valid secret-key (40 Z85 chars)");
  std::array<char, kKeyChars + 1> derived{};
  if (zmq_curve_public(derived.data(), p.secret_z85.c_str()) != 0)
    throw std::runtime_error("CURVE key file '" + path + "': cannot derive the public key");
  if (p.public_z85.empty())
    p.public_z85 = derived.data();
  if (p.public_z85 != derived.data())
    throw std::runtime_error("CURVE key file '" + path +
                             "': public-key does not belong to the secret-key");
  return p;
}

std::string load_public_key_file(const std::string& path) {
  std::string k = key_value(read_file(path), "public-key");
  if (!valid_key(k))
    throw std::runtime_error("CURVE key file '" + path + "': no valid public-key (40 Z85 chars)");
  return k;
}

std::map<std::string, std::string> load_allowed_keys(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::runtime_error("allowed-keys file '" + path + "': cannot open");
  std::map<std::string, std::string> keys;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    // '#' is a Z85 character: only a line starting with it is a comment.
    std::istringstream ls(line);
    std::string key;
    std::string name;
    if (!(ls >> key) || key[0] == '#')
      continue;
    ls >> name;
    if (!name.empty() && name[0] == '#')
      name.clear();
    if (!valid_key(key))
      throw std::runtime_error(path + ":" + std::to_string(n) + ": '" + key +
                               "' is not a 40-character Z85 public key");
    keys[key] = name.empty() ? key.substr(0, 8) : name;
  }
  return keys;
}

bool is_loopback_endpoint(const std::string& endpoint) {
  if (endpoint.rfind("inproc://", 0) == 0 || endpoint.rfind("ipc://", 0) == 0)
    return true;
  static const std::regex re(R"(^tcp://(127\.\d+\.\d+\.\d+|localhost|\[::1\]):(\d+|\*)$)");
  return std::regex_match(endpoint, re);
}

std::string secure_server(zmq::socket_t& s, const std::string& endpoint, const Security& sec) {
  check_plain(endpoint, sec);
  if (sec.own) {
    if (sec.own->secret_z85.empty())
      throw std::runtime_error(endpoint + ": a CURVE server needs its secret key");
    s.set(zmq::sockopt::curve_server, true);
    s.set(zmq::sockopt::curve_secretkey, sec.own->secret_z85);
    s.set(zmq::sockopt::zap_domain, sec.zap_domain);
  }
  return describe(endpoint, sec, true);
}

std::string secure_client(zmq::socket_t& s, const std::string& endpoint, const Security& sec) {
  check_plain(endpoint, sec);
  if (sec.own) {
    if (!valid_key(sec.server_public_z85))
      throw std::runtime_error(endpoint + ": a CURVE client needs the server's public key");
    s.set(zmq::sockopt::curve_serverkey, sec.server_public_z85);
    s.set(zmq::sockopt::curve_publickey, sec.own->public_z85);
    s.set(zmq::sockopt::curve_secretkey, sec.own->secret_z85);
  }
  return describe(endpoint, sec, false);
}

std::unique_ptr<Publisher> make_publisher(zmq::context_t& ctx, const std::string& endpoint,
                                          const Security& sec, int send_hwm, std::string* log) {
  const std::string tmp = placeholder_endpoint();
  auto p = std::make_unique<Publisher>(ctx, tmp, Mode::kBind, send_hwm);
  p->socket().unbind(tmp);
  const std::string line = secure_server(p->socket(), endpoint, sec);
  p->socket().bind(endpoint);
  if (log != nullptr)
    *log = line;
  return p;
}

std::unique_ptr<CommandServer> make_command_server(zmq::context_t& ctx, const std::string& endpoint,
                                                   const Security& sec, std::string* log,
                                                   const std::string& responder) {
  const std::string tmp = placeholder_endpoint();
  auto s = std::make_unique<CommandServer>(ctx, tmp, responder);
  s->socket().unbind(tmp);
  const std::string line = secure_server(s->socket(), endpoint, sec);
  s->socket().bind(endpoint);
  if (log != nullptr)
    *log = line;
  return s;
}

std::unique_ptr<CommandClient> make_command_client(zmq::context_t& ctx, const std::string& endpoint,
                                                   std::string issuer, const Security& sec,
                                                   bool immediate, std::string* log) {
  const std::string tmp = placeholder_endpoint();
  auto c = std::make_unique<CommandClient>(ctx, tmp, std::move(issuer), immediate);
  c->socket().disconnect(tmp);
  const std::string line = secure_client(c->socket(), endpoint, sec);
  c->socket().connect(endpoint);
  if (log != nullptr)
    *log = line;
  return c;
}

void connect_subscriber(Subscriber& sub, const std::string& endpoint, const Security& sec,
                        std::string* log) {
  const std::string line = secure_client(sub.socket(), endpoint, sec);
  sub.connect(endpoint);
  if (log != nullptr)
    *log = line;
}

std::string peer_user_id(zmq::message_t& m) {
  const char* v = zmq_msg_gets(m.handle(), "User-Id");
  return v != nullptr ? std::string(v) : std::string();
}

namespace {
// "mtime size" of a file, "" if it cannot be read: what tells a changed file.
std::string file_stamp(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return "";
  return std::to_string(st.st_mtim.tv_sec) + "." + std::to_string(st.st_mtim.tv_nsec) + " " +
         std::to_string(st.st_size);
}
}  // namespace

ZapAuthenticator::ZapAuthenticator(zmq::context_t& ctx, std::map<std::string, std::string> allowed,
                                   Log log, bool allow_null, std::string reload_path)
    : socket_(ctx, zmq::socket_type::rep),
      allowed_(std::move(allowed)),
      reload_path_(std::move(reload_path)),
      log_(std::move(log)),
      allow_null_(allow_null) {
  if (!reload_path_.empty())
    file_stamp_ = file_stamp(reload_path_);
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");
  thread_ = std::thread([this] { run(); });
}

ZapAuthenticator::~ZapAuthenticator() {
  stop_ = true;
  if (thread_.joinable())
    thread_.join();
}

bool ZapAuthenticator::allows_user(const std::string& name) const {
  std::lock_guard<std::mutex> l(mu_);
  for (const auto& [key, user] : allowed_) {
    if (user == name)
      return true;
  }
  return false;
}

void ZapAuthenticator::reload_if_changed() {
  if (reload_path_.empty() || monotonic_s() < next_check_s_)
    return;
  next_check_s_ = monotonic_s() + kReloadPeriodS;
  const std::string stamp = file_stamp(reload_path_);
  if (stamp == file_stamp_)
    return;
  file_stamp_ = stamp;
  std::map<std::string, std::string> fresh;
  try {
    fresh = load_allowed_keys(reload_path_);
  } catch (const std::exception& e) {
    if (log_) {
      std::lock_guard<std::mutex> l(mu_);
      log_("allowed-keys file changed but does not load (" + std::string(e.what()) +
           "): keeping the " + std::to_string(allowed_.size()) + " key(s) in use");
    }
    return;
  }
  std::size_t added = 0, removed = 0;
  {
    std::lock_guard<std::mutex> l(mu_);
    for (const auto& [key, name] : fresh)
      added += allowed_.count(key) == 0 ? 1 : 0;
    for (const auto& [key, name] : allowed_)
      removed += fresh.count(key) == 0 ? 1 : 0;
    allowed_ = std::move(fresh);
  }
  ++reloads_;
  if (log_) {
    log_("allowed keys reloaded from " + reload_path_ + ": " + std::to_string(added) + " added, " +
         std::to_string(removed) + " revoked");
  }
}

void ZapAuthenticator::run() {
  std::vector<zmq::message_t> f;
  while (!stop_) {
    reload_if_changed();
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(50));
    if ((item.revents & ZMQ_POLLIN) == 0)
      continue;
    f.clear();
    bool more = true;
    while (more) {
      zmq::message_t m;
      (void)socket_.recv(m, zmq::recv_flags::none);
      more = m.more();
      f.push_back(std::move(m));
    }
    auto text = [&](std::size_t i) {
      return i < f.size() ? std::string(static_cast<const char*>(f[i].data()), f[i].size())
                          : std::string();
    };
    // [version][request id][domain][address][identity][mechanism][credentials...]
    const std::string mechanism = text(5);
    const std::string address = text(3);
    std::string code = "400";
    std::string status = "client key not allowed";
    std::string user;
    if (text(0) != "1.0" || f.size() < 6) {
      status = "bad ZAP request";
    } else if (mechanism == "CURVE" && f.size() >= 7 && f[6].size() == 32) {
      std::array<char, kKeyChars + 1> z85{};
      zmq_z85_encode(z85.data(), static_cast<const std::uint8_t*>(f[6].data()), 32);
      bool known = false;
      {
        std::lock_guard<std::mutex> l(mu_);
        auto it = allowed_.find(z85.data());
        if (it != allowed_.end()) {
          known = true;
          user = it->second;
        }
      }
      if (known) {
        code = "200";
        status = "OK";
      } else if (log_) {
        log_("refused CURVE client " + std::string(z85.data()) + " from " + address +
             ": key not in the allowed-keys file");
      }
    } else if (mechanism == "NULL" && allow_null_) {
      code = "200";
      status = "OK";
    } else if (log_) {
      log_("refused " + mechanism + " client from " + address);
    }
    (code == "200" ? accepted_ : refused_)++;
    const std::array<std::string, 6> reply{"1.0", text(1), code, status, user, ""};
    for (std::size_t i = 0; i < reply.size(); ++i) {
      socket_.send(zmq::buffer(reply[i]),
                   i + 1 < reply.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    }
  }
}

ServerSecurity server_security(zmq::context_t& ctx, const std::string& secret_key_file,
                               const std::string& allowed_keys_file, const std::string& node) {
  ServerSecurity out;
  if (secret_key_file.empty())
    return out;
  if (allowed_keys_file.empty())
    throw config::ConfigError("curve_allowed_keys_file: required with curve_secret_key_file");
  out.security.own = load_secret_key_file(secret_key_file);
  auto allowed = load_allowed_keys(allowed_keys_file);
  std::cerr << node << ": CURVE on, " << allowed.size() << " allowed client key(s) from "
            << allowed_keys_file << std::endl;
  out.zap = std::make_unique<ZapAuthenticator>(
      ctx, std::move(allowed),
      [node](const std::string& line) { std::cerr << node << ": " << line << std::endl; },
      /*allow_null=*/false, allowed_keys_file);
  return out;
}

}  // namespace triton::msg::curve
