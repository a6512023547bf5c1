#include "triton/gateway/command_relay.hpp"

#include <stdexcept>

#include "triton/msg/command.hpp"

namespace triton::gateway {

CommandRelay::CommandRelay(CommandRelayConfig config) : config_(config) {
  if (!(config_.command_timeout_s > 0)) {
    throw std::invalid_argument("CommandRelay: command_timeout_s must be > 0, got " +
                                std::to_string(config_.command_timeout_s));
  }
  if (config_.max_pending == 0) {
    throw std::invalid_argument("CommandRelay: max_pending must be > 0");
  }
  if (!(config_.answered_memory_s >= 0)) {
    throw std::invalid_argument("CommandRelay: answered_memory_s must be >= 0, got " +
                                std::to_string(config_.answered_memory_s));
  }
}

std::optional<CommandRelay::Reply> CommandRelay::repeat(const std::string& client,
                                                        const cmd::Command& c) const {
  auto it = answered_.find({c.issuer(), c.command_id()});
  if (it == answered_.end())
    return std::nullopt;
  Reply r{client, it->second.first};
  r.ack.set_duplicate(true);
  return r;
}

void CommandRelay::remember(const cmd::Ack& final_ack, double now_s) {
  if (config_.answered_max == 0 || config_.answered_memory_s <= 0)
    return;
  const Key key{final_ack.issuer(), final_ack.command_id()};
  if (answered_.count(key) == 0) {
    answered_order_.push_back(key);
    while (answered_order_.size() > config_.answered_max) {
      answered_.erase(answered_order_.front());
      answered_order_.pop_front();
    }
  }
  answered_[key] = {final_ack, now_s};
  recorded_.push_back(final_ack);
}

std::vector<cmd::Ack> CommandRelay::take_recorded() {
  std::vector<cmd::Ack> out;
  out.swap(recorded_);
  return out;
}

void CommandRelay::restore(const std::vector<cmd::Ack>& acks, double now_s) {
  for (const auto& a : acks) {
    cmd::Ack kept = a;
    kept.set_duplicate(false);
    remember(kept, now_s);
  }
  recorded_.clear();
}

bool CommandRelay::in_flight(const cmd::Command& c) const {
  return pending_.count({c.issuer(), c.command_id()}) != 0;
}

cmd::Ack make_gateway_ack(const cmd::Command& c, cmd::Result r, const std::string& why,
                          double now_s) {
  return msg::ack_for(c, r, why, now_s, kGatewaySource);
}

std::optional<CommandRelay::Reply> CommandRelay::admit(const std::string& client,
                                                       const cmd::Command& c, double now_s) {
  const Key key{c.issuer(), c.command_id()};
  if (pending_.count(key) == 0 && pending_.size() >= config_.max_pending) {
    ++failed_;
    return Reply{client, make_gateway_ack(c, cmd::RESULT_TEMPORARILY_REJECTED,
                                          "gateway: " + std::to_string(pending_.size()) +
                                              " commands already in flight (max_pending_commands)",
                                          now_s)};
  }
  return std::nullopt;
}

void CommandRelay::forwarded(const std::string& client, const cmd::Command& c, double now_s) {
  const Key key{c.issuer(), c.command_id()};
  auto it = pending_.find(key);
  if (it != pending_.end()) {
    // A resend of a command in flight: keep the first forward time so the
    // latency is honest, but answer whoever asked last.
    it->second.client = client;
    return;
  }
  pending_.emplace(key, Entry{client, c, now_s, now_s, false});
}

CommandRelay::Reply CommandRelay::forward_failed(const std::string& client, const cmd::Command& c,
                                                 const std::string& why, double now_s) {
  ++failed_;
  return Reply{client,
               make_gateway_ack(c, cmd::RESULT_TEMPORARILY_REJECTED, "gateway: " + why, now_s)};
}

std::optional<CommandRelay::Reply> CommandRelay::on_ack(const cmd::Ack& ack, double now_s) {
  auto it = pending_.find({ack.issuer(), ack.command_id()});
  if (it == pending_.end()) {
    // A later result of an answered command (DONE after ACCEPTED): what a resend now gets.
    auto a = answered_.find({ack.issuer(), ack.command_id()});
    if (a != answered_.end()) {
      a->second.first = ack;
      recorded_.push_back(ack);
    }
    return std::nullopt;
  }
  Entry& e = it->second;
  Reply r{e.client, ack};
  r.ack.set_round_trip_s(now_s - e.forwarded_s);
  if (!e.acked) {
    ++delivered_;
    last_round_trip_s_ = now_s - e.forwarded_s;
  }
  e.acked = true;
  e.last_ack_s = now_s;
  if (msg::is_final(ack.result())) {
    remember(r.ack, now_s);
    pending_.erase(it);
  }
  return r;
}

std::vector<CommandRelay::Reply> CommandRelay::expire(double now_s) {
  std::vector<Reply> out;
  for (auto it = pending_.begin(); it != pending_.end();) {
    Entry& e = it->second;
    if (now_s - e.last_ack_s <= config_.command_timeout_s) {
      ++it;
      continue;
    }
    if (!e.acked) {
      ++failed_;
      out.push_back({e.client, make_gateway_ack(e.command, cmd::RESULT_UNKNOWN,
                                                "gateway: no ack from the vehicle within " +
                                                    std::to_string(config_.command_timeout_s) +
                                                    " s: it may or may not have run",
                                                now_s)});
      remember(out.back().ack, now_s);
    }
    it = pending_.erase(it);
  }
  while (!answered_order_.empty()) {
    auto a = answered_.find(answered_order_.front());
    if (a != answered_.end() && now_s - a->second.second <= config_.answered_memory_s)
      break;
    if (a != answered_.end())
      answered_.erase(a);
    answered_order_.pop_front();
  }
  return out;
}

}  // namespace triton::gateway
