#include "triton/acoustic/modem.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace triton::acoustic {
namespace {

ModemNode other(ModemNode n) {
  return n == ModemNode::kSurface ? ModemNode::kVehicle : ModemNode::kSurface;
}
int idx(ModemNode n) {
  return static_cast<int>(n);
}

}  // namespace

ModemEmulator::ModemEmulator(const config::ModemEmulatorConfig& cfg) : cfg_(cfg), rng_(cfg.seed()) {
  if (!(cfg_.bit_rate_bps() > 0))
    throw std::invalid_argument("ModemEmulatorConfig.bit_rate_bps must be > 0, got " +
                                std::to_string(cfg_.bit_rate_bps()));
  if (!(cfg_.sound_speed_mps() > 0))
    throw std::invalid_argument("ModemEmulatorConfig.sound_speed_mps must be > 0, got " +
                                std::to_string(cfg_.sound_speed_mps()));
  if (cfg_.max_payload_bytes() < 1 || cfg_.max_payload_bytes() > 64)
    throw std::invalid_argument("ModemEmulatorConfig.max_payload_bytes must be 1..64, got " +
                                std::to_string(cfg_.max_payload_bytes()));
  if (cfg_.surface_address() == cfg_.vehicle_address())
    throw std::invalid_argument("ModemEmulatorConfig: surface_address == vehicle_address (" +
                                std::to_string(cfg_.surface_address()) + ")");
}

double ModemEmulator::frame_duration_s(std::size_t payload_bytes) const {
  return (static_cast<double>(cfg_.overhead_bits()) + 8.0 * static_cast<double>(payload_bytes)) /
         cfg_.bit_rate_bps();
}

std::uint32_t ModemEmulator::address(ModemNode node) const {
  return node == ModemNode::kSurface ? cfg_.surface_address() : cfg_.vehicle_address();
}

bool ModemEmulator::busy(ModemNode node) const {
  return out_[idx(node)].active;
}

double ModemEmulator::loss_probability(double range_m, double noise) const {
  const double p = cfg_.base_loss() + cfg_.loss_per_km() * std::max(0.0, range_m) / 1000.0 +
                   cfg_.loss_per_noise() * std::clamp(noise, 0.0, 1.0);
  return std::clamp(p, 0.0, 1.0);
}

SendResult ModemEmulator::send(ModemNode node, const Bytes& payload, bool want_ack, double now_s) {
  if (payload.empty())
    return SendResult::kEmpty;
  if (payload.size() > cfg_.max_payload_bytes())
    return SendResult::kTooLong;
  Outbox& o = out_[idx(node)];
  if (o.active)
    return SendResult::kBusy;
  o = Outbox{};
  o.active = true;
  o.payload = payload;
  o.want_ack = want_ack;
  o.ready_s = std::max(now_s, now_s_);
  return SendResult::kOk;
}

void ModemEmulator::start(ModemNode from, bool ack, double t, double range_m, double noise) {
  InFlight f;
  f.ack = ack;
  f.from = from;
  f.start_s = t;
  f.prop_s = std::max(0.0, range_m) / cfg_.sound_speed_mps();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  f.lost = u(rng_) < loss_probability(range_m, noise);
  if (ack) {
    f.end_s = t + cfg_.ack_duration_s() + f.prop_s;
    ack_ready_[idx(from)].reset();
    ++counts_.acks_sent;
    counts_.acks_lost += f.lost;
  } else {
    Outbox& o = out_[idx(from)];
    f.payload = o.payload;
    f.end_s = t + frame_duration_s(o.payload.size()) + f.prop_s;
    ++o.attempts;
    if (o.want_ack)
      o.ack_deadline_s = f.end_s + cfg_.ack_duration_s() + f.prop_s + cfg_.ack_guard_s();
    ++counts_.frames_sent;
    counts_.frames_lost += f.lost;
  }
  counts_.busy_s += f.end_s - f.start_s;
  flight_ = std::move(f);
}

std::vector<ModemEvent> ModemEmulator::update(double now_s, double range_m, double noise) {
  std::vector<ModemEvent> events;
  for (int guard = 0; guard < 100000; ++guard) {
    // Candidate events: 0 = frame end, 1 = ack deadline (per node), 2 = start (ack first).
    double best_t = now_s;
    int kind = -1;
    int node = 0;
    if (flight_ && flight_->end_s <= best_t) {
      best_t = flight_->end_s;
      kind = 0;
    }
    for (int n = 0; n < 2; ++n) {
      const auto& d = out_[n].ack_deadline_s;
      if (d && (*d < best_t || (kind < 0 && *d <= best_t))) {
        best_t = *d;
        kind = 1;
        node = n;
      }
    }
    if (!flight_) {
      for (int pass = 0; pass < 2; ++pass) {  // owed acks before new data
        for (int n = 0; n < 2; ++n) {
          std::optional<double> ready;
          if (pass == 0)
            ready = ack_ready_[n];
          if (pass == 1 && out_[n].active && !out_[n].ack_deadline_s)
            ready = out_[n].ready_s;
          if (!ready)
            continue;
          const double t = std::max(*ready, now_s_);
          if (t < best_t || (kind < 0 && t <= best_t)) {
            best_t = t;
            kind = 2 + pass;
            node = n;
          }
        }
      }
    }
    if (kind < 0)
      break;
    now_s_ = std::max(now_s_, best_t);
    const double t = now_s_;
    if (kind == 0) {
      InFlight f = std::move(*flight_);
      flight_.reset();
      const ModemNode to = other(f.from);
      if (f.ack) {
        Outbox& o = out_[idx(to)];
        if (!f.lost && o.active && o.ack_deadline_s) {
          events.push_back({ModemEvent::Kind::kDelivered, to, address(f.from), {}, t, f.prop_s});
          ++counts_.delivered;
          o = Outbox{};
        }
      } else {
        Outbox& o = out_[idx(f.from)];
        if (!f.lost) {
          events.push_back(
              {ModemEvent::Kind::kReceived, to, address(f.from), f.payload, t, f.prop_s});
          ++counts_.received;
          counts_.payload_bytes_received += f.payload.size();
          if (o.want_ack)
            ack_ready_[idx(to)] = t;
        }
        if (!o.want_ack)
          o = Outbox{};
      }
    } else if (kind == 1) {
      Outbox& o = out_[node];
      o.ack_deadline_s.reset();
      if (o.attempts <= cfg_.modem_retries()) {
        o.ready_s = t;
      } else {
        events.push_back({ModemEvent::Kind::kFailed,
                          static_cast<ModemNode>(node),
                          address(other(static_cast<ModemNode>(node))),
                          {},
                          t,
                          0.0});
        ++counts_.failed;
        o = Outbox{};
      }
    } else {
      start(static_cast<ModemNode>(node), kind == 2, t, range_m, noise);
    }
  }
  now_s_ = std::max(now_s_, now_s);
  return events;
}

// ---------------------------------------------------------------- AT codec
namespace {

// Reads an unsigned decimal up to the next comma; advances `pos` past the comma.
bool read_uint(const std::string& s, std::size_t* pos, std::uint32_t max, std::uint32_t* out) {
  const std::size_t comma = s.find(',', *pos);
  if (comma == std::string::npos || comma == *pos || comma - *pos > 9)
    return false;
  std::uint64_t v = 0;
  for (std::size_t i = *pos; i < comma; ++i) {
    if (s[i] < '0' || s[i] > '9')
      return false;
    v = v * 10 + static_cast<std::uint64_t>(s[i] - '0');
  }
  if (v > max)
    return false;
  *out = static_cast<std::uint32_t>(v);
  *pos = comma + 1;
  return true;
}

bool read_token(const std::string& s, std::size_t* pos, std::string* out) {
  const std::size_t comma = s.find(',', *pos);
  if (comma == std::string::npos || comma - *pos > 16)
    return false;
  *out = s.substr(*pos, comma - *pos);
  *pos = comma + 1;
  return true;
}

bool read_int(const std::string& s, std::size_t* pos, int* out) {
  std::string t;
  if (!read_token(s, pos, &t) || t.empty())
    return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(t.c_str(), &end, 10);
  if (end != t.c_str() + t.size() || errno != 0 || v < -100000 || v > 100000)
    return false;
  *out = static_cast<int>(v);
  return true;
}

bool read_flag(const std::string& s, std::size_t* pos, bool* ack) {
  std::string t;
  if (!read_token(s, pos, &t))
    return false;
  if (t == "ack")
    *ack = true;
  else if (t == "noack")
    *ack = false;
  else
    return false;
  return true;
}

std::string flag(bool ack) {
  return ack ? "ack" : "noack";
}

std::optional<std::uint32_t> parse_addr_line(const std::string& line, const std::string& prefix) {
  if (line.rfind(prefix, 0) != 0)
    return std::nullopt;
  const std::string s = line.substr(prefix.size()) + ",";
  std::size_t pos = 0;
  std::uint32_t a = 0;
  if (!read_uint(s, &pos, 254, &a) || pos != s.size())
    return std::nullopt;
  return a;
}

}  // namespace

std::string format_sendim(const SendIm& m) {
  std::string s = "AT*SENDIM," + std::to_string(m.data.size()) + "," + std::to_string(m.dest) +
                  "," + flag(m.ack) + ",";
  s.append(m.data.begin(), m.data.end());
  return s;
}

std::optional<SendIm> parse_sendim(const std::string& line) {
  static const std::string kPrefix = "AT*SENDIM,";
  if (line.rfind(kPrefix, 0) != 0)
    return std::nullopt;
  std::size_t pos = kPrefix.size();
  SendIm m;
  std::uint32_t len = 0;
  if (!read_uint(line, &pos, 64, &len) || len == 0)
    return std::nullopt;
  if (!read_uint(line, &pos, 255, &m.dest) || !read_flag(line, &pos, &m.ack))
    return std::nullopt;
  if (line.size() - pos != len)
    return std::nullopt;
  m.data.assign(line.begin() + static_cast<std::ptrdiff_t>(pos), line.end());
  return m;
}

std::string format_recvim(const RecvIm& m) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "RECVIM,%zu,%u,%u,%s,%u,%d,%d,%.4f,", m.data.size(), m.src, m.dest,
                m.ack ? "ack" : "noack", m.duration_us, m.rssi_db, m.integrity, m.velocity_mps);
  std::string s = buf;
  s.append(m.data.begin(), m.data.end());
  return s;
}

std::optional<RecvIm> parse_recvim(const std::string& line) {
  static const std::string kPrefix = "RECVIM,";
  if (line.rfind(kPrefix, 0) != 0)
    return std::nullopt;
  std::size_t pos = kPrefix.size();
  RecvIm m;
  std::uint32_t len = 0;
  std::string vel;
  if (!read_uint(line, &pos, 64, &len) || len == 0 || !read_uint(line, &pos, 254, &m.src) ||
      !read_uint(line, &pos, 255, &m.dest) || !read_flag(line, &pos, &m.ack) ||
      !read_uint(line, &pos, 100000000, &m.duration_us) || !read_int(line, &pos, &m.rssi_db) ||
      !read_int(line, &pos, &m.integrity) || !read_token(line, &pos, &vel) || vel.empty())
    return std::nullopt;
  char* end = nullptr;
  errno = 0;
  m.velocity_mps = std::strtod(vel.c_str(), &end);
  if (end != vel.c_str() + vel.size() || errno != 0 || !std::isfinite(m.velocity_mps))
    return std::nullopt;
  if (line.size() - pos != len)
    return std::nullopt;
  m.data.assign(line.begin() + static_cast<std::ptrdiff_t>(pos), line.end());
  return m;
}

std::string format_deliveredim(std::uint32_t dest) {
  return "DELIVEREDIM," + std::to_string(dest);
}
std::string format_failedim(std::uint32_t dest) {
  return "FAILEDIM," + std::to_string(dest);
}
std::optional<std::uint32_t> parse_deliveredim(const std::string& line) {
  return parse_addr_line(line, "DELIVEREDIM,");
}
std::optional<std::uint32_t> parse_failedim(const std::string& line) {
  return parse_addr_line(line, "FAILEDIM,");
}

}  // namespace triton::acoustic
