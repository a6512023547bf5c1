// Node-side helper for the vehicle shell (it owns a TCP connection, so it is
// not a component): the vehicle modem over TCP (acoustic::ModemDriver) in
// front of link::AcousticEndpoint, with the verifier's counter kept in a file.
// The shell calls poll() from its loop and routes what comes out exactly as
// tether commands and hw.usbl fixes:
//   VehicleAcousticPort port(cfg);                      // VehicleLinkConfig
//   loop.every_wall(0.01, [&](double) { port.poll(now, {pace, wall}, on_command, on_usbl); });
//   on_command(c) -> executive ack -> port.ack(ack, pace);
//   every cfg.status_period_s: port.status({mission, nav, panel, health}, pace);
//   failsafe: port.last_heard_s() with the tether's last-heard time.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "triton/acoustic/at_driver.hpp"
#include "triton/config/acoustic.pb.h"
#include "triton/link/acoustic_endpoint.hpp"
#include "triton/tcp.hpp"

namespace triton::link {

class VehicleAcousticPort {
 public:
  // Loads the keys (acoustic.auth.vehicle_key_file, surface_key_file) and the counters
  // (state_path). Throws on a bad key or a state file that is there but unreadable (it names
  // the file).
  explicit VehicleAcousticPort(const config::VehicleLinkConfig& cfg);
  VehicleAcousticPort(const VehicleAcousticPort&) = delete;
  VehicleAcousticPort& operator=(const VehicleAcousticPort&) = delete;

  using OnCommand = std::function<void(const cmd::Command&)>;
  using OnUsbl = std::function<void(const hw::UsblFix&)>;
  // Connect (retried every second), read the modem, hand on commands and fixes,
  // send one queued frame when the modem is free. `now_s`: the vehicle's clock
  // (simulated or wall; last_heard_s() is on it); `t`: the queue's pacing clock and the wall
  // clock, the gateway's time base for the seals and the commands' age check.
  void poll(double now_s, acoustic::LinkClock t, const OnCommand& on_command,
            const OnUsbl& on_usbl);
  bool ack(const cmd::Ack& a, double pace_s) { return endpoint_.ack(a, pace_s); }
  bool status(const acoustic::VehicleStatus& s, double pace_s) {
    return endpoint_.status(s, pace_s);
  }

  bool connected() const { return modem_.connected(); }
  double last_heard_s() const { return last_heard_s_; }  // any authentic frame from the surface
  // Writes of state_path that failed (the counter then survives no restart), count.
  std::uint64_t state_write_failures() const { return state_write_failures_; }
  const AcousticEndpoint& endpoint() const { return endpoint_; }
  const acoustic::ModemDriver& driver() const { return driver_; }

 private:
  config::VehicleLinkConfig cfg_;
  AcousticEndpoint endpoint_;
  acoustic::ModemDriver driver_;
  tcp::DeviceStream modem_;
  double last_heard_s_ = 0;
  std::uint64_t state_write_failures_ = 0;
  EndpointState saved_;  // what state_path holds
  std::string in_;

  void save_state();
};

}  // namespace triton::link
