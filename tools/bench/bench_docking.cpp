// bench-docking: what a docking trial costs, with the cameras rendering and the panel
// detector running.
//  1. In-process lock-step (triton-campaign's trial runner): real-time factor of the whole
//     trial, and the simulator alone (same scenario, same simulated time, front camera
//     rendering, no autonomy) as the baseline in the same run.
//  2. Through the real processes (triton-demo at --rate 0: triton-sim in lock-step with
//     triton-vehicle, triton-gateway relaying): real-time factor, and per process the peak
//     resident memory and the CPU used.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>

#include "campaign.hpp"
#include "triton/process.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string bin_dir = TRITON_BIN_DIR_DEFAULT, root = TRITON_SOURCE_DIR_DEFAULT;
  std::string scenario = "tank";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--bin-dir")
      bin_dir = argv[i + 1];
    else if (a == "--root")
      root = argv[i + 1];
    else if (a == "--scenario")
      scenario = argv[i + 1];
    else {
      std::cerr << "usage: bench-docking [--bin-dir DIR] [--root DIR] [--scenario NAME]\n";
      return 2;
    }
  }

  // 1. In-process.
  triton::campaign::TrialSpec spec;
  spec.scenario = scenario;
  spec.seed = 1;
  spec.max_time_s = 600;
  const auto r = triton::campaign::run_trial(root, spec);
  const double trial_rtf = r.sim_time_s / r.wall_time_s;

  auto scfg = triton::sim::load_scenario(root + "/config/scenarios/" + scenario + ".pbtxt");
  scfg.mutable_stereo_camera()->set_enabled(false);  // as in the trial runner
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), spec.seed);
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t frames = 0;
  while (sim.time_s() < r.sim_time_s)
    frames += sim.step(0.1).images.size();
  const double sim_rtf = sim.time_s() / seconds_since(t0);
  std::printf("docking trial in-process (%s, seed 1, %s, %.1f s simulated, %llu detector runs)\n",
              scenario.c_str(), r.success ? "docked" : r.failure.c_str(), r.sim_time_s,
              static_cast<unsigned long long>(r.detections));
  std::printf(
      "  lock-step real-time factor        %8.1f x   (%.2f ms wall per 0.1 s step, sim + "
      "autonomy)\n",
      trial_rtf, 1e3 * r.wall_time_s / (r.sim_time_s / 0.1));
  std::printf("  baseline: simulator alone         %8.1f x   (%zu frames rendered)\n", sim_rtf,
              frames);
  std::printf("  ratio simulator-alone / trial     %8.2f     (the autonomy's share of the cost)\n",
              sim_rtf / trial_rtf);

  // 2. The real processes.
  const std::string report = "/tmp/bench-docking-" + std::to_string(::getpid()) + ".json";
  std::string out;
  const int rc = triton::run_capture(
      {bin_dir + "/triton-demo", "--bin-dir", bin_dir, "--root", root, "--scenario", scenario,
       "--rate", "0", "--headless", "--docking-only", "--no-record", "--report", report},
      &out, 900);
  std::ifstream f(report);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string j = ss.str();
  std::remove(report.c_str());
  std::smatch m;
  double sim_s = 0, wall_s = 0;
  if (std::regex_search(j, m, std::regex("\"sim_time_s\": ([0-9.e+-]+)")))
    sim_s = std::stod(m[1]);
  if (std::regex_search(j, m, std::regex("\"wall_time_s\": ([0-9.e+-]+)")))
    wall_s = std::stod(m[1]);
  if (rc != 0 || wall_s <= 0) {
    std::printf("triton-demo failed (exit %d):\n%s\n", rc, out.c_str());
    return 1;
  }
  std::printf("docking through the processes (triton-demo --rate 0 --docking-only, %s)\n",
              scenario.c_str());
  std::printf("  lock-step real-time factor        %8.1f x   (%.1f s simulated in %.1f s)\n",
              sim_s / wall_s, sim_s, wall_s);
  const std::regex proc(
      "\\{\"name\": \"([a-z-]+)\", \"exit\": (-?[0-9]+), \"peak_rss_kib\": (-?[0-9]+), "
      "\"cpu_s\": ([0-9.e+-]+)\\}");
  for (auto it = std::sregex_iterator(j.begin(), j.end(), proc); it != std::sregex_iterator();
       ++it) {
    const auto& p = *it;
    std::printf("  %-16s peak RSS %6.1f MiB   CPU %5.1f s (%3.0f %% of one core)\n",
                p[1].str().c_str(), std::stod(p[3]) / 1024.0, std::stod(p[4]),
                100 * std::stod(p[4]) / wall_s);
  }
  return 0;
}
