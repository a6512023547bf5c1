// triton-sim-heading-run: the simulated tank day's heading run. The vehicle's manoeuvre program
// (config/calibration/heading_run.pbtxt) flies the trial's as-built vehicle before the
// calibration tank's panel, its panel detector on the front camera's frames with the vehicle's
// beliefs (--vehicle-root: its front_camera.yaml and front_camera_mount.pbtxt); the hardware
// interface's messages and the detections go to an MCAP recording for triton-calibrate heading,
// the world's truth beside it (for the comparison; the vehicle's tools never read it).
//   triton-sim-heading-run --scenario tank --seed N --out run.mcap --truth truth.txt
//                          [--world as-built|nominal] [--root DIR] [--vehicle-root DIR]
//                          [--program heading_run.pbtxt]
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "campaign.hpp"
#include "heading_run.hpp"
#include "triton/cli.hpp"
#include "triton/config.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"

namespace topics = triton::msg::topics;
using namespace triton::campaign;

int main(int argc, char** argv) {
  CLI::App app{"triton-sim-heading-run: the simulated tank day's heading run"};
  std::string scenario = "tank", world = "as-built", out, truth, root = ".", vehicle_root, program;
  std::uint64_t seed = 1;
  app.add_option("--scenario", scenario, "the trial's scenario (config/scenarios/NAME.pbtxt)");
  app.add_option("--world", world, "as-built (drawn from the seed, as a trial) or nominal")
      ->check(CLI::IsMember({"as-built", "nominal"}));
  app.add_option("--seed", seed, "trial seed: the vehicle a campaign trial of this seed flies");
  app.add_option("--out", out, "MCAP recording to write")->required();
  app.add_option("--truth", truth, "the world's truth to write (text, rad)");
  app.add_option("--root", root, "folder holding config/ (default .)");
  app.add_option("--vehicle-root", vehicle_root,
                 "config root of the vehicle's beliefs its detector runs with (default --root)");
  app.add_option("--program", program,
                 "DynamicsRunConfig to fly (default config/calibration/heading_run.pbtxt)");
  if (const auto status = triton::parse_command_line(app, argc, argv))
    return *status;
  try {
    if (vehicle_root.empty())
      vehicle_root = root;
    const auto scfg = load_trial_scenario(
        root, scenario,
        world == "as-built" ? triton::config::WORLD_AS_BUILT : triton::config::WORLD_NOMINAL);
    const auto vehicle = triton::autonomy::load_config(vehicle_root);
    const auto hcfg = triton::config::load<triton::config::HeadingCalibrationConfig>(
        root + "/config/calibration/heading.pbtxt");
    const HeadingRun run = fly_heading_run(root, scfg, seed, vehicle.control, vehicle,
                                           hcfg.heading_max_range_m(), program);
    if (!run.contacts.empty())
      throw std::runtime_error(run.contacts.refusal() + ": the run is not free motion");
    using triton::mcap::stamped;
    triton::mcap::write_topics(out, stamped(topics::kDvl, run.dvl),
                               stamped(topics::kAhrs, run.ahrs), stamped(topics::kDepth, run.depth),
                               stamped(topics::kDetection, run.detections));
    char buf[600];
    std::snprintf(buf, sizeof buf,
                  "# The simulated vehicle's true sensor alignment (truth, not the vehicle's "
                  "belief), rad.\n"
                  "dvl_yaw_rad: %.6f\n"
                  "# The AHRS's constant heading offset: its drawn bias and its mount's heading.\n"
                  "ahrs_heading_offset_rad: %.6f\n"
                  "# At the %d detections within %.2f m: the mean magnetic deviation and slow "
                  "wander, and the offset with them (what the run measures).\n"
                  "ahrs_magnetic_mean_rad: %.6f\n"
                  "ahrs_wander_mean_rad: %.6f\n"
                  "ahrs_lumped_rad: %.6f\n",
                  run.dvl_yaw_rad, run.ahrs_offset_rad, run.near_detections,
                  hcfg.heading_max_range_m(), run.magnetic_mean_rad, run.wander_mean_rad,
                  run.ahrs_lumped_rad());
    if (!truth.empty()) {
      std::ofstream f(truth);
      f << buf;
      if (!f)
        throw std::runtime_error(truth + ": cannot write");
    }
    std::size_t found = 0;
    for (const auto& d : run.detections)
      found += d.found() ? 1 : 0;
    std::cout << "flew " << run.duration_s << " s: " << run.dvl.size() << " DVL, "
              << run.ahrs.size() << " AHRS, " << found << "/" << run.frames
              << " frames with the panel -> " << out << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "triton-sim-heading-run: " << e.what() << "\n";
    return 2;
  }
}
