// The acoustic link's bit-packed frame bodies (field table: docs/acoustic.md). Every body
// starts with one byte: frame type (high 4 bits) and format version (low 4 bits). On the air
// each body is followed by its seal (auth.hpp: counter and tag); these functions see the body
// only. Decoders validate length, type, version and every field and return a status; they
// never read past the end.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "triton/acoustic/bits.hpp"
#include "triton/command.pb.h"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::acoustic {

inline constexpr std::uint8_t kFormatVersion = 2;

enum class FrameType : std::uint8_t { kStatus = 1, kUsblFix = 2, kCommand = 3, kAck = 4 };

enum class CodecStatus {
  kOk,
  kTooShort,      // fewer bytes than the frame type needs
  kTooLong,       // more bytes than the frame type has
  kBadType,       // type nibble unknown or not the one expected
  kBadVersion,    // version nibble not kFormatVersion
  kBadValue,      // a field holds a value outside its domain (enum, reserved bits)
  kOutOfRange,    // encode: a rejecting field got a value outside its range (or NaN)
  kUnknownIssuer  // encode: issuer not in the issuer table
};
const char* to_string(CodecStatus s);

inline constexpr std::size_t kStatusBytes = 30;
inline constexpr std::size_t kUsblFixBytes = 14;
inline constexpr std::size_t kCommandBytes = 9;
inline constexpr std::size_t kAckBytes = 8;

// Frame type of a frame (first byte), or 0 if empty.
std::uint8_t frame_type(const Bytes& frame);

// The status frame: what the surface needs to follow a mission over the acoustic link.
struct VehicleStatus {
  telemetry::MissionStatus mission;
  telemetry::NavState nav;
  telemetry::PanelEstimate panel;
  // The frame's health byte: bits 4-7 application-defined flags, carried as is; bits 0-2
  // (kFailsafeMask) are the code of mission.failsafe (triton::FailsafeAction) and bit 3
  // (kResumeBlockedBit) is whether mission.resume_blocked is set, both written by encode_status
  // from the mission and 0 here. decode_status sets them in the mission and returns bits 4-7 only,
  // so a decoded status encodes again (docs/acoustic.md).
  std::uint8_t health_bits = 0;
};
inline constexpr std::uint8_t kFailsafeMask = 0x07;
inline constexpr std::uint8_t kResumeBlockedBit = 0x08;
// mission.resume_blocked of a decoded status with that bit: the frame carries the fact, not
// the vehicle's reason.
inline constexpr const char* kResumeBlockedAcoustic =
    "only an Abort can end this hold (the vehicle's reason is not carried acoustically)";

// Encoders: kOk and the frame in `out`, or an error (out untouched).
CodecStatus encode_status(const VehicleStatus& s, Bytes* out);
// `reference_s`: receiver clock used to unwrap the modular timestamp.
CodecStatus decode_status(const Bytes& frame, double reference_s, VehicleStatus* s);

CodecStatus encode_usbl_fix(const hw::UsblFix& f, Bytes* out);
CodecStatus decode_usbl_fix(const Bytes& frame, double reference_s, hw::UsblFix* f);

// Issuers are carried as a 4-bit index into a table both ends share (config).
using IssuerTable = std::vector<std::string>;

// A command body; `sequence` crosses modulo 4096; the decoded command_id is
// "<issuer>#<sequence mod 4096>".
CodecStatus encode_command(const cmd::Command& c, const IssuerTable& issuers, Bytes* out);
CodecStatus decode_command(const Bytes& frame, const IssuerTable& issuers, double reference_s,
                           cmd::Command* c);

CodecStatus encode_ack(const cmd::Ack& a, const IssuerTable& issuers, Bytes* out);
CodecStatus decode_ack(const Bytes& frame, const IssuerTable& issuers, double reference_s,
                       cmd::Ack* a);

}  // namespace triton::acoustic
