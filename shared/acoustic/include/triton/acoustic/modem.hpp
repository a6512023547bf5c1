// Acoustic modem emulator core (no sockets) and the Evologics S2C AT-subset text codec a
// TCP driver/emulator process speaks on top of it.
//
// Emulator: two modems (surface, vehicle) share one water channel. Instant messages of at most
// max_payload_bytes; time on air = (overhead_bits + 8 * bytes) / bit_rate_bps; propagation
// delay = range / sound_speed_mps; half-duplex: one frame in the water at a time (a frame holds
// the channel from its first bit leaving to its last bit arriving); loss probability
// base_loss + loss_per_km * range_km + loss_per_noise * noise, capped at 1, drawn from a seeded
// generator for every data and ack frame. A message sent with ack is repeated up to
// modem_retries times if no ack comes back; a lost ack after a delivered frame makes the
// receiver see the frame again (a duplicate), exactly as a real modem does.
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "triton/acoustic/bits.hpp"
#include "triton/config/acoustic.pb.h"

namespace triton::acoustic {

enum class ModemNode : int { kSurface = 0, kVehicle = 1 };

struct ModemEvent {
  enum class Kind { kReceived, kDelivered, kFailed };
  Kind kind = Kind::kReceived;
  ModemNode node = ModemNode::kSurface;  // the modem that reports it
  std::uint32_t peer = 0;                // source (received) or destination (delivered/failed)
  Bytes payload;                         // received only
  double time_s = 0;                     // emulator clock, s
  double propagation_s = 0;              // one-way propagation of the frame, s
};

enum class SendResult { kOk, kBusy, kTooLong, kEmpty };

struct ModemCounts {
  std::uint64_t frames_sent = 0;  // data frames put in the water (incl. modem retries)
  std::uint64_t frames_lost = 0;  // data frames lost
  std::uint64_t acks_sent = 0;
  std::uint64_t acks_lost = 0;
  std::uint64_t delivered = 0;  // DELIVEREDIM reported
  std::uint64_t failed = 0;     // FAILEDIM reported
  std::uint64_t received = 0;   // RECVIM reported (duplicates included)
  std::uint64_t payload_bytes_received = 0;
  double busy_s = 0;  // channel occupied, s
};

class ModemEmulator {
 public:
  explicit ModemEmulator(const config::ModemEmulatorConfig& cfg);
  // Queue one instant message at `node` for the other modem. A modem holds one message at a
  // time until it reports DELIVEREDIM/FAILEDIM (with ack) or has sent it (without): kBusy.
  SendResult send(ModemNode node, const Bytes& payload, bool want_ack, double now_s);
  // Advances the emulator to `now_s` with the current range and noise (0..1); returns the
  // events that happened, in time order.
  std::vector<ModemEvent> update(double now_s, double range_m, double noise = 0);
  bool busy(ModemNode node) const;
  double frame_duration_s(std::size_t payload_bytes) const;
  std::uint32_t address(ModemNode node) const;
  const ModemCounts& counts() const { return counts_; }

 private:
  struct Outbox {
    bool active = false;
    Bytes payload;
    bool want_ack = false;
    std::uint32_t attempts = 0;
    double ready_s = 0;                    // may start transmitting from
    std::optional<double> ack_deadline_s;  // waiting for an ack until
  };
  struct InFlight {
    bool ack = false;
    ModemNode from = ModemNode::kSurface;
    Bytes payload;
    double start_s = 0;
    double end_s = 0;  // last bit arrives
    double prop_s = 0;
    bool lost = false;
  };
  void start(ModemNode from, bool ack, double t, double range_m, double noise);
  double loss_probability(double range_m, double noise) const;

  config::ModemEmulatorConfig cfg_;
  std::mt19937_64 rng_;
  double now_s_ = 0;
  Outbox out_[2];
  std::optional<double> ack_ready_[2];  // node owes an ack, ready at
  std::optional<InFlight> flight_;
  ModemCounts counts_;
};

// ---- Evologics S2C AT-subset text codec (instant messages). Lines are "\r\n"-terminated on
// the wire; these functions take/return a line without the terminator. <data> is raw bytes of
// exactly <length> and may contain commas.
struct SendIm {
  std::uint32_t dest = 0;
  bool ack = true;
  Bytes data;
};
struct RecvIm {
  std::uint32_t src = 0;
  std::uint32_t dest = 0;
  bool ack = true;
  std::uint32_t duration_us = 0;  // reception duration, us
  int rssi_db = 0;                // received signal strength, dB
  int integrity = 0;              // signal integrity, unitless
  double velocity_mps = 0;        // relative velocity, m/s
  Bytes data;
};

// AT*SENDIM,<length>,<destination>,<ack|noack>,<data>
std::string format_sendim(const SendIm& m);
std::optional<SendIm> parse_sendim(const std::string& line);
// RECVIM,<length>,<source>,<destination>,<ack|noack>,<duration>,<rssi>,<integrity>,<velocity>,<data>
std::string format_recvim(const RecvIm& m);
std::optional<RecvIm> parse_recvim(const std::string& line);
// DELIVEREDIM,<destination> / FAILEDIM,<destination>
std::string format_deliveredim(std::uint32_t dest);
std::string format_failedim(std::uint32_t dest);
std::optional<std::uint32_t> parse_deliveredim(const std::string& line);
std::optional<std::uint32_t> parse_failedim(const std::string& line);

}  // namespace triton::acoustic
