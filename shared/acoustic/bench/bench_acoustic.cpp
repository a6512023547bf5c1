// bench-acoustic: (1) encode/decode cost of each acoustic frame, printed beside a baseline
// measured in the same run (protobuf SerializeToString/ParseFromString of the same messages)
// as a ratio, with the sizes; (2) acoustic goodput (unique payload bits delivered per second)
// as a fraction of the configured bit rate, the physical limit, under 0 % and 30 % frame loss,
// from the modem emulator in simulated time. Usage: bench-acoustic [--bin-dir DIR] (ignored).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/codec.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/bench.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {

volatile std::size_t g_sink = 0;

using triton::bench::ns_per_call;

VehicleStatus sample_status() {
  VehicleStatus s;
  s.mission.set_phase(telemetry::PHASE_DOCK_APPROACH);
  s.mission.set_phase_attempt(1);
  s.mission.set_time_in_phase_s(42.0);
  s.mission.set_mission_time_s(1234.0);
  s.nav.mutable_header()->set_stamp_s(1000.25);
  s.nav.set_initialised(true);
  s.nav.mutable_p_w_b_m()->set_x(12.5);
  s.nav.mutable_p_w_b_m()->set_y(-3.25);
  s.nav.mutable_p_w_b_m()->set_z(8.0);
  s.nav.set_yaw_rad(0.5);
  for (int i = 0; i < 36; ++i)
    s.nav.add_covariance(i % 7 == 0 ? 0.04 : 0.001);
  s.panel.set_initialised(true);
  s.panel.mutable_p_w_p_m()->set_x(20.0);
  s.panel.mutable_p_w_p_m()->set_z(10.0);
  for (int i = 0; i < 36; ++i)
    s.panel.add_covariance(i % 7 == 0 ? 0.01 : 0.001);
  return s;
}

struct Row {
  const char* name;
  double enc_ns, dec_ns, pb_enc_ns, pb_dec_ns;
  std::size_t bytes, pb_bytes;
};

void print_row(const Row& r) {
  std::printf(
      "  %-10s encode %7.1f ns (%.2fx protobuf %7.1f)  decode %7.1f ns (%.2fx protobuf "
      "%7.1f)  %2zu B vs protobuf %3zu B\n",
      r.name, r.enc_ns, r.enc_ns / r.pb_enc_ns, r.pb_enc_ns, r.dec_ns, r.dec_ns / r.pb_dec_ns,
      r.pb_dec_ns, r.bytes, r.pb_bytes);
}

template <class EncodeF, class DecodeF>
Row measure(const char* name, const google::protobuf::Message& pb, EncodeF enc, DecodeF dec,
            int n) {
  Row r{name, 0, 0, 0, 0, 0, 0};
  Bytes frame;
  enc(&frame);
  r.bytes = frame.size();
  std::string wire;
  pb.SerializeToString(&wire);
  r.pb_bytes = wire.size();
  std::unique_ptr<google::protobuf::Message> parsed(pb.New());
  r.pb_enc_ns = ns_per_call(
      [&](int) {
        std::string s;
        pb.SerializeToString(&s);
        g_sink = g_sink + s.size();
      },
      n);
  r.pb_dec_ns = ns_per_call(
      [&](int) {
        parsed->ParseFromString(wire);
        g_sink = g_sink + 1;
      },
      n);
  r.enc_ns = ns_per_call(
      [&](int) {
        Bytes b;
        enc(&b);
        g_sink = g_sink + b.size();
      },
      n);
  r.dec_ns = ns_per_call(
      [&](int) {
        dec(frame);
        g_sink = g_sink + 1;
      },
      n);
  return r;
}

// Back-to-back 64-byte instant messages with modem acks for `duration_s` of simulated time.
double goodput_fraction(double loss, double range_m, double duration_s, std::uint64_t* frames) {
  config::ModemEmulatorConfig cfg;  // schema defaults: 1000 bit/s, 64 bit overhead, 1500 m/s
  cfg.set_base_loss(loss);
  cfg.set_loss_per_km(0);
  cfg.set_loss_per_noise(0);
  cfg.set_seed(11);
  ModemEmulator m(cfg);
  std::set<std::uint32_t> unique;
  std::uint32_t next = 0;
  std::uint64_t unique_bytes = 0;
  for (double t = 0; t <= duration_s; t += 0.01) {
    if (!m.busy(ModemNode::kSurface)) {
      Bytes p(64, 0);
      for (int i = 0; i < 4; ++i)
        p[static_cast<std::size_t>(i)] = (next >> (8 * i)) & 0xFF;
      m.send(ModemNode::kSurface, p, true, t);
      ++next;
    }
    for (const auto& e : m.update(t, range_m)) {
      if (e.kind != ModemEvent::Kind::kReceived)
        continue;
      const std::uint32_t id = e.payload[0] | (e.payload[1] << 8) | (e.payload[2] << 16) |
                               (static_cast<std::uint32_t>(e.payload[3]) << 24);
      if (unique.insert(id).second)
        unique_bytes += e.payload.size();
    }
  }
  *frames = m.counts().frames_sent;
  return static_cast<double>(unique_bytes) * 8.0 / duration_s / cfg.bit_rate_bps();
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bin-dir" && i + 1 < argc) {
      ++i;
    } else if (a.rfind("--bin-dir=", 0) != 0) {
      std::fprintf(stderr, "usage: bench-acoustic [--bin-dir DIR]\n");
      return 2;
    }
  }
  const int n = 20000;
  const IssuerTable issuers{"gateway", "operator"};
  const Bytes key(32, 0x42);
  std::printf("bench-acoustic (best of 5 x %d calls; baseline = protobuf of the same message)\n",
              n);

  const VehicleStatus st = sample_status();
  Row r = measure(
      "status", st.nav, [&](Bytes* b) { encode_status(st, b); },
      [&](const Bytes& b) {
        VehicleStatus d;
        decode_status(b, 1000.0, &d);
      },
      n);
  {  // the baseline must cover all three messages: add mission and panel
    std::string w1, w2;
    st.mission.SerializeToString(&w1);
    st.panel.SerializeToString(&w2);
    telemetry::MissionStatus m2;
    telemetry::PanelEstimate p2;
    r.pb_bytes += w1.size() + w2.size();
    r.pb_enc_ns += ns_per_call(
        [&](int) {
          std::string a, b;
          st.mission.SerializeToString(&a);
          st.panel.SerializeToString(&b);
          g_sink = g_sink + a.size() + b.size();
        },
        n);
    r.pb_dec_ns += ns_per_call(
        [&](int) {
          m2.ParseFromString(w1);
          p2.ParseFromString(w2);
          g_sink = g_sink + 1;
        },
        n);
  }
  print_row(r);

  hw::UsblFix fix;
  fix.mutable_header()->set_stamp_s(2000.125);
  fix.set_transponder_id(3);
  fix.set_role(hw::TRANSPONDER_PANEL);
  fix.mutable_p_w_m()->set_x(100.0);
  fix.mutable_p_w_m()->set_y(-50.0);
  fix.mutable_p_w_m()->set_z(30.0);
  fix.set_sigma_m(0.5);
  print_row(measure(
      "usbl_fix", fix, [&](Bytes* b) { encode_usbl_fix(fix, b); },
      [&](const Bytes& b) {
        hw::UsblFix d;
        decode_usbl_fix(b, 2000.0, &d);
      },
      n));

  cmd::Command c;
  c.set_command_id("operator#7");
  c.set_issuer("operator");
  c.set_sequence(7);
  c.set_issued_s(500.0);
  c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(1.0);
  c.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
  print_row(measure(
      "command", c, [&](Bytes* b) { encode_command(c, issuers, b); },
      [&](const Bytes& b) {
        cmd::Command d;
        decode_command(b, issuers, 500.0, &d);
      },
      n));

  cmd::Ack a;
  a.set_command_id("operator#7");
  a.set_issuer("operator");
  a.set_sequence(7);
  a.set_result(cmd::RESULT_ACCEPTED);
  a.mutable_header()->set_stamp_s(501.0);
  print_row(measure(
      "ack", a, [&](Bytes* b) { encode_ack(a, issuers, b); },
      [&](const Bytes& b) {
        cmd::Ack d;
        decode_ack(b, issuers, 501.0, &d);
      },
      n));

  {  // the seal every frame carries on the air: 48-bit counter + 48-bit HMAC-SHA256 tag
    Bytes body;
    encode_command(c, issuers, &body);
    FrameSealer sealer(key, 1, 2);
    double wall = 1.8e9;
    const double seal_ns = ns_per_call(
        [&](int) {
          wall += 0.001;
          g_sink = g_sink + sealer.seal(body, wall)->size();
        },
        n);
    std::vector<Bytes> sealed;
    FrameSealer sealer2(key, 1, 2);
    for (int i = 0; i < 5 * n + 1; ++i)
      sealed.push_back(*sealer2.seal(body, 1.8e9 + 0.001 * i));
    FrameOpener opener(config::AcousticAuthConfig{}, key, 1, 2);
    std::size_t next = 0;
    Bytes out;
    const double open_ns = ns_per_call(
        [&](int) {
          g_sink = g_sink + static_cast<int>(opener.open(sealed[next++ % sealed.size()], 1,
                                                         1.8e9 + 0.001 * n, &out));
        },
        n);
    std::printf(
        "  seal       %7.1f ns per frame, open %7.1f ns (HMAC-SHA256, key schedule precomputed; "
        "+%zu B per frame)\n",
        seal_ns, open_ns, kSealBytes);
  }

  std::printf(
      "acoustic goodput, emulator in simulated time (1000 bit/s, 64-bit frame overhead, "
      "64-byte messages with modem ack, 3600 s)\n");
  for (double range : {100.0, 500.0}) {
    for (double loss : {0.0, 0.3}) {
      std::uint64_t frames = 0;
      const double g = goodput_fraction(loss, range, 3600.0, &frames);
      std::printf("  range %4.0f m, loss %2.0f %%: goodput %.3f of the bit rate (%llu frames)\n",
                  range, loss * 100, g, static_cast<unsigned long long>(frames));
    }
  }
  return 0;
}
