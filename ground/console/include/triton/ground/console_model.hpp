// The console's picture of the system, fed by telemetry. What the views show
// comes from here: latest messages, histories for the plots, the command
// ledger with ack states and latencies, peer liveness and the link alarm, the
// events log. No I/O: messages and the time they were received are passed in
// (live from the gateway socket, or from a recording), so tests drive it
// directly.
#pragma once

#include <QObject>

#include <array>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "triton/command.pb.h"
#include "triton/config/ground.pb.h"
#include "triton/hw.pb.h"
#include "triton/liveness.hpp"
#include "triton/mission_rules.hpp"
#include "triton/telemetry.pb.h"

namespace triton::ground {

// What happened to one command, as the operator sees it.
// kUnknown: the gateway lost track of it (RESULT_UNKNOWN): it may or may not have run.
enum class AckState {
  kSent,
  kAccepted,
  kInProgress,
  kRejected,
  kFailed,
  kDone,
  kNoAnswer,
  kUnknown
};
const char* ack_state_name(AckState s);

struct CommandRecord {
  std::string command_id;
  std::string action;  // "start", "abort", ...
  std::string issuer;  // who sent it (other consoles' commands are seen on tlm.ack)
  bool mine = false;   // sent by this console
  double sent_s = 0;   // console time of the first send, s
  unsigned sends = 0;  // sends of this command (1 + retries)
  AckState state = AckState::kSent;
  cmd::Result result = cmd::RESULT_UNSPECIFIED;
  std::string reason;
  double latency_s = -1;     // console: first send -> first ack, s (-1: none yet)
  double round_trip_s = -1;  // gateway: forward -> ack, s (-1: none yet)
  float progress = 0;        // with IN_PROGRESS, 0..1
};

struct Event {
  double t_s = 0;    // console time, s
  std::string kind;  // "phase", "mission", "command", "link", "process", "detection"
  std::string text;
};

// One sample of the vehicle relative to the panel (the paper's Figure 8).
struct RelativeSample {
  double t_s = 0;                    // vehicle clock, s since the first telemetry message
  double x_m = 0, y_m = 0, z_m = 0;  // p_p_b in P, m
  double yaw_rad = 0;                // heading relative to P, rad
};

struct PhaseMark {
  double t_s = 0;  // same time base as RelativeSample
  telemetry::Phase phase = telemetry::PHASE_UNSPECIFIED;
};

// A 2x2 covariance in a panel-frame plane, m^2.
struct Cov2 {
  double a = 0, b = 0, c = 0;  // [[a b][b c]]
};

struct PeerState {
  std::string name;
  bool alive = false;
  double last_heard_s = -1;  // console time, s
  double period_s = 0;
  telemetry::Heartbeat::State state = telemetry::Heartbeat::STATE_UNSPECIFIED;
  std::string detail;
  double uptime_s = 0;
  unsigned long beats = 0;
};

// The link alarm shown as the banner: kLost is red, kDegraded amber.
struct LinkAlarm {
  enum class Level { kOk, kDegraded, kLost };
  Level level = Level::kOk;
  std::string text;
};

struct ArmSample {
  double t_s = 0;                    // vehicle clock, s since the first telemetry message
  double x_m = 0, y_m = 0, z_m = 0;  // end-effector in A, m
  double error_m = 0;                // to the current waypoint, m (0 when none)
  std::string waypoint;              // the waypoint servoed to, "" when none
};

// A waypoint the arm servoed to (ArmState.waypoint_name), from when it began.
struct ArmWaypoint {
  double t_s = 0;  // same time base as ArmSample
  std::string name;
  double x_m = 0, y_m = 0, z_m = 0;  // in A, m
};

// A detection matched to a camera frame: the report on that camera whose
// stamp (exposure time) is nearest the frame's, and how far apart they are.
struct FrameDetection {
  telemetry::DetectionReport report;
  double age_s = 0;  // frame stamp - report stamp, s (0: made on this very frame)
};

struct CameraState {
  std::string jpeg;        // last frame
  double stamp_s = 0;      // exposure time (vehicle clock), s
  double received_s = -1;  // console time, s
  std::uint32_t width_px = 0, height_px = 0;
  std::deque<double> arrivals;  // console times of the recent frames, s (frame rate)
  unsigned long frames = 0;
};

class ConsoleModel : public QObject {
  Q_OBJECT

 public:
  // Throws std::invalid_argument on a config that makes no sense.
  explicit ConsoleModel(const config::GroundConfig& config, double start_s);

  // One telemetry message ([topic][payload], docs/protocol.md) received at
  // now_s on the console clock. False if the topic is unknown or the payload
  // does not parse (counted).
  bool ingest(std::string_view topic, std::string_view payload, double now_s);
  // Advance the console clock: liveness deadlines and command timeouts.
  void tick(double now_s);

  // The command path (this console's own commands).
  // queued = false: there was no connection to queue it to (yet).
  void command_sent(const cmd::Command& c, double now_s, bool queued = true);
  // A command that could not be queued at first now is.
  void command_queued(const std::string& command_id, double now_s);
  void command_resent(const std::string& command_id, double now_s);
  void command_unanswered(const std::string& command_id, double now_s);
  // An ack from the command socket (mine) or tlm.ack (anyone's).
  void ack_received(const cmd::Ack& a, double now_s);
  // A note from the console itself (e.g. "command not queued").
  void note(const std::string& kind, const std::string& text, double now_s);
  // Forget everything (replay seeks back by replaying from the start).
  void reset(double start_s);
  // Replay: nothing can be commanded (every legality is false, with why).
  void set_read_only(const std::string& why) { read_only_ = why; }
  const std::string& read_only() const { return read_only_; }

  // --- what the views read ---
  const config::GroundConfig& config() const { return config_; }
  double now_s() const { return now_s_; }
  const std::optional<telemetry::MissionStatus>& mission() const { return mission_; }
  double mission_received_s() const { return mission_received_s_; }
  // Legality of a command in the last reported mission state (not legal when
  // no mission status has been heard or the vehicle is not reachable).
  Legality legality(cmd::Command::ActionCase a) const;
  const std::optional<telemetry::NavState>& nav() const { return nav_; }
  const std::optional<telemetry::PanelEstimate>& panel() const { return panel_; }
  const std::optional<telemetry::NavHealth>& nav_health() const { return nav_health_; }
  const std::optional<telemetry::ControlStatus>& control() const { return control_; }
  const std::optional<telemetry::ArmState>& arm() const { return arm_; }
  const std::optional<telemetry::LinkStatus>& links() const { return links_; }
  // Command authority at the gateway (tlm.authority); nullopt if never heard.
  const std::optional<cmd::ControlState>& authority() const { return authority_; }
  // True when this console's issuer holds control.
  bool in_control() const;
  // Holding control at a gateway whose control lapses (ControlState.lapse_s > 0) and nothing
  // sent for a third of the lapse: time for a Ping, so that control lapses only when this
  // console is gone, not while its operator watches.
  bool keepalive_due(double now_s) const;
  double links_received_s() const { return links_received_s_; }
  // Last detection per target.
  const std::map<int, telemetry::DetectionReport>& detections() const { return detections_; }
  // For the frame of camera_id exposed at frame_stamp_s (vehicle clock): per
  // target, the report made on that camera's images nearest in stamp (the one
  // on that frame when there is one; else the latest before it; else the
  // earliest after it), with its age. Reports are kept for the last few
  // seconds per (target, camera).
  std::vector<FrameDetection> detections_for_frame(int camera_id, double frame_stamp_s) const;
  const std::map<int, CameraState>& cameras() const { return cameras_; }
  double frame_rate_hz(int camera_id) const;

  const std::deque<RelativeSample>& relative_history() const { return relative_; }
  const std::vector<PhaseMark>& phase_marks() const { return phase_marks_; }
  const std::deque<ArmSample>& arm_history() const { return arm_history_; }
  // The waypoints the arm servoed to, in order (a new entry at each change of
  // waypoint_name), within the plot window.
  const std::deque<ArmWaypoint>& arm_waypoints() const { return arm_waypoints_; }
  // Vehicle position covariance relative to the panel, in the P planes
  // (x_P, y_P) and (x_P, z_P): vehicle + panel position covariance rotated
  // into P (their cross-covariance is not on the wire). nullopt without both.
  std::optional<std::array<Cov2, 2>> relative_covariance() const;
  // The control set-point (estimate + pose error) in P, m; nullopt without one.
  std::optional<std::array<double, 3>> setpoint_p_m() const;
  // USBL fixes of the surface head ("surface.usbl": recorded by the gateway,
  // so seen in replays), newest last, per transponder role; with the console
  // time each was received.
  struct UsblSeen {
    hw::UsblFix fix;
    double received_s = 0;
  };
  const std::map<int, std::deque<UsblSeen>>& usbl_fixes() const { return usbl_; }
  // A point in W expressed in P with the current panel estimate; nullopt without one.
  std::optional<std::array<double, 3>> to_panel(double x_w, double y_w, double z_w) const;
  // Console time of the last accepted/rejected measurement of a sensor by
  // the filter ("usbl_vehicle", "usbl_panel", "vision_panel"); -1 if never.
  double last_update_s(const std::string& sensor) const;

  // The commands seen, oldest first: at most kMaxCommands (the oldest answered ones dropped).
  const std::vector<CommandRecord>& commands() const { return commands_; }
  static constexpr std::size_t kMaxCommands = 1000;
  const CommandRecord* command(const std::string& id) const;
  const std::deque<Event>& events() const { return events_; }
  unsigned long events_total() const { return events_total_; }
  std::vector<PeerState> peers() const;
  bool gateway_alive() const;
  bool vehicle_alive() const;
  // True when the tether link is up (from the gateway) and the gateway is alive.
  bool tether_up() const;
  bool acoustic_up() const;
  LinkAlarm alarm() const { return alarm_; }
  std::uint64_t received() const { return received_; }
  std::uint64_t malformed() const { return malformed_; }

 signals:
  void missionChanged();
  void phaseChanged(int phase);
  void navChanged();
  void armChanged();
  void detectionChanged();
  void cameraFrame(int camera_id);
  void linksChanged();
  void commandsChanged();
  void eventAdded();
  void alarmChanged();
  void authorityChanged();
  // After reset(): every view redraws from scratch.
  void modelReset();

 private:
  void add_event(const std::string& kind, const std::string& text, double now_s);
  double rel_time(double stamp_s);
  CommandRecord* find(const std::string& id);
  void update_alarm();
  void on_heartbeat(const telemetry::Heartbeat& hb, double now_s);
  void on_mission(const telemetry::MissionStatus& m, double now_s);
  void on_panel(const telemetry::PanelEstimate& p);
  void on_health(const telemetry::NavHealth& h, double now_s);
  void on_arm(const telemetry::ArmState& a);
  void on_camera(const telemetry::CameraFrame& f, double now_s);
  void on_links(const telemetry::LinkStatus& l, double now_s);

  config::GroundConfig config_;
  double start_s_ = 0;
  double now_s_ = 0;
  bool have_t0_ = false;
  double t0_s_ = 0;  // first telemetry stamp seen (vehicle clock)

  std::optional<telemetry::MissionStatus> mission_;
  double mission_received_s_ = -1;
  std::optional<telemetry::NavState> nav_;
  std::optional<telemetry::PanelEstimate> panel_;
  std::optional<telemetry::NavHealth> nav_health_;
  std::optional<telemetry::ControlStatus> control_;
  std::optional<telemetry::ArmState> arm_;
  std::optional<telemetry::LinkStatus> links_;
  std::optional<cmd::ControlState> authority_;
  std::string read_only_;
  double links_received_s_ = -1;
  std::map<int, telemetry::DetectionReport> detections_;
  // (target, camera) -> recent reports, oldest first.
  std::map<std::pair<int, int>, std::deque<telemetry::DetectionReport>> detection_history_;
  std::map<int, CameraState> cameras_;
  std::map<std::string, std::uint64_t> sensor_totals_;
  std::map<std::string, double> sensor_last_s_;
  std::map<int, std::deque<UsblSeen>> usbl_;

  std::deque<RelativeSample> relative_;
  std::vector<PhaseMark> phase_marks_;
  std::deque<ArmSample> arm_history_;
  std::deque<ArmWaypoint> arm_waypoints_;
  std::vector<CommandRecord> commands_;
  double last_sent_s_ = -1e18;  // the last command this console sent, console s
  CommandRecord* add_command(CommandRecord r);
  std::deque<Event> events_;
  unsigned long events_total_ = 0;

  Liveness liveness_;
  std::map<std::string, PeerState> peers_;
  LinkAlarm alarm_;
  std::uint64_t received_ = 0;
  std::uint64_t malformed_ = 0;
};

}  // namespace triton::ground
