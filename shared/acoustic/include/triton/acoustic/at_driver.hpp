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
  std::uint64_t timed_out = 0;  // sends the modem never answered within answer_timeout_s
};

// The driver's timing (ModemDriver::Options).
struct ModemDriverOptions {
  // A send the modem has not answered (OK, DELIVEREDIM, FAILEDIM, ERROR) within this is
  // given up (a hung modem), s; well beyond a 64-byte message's air time, propagation and the
  // modem's own retries at 1 kbit/s.
  double answer_timeout_s = 30;
  // After an ERROR/BUSY the refused payload waits this long before it is resent, doubling
  // with each refusal in a row up to refused_backoff_max_s, s.
  double refused_backoff_s = 0.5;
  double refused_backoff_max_s = 8;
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

  using Options = ModemDriverOptions;

  // `peer_address`: the modem at the other end (AT*SENDIM destination). Throws
  // std::invalid_argument naming the option when one is not > 0 (or the max below the start).
  explicit ModemDriver(std::uint32_t peer_address, Options options = {});

  // The bytes to write to send one instant message (<= 64 bytes) at now_s. With ack the
  // driver is busy until DELIVEREDIM/FAILEDIM (or an ERROR answer); without ack
  // until the modem's OK. Returns "" if busy or the payload is empty/too long.
  std::string send(const Bytes& payload, bool ack, double now_s);
  // A send is outstanding (and not yet given up at answer_timeout_s), or a refused payload
  // waits for its backoff: send nothing now.
  bool busy(double now_s);
  // The payload of the last send the modem refused (ERROR ...), once, when its backoff is
  // over (busy() false): resend it before anything new so a refusal loses nothing.
  std::optional<Bytes> take_refused();
  // Bytes read from the modem -> events.
  std::vector<Event> feed(const char* data, std::size_t n);
  // The connection to the modem was lost: nothing is outstanding any more.
  void reset();
  const ModemDriverCounts& counts() const { return counts_; }

 private:
  std::uint32_t peer_;
  Options opt_;
  AtFramer framer_;
  bool outstanding_ = false;
  double sent_s_ = 0, retry_at_s_ = 0, backoff_s_ = 0;
  bool want_ack_ = false;
  Bytes last_payload_;
  std::optional<Bytes> refused_;
  ModemDriverCounts counts_;
};

}  // namespace triton::acoustic
