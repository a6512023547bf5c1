// Application level of the acoustic link: a priority queue with time-to-live, a retry
// component for commands (sequence numbers, ack, give-up at TTL) and the receiver's duplicate
// filter so a command resent after a lost ack is executed once. Pure components on a clock
// the caller passes in: the pacing clock (LinkClock::pace_s), never the wall clock.
#pragma once

#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "triton/acoustic/bits.hpp"
#include "triton/command.pb.h"
#include "triton/config/acoustic.pb.h"

namespace triton::acoustic {

// The two times an end of the acoustic link reads, s. `pace_s` paces its queue, retries,
// TTLs and the time since it last heard the other end; it never steps back (Clock::pace_s: the
// monotonic clock on a real node, the simulated time in a simulation). `wall_s` is the wall
// clock: the time base of the seals' counters and freshness (auth.hpp) and of every stamp that
// leaves the process, which the other end compares with its own wall clock. A step of the
// system clock then moves the stamps, never a TTL. One time for both (a simulation, a test):
// LinkClock::both(t).
struct LinkClock {
  double pace_s = 0;
  double wall_s = 0;
  static LinkClock both(double t_s) { return {t_s, t_s}; }
};

// Lower value goes first.
enum class Priority : int { kAbort = 0, kCommand = 1, kAck = 2, kUsbl = 3, kStatus = 4 };

struct QueuedFrame {
  Priority priority = Priority::kStatus;
  Bytes bytes;
  double enqueued_s = 0;  // caller clock, s
  double expires_s = 0;   // dropped unsent after this, s
  std::uint64_t id = 0;   // queue-assigned, increasing
};

struct LinkQueueCounts {
  std::uint64_t pushed = 0;
  std::uint64_t popped = 0;
  std::uint64_t expired = 0;     // TTL passed before sending
  std::uint64_t superseded = 0;  // status dropped for a newer one (max_status_queued)
  std::uint64_t rejected_full = 0;
  std::uint64_t evicted = 0;  // lower-priority frame pushed out by a higher-priority one
};

// Abort first, then commands, acks, USBL fixes (FIFO within each), status newest-first; at
// most max_status_queued status frames are kept (oldest dropped), stale frames are dropped.
class LinkQueue {
 public:
  explicit LinkQueue(const config::AcousticLinkConfig& cfg);
  // TTL from the config by priority; false if the queue is full of frames as important.
  bool push(Priority p, Bytes bytes, double now_s);
  bool push(Priority p, Bytes bytes, double now_s, double ttl_s);
  std::optional<QueuedFrame> pop(double now_s);
  std::size_t size() const { return items_.size(); }
  const LinkQueueCounts& counts() const { return counts_; }
  double ttl_for(Priority p) const;

 private:
  void drop_expired(double now_s);
  config::AcousticLinkConfig cfg_;
  std::vector<QueuedFrame> items_;
  std::uint64_t next_id_ = 1;
  LinkQueueCounts counts_;
};

// Sender side of application-level acks: which commands to (re)send now, which to give up.
class CommandRetry {
 public:
  explicit CommandRetry(const config::AcousticLinkConfig& cfg);
  // A new command with sequence `seq`; it is due at once. False if `seq` is already pending.
  bool submit(std::uint32_t seq, double now_s, std::optional<double> ttl_s = std::nullopt);
  // A final ack arrived: the command is done. Returns its first-send -> ack time, s.
  std::optional<double> on_ack(std::uint32_t seq, double now_s);
  struct Due {
    std::vector<std::uint32_t> send;    // (re)send these now (each needs a fresh counter)
    std::vector<std::uint32_t> failed;  // TTL passed without ack: give up, report failed
  };
  Due update(double now_s);
  std::size_t pending() const { return pending_.size(); }
  std::uint64_t transmissions() const { return transmissions_; }

 private:
  struct Pending {
    double first_s;
    double expires_s;
    double next_s;
  };
  double retry_interval_s_;
  double ttl_s_;
  std::map<std::uint32_t, Pending> pending_;
  std::uint64_t transmissions_ = 0;
};

// Receiver side: remembers the result given to each (issuer, sequence) in a window, so a
// duplicate is answered with the same result (ack.duplicate = true) and not executed again.
class DuplicateFilter {
 public:
  explicit DuplicateFilter(const config::AcousticLinkConfig& cfg);
  // The result already given to this command, or nullopt if it is new.
  std::optional<cmd::Result> seen(const std::string& issuer, std::uint32_t seq) const;
  void record(const std::string& issuer, std::uint32_t seq, cmd::Result result);
  std::uint64_t duplicates() const { return duplicates_; }
  void count_duplicate() { ++duplicates_; }

 private:
  std::size_t window_;
  std::map<std::string, std::deque<std::pair<std::uint32_t, cmd::Result>>> recent_;
  std::uint64_t duplicates_ = 0;
};

}  // namespace triton::acoustic
