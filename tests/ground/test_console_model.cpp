// The console model driven directly: the shared command-legality table
// against the real executive, ack states and latencies, the link alarm from
// heartbeats and link status, the covariance in the panel frame.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "triton/ground/console_model.hpp"
#include "triton/mission/executive.hpp"
#include "triton/mission_rules.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/topics.hpp"

using namespace triton;
using triton::ground::AckState;
using triton::ground::ConsoleModel;
using triton::ground::LinkAlarm;

namespace {

// An executive brought to `phase` (with step mode and pause as asked).
mission::Executive executive_in(telemetry::Phase phase, bool step_mode, bool paused) {
  mission::ExecutiveConfig cfg;
  cfg.phases_driven = true;
  mission::Executive e(cfg);
  int id = 0;
  auto send = [&](auto fill) {
    cmd::Command c;
    c.set_issuer("setup");
    c.set_command_id("setup-" + std::to_string(++id));
    fill(c);
    return e.handle(c, 1.0);
  };
  if (step_mode)
    send([](cmd::Command& c) { c.mutable_set_step_mode()->set_enabled(true); });
  if (phase != telemetry::PHASE_IDLE) {
    send([](cmd::Command& c) { c.mutable_start(); });
    if (phase != telemetry::PHASE_NAV_INIT)
      e.advance(phase, 2.0, "test");
  }
  if (paused)
    send([](cmd::Command& c) { c.mutable_pause(); });
  return e;
}

std::string bytes(const google::protobuf::Message& m) {
  std::string s;
  m.SerializeToString(&s);
  return s;
}

telemetry::Heartbeat beat(const std::string& process, double period_s) {
  telemetry::Heartbeat hb;
  hb.set_process(process);
  hb.set_period_s(period_s);
  hb.set_state(telemetry::Heartbeat::STATE_OK);
  return hb;
}

telemetry::LinkStatus tether(bool up) {
  telemetry::LinkStatus ls;
  auto* l = ls.add_links();
  l->set_name("tether");
  l->set_up(up);
  return ls;
}

config::GroundConfig ground_config() {
  config::GroundConfig c;
  c.set_missed_before_lost(4);
  c.set_connect_timeout_s(3);
  return c;
}

// The gateway's and the vehicle's heartbeats and the tether up, at t_s: every link healthy.
void hear_both_on_the_tether(ConsoleModel& m, double t_s) {
  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-gateway", 0.5)), t_s);
  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-vehicle", 0.5)), t_s);
  m.ingest(msg::topics::kLinkStatus.name, bytes(tether(true)), t_s);
}

}  // namespace

TEST(CommandLegality, MatchesTheExecutiveInEveryPhaseAndState) {
  const std::vector<std::pair<const char*, std::function<void(cmd::Command&)>>> actions = {
      {"start", [](cmd::Command& c) { c.mutable_start(); }},
      {"abort", [](cmd::Command& c) { c.mutable_abort(); }},
      {"pause", [](cmd::Command& c) { c.mutable_pause(); }},
      {"resume", [](cmd::Command& c) { c.mutable_resume(); }},
      {"step", [](cmd::Command& c) { c.mutable_step(); }},
      {"set_step_mode", [](cmd::Command& c) { c.mutable_set_step_mode()->set_enabled(false); }},
      {"ping", [](cmd::Command& c) { c.mutable_ping(); }},
  };
  int checked = 0, legal = 0;
  for (int p = telemetry::PHASE_IDLE; p <= telemetry::PHASE_ABORT; ++p) {
    const auto phase = static_cast<telemetry::Phase>(p);
    for (bool step_mode : {false, true}) {
      for (bool paused : {false, true}) {
        if (paused && !phase_active(phase))
          continue;  // pause is refused there; that state cannot be reached
        for (bool settling : {false, true}) {
          if (settling && phase != telemetry::PHASE_ABORT)
            continue;  // only ABORT has a manoeuvre that runs on in a final phase
          for (const auto& [name, fill] : actions) {
            mission::Executive e = executive_in(phase, step_mode, paused);
            e.set_settling(settling ? "abort back-off" : "");
            const telemetry::MissionStatus s = e.update(3.0);
            ASSERT_EQ(s.phase(), phase);
            ASSERT_EQ(s.paused(), paused);
            cmd::Command c;
            c.set_issuer("table");
            c.set_command_id("probe");
            fill(c);
            const Legality l = command_legality(c.action_case(), s);
            const cmd::Ack a = e.handle(c, 4.0);
            const bool took = a.result() == cmd::RESULT_ACCEPTED || a.result() == cmd::RESULT_DONE;
            EXPECT_EQ(l.legal, took)
                << name << " in " << phase_name(phase) << " step_mode " << step_mode << " waiting "
                << s.waiting_for_step() << " paused " << paused << " settling " << settling
                << ": vehicle says " << msg::result_name(a.result()) << " " << a.reason()
                << "; table says " << l.why;
            if (!l.legal) {
              EXPECT_FALSE(l.why.empty());
            }
            ++checked;
            legal += l.legal ? 1 : 0;
          }
        }
      }
    }
  }
  EXPECT_GT(checked, 300);
  EXPECT_GT(legal, 50);
  EXPECT_LT(legal, checked);
}

// A shift of commands does not grow the list for ever: beyond kMaxCommands the oldest answered
// ones go; one still waiting for its answer stays, and so do the newest.
TEST(ConsoleModel, CommandListIsBoundedKeepingTheOnesStillWaiting) {
  ConsoleModel m(ground_config(), 0.0);
  cmd::Command waiting;
  waiting.set_command_id("console-waiting");
  waiting.set_issuer("console");
  waiting.mutable_start();
  m.command_sent(waiting, 0.0);
  const std::size_t n = ConsoleModel::kMaxCommands + 500;
  for (std::size_t i = 0; i < n; ++i) {
    cmd::Command c;
    c.set_command_id("console-" + std::to_string(i));
    c.set_issuer("console");
    c.mutable_ping();
    m.command_sent(c, 1.0 + static_cast<double>(i));
    cmd::Ack a;
    a.set_command_id(c.command_id());
    a.set_issuer("console");
    a.set_result(cmd::RESULT_DONE);
    m.ack_received(a, 1.5 + static_cast<double>(i));
  }
  EXPECT_EQ(m.commands().size(), ConsoleModel::kMaxCommands);
  ASSERT_NE(m.command("console-waiting"), nullptr);
  EXPECT_EQ(m.command("console-waiting")->state, AckState::kSent);
  EXPECT_EQ(m.command("console-0"), nullptr);
  ASSERT_NE(m.command("console-" + std::to_string(n - 1)), nullptr);
  EXPECT_EQ(m.command("console-" + std::to_string(n - 1))->state, AckState::kDone);
  EXPECT_EQ(m.commands().back().command_id, "console-" + std::to_string(n - 1));
}

TEST(ConsoleModel, AckStatesAndLatencyOfMyCommands) {
  ConsoleModel m(ground_config(), 100.0);
  cmd::Command c;
  c.set_command_id("console-1");
  c.set_issuer("console");
  c.mutable_start();
  m.command_sent(c, 100.0);
  ASSERT_NE(m.command("console-1"), nullptr);
  EXPECT_EQ(m.command("console-1")->state, AckState::kSent);
  EXPECT_EQ(m.command("console-1")->action, "start");

  cmd::Ack a;
  a.set_command_id("console-1");
  a.set_issuer("console");
  a.set_result(cmd::RESULT_ACCEPTED);
  a.set_round_trip_s(0.004);
  m.ack_received(a, 100.025);
  const auto* r = m.command("console-1");
  EXPECT_EQ(r->state, AckState::kAccepted);
  EXPECT_NEAR(r->latency_s, 0.025, 1e-9);
  EXPECT_NEAR(r->round_trip_s, 0.004, 1e-12);
  // The same ack again on tlm.ack changes nothing; a later DONE moves it on.
  m.ack_received(a, 100.1);
  EXPECT_NEAR(m.command("console-1")->latency_s, 0.025, 1e-9);
  a.set_result(cmd::RESULT_DONE);
  m.ingest(msg::topics::kAck.name, bytes(a), 101.0);
  EXPECT_EQ(m.command("console-1")->state, AckState::kDone);
  // ...and a late ACCEPTED does not move it back.
  a.set_result(cmd::RESULT_ACCEPTED);
  m.ack_received(a, 101.5);
  EXPECT_EQ(m.command("console-1")->state, AckState::kDone);

  cmd::Command s;
  s.set_command_id("console-2");
  s.mutable_step();
  m.command_sent(s, 102.0);
  cmd::Ack rej;
  rej.set_command_id("console-2");
  rej.set_result(cmd::RESULT_TEMPORARILY_REJECTED);
  rej.set_reason("step not allowed: step mode is off");
  m.ack_received(rej, 102.01);
  EXPECT_EQ(m.command("console-2")->state, AckState::kRejected);
  EXPECT_EQ(m.command("console-2")->reason, "step not allowed: step mode is off");

  // The gateway lost track of one: outcome unknown, until the vehicle's own result comes.
  cmd::Command u;
  u.set_command_id("console-4");
  u.mutable_step();
  m.command_sent(u, 102.5);
  cmd::Ack unk;
  unk.set_command_id("console-4");
  unk.set_result(cmd::RESULT_UNKNOWN);
  m.ack_received(unk, 112.5);
  EXPECT_EQ(m.command("console-4")->state, AckState::kUnknown);
  EXPECT_STREQ(ack_state_name(AckState::kUnknown), "outcome unknown");
  unk.set_result(cmd::RESULT_DONE);
  m.ack_received(unk, 113.0);
  EXPECT_EQ(m.command("console-4")->state, AckState::kDone);
  unk.set_result(cmd::RESULT_UNKNOWN);
  m.ack_received(unk, 114.0);
  EXPECT_EQ(m.command("console-4")->state, AckState::kDone);

  cmd::Command q;
  q.set_command_id("console-3");
  q.mutable_ping();
  m.command_sent(q, 103.0);
  m.command_resent("console-3", 105.0);
  m.command_unanswered("console-3", 107.0);
  EXPECT_EQ(m.command("console-3")->state, AckState::kNoAnswer);
  EXPECT_EQ(m.command("console-3")->sends, 2u);

  // Someone else's command seen only on tlm.ack.
  cmd::Ack other;
  other.set_command_id("ctl-9");
  other.set_issuer("operator");
  other.set_result(cmd::RESULT_ACCEPTED);
  m.ingest(msg::topics::kAck.name, bytes(other), 108.0);
  ASSERT_NE(m.command("ctl-9"), nullptr);
  EXPECT_FALSE(m.command("ctl-9")->mine);
  EXPECT_EQ(m.command("ctl-9")->issuer, "operator");
}

TEST(ConsoleModel, LinkAlarmFollowsHeartbeatsAndTheTether) {
  ConsoleModel m(ground_config(), 0.0);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kDegraded);  // connecting
  m.tick(3.5);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kLost);
  EXPECT_NE(m.alarm().text.find("NO CONTACT WITH THE GATEWAY"), std::string::npos);

  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-gateway", 0.5)), 4.0);
  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-vehicle", 0.5)), 4.0);
  m.ingest(msg::topics::kLinkStatus.name, bytes(tether(true)), 4.0);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kOk) << m.alarm().text;
  EXPECT_TRUE(m.tether_up());

  m.ingest(msg::topics::kLinkStatus.name, bytes(tether(false)), 4.5);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kLost);
  EXPECT_NE(m.alarm().text.find("VEHICLE LINK LOST"), std::string::npos) << m.alarm().text;
  m.ingest(msg::topics::kLinkStatus.name, bytes(tether(true)), 4.6);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kOk);

  // Gateway silent: lost after missed_before_lost periods (4 x 0.5 s), not before.
  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-gateway", 0.5)), 5.0);
  m.ingest(msg::topics::kHeartbeat.name, bytes(beat("triton-vehicle", 0.5)), 5.0);
  m.tick(6.9);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kOk);
  m.tick(7.1);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kLost);
  EXPECT_FALSE(m.tether_up());
  EXPECT_FALSE(m.legality(cmd::Command::kStart).legal);
  bool logged = false;
  for (const auto& e : m.events())
    logged |= e.kind == "link" && e.text.find("NO CONTACT") != std::string::npos;
  EXPECT_TRUE(logged);
}

// The vehicle's link-loss failsafe outlives the loss: with every link back the console keeps
// an alarm up until the vehicle reports it released (the operator's Resume), and logs both.
TEST(ConsoleModel, LinkLossFailsafeStaysAlarmedUntilTheVehicleReleasesIt) {
  ConsoleModel m(ground_config(), 0.0);
  hear_both_on_the_tether(m, 1.0);
  telemetry::MissionStatus st;
  st.set_phase(telemetry::PHASE_DOCK_PUSH);
  st.set_paused(true);
  st.set_failsafe("stay docked and hold");
  st.set_surface_silent_s(0.4);
  m.ingest(msg::topics::kMissionStatus.name, bytes(st), 1.1);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kDegraded);
  EXPECT_NE(m.alarm().text.find("LINK-LOSS FAILSAFE: stay docked and hold"), std::string::npos)
      << m.alarm().text;
  EXPECT_TRUE(m.legality(cmd::Command::kResume).legal);  // the way out is open
  EXPECT_TRUE(m.legality(cmd::Command::kAbort).legal);
  st.clear_failsafe();
  st.set_paused(false);
  m.ingest(msg::topics::kMissionStatus.name, bytes(st), 2.0);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kOk) << m.alarm().text;
  std::vector<std::string> link_events;
  for (const auto& e : m.events())
    if (e.kind == "link")
      link_events.push_back(e.text);
  ASSERT_GE(link_events.size(), 2u);
  EXPECT_NE(link_events[link_events.size() - 2].find("LINK-LOSS FAILSAFE"), std::string::npos);
  EXPECT_EQ(link_events.back(), "links OK");
}

// A vehicle restarted with the arm out holds where a Resume cannot continue: the console says
// so in its alarm, and offers Abort but not Resume, with the vehicle's reason.
TEST(ConsoleModel, AHoldOnlyAnAbortCanEndOffersNoResume) {
  ConsoleModel m(ground_config(), 0.0);
  hear_both_on_the_tether(m, 1.0);
  telemetry::MissionStatus st;
  st.set_phase(telemetry::PHASE_VALVE_TURN);
  st.set_paused(true);
  st.set_failsafe("stay docked and hold");
  const std::string why = "restarted seated in VALVE_TURN (arm in valve turn): only an abort";
  st.set_resume_blocked(why);
  m.ingest(msg::topics::kMissionStatus.name, bytes(st), 1.1);
  EXPECT_EQ(m.alarm().level, LinkAlarm::Level::kDegraded);
  EXPECT_NE(m.alarm().text.find("RESUME NOT POSSIBLE: " + why), std::string::npos)
      << m.alarm().text;
  const Legality resume = m.legality(cmd::Command::kResume);
  EXPECT_FALSE(resume.legal);
  EXPECT_EQ(resume.why, why);
  EXPECT_TRUE(m.legality(cmd::Command::kAbort).legal);
}

TEST(ConsoleModel, CovarianceIsRotatedIntoThePanelFrame) {
  ConsoleModel m(ground_config(), 0.0);
  telemetry::NavState n;
  n.set_initialised(true);
  for (int i = 0; i < 36; ++i)
    n.add_covariance(0);
  n.set_covariance(0, 4.0);    // var x_W
  n.set_covariance(7, 1.0);    // var y_W
  n.set_covariance(14, 0.25);  // var z_W
  telemetry::PanelEstimate p;
  p.set_initialised(true);
  p.set_yaw_rad(M_PI / 2);  // x_P along y_W
  for (int i = 0; i < 36; ++i)
    p.add_covariance(0);
  m.ingest(msg::topics::kNavState.name, bytes(n), 1.0);
  m.ingest(msg::topics::kPanelEstimate.name, bytes(p), 1.0);
  auto cov = m.relative_covariance();
  ASSERT_TRUE(cov.has_value());
  EXPECT_NEAR((*cov)[0].a, 1.0, 1e-9);  // x_P = y_W
  EXPECT_NEAR((*cov)[0].c, 4.0, 1e-9);  // y_P = -x_W
  EXPECT_NEAR((*cov)[0].b, 0.0, 1e-9);
  EXPECT_NEAR((*cov)[1].c, 0.25, 1e-9);
  EXPECT_EQ(m.relative_history().size(), 1u);
}

TEST(ConsoleModel, MalformedAndUnknownTopicsAreCounted) {
  ConsoleModel m(ground_config(), 0.0);
  EXPECT_FALSE(m.ingest(msg::topics::kMissionStatus.name, "\xff\xff\xff", 1.0));
  EXPECT_EQ(m.malformed(), 1u);
  EXPECT_FALSE(m.ingest("tlm.future_topic", "", 1.0));
  EXPECT_EQ(m.malformed(), 1u);
  telemetry::MissionStatus s;
  s.set_phase(telemetry::PHASE_APPROACH);
  EXPECT_TRUE(m.ingest(msg::topics::kMissionStatus.name, bytes(s), 2.0));
  ASSERT_TRUE(m.mission().has_value());
  EXPECT_EQ(m.mission()->phase(), telemetry::PHASE_APPROACH);
  ASSERT_EQ(m.phase_marks().size(), 1u);
}

TEST(ConsoleModel, RejectsANonsenseConfig) {
  config::GroundConfig c = ground_config();
  c.set_plot_window_s(0);
  EXPECT_THROW(ConsoleModel(c, 0.0), std::invalid_argument);
}

TEST(ConsoleModel, UsblFixesOfTheSurfaceHeadInThePanelFrame) {
  ConsoleModel m(ground_config(), 0.0);
  EXPECT_FALSE(m.to_panel(1, 2, 3).has_value());  // no panel estimate yet
  telemetry::PanelEstimate p;
  p.set_initialised(true);
  p.mutable_p_w_p_m()->set_x(10);
  p.mutable_p_w_p_m()->set_y(5);
  p.mutable_p_w_p_m()->set_z(4);
  p.set_yaw_rad(M_PI);  // x_P along -x_W
  m.ingest(msg::topics::kPanelEstimate.name, bytes(p), 1.0);
  hw::UsblFix f;
  f.set_role(hw::TRANSPONDER_VEHICLE);
  f.mutable_p_w_m()->set_x(7);  // 3 m in front of the face
  f.mutable_p_w_m()->set_y(5.5);
  f.mutable_p_w_m()->set_z(4.2);
  f.set_sigma_m(1.0);
  for (int i = 0; i < 40; ++i)
    EXPECT_TRUE(m.ingest("surface.usbl", bytes(f), 2.0 + i));
  ASSERT_EQ(m.usbl_fixes().count(hw::TRANSPONDER_VEHICLE), 1u);
  const auto& q = m.usbl_fixes().at(hw::TRANSPONDER_VEHICLE);
  EXPECT_EQ(q.size(), 30u);  // bounded
  EXPECT_DOUBLE_EQ(q.back().received_s, 41.0);
  auto pp = m.to_panel(f.p_w_m().x(), f.p_w_m().y(), f.p_w_m().z());
  ASSERT_TRUE(pp.has_value());
  EXPECT_NEAR((*pp)[0], 3.0, 1e-9);
  EXPECT_NEAR((*pp)[1], -0.5, 1e-9);
  EXPECT_NEAR((*pp)[2], 0.2, 1e-9);
}

TEST(ConsoleModel, DetectionsMatchedToAFrameByCameraAndStamp) {
  ConsoleModel m(ground_config(), 0.0);
  auto report = [&](telemetry::DetectionTarget target, common::CameraId cam, double stamp_s,
                    unsigned inliers) {
    telemetry::DetectionReport d;
    d.mutable_header()->set_stamp_s(stamp_s);
    d.set_target(target);
    d.set_camera_id(cam);
    d.set_found(true);
    d.set_inliers(inliers);
    ASSERT_TRUE(m.ingest(msg::topics::kDetection.name, bytes(d), 1.0));
  };
  const auto valve = telemetry::DETECTION_TARGET_VALVE;
  report(valve, common::CAMERA_STEREO_LEFT, 10.0, 1);
  report(valve, common::CAMERA_STEREO_LEFT, 10.2, 2);
  report(valve, common::CAMERA_STEREO_LEFT, 10.4, 3);
  report(valve, common::CAMERA_STEREO_RIGHT, 10.2, 20);
  report(telemetry::DETECTION_TARGET_GRIPPER_MARKER, common::CAMERA_STEREO_LEFT, 10.2, 40);
  auto pick = [&](common::CameraId cam, double stamp_s) {
    std::map<int, std::pair<unsigned, double>> out;  // target -> (inliers, age)
    for (const auto& fd : m.detections_for_frame(cam, stamp_s))
      out[fd.report.target()] = {fd.report.inliers(), fd.age_s};
    return out;
  };
  // The report on the frame itself, per target, on that camera only.
  auto left = pick(common::CAMERA_STEREO_LEFT, 10.2);
  ASSERT_EQ(left.size(), 2u);
  EXPECT_EQ(left[valve].first, 2u);
  EXPECT_EQ(left[valve].second, 0.0);
  EXPECT_EQ(left[telemetry::DETECTION_TARGET_GRIPPER_MARKER].first, 40u);
  auto right = pick(common::CAMERA_STEREO_RIGHT, 10.2);
  ASSERT_EQ(right.size(), 1u);
  EXPECT_EQ(right[valve].first, 20u);
  // Between reports: the latest before the frame, with its age.
  left = pick(common::CAMERA_STEREO_LEFT, 10.3);
  EXPECT_EQ(left[valve].first, 2u);
  EXPECT_NEAR(left[valve].second, 0.1, 1e-9);
  // Before every report: the earliest after it (negative age).
  left = pick(common::CAMERA_STEREO_LEFT, 9.9);
  EXPECT_EQ(left[valve].first, 1u);
  EXPECT_NEAR(left[valve].second, -0.1, 1e-9);
  // Long after: the newest, old.
  left = pick(common::CAMERA_STEREO_LEFT, 13.4);
  EXPECT_EQ(left[valve].first, 3u);
  EXPECT_NEAR(left[valve].second, 3.0, 1e-9);
  // No report for the front camera.
  EXPECT_TRUE(m.detections_for_frame(common::CAMERA_FRONT, 10.2).empty());
  // Forgotten on reset.
  m.reset(2.0);
  EXPECT_TRUE(m.detections_for_frame(common::CAMERA_STEREO_LEFT, 10.2).empty());
}

TEST(ConsoleModel, ArmWaypointsInOrderWithTheirStart) {
  ConsoleModel m(ground_config(), 0.0);
  auto arm = [&](double t, const std::string& wp, double x) {
    telemetry::ArmState a;
    a.mutable_header()->set_stamp_s(t);
    a.set_waypoint_name(wp);
    a.mutable_waypoint_p_a_m()->set_x(x);
    a.set_waypoint_error_m(0.01);
    ASSERT_TRUE(m.ingest(msg::topics::kArmState.name, bytes(a), t));
  };
  arm(1.0, "", 0);
  arm(1.1, "valve_pre", 0.5);
  arm(1.2, "valve_pre", 0.51);  // re-planned: followed
  arm(1.3, "", 0);
  arm(1.4, "valve_pre", 0.52);  // the same name again after a gap: a new entry
  arm(1.5, "valve_manipulation", 0.6);
  const auto& w = m.arm_waypoints();
  ASSERT_EQ(w.size(), 3u);
  EXPECT_EQ(w[0].name, "valve_pre");
  EXPECT_DOUBLE_EQ(w[0].x_m, 0.51);
  EXPECT_NEAR(w[1].t_s - w[0].t_s, 0.3, 1e-9);
  EXPECT_EQ(w[2].name, "valve_manipulation");
  // The samples without a waypoint carry none (the plot's gaps).
  const auto& h = m.arm_history();
  ASSERT_EQ(h.size(), 6u);
  EXPECT_TRUE(h[0].waypoint.empty());
  EXPECT_EQ(h[0].error_m, 0.0);
  EXPECT_EQ(h[1].waypoint, "valve_pre");
}
