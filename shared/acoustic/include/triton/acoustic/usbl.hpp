// Evologics USBL output lines (USBLLONG) to hw::UsblFix and back. Pure: text in, fix out.
//   USBLLONG,<current time>,<measurement time>,<remote address>,<X>,<Y>,<Z>,<E>,<N>,<U>,
//            <roll>,<pitch>,<yaw>,<propagation time>,<rssi>,<integrity>,<accuracy>
// Subset used: measurement time (-> header.stamp_s), remote address (-> transponder_id and
// role), E/N/U (position relative to the USBL head in the geographic frame, m -> W = NED),
// accuracy (m, -> sigma_m, floored at min_sigma_m). The other fields are range-checked only.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "triton/config/acoustic.pb.h"
#include "triton/hw.pb.h"

namespace triton::acoustic {

enum class UsblLineError {
  kNone,
  kNotUsbllong,     // line does not start with "USBLLONG,"
  kFieldCount,      // not 17 comma-separated fields
  kBadNumber,       // a field is not a finite number
  kBadAddress,      // remote address not an integer in 0..254
  kUnknownAddress,  // neither the vehicle's nor the panel's transponder
  kBadTime,         // measurement after current time (+max_future_s) or older than max_age_s
  kClockOffset,     // current time farther than max_clock_offset_s from the receiver's clock
  kOutOfRange       // a value outside its physical range (position, accuracy, angles)
};
const char* to_string(UsblLineError e);

struct UsblParserCounts {
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;  // all reasons; per reason below
  std::uint64_t not_usbllong = 0;
  std::uint64_t field_count = 0;
  std::uint64_t bad_number = 0;
  std::uint64_t bad_address = 0;
  std::uint64_t unknown_address = 0;
  std::uint64_t bad_time = 0;
  std::uint64_t clock_offset = 0;
  std::uint64_t out_of_range = 0;
};

class UsblParser {
 public:
  explicit UsblParser(const config::UsblParserConfig& cfg);
  // Parses one line (a trailing "\r\n" is ignored). kNone and `fix` filled, or the reason.
  // `clock_s`: the receiver's clock on the head's time base; with max_clock_offset_s > 0 a
  // line whose current time is farther from it is refused (a head, or someone on its cable,
  // stamping days ahead). NaN: not checked.
  UsblLineError parse(const std::string& line, hw::UsblFix* fix, double clock_s);
  UsblLineError parse(const std::string& line, hw::UsblFix* fix) {
    return parse(line, fix, std::numeric_limits<double>::quiet_NaN());
  }
  const UsblParserCounts& counts() const { return counts_; }

 private:
  config::UsblParserConfig cfg_;
  UsblParserCounts counts_;
};

// Formats a fix as a USBLLONG line (no line terminator), as the USBL head would emit it:
// position relative to the head at (head_n, head_e, head_d) in W. X/Y/Z (device frame) are
// written equal to E/N/U (head aligned with the geographic frame), attitude 0, propagation
// time from the slant range at `sound_speed_mps`, `accuracy_m` = fix.sigma_m.
std::string format_usbllong(const hw::UsblFix& fix, double current_time_s,
                            const config::UsblParserConfig& head, double sound_speed_mps = 1500,
                            double rssi_db = -50, int integrity = 200);

}  // namespace triton::acoustic
