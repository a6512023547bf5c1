// triton-demo: what `./triton demo` runs. Starts triton-sim, triton-vehicle and
// triton-gateway as separate processes on loopback (the vehicle on the simulator's clock,
// the simulator in lock-step with it at N x real time), then supervises the mission like an
// operator on the surface: it starts it through the gateway, prints each phase as it
// begins and ends with the vehicle's estimated and the true distance to the panel (the
// truth comes from the simulator's truth socket, which the vehicle never sees), and ends
// with a summary and, with --report, a JSON report.
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/text_format.h>

#include "campaign.hpp"
#include "triton/clock.hpp"
#include "triton/config.hpp"
#include "triton/config/acoustic.pb.h"
#include "triton/geometry.hpp"
#include "triton/json.hpp"
#include "triton/link/failsafe.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/phase.hpp"
#include "triton/process.hpp"
#include "triton/shutdown.hpp"
#include "triton/sim.pb.h"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton/sim/topics.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: triton-demo --bin-dir DIR [--root DIR] [--scenario NAME] [--seed N]
                   [--rate N] [--max-sim-time S] [--report PATH] [--abort-in PHASE]
                   [--record PATH | --no-record] [--intervention | --docking-only]
                   [--headless] [--link-loss-in PHASE [--link-loss-s S]]

Runs the simulated docking intervention through the real processes: triton-sim
(config/scenarios/NAME.pbtxt, lock-step with the vehicle), triton-vehicle (on the
simulator's clock) and triton-gateway, on free loopback ports, and supervises it
from the surface side: the mission is started through the gateway and every phase
is printed as it begins and ends with the estimated and true distance to the panel.

  --root DIR          source tree (configs, scenarios, assets); default: the
                      parent of --bin-dir's build tree, else the working directory
  --scenario NAME     tank (default), tank_currents or sea
  --seed N            simulator seed (default: the scenario's)
  --world W           nominal (default: the world exactly as the vehicle's files describe
                      it) or as-built (drawn around the drawings from the seed)
  --rate N            simulated seconds per wall second (default 5; 0 = as fast
                      as the processes go)
  --max-sim-time S    give up after S simulated seconds (default 600, sea 900)
  --report PATH       write the JSON report there
  --record PATH       the gateway records every message it bridges to this MCAP
                      file (default ROOT/runs/<UTC time>/surface.mcap)
  --no-record         no recording
  --no-acoustic       no acoustic link; by default triton-modem-emu carries commands
                      and status beside the tether (range from the simulator's truth),
                      and at sea the USBL fixes from the simulated surface head
                      (USBLLONG over TCP) reach the vehicle through the gateway and
                      the acoustic link
  --abort-in PHASE    the operator aborts as soon as PHASE (e.g. DOCK_APPROACH)
                      begins; the run then shows the abort manoeuvre
  --link-loss-in PHASE  the surface is lost as soon as PHASE begins: the gateway is
                      killed (no tether link pings, no acoustic frames); the vehicle's
                      link-loss failsafe must act after --link-loss-s (default 10 s,
                      simulated) as docs/acoustic.md's table says; the demo watches
                      the vehicle on its own tether port meanwhile, restarts the
                      gateway 20 s after the failsafe, and the operator resumes
  --docking-only      dock, hold, undock; the default (--intervention) runs the
                      whole intervention once docked: valve turn, hot-stab unplug,
                      undock, redock, plug, arm park, undock
  --headless          never open the console (triton-ground); without it the
                      console opens when a display ($DISPLAY) is present, shows
                      the run, and the demo ends when its window is closed
Exit 0 when the mission succeeded (docked with the probes seated, undocked, no
collision) or, with --abort-in, when the abort finished without a collision;
1 when it failed, 2 on a usage error.
)";

struct Options {
  std::string bin_dir, root, scenario = "tank", report, abort_in, record, link_loss_in;
  std::string world = "nominal";  // or "as-built" (triton-sim --world)
  double link_loss_s = 10;        // the vehicle's link_loss_s with --link-loss-in, s
  double outage_hold_s = 20;      // the surface stays away this long after the failsafe, s
  bool no_record = false;
  bool intervention = true;
  bool acoustic = true;
  std::uint64_t seed = 0;
  double rate = 5;
  double max_sim_s = 0;
  bool headless = false;
};

using Vec4 = Eigen::Vector4d;

Eigen::Isometry3d iso(const triton::common::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(p.p_m().x(), p.p_m().y(), p.p_m().z());
  T.linear() = Eigen::Quaterniond(p.q().w(), p.q().x(), p.q().y(), p.q().z())
                   .normalized()
                   .toRotationMatrix();
  return T;
}

// True vehicle pose in the panel frame: x y z (m), yaw (rad, 0 = facing the panel).
Vec4 true_p(const triton::sim::GroundTruth& g) {
  const Eigen::Isometry3d T_p_b = iso(g.t_w_p()).inverse() * iso(g.t_w_b());
  const Eigen::Matrix3d& R = T_p_b.linear();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  return Vec4(T_p_b.translation().x(), T_p_b.translation().y(), T_p_b.translation().z(),
              triton::geometry::wrap_pi(yaw - M_PI));
}

long peak_rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0)
      return std::stol(line.substr(6));
  }
  return -1;
}

// CPU time (user + system) the process has used so far, s; -1 if unknown.
double cpu_s(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  std::getline(f, stat);               // one line
  const auto close = stat.rfind(')');  // the command name may hold spaces
  if (close == std::string::npos)
    return -1;
  std::istringstream in(stat.substr(close + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {
    if (i == 14)
      utime = std::stoull(field);
    if (i == 15)
      stime = std::stoull(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

struct PhaseRecord {
  std::string name;
  double start_s = 0, end_s = -1;
  std::string result;
};

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

std::string xyz_json(const Vec4& v) {
  using triton::json::number;
  return "{\"x\": " + number(v(0)) + ", \"y\": " + number(v(1)) + ", \"z\": " + number(v(2)) + "}";
}

int parse(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc)
        throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--bin-dir")
      o->bin_dir = value();
    else if (a == "--root")
      o->root = value();
    else if (a == "--config-dir")
      o->root = value() + "/..";  // the older form: the config folder of the source tree
    else if (a == "--scenario")
      o->scenario = value();
    else if (a == "--seed")
      o->seed = std::stoull(value());
    else if (a == "--world") {
      o->world = value();
      if (o->world != "nominal" && o->world != "as-built")
        throw std::invalid_argument("--world: '" + o->world + "' is neither nominal nor as-built");
    } else if (a == "--rate")
      o->rate = std::stod(value());
    else if (a == "--max-sim-time")
      o->max_sim_s = std::stod(value());
    else if (a == "--report")
      o->report = value();
    else if (a == "--record")
      o->record = value();
    else if (a == "--intervention")
      o->intervention = true;
    else if (a == "--docking-only")
      o->intervention = false;
    else if (a == "--no-acoustic")
      o->acoustic = false;
    else if (a == "--no-record")
      o->no_record = true;
    else if (a == "--abort-in")
      o->abort_in = value();
    else if (a == "--headless")
      o->headless = true;
    else if (a == "--link-loss-in")
      o->link_loss_in = value();
    else if (a == "--link-loss-s")
      o->link_loss_s = std::stod(value());
    else if (a == "--help" || a == "-h")
      return 0;
    else
      throw std::invalid_argument("unknown argument '" + a + "'");
  }
  if (o->bin_dir.empty())
    throw std::invalid_argument("--bin-dir is required");
  if (o->root.empty())
    o->root = ".";
  if (!(o->rate >= 0) || o->rate > 10000)
    throw std::invalid_argument("--rate " + std::to_string(o->rate) + " is not in [0, 10000]");
  triton::telemetry::Phase p;
  if (!o->abort_in.empty() && !triton::telemetry::Phase_Parse("PHASE_" + o->abort_in, &p))
    throw std::invalid_argument("--abort-in: '" + o->abort_in + "' is not a phase name");
  if (!o->link_loss_in.empty() && !triton::telemetry::Phase_Parse("PHASE_" + o->link_loss_in, &p))
    throw std::invalid_argument("--link-loss-in: '" + o->link_loss_in + "' is not a phase name");
  if (!(o->link_loss_s > 0) || o->link_loss_s > 3600)
    throw std::invalid_argument("--link-loss-s " + std::to_string(o->link_loss_s) +
                                " is not in (0, 3600]");
  if (!o->no_record && o->record.empty()) {
    char stamp[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", std::gmtime(&now));
    o->record = o->root + "/runs/" + stamp + "/surface.mcap";
  }
  if (o->max_sim_s <= 0)
    o->max_sim_s = o->scenario.rfind("sea", 0) == 0 ? 900 : 600;
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace triton;
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // line by line, also into a pipe or a file
  Options opt;
  try {
    if (parse(argc, argv, &opt) == 0) {
      std::cout << kUsage;
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "triton-demo: " << e.what() << "\n" << kUsage;
    return 2;
  }
  const std::string scenario_file = opt.root + "/config/scenarios/" + opt.scenario + ".pbtxt";
  config::SimConfig scfg;
  try {
    scfg = sim::load_scenario(scenario_file);
  } catch (const std::exception& e) {
    std::cerr << "triton-demo: scenario '" << opt.scenario << "': " << e.what() << std::endl;
    return 2;
  }
  // What the operators know, as the scenario declares it: a measured start or USBL fixes.
  const bool tank = scfg.operators().start() != config::SimOperators::USBL_START;
  const std::uint64_t seed = opt.seed != 0 ? opt.seed : scfg.seed();

  install_shutdown_handlers();
  auto port = [] { return "tcp://127.0.0.1:" + std::to_string(free_tcp_port()); };
  const std::string s_hw = port(), s_act = port(), s_truth = port(), s_surf = port();
  const std::string vt = port(), vc = port(), gt = port(), gc = port();
  std::string log_dir = "/tmp/triton-demo-XXXXXX";
  if (::mkdtemp(log_dir.data()) == nullptr) {
    std::perror("triton-demo: mkdtemp");
    return 1;
  }
  const std::string cfg_dir = opt.root + "/config";
  const double wall0 = monotonic_s();
  std::cout << "[demo] scenario " << opt.scenario << ", seed " << seed << ", rate "
            << (opt.rate > 0 ? std::to_string(opt.rate).substr(0, 5) + "x" : "as fast as possible")
            << "; logs in " << log_dir << std::endl;

  // The acoustic link: an HMAC key per node (the surface's seals what the gateway sends, the
  // vehicle's what the vehicle sends; both ends hold both), the modem emulator between them,
  // the vehicle's link config written next to the logs.
  const bool sea_usbl = opt.acoustic && scfg.usbl().enabled() && !tank;
  const std::string m_surf = port(), m_veh = port(), usbl_listen = port();
  const std::string surface_key = log_dir + "/acoustic_surface.key",
                    vehicle_key = log_dir + "/acoustic_vehicle.key",
                    link_file = log_dir + "/vehicle_link.pbtxt";
  std::unique_ptr<Subprocess> modem;
  if (opt.acoustic) {
    std::string out;
    for (const auto& key : {surface_key, vehicle_key}) {
      if (run_capture({opt.bin_dir + "/triton-keygen", "--acoustic", key}, &out) != 0) {
        std::cerr << "triton-demo: triton-keygen --acoustic failed: " << out << std::endl;
        return 1;
      }
    }
    config::VehicleLinkConfig link;
    try {
      link = config::load<config::VehicleLinkConfig>(cfg_dir + "/acoustic/vehicle_link.pbtxt");
    } catch (const std::exception& e) {
      std::cerr << "triton-demo: " << e.what() << std::endl;
      return 2;
    }
    link.set_modem_connect(m_veh);
    link.mutable_acoustic()->mutable_auth()->set_surface_key_file(surface_key);
    link.mutable_acoustic()->mutable_auth()->set_vehicle_key_file(vehicle_key);
    link.set_state_path(log_dir + "/vehicle_acoustic.state");
    std::string text;
    google::protobuf::TextFormat::PrintToString(link, &text);
    std::ofstream(link_file) << "# written by triton-demo from config/acoustic/vehicle_link.pbtxt\n"
                             << text;
    const auto& head = scfg.usbl().head_w_m();
    modem = std::make_unique<Subprocess>(
        std::vector<std::string>{
            opt.bin_dir + "/triton-modem-emu", "--config", cfg_dir + "/acoustic/modem_emu.pbtxt",
            "--set", "surface_listen=" + m_surf, "--set", "vehicle_listen=" + m_veh, "--set",
            "truth_connect=" + s_truth, "--set", "surface_n_m=" + std::to_string(head.x()), "--set",
            "surface_e_m=" + std::to_string(head.y()), "--set",
            "surface_d_m=" + std::to_string(head.z())},
        log_dir + "/modem.log");
  }

  std::vector<std::string> vargs{
      opt.bin_dir + "/triton-vehicle", "--config", cfg_dir + "/vehicle.pbtxt", "--set",
      "telemetry_bind=" + vt, "--set", "command_bind=" + vc, "--set", "hardware_connect=" + s_hw,
      "--set", "actuator_connect=" + s_act, "--set", "clock.source=SIM", "--set",
      "clock.sim_connect=" + s_hw, "--set", "config_root=" + opt.root,
      // This run's own: a state left by an earlier run is not this
      // vehicle's (the shipped config keeps them under var/).
      "--set", "mission_state_path=" + log_dir + "/vehicle_mission.pbtxt", "--set",
      "command_ledger_path=" + log_dir + "/vehicle_ledger"};
  // The shipped config runs the whole intervention; --docking-only turns it off.
  vargs.insert(vargs.end(),
               {"--set", std::string("manipulation=") + (opt.intervention ? "true" : "false")});
  if (!opt.link_loss_in.empty())
    vargs.insert(vargs.end(), {"--set", "link_loss_s=" + std::to_string(opt.link_loss_s)});
  if (opt.acoustic)
    vargs.push_back("--acoustic=" + link_file);
  if (tank) {
    // The operators put the vehicle at a known start (as in the paper's tank).
    const auto& p = scfg.initial_pose_w();
    for (const auto& [k, v] :
         std::vector<std::pair<std::string, double>>{{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}) {
      vargs.insert(vargs.end(), {"--set", "nav.init_" + k + "_m=" + std::to_string(v)});
    }
    vargs.insert(vargs.end(), {"--set", "nav.init_mode=INIT_TANK"});
  } else {
    vargs.insert(vargs.end(), {"--set", "nav.init_mode=INIT_USBL"});
  }
  auto vehicle = std::make_unique<Subprocess>(vargs, log_dir + "/vehicle.log");
  std::vector<std::string> gargs{
      opt.bin_dir + "/triton-gateway", "--config", cfg_dir + "/gateway.pbtxt", "--set",
      "vehicle_telemetry_connect=" + vt, "--set", "vehicle_command_connect=" + vc, "--set",
      "client_telemetry_bind=" + gt, "--set", "client_command_bind=" + gc,
      // The gateway pings on the wall clock, the vehicle counts silence on the simulated one:
      // at --rate 0 (up to ~70x) a 1 s ping period would read as 70 s of silence.
      "--set", "link_ping_period_s=0.05", "--set",
      "answered_path=" + log_dir + "/gateway_answered"};
  if (opt.acoustic) {
    const auto& u = scfg.usbl();
    gargs.insert(gargs.end(), {"--set", "acoustic_modem_connect=" + m_surf, "--set",
                               "acoustic.auth.surface_key_file=" + surface_key, "--set",
                               "acoustic.auth.vehicle_key_file=" + vehicle_key, "--set",
                               "acoustic_state_path=" + log_dir + "/gateway_acoustic.state"});
    if (sea_usbl) {
      gargs.insert(gargs.end(),
                   {"--set", "usbl_connect=" + usbl_listen, "--set",
                    "acoustic.usbl.vehicle_address=" + std::to_string(u.vehicle_id()), "--set",
                    "acoustic.usbl.panel_address=" + std::to_string(u.panel_id()), "--set",
                    "acoustic.usbl.head_n_m=" + std::to_string(u.head_w_m().x()), "--set",
                    "acoustic.usbl.head_e_m=" + std::to_string(u.head_w_m().y()), "--set",
                    "acoustic.usbl.head_d_m=" + std::to_string(u.head_w_m().z()),
                    // The simulator's head stamps simulated time, the gateway's clock is the
                    // wall's: nothing to compare.
                    "--set", "acoustic.usbl.max_clock_offset_s=0"});
    }
  }
  if (!opt.no_record) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(opt.record).parent_path(), ec);
    if (ec) {
      std::cerr << "triton-demo: cannot create the folder of " << opt.record << ": " << ec.message()
                << std::endl;
      return 2;
    }
    gargs.insert(gargs.end(), {"--set", "record_path=" + opt.record});
    std::cout << "[demo] recording the surface side to " << opt.record << std::endl;
  }
  auto gateway = std::make_unique<Subprocess>(gargs, log_dir + "/gateway.log");
  // --link-loss-in: the gateway restarted after the outage records to a file of its own.
  std::vector<std::string> gargs_after = gargs;
  for (auto& a : gargs_after) {
    if (a.rfind("record_path=", 0) == 0) {
      std::string path = a.substr(12);
      const auto dot = path.rfind(".mcap");
      path = dot == std::string::npos ? path + ".after-outage" : path.insert(dot, ".after-outage");
      a = "record_path=" + path;
    }
  }

  zmq::context_t ctx(1);
  msg::Subscriber tlm(ctx);
  msg::Subscriber truth_sub(ctx);
  std::optional<telemetry::MissionStatus> mission;
  std::optional<telemetry::ControlStatus> control;
  std::optional<telemetry::PanelEstimate> panel;
  std::deque<telemetry::ArmState> arm_queue;
  bool vehicle_heard = false;
  tlm.on(msg::topics::kHeartbeat, [&](const telemetry::Heartbeat& h) {
    if (h.process() == "triton-vehicle")
      vehicle_heard = true;
  });
  std::deque<telemetry::ControlStatus> control_queue;
  std::deque<telemetry::MissionStatus> mission_queue;
  tlm.on(msg::topics::kMissionStatus,
         [&](const telemetry::MissionStatus& m) { mission_queue.push_back(m); });
  tlm.on(msg::topics::kControlStatus,
         [&](const telemetry::ControlStatus& m) { control_queue.push_back(m); });
  tlm.on(msg::topics::kPanelEstimate, [&](const telemetry::PanelEstimate& m) { panel = m; });
  tlm.on(msg::topics::kArmState, [&](const telemetry::ArmState& m) { arm_queue.push_back(m); });
  tlm.connect(gt);
  // --link-loss-in: while the gateway is down the demo watches the vehicle on its tether PUB.
  struct LinkLoss {
    bool started = false, detected = false, restarted = false, resumed = false;
    double start_sim_s = -1, detected_sim_s = -1, restart_sim_s = -1;
    std::string phase, action;
    double silent_s = -1;                               // the vehicle's own count at the failsafe
    Eigen::Vector3d p_w_m = Eigen::Vector3d::Zero();    // true position at the failsafe
    double moved_m = 0;                                 // true displacement since the failsafe
    bool docked_at_loss = false, stayed_docked = true;  // seated at the failsafe, and after
  } loss;
  msg::Subscriber direct(ctx);
  direct.on(msg::topics::kMissionStatus, [&](const telemetry::MissionStatus& m) {
    if (loss.started && !loss.restarted)
      mission_queue.push_back(m);
  });
  // The last two minutes of simulated time: a waypoint reached while the surface is lost is
  // reported only when the link is back, tens of seconds later.
  constexpr double kTruthSpanS = 120;
  std::deque<sim::GroundTruth> truths;
  std::optional<sim::GroundTruth> truth;
  truth_sub.on(sim::topics::kGroundTruth, [&](const sim::GroundTruth& g) {
    truth = g;
    truths.push_back(g);
    while (truths.back().header().stamp_s() - truths.front().header().stamp_s() > kTruthSpanS)
      truths.pop_front();
  });
  truth_sub.connect(s_truth);

  auto fail_early = [&](const std::string& why) {
    std::cerr << "[demo] " << why << "; see the logs in " << log_dir << std::endl;
    return 1;
  };
  // 1. The vehicle is up and heard through the gateway before the simulator starts.
  for (double t0 = monotonic_s(); !vehicle_heard && monotonic_s() - t0 < 20;) {
    tlm.poll(std::chrono::milliseconds(50));
    if (shutdown_requested())
      return 1;
  }
  if (!vehicle_heard)
    return fail_early("the vehicle's heartbeat never came through the gateway");
  std::vector<std::string> sargs{opt.bin_dir + "/triton-sim",
                                 "--scenario",
                                 scenario_file,
                                 "--root",
                                 opt.root,
                                 "--rate",
                                 std::to_string(opt.rate),
                                 "--seed",
                                 std::to_string(seed),
                                 "--world",
                                 opt.world,
                                 "--set",
                                 "step_s=0.1",
                                 "--set",
                                 "lockstep=true",
                                 "--set",
                                 "truth_rate_hz=10",
                                 "--set",
                                 "hw_bind=" + s_hw,
                                 "--set",
                                 "actuator_bind=" + s_act,
                                 "--set",
                                 "truth_bind=" + s_truth,
                                 "--set",
                                 "surface_bind=" + s_surf};
  if (sea_usbl) {
    // The vehicle gets its USBL fixes the way it would at sea: from the surface head through
    // the gateway and the acoustic link, not straight from the simulator.
    sargs.insert(sargs.end(), {"--set", "usbllong_listen=" + usbl_listen, "--set",
                               "deliver_usbl_to_vehicle=false"});
  }
  auto simulator = std::make_unique<Subprocess>(sargs, log_dir + "/sim.log");
  // The console for the supervisor, when there is a display to show it on.
  std::unique_ptr<Subprocess> console;
  const std::string console_bin = opt.bin_dir + "/triton-ground";
  if (!opt.headless && std::getenv("DISPLAY") != nullptr &&
      ::access(console_bin.c_str(), X_OK) == 0) {
    console = std::make_unique<Subprocess>(
        std::vector<std::string>{console_bin, "--set", "gateway_telemetry_connect=" + gt, "--set",
                                 "gateway_command_connect=" + gc, "--set", "issuer=supervisor"},
        log_dir + "/ground.log");
    std::printf("[demo] console opened on %s (triton-ground)\n", std::getenv("DISPLAY"));
  }
  std::printf("[demo] processes up after %.1f s: triton-vehicle, triton-gateway, triton-sim\n",
              monotonic_s() - wall0);

  // 2. The vehicle runs on the simulator's clock and the truth flows.
  for (double t0 = monotonic_s();
       !(truth && !mission_queue.empty() && mission_queue.back().header().stamp_s() > 0);) {
    tlm.poll(std::chrono::milliseconds(20));
    truth_sub.dispatch_pending();
    if (monotonic_s() - t0 > 30 || shutdown_requested())
      return fail_early("no simulated time from the vehicle or no ground truth after 30 s");
  }

  // 3. The operator starts the mission through the gateway.
  msg::CommandClient client(ctx, gc, "demo-supervisor");
  msg::CommandClient::Options copt;
  copt.ack_timeout_s = 2;
  copt.retries = 3;
  auto command = [&](cmd::Command c, const std::string& what) {
    const double t0 = monotonic_s();
    const auto ack = client.request(c, copt);
    if (!ack) {
      std::printf("[demo] %s: no answer\n", what.c_str());
      return false;
    }
    std::printf(
        "[demo] %s: %s%s (%.1f ms)\n", what.c_str(), msg::result_name(ack->result()).c_str(),
        ack->reason().empty() ? "" : (": " + ack->reason()).c_str(), 1e3 * (monotonic_s() - t0));
    return ack->result() == cmd::RESULT_ACCEPTED || ack->result() == cmd::RESULT_DONE;
  };
  const double yaw_w_p =
      std::atan2(iso(truth->t_w_p()).linear()(1, 0), iso(truth->t_w_p()).linear()(0, 0));
  // The shipped gateway requires control for mission commands (an abort needs none): taken
  // for them and given back, so that the supervisor at the console can take it.
  auto authority = [&](bool take) {
    cmd::Command c = client.make(truth->header().stamp_s());
    if (take)
      c.mutable_request_control();
    else
      c.mutable_release_control();
    return command(c, take ? "request control" : "release control");
  };
  if (!authority(true))
    return fail_early("control was refused");
  if (!tank) {
    // The operator's heading prior for the panel from the deployment (about 3 deg error).
    std::mt19937_64 rng(seed * 104729u + 7u);
    std::normal_distribution<double> n01(0.0, 1.0);
    cmd::Command c = client.make(truth->header().stamp_s());
    c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(
        triton::geometry::wrap_pi(yaw_w_p + 0.05 * n01(rng)));
    c.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
    if (!command(c, "panel heading prior"))
      return fail_early("the heading prior was refused");
  }
  {
    cmd::Command c = client.make(truth->header().stamp_s());
    c.mutable_start();
    if (!command(c, "start"))
      return fail_early("start was refused");
  }
  authority(false);

  // 4. Supervise until DONE, a finished abort, or the time limit.
  std::vector<PhaseRecord> phases;
  double t_start = -1;     // mission start, simulated s
  std::string last_event;  // the vehicle's, for the failure reason
  bool abort_sent = false;
  bool declared = false, seated = false, predock_valid = false;
  double docking_time_s = -1;
  std::uint32_t collisions_at_dock = 0;
  Vec4 predock_true = Vec4::Zero(), predock_est = Vec4::Zero();
  std::string outcome;
  double last_truth_wall = monotonic_s();
  auto est_distance = [&]() -> std::string {
    if (!panel || !panel->initialised())
      return "unknown";
    const auto& p = panel->p_p_b_m();
    return fmt("%.2f m", std::hypot(p.x(), p.y(), p.z()));
  };
  auto true_distance = [&]() {
    const Vec4 p = true_p(*truth);
    return fmt("%.2f m", p.head<3>().norm());
  };
  auto nearest_truth = [&](double stamp) -> const sim::GroundTruth& {
    const sim::GroundTruth* best = &truths.back();
    for (const auto& g : truths) {
      if (std::abs(g.header().stamp_s() - stamp) < std::abs(best->header().stamp_s() - stamp))
        best = &g;
    }
    return *best;
  };
  // The intervention, scored with the truth: each waypoint the vehicle reports reached
  // against the true target point in P (the planner's definition on the simulator's true
  // valve and hot-stab geometry, as triton-campaign scores it) at that time.
  struct WaypointScore {
    std::string name;
    double error_true_m, error_est_m;
  };
  std::vector<WaypointScore> waypoint_scores;
  std::uint32_t reached = 0;
  bool unplugged = false;
  std::unique_ptr<sim::Simulator> geometry;  // the same scenario and seed: the true geometry
  autonomy::ManipulationConfig mcfg;
  if (opt.intervention) {
    geometry = std::make_unique<sim::Simulator>(scfg, sim::load_assets(scfg, opt.root), seed);
    mcfg = autonomy::load_manipulation_config(opt.root);
  }
  while (outcome.empty()) {
    tlm.poll(std::chrono::milliseconds(20));
    if (truth_sub.dispatch_pending() > 0)
      last_truth_wall = monotonic_s();
    if (truth && truth->hotstab_state() == sim::HOTSTAB_FREE && truth->hotstab_grasped())
      unplugged = true;
    for (; !arm_queue.empty() && !truths.empty(); arm_queue.pop_front()) {
      const telemetry::ArmState& a = arm_queue.front();
      if (a.waypoints_reached() <= reached)
        continue;
      reached = a.waypoints_reached();
      Eigen::Vector3d target_p;
      if (!geometry || !campaign::true_target(a.reached_name(), *geometry, mcfg, &target_p))
        continue;
      const sim::GroundTruth& g = nearest_truth(a.reached_t_s());
      constexpr double kTruthNearS = 0.5;  // no truth that close: not scored (said so)
      if (std::abs(g.header().stamp_s() - a.reached_t_s()) > kTruthNearS) {
        std::printf(
            "[demo]            arm waypoint %-22s reached at %.1f s: not scored (no truth "
            "within %.1f s of it)\n",
            a.reached_name().c_str(), a.reached_t_s(), kTruthNearS);
        continue;
      }
      const Eigen::Vector3d tip_p = (iso(g.t_w_p()).inverse() * iso(g.t_w_e())).translation();
      waypoint_scores.push_back({a.reached_name(), (tip_p - target_p).norm(), a.reached_error_m()});
      std::printf(
          "[demo]            arm waypoint %-22s reached: error true %.1f mm, estimated %.1f mm\n",
          a.reached_name().c_str(), 1e3 * waypoint_scores.back().error_true_m,
          1e3 * a.reached_error_m());
    }
    for (; !control_queue.empty(); control_queue.pop_front()) {
      control = control_queue.front();
      const double t = control->header().stamp_s();
      if (control->docking_step() == "dock_near" && control->vehicle_p_size() == 4 &&
          control->docking_waypoint_error_p_size() == 4 && !truths.empty()) {
        Vec4 est_err, wp;
        for (int k = 0; k < 4; ++k) {
          est_err(k) = control->docking_waypoint_error_p(k);
          wp(k) = control->vehicle_p(k) - est_err(k);  // the waypoint in P
        }
        predock_true = true_p(nearest_truth(t)) - wp;
        predock_true(3) = triton::geometry::wrap_pi(predock_true(3));
        predock_est = est_err;
        predock_valid = true;
      }
      if (control->docking_step() == "docked" && !declared && t_start >= 0) {
        declared = true;
        docking_time_s = t - t_start;
        collisions_at_dock = truths.empty() ? 0 : nearest_truth(t).collisions();
        std::printf("[demo] t=%6.1f s  the vehicle declares itself docked after %.1f s\n",
                    t - t_start, docking_time_s);
      }
    }
    if (declared && truth && truth->docked())
      seated = true;
    for (; !mission_queue.empty(); mission_queue.pop_front()) {
      mission = mission_queue.front();
      const double t = mission->header().stamp_s();
      if (mission->phase() != telemetry::PHASE_IDLE && t_start < 0)
        t_start = t - mission->mission_time_s();
      if (t_start < 0)
        continue;
      auto begin = [&](const std::string& name) {
        if (!phases.empty() && phases.back().name == name)
          return;
        if (!phases.empty()) {
          phases.back().end_s = t - t_start;
          phases.back().result = name == "ABORT" ? "aborted" : "done";
          std::printf("[demo] t=%6.1f s  end   %-16s estimated %s, true %s from the panel\n",
                      t - t_start, phases.back().name.c_str(), est_distance().c_str(),
                      true_distance().c_str());
        }
        phases.push_back({name, t - t_start, -1, ""});
        std::printf("[demo] t=%6.1f s  begin %-16s estimated %s, true %s from the panel\n",
                    t - t_start, name.c_str(), est_distance().c_str(), true_distance().c_str());
        if (name == opt.link_loss_in && !loss.started && truth) {
          // All surface links lost: the gateway dies (no link pings on the tether, nothing on
          // the acoustic link from the surface).
          gateway->signal(SIGKILL);
          gateway->wait(5);
          direct.connect(vt);
          loss.started = true;
          loss.phase = name;
          loss.start_sim_s = truth->header().stamp_s();
          std::printf("[demo] t=%6.1f s  the surface is lost in %s: triton-gateway killed\n",
                      t - t_start, name.c_str());
        }
        if (name == opt.abort_in && !abort_sent) {
          abort_sent = true;
          cmd::Command c = client.make(t);
          c.mutable_abort();
          command(c, "operator abort in " + name);
        }
      };
      // Phase changes from the events, so that a phase begun and ended within one update
      // (NAV_INIT and APPROACH in the tank, where the vehicle starts at the waypoint) shows.
      for (const auto& e : mission->events()) {
        std::printf("[demo]            event: %s\n", e.c_str());
        const auto fs = e.find("link-loss failsafe: no surface message");
        if (loss.started && !loss.detected && fs != std::string::npos) {
          loss.detected = true;
          loss.detected_sim_s = t;
          const auto act = e.find("s): ", fs);
          loss.action = act == std::string::npos ? e : e.substr(act + 4);
          const auto for_s = e.find(" for ", fs);
          if (for_s != std::string::npos)
            loss.silent_s = std::atof(e.c_str() + for_s + 5);
          loss.p_w_m = iso(truth->t_w_b()).translation();
          loss.docked_at_loss = truth->docked();
          std::printf(
              "[demo] t=%6.1f s  the vehicle's link-loss failsafe: %s, after %.1f s of "
              "silence\n",
              t - t_start, loss.action.c_str(), loss.silent_s);
        }
        const auto arrow = e.find(" -> "), colon = e.find(':');
        telemetry::Phase to;
        if (arrow != std::string::npos && colon != std::string::npos && colon > arrow &&
            telemetry::Phase_Parse("PHASE_" + e.substr(arrow + 4, colon - arrow - 4), &to)) {
          const std::string from = e.substr(0, arrow);
          if (phases.empty() && from != "IDLE")
            begin(from);
          begin(phase_name(to));
        }
      }
      begin(phase_name(mission->phase()));
      last_event = mission->last_event();
      if (mission->phase() == telemetry::PHASE_DONE)
        outcome = "done";
      if (mission->phase() == telemetry::PHASE_ABORT && control &&
          (control->docking_step() == "aborted" || control->docking_step().empty() ||
           control->docking_step() == "idle"))
        outcome = "aborted";
    }
    if (loss.started && !loss.restarted && truth) {
      direct.dispatch_pending();
    }
    if (loss.detected && !loss.restarted && truth) {
      loss.moved_m =
          std::max(loss.moved_m, (iso(truth->t_w_b()).translation() - loss.p_w_m).norm());
      if (loss.docked_at_loss && !truth->docked())
        loss.stayed_docked = false;
      if (loss.detected && truth->header().stamp_s() >= loss.detected_sim_s + opt.outage_hold_s) {
        // The surface comes back: a new gateway on the same ports, then the operator resumes.
        vehicle_heard = false;
        gateway = std::make_unique<Subprocess>(gargs_after, log_dir + "/gateway-after-outage.log");
        loss.restarted = true;
        loss.restart_sim_s = truth->header().stamp_s();
        std::printf(
            "[demo] t=%6.1f s  the surface is back after %.1f s: triton-gateway "
            "restarted\n",
            loss.restart_sim_s - t_start, loss.restart_sim_s - loss.start_sim_s);
      }
    }
    if (loss.restarted && !loss.resumed && vehicle_heard && mission &&
        mission->phase() != telemetry::PHASE_ABORT) {
      loss.resumed = true;
      authority(true);  // the restarted gateway knows no holder
      cmd::Command c = client.make(truth->header().stamp_s());
      c.mutable_resume();
      command(c, "operator resume after the link loss");
      authority(false);
    }
    const double t_sim = truth ? truth->header().stamp_s() - std::max(t_start, 0.0) : 0;
    if (outcome.empty() && t_sim > opt.max_sim_s)
      outcome = "timeout";
    if (outcome.empty() && monotonic_s() - last_truth_wall > 30)
      outcome = "simulator stalled (no ground truth for 30 s)";
    const bool gateway_down_on_purpose = loss.started && !loss.restarted;
    if (outcome.empty() && (!simulator->running() || !vehicle->running() ||
                            (!gateway_down_on_purpose && !gateway->running())))
      outcome = "a process died";
    if (outcome.empty() && shutdown_requested())
      outcome = "interrupted";
  }
  const double sim_time_s = truth->header().stamp_s();
  if (!phases.empty() && phases.back().end_s < 0) {
    // The last truth can be a step older than the status that began this phase.
    phases.back().end_s = std::max(phases.back().start_s, sim_time_s - t_start);
    phases.back().result = outcome == "done" ? "done" : outcome == "aborted" ? "aborted" : outcome;
    std::printf("[demo] t=%6.1f s  end   %-16s estimated %s, true %s from the panel (%s)\n",
                phases.back().end_s, phases.back().name.c_str(), est_distance().c_str(),
                true_distance().c_str(), outcome.c_str());
  }

  if (console && console->running()) {
    std::printf(
        "[demo] the mission is over (%s): close the console window to stop the "
        "simulation\n",
        outcome.c_str());
    while (console->running() && !shutdown_requested())
      console->wait(0.2);
    console->stop();
  }
  // 5. Peak memory, then stop everything.
  struct Proc {
    std::string name;
    Subprocess* p;
    long rss_kib = -1;
    double cpu_s = -1;
    int rc = -1;
  };
  if (modem)
    modem->stop();  // not scored: the emulator stands in for the water
  std::vector<Proc> procs{{"triton-sim", simulator.get()},
                          {"triton-vehicle", vehicle.get()},
                          {"triton-gateway", gateway.get()}};
  for (auto& p : procs) {
    p.rss_kib = peak_rss_kib(p.p->pid());
    p.cpu_s = cpu_s(p.p->pid());
  }
  // All at once, so that a slow one does not eat the others' grace: the gateway closes its
  // recording (the MCAP summary) on SIGTERM, which a loaded machine can take seconds over.
  for (auto& p : procs)
    p.p->signal(SIGTERM);
  const double stop_deadline_s = monotonic_s() + 15.0;
  for (auto& p : procs) {
    if (auto st = p.p->wait(std::max(0.0, stop_deadline_s - monotonic_s()))) {
      p.rc = *st;
    } else {
      std::fprintf(stderr, "[demo] %s did not stop within 15 s of SIGTERM: killed\n",
                   p.name.c_str());
      p.rc = p.p->stop(0.0);
    }
  }
  const double wall_time_s = monotonic_s() - wall0;

  const std::uint32_t collisions = truth->collisions();
  const double valve_angle_rad = truth->valve_angle_rad();
  const bool valve_turned = std::abs(valve_angle_rad - scfg.valve().range_rad()) < 0.05;
  const bool plugged = unplugged && truth->hotstab_state() == sim::HOTSTAB_PLUGGED;
  // --link-loss-in: the failsafe the vehicle took against the table (docs/acoustic.md).
  std::string loss_expected, loss_problem;
  if (!opt.link_loss_in.empty()) {
    telemetry::Phase ph = telemetry::PHASE_UNSPECIFIED;
    telemetry::Phase_Parse("PHASE_" + opt.link_loss_in, &ph);
    loss_expected = link::to_string(link::failsafe_for(ph));
    if (!loss.started)
      loss_problem = "the surface was never lost: " + opt.link_loss_in + " not reached";
    else if (!loss.detected)
      loss_problem = "the vehicle's link-loss failsafe never acted";
    else if (loss.action != loss_expected)
      loss_problem =
          "link-loss failsafe '" + loss.action + "' where the table says '" + loss_expected + "'";
    else if (loss.docked_at_loss && !loss.stayed_docked)
      loss_problem = "the vehicle left the seat during the link loss";
    else if (!loss.docked_at_loss && loss.moved_m > 0.5)
      loss_problem = "the vehicle moved " + fmt("%.2f", loss.moved_m) + " m during the link loss";
  }
  const bool loss_abort = loss.detected && loss_problem.empty() &&
                          loss.action == link::to_string(link::FailsafeAction::kAbort);
  std::string result;
  if (!loss_problem.empty())
    result = loss_problem;
  else if (loss_abort)
    result = outcome != "aborted" ? "link-loss abort did not finish: " + outcome
             : collisions > 0     ? "collision during the abort"
                                  : "aborted by the link-loss failsafe in " + opt.link_loss_in;
  else if (abort_sent)
    result = outcome != "aborted" ? "operator abort did not finish: " + outcome
             : collisions > 0
                 ? "collision during the abort"
                 : "aborted by the operator in " + opt.abort_in + ", backed off and holding";
  else if (outcome != "done")
    result = outcome == "aborted" ? "aborted: " + last_event : outcome;
  else if (!declared)
    result = "finished without docking";
  else if (!seated)
    result = "false dock (the vehicle decided docked, the probes never seated)";
  else if (collisions_at_dock > 0)
    result = "collision before docking";
  else if (opt.intervention && !valve_turned)
    result = "valve not turned (true angle " + fmt("%.3f", valve_angle_rad) + " rad)";
  else if (opt.intervention && !unplugged)
    result = "hot stab never unplugged";
  else if (opt.intervention && !plugged)
    result = "hot stab not plugged back in";
  else
    result = "success";

  const bool ok =
      result == "success" || ((abort_sent || loss_abort) && result.rfind("aborted by", 0) == 0);
  if (loss.started) {
    std::printf(
        "[demo] link loss in %s: failsafe '%s' after %.1f s of silence (link_loss_s %.1f); held "
        "%.1f s, moved %.3f m meanwhile%s; %s\n",
        loss.phase.c_str(), loss.action.c_str(), loss.silent_s, opt.link_loss_s,
        loss.restart_sim_s - loss.detected_sim_s, loss.moved_m,
        loss.docked_at_loss ? (loss.stayed_docked ? ", seated throughout" : ", LEFT THE SEAT") : "",
        loss.resumed ? "resumed by the operator" : "not resumed");
  }
  std::printf("\n[demo] %s: %s\n", ok ? "OK" : "FAILED", result.c_str());
  if (declared)
    std::printf("[demo] docking time %.1f s (paper: 115 s mean in the tank)\n", docking_time_s);
  if (predock_valid) {
    std::printf(
        "[demo] pre-dock error at the 0.7 m waypoint, panel frame: true x %+.1f y %+.1f z %+.1f "
        "cm yaw %+.2f deg; estimated x %+.1f y %+.1f z %+.1f cm yaw %+.2f deg\n",
        100 * predock_true(0), 100 * predock_true(1), 100 * predock_true(2),
        predock_true(3) * 180 / M_PI, 100 * predock_est(0), 100 * predock_est(1),
        100 * predock_est(2), predock_est(3) * 180 / M_PI);
  }
  if (opt.intervention) {
    std::printf(
        "[demo] valve %s (true angle %.3f rad of %.3f), hot stab %s and %s, %zu arm "
        "waypoints scored\n",
        valve_turned ? "turned" : "NOT turned", valve_angle_rad, scfg.valve().range_rad(),
        unplugged ? "unplugged" : "NOT unplugged", plugged ? "plugged" : "NOT plugged",
        waypoint_scores.size());
  }
  std::printf("[demo] %.1f s simulated in %.1f s wall (%.1fx)\n", sim_time_s, wall_time_s,
              sim_time_s / std::max(wall_time_s, 1e-9));
  for (const auto& p : procs)
    std::printf("[demo] %-15s exit %d, peak RSS %.1f MiB, CPU %.1f s (%.0f %% of the wall time)\n",
                p.name.c_str(), p.rc, p.rss_kib / 1024.0, p.cpu_s, 100 * p.cpu_s / wall_time_s);

  if (!opt.no_record) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(opt.record, ec);
    std::printf("[demo] surface recording (MCAP): %s (%.1f MiB)\n", opt.record.c_str(),
                ec ? 0.0 : static_cast<double>(bytes) / (1024.0 * 1024.0));
  }
  if (!opt.report.empty()) {
    using json::number;
    using json::quote;
    std::ostringstream o;
    o << "{\n  \"result\": " << quote(result) << ",\n  \"scenario\": " << quote(opt.scenario)
      << ",\n  \"seed\": " << seed << ",\n  \"rate\": " << number(opt.rate)
      << ",\n  \"operator_abort_in\": " << (abort_sent ? quote(opt.abort_in) : "null");
    if (loss.started) {
      o << ",\n  \"link_loss\": {\"phase\": " << quote(loss.phase)
        << ", \"action\": " << quote(loss.action)
        << ", \"expected_action\": " << quote(loss_expected)
        << ", \"link_loss_s\": " << number(opt.link_loss_s)
        << ",\n    \"silent_at_failsafe_s\": " << (loss.detected ? number(loss.silent_s) : "null")
        << ", \"held_s\": "
        << (loss.restarted ? number(loss.restart_sim_s - loss.detected_sim_s) : "null")
        << ", \"moved_m\": " << number(loss.moved_m)
        << ", \"docked_at_loss\": " << (loss.docked_at_loss ? "true" : "false")
        << ", \"stayed_docked\": " << (loss.stayed_docked ? "true" : "false")
        << ", \"resumed\": " << (loss.resumed ? "true" : "false") << "}";
    } else {
      o << ",\n  \"link_loss\": null";
    }
    o << ",\n  \"collisions\": " << collisions << ",\n  \"phases\": [";
    for (std::size_t i = 0; i < phases.size(); ++i) {
      o << (i ? "," : "") << "\n    {\"name\": " << quote(phases[i].name)
        << ", \"start_s\": " << number(phases[i].start_s)
        << ", \"end_s\": " << number(phases[i].end_s) << ", \"result\": " << quote(phases[i].result)
        << "}";
    }
    o << "\n  ],\n  \"docking\": {\"docked\": " << (declared ? "true" : "false")
      << ", \"seated\": " << (seated ? "true" : "false")
      << ", \"time_s\": " << (declared ? number(docking_time_s) : "null");
    if (predock_valid) {
      o << ",\n    \"pre_dock_error_true_m\": " << xyz_json(predock_true)
        << ", \"pre_dock_yaw_error_true_rad\": " << number(predock_true(3))
        << ",\n    \"pre_dock_error_estimated_m\": " << xyz_json(predock_est)
        << ", \"pre_dock_yaw_error_estimated_rad\": " << number(predock_est(3));
    } else {
      o << ", \"pre_dock_error_true_m\": null, \"pre_dock_yaw_error_true_rad\": null"
        << ", \"pre_dock_error_estimated_m\": null, \"pre_dock_yaw_error_estimated_rad\": null";
    }
    o << "}";
    if (opt.intervention) {
      o << ",\n  \"valve\": {\"turned\": " << (valve_turned ? "true" : "false")
        << ", \"angle_true_rad\": " << number(valve_angle_rad) << "}"
        << ",\n  \"connector\": {\"unplugged\": " << (unplugged ? "true" : "false")
        << ", \"plugged\": " << (plugged ? "true" : "false") << "}"
        << ",\n  \"arm\": {\"waypoint_errors_true_m\": [";
      for (std::size_t i = 0; i < waypoint_scores.size(); ++i) {
        o << (i ? "," : "") << "\n    {\"name\": " << quote(waypoint_scores[i].name)
          << ", \"error_true_m\": " << number(waypoint_scores[i].error_true_m)
          << ", \"error_estimated_m\": " << number(waypoint_scores[i].error_est_m) << "}";
      }
      o << "]}";
    }
    o << ",\n  \"mission\": " << quote(opt.intervention ? "intervention" : "docking")
      << ",\n  \"sim_time_s\": " << number(sim_time_s)
      << ",\n  \"wall_time_s\": " << number(wall_time_s) << ",\n  \"processes\": [";
    for (std::size_t i = 0; i < procs.size(); ++i) {
      o << (i ? ", " : "") << "{\"name\": " << quote(procs[i].name) << ", \"exit\": " << procs[i].rc
        << ", \"peak_rss_kib\": " << procs[i].rss_kib << ", \"cpu_s\": " << number(procs[i].cpu_s)
        << "}";
    }
    o << "],\n  \"recording\": " << (opt.no_record ? "null" : quote(opt.record))
      << ",\n  \"log_dir\": " << quote(log_dir) << "\n}\n";
    std::ofstream f(opt.report);
    f << o.str();
    if (!f) {
      std::cerr << "triton-demo: cannot write the report " << opt.report << std::endl;
      return 1;
    }
    std::cout << "[demo] report written to " << opt.report << std::endl;
  }
  return ok ? 0 : 1;
}
