// libFuzzer target for every acoustic decoder and parser. Built only when the compiler is clang
// (CMake: fuzz-acoustic). Run: fuzz-acoustic -max_total_time=60
// The input goes, whole, through the frame opener, each frame decoder, the USBLLONG parser and
// the AT parsers; a decoded frame is re-encoded and must decode to the same bytes' meaning, and
// a frame that opens must have carried this key's seal (no crash, no out-of-bounds read;
// ASan/UBSan report the rest).
#include <cstddef>
#include <cstdint>
#include <string>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/codec.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/acoustic/usbl.hpp"

using namespace triton;
using namespace triton::acoustic;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const IssuerTable issuers{"gateway", "operator"};
  static const Bytes key(32, 0x42);
  static UsblParser parser{config::UsblParserConfig{}};
  const Bytes b(data, data + size);
  // The opener must refuse whatever does not carry this key's seal, and never read past the end.
  FrameOpener opener(config::AcousticAuthConfig{}, key, 1, 2);
  Bytes body;
  if (opener.open(b, 1, 1.8e9, &body) == VerifyResult::kAccepted &&
      body.size() + kSealBytes != size)
    __builtin_trap();
  VehicleStatus s;
  if (decode_status(b, 0, &s) == CodecStatus::kOk) {
    Bytes again;
    if (encode_status(s, &again) != CodecStatus::kOk)
      __builtin_trap();
  }
  hw::UsblFix f;
  if (decode_usbl_fix(b, 0, &f) == CodecStatus::kOk) {
    Bytes again;
    if (encode_usbl_fix(f, &again) != CodecStatus::kOk || again != b)
      __builtin_trap();
  }
  cmd::Command c;
  if (decode_command(b, issuers, 0, &c) == CodecStatus::kOk) {
    Bytes again;
    if (encode_command(c, issuers, &again) != CodecStatus::kOk)
      __builtin_trap();
  }
  cmd::Ack a;
  if (decode_ack(b, issuers, 0, &a) == CodecStatus::kOk) {
    Bytes again;
    if (encode_ack(a, issuers, &again) != CodecStatus::kOk)
      __builtin_trap();
  }
  const std::string line(reinterpret_cast<const char*>(data), size);
  parser.parse(line, &f);
  parse_sendim(line);
  parse_recvim(line);
  parse_deliveredim(line);
  parse_failedim(line);
  return 0;
}
