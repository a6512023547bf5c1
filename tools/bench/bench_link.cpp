// bench-link: the surface links (acoustic and tether), with their physical baselines.
//  1. Acoustic end-to-end latency (simulated time, the real components:
//     gateway::SurfaceAcousticLink -> ModemEmulator -> link::AcousticEndpoint
//     and back) of a status update (vehicle queues it -> console has it) and of
//     an abort (console submits -> vehicle executes; and -> ack at the console),
//     at 100 m and 500 m, default loss model, beside the physical minimum
//     (time on air + propagation) as a ratio. The vehicle sends a status every
//     5 s, so an abort may wait for the half-duplex channel.
//  2. Tether telemetry throughput through the real triton-gateway process with
//     camera frames (64 kB) at 10 Hz beside nav messages as fast as the
//     publisher goes, beside the same publisher -> subscriber without the gateway.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/clock.hpp"
#include "triton/config.hpp"
#include "triton/gateway/acoustic_link.hpp"
#include "triton/link/acoustic_endpoint.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/process.hpp"

using namespace triton;
using acoustic::ModemNode;

namespace {

// The bench runs in simulated time: one time for both of a link end's clocks.
acoustic::LinkClock at(double t_s) {
  return acoustic::LinkClock::both(t_s);
}

double pct(std::vector<double> v, double p) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

struct Latency {
  std::vector<double> status_s, abort_exec_s, abort_ack_s;
};

Latency acoustic_latency(double range_m, std::uint64_t seed) {
  auto cfg = triton::config::parse<config::AcousticConfig>("", "bench");
  cfg.mutable_emulator()->set_seed(seed);
  const acoustic::Bytes surface_key(32, 0x42), vehicle_key(32, 0x43);
  acoustic::ModemEmulator modem(cfg.emulator());
  gateway::SurfaceAcousticLink surface(cfg, surface_key, vehicle_key, {});
  link::AcousticEndpoint vehicle(cfg, vehicle_key, surface_key, {gateway::kAcousticIssuer});
  Latency out;
  std::mt19937_64 rng(seed);
  const double dt = 0.005;
  double next_status = 0;
  double next_abort = 7;
  std::vector<double> status_queued;  // stamps of status frames queued by the vehicle
  double abort_sent = -1;
  for (double t = 0; t < 1800; t += dt) {
    gateway::SurfaceAcousticLink::Output o;
    if (t >= next_status) {
      acoustic::VehicleStatus s;
      s.mission.set_phase(telemetry::PHASE_APPROACH);
      s.nav.mutable_header()->set_stamp_s(t);
      vehicle.status(s, t);
      next_status = t + 5;
    }
    if (t >= next_abort && abort_sent < 0) {
      cmd::Command c;
      // A new id each time: the link carries one (issuer, id) once, and answers a reuse of an
      // id from memory.
      c.set_command_id("abort-" + std::to_string(out.abort_ack_s.size() + 1));
      c.set_issuer("operator");
      c.mutable_abort();
      std::string why;
      surface.submit("console", c, at(t), &why);
      abort_sent = t;
    }
    if (!modem.busy(ModemNode::kSurface)) {
      if (auto f = surface.next_frame(at(t), &o))
        modem.send(ModemNode::kSurface, *f, true, t);
    }
    if (!modem.busy(ModemNode::kVehicle)) {
      if (auto f = vehicle.next_frame(at(t)))
        modem.send(ModemNode::kVehicle, *f, true, t);
    }
    for (const auto& e : modem.update(t, range_m)) {
      if (e.kind != acoustic::ModemEvent::Kind::kReceived)
        continue;
      if (e.node == ModemNode::kSurface) {
        surface.on_frame(e.payload, e.peer, at(t), &o, t);
      } else {
        auto r = vehicle.on_frame(e.payload, e.peer, t, at(t));
        if (r.command) {
          out.abort_exec_s.push_back(t - abort_sent);
          cmd::Ack a;
          a.set_sequence(r.command->sequence());
          a.set_issuer(r.command->issuer());
          a.set_result(cmd::RESULT_ACCEPTED);
          vehicle.ack(a, t);
        }
      }
    }
    for (const auto& s : o.status)
      out.status_s.push_back(t - s.nav.header().stamp_s());
    for (const auto& a : o.acks) {
      if (a.ack.result() == cmd::RESULT_ACCEPTED) {
        out.abort_ack_s.push_back(t - abort_sent);
        abort_sent = -1;
        next_abort = t + std::uniform_real_distribution<double>(5, 15)(rng);
      }
    }
  }
  return out;
}

std::string ep() {
  return "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
}

// A nav state with its full covariance, as the vehicle sends it.
std::string nav_message() {
  telemetry::NavState nav;
  nav.mutable_header()->set_stamp_s(1.7e9);
  nav.mutable_p_w_b_m()->set_x(1.0);
  for (int i = 0; i < 36; ++i)
    nav.add_covariance(0.01 * i);
  return nav.SerializeAsString();
}

struct Throughput {
  double msgs_per_s = 0;
  double mbytes_per_s = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_received = 0;
  std::uint64_t nav_sent = 0;
  std::uint64_t received = 0;
};

// Publisher at `pub_ep` (bound here) -> [gateway] -> subscriber at `sub_ep`.
Throughput tether(const std::string& pub_ep, const std::string& sub_ep, double seconds,
                  double nav_hz) {
  zmq::context_t ctx(1);
  msg::Publisher pub(ctx, pub_ep, msg::Mode::kBind, 100000);
  // The console on its own thread, as a real one would be.
  std::atomic<std::uint64_t> n{0};
  std::atomic<std::uint64_t> bytes{0};
  std::atomic<std::uint64_t> frames{0};
  std::atomic<bool> warm{false};
  std::atomic<bool> stop{false};
  std::thread console([&] {
    msg::Subscriber sub(ctx, 100000);
    sub.on_any([&](std::string_view topic, std::string_view payload) {
      if (topic == msg::topics::kHeartbeat.name || topic == msg::topics::kLinkStatus.name ||
          topic == msg::topics::kAuthority.name)
        return;
      warm = true;
      ++n;
      bytes += payload.size();
      frames += topic == msg::topics::kCameraFrame.name ? 1 : 0;
    });
    sub.connect(sub_ep);
    while (!stop)
      sub.poll(std::chrono::milliseconds(10));
  });
  telemetry::Heartbeat hb;
  hb.set_process("triton-vehicle");
  hb.set_period_s(0.1);
  const std::string nav_bytes = nav_message();
  telemetry::CameraFrame frame;
  frame.set_width_px(640);
  frame.set_height_px(480);
  frame.set_jpeg(std::string(65536, 'j'));
  const std::string frame_bytes = frame.SerializeAsString();
  const double warm_deadline = monotonic_s() + 10;
  while (!warm && monotonic_s() < warm_deadline) {
    pub.publish(msg::topics::kHeartbeat, hb);
    pub.send_raw(msg::topics::kNavState.name, nav_bytes);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // bench warm-up only
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  n = 0;
  bytes = 0;
  frames = 0;
  std::uint64_t frames_sent = 0;
  std::uint64_t nav_sent = 0;
  const double t0 = monotonic_s();
  double next_frame = t0;
  double next_hb = t0;
  while (monotonic_s() - t0 < seconds) {
    const double now = monotonic_s();
    if (now >= next_frame) {
      pub.send_raw(msg::topics::kCameraFrame.name, frame_bytes);
      ++frames_sent;
      next_frame += 0.1;
    }
    if (now >= next_hb) {
      pub.publish(msg::topics::kHeartbeat, hb);
      next_hb += 0.1;
    }
    const auto due = static_cast<std::uint64_t>((now - t0) * nav_hz);
    for (std::uint64_t i = nav_sent; i < due; ++i)
      pub.send_raw(msg::topics::kNavState.name, nav_bytes);
    nav_sent = std::max(nav_sent, due);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // drain what is in flight
  const double dt = seconds;                                    // rate over the offered period
  stop = true;
  console.join();
  return {static_cast<double>(n) / dt,
          static_cast<double>(bytes) / dt / 1e6,
          frames_sent,
          frames,
          nav_sent,
          n};
}

}  // namespace

int main(int argc, char** argv) {
  std::string bin_dir = "build/bin";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bin-dir" && i + 1 < argc)
      bin_dir = argv[++i];
    else if (a.rfind("--bin-dir=", 0) == 0)
      bin_dir = a.substr(10);
  }
  const auto cfg = triton::config::parse<config::AcousticConfig>("", "bench");
  acoustic::ModemEmulator probe(cfg.emulator());
  std::printf(
      "bench-link: acoustic latency, 1800 s simulated per range, %g bit/s, default loss "
      "(base %.2f + %.2f/km), status every 5 s, an abort every 5-15 s\n",
      cfg.emulator().bit_rate_bps(), cfg.emulator().base_loss(), cfg.emulator().loss_per_km());
  std::printf("%-8s %-22s %9s %9s %9s %9s\n", "range", "what", "p50 s", "p90 s", "min s",
              "x minimum");
  for (double range : {100.0, 500.0}) {
    const auto l = acoustic_latency(range, 11);
    const double prop = range / cfg.emulator().sound_speed_mps();
    // Every frame on the air carries its 12-byte seal.
    const double status_min =
        probe.frame_duration_s(acoustic::kStatusBytes + acoustic::kSealBytes) + prop;
    const double cmd_min =
        probe.frame_duration_s(acoustic::kCommandBytes + acoustic::kSealBytes) + prop;
    const double ack_min =
        cmd_min + probe.frame_duration_s(acoustic::kAckBytes + acoustic::kSealBytes) + prop;
    auto row = [&](const char* what, const std::vector<double>& v, double minimum) {
      std::printf("%-8.0f %-22s %9.3f %9.3f %9.3f %9.2f   (n=%zu, physical minimum %.3f s)\n",
                  range, what, pct(v, 0.5), pct(v, 0.9), minimum, pct(v, 0.5) / minimum, v.size(),
                  minimum);
    };
    row("status -> console", l.status_s, status_min);
    row("abort -> executed", l.abort_exec_s, cmd_min);
    row("abort -> ack", l.abort_ack_s, ack_min);
  }
  std::fflush(stdout);

  // Tether throughput, direct and through the gateway, same run.
  const double seconds = 3.0;
  const std::string v_tlm = ep();
  const std::string g_tlm = ep();
  Subprocess gw({bin_dir + "/triton-gateway", "--set", "vehicle_telemetry_connect=" + v_tlm,
                 "--set", "vehicle_command_connect=" + ep(), "--set",
                 "client_telemetry_bind=" + g_tlm, "--set", "client_command_bind=" + ep(), "--set",
                 "heartbeat.period_s=0.1", "--set", "client_send_hwm=100000"},
                "/dev/null");
  std::printf(
      "bench-link: tether telemetry, nav messages (%zu B) at an offered rate + 64 kB camera "
      "frames at 10 Hz, %g s each; delivered = received / sent\n",
      nav_message().size(), seconds);
  auto row = [](const char* what, double hz, const Throughput& t) {
    std::printf(
        "  %-8.0f %-22s: %9.0f msg/s %7.1f MB/s; camera frames %llu/%llu; messages "
        "%.4f delivered\n",
        hz, what, t.msgs_per_s, t.mbytes_per_s, static_cast<unsigned long long>(t.frames_received),
        static_cast<unsigned long long>(t.frames_sent),
        static_cast<double>(t.received) /
            static_cast<double>(std::max<std::uint64_t>(1, t.nav_sent + t.frames_sent)));
  };
  for (double hz : {1000.0, 10000.0, 50000.0}) {
    const std::string direct = ep();
    const auto base = tether(direct, direct, seconds, hz);
    const auto through = tether(v_tlm, g_tlm, seconds, hz);
    row("direct PUB -> SUB", hz, base);
    row("through triton-gateway", hz, through);
    std::printf("  %-8.0f gateway / direct: x%.3f msg/s\n", hz,
                through.msgs_per_s / base.msgs_per_s);
  }
  gw.stop();
  return 0;
}
