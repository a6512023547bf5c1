#include "triton/link/acoustic_endpoint.hpp"

#include <algorithm>
#include <cmath>

namespace triton::link {

AcousticEndpoint::AcousticEndpoint(const config::AcousticConfig& cfg,
                                   const acoustic::Bytes& vehicle_key,
                                   const acoustic::Bytes& surface_key,
                                   acoustic::IssuerTable issuers, EndpointState state)
    : max_age_s_(cfg.auth().max_age_s()),
      issuers_(std::move(issuers)),
      opener_(cfg.auth(), surface_key, cfg.emulator().surface_address(),
              cfg.emulator().vehicle_address(), state.last_accepted),
      sealer_(vehicle_key, cfg.emulator().vehicle_address(), cfg.emulator().surface_address(),
              state.counter_reserved, cfg.auth().counter_reserve_s()),
      dedup_(cfg.link()),
      queue_(cfg.link()) {}

AcousticEndpoint::Received AcousticEndpoint::on_frame(const acoustic::Bytes& sealed,
                                                      std::uint32_t source, double vehicle_s,
                                                      acoustic::LinkClock t) {
  const double wall_s = t.wall_s;
  ++counts_.frames;
  Received r;
  acoustic::Bytes frame;
  r.verify = opener_.open(sealed, source, wall_s, &frame);
  if (r.verify != acoustic::VerifyResult::kAccepted) {
    if (r.verify != acoustic::VerifyResult::kRepeat)  // a modem repeat is not a refusal
      ++counts_.rejected;
    return r;
  }
  switch (static_cast<acoustic::FrameType>(acoustic::frame_type(frame))) {
    case acoustic::FrameType::kCommand: {
      cmd::Command c;
      if (acoustic::decode_command(frame, issuers_, wall_s, &c) != acoustic::CodecStatus::kOk) {
        ++counts_.bad_frames;
        return r;
      }
      // Sealed just now but issued long ago: held back somewhere, not to run now.
      if (std::abs(wall_s - c.issued_s()) > max_age_s_) {
        r.verify = acoustic::VerifyResult::kStale;
        ++counts_.rejected;
        return r;
      }
      if (auto result = dedup_.seen(c.issuer(), c.sequence())) {
        // A resend after a lost ack: answer again, do not execute again.
        dedup_.count_duplicate();
        ++counts_.duplicates;
        r.duplicate = true;
        cmd::Ack a;
        a.set_command_id(c.command_id());
        a.set_sequence(c.sequence());
        a.set_issuer(c.issuer());
        a.set_result(*result);
        a.set_duplicate(true);
        a.mutable_header()->set_stamp_s(vehicle_s);
        acoustic::Bytes out;
        if (acoustic::encode_ack(a, issuers_, &out) == acoustic::CodecStatus::kOk)
          queue_.push(acoustic::Priority::kAck, std::move(out), t.pace_s);
        return r;
      }
      ++counts_.commands;
      r.command = std::move(c);
      return r;
    }
    case acoustic::FrameType::kUsblFix: {
      hw::UsblFix f;
      if (acoustic::decode_usbl_fix(frame, vehicle_s, &f) != acoustic::CodecStatus::kOk) {
        ++counts_.bad_frames;
        return r;
      }
      const std::pair<std::int64_t, std::uint32_t> key{std::llround(f.header().stamp_s() * 1000.0),
                                                       f.transponder_id()};
      if (std::find(recent_fixes_.begin(), recent_fixes_.end(), key) != recent_fixes_.end()) {
        ++counts_.usbl_duplicates;
        return r;
      }
      recent_fixes_.push_back(key);
      if (recent_fixes_.size() > 64)
        recent_fixes_.pop_front();
      f.set_received_s(vehicle_s);
      ++counts_.usbl;
      r.usbl = std::move(f);
      return r;
    }
    default:
      ++counts_.bad_frames;  // status/ack frames are surface-bound; anything else is noise
      return r;
  }
}

bool AcousticEndpoint::ack(const cmd::Ack& a, double pace_s) {
  dedup_.record(a.issuer(), a.sequence(), a.result());
  acoustic::Bytes out;
  if (acoustic::encode_ack(a, issuers_, &out) != acoustic::CodecStatus::kOk)
    return false;
  return queue_.push(acoustic::Priority::kAck, std::move(out), pace_s);
}

bool AcousticEndpoint::status(const acoustic::VehicleStatus& s, double pace_s) {
  acoustic::Bytes out;
  if (acoustic::encode_status(s, &out) != acoustic::CodecStatus::kOk)
    return false;
  ++counts_.status_sent;
  return queue_.push(acoustic::Priority::kStatus, std::move(out), pace_s);
}

std::optional<acoustic::Bytes> AcousticEndpoint::next_frame(acoustic::LinkClock t) {
  auto f = queue_.pop(t.pace_s);
  if (!f)
    return std::nullopt;
  return sealer_.seal(f->bytes, t.wall_s);
}

}  // namespace triton::link
