// triton-gateway: the surface bridge. Relays the vehicle's tether telemetry
// to any number of surface clients, their commands to the vehicle and the
// acks back (with round-trip latency), and publishes link state.
#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "triton/acoustic/at_driver.hpp"
#include "triton/acoustic/usbl.hpp"
#include "triton/config/gateway.pb.h"
#include "triton/gateway/acoustic_link.hpp"
#include "triton/gateway/authority.hpp"
#include "triton/gateway/command_relay.hpp"
#include "triton/gateway/link_router.hpp"
#include "triton/gateway/recorder.hpp"
#include "triton/gateway/usbl_pump.hpp"
#include "triton/ledger_file.hpp"
#include "triton/liveness.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/connections.hpp"
#include "triton/msg/curve.hpp"
#include "triton/msg/loop.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/node.hpp"
#include "triton/shutdown.hpp"
#include "triton/tcp.hpp"
#include "triton/version.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: triton-gateway [--config FILE] [--set FIELD=VALUE]... [--record PATH]

--record PATH: record every bridged message (both directions) to the MCAP file PATH
(same as --set record_path=PATH).

The surface gateway. Config schema: proto/triton/config/gateway.proto
(triton.config.GatewayConfig); --set overrides a field, e.g.
  --set client_telemetry_bind=tcp://127.0.0.1:5700
)";

using triton::gateway::kAcousticLink;
using triton::gateway::kTetherLink;

constexpr const char* kVehicleProcess = "triton-vehicle";

int run(const triton::NodeArgs& args) {
  using namespace triton;
  config::GatewayConfig cfg;
  load_node_config(args, &cfg);
  NodeArgs rest = args;
  if (const auto record = take_flag(&rest, "--record"))
    cfg.set_record_path(*record);
  reject_unexpected_args(rest);
  install_shutdown_handlers();
  zmq::context_t ctx(1);
  WallClock clock;
  const double started = monotonic_s();

  // Client sockets: CURVE with a ZAP handler admitting only the allowed keys,
  // or plain TCP on loopback endpoints only.
  const auto server = msg::curve::server_security(ctx, cfg.curve_secret_key_file(),
                                                  cfg.curve_allowed_keys_file(), "triton-gateway");
  const msg::curve::Security& security = server.security;
  // The vehicle's tether sockets: CURVE to the vehicle's public key, as the client whose key is
  // the gateway's own (the vehicle allows it), or plain on loopback only.
  msg::curve::Security to_vehicle;
  if (!cfg.vehicle_public_key_file().empty()) {
    if (!security.own)
      throw config::ConfigError(
          "vehicle_public_key_file: needs curve_secret_key_file (the gateway's key, which the "
          "vehicle's curve_allowed_keys_file lists)");
    to_vehicle.own = security.own;
    to_vehicle.server_public_z85 = msg::curve::load_public_key_file(cfg.vehicle_public_key_file());
  }
  std::string sec_log;
  auto clients_pub_ptr =
      msg::curve::make_publisher(ctx, cfg.client_telemetry_bind(), security,
                                 static_cast<int>(cfg.client_send_hwm()), &sec_log);
  std::cerr << "triton-gateway: " << sec_log << std::endl;
  msg::Publisher& clients_pub = *clients_pub_ptr;
  clients_pub.set_source(gateway::kGatewaySource);
  msg::ConnectionCount watchers(ctx, clients_pub.socket());
  auto clients_cmd_ptr =
      msg::curve::make_command_server(ctx, cfg.client_command_bind(), security, &sec_log);
  std::cerr << "triton-gateway: " << sec_log << std::endl;
  msg::CommandServer& clients_cmd = *clients_cmd_ptr;
  std::unique_ptr<gateway::Recorder> recorder;
  if (!cfg.record_path().empty()) {
    gateway::RecorderConfig rc;
    rc.path = cfg.record_path();
    rc.split_bytes = static_cast<std::uint64_t>(cfg.record_split_mib() * 1024 * 1024);
    rc.keep_bytes = static_cast<std::uint64_t>(cfg.record_keep_mib() * 1024 * 1024);
    recorder = std::make_unique<gateway::Recorder>(rc);
    std::cerr << "triton-gateway: recording to " << recorder->path() << std::endl;
  }
  // A recording that stops (a full disk) is said once, when it happens.
  bool recording_failure_said = false;
  auto say_recording_failure = [&] {
    if (recorder && recorder->failed() && !recording_failure_said) {
      recording_failure_said = true;
      std::cerr << "triton-gateway: recording stopped: " << recorder->error() << std::endl;
    }
  };
  auto record = [&](std::string_view topic, std::string_view payload, const char* direction,
                    const char* link = "") {
    if (recorder) {
      recorder->record(topic, payload, clock.now_s(), direction, link);
      say_recording_failure();
    }
  };
  // The gateway's own messages to the clients, recorded as sent.
  std::string emit_buffer;
  auto emit = [&](std::string_view topic, const google::protobuf::Message& m) {
    emit_buffer.clear();
    m.SerializeToString(&emit_buffer);
    clients_pub.send_raw(topic, emit_buffer);
    record(topic, emit_buffer, gateway::Recorder::kGateway);
  };
  msg::Subscriber vehicle_tlm(ctx);
  auto vehicle_cmd_ptr =
      msg::curve::make_command_client(ctx, cfg.vehicle_command_connect(), "triton-gateway",
                                      to_vehicle, /*immediate=*/true, &sec_log);
  std::cerr << "triton-gateway: vehicle " << sec_log << std::endl;
  msg::CommandClient& vehicle_cmd = *vehicle_cmd_ptr;
  const gateway::CommandRelayConfig relay_cfg{cfg.command_timeout_s(), cfg.max_pending_commands()};
  gateway::CommandRelay relay(relay_cfg);
  // The answers given before a restart: a client's resend is answered from them.
  std::unique_ptr<LedgerFile> answered_file;
  unsigned long answered_write_failures = 0;
  if (!cfg.answered_path().empty()) {
    answered_file = std::make_unique<LedgerFile>(cfg.answered_path(), relay_cfg.answered_max);
    relay.restore(answered_file->loaded(), monotonic_s());
    std::cerr << "triton-gateway: answered commands " << answered_file->path() << ": "
              << answered_file->loaded().size() << " restored"
              << (answered_file->torn() ? " (its torn last record, from a power loss, cut off)"
                                        : "")
              << std::endl;
  }
  // What entered the relay's memory goes to the file before its answer leaves: a kill just
  // after a client has its answer must not lose it, or the client's resend runs again.
  auto keep_answers = [&] {
    for (const auto& a : relay.take_recorded()) {
      std::string why;
      if (answered_file && !answered_file->append(a, &why) && answered_write_failures++ == 0)
        std::cerr << "triton-gateway: " << why << " (a restart would send a resend again)"
                  << std::endl;
    }
  };
  gateway::Authority authority({cfg.require_control(), cfg.control_lapse_s()});
  std::uint64_t malformed_cmd = 0;
  std::uint64_t cross_link_repeats = 0;  // resends answered from memory, not sent again
  Liveness liveness({cfg.heartbeat().missed_before_lost()});
  double last_heard_s = 0;
  std::uint64_t forwarded_tlm = 0;

  // Everything from the vehicle goes to the clients unchanged, but for the mission status,
  // which gets the operator in control (authority is held here, not on the vehicle);
  // heartbeats also feed the tether liveness.
  telemetry::MissionStatus relayed_status;
  std::string relayed_buffer;
  vehicle_tlm.on_any([&](std::string_view topic, std::string_view payload) {
    last_heard_s = clock.now_s();
    if (topic == msg::topics::kMissionStatus.name &&
        relayed_status.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
      relayed_status.set_controller(authority.holder());
      relayed_status.SerializeToString(&relayed_buffer);
      payload = relayed_buffer;
    }
    clients_pub.send_raw(topic, payload);
    record(topic, payload, gateway::Recorder::kVehicleToSurface, kTetherLink);
    ++forwarded_tlm;
  });
  // The vehicle's clock relative to ours (it may run on the simulator's clock), from its
  // heartbeats: the acoustic frames' modular stamps are unwrapped against it.
  double vehicle_clock_offset_s = 0;
  vehicle_tlm.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& hb) {
    if (hb.process() == kVehicleProcess && hb.header().stamp_s() > 0)
      vehicle_clock_offset_s = hb.header().stamp_s() - clock.now_s();
    for (const auto& t : liveness.heard(hb.process(), hb.period_s(), monotonic_s())) {
      std::cerr << "triton-gateway: " << t.peer << " is " << (t.alive ? "up" : "lost")
                << " on the tether" << std::endl;
    }
  });
  msg::curve::connect_subscriber(vehicle_tlm, cfg.vehicle_telemetry_connect(), to_vehicle,
                                 &sec_log);
  std::cerr << "triton-gateway: vehicle " << sec_log << std::endl;

  std::cerr << "triton-gateway: vehicle " << cfg.vehicle_telemetry_connect() << " / "
            << cfg.vehicle_command_connect() << "; clients " << clients_pub.endpoint() << " / "
            << clients_cmd.endpoint() << std::endl;

  // Acoustic link: the modem driver over TCP and the link component.
  std::unique_ptr<gateway::SurfaceAcousticLink> alink;
  gateway::AcousticState acoustic_saved;  // what acoustic_state_path holds
  std::unique_ptr<tcp::DeviceStream> modem;
  acoustic::ModemDriver driver(cfg.acoustic().emulator().vehicle_address());
  if (!cfg.acoustic_modem_connect().empty()) {
    gateway::AcousticState state;
    if (!cfg.acoustic_state_path().empty()) {
      if (auto st = gateway::load_acoustic_state(cfg.acoustic_state_path())) {
        state = *st;
        std::cerr << "triton-gateway: acoustic state restored from " << cfg.acoustic_state_path()
                  << " (counter reservation " << state.counter_reserved << ", sequence "
                  << state.next_sequence << ")" << std::endl;
      }
    }
    alink = std::make_unique<gateway::SurfaceAcousticLink>(
        cfg.acoustic(), acoustic::load_key_file(cfg.acoustic().auth().surface_key_file()),
        acoustic::load_key_file(cfg.acoustic().auth().vehicle_key_file()), state);
    acoustic_saved = state;
    modem = std::make_unique<tcp::DeviceStream>(cfg.acoustic_modem_connect(), "acoustic modem",
                                                &std::cerr, "triton-gateway");
    std::cerr << "triton-gateway: acoustic link via modem " << cfg.acoustic_modem_connect()
              << " (vehicle modem address " << cfg.acoustic().emulator().vehicle_address() << ")"
              << std::endl;
  }
  std::unique_ptr<tcp::DeviceStream> usbl_head;
  gateway::UsblLinePump usbl_pump(cfg.acoustic().usbl());
  std::string usbl_in;
  if (!cfg.usbl_connect().empty())
    usbl_head = std::make_unique<tcp::DeviceStream>(cfg.usbl_connect(), "USBL head", &std::cerr,
                                                    "triton-gateway");
  // Which link is up and which carries a command: the router, on the links' facts.
  gateway::LinkRouter router({cfg.acoustic_lost_s(), cfg.acoustic_keepalive_s()});
  auto links = [&] {
    gateway::Links l;
    l.vehicle_heard = liveness.alive(kVehicleProcess);
    l.vehicle_command_connected = vehicle_cmd.connected();
    l.acoustic = alink != nullptr;
    l.modem_connected = modem && modem->connected();
    if (alink && alink->heard())
      l.acoustic_heard_pace_s = alink->last_heard().pace_s;
    return l;
  };
  auto tether_up = [&] { return gateway::LinkRouter::tether_up(links()); };
  // The acoustic link's clocks: TTLs and retries on the monotonic one, seals and stamps on
  // the wall clock.
  auto link_clock = [&] { return acoustic::LinkClock{monotonic_s(), clock.now_s()}; };
  // The keep-alive's timer starts now.
  router.acoustic_command(monotonic_s());

  // Every answer goes back to its client and, for watchers (other consoles, recorders), onto
  // tlm.ack. The gateway's own answers are stamped as its other messages are: wall time,
  // its sequence on tlm.ack, source triton-gateway.
  auto answer = [&](const std::string& client, cmd::Ack ack) {
    if (ack.header().source() == gateway::kGatewaySource)
      *ack.mutable_header() = clients_pub.header(msg::topics::kAck.name, clock.now_s());
    if (!client.empty())
      clients_cmd.reply(client, ack);
    emit(msg::topics::kAck.name, ack);
  };
  auto send_reply = [&](const gateway::CommandRelay::Reply& r) { answer(r.client, r.ack); };
  auto publish_authority = [&](double now) {
    auto st = authority.state(now - monotonic_s());
    *st.mutable_header() = clients_pub.header(msg::topics::kAuthority.name, now);
    emit(msg::topics::kAuthority.name, st);
  };
  auto log_authority = [&](const std::string& why) {
    std::cerr << "triton-gateway: control "
              << (authority.holder().empty() ? "free" : "held by '" + authority.holder() + "'")
              << " (" << why << ")" << std::endl;
  };
  // [identity][kind][payload] from a client, with the operator's name: the
  // ZAP user id of its CURVE key, or (plain loopback) the command's issuer.
  struct ClientRequest {
    std::string identity;
    std::string user;
    std::string payload;
    cmd::Command command;
  };
  auto receive_client = [&]() -> std::optional<ClientRequest> {
    zmq::message_t first;
    std::vector<zmq::message_t> f;
    while (clients_cmd.socket().recv(first, zmq::recv_flags::dontwait)) {
      std::size_t count = 0;
      msg::read_frames(clients_cmd.socket(), std::move(first), 3, &f, &count);
      ClientRequest r;
      r.identity = f[0].to_string();
      const std::string why = msg::check_command_frames(f, count, &r.command);
      if (!why.empty()) {
        ++malformed_cmd;
        std::cerr << "triton-gateway: malformed command from a client: " << why << std::endl;
        answer(r.identity,
               msg::malformed_command_ack(r.command, why, clock.now_s(), gateway::kGatewaySource));
        continue;
      }
      r.user = msg::curve::peer_user_id(f[1]);
      r.payload = f[2].to_string();
      if (r.user.empty())
        r.user = r.command.issuer();
      record(gateway::Recorder::kCommandTopic, r.payload, gateway::Recorder::kSurfaceToVehicle);
      return r;
    }
    return std::nullopt;
  };
  auto from_clients = [&] {
    while (auto req = receive_client()) {
      const double now = monotonic_s();
      if (server.zap && !server.zap->allows_user(req->user)) {
        // A session opened before its key was taken out of the allowed-keys file.
        std::cerr << "triton-gateway: " << msg::action_name(req->command) << " from '" << req->user
                  << "' refused: its key was revoked" << std::endl;
        answer(req->identity, gateway::make_gateway_ack(req->command, cmd::RESULT_DENIED,
                                                        "gateway: the key of '" + req->user +
                                                            "' was revoked (no longer in " +
                                                            cfg.curve_allowed_keys_file() + ")",
                                                        clock.now_s()));
        continue;
      }
      const unsigned long changes = authority.changes();
      const unsigned long emergency = authority.emergency_aborts();
      if (auto refusal = authority.check(req->user, req->command, monotonic_s())) {
        answer(req->identity, *refusal);
        if (authority.changes() != changes) {
          log_authority(msg::action_name(req->command) + " from '" + req->user + "'");
          publish_authority(clock.now_s());
        }
        continue;
      }
      if (authority.emergency_aborts() != emergency)
        log_authority("emergency abort from '" + authority.last_abort_by() + "', forwarded");
      // Exactly once across links: a command answered before is answered again, one the
      // acoustic link carries stays on it, and one in flight on the tether is not sent over
      // the acoustic link when the tether drops (its answer comes when the tether is back, or
      // UNKNOWN at the timeout).
      if (auto again = relay.repeat(req->identity, req->command)) {
        ++cross_link_repeats;
        send_reply(*again);
        continue;
      }
      // The acoustic link carries the command (its own acks, retries, TTL). A resend of a
      // command the link carries is answered, not sent again.
      auto via_acoustic = [&] {
        std::string why;
        std::optional<gateway::SurfaceAcousticLink::Ack> repeat;
        if (!alink->submit(req->identity, req->command, link_clock(), &why, &repeat))
          send_reply(relay.forward_failed(req->identity, req->command, why, now));
        else if (repeat)
          answer(repeat->client, repeat->ack);
        else
          router.acoustic_command(monotonic_s());
      };
      const gateway::Links l = links();
      const auto intake =
          router.intake(l, alink && alink->carries(req->command), relay.in_flight(req->command));
      if (intake == gateway::LinkRouter::Intake::kAcoustic) {
        via_acoustic();
        continue;
      }
      if (intake == gateway::LinkRouter::Intake::kHold) {
        relay.forwarded(req->identity, req->command, now);
        continue;
      }
      if (auto reject = relay.admit(req->identity, req->command, now)) {
        send_reply(*reject);
        continue;
      }
      const auto route = router.route(l);
      if (route == gateway::LinkRouter::Route::kAcoustic) {
        via_acoustic();  // the tether is down
        continue;
      }
      if (route == gateway::LinkRouter::Route::kUnreachable ||
          !vehicle_cmd.send_payload(req->payload)) {
        send_reply(relay.forward_failed(req->identity, req->command,
                                        gateway::LinkRouter::unreachable_reason(l), now));
        continue;
      }
      relay.forwarded(req->identity, req->command, now);
    }
  };
  // Tether link checks (GatewayConfig.link_ping_period_s): a Ping the vehicle node answers
  // itself; the vehicle takes it as the surface being there, the gateway gets the latency.
  // (The acoustic keep-alive below is the same Ping, with ids of its own.)
  auto send_link_ping = [&] {
    const cmd::Command c = router.make_ping("link-", clock.now_s());
    if (vehicle_cmd.send_payload(c.SerializeAsString()))
      router.ping_sent(c.command_id(), monotonic_s());
  };
  auto from_vehicle = [&] {
    // Every ack goes back to its issuer and, for watchers (other consoles,
    // recorders), onto tlm.ack. Publishing here rather than on the vehicle
    // saves a tether message and a gateway wake-up per command.
    while (auto ack = vehicle_cmd.receive(std::chrono::milliseconds(0))) {
      if (router.on_ack(*ack, monotonic_s()))
        continue;  // the gateway's own link check: not a client's business
      const auto r = relay.on_ack(*ack, monotonic_s());
      keep_answers();
      if (r)
        send_reply(*r);
      else
        answer("", *ack);
    }
  };
  auto publish_links = [&](double now) {
    if (authority.update(monotonic_s()))
      log_authority("lapsed: no command from the holder");
    publish_authority(now);
    const auto expired = relay.expire(monotonic_s());
    keep_answers();
    for (const auto& r : expired)
      send_reply(r);
    for (const auto& t : liveness.update(monotonic_s())) {
      std::cerr << "triton-gateway: " << t.peer << " lost on the tether (no heartbeat)"
                << std::endl;
    }
    const gateway::LinkFigures tether{last_heard_s, relay.last_round_trip_s(),
                                      static_cast<unsigned>(relay.pending()), relay.delivered(),
                                      relay.failed()};
    std::optional<gateway::LinkFigures> acoustic_figures;
    if (alink)
      acoustic_figures =
          gateway::LinkFigures{alink->last_heard().wall_s, alink->last_round_trip_s(),
                               static_cast<unsigned>(alink->queued() + alink->pending()),
                               alink->delivered(), alink->failed()};
    auto ls = router.status(links(), monotonic_s(), tether, acoustic_figures,
                            static_cast<unsigned>(watchers.count()));
    *ls.mutable_header() = clients_pub.header(msg::topics::kLinkStatus.name, now);
    emit(msg::topics::kLinkStatus.name, ls);
  };
  // The acoustic pump: modem bytes in, link outputs out, one frame to the modem when free.
  std::string modem_in;
  auto publish_acoustic_status = [&](acoustic::VehicleStatus& st) {
    for (auto* h :
         {st.mission.mutable_header(), st.nav.mutable_header(), st.panel.mutable_header()}) {
      h->set_source("acoustic");
    }
    st.mission.set_controller(authority.holder());
    if (tether_up()) {
      // The tether carries the full-rate telemetry: keep the acoustic status in the record only.
      record(msg::topics::kMissionStatus.name, st.mission.SerializeAsString(),
             gateway::Recorder::kVehicleToSurface, kAcousticLink);
      return;
    }
    std::string b;
    for (const auto& [topic, m] : {std::pair<std::string_view, const google::protobuf::Message*>{
                                       msg::topics::kMissionStatus.name, &st.mission},
                                   {msg::topics::kNavState.name, &st.nav},
                                   {msg::topics::kPanelEstimate.name, &st.panel}}) {
      b = m->SerializeAsString();
      clients_pub.send_raw(topic, b);
      record(topic, b, gateway::Recorder::kVehicleToSurface, kAcousticLink);
    }
  };
  double refusal_log_s = 0;
  auto pump_acoustic = [&] {
    const auto now = link_clock();
    gateway::SurfaceAcousticLink::Output out;
    if (alink) {
      modem_in.clear();
      bool dropped = false;
      modem->pump(monotonic_s(), &modem_in, &dropped);
      if (dropped)
        driver.reset();
      if (!modem_in.empty()) {
        for (const auto& e : driver.feed(modem_in.data(), modem_in.size())) {
          if (e.kind != acoustic::ModemDriver::Event::Kind::kReceived)
            continue;
          const auto opened =
              alink->on_frame(e.payload, e.peer, now, &out, now.wall_s + vehicle_clock_offset_s);
          // Every refusal counts; the log names one a second at most (a flood stays readable).
          if (opened != acoustic::VerifyResult::kAccepted &&
              opened != acoustic::VerifyResult::kRepeat && monotonic_s() >= refusal_log_s) {
            refusal_log_s = monotonic_s() + 1.0;
            std::cerr << "triton-gateway: acoustic frame refused (" << acoustic::to_string(opened)
                      << ", modem address " << e.peer
                      << "); so far: " << acoustic::describe(alink->opener_counts()) << std::endl;
          }
        }
      }
      const double mono = now.pace_s;
      if (modem->connected() && !driver.busy(mono)) {
        if (auto again = driver.take_refused()) {
          if (!modem->write(driver.send(*again, true, mono)))
            driver.reset();
        } else if (auto frame = alink->next_frame(now, &out)) {
          // Keep the reservation and the sequence before the frame leaves: a restart never
          // reuses a counter nor a sequence.
          std::string why;
          if (!cfg.acoustic_state_path().empty() && alink->state() != acoustic_saved) {
            if (gateway::save_acoustic_state(cfg.acoustic_state_path(), alink->state(), &why))
              acoustic_saved = alink->state();
            else
              std::cerr << "triton-gateway: " << why << std::endl;
          }
          if (!modem->write(driver.send(*frame, true, mono)))
            driver.reset();
        }
      }
    }
    for (const auto& a : out.acks) {
      if (a.client.empty())
        continue;  // the gateway's own keep-alive ping
      if (msg::is_final(a.ack.result())) {
        relay.remember(a.ack, monotonic_s());
        keep_answers();
      }
      answer(a.client, a.ack);
    }
    for (auto& st : out.status)
      publish_acoustic_status(st);
    if (usbl_head) {
      bool dropped = false;
      usbl_in.clear();
      usbl_head->pump(monotonic_s(), &usbl_in, &dropped);
      const auto lines = usbl_pump.update(usbl_in, clock.now_s());
      for (const auto& said : lines.log)
        std::cerr << "triton-gateway: " << said << std::endl;
      for (const auto& fix : lines.fixes) {
        record("surface.usbl", fix.SerializeAsString(), gateway::Recorder::kGateway);
        if (alink)
          alink->submit_usbl(fix, now.pace_s);
      }
    }
  };

  auto heartbeat = [&](double now, telemetry::Heartbeat::State state) {
    auto hb = make_heartbeat(clients_pub, "triton-gateway", state, cfg.heartbeat().period_s(),
                             monotonic_s() - started, now);
    if (recorder && recorder->failed()) {
      hb.set_state(telemetry::Heartbeat::STATE_DEGRADED);
      hb.set_detail("recording stopped: " + recorder->error());
    } else if (!liveness.alive(kVehicleProcess))
      hb.set_detail("vehicle not heard on the tether");
    else if (!vehicle_cmd.connected())
      hb.set_detail("vehicle heard, but its command port is not connected");
    if (answered_write_failures > 0) {
      hb.set_state(telemetry::Heartbeat::STATE_DEGRADED);
      hb.set_detail(hb.detail() + (hb.detail().empty() ? "" : "; ") +
                    std::to_string(answered_write_failures) + " answer(s) not written to " +
                    answered_file->path());
    }
    emit(msg::topics::kHeartbeat.name, hb);
  };

  msg::Loop loop(clock);
  loop.add(vehicle_tlm.socket(), [&] { vehicle_tlm.dispatch_pending(); });
  loop.add(clients_cmd.socket(), from_clients);
  loop.add(vehicle_cmd.socket(), from_vehicle);
  loop.every_wall(cfg.heartbeat().period_s(), [&](double now) {
    heartbeat(now,
              tether_up() ? telemetry::Heartbeat::STATE_OK : telemetry::Heartbeat::STATE_DEGRADED);
    publish_links(now);
  });
  if (alink || usbl_head)
    loop.every_wall(0.005, [&](double) { pump_acoustic(); });
  if (cfg.link_ping_period_s() > 0)
    loop.every_wall(cfg.link_ping_period_s(), [&](double) { send_link_ping(); });
  if (alink && cfg.acoustic_keepalive_s() > 0) {
    // A quiet operator with the tether down: keep the vehicle hearing the surface.
    loop.every_wall(std::min(1.0, cfg.acoustic_keepalive_s()), [&](double now) {
      if (!router.keepalive_due(links(), monotonic_s()))
        return;
      std::string why;
      if (alink->submit("", router.make_ping("keepalive-", now), link_clock(), &why))
        router.acoustic_command(monotonic_s());
    });
  }
  if (recorder) {
    loop.every_wall(cfg.record_flush_s(), [&, shown = recorder->path()](double) mutable {
      recorder->flush();
      say_recording_failure();
      if (recorder->path() != shown) {
        shown = recorder->path();
        std::cerr << "triton-gateway: recording goes on in " << shown << std::endl;
      }
    });
  }
  loop.run();

  // Shutdown: pass on what was already received in both directions.
  from_clients();
  from_vehicle();
  while (vehicle_tlm.dispatch_pending() > 0) {
  }
  heartbeat(clock.now_s(), telemetry::Heartbeat::STATE_STOPPING);
  std::cerr << "triton-gateway: stopping on signal " << shutdown_signal() << " after relaying "
            << forwarded_tlm << " telemetry messages; " << cross_link_repeats
            << " resends answered from memory, not sent again" << std::endl;
  if (alink) {
    std::cerr << "triton-gateway: acoustic link: " << alink->delivered() << " commands delivered, "
              << alink->failed() << " failed, " << alink->transmissions()
              << " transmissions; modem " << driver.counts().sent << " sent, "
              << driver.counts().received
              << " received; frames in: " << acoustic::describe(alink->opener_counts())
              << std::endl;
  }
  if (usbl_head) {
    std::cerr << "triton-gateway: USBL lines: " << usbl_pump.counts().accepted << " accepted, "
              << usbl_pump.counts().rejected << " rejected" << std::endl;
  }
  if (recorder) {
    recorder->close();
    std::cerr << "triton-gateway: recorded " << recorder->messages() << " messages to "
              << recorder->files().size() << " file(s), the last " << recorder->path();
    if (recorder->deleted_files() > 0)
      std::cerr << " (" << recorder->deleted_files() << " oldest deleted for record_keep_mib)";
    if (recorder->failed())
      std::cerr << "; stopped early: " << recorder->error() << ", " << recorder->dropped()
                << " messages not recorded";
    std::cerr << std::endl;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return triton::node_main(argc, argv, "triton-gateway", kUsage, run, {"--record"});
}
