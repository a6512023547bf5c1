#include <gtest/gtest.h>

#include <map>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/link.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/config.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {

config::ModemEmulatorConfig lossless() {
  return triton::config::parse<config::ModemEmulatorConfig>(
      "bit_rate_bps: 1000 sound_speed_mps: 1500 overhead_bits: 64 ack_duration_s: 0.05 "
      "base_loss: 0 loss_per_km: 0 loss_per_noise: 0 modem_retries: 2 ack_guard_s: 0.1 "
      "surface_address: 1 vehicle_address: 2 seed: 3",
      "test");
}

// Steps the emulator in fixed simulated steps and collects its events.
std::vector<ModemEvent> run(ModemEmulator& m, double from, double to, double range,
                            double noise = 0) {
  std::vector<ModemEvent> all;
  for (double t = from; t <= to + 1e-9; t += 0.01) {
    auto e = m.update(t, range, noise);
    all.insert(all.end(), e.begin(), e.end());
  }
  return all;
}

}  // namespace

TEST(AcousticModem, DeliveryTimeIsFrameTimePlusPropagation) {
  ModemEmulator m(lossless());
  const Bytes p(16, 0xAB);
  ASSERT_EQ(m.send(ModemNode::kSurface, p, true, 0.0), SendResult::kOk);
  EXPECT_EQ(m.send(ModemNode::kSurface, p, true, 0.0), SendResult::kBusy);
  const auto ev = m.update(10.0, 750.0);  // one big step: events carry their own times
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, ModemEvent::Kind::kReceived);
  EXPECT_EQ(ev[0].node, ModemNode::kVehicle);
  EXPECT_EQ(ev[0].peer, 1u);
  EXPECT_EQ(ev[0].payload, p);
  const double frame = (64 + 16 * 8) / 1000.0;
  EXPECT_NEAR(ev[0].time_s, frame + 0.5, 1e-9);
  EXPECT_NEAR(ev[0].propagation_s, 0.5, 1e-9);
  EXPECT_EQ(ev[1].kind, ModemEvent::Kind::kDelivered);
  EXPECT_EQ(ev[1].node, ModemNode::kSurface);
  EXPECT_NEAR(ev[1].time_s, frame + 0.5 + 0.05 + 0.5, 1e-9);
  EXPECT_FALSE(m.busy(ModemNode::kSurface));
  EXPECT_EQ(m.send(ModemNode::kSurface, Bytes(65, 1), true, 10.0), SendResult::kTooLong);
  EXPECT_EQ(m.send(ModemNode::kSurface, Bytes{}, true, 10.0), SendResult::kEmpty);
}

TEST(AcousticModem, HalfDuplexOneFrameInTheWaterAtATime) {
  ModemEmulator m(lossless());
  ASSERT_EQ(m.send(ModemNode::kSurface, Bytes(32, 1), false, 0.0), SendResult::kOk);
  ASSERT_EQ(m.send(ModemNode::kVehicle, Bytes(32, 2), false, 0.0), SendResult::kOk);
  const auto ev = run(m, 0.0, 5.0, 300.0);
  ASSERT_EQ(ev.size(), 2u);
  const double frame = (64 + 32 * 8) / 1000.0;
  const double prop = 0.2;
  // The second frame starts only when the first has fully arrived.
  EXPECT_NEAR(ev[0].time_s, frame + prop, 0.011);
  EXPECT_NEAR(ev[1].time_s, 2 * (frame + prop), 0.021);
  EXPECT_NEAR(m.counts().busy_s, 2 * (frame + prop), 1e-9);
}

TEST(AcousticModem, TotalLossFailsAfterRetriesAndLostAcksCauseDuplicates) {
  auto cfg = lossless();
  cfg.set_base_loss(1.0);
  {
    ModemEmulator m(cfg);
    ASSERT_EQ(m.send(ModemNode::kSurface, Bytes(8, 1), true, 0.0), SendResult::kOk);
    const auto ev = m.update(30.0, 100.0);
    ASSERT_EQ(ev.size(), 1u);
    EXPECT_EQ(ev[0].kind, ModemEvent::Kind::kFailed);
    EXPECT_EQ(ev[0].peer, 2u);
    EXPECT_EQ(m.counts().frames_sent, 3u);  // first try + 2 modem retries
  }
  // Loss grows with range: at 5 km with 0.2/km every frame is lost; at 0 m none is.
  cfg.set_base_loss(0.0);
  cfg.set_loss_per_km(0.2);
  ModemEmulator far(cfg);
  ASSERT_EQ(far.send(ModemNode::kSurface, Bytes(8, 1), true, 0.0), SendResult::kOk);
  EXPECT_EQ(far.update(60.0, 5000.0).at(0).kind, ModemEvent::Kind::kFailed);
  ModemEmulator near(cfg);
  ASSERT_EQ(near.send(ModemNode::kSurface, Bytes(8, 1), true, 0.0), SendResult::kOk);
  EXPECT_EQ(near.update(60.0, 0.0).back().kind, ModemEvent::Kind::kDelivered);
  // Loss grows with noise: noise 1 at 1.0 per unit loses everything, noise 0 nothing.
  cfg.set_loss_per_km(0.0);
  cfg.set_loss_per_noise(1.0);
  ModemEmulator noisy(cfg);
  ASSERT_EQ(noisy.send(ModemNode::kSurface, Bytes(8, 1), true, 0.0), SendResult::kOk);
  EXPECT_EQ(noisy.update(60.0, 100.0, 1.0).at(0).kind, ModemEvent::Kind::kFailed);
  ASSERT_EQ(noisy.send(ModemNode::kSurface, Bytes(8, 1), true, 60.0), SendResult::kOk);
  EXPECT_EQ(noisy.update(120.0, 100.0, 0.0).back().kind, ModemEvent::Kind::kDelivered);
  cfg.set_loss_per_noise(0.0);
  // Moderate loss over many messages: some acks are lost after delivery -> duplicates.
  cfg.set_loss_per_km(0.0);
  cfg.set_base_loss(0.3);
  ModemEmulator m(cfg);
  int received = 0;
  int delivered = 0;
  int failed = 0;
  double t = 0;
  for (int i = 0; i < 300; ++i) {
    ASSERT_EQ(m.send(ModemNode::kSurface, Bytes(8, static_cast<std::uint8_t>(i)), true, t),
              SendResult::kOk);
    while (m.busy(ModemNode::kSurface)) {
      t += 0.05;
      for (const auto& e : m.update(t, 200.0)) {
        received += e.kind == ModemEvent::Kind::kReceived;
        delivered += e.kind == ModemEvent::Kind::kDelivered;
        failed += e.kind == ModemEvent::Kind::kFailed;
      }
    }
  }
  EXPECT_EQ(delivered + failed, 300);
  EXPECT_GT(received, delivered);  // duplicates from lost acks
  EXPECT_GT(m.counts().acks_lost, 0u);
  const double loss = static_cast<double>(m.counts().frames_lost + m.counts().acks_lost) /
                      static_cast<double>(m.counts().frames_sent + m.counts().acks_sent);
  EXPECT_NEAR(loss, 0.3, 0.05);
}

TEST(AcousticModem, ConfigIsValidated) {
  auto cfg = lossless();
  cfg.set_vehicle_address(1);
  EXPECT_THROW(ModemEmulator{cfg}, std::invalid_argument);
}

TEST(AcousticAt, SendImRoundTripWithBinaryData) {
  SendIm m;
  m.dest = 2;
  m.ack = true;
  m.data = {'a', ',', 0x00, 0xFF, '\r', 'z'};
  const std::string line = format_sendim(m);
  EXPECT_EQ(line.substr(0, 18), "AT*SENDIM,6,2,ack,");
  const auto p = parse_sendim(line);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->dest, 2u);
  EXPECT_TRUE(p->ack);
  EXPECT_EQ(p->data, m.data);
  EXPECT_FALSE(parse_sendim("AT*SENDIM,5,2,ack,abc"));                       // length mismatch
  EXPECT_FALSE(parse_sendim("AT*SENDIM,3,2,maybe,abc"));                     // bad flag
  EXPECT_FALSE(parse_sendim("AT*SENDIM,65,2,ack," + std::string(65, 'x')));  // > 64 bytes
  EXPECT_FALSE(parse_sendim("AT*SENDIM,0,2,ack,"));
  EXPECT_FALSE(parse_sendim("AT*SENDIM,,2,ack,a"));
  EXPECT_FALSE(parse_sendim("AT*SENDIM,1,-2,ack,a"));
  m.ack = false;
  EXPECT_EQ(format_sendim(m).substr(0, 20), "AT*SENDIM,6,2,noack,");
}

TEST(AcousticAt, RecvImDeliveredFailedRoundTrip) {
  RecvIm r;
  r.src = 1;
  r.dest = 2;
  r.ack = true;
  r.duration_us = 192000;
  r.rssi_db = -47;
  r.integrity = 188;
  r.velocity_mps = -0.25;
  r.data = {1, 2, ',', 4};
  const std::string line = format_recvim(r);
  EXPECT_EQ(line.substr(0, 41), "RECVIM,4,1,2,ack,192000,-47,188,-0.2500,\x01");
  const auto p = parse_recvim(line);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->src, 1u);
  EXPECT_EQ(p->dest, 2u);
  EXPECT_EQ(p->rssi_db, -47);
  EXPECT_EQ(p->integrity, 188);
  EXPECT_DOUBLE_EQ(p->velocity_mps, -0.25);
  EXPECT_EQ(p->data, r.data);
  EXPECT_FALSE(parse_recvim("RECVIM,4,1,2,ack,192000,-47,188,x,abcd"));
  EXPECT_FALSE(parse_recvim("RECVIM,4,1,2,ack,192000,-47,188,0.1,abc"));
  EXPECT_EQ(format_deliveredim(2), "DELIVEREDIM,2");
  EXPECT_EQ(parse_deliveredim("DELIVEREDIM,2"), 2u);
  EXPECT_EQ(parse_failedim(format_failedim(7)), 7u);
  EXPECT_FALSE(parse_failedim("FAILEDIM,"));
  EXPECT_FALSE(parse_deliveredim("DELIVEREDIM,2,3"));
  EXPECT_FALSE(parse_deliveredim("FAILEDIM,2"));
}

// The acceptance test: commands over a link losing 30 % of its frames (data and acks)
// are each executed exactly once on the vehicle and acknowledged within their TTL, using the
// sealers/openers (both directions), the queues, the retry component, the duplicate filter and
// the emulator.
TEST(AcousticLinkEndToEnd, CommandsDeliveredExactlyOnceWithinTtlAt30PercentLoss) {
  auto mcfg = lossless();
  mcfg.set_base_loss(0.3);
  mcfg.set_modem_retries(1);
  mcfg.set_seed(42);
  const auto lcfg = triton::config::parse<config::AcousticLinkConfig>(
      "command_ttl_s: 60 retry_interval_s: 4", "test");
  config::AcousticAuthConfig acfg;
  const IssuerTable issuers{"gateway"};
  const Bytes surface_key(32, 0x5a), vehicle_key(32, 0x5b);
  const std::uint32_t surface = mcfg.surface_address(), vehicle = mcfg.vehicle_address();

  ModemEmulator modem(mcfg);
  FrameSealer surface_seal(surface_key, surface, vehicle);
  FrameOpener surface_open(acfg, vehicle_key, vehicle, surface);
  CommandRetry retry(lcfg);
  LinkQueue surface_q(lcfg);
  FrameOpener verifier(acfg, surface_key, surface, vehicle);
  FrameSealer vehicle_seal(vehicle_key, vehicle, surface);
  DuplicateFilter dedup(lcfg);
  LinkQueue vehicle_q(lcfg);

  constexpr int kCommands = 40;
  std::map<std::uint32_t, cmd::Command> commands;
  std::map<std::uint32_t, int> executed;
  std::map<std::uint32_t, double> acked_after;
  std::vector<std::uint32_t> failed;
  const double range_m = 500.0;
  double t = 0;
  for (int step = 0; step < 20 * 2600; ++step, t += 0.05) {
    // Surface: a new command every 15 s; every (re)transmission is sealed with a fresh counter
    // as it leaves the queue.
    if (step % 300 == 0 && commands.size() < kCommands) {
      const auto seq = static_cast<std::uint32_t>(commands.size() + 1);
      cmd::Command c;
      c.set_issuer("gateway");
      c.set_sequence(seq);
      c.set_issued_s(t);
      if (seq % 5 == 0) {
        c.mutable_abort();
      } else {
        c.mutable_ping();
      }
      commands[seq] = c;
      ASSERT_TRUE(retry.submit(seq, t));
    }
    const auto due = retry.update(t);
    for (auto seq : due.send) {
      Bytes frame;
      ASSERT_EQ(encode_command(commands[seq], issuers, &frame), CodecStatus::kOk);
      surface_q.push(commands[seq].has_abort() ? Priority::kAbort : Priority::kCommand, frame, t);
    }
    failed.insert(failed.end(), due.failed.begin(), due.failed.end());
    if (!modem.busy(ModemNode::kSurface))
      if (auto f = surface_q.pop(t))
        modem.send(ModemNode::kSurface, *surface_seal.seal(f->bytes, t), true, t);
    if (!modem.busy(ModemNode::kVehicle))
      if (auto f = vehicle_q.pop(t))
        modem.send(ModemNode::kVehicle, *vehicle_seal.seal(f->bytes, t), true, t);
    for (const auto& e : modem.update(t, range_m)) {
      if (e.kind != ModemEvent::Kind::kReceived)
        continue;
      if (e.node == ModemNode::kVehicle) {
        Bytes body;
        const auto v = verifier.open(e.payload, e.peer, e.time_s, &body);
        if (v == VerifyResult::kRepeat)
          continue;  // a modem-level duplicate of one frame
        ASSERT_EQ(v, VerifyResult::kAccepted) << to_string(v);
        cmd::Command c;
        ASSERT_EQ(decode_command(body, issuers, e.time_s, &c), CodecStatus::kOk);
        cmd::Ack ack;
        ack.set_issuer(c.issuer());
        ack.set_sequence(c.sequence());
        ack.mutable_header()->set_stamp_s(e.time_s);
        if (auto prev = dedup.seen(c.issuer(), c.sequence())) {
          dedup.count_duplicate();
          ack.set_result(*prev);
          ack.set_duplicate(true);
        } else {
          ++executed[c.sequence()];
          dedup.record(c.issuer(), c.sequence(), cmd::RESULT_ACCEPTED);
          ack.set_result(cmd::RESULT_ACCEPTED);
        }
        Bytes frame;
        ASSERT_EQ(encode_ack(ack, issuers, &frame), CodecStatus::kOk);
        vehicle_q.push(Priority::kAck, frame, e.time_s);
      } else {
        Bytes body;
        const auto v = surface_open.open(e.payload, e.peer, e.time_s, &body);
        if (v == VerifyResult::kRepeat)
          continue;
        ASSERT_EQ(v, VerifyResult::kAccepted) << to_string(v);
        cmd::Ack ack;
        ASSERT_EQ(decode_ack(body, issuers, e.time_s, &ack), CodecStatus::kOk);
        if (auto rt = retry.on_ack(ack.sequence(), e.time_s))
          acked_after[ack.sequence()] = *rt;
      }
    }
    if (commands.size() == kCommands && retry.pending() == 0)
      break;
  }
  EXPECT_TRUE(failed.empty());
  ASSERT_EQ(commands.size(), static_cast<std::size_t>(kCommands));
  for (const auto& [seq, c] : commands) {
    EXPECT_EQ(executed[seq], 1) << "command " << seq;
    ASSERT_TRUE(acked_after.count(seq)) << "command " << seq;
    EXPECT_LE(acked_after[seq], lcfg.command_ttl_s());
  }
  // The link really was lossy and the duplicate paths were exercised.
  EXPECT_GT(modem.counts().frames_lost, 10u);
  EXPECT_GT(retry.transmissions(), static_cast<std::uint64_t>(kCommands));
  EXPECT_GT(dedup.duplicates(), 0u);
  EXPECT_GT(verifier.counts().repeats, 0u);
  EXPECT_EQ(verifier.counts().replayed, 0u);
  EXPECT_EQ(verifier.counts().forged, 0u);
  EXPECT_EQ(surface_open.counts().forged, 0u);
}
