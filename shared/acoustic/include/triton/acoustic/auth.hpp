// Acoustic frame authentication (docs/acoustic.md, "Frame authentication"): every frame of
// every kind is sealed by its sender with a 48-bit counter and a 48-bit truncated
// HMAC-SHA256 (OpenSSL libcrypto) under the sending node's own key; the receiver checks the
// modem's source address, the tag, that the counter grows and that it is fresh, and counts
// each refusal. Also the key-file loader.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "triton/acoustic/codec.hpp"
#include "triton/config/acoustic.pb.h"

namespace triton::acoustic {

// Full 32-byte HMAC-SHA256 of `data` under `key`.
Bytes hmac_sha256(const Bytes& key, const std::uint8_t* data, std::size_t size);

// HMAC-SHA256 with the key schedule (inner/outer padded-key digest states) computed once, for
// the sealer and opener that MAC every frame under the same key.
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

// The seal after each frame body: the counter, then the tag.
inline constexpr std::size_t kCounterBytes = 6;  // 48 bits
inline constexpr std::size_t kTagBytes = 6;      // 48 bits
inline constexpr std::size_t kSealBytes = kCounterBytes + kTagBytes;
inline constexpr std::uint64_t kCounterMax = (std::uint64_t{1} << 48) - 1;

// The counter is timestamp-style: milliseconds of the sender's wall clock since the Unix epoch
// (2^48 ms lasts until the year 10889), and strictly greater than the sender's last one.
std::uint64_t counter_of_wall(double wall_s);
double wall_of_counter(std::uint64_t counter);

// Sender side. Seals each transmission (first send and every resend) with a fresh counter,
// max(last + 1, wall clock), and keeps a reservation: a counter at or beyond the reservation
// first moves it `reserve_s` ahead and asks the caller to persist it (with fsync) before the
// frame leaves. Every counter ever sealed is below the persisted reservation, so a node
// restarted from it (`reserved`) never seals a counter twice, whatever its clock says: the
// state is written at most once per `reserve_s` of sending, and started at
// max(stored, clock). After such a restart the counter runs up to `reserve_s` ahead of the
// clock until the clock catches up (hence FrameOpener's reserve_s < max_age_s).
class FrameSealer {
 public:
  // `key`: this node's own key (>= 16 bytes). `source`, `destination`: the modem addresses of
  // this node and of the receiver (both enter the tag). Throws std::invalid_argument.
  FrameSealer(const Bytes& key, std::uint32_t source, std::uint32_t destination,
              std::uint64_t reserved = 0, double reserve_s = 60);
  // body || counter || tag. *persist (if given) gets the new reservation when it moved:
  // write it durably before sending. nullopt when the counter space is exhausted.
  std::optional<Bytes> seal(const Bytes& body, double wall_s,
                            std::optional<std::uint64_t>* persist = nullptr);
  std::uint64_t reserved() const { return reserved_; }
  std::uint64_t last_counter() const { return last_; }

 private:
  HmacSha256 mac_;
  std::uint8_t source_, destination_;
  std::uint64_t reserve_ms_;
  std::uint64_t reserved_;
  std::uint64_t last_;
};

enum class VerifyResult {
  kAccepted,
  kRepeat,  // the frame accepted last, again (the modem repeats one whose ack it lost): dropped
  kMalformed,
  kForeignSource,
  kForged,
  kReplayed,
  kStale
};
const char* to_string(VerifyResult r);

struct VerifierCounts {
  std::uint64_t accepted = 0;
  std::uint64_t repeats = 0;    // the last accepted frame again: benign, not a refusal
  std::uint64_t malformed = 0;  // too short to hold a seal
  std::uint64_t foreign = 0;    // from a modem address other than the peer's
  std::uint64_t forged = 0;     // tag wrong (another key, a changed byte, a spoofed address)
  std::uint64_t replayed = 0;   // counter not above the last accepted one
  std::uint64_t stale = 0;      // counter time too far from the receiver's clock
};

// Frames refused, all kinds.
inline std::uint64_t refused(const VerifierCounts& c) {
  return c.malformed + c.foreign + c.forged + c.replayed + c.stale;
}
// "12 accepted; refused: 3 forged, 1 replayed" (only the non-zero refusals), for logs.
std::string describe(const VerifierCounts& c);

// Receiver side, one per sending peer.
class FrameOpener {
 public:
  // `peer_key`: the sending node's key; `peer`, `own`: the modem addresses of the sender and
  // of this node; `last_accepted`: restored from the node's state (0 = none), so a frame
  // recorded before a restart is still a replay after it. Throws std::invalid_argument (also
  // when cfg.counter_reserve_s is not below cfg.max_age_s).
  FrameOpener(const config::AcousticAuthConfig& cfg, const Bytes& peer_key, std::uint32_t peer,
              std::uint32_t own, std::uint64_t last_accepted = 0);
  // Checks, in this order: the modem's source address is the peer's (kForeignSource), the
  // frame holds a body and a seal (kMalformed), the tag (kForged), the counter is above the
  // last accepted one (kRepeat when equal to it, else kReplayed), the counter's time is within
  // auth.max_age_s of `wall_s` (kStale). On kAccepted *body gets the frame without its seal.
  VerifyResult open(const Bytes& frame, std::uint32_t source, double wall_s, Bytes* body);
  std::uint64_t last_counter() const { return last_; }
  const VerifierCounts& counts() const { return counts_; }

 private:
  double max_age_s_;
  HmacSha256 mac_;
  std::uint8_t peer_, own_;
  std::uint64_t last_;
  VerifierCounts counts_;
};

}  // namespace triton::acoustic
