#include "triton/link/acoustic_port.hpp"

#include <cstdint>
#include <stdexcept>

#include "triton/acoustic/auth.hpp"
#include "triton/clock.hpp"
#include "triton/state_file.hpp"
#include "triton/tcp.hpp"

namespace triton::link {
namespace {

// The verifier's last accepted counter (0 without a file). A file that is there but does not
// hold one 32-bit number stops the start: starting at 0 would take recorded frames again.
std::uint32_t load_counter(const std::string& path) {
  if (path.empty())
    return 0;
  const auto n = read_state_numbers(path, 1);
  if (!n)
    return 0;
  if ((*n)[0] > UINT32_MAX)
    throw std::runtime_error(path + ": acoustic counter " + std::to_string((*n)[0]) +
                             " does not fit 32 bits");
  return static_cast<std::uint32_t>((*n)[0]);
}

}  // namespace

VehicleAcousticPort::VehicleAcousticPort(const config::VehicleLinkConfig& cfg)
    : cfg_(cfg),
      endpoint_(cfg.acoustic(), acoustic::load_key_file(cfg.acoustic().auth().key_file()),
                {"gateway"}, load_counter(cfg.state_path())),
      driver_(cfg.acoustic().emulator().surface_address()) {}

VehicleAcousticPort::~VehicleAcousticPort() {
  tcp::close(fd_);
}

void VehicleAcousticPort::poll(double now_s, double wall_s, const OnCommand& on_command,
                               const OnUsbl& on_usbl) {
  const double mono = monotonic_s();
  if (fd_ < 0) {
    if (mono < next_try_s_)
      return;
    next_try_s_ = mono + 1.0;
    fd_ = tcp::connect(cfg_.modem_connect());
    connected_ = false;
    return;
  }
  if (!connected_) {
    const int r = tcp::connect_result(fd_);
    if (r < 0) {
      tcp::close(fd_);
      fd_ = -1;
    }
    if (r <= 0)
      return;
    connected_ = true;
  }
  in_.clear();
  const long n = tcp::read_some(fd_, &in_);
  for (const auto& e : driver_.feed(in_.data(), in_.size())) {
    if (e.kind != acoustic::ModemDriver::Event::Kind::kReceived)
      continue;
    last_heard_s_ = now_s;
    const std::uint32_t before = endpoint_.last_counter();
    auto r = endpoint_.on_frame(e.payload, now_s, wall_s);
    if (endpoint_.last_counter() != before && !cfg_.state_path().empty() &&
        !write_state_numbers(cfg_.state_path(), {endpoint_.last_counter()}))
      ++state_write_failures_;
    if (r.usbl && on_usbl)
      on_usbl(*r.usbl);
    if (r.command && on_command)
      on_command(*r.command);
  }
  if (n == 0 || n == -2) {
    tcp::close(fd_);
    fd_ = -1;
    connected_ = false;
    driver_.reset();
    return;
  }
  if (!driver_.busy(mono)) {
    auto f = driver_.take_refused();
    if (!f)
      f = endpoint_.next_frame(now_s);
    if (f) {
      if (!tcp::write_all(fd_, driver_.send(*f, true, mono), 200))
        driver_.reset();
    }
  }
}

}  // namespace triton::link
