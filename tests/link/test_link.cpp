// The two ends of the acoustic link as components, through the modem emulator in simulated
// time: gateway::SurfaceAcousticLink (surface) and link::AcousticEndpoint (vehicle). Commands
// delivered exactly once within TTL at 30 % frame loss, and a client's resends of one command
// run it once; status and USBL fixes cross; a replayed frame is rejected; a gateway restarted
// with its saved state is neither a replayer nor a duplicate; the link-loss failsafe table.
#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <map>

#include "triton/acoustic/auth.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/config.hpp"
#include "triton/config/vehicle.pb.h"
#include "triton/gateway/acoustic_link.hpp"
#include "triton/link/acoustic_endpoint.hpp"
#include "triton/link/failsafe.hpp"

using namespace triton;
using acoustic::Bytes;
using acoustic::ModemNode;

namespace {

config::AcousticConfig link_config(double loss) {
  auto c = triton::config::parse<config::AcousticConfig>(
      "emulator { bit_rate_bps: 1000 base_loss: 0 loss_per_km: 0 modem_retries: 1 seed: 42 } "
      "link { command_ttl_s: 60 retry_interval_s: 4 } auth { max_age_s: 120 }",
      "test");
  c.mutable_emulator()->set_base_loss(loss);
  return c;
}

// One time for both of a link end's clocks: the simulated time.
acoustic::LinkClock at(double t_s) {
  return acoustic::LinkClock::both(t_s);
}

const Bytes kSurfaceKey(32, 0x5a);
const Bytes kVehicleKey(32, 0x5b);
constexpr std::uint32_t kFromSurface = 1;  // emulator.surface_address (default)

// The water between the two ends, stepped in simulated time.
struct Channel {
  explicit Channel(const config::AcousticConfig& c, gateway::AcousticState st = {})
      : cfg(c),
        modem(c.emulator()),
        surface(c, kSurfaceKey, kVehicleKey, st),
        vehicle(c, kVehicleKey, kSurfaceKey, {"gateway"}) {}
  config::AcousticConfig cfg;
  acoustic::ModemEmulator modem;
  gateway::SurfaceAcousticLink surface;
  link::AcousticEndpoint vehicle;
  std::vector<gateway::SurfaceAcousticLink::Ack> acks;
  std::vector<acoustic::VehicleStatus> status;
  std::map<std::string, int> executed;  // by command id
  std::vector<hw::UsblFix> fixes;
  std::vector<Bytes> vehicle_received;  // every frame the vehicle modem got
  double range_m = 500;

  void step(double t) {
    gateway::SurfaceAcousticLink::Output out;
    if (!modem.busy(ModemNode::kSurface)) {
      if (auto f = surface.next_frame(at(t), &out))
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
        surface.on_frame(e.payload, e.peer, at(t), &out, t);
      } else {
        vehicle_received.push_back(e.payload);
        auto r = vehicle.on_frame(e.payload, e.peer, t, at(t));
        if (r.command) {
          ++executed[r.command->command_id()];
          cmd::Ack a;
          a.set_command_id(r.command->command_id());
          a.set_sequence(r.command->sequence());
          a.set_issuer(r.command->issuer());
          a.set_result(cmd::RESULT_DONE);
          a.mutable_header()->set_stamp_s(t);
          vehicle.ack(a, t);
        }
        if (r.usbl)
          fixes.push_back(*r.usbl);
      }
    }
    acks.insert(acks.end(), out.acks.begin(), out.acks.end());
    status.insert(status.end(), out.status.begin(), out.status.end());
  }
};

cmd::Command client_command(const std::string& issuer, std::uint32_t seq, bool abort) {
  cmd::Command c;
  c.set_issuer(issuer);
  c.set_sequence(seq);  // every triton-ctl run starts at 1: collisions are expected
  c.set_command_id(issuer + "-run" + std::to_string(seq));
  if (abort) {
    c.mutable_abort();
  } else {
    c.mutable_ping();
  }
  return c;
}

}  // namespace

TEST(AcousticLinkEnds, CommandsExactlyOnceWithinTtlAt30PercentLoss) {
  Channel ch(link_config(0.3));
  constexpr int kCommands = 30;
  std::map<std::string, double> submitted;
  double t = 0;
  for (int step = 0; step < 40000 && ch.acks.size() < kCommands; ++step, t += 0.05) {
    if (step % 300 == 0 && submitted.size() < kCommands) {
      const int n = static_cast<int>(submitted.size());
      // Two clients whose own sequences collide (both start at 1).
      auto c = client_command(n % 2 == 0 ? "alice" : "bob", static_cast<std::uint32_t>(n / 2 + 1),
                              n % 7 == 3);
      std::string why;
      ASSERT_TRUE(ch.surface.submit("client-" + c.issuer(), c, at(t), &why)) << why;
      submitted[c.command_id()] = t;
    }
    ch.step(t);
  }
  ASSERT_EQ(ch.acks.size(), static_cast<std::size_t>(kCommands));
  std::map<std::string, int> acked;
  for (const auto& a : ch.acks) {
    ++acked[a.ack.command_id()];
    EXPECT_EQ(a.ack.result(), cmd::RESULT_DONE) << a.ack.reason();
    EXPECT_EQ(a.client, "client-" + a.ack.issuer());
    EXPECT_LE(a.ack.round_trip_s(), 60.0);  // within the TTL
  }
  for (const auto& [id, t0] : submitted) {
    EXPECT_EQ(acked[id], 1) << id;
    (void)t0;
  }
  // Executed once each: the vehicle sees the acoustic ids, one per command.
  EXPECT_EQ(ch.executed.size(), static_cast<std::size_t>(kCommands));
  for (const auto& [id, n] : ch.executed)
    EXPECT_EQ(n, 1) << id;
  // The loss did bite: resends, duplicates and modem-level replays happened.
  EXPECT_GT(ch.surface.transmissions(), static_cast<std::uint64_t>(kCommands));
  EXPECT_GT(ch.modem.counts().frames_lost, 0U);
  EXPECT_EQ(ch.surface.failed(), 0U);
}

// triton-ctl and the console resend a command with the same id after 2 s without an ack. Each
// resend used to become a new acoustic command, and the vehicle ran it again.
TEST(AcousticLinkEnds, AClientsResendsOfOneCommandRunItOnce) {
  Channel ch(link_config(0.3));
  ch.range_m = 1500;  // 1 s of sound each way: the answer takes longer than a client waits
  const auto c = client_command("alice", 1, false);
  std::string why;
  double t = 0;
  int resends = 0;
  for (int step = 0; step < 40000 && ch.acks.empty(); ++step, t += 0.05) {
    if (step % 10 == 0) {  // every 0.5 s until the answer, from a new connection each time
      std::optional<gateway::SurfaceAcousticLink::Ack> repeat;
      ASSERT_TRUE(ch.surface.submit("client-" + std::to_string(step), c, at(t), &why, &repeat))
          << why;
      EXPECT_FALSE(repeat.has_value());  // nothing final yet
      resends += step > 0 ? 1 : 0;
    }
    ch.step(t);
  }
  // The vehicle names commands by their acoustic sequence: one name, run once.
  auto runs = [&] {
    int n = 0;
    for (const auto& [id, k] : ch.executed)
      n += k;
    return n;
  };
  ASSERT_EQ(ch.acks.size(), 1u);
  EXPECT_GT(resends, 1);
  EXPECT_EQ(ch.surface.resends(), static_cast<std::uint64_t>(resends));
  EXPECT_EQ(ch.executed.size(), 1u);
  EXPECT_EQ(runs(), 1);
  EXPECT_EQ(ch.acks[0].ack.result(), cmd::RESULT_DONE);
  EXPECT_FALSE(ch.acks[0].ack.duplicate());
  // The answer goes to whoever asked last; a resend after it gets the same answer again,
  // marked duplicate, and nothing is sent.
  const std::string last_client = ch.acks[0].client;
  EXPECT_NE(last_client, "client-0");
  const auto tx = ch.surface.transmissions();
  std::optional<gateway::SurfaceAcousticLink::Ack> repeat;
  ASSERT_TRUE(ch.surface.submit("client-late", c, at(t), &why, &repeat));
  ASSERT_TRUE(repeat.has_value());
  EXPECT_EQ(repeat->client, "client-late");
  EXPECT_EQ(repeat->ack.command_id(), c.command_id());
  EXPECT_EQ(repeat->ack.result(), cmd::RESULT_DONE);
  EXPECT_TRUE(repeat->ack.duplicate());
  for (int i = 0; i < 400; ++i, t += 0.05)
    ch.step(t);
  EXPECT_EQ(ch.surface.transmissions(), tx);
  EXPECT_EQ(runs(), 1);
  EXPECT_EQ(ch.acks.size(), 1u);
  // A new id from the same client is a new command.
  const auto c2 = client_command("alice", 2, false);
  ASSERT_TRUE(ch.surface.submit("client-late", c2, at(t), &why));
  for (int i = 0; i < 4000 && ch.acks.size() < 2; ++i, t += 0.05)
    ch.step(t);
  ASSERT_EQ(ch.acks.size(), 2u);
  EXPECT_EQ(ch.acks[1].ack.command_id(), c2.command_id());
  EXPECT_EQ(ch.executed.size(), 2u);
  EXPECT_EQ(runs(), 2);
}

TEST(AcousticLinkEnds, StatusAndUsblCrossAndCommandsFailAtTtlWhenTheWaterIsDead) {
  Channel ch(link_config(0.0));
  acoustic::VehicleStatus s;
  s.mission.set_phase(telemetry::PHASE_APPROACH);
  s.nav.mutable_header()->set_stamp_s(10.0);
  s.nav.mutable_p_w_b_m()->set_x(12.5);
  ASSERT_TRUE(ch.vehicle.status(s, 10.0));
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(10.0);
  f.set_transponder_id(2);
  f.set_role(hw::TRANSPONDER_VEHICLE);
  f.mutable_p_w_m()->set_x(3.0);
  f.set_sigma_m(1.0);
  ASSERT_TRUE(ch.surface.submit_usbl(f, 10.0));
  for (double t = 10.0; t < 20.0; t += 0.05)
    ch.step(t);
  ASSERT_EQ(ch.status.size(), 1U);
  EXPECT_EQ(ch.status[0].mission.phase(), telemetry::PHASE_APPROACH);
  EXPECT_NEAR(ch.status[0].nav.p_w_b_m().x(), 12.5, 0.025);
  ASSERT_EQ(ch.fixes.size(), 1U);
  // The same frame again (a lost modem ack makes the modem repeat it) is a repeat to the seal;
  // the same fix sealed again (relayed twice) is dropped by its stamp: never fused twice.
  Bytes fix_frame;
  for (const auto& fr : ch.vehicle_received) {
    if (acoustic::frame_type(fr) == static_cast<std::uint8_t>(acoustic::FrameType::kUsblFix))
      fix_frame = fr;
  }
  ASSERT_FALSE(fix_frame.empty());
  const auto again = ch.vehicle.on_frame(fix_frame, kFromSurface, 20.0, at(20.0));
  EXPECT_EQ(again.verify, acoustic::VerifyResult::kRepeat);
  EXPECT_FALSE(again.usbl.has_value());
  EXPECT_EQ(acoustic::refused(ch.vehicle.verifier_counts()), 0U);  // benign, not a refusal
  ASSERT_TRUE(ch.surface.submit_usbl(f, 20.0));
  for (double t = 20.0; t < 22.0; t += 0.05)
    ch.step(t);
  EXPECT_EQ(ch.fixes.size(), 1U);
  EXPECT_EQ(ch.vehicle.counts().usbl_duplicates, 1U);
  EXPECT_NEAR(ch.fixes[0].p_w_m().x(), 3.0, 0.025);
  EXPECT_NEAR(ch.fixes[0].header().stamp_s(), 10.0, 1e-3);  // measurement time kept
  EXPECT_GT(ch.fixes[0].received_s(), 10.0);
  EXPECT_GT(ch.surface.last_heard().pace_s, 10.0);

  // All frames lost: the command is given up at its TTL, once, with UNKNOWN (from the surface
  // a lost command and a lost ack look the same).
  Channel dead(link_config(1.0));
  std::string why;
  ASSERT_TRUE(dead.surface.submit("c", client_command("alice", 1, false), at(0), &why));
  for (double t = 0; t < 70; t += 0.05)
    dead.step(t);
  ASSERT_EQ(dead.acks.size(), 1U);
  EXPECT_EQ(dead.acks[0].ack.result(), cmd::RESULT_UNKNOWN);
  EXPECT_EQ(dead.acks[0].ack.command_id(), "alice-run1");
  EXPECT_TRUE(dead.executed.empty());
}

TEST(AcousticLinkEnds, ReplayedFrameRejectedAndCounted) {
  Channel ch(link_config(0.0));
  std::string why;
  ASSERT_TRUE(ch.surface.submit("c", client_command("alice", 1, true), at(0), &why));
  for (double t = 0; t < 10; t += 0.05)
    ch.step(t);
  ASSERT_EQ(ch.executed.size(), 1U);
  Bytes command_frame;
  for (const auto& f : ch.vehicle_received) {
    if (acoustic::frame_type(f) == static_cast<std::uint8_t>(acoustic::FrameType::kCommand))
      command_frame = f;
  }
  ASSERT_FALSE(command_frame.empty());
  // An attacker records the abort and plays it again later, after newer frames.
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(11.0);
  f.set_transponder_id(2);
  f.set_role(hw::TRANSPONDER_VEHICLE);
  f.set_sigma_m(1.0);
  ASSERT_TRUE(ch.surface.submit_usbl(f, 11.0));
  for (double t = 11; t < 14; t += 0.05)
    ch.step(t);
  ASSERT_EQ(ch.fixes.size(), 1U);
  auto r = ch.vehicle.on_frame(command_frame, kFromSurface, 20.0, at(20.0));
  EXPECT_EQ(r.verify, acoustic::VerifyResult::kReplayed);
  EXPECT_FALSE(r.command.has_value());
  EXPECT_EQ(ch.vehicle.verifier_counts().replayed, 1U);
  // A forged one (a flipped bit) is not executed either.
  command_frame[5] ^= 0x01;
  r = ch.vehicle.on_frame(command_frame, kFromSurface, 20.0, at(20.0));
  EXPECT_EQ(r.verify, acoustic::VerifyResult::kForged);
  // Nor one the modem says came from another address.
  r = ch.vehicle.on_frame(command_frame, 7, 20.0, at(20.0));
  EXPECT_EQ(r.verify, acoustic::VerifyResult::kForeignSource);
  EXPECT_EQ(ch.executed.size(), 1U);
  EXPECT_EQ(ch.vehicle.counts().rejected, 3U);
}

// What an attacker with a modem of their own could inject: a bare 8-byte ack (it once made a
// client see DONE and stop retrying an abort), a frame reflected back at its sender, a bare
// status, a bare USBL fix (it once reached the EKF), one sealed with a key of their own. Each is
// refused and counted; the real abort still runs, once, and its real DONE reaches the client.
TEST(AcousticLinkEnds, ForgedAcksStatusAndFixesAreRefusedAndTheRealCommandStillRuns) {
  Channel ch(link_config(0.0));
  std::string why;
  ASSERT_TRUE(ch.surface.submit("c", client_command("alice", 1, true), at(0), &why));
  gateway::SurfaceAcousticLink::Output out;
  const auto first = ch.surface.next_frame(at(0.0), &out);  // the abort, sealed; kept off the water
  ASSERT_TRUE(first);
  cmd::Ack fake;
  fake.set_issuer("gateway");
  fake.set_sequence(1);
  fake.set_result(cmd::RESULT_DONE);
  fake.mutable_header()->set_stamp_s(0.5);
  Bytes bare_ack;
  ASSERT_EQ(acoustic::encode_ack(fake, {"gateway"}, &bare_ack), acoustic::CodecStatus::kOk);
  constexpr std::uint32_t kFromVehicle = 2;
  EXPECT_EQ(ch.surface.on_frame(bare_ack, kFromVehicle, at(0.5), &out, 0.5),
            acoustic::VerifyResult::kMalformed);
  acoustic::FrameSealer mallory(Bytes(32, 0x77), kFromVehicle, kFromSurface);
  EXPECT_EQ(ch.surface.on_frame(*mallory.seal(bare_ack, 0.5), kFromVehicle, at(0.5), &out, 0.5),
            acoustic::VerifyResult::kForged);
  EXPECT_EQ(ch.surface.on_frame(*first, kFromVehicle, at(0.5), &out, 0.5),  // reflected
            acoustic::VerifyResult::kForged);
  acoustic::VehicleStatus st;
  st.mission.set_phase(telemetry::PHASE_DONE);
  Bytes bare_status;
  ASSERT_EQ(acoustic::encode_status(st, &bare_status), acoustic::CodecStatus::kOk);
  EXPECT_EQ(ch.surface.on_frame(*mallory.seal(bare_status, 0.5), kFromVehicle, at(0.5), &out, 0.5),
            acoustic::VerifyResult::kForged);
  EXPECT_TRUE(out.acks.empty());
  EXPECT_TRUE(out.status.empty());
  EXPECT_FALSE(ch.surface.heard());  // nothing authentic heard yet
  EXPECT_EQ(acoustic::refused(ch.surface.opener_counts()), 4U);

  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(0.5);
  f.set_transponder_id(2);
  f.set_role(hw::TRANSPONDER_VEHICLE);
  f.mutable_p_w_m()->set_x(400.0);  // far from the truth
  f.set_sigma_m(0.1);
  Bytes bare_fix;
  ASSERT_EQ(acoustic::encode_usbl_fix(f, &bare_fix), acoustic::CodecStatus::kOk);
  EXPECT_FALSE(ch.vehicle.on_frame(bare_fix, kFromSurface, 0.5, at(0.5)).usbl.has_value());
  acoustic::FrameSealer mallory_surface(Bytes(32, 0x77), kFromSurface, kFromVehicle);
  EXPECT_FALSE(ch.vehicle.on_frame(*mallory_surface.seal(bare_fix, 0.5), kFromSurface, 0.5, at(0.5))
                   .usbl.has_value());
  EXPECT_EQ(ch.vehicle.counts().rejected, 2U);
  EXPECT_TRUE(ch.fixes.empty());

  for (double t = 1.0; t < 15.0; t += 0.05)  // the abort's resend crosses at 4 s
    ch.step(t);
  EXPECT_EQ(ch.executed["gateway#1"], 1);
  ASSERT_EQ(ch.acks.size(), 1U);
  EXPECT_EQ(ch.acks[0].ack.result(), cmd::RESULT_DONE);
  EXPECT_EQ(ch.acks[0].ack.command_id(), "alice-run1");
}

TEST(AcousticLinkEnds, RestartedGatewayWithSavedStateIsNeitherReplayNorDuplicate) {
  const auto cfg = link_config(0.0);
  acoustic::ModemEmulator modem(cfg.emulator());
  link::AcousticEndpoint vehicle(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  int executed = 0;
  int replayed = 0;
  auto run = [&](gateway::SurfaceAcousticLink& surface, const cmd::Command& c, double t0) {
    std::string why;
    EXPECT_TRUE(surface.submit("c", c, at(t0), &why));
    int acks = 0;
    for (double t = t0; t < t0 + 10; t += 0.05) {
      gateway::SurfaceAcousticLink::Output out;
      if (!modem.busy(ModemNode::kSurface)) {
        if (auto f = surface.next_frame(at(t), &out))
          modem.send(ModemNode::kSurface, *f, true, t);
      }
      if (!modem.busy(ModemNode::kVehicle)) {
        if (auto f = vehicle.next_frame(at(t)))
          modem.send(ModemNode::kVehicle, *f, true, t);
      }
      for (const auto& e : modem.update(t, 100)) {
        if (e.kind != acoustic::ModemEvent::Kind::kReceived)
          continue;
        if (e.node == ModemNode::kSurface) {
          surface.on_frame(e.payload, e.peer, at(t), &out, t);
          continue;
        }
        auto r = vehicle.on_frame(e.payload, e.peer, t, at(t));
        replayed += r.verify == acoustic::VerifyResult::kReplayed ? 1 : 0;
        if (r.command) {
          ++executed;
          cmd::Ack a;
          a.set_sequence(r.command->sequence());
          a.set_issuer(r.command->issuer());
          a.set_result(cmd::RESULT_DONE);
          vehicle.ack(a, t);
        }
      }
      acks += static_cast<int>(out.acks.size());
    }
    return acks;
  };
  const std::string state_path =
      testing::TempDir() + "/acoustic-state-" + std::to_string(::getpid());
  {
    gateway::SurfaceAcousticLink first(cfg, kSurfaceKey, kVehicleKey, {});
    EXPECT_EQ(run(first, client_command("alice", 1, false), 0), 1);
    EXPECT_EQ(run(first, client_command("alice", 2, false), 10), 1);
    ASSERT_TRUE(gateway::save_acoustic_state(state_path, first.state()));
  }  // the gateway dies
  const auto restored = gateway::load_acoustic_state(state_path);
  ASSERT_TRUE(restored.has_value());
  EXPECT_EQ(restored->next_sequence, 3U);
  EXPECT_GT(restored->counter_reserved, 10000U);  // above every counter sealed (ms at t <= 20 s)
  gateway::SurfaceAcousticLink second(cfg, kSurfaceKey, kVehicleKey, *restored);
  EXPECT_EQ(run(second, client_command("alice", 1, false), 20), 1);  // a new ctl run: seq 1 again
  EXPECT_EQ(executed, 3);
  EXPECT_EQ(replayed, 0);

  // Without the state, restarted within a reservation (60 s) of the last one, a gateway's
  // counters follow its clock, which is behind the reservation: replays, never run.
  gateway::SurfaceAcousticLink amnesiac(cfg, kSurfaceKey, kVehicleKey, {});
  run(amnesiac, client_command("alice", 9, false), 30);
  EXPECT_EQ(executed, 3);
  EXPECT_GT(replayed, 0);
  // Later, once its clock has passed the reservation, its frames open, but its sequence starts
  // again at 1: its new command is taken for a resend of the first one and not run.
  gateway::SurfaceAcousticLink later(cfg, kSurfaceKey, kVehicleKey, {});
  const int replayed_before = replayed;
  run(later, client_command("alice", 10, false), 100);
  EXPECT_EQ(executed, 3);
  EXPECT_EQ(replayed, replayed_before);
  EXPECT_EQ(vehicle.counts().duplicates, 1U);
  EXPECT_FALSE(gateway::load_acoustic_state(state_path + ".missing").has_value());
  // A state file that is there but unreadable stops the start instead of restarting at 0.
  { std::ofstream(state_path) << "12 x\n"; }
  try {
    (void)gateway::load_acoustic_state(state_path);
    ADD_FAILURE() << "a corrupt state file was taken";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(state_path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'x' is not an unsigned integer"), std::string::npos)
        << e.what();
  }
  {
    std::ofstream(state_path) << "281474976710656 1\n";  // 2^48: beyond the link's counter
  }
  EXPECT_THROW((void)gateway::load_acoustic_state(state_path), std::runtime_error);
  {
    std::ofstream(state_path) << "12 4294967296\n";  // 2^32: beyond the sequence
  }
  EXPECT_THROW((void)gateway::load_acoustic_state(state_path), std::runtime_error);
}

TEST(LinkLossFailsafe, TablePerPhaseTriggersOnceAndRecovers) {
  using link::FailsafeAction;
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_IDLE), FailsafeAction::kNone);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_NAV_INIT), FailsafeAction::kAbort);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_APPROACH), FailsafeAction::kStopAndHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_CENTER), FailsafeAction::kStopAndHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_DOCK_APPROACH), FailsafeAction::kStopAndHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_DOCK_PUSH), FailsafeAction::kStayDockedHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_DETECT), FailsafeAction::kStayDockedHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_VALVE_TURN), FailsafeAction::kFinishSafePark);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_CONNECTOR_UNPLUG), FailsafeAction::kFinishSafePark);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_UNDOCK), FailsafeAction::kStopAndHold);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_DONE), FailsafeAction::kNone);
  EXPECT_EQ(link::failsafe_for(telemetry::PHASE_ABORT), FailsafeAction::kNone);

  link::LinkLossFailsafe fs({30, 0});
  auto o = fs.update(29.9, telemetry::PHASE_VALVE_TURN, 0);
  EXPECT_FALSE(o.lost);
  o = fs.update(30.0, telemetry::PHASE_VALVE_TURN, 0);
  EXPECT_TRUE(o.lost);
  EXPECT_TRUE(o.triggered);
  EXPECT_EQ(o.action, FailsafeAction::kFinishSafePark);
  EXPECT_NE(o.reason.find("park the arm"), std::string::npos) << o.reason;
  // Still lost, now parking: the action chosen at the loss stays; not triggered again.
  o = fs.update(40.0, telemetry::PHASE_ARM_PARK, 0);
  EXPECT_TRUE(o.lost);
  EXPECT_FALSE(o.triggered);
  EXPECT_EQ(o.action, FailsafeAction::kFinishSafePark);
  o = fs.update(41.0, telemetry::PHASE_ARM_PARK, 40.5);  // a frame arrived
  EXPECT_FALSE(o.lost);
  EXPECT_TRUE(o.recovered);
  EXPECT_THROW(link::LinkLossFailsafe({0, 0}), std::invalid_argument);
  EXPECT_THROW(link::LinkLossFailsafe({30, -1}), std::invalid_argument);
}

// A hold with still no surface escalates, once, to the mission's safe abort after
// escalate_after_s; a link back before that ends the loss, and the next loss holds again.
TEST(LinkLossFailsafe, AHoldWithNobodyThereEscalatesToTheSafeAbort) {
  using link::FailsafeAction;
  link::LinkLossFailsafe fs({30, 100});
  auto o = fs.update(30, telemetry::PHASE_DOCK_PUSH, 0);
  ASSERT_TRUE(o.triggered);
  EXPECT_EQ(o.action, FailsafeAction::kStayDockedHold);
  o = fs.update(129.9, telemetry::PHASE_DOCK_PUSH, 0);
  EXPECT_FALSE(o.escalated);
  EXPECT_EQ(o.action, FailsafeAction::kStayDockedHold);
  o = fs.update(130, telemetry::PHASE_DOCK_PUSH, 0);
  EXPECT_TRUE(o.escalated);
  EXPECT_EQ(o.action, FailsafeAction::kAbort);
  EXPECT_NE(o.reason.find("after stay docked and hold for 100"), std::string::npos) << o.reason;
  o = fs.update(200, telemetry::PHASE_ABORT, 0);
  EXPECT_FALSE(o.escalated);  // once
  EXPECT_EQ(o.action, FailsafeAction::kAbort);
  // Heard again before the escalation: no abort; the next loss starts over.
  o = fs.update(201, telemetry::PHASE_CENTER, 200.5);
  EXPECT_TRUE(o.recovered);
  o = fs.update(231, telemetry::PHASE_CENTER, 200.5);
  ASSERT_TRUE(o.triggered);
  EXPECT_EQ(o.action, FailsafeAction::kStopAndHold);
  o = fs.update(300, telemetry::PHASE_CENTER, 299);
  EXPECT_FALSE(o.escalated);
  // An abort (NAV_INIT) is already the end: nothing to escalate; 0 = never.
  link::LinkLossFailsafe early({30, 10});
  early.update(30, telemetry::PHASE_NAV_INIT, 0);
  EXPECT_FALSE(early.update(1000, telemetry::PHASE_ABORT, 0).escalated);
  link::LinkLossFailsafe never({30, 0});
  never.update(30, telemetry::PHASE_DOCK_PUSH, 0);
  EXPECT_FALSE(never.update(1e6, telemetry::PHASE_DOCK_PUSH, 0).escalated);
}

TEST(AcousticLinkEnds, ShippedConfigsLoad) {
  const std::string root = TRITON_SOURCE_DIR_DEFAULT;
  const auto emu =
      triton::config::load<config::ModemEmuNodeConfig>(root + "/config/acoustic/modem_emu.pbtxt");
  EXPECT_EQ(emu.vehicle_listen(), "tcp://127.0.0.1:6101");
  EXPECT_FALSE(emu.truth_connect().empty());
  const auto v =
      triton::config::load<config::VehicleLinkConfig>(root + "/config/acoustic/vehicle_link.pbtxt");
  EXPECT_EQ(v.modem_connect(), emu.vehicle_listen());
  const auto vc = triton::config::load<config::VehicleConfig>(root + "/config/vehicle.pbtxt");
  EXPECT_DOUBLE_EQ(vc.link_loss_s(), 60);
  EXPECT_DOUBLE_EQ(vc.link_loss_escalate_s(), 600);
  EXPECT_TRUE(vc.manipulation()) << "the shipped vehicle runs the whole intervention";
  link::LinkLossFailsafe fs({vc.link_loss_s(), vc.link_loss_escalate_s()});  // valid for it
  (void)fs;
}

TEST(AcousticLinkEnds, SimulatedVehicleClockForFixesWallClockForCommandAge) {
  const auto cfg = link_config(0.0);
  link::AcousticEndpoint vehicle(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  gateway::SurfaceAcousticLink surface(cfg, kSurfaceKey, kVehicleKey, {});
  const double wall = 1.797e9;  // the gateway's clock
  const double sim = 105.0;     // the vehicle's simulated clock
  hw::UsblFix f;
  f.mutable_header()->set_stamp_s(100.0);  // measured at sim time 100 s
  f.set_transponder_id(1);
  f.set_role(hw::TRANSPONDER_VEHICLE);
  f.set_sigma_m(1.0);
  ASSERT_TRUE(surface.submit_usbl(f, wall));
  std::string why;
  ASSERT_TRUE(surface.submit("c", client_command("alice", 1, false), at(wall), &why));
  gateway::SurfaceAcousticLink::Output out;
  int commands = 0;
  while (auto frame = surface.next_frame(at(wall), &out)) {
    auto r = vehicle.on_frame(*frame, kFromSurface, sim, at(wall + 1.0));
    if (r.usbl) {
      EXPECT_NEAR(r.usbl->header().stamp_s(), 100.0, 1e-3);
      EXPECT_DOUBLE_EQ(r.usbl->received_s(), sim);
    }
    commands += r.command ? 1 : 0;
  }
  EXPECT_EQ(commands, 1);  // accepted: its age is checked against the wall clock
  // Checked against the simulated clock instead, the same command would be stale.
  link::AcousticEndpoint confused(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  gateway::SurfaceAcousticLink s2(cfg, kSurfaceKey, kVehicleKey, {});
  ASSERT_TRUE(s2.submit("c", client_command("alice", 1, false), at(wall), &why));
  auto frame = s2.next_frame(at(wall), &out);
  ASSERT_TRUE(frame);
  EXPECT_EQ(confused.on_frame(*frame, kFromSurface, sim, at(sim)).verify,
            acoustic::VerifyResult::kStale);
}

TEST(AcousticLinkEnds, GatewayUnwrapsStatusStampsOnTheVehicleClock) {
  const auto cfg = link_config(0.0);
  link::AcousticEndpoint vehicle(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  gateway::SurfaceAcousticLink surface(cfg, kSurfaceKey, kVehicleKey, {});
  acoustic::VehicleStatus s;
  s.mission.set_phase(telemetry::PHASE_CENTER);
  s.nav.mutable_header()->set_stamp_s(100.0);  // the vehicle's simulated clock
  ASSERT_TRUE(vehicle.status(s, 100.0));
  auto frame = vehicle.next_frame({100.0, 1.797e9 - 0.5});  // sealed on the vehicle's wall clock
  ASSERT_TRUE(frame);
  gateway::SurfaceAcousticLink::Output out;
  constexpr std::uint32_t kFromVehicle = 2;
  // Gateway wall clock, vehicle clock ~101 s.
  EXPECT_EQ(surface.on_frame(*frame, kFromVehicle, at(1.797e9), &out, 101.0),
            acoustic::VerifyResult::kAccepted);
  ASSERT_EQ(out.status.size(), 1U);
  EXPECT_NEAR(out.status[0].nav.header().stamp_s(), 100.0, 1e-3);
  EXPECT_DOUBLE_EQ(surface.last_heard().wall_s, 1.797e9);
}

// The gateway's clock steps (NTP, an operator's `date`) while a command waits for its ack in
// dead water: its retries and its TTL run on the pacing clock, so they keep their times; the
// give-up's stamp is on the wall clock, where the step shows.
TEST(AcousticLinkEnds, AWallClockStepMovesTheStampsNotTheRetriesOrTheTtl) {
  const auto cfg = link_config(0.0);
  const double wall0 = 1.797e9;
  struct Run {
    int transmissions = 0;
    double gave_up_pace_s = -1;
    double gave_up_stamp_s = -1;
  };
  auto run = [&](double step_s) {
    gateway::SurfaceAcousticLink surface(cfg, kSurfaceKey, kVehicleKey, {});
    Run r;
    std::string why;
    EXPECT_TRUE(surface.submit("c", client_command("alice", 1, false), {0.0, wall0}, &why));
    for (double pace = 0; pace < 70; pace += 0.05) {
      const double wall = wall0 + pace + (pace >= 10 ? step_s : 0.0);
      gateway::SurfaceAcousticLink::Output out;
      if (surface.next_frame({pace, wall}, &out))  // sent into water that carries nothing
        ++r.transmissions;
      for (const auto& a : out.acks) {
        EXPECT_EQ(a.ack.result(), cmd::RESULT_UNKNOWN);
        r.gave_up_pace_s = pace;
        r.gave_up_stamp_s = a.ack.header().stamp_s();
      }
    }
    return r;
  };
  const Run steady = run(0.0);
  EXPECT_EQ(steady.transmissions, 15);  // at 0, 4, ..., 56 s: retry_interval_s 4, TTL 60 s
  EXPECT_NEAR(steady.gave_up_pace_s, 60.0, 0.06);
  for (const double step_s : {-3600.0, 3600.0}) {
    SCOPED_TRACE(step_s);
    const Run stepped = run(step_s);
    EXPECT_EQ(stepped.transmissions, steady.transmissions);
    EXPECT_DOUBLE_EQ(stepped.gave_up_pace_s, steady.gave_up_pace_s);
    EXPECT_DOUBLE_EQ(stepped.gave_up_stamp_s, steady.gave_up_stamp_s + step_s);
  }

  // The vehicle's end: a status queued just before its wall clock steps an hour ahead is
  // still sent (its 5 s TTL is on the pacing clock), sealed on the stepped wall clock.
  link::AcousticEndpoint vehicle(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  acoustic::VehicleStatus s;
  s.mission.set_phase(telemetry::PHASE_CENTER);
  ASSERT_TRUE(vehicle.status(s, 100.0));
  const auto frame = vehicle.next_frame({101.0, wall0 + 3600.0});
  ASSERT_TRUE(frame);
  gateway::SurfaceAcousticLink surface(cfg, kSurfaceKey, kVehicleKey, {});
  gateway::SurfaceAcousticLink::Output out;
  constexpr std::uint32_t kFromVehicle = 2;
  // Its seal carries the stepped time: a surface an hour behind refuses it as stale, one on
  // the same time takes it.
  EXPECT_EQ(surface.on_frame(*frame, kFromVehicle, {0.0, wall0}, &out, 101.0),
            acoustic::VerifyResult::kStale);
  EXPECT_EQ(surface.on_frame(*frame, kFromVehicle, {0.0, wall0 + 3600.0}, &out, 101.0),
            acoustic::VerifyResult::kAccepted);
  ASSERT_EQ(out.status.size(), 1U);
  EXPECT_EQ(out.status[0].mission.phase(), telemetry::PHASE_CENTER);
  // Had the queue run on the wall clock, the hour would have dropped it as stale.
  link::AcousticEndpoint wall_paced(cfg, kVehicleKey, kSurfaceKey, {"gateway"});
  ASSERT_TRUE(wall_paced.status(s, wall0));
  EXPECT_FALSE(wall_paced.next_frame(at(wall0 + 3600.0)));
}
