#include "triton/link/acoustic_port.hpp"

#include <cstdint>
#include <stdexcept>

#include "triton/acoustic/auth.hpp"
#include "triton/clock.hpp"
#include "triton/state_file.hpp"
#include "triton/tcp.hpp"

namespace triton::link {
namespace {

// "accepted reserved" (zeros without a file). A file that is there but does not hold two
// 48-bit numbers stops the start: starting at 0 would take recorded frames again.
EndpointState load_state(const std::string& path) {
  if (path.empty())
    return {};
  const auto n = read_state_numbers(path, 2);
  if (!n)
    return {};
  for (const auto v : *n)
    if (v > acoustic::kCounterMax)
      throw std::runtime_error(path + ": acoustic counter " + std::to_string(v) +
                               " does not fit 48 bits");
  return {(*n)[0], (*n)[1]};
}

}  // namespace

VehicleAcousticPort::VehicleAcousticPort(const config::VehicleLinkConfig& cfg)
    : cfg_(cfg),
      endpoint_(cfg.acoustic(), acoustic::load_key_file(cfg.acoustic().auth().vehicle_key_file()),
                acoustic::load_key_file(cfg.acoustic().auth().surface_key_file()), {"gateway"},
                load_state(cfg.state_path())),
      driver_(cfg.acoustic().emulator().surface_address()),
      modem_(cfg.modem_connect(), "acoustic modem"),
      saved_(endpoint_.state()) {}

void VehicleAcousticPort::save_state() {
  const EndpointState now = endpoint_.state();
  if (cfg_.state_path().empty() || now == saved_)
    return;
  if (write_state_numbers(cfg_.state_path(), {now.last_accepted, now.counter_reserved}))
    saved_ = now;
  else
    ++state_write_failures_;
}

void VehicleAcousticPort::poll(double now_s, acoustic::LinkClock t, const OnCommand& on_command,
                               const OnUsbl& on_usbl) {
  const double mono = monotonic_s();
  in_.clear();
  bool dropped = false;
  if (!modem_.pump(mono, &in_, &dropped)) {
    if (dropped)
      driver_.reset();
    return;
  }
  for (const auto& e : driver_.feed(in_.data(), in_.size())) {
    if (e.kind != acoustic::ModemDriver::Event::Kind::kReceived)
      continue;
    auto r = endpoint_.on_frame(e.payload, e.peer, now_s, t);
    if (r.verify != acoustic::VerifyResult::kAccepted)
      continue;  // counted by the endpoint; a forged frame is not the surface being heard
    last_heard_s_ = now_s;
    save_state();
    if (r.usbl && on_usbl)
      on_usbl(*r.usbl);
    if (r.command && on_command)
      on_command(*r.command);
  }
  if (!driver_.busy(mono)) {
    auto f = driver_.take_refused();
    if (!f) {
      f = endpoint_.next_frame(t);
      save_state();  // a moved reservation is on the disk before the frame leaves
    }
    if (f) {
      if (!modem_.write(driver_.send(*f, true, mono)))
        driver_.reset();
    }
  }
}

}  // namespace triton::link
