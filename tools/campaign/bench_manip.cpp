// bench-manip: the manipulation detectors' cost per frame on the simulator's docked stereo
// frames (tank), beside bare OpenCV cv::aruco::detectMarkers on the same frames (the
// baseline, measured in the same run). One thread (OpenCV threads off), best of 5.
//   bench-manip [--bin-dir DIR] [--root SRC]
#include <cstdio>
#include <cstdlib>
#include <opencv2/aruco.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "triton/autonomy/autonomy.hpp"
#include "triton/bench.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"

int main(int argc, char** argv) {
  const char* env_root = std::getenv("TRITON_SOURCE_DIR");
  std::string root = env_root ? env_root : TRITON_SOURCE_DIR_DEFAULT;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--root") {
      root = argv[i + 1];
    }
  }
  cv::setNumThreads(0);
  auto scfg = triton::sim::load_scenario(root + "/config/scenarios/tank.pbtxt");
  triton::sim::Simulator sim(scfg, triton::sim::load_assets(scfg, root), 1);
  // 20 docked frames, the vehicle 1 mm apart each (every frame rendered afresh).
  std::vector<cv::Mat> left, right, grey;
  for (int k = 0; k < 20; ++k) {
    triton::sim::Pose T = sim.panel().T_p_b_dock();
    T.translation().x() += 0.001 * k;
    const triton::sim::Pose W = sim.T_w_p() * T;
    sim.body().p_w = W.translation();
    sim.body().q_w_b = Eigen::Quaterniond(W.linear());
    sim.step(0.01);
    auto [l, r] = sim.render_stereo();
    left.push_back(l);
    right.push_back(r);
  }
  const auto mc = triton::autonomy::load_manipulation_config(root);
  const triton::perception::ValveDetector vdet(mc.valve, mc.valve_histogram, mc.stereo);
  const triton::perception::MarkerDetector mdet(mc.marker, mc.stereo.left);
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const auto params = cv::aruco::DetectorParameters::create();
  const int n = static_cast<int>(left.size());
  int found = 0, markers = 0, base_markers = 0;
  const double base_ns = triton::bench::ns_per_call(
      [&](int i) {
        cv::Mat g;
        cv::cvtColor(left[static_cast<size_t>(i)], g, cv::COLOR_BGR2GRAY);
        std::vector<int> ids;
        std::vector<std::vector<cv::Point2f>> corners;
        cv::aruco::detectMarkers(g, dict, corners, ids, params);
        base_markers += static_cast<int>(ids.size());
      },
      n);
  const double valve_ns = triton::bench::ns_per_call(
      [&](int i) {
        found += vdet.detect(left[static_cast<size_t>(i)], right[static_cast<size_t>(i)]).found;
      },
      n);
  const double marker_ns = triton::bench::ns_per_call(
      [&](int i) {
        markers += static_cast<int>(mdet.detect_configured(left[static_cast<size_t>(i)]).size());
      },
      n);
  std::printf("bench-manip: %d docked stereo frames (tank), one thread, best of 5\n", n);
  std::printf("  baseline: cv::aruco::detectMarkers (grey conversion + detection) %8.3f ms/frame\n",
              base_ns * 1e-6);
  std::printf(
      "  valve detector (stereo pair)                              %8.3f ms/frame  %.2f x "
      "baseline (found %d/%d)\n",
      valve_ns * 1e-6, valve_ns / base_ns, found / 5, n);
  std::printf(
      "  marker detector (sub-pixel corners + IPPE pose)           %8.3f ms/frame  %.2f x "
      "baseline (markers %d per run)\n",
      marker_ns * 1e-6, marker_ns / base_ns, markers / 5);
  return found > 0 ? 0 : 1;
}
