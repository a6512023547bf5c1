// triton-sim-dynamics-run: the simulated tank day's dynamics run. The vehicle's manoeuvre
// program (config/calibration/dynamics_run.pbtxt) flies the trial's as-built vehicle in the
// calibration tank; its hardware interface's messages go to an MCAP recording for
// triton-calibrate dynamics, and the world's truth in the fit's thrust scale beside it (for the
// comparison; the vehicle's tools never read it).
//   triton-sim-dynamics-run --scenario tank --seed N --out run.mcap --truth truth.pbtxt
//                           [--world as-built|nominal] [--root DIR]
#include <google/protobuf/text_format.h>
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>

#include "campaign.hpp"
#include "triton/cli.hpp"
#include "triton/config.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"

namespace topics = triton::msg::topics;
using namespace triton::campaign;

int main(int argc, char** argv) {
  CLI::App app{"triton-sim-dynamics-run: the simulated tank day's dynamics run"};
  std::string scenario = "tank", world = "as-built", out, truth, root = ".";
  std::uint64_t seed = 1;
  app.add_option("--scenario", scenario, "the trial's scenario (config/scenarios/NAME.pbtxt)");
  app.add_option("--world", world, "as-built (drawn from the seed, as a trial) or nominal")
      ->check(CLI::IsMember({"as-built", "nominal"}));
  app.add_option("--seed", seed, "trial seed: the vehicle a campaign trial of this seed flies");
  app.add_option("--out", out, "MCAP recording to write")->required();
  app.add_option("--truth", truth, "the world's DynamicsCalibration to write (truth)");
  app.add_option("--root", root, "folder holding config/ (default .)");
  if (const auto status = triton::parse_command_line(app, argc, argv))
    return *status;
  try {
    const auto scfg = load_trial_scenario(
        root, scenario,
        world == "as-built" ? triton::config::WORLD_AS_BUILT : triton::config::WORLD_NOMINAL);
    const auto control =
        triton::config::load<triton::config::ControlConfig>(root + "/config/vehicle/control.pbtxt");
    const DynamicsRun run = fly_dynamics_run(root, scfg, seed, control);
    if (!run.contacts.empty())
      throw std::runtime_error(run.contacts.refusal() + ": the run is not free motion");
    using triton::mcap::stamped;
    triton::mcap::write_topics(out, stamped(topics::kDvl, run.dvl),
                               stamped(topics::kAhrs, run.ahrs), stamped(topics::kDepth, run.depth),
                               stamped(topics::kThrusters, run.thrusters));
    if (!truth.empty()) {
      std::string text;
      google::protobuf::TextFormat::PrintToString(dynamics_truth(run.world, control), &text);
      std::ofstream f(truth);
      f << "# The simulated vehicle's true dynamics in the fit's thrust scale (truth, not the "
           "vehicle's belief).\n"
        << text;
      if (!f)
        throw std::runtime_error(truth + ": cannot write");
    }
    std::cout << "flew " << run.duration_s << " s: " << run.dvl.size() << " DVL, "
              << run.ahrs.size() << " AHRS, " << run.thrusters.size() << " set-points, depth "
              << run.min_depth_m << "-" << run.max_depth_m << " m -> " << out << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "triton-sim-dynamics-run: " << e.what() << "\n";
    return 2;
  }
}
