#include "triton/acoustic/usbl.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <vector>

namespace triton::acoustic {
namespace {

constexpr std::size_t kFields = 17;

bool to_double(const std::string& s, double* out) {
  if (s.empty() || s.size() > 32)
    return false;
  const char* begin = s.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end != begin + s.size() || errno != 0 || !std::isfinite(v))
    return false;
  *out = v;
  return true;
}

}  // namespace

const char* to_string(UsblLineError e) {
  switch (e) {
    case UsblLineError::kNone:
      return "ok";
    case UsblLineError::kNotUsbllong:
      return "not a USBLLONG line";
    case UsblLineError::kFieldCount:
      return "wrong number of fields (need 17)";
    case UsblLineError::kBadNumber:
      return "a field is not a finite number";
    case UsblLineError::kBadAddress:
      return "remote address not an integer 0..254";
    case UsblLineError::kUnknownAddress:
      return "remote address is neither vehicle nor panel";
    case UsblLineError::kBadTime:
      return "measurement time in the future or too old";
    case UsblLineError::kClockOffset:
      return "current time too far from the gateway's clock";
    case UsblLineError::kOutOfRange:
      return "value outside its physical range";
  }
  return "?";
}

UsblParser::UsblParser(const config::UsblParserConfig& cfg) : cfg_(cfg) {
  if (cfg_.vehicle_address() == cfg_.panel_address())
    throw std::invalid_argument("UsblParserConfig: vehicle_address and panel_address are both " +
                                std::to_string(cfg_.vehicle_address()));
  if (!(cfg_.min_sigma_m() > 0))
    throw std::invalid_argument("UsblParserConfig.min_sigma_m must be > 0, got " +
                                std::to_string(cfg_.min_sigma_m()));
}

UsblLineError UsblParser::parse(const std::string& raw, hw::UsblFix* fix, double clock_s) {
  auto reject = [this](UsblLineError e) {
    ++counts_.rejected;
    switch (e) {
      case UsblLineError::kNotUsbllong:
        ++counts_.not_usbllong;
        break;
      case UsblLineError::kFieldCount:
        ++counts_.field_count;
        break;
      case UsblLineError::kBadNumber:
        ++counts_.bad_number;
        break;
      case UsblLineError::kBadAddress:
        ++counts_.bad_address;
        break;
      case UsblLineError::kUnknownAddress:
        ++counts_.unknown_address;
        break;
      case UsblLineError::kBadTime:
        ++counts_.bad_time;
        break;
      case UsblLineError::kClockOffset:
        ++counts_.clock_offset;
        break;
      case UsblLineError::kOutOfRange:
        ++counts_.out_of_range;
        break;
      case UsblLineError::kNone:
        break;
    }
    return e;
  };
  std::string line = raw;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r'))
    line.pop_back();
  if (line.size() > 512 || line.rfind("USBLLONG,", 0) != 0)
    return reject(UsblLineError::kNotUsbllong);
  std::vector<std::string> f;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    f.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos || f.size() > kFields)
      break;
    start = comma + 1;
  }
  if (f.size() != kFields)
    return reject(UsblLineError::kFieldCount);
  double v[kFields] = {};
  for (std::size_t i = 1; i < kFields; ++i)
    if (!to_double(f[i], &v[i]))
      return reject(UsblLineError::kBadNumber);
  const double current_s = v[1];
  const double measured_s = v[2];
  const double address = v[3];
  if (address < 0 || address > 254 || address != std::floor(address) ||
      f[3].find_first_not_of("0123456789") != std::string::npos)
    return reject(UsblLineError::kBadAddress);
  const auto addr = static_cast<std::uint32_t>(address);
  hw::TransponderRole role = hw::TRANSPONDER_UNSPECIFIED;
  if (addr == cfg_.vehicle_address())
    role = hw::TRANSPONDER_VEHICLE;
  if (addr == cfg_.panel_address())
    role = hw::TRANSPONDER_PANEL;
  if (role == hw::TRANSPONDER_UNSPECIFIED)
    return reject(UsblLineError::kUnknownAddress);
  if (current_s < 0 || measured_s < 0 || measured_s > current_s + cfg_.max_future_s() ||
      current_s - measured_s > cfg_.max_age_s())
    return reject(UsblLineError::kBadTime);
  if (cfg_.max_clock_offset_s() > 0 && std::isfinite(clock_s) &&
      std::abs(current_s - clock_s) > cfg_.max_clock_offset_s())
    return reject(UsblLineError::kClockOffset);
  constexpr double kMaxRange = 20000;  // m, beyond any acoustic USBL
  for (int i = 4; i <= 9; ++i)
    if (std::abs(v[i]) > kMaxRange)
      return reject(UsblLineError::kOutOfRange);
  for (int i = 10; i <= 12; ++i)
    if (std::abs(v[i]) > 2 * M_PI)
      return reject(UsblLineError::kOutOfRange);
  const double prop_s = v[13];
  const double accuracy_m = v[16];
  if (prop_s < 0 || prop_s > 60 || accuracy_m < 0 || accuracy_m > 1000 || v[15] < 0)
    return reject(UsblLineError::kOutOfRange);
  const double e = v[7];
  const double n = v[8];
  const double u = v[9];
  hw::UsblFix out;
  out.mutable_header()->set_stamp_s(measured_s);
  out.mutable_header()->set_source("usbl");
  out.mutable_header()->set_frame_id("W");
  out.set_transponder_id(addr);
  out.set_role(role);
  out.mutable_p_w_m()->set_x(cfg_.head_n_m() + n);
  out.mutable_p_w_m()->set_y(cfg_.head_e_m() + e);
  out.mutable_p_w_m()->set_z(cfg_.head_d_m() - u);
  out.set_sigma_m(std::max(cfg_.min_sigma_m(), accuracy_m));
  *fix = std::move(out);
  ++counts_.accepted;
  return UsblLineError::kNone;
}

std::string format_usbllong(const hw::UsblFix& fix, double current_time_s,
                            const config::UsblParserConfig& head, double sound_speed_mps,
                            double rssi_db, int integrity) {
  const double n = fix.p_w_m().x() - head.head_n_m();
  const double e = fix.p_w_m().y() - head.head_e_m();
  const double u = -(fix.p_w_m().z() - head.head_d_m());
  const double range = std::sqrt(n * n + e * e + u * u);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "USBLLONG,%.3f,%.3f,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,0.00,0.00,0.00,%.6f,%.0f,%d,"
                "%.3f",
                current_time_s, fix.header().stamp_s(), fix.transponder_id(), e, n, u, e, n, u,
                range / sound_speed_mps, rssi_db, integrity, fix.sigma_m());
  return buf;
}

}  // namespace triton::acoustic
