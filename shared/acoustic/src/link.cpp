#include "triton/acoustic/link.hpp"

#include <algorithm>
#include <stdexcept>

namespace triton::acoustic {

LinkQueue::LinkQueue(const config::AcousticLinkConfig& cfg) : cfg_(cfg) {
  if (!(cfg_.command_ttl_s() > 0) || !(cfg_.status_ttl_s() > 0) || !(cfg_.usbl_ttl_s() > 0))
    throw std::invalid_argument("AcousticLinkConfig: every *_ttl_s must be > 0");
  if (cfg_.max_queued() < 1 || cfg_.max_status_queued() < 1)
    throw std::invalid_argument(
        "AcousticLinkConfig: max_queued and max_status_queued must be >= 1");
}

double LinkQueue::ttl_for(Priority p) const {
  switch (p) {
    case Priority::kAbort:
    case Priority::kCommand:
    case Priority::kAck:
      return cfg_.command_ttl_s();
    case Priority::kUsbl:
      return cfg_.usbl_ttl_s();
    case Priority::kStatus:
      return cfg_.status_ttl_s();
  }
  return cfg_.status_ttl_s();
}

bool LinkQueue::push(Priority p, Bytes bytes, double now_s) {
  return push(p, std::move(bytes), now_s, ttl_for(p));
}

bool LinkQueue::push(Priority p, Bytes bytes, double now_s, double ttl_s) {
  drop_expired(now_s);
  if (p == Priority::kStatus) {
    std::size_t n = 0;
    for (const auto& it : items_)
      n += it.priority == Priority::kStatus;
    while (n >= cfg_.max_status_queued()) {  // drop the oldest status
      auto oldest = items_.end();
      for (auto it = items_.begin(); it != items_.end(); ++it)
        if (it->priority == Priority::kStatus && (oldest == items_.end() || it->id < oldest->id))
          oldest = it;
      items_.erase(oldest);
      ++counts_.superseded;
      --n;
    }
  }
  if (items_.size() >= cfg_.max_queued()) {
    // Evict the least important, oldest frame if it is less important than the new one.
    auto worst = std::max_element(items_.begin(), items_.end(), [](const auto& a, const auto& b) {
      return a.priority != b.priority ? a.priority < b.priority : a.id > b.id;
    });
    if (worst == items_.end() || worst->priority <= p) {
      ++counts_.rejected_full;
      return false;
    }
    items_.erase(worst);
    ++counts_.evicted;
  }
  QueuedFrame f;
  f.priority = p;
  f.bytes = std::move(bytes);
  f.enqueued_s = now_s;
  f.expires_s = now_s + ttl_s;
  f.id = next_id_++;
  items_.push_back(std::move(f));
  ++counts_.pushed;
  return true;
}

void LinkQueue::drop_expired(double now_s) {
  const auto before = items_.size();
  items_.erase(std::remove_if(items_.begin(), items_.end(),
                              [now_s](const QueuedFrame& f) { return now_s > f.expires_s; }),
               items_.end());
  counts_.expired += before - items_.size();
}

std::optional<QueuedFrame> LinkQueue::pop(double now_s) {
  drop_expired(now_s);
  if (items_.empty())
    return std::nullopt;
  auto best = items_.begin();
  for (auto it = items_.begin(); it != items_.end(); ++it) {
    if (it->priority != best->priority) {
      if (it->priority < best->priority)
        best = it;
      continue;
    }
    const bool newest_first = it->priority == Priority::kStatus;
    if (newest_first ? it->id > best->id : it->id < best->id)
      best = it;
  }
  QueuedFrame f = std::move(*best);
  items_.erase(best);
  ++counts_.popped;
  return f;
}

CommandRetry::CommandRetry(const config::AcousticLinkConfig& cfg)
    : retry_interval_s_(cfg.retry_interval_s()), ttl_s_(cfg.command_ttl_s()) {
  if (!(retry_interval_s_ > 0))
    throw std::invalid_argument("AcousticLinkConfig.retry_interval_s must be > 0, got " +
                                std::to_string(retry_interval_s_));
  if (!(ttl_s_ > 0))
    throw std::invalid_argument("AcousticLinkConfig.command_ttl_s must be > 0, got " +
                                std::to_string(ttl_s_));
}

bool CommandRetry::submit(std::uint32_t seq, double now_s, std::optional<double> ttl_s) {
  if (pending_.count(seq))
    return false;
  pending_[seq] = Pending{now_s, now_s + ttl_s.value_or(ttl_s_), now_s};
  return true;
}

std::optional<double> CommandRetry::on_ack(std::uint32_t seq, double now_s) {
  const auto it = pending_.find(seq);
  if (it == pending_.end())
    return std::nullopt;
  const double rt = now_s - it->second.first_s;
  pending_.erase(it);
  return rt;
}

CommandRetry::Due CommandRetry::update(double now_s) {
  Due due;
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (now_s > it->second.expires_s) {
      due.failed.push_back(it->first);
      it = pending_.erase(it);
      continue;
    }
    if (now_s >= it->second.next_s) {
      due.send.push_back(it->first);
      it->second.next_s = now_s + retry_interval_s_;
      ++transmissions_;
    }
    ++it;
  }
  return due;
}

DuplicateFilter::DuplicateFilter(const config::AcousticLinkConfig& cfg)
    : window_(cfg.dedup_window()) {
  if (window_ < 1)
    throw std::invalid_argument("AcousticLinkConfig.dedup_window must be >= 1, got " +
                                std::to_string(window_));
}

std::optional<cmd::Result> DuplicateFilter::seen(const std::string& issuer,
                                                 std::uint32_t seq) const {
  const auto it = recent_.find(issuer);
  if (it == recent_.end())
    return std::nullopt;
  for (const auto& [s, r] : it->second)
    if (s == seq)
      return r;
  return std::nullopt;
}

void DuplicateFilter::record(const std::string& issuer, std::uint32_t seq, cmd::Result result) {
  auto& q = recent_[issuer];
  for (auto& [s, r] : q)
    if (s == seq) {
      r = result;
      return;
    }
  q.emplace_back(seq, result);
  while (q.size() > window_)
    q.pop_front();
}

}  // namespace triton::acoustic
