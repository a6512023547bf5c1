// triton-sim-hand-eye-run: the simulated tank day's hand-eye run. A paper-manipulation trial's
// vehicle docks and runs ARM_INIT; what its hardware interface carried to it during ARM_INIT
// (arm joints and currents, the stereo frames as JPEG) goes to an MCAP recording for
// triton-calibrate hand-eye; beside it the world's truth and the vehicle's own on-line result
// (for the comparison; the vehicle's tools never read the truth).
//   triton-sim-hand-eye-run --scenario tank --seed N --out run.mcap --truth truth.pbtxt
//                           [--online online.pbtxt] [--world as-built|nominal] [--root DIR]
#include <google/protobuf/text_format.h>
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>

#include "campaign.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/cli.hpp"

namespace {

using namespace triton::campaign;

void write_text(const std::string& path, triton::config::HandEyeCalibration m,
                const std::string& source, const std::string& header) {
  m.set_calibration_date(triton::calibration::today_iso());
  m.set_calibration_source(source);
  std::string text;
  google::protobuf::TextFormat::PrintToString(m, &text);
  std::ofstream f(path);
  f << header << text;
  if (!f)
    throw std::runtime_error(path + ": cannot write");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"triton-sim-hand-eye-run: the simulated tank day's hand-eye run"};
  std::string scenario = "tank", world = "as-built", out, truth, online, root = ".";
  std::uint64_t seed = 1;
  int quality = 95;
  app.add_option("--scenario", scenario, "the trial's scenario (config/scenarios/NAME.pbtxt)");
  app.add_option("--world", world, "as-built (drawn from the seed, as a trial) or nominal")
      ->check(CLI::IsMember({"as-built", "nominal"}));
  app.add_option("--seed", seed, "trial seed: the world a campaign trial of this seed meets");
  app.add_option("--out", out, "MCAP recording to write")->required();
  app.add_option("--truth", truth, "the world's HandEyeCalibration to write (truth)");
  app.add_option("--online", online, "the vehicle's on-line ARM_INIT result to write");
  app.add_option("--jpeg-quality", quality,
                 "the stereo frames' JPEG quality (0: PNG, lossless and ~4x larger)")
      ->check(CLI::Range(0, 100));
  app.add_option("--root", root, "folder holding config/ (default .)");
  if (const auto status = triton::parse_command_line(app, argc, argv))
    return *status;
  try {
    const HandEyeRun run = fly_hand_eye_run(
        root, scenario,
        world == "as-built" ? triton::config::WORLD_AS_BUILT : triton::config::WORLD_NOMINAL, seed,
        quality);
    if (!run.failure.empty())
      throw std::runtime_error("seed " + std::to_string(seed) + ": " + run.failure);
    const std::size_t bytes = write_hand_eye_recording(out, run);
    if (!truth.empty())
      write_text(truth, run.truth, "the simulated world, seed " + std::to_string(seed),
                 "# The simulated world's arm against its stereo camera (truth, not the vehicle's "
                 "belief):\n# homing_zero_rad holds the true encoder zeros.\n");
    if (!online.empty())
      write_text(online, run.online, "the vehicle's ARM_INIT, seed " + std::to_string(seed),
                 "# The vehicle's on-line ARM_INIT calibration.\n");
    std::cout << "ARM_INIT " << run.duration_s << " s: " << run.messages.size() << " messages ("
              << bytes / 1048576 << " MiB) -> " << out << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "triton-sim-hand-eye-run: " << e.what() << "\n";
    return 2;
  }
}
