// triton-vehicle: the onboard node. Runs the autonomy pipeline (triton::autonomy::Autonomy:
// EKF, panel detector, docking manoeuvre, cascade control, mission phases) on the hardware
// interface: sensors in (hw.*), thruster set-points out; telemetry and camera frames on the
// tether PUB, commands on the tether ROUTER, each answered with the pipeline's ack.
//
// Clock: WALL on real hardware (updates paced by control_rate_hz), or SIM under triton-sim,
// whose hw.clock is read on the same socket as the sensors so a tick is handled after the
// sensor data of its step. On every tick the current set-points are sent stamped with the
// tick's time, so the simulator's lock-step mode works at any step size.
#include <unistd.h>

#include <google/protobuf/text_format.h>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "triton/autonomy/autonomy.hpp"
#include "triton/autonomy/input_buffer.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/config.hpp"
#include "triton/config/acoustic.pb.h"
#include "triton/config/vehicle.pb.h"
#include "triton/ledger_file.hpp"
#include "triton/link/acoustic_port.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/curve.hpp"
#include "triton/msg/loop.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/node.hpp"
#include "triton/phase.hpp"
#include "triton/proto_eigen.hpp"
#include "triton/shutdown.hpp"
#include "triton/state_file.hpp"
#include "triton/version.hpp"

namespace {

constexpr const char* kUsage = R"(usage: triton-vehicle [--config FILE] [--set FIELD=VALUE]...

The onboard autonomy node. Config schema: proto/triton/config/vehicle.proto
(triton.config.VehicleConfig); --set overrides a field, e.g.
  --set telemetry_bind=tcp://127.0.0.1:5600 --set heartbeat.period_s=0.2
  --set clock.source=SIM --set clock.sim_connect=tcp://127.0.0.1:5500
  --set nav.init_mode=INIT_TANK --set nav.init_x_m=-4
--acoustic FILE: also command/status over the acoustic modem (triton.config.VehicleLinkConfig,
  proto/triton/config/acoustic.proto, e.g. config/acoustic/vehicle_link.pbtxt).
--check: load and validate every config, calibration and model file the node would use
  (config_root's config/vehicle/ tree), build the pipeline, print what was loaded and exit
  0 (2 on a config error) without opening a socket.
)";

// The pipeline's configuration: the files under config_root, then the node's overrides.
triton::autonomy::AutonomyConfig autonomy_config(const triton::config::VehicleConfig& cfg) {
  triton::autonomy::AutonomyConfig a;
  const std::string root = cfg.config_root().empty() ? TRITON_SOURCE_DIR : cfg.config_root();
  try {
    a = triton::autonomy::load_config(root);
    if (cfg.manipulation()) {
      a.manipulation = triton::autonomy::load_manipulation_config(root);
      a.manipulation.enabled = true;
    }
  } catch (const std::exception& e) {
    // A missing or bad calibration, template or tuning file is a configuration problem:
    // exit 2 before any socket is bound.
    throw triton::config::ConfigError("onboard config under field 'config_root' ('" + root +
                                      "'): " + e.what());
  }
  a.nav.MergeFrom(cfg.nav());
  a.docking.MergeFrom(cfg.docking());
  a.executive.command_memory = cfg.command_memory();
  a.executive.responder = cfg.name();
  a.detect_period_s = cfg.detect_period_s();
  a.nav_init_timeout_s = cfg.nav_init_timeout_s();
  a.docked_hold_s = cfg.docked_hold_s();
  a.link_loss_s = cfg.link_loss_s();
  a.link_loss_escalate_s = cfg.link_loss_escalate_s();
  return a;
}

// Sensor messages that arrived since the last update.
void subscribe_inputs(triton::msg::Subscriber& hw, triton::autonomy::InputBuffer* in) {
  namespace t = triton::msg::topics;
  hw.on(t::kAhrs, [in](const triton::hw::AhrsAttitude& m) { in->add(m); });
  hw.on(t::kDvl, [in](const triton::hw::DvlVelocity& m) { in->add(m); });
  hw.on(t::kDepth, [in](const triton::hw::Depth& m) { in->add(m); });
  hw.on(t::kUsbl, [in](const triton::hw::UsblFix& m) { in->add(m); });
  hw.on(t::kArmJoints, [in](const triton::hw::ArmJointState& m) { in->add(m); });
  hw.on(t::kArmCurrents, [in](const triton::hw::ArmMotorCurrents& m) { in->add(m); });
  hw.on(t::kLeak, [in](const triton::hw::LeakStatus& m) { in->add(m); });
  hw.on(t::kBattery, [in](const triton::hw::BatteryStatus& m) { in->add(m); });
}

int run(const triton::NodeArgs& args) {
  using namespace triton;
  config::VehicleConfig cfg;
  load_node_config(args, &cfg);
  // --acoustic FILE: the acoustic link (docs/acoustic.md "Vehicle node").
  NodeArgs rest = args;
  const std::string acoustic_file = take_flag(&rest, "--acoustic").value_or("");
  bool check_only = false;
  for (auto it = rest.flags.begin(); it != rest.flags.end();) {
    if (*it == "--check") {
      check_only = true;
      it = rest.flags.erase(it);
    } else {
      ++it;
    }
  }
  reject_unexpected_args(rest);
  config::VehicleLinkConfig link_cfg;
  if (!acoustic_file.empty())
    link_cfg = config::load<config::VehicleLinkConfig>(acoustic_file);
  const bool sim_clock = cfg.clock().source() == config::ClockConfig::SIM;
  if (sim_clock && cfg.clock().sim_connect() != cfg.hardware_connect()) {
    throw config::ConfigError(
        "field 'clock.sim_connect': value '" + cfg.clock().sim_connect() +
        "' differs from hardware_connect '" + cfg.hardware_connect() +
        "': the vehicle reads hw.clock on the hardware socket, after the sensor data of the "
        "same step");
  }
  autonomy::Autonomy pipeline(autonomy_config(cfg));
  // Stale, undated or poor calibrations are not fatal (the drawing's values still run), but
  // the supervisor must know: one line each, at start and in --check.
  const std::string root = cfg.config_root().empty() ? TRITON_SOURCE_DIR : cfg.config_root();
  for (const auto& w : calibration::check_vehicle_calibrations(root, calibration::today_iso()))
    std::cerr << "triton-vehicle: calibration warning: " << w << std::endl;
  if (check_only) {
    std::cout << "triton-vehicle: config OK (config_root "
              << (cfg.config_root().empty() ? std::string(TRITON_SOURCE_DIR) : cfg.config_root())
              << ", manipulation " << (cfg.manipulation() ? "on" : "off")
              << (acoustic_file.empty() ? "" : ", acoustic link " + acoustic_file) << ")"
              << std::endl;
    return 0;
  }

  install_shutdown_handlers();
  // The commands answered before a restart: a resend is answered from them, not run again.
  std::unique_ptr<LedgerFile> ledger;
  if (!cfg.command_ledger_path().empty()) {
    ledger = std::make_unique<LedgerFile>(cfg.command_ledger_path(), cfg.command_memory());
    pipeline.restore_ledger(ledger->loaded());
    std::cerr << "triton-vehicle: command ledger " << ledger->path() << ": "
              << ledger->loaded().size() << " answered command(s) restored"
              << (ledger->torn() ? " (its torn last record, from a power loss, cut off)" : "")
              << std::endl;
  }
  unsigned long ledger_write_failures = 0;
  // The mission as it was before a restart: taken up at the first update (the clock's time).
  std::optional<state::MissionRecord> saved_mission;
  if (!cfg.mission_state_path().empty() && std::filesystem::exists(cfg.mission_state_path())) {
    saved_mission = triton::config::load<state::MissionRecord>(cfg.mission_state_path());
    try {
      autonomy::Autonomy::check(*saved_mission);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(cfg.mission_state_path() + ": " + e.what());
    }
    std::cerr << "triton-vehicle: mission state " << cfg.mission_state_path() << ": phase "
              << phase_name(saved_mission->phase()) << " before the restart" << std::endl;
  }
  std::string mission_written;  // the record last written, serialized without its stamp
  unsigned long mission_write_failures = 0;
  zmq::context_t ctx(1);
  WallClock wall;
  SteppedClock stepped;
  const Clock& clock = sim_clock ? static_cast<const Clock&>(stepped) : wall;
  unsigned long ticks = 0;
  const double started_wall = monotonic_s();

  // Tether sockets: CURVE with a ZAP handler admitting only the allowed keys (the gateway's),
  // or plain TCP on loopback endpoints only.
  const auto tether = msg::curve::server_security(ctx, cfg.curve_secret_key_file(),
                                                  cfg.curve_allowed_keys_file(), "triton-vehicle");
  std::string sec_log;
  auto tlm_ptr =
      msg::curve::make_publisher(ctx, cfg.telemetry_bind(), tether.security, 10000, &sec_log);
  std::cerr << "triton-vehicle: " << sec_log << std::endl;
  msg::Publisher& tlm = *tlm_ptr;
  tlm.set_source("triton-vehicle");
  msg::Publisher act(ctx, cfg.actuator_connect(), msg::Mode::kConnect);
  act.set_source("triton-vehicle");
  auto commands_ptr = msg::curve::make_command_server(ctx, cfg.command_bind(), tether.security,
                                                      &sec_log, "triton-vehicle");
  std::cerr << "triton-vehicle: " << sec_log << std::endl;
  msg::CommandServer& commands = *commands_ptr;
  msg::Subscriber hw(ctx, static_cast<int>(cfg.hw_receive_hwm()));
  std::unique_ptr<link::VehicleAcousticPort> acoustic_port;
  if (!acoustic_file.empty()) {
    acoustic_port = std::make_unique<link::VehicleAcousticPort>(link_cfg);
    std::cerr << "triton-vehicle: acoustic link via modem " << link_cfg.modem_connect()
              << std::endl;
  }
  acoustic::VehicleStatus last_status;  // what the next acoustic status frame carries

  std::cerr << "triton-vehicle: telemetry on " << tlm.endpoint() << ", commands on "
            << commands.endpoint() << ", hardware " << cfg.hardware_connect() << " -> "
            << cfg.actuator_connect() << ", clock " << (sim_clock ? "SIM" : "WALL") << ", control "
            << cfg.control_rate_hz() << " Hz" << std::endl;

  // What arrives between two updates, bounded in bytes (frames) and count (samples).
  autonomy::InputBuffer pending({static_cast<std::size_t>(cfg.max_pending_image_mib() * 1048576.0),
                                 cfg.max_pending_samples()});
  subscribe_inputs(hw, &pending);
  // Frames: the front camera feeds the panel detector, the down-looking stereo pair the
  // manipulation's detectors (when enabled); every camera is forwarded as JPEG.
  std::map<int, double> last_forward_s;
  hw.on(msg::topics::kCameraImage, [&](const hw::CameraImage& m) {
    const double stamp = m.header().stamp_s();
    auto [it, fresh] = last_forward_s.try_emplace(m.camera_id(), -1e18);
    (void)fresh;
    if (cfg.camera_forward_hz() > 0 && stamp - it->second >= 1.0 / cfg.camera_forward_hz() - 1e-6 &&
        m.encoding() == hw::ENCODING_BGR8 && m.width_px() > 0 && m.height_px() > 0 &&
        m.data().size() >= std::size_t{m.step_bytes()} * m.height_px()) {
      it->second = stamp;
      const cv::Mat bgr(static_cast<int>(m.height_px()), static_cast<int>(m.width_px()), CV_8UC3,
                        const_cast<char*>(m.data().data()), m.step_bytes());
      telemetry::CameraFrame f;
      std::vector<uchar> jpeg;
      if (cv::imencode(".jpg", bgr, jpeg,
                       {cv::IMWRITE_JPEG_QUALITY, static_cast<int>(cfg.camera_jpeg_quality())})) {
        *f.mutable_header() =
            tlm.header(msg::topics::kCameraFrame.name, stamp, m.header().frame_id());
        f.set_camera_id(m.camera_id());
        f.set_width_px(m.width_px());
        f.set_height_px(m.height_px());
        f.set_jpeg(jpeg.data(), jpeg.size());
        tlm.publish(msg::topics::kCameraFrame, f);
      }
    }
    if (m.camera_id() == common::CAMERA_FRONT || cfg.manipulation())
      pending.add(m);
  });
  double gripper_opening = 1.0;  // the last reading, unitless
  hw.on(msg::topics::kArmJoints,
        [&](const hw::ArmJointState& m) { gripper_opening = m.gripper_opening(); });
  hw.connect(cfg.hardware_connect());

  // The arm as the vehicle estimates it (only with the intervention enabled).
  auto arm_telemetry = [&](double now) {
    const autonomy::Manipulation* m = pipeline.manipulation();
    if (m == nullptr)
      return;
    telemetry::ArmState a;
    *a.mutable_header() = tlm.header(msg::topics::kArmState.name, now, "A");
    const autonomy::ManipReport& rep = m->report();
    a.set_homed(rep.homed);
    a.set_calibrated(m->servo().calibrated());
    const arm::JointVec q = m->q();
    for (int j = 0; j < q.size(); ++j) {
      a.add_q_rad(q(j));
      a.add_q_offset_rad(m->servo().offset()(j));
    }
    const Eigen::Isometry3d T_a_e = m->kinematics().fk(q);
    set_pose(a.mutable_t_a_e(), T_a_e);
    a.set_gripper_opening(gripper_opening);
    if (const auto& w = m->target()) {
      a.set_waypoint_name(w->name);
      set_vector3(a.mutable_waypoint_p_a_m(), w->p_a);
      a.set_waypoint_error_m((T_a_e.translation() - w->p_a).norm());
    }
    a.set_waypoints_reached(static_cast<std::uint32_t>(rep.waypoints.size()));
    if (!rep.waypoints.empty()) {
      const auto& w = rep.waypoints.back();
      a.set_reached_name(w.name);
      set_vector3(a.mutable_reached_p_a_m(), w.target_a);
      a.set_reached_error_m(w.error_est_m);
      a.set_reached_t_s(w.t_s);
    }
    a.set_stage(phase_name(autonomy::phase_of(m->stage())));
    tlm.publish(msg::topics::kArmState, a);
  };

  hw::ThrusterSetpoints setpoints;  // the last computed; zero thrust until the first update
  double next_status_s = -1e18, next_nav_s = -1e18, next_control_s = -1e18;
  unsigned long updates = 0;

  // Periodic schedules that keep their phase (no drift from the update grid); after a gap
  // they restart from now.
  auto due = [](double* next_s, double now, double period_s) {
    if (now < *next_s - 1e-6)
      return false;
    *next_s = *next_s < now - period_s ? now + period_s : *next_s + period_s;
    return true;
  };
  // Acks carry the node's header, as its telemetry does: source triton-vehicle and a
  // sequence of their own (tlm.ack, the topic the gateway publishes them on).
  auto stamped = [&](cmd::Ack ack) {
    *ack.mutable_header() = tlm.header(msg::topics::kAck.name, ack.header().stamp_s());
    return ack;
  };
  auto send_setpoints = [&](double now) {
    *setpoints.mutable_header() = act.header(msg::topics::kThrusters.name, now);
    act.publish(msg::topics::kThrusters, setpoints);
  };
  // One autonomy update on what arrived, with the commands received (acks to their senders).
  auto update = [&](double now, const std::vector<msg::CommandServer::Request>& reqs,
                    const std::vector<cmd::Command>& acoustic_cmds = {}) {
    for (const auto& r : reqs)
      pending.unbounded().commands.push_back(r.command);
    for (const auto& c : acoustic_cmds)
      pending.unbounded().commands.push_back(c);
    if (saved_mission) {
      std::cerr << "triton-vehicle: " << pipeline.restore(*saved_mission, now) << std::endl;
      saved_mission.reset();
    }
    autonomy::Outputs o = pipeline.update(pending.take(), now);
    if (!cfg.mission_state_path().empty()) {
      // Compared without its stamp (which changes every tick); written, as text, on a change.
      state::MissionRecord rec = pipeline.record(now);
      rec.clear_stamp_s();
      const std::string bytes = rec.SerializeAsString();
      if (bytes != mission_written) {
        rec.set_stamp_s(now);
        std::string text, why;
        google::protobuf::TextFormat::PrintToString(rec, &text);
        if (write_file_durably(cfg.mission_state_path(), text, &why))
          mission_written = bytes;
        else if (mission_write_failures++ == 0)
          std::cerr << "triton-vehicle: mission state not written: " << why << std::endl;
      }
    }
    for (auto& ack : o.acks) {
      ack = stamped(std::move(ack));
      std::string why;
      if (ledger && !ack.duplicate() && !ledger->append(ack, &why) && ledger_write_failures++ == 0)
        std::cerr << "triton-vehicle: " << why << " (a restart would run it again)" << std::endl;
    }
    // Acks of acoustic commands go back over the acoustic link.
    for (std::size_t j = 0; j < acoustic_cmds.size() && reqs.size() + j < o.acks.size(); ++j) {
      acoustic_port->ack(o.acks[reqs.size() + j], clock.pace_s());
      const std::string line = "triton-vehicle: " + msg::action_name(acoustic_cmds[j]) +
                               " (acoustic) -> " +
                               msg::result_name(o.acks[reqs.size() + j].result()) + "\n";
      std::fwrite(line.data(), 1, line.size(), stderr);
    }
    if (acoustic_port) {
      last_status.mission = o.mission;
      last_status.nav = o.nav;
      last_status.panel = o.panel;
      last_status.nav.mutable_header()->set_stamp_s(now);
    }
    ++updates;
    for (std::size_t i = 0; i < reqs.size() && i < o.acks.size(); ++i) {
      commands.reply(reqs[i].identity, o.acks[i]);
      const cmd::Ack& ack = o.acks[i];
      // One write per line: stderr is unbuffered and this is the command path.
      const std::string line = "triton-vehicle: " + msg::action_name(reqs[i].command) + " from " +
                               reqs[i].command.issuer() + " -> " + msg::result_name(ack.result()) +
                               (ack.duplicate() ? " (duplicate, not executed again)" : "") +
                               (ack.reason().empty() ? "" : ": " + ack.reason()) + "\n";
      std::fwrite(line.data(), 1, line.size(), stderr);
    }
    for (const auto& e : o.events) {
      const std::string line = "triton-vehicle: t=" + std::to_string(now) + " s: " + e + "\n";
      std::fwrite(line.data(), 1, line.size(), stderr);
    }
    setpoints = std::move(o.thrusters);
    if (o.arm_qdot.qdot_radps_size() > 0) {
      *o.arm_qdot.mutable_header() = act.header(msg::topics::kArmVelocity.name, now);
      act.publish(msg::topics::kArmVelocity, o.arm_qdot);
    }
    if (o.gripper) {
      *o.gripper->mutable_header() = act.header(msg::topics::kGripper.name, now);
      act.publish(msg::topics::kGripper, *o.gripper);
    }
    for (auto& d : o.detections) {
      // Stamped with the frame's exposure time when the detector gave it.
      const double stamp = d.header().stamp_s() > 0 ? d.header().stamp_s() : now;
      *d.mutable_header() = tlm.header(msg::topics::kDetection.name, stamp, d.header().frame_id());
      tlm.publish(msg::topics::kDetection, d);
    }
    // A phase change or an event goes out at once; otherwise at status_rate_hz.
    if (due(&next_status_s, now, 1.0 / cfg.status_rate_hz()) || !o.events.empty()) {
      for (const auto& e : o.events)
        o.mission.add_events(e);
      *o.mission.mutable_header() = tlm.header(msg::topics::kMissionStatus.name, now);
      tlm.publish(msg::topics::kMissionStatus, o.mission);
    }
    if (due(&next_nav_s, now, 1.0 / cfg.nav_rate_hz())) {
      *o.nav.mutable_header() = tlm.header(msg::topics::kNavState.name, now, "W");
      tlm.publish(msg::topics::kNavState, o.nav);
      *o.panel.mutable_header() = tlm.header(msg::topics::kPanelEstimate.name, now, "W");
      tlm.publish(msg::topics::kPanelEstimate, o.panel);
      *o.nav_health.mutable_header() = tlm.header(msg::topics::kNavHealth.name, now);
      tlm.publish(msg::topics::kNavHealth, o.nav_health);
      if (o.docking.step != docking::Step::kIdle) {
        o.control.set_docking_step(docking::to_string(o.docking.step));
        for (int k = 0; k < 4; ++k)
          o.control.add_docking_waypoint_error_p(o.docking.waypoint_error_p(k));
      }
      if (o.panel.initialised()) {
        for (int k = 0; k < 4; ++k)
          o.control.add_vehicle_p(o.docking.vehicle_p(k));
      }
      *o.control.mutable_header() = tlm.header(msg::topics::kControlStatus.name, now);
      tlm.publish(msg::topics::kControlStatus, o.control);
      arm_telemetry(now);
    }
  };
  auto control_tick = [&](double now) {
    if (due(&next_control_s, now, 1.0 / cfg.control_rate_hz()))
      update(now, {});
  };
  if (sim_clock) {
    hw.on(msg::topics::kClock, [&](const hw::SimClock& c) {
      if (!stepped.set(c.sim_time_s()))
        return;
      ++ticks;
      const double now = stepped.now_s();
      control_tick(now);
      send_setpoints(now);
    });
  }

  auto handle_commands = [&] {
    std::vector<msg::CommandServer::Request> reqs;
    while (auto req = commands.receive()) {
      if (req->command.issuer() == msg::kLinkPingIssuer && req->command.has_ping()) {
        // The gateway's tether link check: the surface is there. Answered here, outside the
        // mission (no update, no log line), for the gateway's latency figure.
        pending.unbounded().surface_heard = true;
        commands.reply(req->identity, stamped(msg::ack_for(req->command, cmd::RESULT_DONE,
                                                           "link ping", clock.now_s(), "")));
        continue;
      }
      reqs.push_back(std::move(*req));
    }
    if (!reqs.empty())
      update(clock.now_s(), reqs);  // answered now, not at the next tick
  };
  auto heartbeat = [&](double now, telemetry::Heartbeat::State state) {
    auto hb = make_heartbeat(tlm, "triton-vehicle", state, cfg.heartbeat().period_s(),
                             monotonic_s() - started_wall, now);
    if (sim_clock && ticks == 0)
      hb.set_detail("waiting for the simulator clock on " + cfg.hardware_connect());
    else
      hb.set_detail("phase " + phase_name(pipeline.phase()) + ", " + std::to_string(updates) +
                    " updates, " + std::to_string(hw.malformed()) + " malformed hw messages");
    if (ledger_write_failures > 0) {
      hb.set_state(telemetry::Heartbeat::STATE_DEGRADED);
      hb.set_detail(hb.detail() + "; " + std::to_string(ledger_write_failures) +
                    " command(s) not written to the ledger " + ledger->path());
    }
    if (pending.dropped_images() + pending.dropped_samples() > 0) {
      // Not a fault by itself: the updates fell behind once and the oldest inputs went.
      hb.set_detail(hb.detail() + "; inputs dropped while the update was behind: " +
                    std::to_string(pending.dropped_images()) + " frame(s), " +
                    std::to_string(pending.dropped_samples()) + " sample(s)");
    }
    if (mission_write_failures > 0) {
      hb.set_state(telemetry::Heartbeat::STATE_DEGRADED);
      hb.set_detail(hb.detail() + "; the mission state " + cfg.mission_state_path() +
                    " not written " + std::to_string(mission_write_failures) + " time(s)");
    }
    tlm.publish(msg::topics::kHeartbeat, hb);
  };

  msg::Loop loop(clock);
  loop.add(hw.socket(), [&] { hw.dispatch_pending(); });
  loop.add(commands.socket(), handle_commands);
  if (!sim_clock) {
    loop.every(1.0 / cfg.control_rate_hz(), [&](double now) {
      update(now, {});
      send_setpoints(now);
    });
  }
  loop.every_wall(cfg.heartbeat().period_s(), [&](double now) {
    heartbeat(now, sim_clock && ticks == 0 ? telemetry::Heartbeat::STATE_STARTING
                                           : telemetry::Heartbeat::STATE_OK);
  });
  std::uint64_t refused_logged = 0;
  double refusal_log_s = 0;
  if (acoustic_port) {
    loop.every_wall(0.01, [&](double now) {
      std::vector<cmd::Command> cmds;
      acoustic_port->poll(
          now, {clock.pace_s(), wall.now_s()}, [&](const cmd::Command& c) { cmds.push_back(c); },
          [&](const hw::UsblFix& f) {
            pending.add(f);
            // Relayed by the gateway: the surface is there.
            pending.unbounded().surface_heard = true;
          });
      if (!cmds.empty())
        update(now, {}, cmds);  // answered now, not at the next tick
      // Refused frames are counted by kind; the log names them once a second at most.
      const auto& vc = acoustic_port->endpoint().verifier_counts();
      if (acoustic::refused(vc) != refused_logged && monotonic_s() >= refusal_log_s) {
        refused_logged = acoustic::refused(vc);
        refusal_log_s = monotonic_s() + 1.0;
        std::cerr << "triton-vehicle: acoustic frames from the surface: " << acoustic::describe(vc)
                  << std::endl;
      }
    });
    loop.every_wall(link_cfg.status_period_s(), [&](double) {
      if (acoustic_port->connected())
        acoustic_port->status(last_status, clock.pace_s());
    });
  }
  loop.run();

  // Clean shutdown: answer every command already received, say goodbye, and
  // let ZeroMQ flush (linger) what was queued.
  handle_commands();
  heartbeat(clock.now_s(), telemetry::Heartbeat::STATE_STOPPING);
  std::cerr << "triton-vehicle: stopping on signal " << shutdown_signal()
            << " at t = " << clock.now_s() << " s in phase " << phase_name(pipeline.phase()) << ", "
            << updates << " updates" << std::endl;
  if (acoustic_port) {
    std::cerr << "triton-vehicle: acoustic frames from the surface: "
              << acoustic::describe(acoustic_port->endpoint().verifier_counts()) << "; "
              << acoustic_port->endpoint().counts().commands << " commands run" << std::endl;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return triton::node_main(argc, argv, "triton-vehicle", kUsage, run, {"--acoustic"});
}
