// Host side of an Evologics S2C modem over its TCP text interface (instant
// messages only; subset in docs/acoustic.md), and the framer both the driver
// and the emulator process use. Components: bytes in, lines/events out; the
// caller owns the socket.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "triton/acoustic/bits.hpp"
#include "triton/acoustic/modem.hpp"

namespace triton::acoustic {

// Splits a byte stream into "\r\n"-terminated lines. The data of RECVIM and
// AT*SENDIM is raw bytes of the length given in field 1 and may contain "\r\n":
// for those the framer takes exactly that many bytes before the terminator.
class AtFramer {
 public:
  static constexpr std::size_t kMaxLine = 512;  // longer garbage is dropped and counted

  void feed(const char* data, std::size_t n);
  // Next complete line without its terminator.
  std::optional<std::string> next();
  std::uint64_t dropped() const { return dropped_; }
  std::size_t buffered() const { return buf_.size(); }

 private:
  std::string buf_;
  std::uint64_t dropped_ = 0;
};

struct ModemDriverCounts {
  std::uint64_t sent = 0;       // AT*SENDIM written
  std::uint64_t refused = 0;    // ERROR answers (modem busy, bad request)
  std::uint64_t delivered = 0;  // DELIVEREDIM
  std::uint64_t failed = 0;     // FAILEDIM
  std::uint64_t received = 0;   // RECVIM (duplicates a lost ack causes included)
  std::uint64_t malformed = 0;  // lines that are none of the above nor OK
};

class ModemDriver {
 public:
  struct Event {
    enum class Kind { kReceived, kDelivered, kFailed, kRefused };
    Kind kind = Kind::kReceived;
    std::uint32_t peer = 0;
    Bytes payload;  // kReceived
    std::string line;
  };

  // `peer_address`: the modem at the other end (AT*SENDIM destination).
  explicit ModemDriver(std::uint32_t peer_address);

  // The bytes to write to send one instant message (<= 64 bytes). With ack the
  // driver is busy until DELIVEREDIM/FAILEDIM (or an ERROR answer); without ack
  // until the modem's OK. Returns "" if busy or the payload is empty/too long.
  std::string send(const Bytes& payload, bool ack);
  bool busy() const { return outstanding_; }
  // The payload of the last send the modem refused (ERROR ...), once: resend it
  // before anything new so a refusal loses nothing.
  std::optional<Bytes> take_refused();
  // Bytes read from the modem -> events.
  std::vector<Event> feed(const char* data, std::size_t n);
  // The connection to the modem was lost: nothing is outstanding any more.
  void reset();
  const ModemDriverCounts& counts() const { return counts_; }

 private:
  std::uint32_t peer_;
  AtFramer framer_;
  bool outstanding_ = false;
  bool want_ack_ = false;
  Bytes last_payload_;
  std::optional<Bytes> refused_;
  ModemDriverCounts counts_;
};

}  // namespace triton::acoustic
