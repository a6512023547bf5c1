#include "triton/gateway/acoustic_link.hpp"

#include <cstdint>
#include <stdexcept>

#include "triton/gateway/command_relay.hpp"
#include "triton/state_file.hpp"

namespace triton::gateway {

SurfaceAcousticLink::SurfaceAcousticLink(const config::AcousticConfig& cfg,
                                         const acoustic::Bytes& surface_key,
                                         const acoustic::Bytes& vehicle_key, AcousticState state)
    : cfg_(cfg),
      issuers_{kAcousticIssuer},
      sealer_(surface_key, cfg.emulator().surface_address(), cfg.emulator().vehicle_address(),
              state.counter_reserved, cfg.auth().counter_reserve_s()),
      opener_(cfg.auth(), vehicle_key, cfg.emulator().vehicle_address(),
              cfg.emulator().surface_address()),
      queue_(cfg.link()),
      retry_(cfg.link()),
      next_sequence_(state.next_sequence) {}

AcousticState SurfaceAcousticLink::state() const {
  return {sealer_.reserved(), next_sequence_};
}

SurfaceAcousticLink::Ack SurfaceAcousticLink::to_client(Pending& p, cmd::Ack a) {
  Ack r;
  r.client = p.client;
  r.ack = std::move(a);
  r.ack.set_command_id(p.original.command_id());
  r.ack.set_sequence(p.original.sequence());
  r.ack.set_issuer(p.original.issuer());
  p.last_ack = r.ack;
  return r;
}

bool SurfaceAcousticLink::submit(const std::string& client, const cmd::Command& c,
                                 acoustic::LinkClock t, std::string* why,
                                 std::optional<Ack>* repeat) {
  if (auto known = by_id_.find({c.issuer(), c.command_id()}); known != by_id_.end()) {
    Pending& p = pending_.at(known->second);
    ++resends_;
    p.client = client;
    if (p.final && p.last_ack && repeat != nullptr) {
      Ack r{client, *p.last_ack};
      r.ack.set_duplicate(true);
      *repeat = std::move(r);
    }
    return true;
  }
  const std::uint32_t seq = next_sequence_ % 4096;
  if (pending_.count(seq) != 0 && !pending_.at(seq).final) {
    *why = "acoustic link: 4096 commands in flight";
    return false;
  }
  Pending p;
  p.client = client;
  p.original = c;
  p.wire = c;
  p.wire.set_issuer(kAcousticIssuer);
  p.wire.set_sequence(seq);
  p.wire.set_issued_s(t.wall_s);  // the vehicle checks its age against its wall clock
  p.first_s = t.pace_s;
  p.forget_s = t.pace_s + 2 * cfg_.link().command_ttl_s();
  // Check it can be encoded before taking it (e.g. a parameter out of range).
  acoustic::Bytes probe;
  const auto st = acoustic::encode_command(p.wire, issuers_, &probe);
  if (st != acoustic::CodecStatus::kOk) {
    *why = std::string("cannot be sent over the acoustic link: ") + acoustic::to_string(st);
    return false;
  }
  ++next_sequence_;
  retry_.submit(seq, t.pace_s);
  if (auto old = pending_.find(seq); old != pending_.end())  // a finished one, 4096 back
    by_id_.erase({old->second.original.issuer(), old->second.original.command_id()});
  by_id_[{c.issuer(), c.command_id()}] = seq;
  pending_[seq] = std::move(p);
  return true;
}

bool SurfaceAcousticLink::submit_usbl(const hw::UsblFix& f, double pace_s) {
  acoustic::Bytes out;
  if (acoustic::encode_usbl_fix(f, &out) != acoustic::CodecStatus::kOk)
    return false;
  return queue_.push(acoustic::Priority::kUsbl, std::move(out), pace_s);
}

acoustic::VerifyResult SurfaceAcousticLink::on_frame(const acoustic::Bytes& sealed,
                                                     std::uint32_t source, acoustic::LinkClock t,
                                                     Output* out, double vehicle_time_s) {
  acoustic::Bytes frame;
  const auto opened = opener_.open(sealed, source, t.wall_s, &frame);
  if (opened != acoustic::VerifyResult::kAccepted)
    return opened;
  on_body(frame, t, out, vehicle_time_s);
  return opened;
}

void SurfaceAcousticLink::on_body(const acoustic::Bytes& frame, acoustic::LinkClock t, Output* out,
                                  double vehicle_time_s) {
  switch (static_cast<acoustic::FrameType>(acoustic::frame_type(frame))) {
    case acoustic::FrameType::kStatus: {
      acoustic::VehicleStatus s;
      if (acoustic::decode_status(frame, vehicle_time_s, &s) != acoustic::CodecStatus::kOk) {
        ++bad_frames_;
        return;
      }
      last_heard_ = t;
      heard_ = true;
      out->status.push_back(std::move(s));
      return;
    }
    case acoustic::FrameType::kAck: {
      cmd::Ack a;
      if (acoustic::decode_ack(frame, issuers_, vehicle_time_s, &a) != acoustic::CodecStatus::kOk) {
        ++bad_frames_;
        return;
      }
      last_heard_ = t;
      heard_ = true;
      auto it = pending_.find(a.sequence() % 4096);
      if (it == pending_.end())
        return;  // an ack of a command this gateway no longer knows
      Pending& p = it->second;
      if (auto rt = retry_.on_ack(it->first, t.pace_s)) {
        last_round_trip_s_ = *rt;
        ++delivered_;
      } else if (p.final && a.result() == p.last_result) {
        return;  // another copy (a resend's answer, a modem-level duplicate): already passed on
      }
      p.final = true;
      p.last_result = a.result();
      a.set_round_trip_s(t.pace_s - p.first_s);
      // The client sent it once: the resends were the gateway's, not the client's.
      a.set_duplicate(false);
      out->acks.push_back(to_client(p, std::move(a)));
      return;
    }
    default:
      ++bad_frames_;
      return;
  }
}

std::optional<acoustic::Bytes> SurfaceAcousticLink::next_frame(acoustic::LinkClock t, Output* out) {
  const auto due = retry_.update(t.pace_s);
  for (const auto seq : due.failed) {
    auto it = pending_.find(seq);
    if (it == pending_.end())
      continue;
    ++failed_;
    it->second.final = true;
    cmd::Ack a;
    // The frame may have arrived and only its ack been lost: not known to have failed.
    a.set_result(cmd::RESULT_UNKNOWN);
    a.set_reason("no acoustic ack within the command TTL: it may or may not have run");
    a.mutable_header()->set_stamp_s(t.wall_s);
    a.mutable_header()->set_source(kGatewaySource);
    out->acks.push_back(to_client(it->second, std::move(a)));
  }
  for (const auto seq : due.send) {
    auto it = pending_.find(seq);
    if (it == pending_.end())
      continue;
    acoustic::Bytes frame;
    if (acoustic::encode_command(it->second.wire, issuers_, &frame) != acoustic::CodecStatus::kOk)
      continue;
    const bool abort = it->second.wire.action_case() == cmd::Command::kAbort;
    // One retry interval in the queue at most: the next resend replaces it.
    queue_.push(abort ? acoustic::Priority::kAbort : acoustic::Priority::kCommand, std::move(frame),
                t.pace_s, cfg_.link().retry_interval_s());
  }
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->second.final && t.pace_s > it->second.forget_s) {
      by_id_.erase({it->second.original.issuer(), it->second.original.command_id()});
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
  // Sealed as it leaves: counters then grow in the order the vehicle hears them.
  auto f = queue_.pop(t.pace_s);
  if (!f)
    return std::nullopt;
  return sealer_.seal(f->bytes, t.wall_s);
}

std::optional<AcousticState> load_acoustic_state(const std::string& path) {
  const auto n = read_state_numbers(path, 2);
  if (!n)
    return std::nullopt;
  if ((*n)[0] > acoustic::kCounterMax)
    throw std::runtime_error(path + ": acoustic counter reservation " + std::to_string((*n)[0]) +
                             " does not fit 48 bits");
  if ((*n)[1] > UINT32_MAX)
    throw std::runtime_error(path + ": acoustic sequence " + std::to_string((*n)[1]) +
                             " does not fit 32 bits");
  return AcousticState{(*n)[0], static_cast<std::uint32_t>((*n)[1])};
}

bool save_acoustic_state(const std::string& path, const AcousticState& s, std::string* why) {
  return write_state_numbers(path, {s.counter_reserved, s.next_sequence}, why);
}

}  // namespace triton::gateway
