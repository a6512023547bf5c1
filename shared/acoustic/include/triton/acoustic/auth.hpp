// Acoustic command authentication: HMAC-SHA256 (OpenSSL libcrypto), the key-file loader and
// the verifier that rejects forged, replayed and stale command frames and counts each kind.
#pragma once

#include <cstdint>
#include <string>

#include "triton/acoustic/codec.hpp"
#include "triton/config/acoustic.pb.h"

namespace triton::acoustic {

// Full 32-byte HMAC-SHA256 of `data` under `key`.
Bytes hmac_sha256(const Bytes& key, const std::uint8_t* data, std::size_t size);

// HMAC-SHA256 with the key schedule (inner/outer padded-key digest states) computed once, for
// the signer and verifier that MAC every frame under the same key.
class HmacSha256 {
 public:
  explicit HmacSha256(const Bytes& key);
  ~HmacSha256();
  HmacSha256(const HmacSha256&) = delete;
  HmacSha256& operator=(const HmacSha256&) = delete;
  Bytes mac(const std::uint8_t* data, std::size_t size) const;

 private:
  struct State;
  State* s_;
};

// Reads a key file: hex digits (whitespace ignored), at least 16 bytes. Throws
// std::runtime_error naming the file if it cannot be read, is not a regular file, its mode
// allows any group/other access (e.g. "mode 0644, must be 0600 or stricter"), or its content
// is not a valid key. Start-up time only.
Bytes load_key_file(const std::string& path);

enum class VerifyResult { kAccepted, kMalformed, kForged, kReplayed, kStale };
const char* to_string(VerifyResult r);

struct VerifierCounts {
  std::uint64_t accepted = 0;
  std::uint64_t malformed = 0;
  std::uint64_t forged = 0;
  std::uint64_t replayed = 0;
  std::uint64_t stale = 0;
};

// Vehicle side: accepts a command frame only if its tag is right, its counter is greater than
// the last accepted one and its issue time is within max_age_s of `now_s`.
class CommandVerifier {
 public:
  CommandVerifier(const config::AcousticAuthConfig& cfg, Bytes key, IssuerTable issuers);
  // Restores the last accepted counter (persisted by the node across restarts, so a frame
  // recorded before a restart is still a replay after it).
  CommandVerifier(const config::AcousticAuthConfig& cfg, Bytes key, IssuerTable issuers,
                  std::uint32_t last_accepted_counter);
  VerifyResult verify(const Bytes& frame, double now_s, cmd::Command* out);
  const VerifierCounts& counts() const { return counts_; }
  std::uint32_t last_counter() const { return last_counter_; }

 private:
  double max_age_s_;
  HmacSha256 mac_;
  IssuerTable issuers_;
  std::uint32_t last_counter_ = 0;
  bool have_counter_ = false;
  VerifierCounts counts_;
};

// Surface side: signs each transmission (first send and every retry) with the next counter.
class CommandSigner {
 public:
  CommandSigner(Bytes key, IssuerTable issuers, std::uint32_t first_counter = 1);
  CodecStatus sign(const cmd::Command& c, Bytes* out);
  std::uint32_t next_counter() const { return next_; }

 private:
  HmacSha256 mac_;
  IssuerTable issuers_;
  std::uint32_t next_;
};

}  // namespace triton::acoustic
