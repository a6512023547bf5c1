// make-valve-training SCENARIO OUT_PREFIX [--seed N]: render the docked
// stereo pair of a scenario and the truth masks of the valve's red markers
// (OUT_left.png, OUT_right.png, OUT_left_mask.png, OUT_right_mask.png), the
// training input of `triton-detect train-valve`. Test-side tool (simulator truth).
#include <iostream>
#include <opencv2/imgcodecs.hpp>

#include "triton_test_manip_sim.hpp"
#include "triton_test_paths.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: make-valve-training SCENARIO OUT_PREFIX [--seed N]\n";
    return 2;
  }
  namespace tt = triton::perception::testing;
  const std::string out = argv[2];
  uint64_t seed = 1;
  if (argc >= 5 && std::string(argv[3]) == "--seed") {
    seed = std::stoull(argv[4]);
  }
  auto cfg = tt::scenario(argv[1]);
  const auto assets = triton::sim::load_assets(cfg, triton::test::source_dir());
  triton::sim::Simulator sim(cfg, assets, seed);
  tt::place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  cv::imwrite(out + "_left.png", l);
  cv::imwrite(out + "_right.png", r);
  cv::imwrite(out + "_left_mask.png", tt::marker_mask(sim, assets.stereo, false));
  cv::imwrite(out + "_right_mask.png", tt::marker_mask(sim, assets.stereo, true));
  std::cout << "wrote " << out << "_{left,right}{,_mask}.png\n";
  return 0;
}
