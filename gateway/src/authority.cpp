#include "triton/gateway/authority.hpp"

#include "triton/gateway/command_relay.hpp"

#include <cmath>
#include <stdexcept>

namespace triton::gateway {

Authority::Authority(AuthorityConfig config) : config_(config) {
  if (!(config_.lapse_s >= 0) || !std::isfinite(config_.lapse_s))
    throw std::invalid_argument("authority lapse_s must be >= 0, got " +
                                std::to_string(config_.lapse_s));
}

std::optional<cmd::Ack> Authority::check(const std::string& who, const cmd::Command& c,
                                         double now_s) {
  update(now_s);
  const bool holds = !holder_.empty() && who == holder_;
  if (holds)
    last_heard_s_ = now_s;
  switch (c.action_case()) {
    case cmd::Command::kRequestControl:
      if (holds)
        return make_gateway_ack(c, cmd::RESULT_DONE, "", now_s);
      if (!holder_.empty()) {
        ++denied_;
        return make_gateway_ack(c, cmd::RESULT_DENIED,
                                "control is held by '" + holder_ + "': ask them to release it",
                                now_s);
      }
      holder_ = who;
      since_s_ = now_s;
      last_heard_s_ = now_s;
      ++changes_;
      return make_gateway_ack(c, cmd::RESULT_DONE, "", now_s);
    case cmd::Command::kReleaseControl:
      if (!holds) {
        ++denied_;
        return make_gateway_ack(c, cmd::RESULT_DENIED,
                                holder_.empty()
                                    ? "nobody holds control"
                                    : "control is held by '" + holder_ + "', not by '" + who + "'",
                                now_s);
      }
      holder_.clear();
      ++changes_;
      return make_gateway_ack(c, cmd::RESULT_DONE, "", now_s);
    case cmd::Command::kPing:
      return std::nullopt;  // a link check: anyone may ping
    case cmd::Command::kAbort:
      // An emergency stop: any station may send it at any time, in control or not.
      if (!holds) {
        ++emergency_aborts_;
        last_abort_by_ = who;
      }
      return std::nullopt;
    default:
      break;
  }
  if (holds)
    return std::nullopt;
  if (!holder_.empty()) {
    ++denied_;
    return make_gateway_ack(c, cmd::RESULT_DENIED,
                            "'" + who + "' is watching: control is held by '" + holder_ + "'",
                            now_s);
  }
  if (config_.require_control) {
    ++denied_;
    return make_gateway_ack(c, cmd::RESULT_DENIED, "nobody holds control: request control first",
                            now_s);
  }
  return std::nullopt;
}

bool Authority::update(double now_s) {
  if (holder_.empty() || config_.lapse_s <= 0 || now_s - last_heard_s_ <= config_.lapse_s)
    return false;
  holder_.clear();
  ++changes_;
  return true;
}

cmd::ControlState Authority::state(double stamp_offset_s) const {
  cmd::ControlState s;
  s.set_holder(holder_);
  s.set_since_s(holder_.empty() ? 0 : since_s_ + stamp_offset_s);
  s.set_required(config_.require_control);
  s.set_lapse_s(config_.lapse_s);
  return s;
}

}  // namespace triton::gateway
