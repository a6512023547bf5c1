#include "triton/sim/assets.hpp"

#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "triton/config.hpp"
#include "triton/sim/calibration_views.hpp"

namespace triton::sim {

namespace {
std::string join(const std::string& root, const std::string& p) {
  if (p.empty() || p[0] == '/' || root.empty()) {
    return p;
  }
  return root + "/" + p;
}
}  // namespace

triton::config::SimConfig load_scenario(const std::string& path) {
  return triton::config::load<triton::config::SimConfig>(path);
}

SimAssets load_assets(const triton::config::SimConfig& cfg, const std::string& root_dir) {
  SimAssets a;
  a.front = read_camera_yaml(join(root_dir, cfg.front_camera().calibration_file()));
  a.stereo = read_stereo_yaml(join(root_dir, cfg.stereo_camera().calibration_file()));
  const std::string tp = join(root_dir, cfg.panel().template_file());
  a.panel_template = cv::imread(tp, cv::IMREAD_COLOR);
  if (a.panel_template.empty()) {
    throw std::runtime_error(tp + ": cannot read the panel template image");
  }
  return a;
}

DrawnWorld calibration_world(const DrawnWorld& world, const std::string& water_scenario,
                             const std::string& root_dir) {
  if (water_scenario.empty())
    return world;
  return in_water_of(
      world, load_scenario(join(root_dir, "config/scenarios/" + water_scenario + ".pbtxt")));
}

}  // namespace triton::sim
