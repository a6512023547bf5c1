#include "triton/acoustic/codec.hpp"

#include <algorithm>
#include <cmath>

#include "triton/failsafe_action.hpp"

namespace triton::acoustic {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Field tables (docs/acoustic.md mirrors them).
const ModularTime kStamp{0.001, 32};      // status / USBL measurement time, 1 ms, 49.7 d period
const ModularTime kCoarseStamp{0.1, 24};  // command issue / ack time, 0.1 s, 19.4 d period
const Field kPosXYSat{-3276.8, 0.025, 18, OutOfRange::kSaturate};
const Field kPosZSat{-100.0, 0.025, 16, OutOfRange::kSaturate};
const Field kPosXYRej{-3276.8, 0.025, 18, OutOfRange::kReject};
const Field kPosZRej{-100.0, 0.025, 16, OutOfRange::kReject};
const Field kSigmaSat{0.0, 0.05, 8, OutOfRange::kSaturate};
const Field kSigmaRej{0.0, 0.05, 8, OutOfRange::kReject};
const Field kAttempt{0.0, 1.0, 4, OutOfRange::kSaturate};
const Field kTimeInPhase{0.0, 1.0, 12, OutOfRange::kSaturate};
const Field kMissionTime{0.0, 1.0, 16, OutOfRange::kSaturate};
const Field kProgress{0.0, 1.0 / 127.0, 7, OutOfRange::kSaturate};
const Field kPriorSigma{0.0, 0.005, 8, OutOfRange::kReject};
constexpr int kYawBits = 10;
constexpr int kPriorYawBits = 12;

std::uint8_t header_byte(FrameType t) {
  return static_cast<std::uint8_t>((static_cast<unsigned>(t) << 4) | kFormatVersion);
}

CodecStatus check_frame(const Bytes& frame, FrameType type, std::size_t size) {
  if (frame.empty())
    return CodecStatus::kTooShort;
  if ((frame[0] >> 4) != static_cast<unsigned>(type))
    return CodecStatus::kBadType;
  if ((frame[0] & 0x0F) != kFormatVersion)
    return CodecStatus::kBadVersion;
  if (frame.size() < size)
    return CodecStatus::kTooShort;
  if (frame.size() > size)
    return CodecStatus::kTooLong;
  return CodecStatus::kOk;
}

// Angle in [-pi, pi) on `bits` bits (wraps, never out of range). NaN -> false.
bool angle_to_k(double a, int bits, std::uint64_t* k) {
  if (!std::isfinite(a))
    return false;
  const double n = static_cast<double>(std::uint64_t{1} << bits);
  double q = std::round((a + kPi) / (2 * kPi) * n);
  q = std::fmod(q, n);
  if (q < 0)
    q += n;
  *k = static_cast<std::uint64_t>(q);
  return true;
}
double k_to_angle(std::uint64_t k, int bits) {
  return static_cast<double>(k) * 2 * kPi / static_cast<double>(std::uint64_t{1} << bits) - kPi;
}

bool put(BitWriter& w, const Field& f, double x) {
  std::uint64_t k = 0;
  if (!f.quantise(x, &k))
    return false;
  w.write(k, f.bits);
  return true;
}

double position_sigma(const google::protobuf::RepeatedField<double>& cov) {
  if (cov.size() < 36)
    return 1e9;  // unknown: saturates to the field's maximum
  const double v = std::max(cov.Get(0), cov.Get(7));
  return v >= 0 ? std::sqrt(v) : 1e9;
}
void set_position_sigma(double sigma, google::protobuf::RepeatedField<double>* cov) {
  cov->Resize(36, 0.0);
  for (int i = 0; i < 3; ++i)
    cov->Set(i * 7, sigma * sigma);
}

bool pad_is_zero(BitReader& r) {
  const auto left = static_cast<int>(r.bits_left());
  return r.read(left) == 0 && r.ok();
}

int issuer_index(const IssuerTable& t, const std::string& issuer) {
  for (std::size_t i = 0; i < t.size() && i < 16; ++i)
    if (t[i] == issuer)
      return static_cast<int>(i);
  return -1;
}

}  // namespace

const char* to_string(CodecStatus s) {
  switch (s) {
    case CodecStatus::kOk:
      return "ok";
    case CodecStatus::kTooShort:
      return "too short";
    case CodecStatus::kTooLong:
      return "too long";
    case CodecStatus::kBadType:
      return "bad frame type";
    case CodecStatus::kBadVersion:
      return "bad format version";
    case CodecStatus::kBadValue:
      return "bad field value";
    case CodecStatus::kOutOfRange:
      return "value out of range";
    case CodecStatus::kUnknownIssuer:
      return "unknown issuer";
  }
  return "?";
}

std::uint8_t frame_type(const Bytes& frame) {
  return frame.empty() ? 0 : static_cast<std::uint8_t>(frame[0] >> 4);
}

// ---------------------------------------------------------------- status
CodecStatus encode_status(const VehicleStatus& s, Bytes* out) {
  if (!telemetry::Phase_IsValid(s.mission.phase()) || s.mission.phase() > 31)
    return CodecStatus::kOutOfRange;
  const auto failsafe = failsafe_from_string(s.mission.failsafe());
  if (!failsafe || (s.health_bits & (kFailsafeMask | kResumeBlockedBit)) != 0)
    return CodecStatus::kBadValue;  // a failsafe without a code, or flags in the mission's bits
  BitWriter w;
  w.write(header_byte(FrameType::kStatus), 8);
  w.write(kStamp.encode(s.nav.header().stamp_s()), kStamp.bits);
  w.write(s.nav.header().seq() & 0xFFu, 8);
  w.write(static_cast<std::uint64_t>(s.mission.phase()), 5);
  w.write(s.nav.initialised(), 1);
  w.write(s.panel.initialised(), 1);
  w.write(s.mission.step_mode(), 1);
  w.write(s.mission.waiting_for_step(), 1);
  w.write(s.mission.paused(), 1);
  bool ok = put(w, kAttempt, s.mission.phase_attempt()) &&
            put(w, kTimeInPhase, s.mission.time_in_phase_s()) &&
            put(w, kMissionTime, s.mission.mission_time_s());
  std::uint64_t k = 0;
  const auto& pv = s.nav.p_w_b_m();
  ok = ok && put(w, kPosXYSat, pv.x()) && put(w, kPosXYSat, pv.y()) && put(w, kPosZSat, pv.z());
  ok = ok && angle_to_k(s.nav.yaw_rad(), kYawBits, &k);
  if (ok)
    w.write(k, kYawBits);
  ok = ok && put(w, kSigmaSat, position_sigma(s.nav.covariance()));
  const auto& pp = s.panel.p_w_p_m();
  ok = ok && put(w, kPosXYSat, pp.x()) && put(w, kPosXYSat, pp.y()) && put(w, kPosZSat, pp.z());
  ok = ok && angle_to_k(s.panel.yaw_rad(), kYawBits, &k);
  if (ok)
    w.write(k, kYawBits);
  ok = ok && put(w, kSigmaSat, position_sigma(s.panel.covariance()));
  if (!ok)
    return CodecStatus::kOutOfRange;  // NaN somewhere
  w.write(s.health_bits | static_cast<std::uint8_t>(*failsafe) |
              (s.mission.resume_blocked().empty() ? 0 : kResumeBlockedBit),
          8);
  *out = w.bytes();
  return CodecStatus::kOk;
}

CodecStatus decode_status(const Bytes& frame, double reference_s, VehicleStatus* s) {
  if (auto st = check_frame(frame, FrameType::kStatus, kStatusBytes); st != CodecStatus::kOk)
    return st;
  BitReader r(frame);
  r.read(8);
  VehicleStatus v;
  const double stamp = kStamp.decode(r.read(kStamp.bits), reference_s);
  const auto seq = r.read(8);
  const auto phase = static_cast<int>(r.read(5));
  if (!telemetry::Phase_IsValid(phase))
    return CodecStatus::kBadValue;
  for (auto* h : {v.nav.mutable_header(), v.panel.mutable_header(), v.mission.mutable_header()}) {
    h->set_stamp_s(stamp);
    h->set_seq(seq);
    h->set_frame_id("W");
  }
  v.mission.set_phase(static_cast<telemetry::Phase>(phase));
  v.nav.set_initialised(r.read(1) != 0);
  v.panel.set_initialised(r.read(1) != 0);
  v.mission.set_step_mode(r.read(1) != 0);
  v.mission.set_waiting_for_step(r.read(1) != 0);
  v.mission.set_paused(r.read(1) != 0);
  v.mission.set_phase_attempt(static_cast<std::uint32_t>(kAttempt.value(r.read(kAttempt.bits))));
  v.mission.set_time_in_phase_s(kTimeInPhase.value(r.read(kTimeInPhase.bits)));
  v.mission.set_mission_time_s(kMissionTime.value(r.read(kMissionTime.bits)));
  auto* pv = v.nav.mutable_p_w_b_m();
  pv->set_x(kPosXYSat.value(r.read(kPosXYSat.bits)));
  pv->set_y(kPosXYSat.value(r.read(kPosXYSat.bits)));
  pv->set_z(kPosZSat.value(r.read(kPosZSat.bits)));
  v.nav.set_yaw_rad(k_to_angle(r.read(kYawBits), kYawBits));
  set_position_sigma(kSigmaSat.value(r.read(kSigmaSat.bits)), v.nav.mutable_covariance());
  auto* pp = v.panel.mutable_p_w_p_m();
  pp->set_x(kPosXYSat.value(r.read(kPosXYSat.bits)));
  pp->set_y(kPosXYSat.value(r.read(kPosXYSat.bits)));
  pp->set_z(kPosZSat.value(r.read(kPosZSat.bits)));
  v.panel.set_yaw_rad(k_to_angle(r.read(kYawBits), kYawBits));
  set_position_sigma(kSigmaSat.value(r.read(kSigmaSat.bits)), v.panel.mutable_covariance());
  const auto health = static_cast<std::uint8_t>(r.read(8));
  if (!r.ok())
    return CodecStatus::kTooShort;
  // The failsafe's and resume_blocked's bits go to the mission; health_bits keeps the
  // application's, so that what decodes encodes again.
  v.health_bits = static_cast<std::uint8_t>(health & ~(kFailsafeMask | kResumeBlockedBit));
  if ((health & kResumeBlockedBit) != 0)
    v.mission.set_resume_blocked(kResumeBlockedAcoustic);
  const int failsafe = health & kFailsafeMask;
  if (failsafe >= kFailsafeActionCount)
    return CodecStatus::kBadValue;
  if (failsafe != 0)
    v.mission.set_failsafe(to_string(static_cast<FailsafeAction>(failsafe)));
  if (!pad_is_zero(r))
    return CodecStatus::kBadValue;
  *s = std::move(v);
  return CodecStatus::kOk;
}

// ---------------------------------------------------------------- USBL fix
CodecStatus encode_usbl_fix(const hw::UsblFix& f, Bytes* out) {
  if (f.transponder_id() > 255 || !hw::TransponderRole_IsValid(f.role()))
    return CodecStatus::kOutOfRange;
  BitWriter w;
  w.write(header_byte(FrameType::kUsblFix), 8);
  if (!std::isfinite(f.header().stamp_s()))
    return CodecStatus::kOutOfRange;
  w.write(kStamp.encode(f.header().stamp_s()), kStamp.bits);
  w.write(f.transponder_id(), 8);
  w.write(static_cast<std::uint64_t>(f.role()), 2);
  const auto& p = f.p_w_m();
  if (!(put(w, kPosXYRej, p.x()) && put(w, kPosXYRej, p.y()) && put(w, kPosZRej, p.z()) &&
        put(w, kSigmaRej, f.sigma_m())))
    return CodecStatus::kOutOfRange;
  *out = w.bytes();
  return CodecStatus::kOk;
}

CodecStatus decode_usbl_fix(const Bytes& frame, double reference_s, hw::UsblFix* f) {
  if (auto st = check_frame(frame, FrameType::kUsblFix, kUsblFixBytes); st != CodecStatus::kOk)
    return st;
  BitReader r(frame);
  r.read(8);
  hw::UsblFix v;
  v.mutable_header()->set_stamp_s(kStamp.decode(r.read(kStamp.bits), reference_s));
  v.mutable_header()->set_frame_id("W");
  v.mutable_header()->set_source("usbl");
  v.set_transponder_id(static_cast<std::uint32_t>(r.read(8)));
  const auto role = static_cast<int>(r.read(2));
  if (!hw::TransponderRole_IsValid(role))
    return CodecStatus::kBadValue;
  v.set_role(static_cast<hw::TransponderRole>(role));
  v.mutable_p_w_m()->set_x(kPosXYRej.value(r.read(kPosXYRej.bits)));
  v.mutable_p_w_m()->set_y(kPosXYRej.value(r.read(kPosXYRej.bits)));
  v.mutable_p_w_m()->set_z(kPosZRej.value(r.read(kPosZRej.bits)));
  v.set_sigma_m(kSigmaRej.value(r.read(kSigmaRej.bits)));
  if (!r.ok())
    return CodecStatus::kTooShort;
  if (!pad_is_zero(r))
    return CodecStatus::kBadValue;
  *f = std::move(v);
  return CodecStatus::kOk;
}

// ---------------------------------------------------------------- command
CodecStatus encode_command(const cmd::Command& c, const IssuerTable& issuers, Bytes* out) {
  const int issuer = issuer_index(issuers, c.issuer());
  if (issuer < 0)
    return CodecStatus::kUnknownIssuer;
  if (!std::isfinite(c.issued_s()))
    return CodecStatus::kOutOfRange;
  std::uint64_t action = 0;
  std::uint64_t params = 0;
  switch (c.action_case()) {
    case cmd::Command::kStart:
      action = 1;
      break;
    case cmd::Command::kAbort:
      action = 2;
      break;
    case cmd::Command::kPause:
      action = 3;
      break;
    case cmd::Command::kResume:
      action = 4;
      break;
    case cmd::Command::kStep:
      action = 5;
      break;
    case cmd::Command::kSetStepMode:
      action = 6;
      params = c.set_step_mode().enabled() ? (1u << 19) : 0u;
      break;
    case cmd::Command::kSetPanelHeadingPrior: {
      action = 7;
      std::uint64_t yk = 0;
      std::uint64_t sk = 0;
      if (!angle_to_k(c.set_panel_heading_prior().yaw_w_p_rad(), kPriorYawBits, &yk) ||
          !kPriorSigma.quantise(c.set_panel_heading_prior().sigma_rad(), &sk))
        return CodecStatus::kOutOfRange;
      params = (yk << 8) | sk;
      break;
    }
    case cmd::Command::kPing:
      action = 8;
      break;
    case cmd::Command::kRequestControl:
    case cmd::Command::kReleaseControl:  // answered by the gateway, never sent to the vehicle
    case cmd::Command::ACTION_NOT_SET:
      return CodecStatus::kOutOfRange;
  }
  BitWriter w;
  w.write(header_byte(FrameType::kCommand), 8);
  w.write(c.sequence() & 0xFFFu, 12);
  w.write(static_cast<std::uint64_t>(issuer), 4);
  w.write(action, 4);
  w.write(params, 20);
  w.write(kCoarseStamp.encode(c.issued_s()), kCoarseStamp.bits);
  *out = w.bytes();
  return CodecStatus::kOk;
}

CodecStatus decode_command(const Bytes& frame, const IssuerTable& issuers, double reference_s,
                           cmd::Command* c) {
  if (auto st = check_frame(frame, FrameType::kCommand, kCommandBytes); st != CodecStatus::kOk)
    return st;
  BitReader r(frame);
  r.read(8);
  cmd::Command v;
  const auto seq = static_cast<std::uint32_t>(r.read(12));
  const auto issuer = r.read(4);
  const auto action = r.read(4);
  const auto params = r.read(20);
  const double issued = kCoarseStamp.decode(r.read(kCoarseStamp.bits), reference_s);
  if (!r.ok())
    return CodecStatus::kTooShort;
  if (issuer >= issuers.size())
    return CodecStatus::kBadValue;
  const bool no_params = params == 0;
  switch (action) {
    case 1:
      v.mutable_start();
      break;
    case 2:
      v.mutable_abort();
      break;
    case 3:
      v.mutable_pause();
      break;
    case 4:
      v.mutable_resume();
      break;
    case 5:
      v.mutable_step();
      break;
    case 6:
      if ((params & ~(std::uint64_t{1} << 19)) != 0)
        return CodecStatus::kBadValue;
      v.mutable_set_step_mode()->set_enabled(params != 0);
      break;
    case 7: {
      auto* p = v.mutable_set_panel_heading_prior();
      p->set_yaw_w_p_rad(k_to_angle(params >> 8, kPriorYawBits));
      p->set_sigma_rad(kPriorSigma.value(params & 0xFF));
      break;
    }
    case 8:
      v.mutable_ping();
      break;
    default:
      return CodecStatus::kBadValue;
  }
  if (action != 6 && action != 7 && !no_params)
    return CodecStatus::kBadValue;
  v.set_sequence(seq);
  v.set_issuer(issuers[issuer]);
  v.set_command_id(issuers[issuer] + "#" + std::to_string(seq));
  v.set_issued_s(issued);
  *c = std::move(v);
  return CodecStatus::kOk;
}

// ---------------------------------------------------------------- ack
CodecStatus encode_ack(const cmd::Ack& a, const IssuerTable& issuers, Bytes* out) {
  const int issuer = issuer_index(issuers, a.issuer());
  if (issuer < 0)
    return CodecStatus::kUnknownIssuer;
  if (!cmd::Result_IsValid(a.result()) || a.result() > 7)
    return CodecStatus::kOutOfRange;
  if (!std::isfinite(a.header().stamp_s()))
    return CodecStatus::kOutOfRange;
  BitWriter w;
  w.write(header_byte(FrameType::kAck), 8);
  w.write(a.sequence() & 0xFFFu, 12);
  w.write(static_cast<std::uint64_t>(issuer), 4);
  w.write(static_cast<std::uint64_t>(a.result()), 3);
  w.write(a.duplicate(), 1);
  if (!put(w, kProgress, a.progress()))
    return CodecStatus::kOutOfRange;
  w.write(kCoarseStamp.encode(a.header().stamp_s()), kCoarseStamp.bits);
  *out = w.bytes();
  return CodecStatus::kOk;
}

CodecStatus decode_ack(const Bytes& frame, const IssuerTable& issuers, double reference_s,
                       cmd::Ack* a) {
  if (auto st = check_frame(frame, FrameType::kAck, kAckBytes); st != CodecStatus::kOk)
    return st;
  BitReader r(frame);
  r.read(8);
  cmd::Ack v;
  const auto seq = static_cast<std::uint32_t>(r.read(12));
  const auto issuer = r.read(4);
  const auto result = static_cast<int>(r.read(3));
  v.set_duplicate(r.read(1) != 0);
  v.set_progress(static_cast<float>(kProgress.value(r.read(kProgress.bits))));
  v.mutable_header()->set_stamp_s(kCoarseStamp.decode(r.read(kCoarseStamp.bits), reference_s));
  if (!r.ok())
    return CodecStatus::kTooShort;
  if (!pad_is_zero(r))
    return CodecStatus::kBadValue;
  if (issuer >= issuers.size() || !cmd::Result_IsValid(result))
    return CodecStatus::kBadValue;
  v.set_sequence(seq);
  v.set_issuer(issuers[issuer]);
  v.set_command_id(issuers[issuer] + "#" + std::to_string(seq));
  v.set_result(static_cast<cmd::Result>(result));
  if (v.result() != cmd::RESULT_ACCEPTED && v.result() != cmd::RESULT_DONE)
    v.set_reason(std::string("acoustic ack: ") + cmd::Result_Name(v.result()));
  *a = std::move(v);
  return CodecStatus::kOk;
}

}  // namespace triton::acoustic
