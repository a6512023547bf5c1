// triton-sim: the simulator process. Publishes the hardware-interface sensor
// messages and the simulated clock, subscribes to actuator set-points, steps
// the lock-step library at N x real time (--rate N; 0 = as fast as possible).
// Ground truth goes out on its own socket; the surface USBL head's fixes on
// another (for the gateway).
#include <algorithm>
#include <chrono>
#include <iostream>
#include <string>
#include <thread>

#include "triton/config/sim.pb.h"
#include "triton/msg/pubsub.hpp"
#include "triton/node.hpp"
#include "triton/shutdown.hpp"
#include "triton/sim/actuator_watchdog.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/topics.hpp"
#include "usbllong_server.hpp"

namespace {

constexpr const char* kUsage =
    R"(usage: triton-sim [--config FILE] [--set FIELD=VALUE]... [--scenario FILE] [--seed N]
                  [--rate N] [--duration S] [--root DIR] [--world nominal|as-built]
                  [--fault SENSOR:MODE[=VALUE]@START[+DURATION]]...

The simulator process. Config schema: proto/triton/config/sim.proto
(triton.config.SimNodeConfig), e.g. config/sim/node.pbtxt. --rate N runs at
N x real time (0 = as fast as possible); --seed N overrides the scenario seed;
--world as-built draws the vehicle, cameras and panel around their drawings from the
seed (docs/simulator.md "The as-built world"; default nominal: exactly as drawn).
--fault injects a sensor fault (repeatable; docs/simulator.md "Sensor faults"), e.g.
dvl:off@120, ahrs:stuck@60+30, depth:biased=0.5@100, front_camera:delayed=2@40,
leak:biased=1@200 (water); sensors dvl, ahrs, depth, usbl, front_camera, stereo_camera, leak,
battery; modes off, stuck, garbage, delayed, intermittent, biased.
Sockets: hw_bind (sensors + hw.clock), actuator_bind (hw.thrusters, hw.arm_qdot,
hw.gripper, sim.fault), truth_bind (sim.truth), surface_bind (surface.usbl).
)";

int run(const triton::NodeArgs& args) {
  using namespace triton;
  config::SimNodeConfig cfg;
  load_node_config(args, &cfg);
  std::string v;
  if (has_flag(args, "--scenario", &v))
    cfg.set_scenario(v);
  if (has_flag(args, "--seed", &v))
    cfg.set_seed(std::stoull(v));
  if (has_flag(args, "--rate", &v))
    cfg.set_rate(std::stod(v));
  if (has_flag(args, "--duration", &v))
    cfg.set_duration_s(std::stod(v));
  if (has_flag(args, "--root", &v))
    cfg.set_root_dir(v);
  if (has_flag(args, "--world", &v)) {
    if (v != "nominal" && v != "as-built")
      throw config::ConfigError("--world: '" + v + "' is neither 'nominal' nor 'as-built'");
    cfg.set_world(v == "as-built" ? config::WORLD_AS_BUILT : config::WORLD_NOMINAL);
  }
  config::validate(cfg, "triton-sim flags");
  for (const auto& f : args.flags) {
    const std::string name = f.substr(0, f.find('='));
    if (name != "--scenario" && name != "--seed" && name != "--rate" && name != "--duration" &&
        name != "--root" && name != "--world" && name != "--fault") {
      throw config::ConfigError("unexpected argument '" + f + "' (see --help)");
    }
  }
  if (!args.positional.empty()) {
    throw config::ConfigError("unexpected argument '" + args.positional[0] + "' (see --help)");
  }
  const std::string scen =
      cfg.scenario()[0] == '/' ? cfg.scenario() : cfg.root_dir() + "/" + cfg.scenario();
  auto scenario = sim::load_scenario(scen);
  scenario.set_world(cfg.world());
  for (const auto& f : args.flags) {
    if (f.rfind("--fault=", 0) != 0)
      continue;
    try {
      *scenario.add_fault() = sim::parse_fault(f.substr(8));
    } catch (const std::invalid_argument& e) {
      throw config::ConfigError(std::string("--fault: ") + e.what());
    }
  }
  const uint64_t seed = cfg.seed() != 0 ? cfg.seed() : scenario.seed();
  sim::Simulator world(scenario, sim::load_assets(scenario, cfg.root_dir()), seed);

  install_shutdown_handlers();
  zmq::context_t ctx(1);
  msg::Publisher hw(ctx, cfg.hw_bind());
  hw.set_source("triton-sim");
  msg::Publisher truth(ctx, cfg.truth_bind());
  msg::Publisher surface(ctx, cfg.surface_bind());
  sim::UsbllongServer usbllong(cfg.usbllong_listen(), scenario.usbl().head_w_m(),
                               scenario.usbl().sound_speed_mps());
  msg::Subscriber act(ctx);
  act.bind(cfg.actuator_bind());
  double last_setpoint_stamp_s = -1;
  sim::ActuatorWatchdog watchdog({cfg.thruster_watchdog_s(), cfg.arm_watchdog_s()});
  act.on(msg::topics::kThrusters, [&](const hw::ThrusterSetpoints& m) {
    last_setpoint_stamp_s = std::max(last_setpoint_stamp_s, m.header().stamp_s());
    if (!world.set_thrusters(m)) {
      std::cerr << "triton-sim: thruster set-point with " << m.setpoint_size()
                << " values ignored (need " << world.thrusters().size() << ")" << std::endl;
      return;
    }
    watchdog.thrusters_set(m, world.time_s());
  });
  act.on(msg::topics::kArmVelocity, [&](const hw::ArmJointVelocityCommand& m) {
    world.set_arm_velocity(m);
    watchdog.arm_set(m, world.time_s());
  });
  act.on(msg::topics::kGripper, [&](const hw::GripperCommand& m) { world.set_gripper(m); });
  act.on(sim::topics::kFault, [&](const config::SimFault& f) {
    try {
      world.add_fault(f);
      std::cerr << "triton-sim: t = " << world.time_s() << " s: fault " << sim::fault_name(f)
                << " taken from " << sim::topics::kFault.name << std::endl;
    } catch (const std::invalid_argument& e) {
      std::cerr << "triton-sim: " << sim::topics::kFault.name << " refused: " << e.what()
                << std::endl;
    }
  });
  for (const auto& f : world.faults().faults())
    std::cerr << "triton-sim: fault " << sim::fault_name(f) << " scheduled" << std::endl;
  std::cerr << "triton-sim: scenario " << scenario.name() << " seed " << seed << " world "
            << (world.as_built().as_built() ? "as built" : "nominal") << " rate " << cfg.rate()
            << "x; hw " << hw.endpoint() << ", actuators " << cfg.actuator_bind() << ", truth "
            << truth.endpoint() << ", surface " << surface.endpoint() << std::endl;

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  double next_truth_s = 0;
  uint64_t lockstep_timeouts = 0;
  while (!shutdown_requested()) {
    act.dispatch_pending();
    const auto wd = watchdog.update(world.time_s());
    if (wd.zero_thrusters) {
      hw::ThrusterSetpoints zero;
      zero.mutable_setpoint()->Resize(static_cast<int>(world.thrusters().size()), 0.0);
      world.set_thrusters(zero);
    }
    if (wd.zero_arm)
      world.set_arm_velocity(hw::ArmJointVelocityCommand());
    for (const auto& e : wd.events)
      std::cerr << "triton-sim: t = " << world.time_s() << " s: " << e << std::endl;
    const auto out = world.step(cfg.step_s());
    const double t = world.time_s();
    for (const auto& e : out.fault_events)
      std::cerr << "triton-sim: " << e << std::endl;
    for (const auto& m : out.dvl)
      hw.publish(msg::topics::kDvl, m);
    for (const auto& m : out.ahrs)
      hw.publish(msg::topics::kAhrs, m);
    for (const auto& m : out.depth)
      hw.publish(msg::topics::kDepth, m);
    for (const auto& m : out.arm_state)
      hw.publish(msg::topics::kArmJoints, m);
    for (const auto& m : out.arm_currents)
      hw.publish(msg::topics::kArmCurrents, m);
    for (const auto& m : out.leak)
      hw.publish(msg::topics::kLeak, m);
    for (const auto& m : out.battery)
      hw.publish(msg::topics::kBattery, m);
    for (const auto& m : out.images)
      hw.publish(msg::topics::kCameraImage, m);
    for (const auto& m : out.usbl_surface)
      surface.publish(sim::topics::kSurfaceUsbl, m);
    usbllong.publish(out.usbl_surface, t);
    if (cfg.deliver_usbl_to_vehicle()) {
      for (const auto& m : out.usbl_delivered)
        hw.publish(msg::topics::kUsbl, m);
    }
    hw.publish(msg::topics::kClock, world.clock(cfg.rate()));
    if (t >= next_truth_s) {
      truth.publish(sim::topics::kGroundTruth, world.truth());
      next_truth_s = t + 1.0 / cfg.truth_rate_hz();
    }
    if (cfg.duration_s() > 0 && t >= cfg.duration_s() - 1e-9) {
      break;
    }
    if (cfg.lockstep()) {
      // Wait for the consumer's set-point for this clock tick.
      const auto deadline =
          Clock::now() + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(cfg.lockstep_timeout_s()));
      while (last_setpoint_stamp_s < t - 1e-9 && !shutdown_requested()) {
        if (Clock::now() >= deadline) {
          ++lockstep_timeouts;
          break;
        }
        act.poll(std::chrono::milliseconds(2));
      }
    }
    if (cfg.rate() > 0) {
      const auto due = start + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(t / cfg.rate()));
      std::this_thread::sleep_until(due);  // the node owns pacing; the library never sleeps
    }
  }
  std::cerr << "triton-sim: stopped at t = " << world.time_s() << " s after " << world.steps()
            << " physics steps, " << world.collisions() << " collision(s)"
            << (cfg.lockstep() ? ", " + std::to_string(lockstep_timeouts) + " lock-step timeout(s)"
                               : std::string())
            << ", watchdog zeroed the thrusters " << watchdog.thruster_trips()
            << " time(s), the arm " << watchdog.arm_trips() << " time(s)" << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const auto args = triton::parse_node_args(
        argc, argv,
        {"--scenario", "--seed", "--rate", "--duration", "--root", "--world", "--fault"});
    if (args.help) {
      std::cout << kUsage;
      return 0;
    }
    return run(args);
  } catch (const triton::config::ConfigError& e) {
    std::cerr << "triton-sim: config error: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "triton-sim: fatal: " << e.what() << std::endl;
    return 1;
  }
}
