// triton-modem-emu: the acoustic channel between a surface and a vehicle modem
// as a process. Each end is a TCP server speaking the Evologics S2C AT subset
// (AT*SENDIM in; OK/ERROR, RECVIM, DELIVEREDIM, FAILEDIM out; docs/acoustic.md),
// so the gateway's modem driver talks to it exactly as to a real modem. The
// water is acoustic::ModemEmulator (bit rate, propagation delay from the range,
// loss vs range and noise, half-duplex, modem acks with retries, duplicates);
// the range is taken from the simulator's ground truth (sim.truth) or fixed.
#include <zmq.hpp>

#include <array>
#include <cerrno>
#include <cmath>
#include <iostream>

#include "triton/acoustic/at_driver.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/clock.hpp"
#include "triton/config/acoustic.pb.h"
#include "triton/msg/pubsub.hpp"
#include "triton/node.hpp"
#include "triton/shutdown.hpp"
#include "triton/sim.pb.h"
#include "triton/tcp.hpp"

namespace {

constexpr const char* kUsage = R"(usage: triton-modem-emu [--config FILE] [--set FIELD=VALUE]...

The acoustic modem emulator. Config schema: triton.config.ModemEmuNodeConfig in
proto/triton/config/acoustic.proto, e.g.
  --set surface_listen=tcp://127.0.0.1:6100 --set vehicle_listen=tcp://127.0.0.1:6101
  --set truth_connect=tcp://127.0.0.1:5502    (range from the simulator; else range_m)
  --set range_m=500 --set emulator.bit_rate_bps=1000 --set emulator.seed=7
)";

using triton::acoustic::ModemNode;

struct End {
  const char* name = "";
  ModemNode node = ModemNode::kSurface;
  int listen_fd = -1;
  int fd = -1;
  triton::acoustic::AtFramer framer;
  std::uint64_t lines = 0;
};

int run(const triton::NodeArgs& args) {
  using namespace triton;
  config::ModemEmuNodeConfig cfg;
  load_node_config(args, &cfg);
  reject_unexpected_args(args);
  install_shutdown_handlers();
  acoustic::ModemEmulator emu(cfg.emulator());
  std::array<End, 2> ends;
  ends[0].name = "surface";
  ends[0].node = ModemNode::kSurface;
  ends[1].name = "vehicle";
  ends[1].node = ModemNode::kVehicle;
  ends[0].listen_fd = tcp::listen(cfg.surface_listen());
  ends[1].listen_fd = tcp::listen(cfg.vehicle_listen());

  zmq::context_t ctx(1);
  msg::Subscriber truth(ctx);
  double range_m = cfg.range_m();
  bool have_truth = false;
  if (!cfg.truth_connect().empty()) {
    static constexpr msg::Topic<sim::GroundTruth> kTruth{"sim.truth"};
    truth.on(kTruth, [&](const sim::GroundTruth& g) {
      const auto& p = g.t_w_b().p_m();
      range_m = std::sqrt(std::pow(p.x() - cfg.surface_n_m(), 2) +
                          std::pow(p.y() - cfg.surface_e_m(), 2) +
                          std::pow(p.z() - cfg.surface_d_m(), 2));
      have_truth = true;
    });
    truth.connect(cfg.truth_connect());
  }
  std::cerr << "triton-modem-emu: surface modem " << emu.address(ModemNode::kSurface) << " on "
            << cfg.surface_listen() << ", vehicle modem " << emu.address(ModemNode::kVehicle)
            << " on " << cfg.vehicle_listen() << "; " << cfg.emulator().bit_rate_bps()
            << " bit/s, range "
            << (cfg.truth_connect().empty() ? std::to_string(cfg.range_m()) + " m (fixed)"
                                            : "from " + cfg.truth_connect())
            << std::endl;

  const double t0 = monotonic_s();
  auto now = [&] { return monotonic_s() - t0; };
  auto write = [&](End& e, const std::string& line) {
    if (e.fd >= 0 && !tcp::write_all(e.fd, line + "\r\n")) {
      tcp::close(e.fd);
      e.fd = -1;
    }
  };
  auto handle_line = [&](End& e, const std::string& line) {
    ++e.lines;
    if (auto m = acoustic::parse_sendim(line)) {
      switch (emu.send(e.node, m->data, m->ack, now())) {
        case acoustic::SendResult::kOk:
          write(e, "OK");
          break;
        case acoustic::SendResult::kBusy:
          write(e, "ERROR BUSY");
          break;
        case acoustic::SendResult::kTooLong:
        case acoustic::SendResult::kEmpty:
          write(e, "ERROR WRONG FORMAT");
          break;
      }
    } else if (line.rfind("AT", 0) == 0 && line.rfind("AT*SENDIM", 0) != 0) {
      write(e, "OK");  // other AT commands (settings queries) are accepted and ignored
    } else {
      write(e, "ERROR WRONG FORMAT");
    }
  };

  std::string buf;
  while (!shutdown_requested()) {
    std::vector<zmq::pollitem_t> items;
    for (auto& e : ends) {
      items.push_back({nullptr, e.listen_fd, ZMQ_POLLIN, 0});
      items.push_back({nullptr, e.fd, static_cast<short>(e.fd >= 0 ? ZMQ_POLLIN : 0), 0});
    }
    if (!cfg.truth_connect().empty())
      items.push_back({truth.socket().handle(), 0, ZMQ_POLLIN, 0});
    try {
      zmq::poll(items.data(), items.size(),
                std::chrono::milliseconds(static_cast<long>(cfg.step_s() * 1000.0 + 0.5)));
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR)
        throw;
      continue;  // a signal: the loop condition decides
    }
    for (std::size_t i = 0; i < ends.size(); ++i) {
      End& e = ends[i];
      if ((items[2 * i].revents & ZMQ_POLLIN) != 0) {
        const int fd = tcp::accept(e.listen_fd);
        if (fd >= 0) {
          tcp::close(e.fd);  // one host per modem: a new connection replaces the old
          e.fd = fd;
          e.framer = acoustic::AtFramer();
          std::cerr << "triton-modem-emu: " << e.name << " host connected" << std::endl;
        }
      }
      if (e.fd >= 0 && (items[2 * i + 1].revents & ZMQ_POLLIN) != 0) {
        buf.clear();
        const long n = tcp::read_some(e.fd, &buf);
        e.framer.feed(buf.data(), buf.size());
        while (auto line = e.framer.next())
          handle_line(e, *line);
        if (n == 0 || n == -2) {
          std::cerr << "triton-modem-emu: " << e.name << " host disconnected" << std::endl;
          tcp::close(e.fd);
          e.fd = -1;
        }
      }
    }
    if (!cfg.truth_connect().empty())
      truth.dispatch_pending();
    for (const auto& ev : emu.update(now(), range_m, cfg.noise())) {
      End& e = ends[static_cast<int>(ev.node)];
      switch (ev.kind) {
        case acoustic::ModemEvent::Kind::kReceived: {
          acoustic::RecvIm r;
          r.src = ev.peer;
          r.dest = emu.address(ev.node);
          r.ack = true;
          r.duration_us = static_cast<std::uint32_t>(emu.frame_duration_s(ev.payload.size()) * 1e6);
          r.rssi_db = -60;
          r.integrity = 150;
          r.data = ev.payload;
          write(e, acoustic::format_recvim(r));
          break;
        }
        case acoustic::ModemEvent::Kind::kDelivered:
          write(e, acoustic::format_deliveredim(ev.peer));
          break;
        case acoustic::ModemEvent::Kind::kFailed:
          write(e, acoustic::format_failedim(ev.peer));
          break;
      }
    }
  }
  const auto& c = emu.counts();
  std::cerr << "triton-modem-emu: stopping; frames sent " << c.frames_sent << " (lost "
            << c.frames_lost << "), acks " << c.acks_sent << " (lost " << c.acks_lost
            << "), delivered " << c.delivered << ", failed " << c.failed << ", received "
            << c.received << (have_truth ? "" : ", range fixed") << std::endl;
  for (auto& e : ends) {
    tcp::close(e.fd);
    tcp::close(e.listen_fd);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return triton::node_main(argc, argv, "triton-modem-emu", kUsage, run);
}
