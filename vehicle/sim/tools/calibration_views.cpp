// triton-sim-calibration-views: the simulated tank day's images. A board held in front of the
// front camera and below the stereo pair of one world (nominal, or as built from a trial seed),
// written as PNG files for triton-calibrate, and the world's true cameras beside them (truth/,
// for the tests and the comparison; the vehicle's tools never read it).
//   triton-sim-calibration-views --scenario tank --seed N --out DIR [--world as-built|nominal]
// Writes DIR/front/NNN.png, DIR/mount/NNN.png (the mounting jig's poses), DIR/stereo/left/NNN.png,
// DIR/stereo/right/NNN.png, DIR/truth/front_camera.yaml, DIR/truth/stereo_camera.yaml,
// DIR/truth/front_camera_mount.txt, DIR/truth/as_built.pbtxt.
#include <google/protobuf/text_format.h>
#include <CLI/CLI.hpp>
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include "triton/cli.hpp"
#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/sim/as_built.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/calibration_views.hpp"
#include "triton/sim/geometry.hpp"

namespace fs = std::filesystem;

namespace {

void write_png(const fs::path& p, const cv::Mat& m) {
  if (!cv::imwrite(p.string(), m))
    throw std::runtime_error(p.string() + ": cannot write");
}

cv::Mat dist_row(const triton::sim::CameraModel& c) {
  return cv::Mat(cv::Matx<double, 1, 5>(c.D.val)).clone();
}

void write_truth(const fs::path& dir, const triton::sim::DrawnWorld& w) {
  {
    cv::FileStorage f((dir / "front_camera.yaml").string(), cv::FileStorage::WRITE);
    f.writeComment(" The simulated world's true front camera (not the vehicle's belief).");
    f << "image_width" << w.assets.front.size.width << "image_height" << w.assets.front.size.height;
    f << "camera_matrix" << cv::Mat(w.assets.front.K) << "distortion_coefficients"
      << dist_row(w.assets.front);
  }
  {
    const auto& s = w.assets.stereo;
    const triton::sim::Pose T_r_l = s.T_l_r.inverse();
    cv::Mat R, T;
    cv::eigen2cv(Eigen::Matrix3d(T_r_l.linear()), R);
    cv::eigen2cv(Eigen::Vector3d(T_r_l.translation()), T);
    cv::FileStorage f((dir / "stereo_camera.yaml").string(), cv::FileStorage::WRITE);
    f.writeComment(" The simulated world's true stereo pair (not the vehicle's belief).");
    f << "image_width" << s.left.size.width << "image_height" << s.left.size.height;
    f << "K1" << cv::Mat(s.left.K) << "D1" << dist_row(s.left) << "K2" << cv::Mat(s.right.K) << "D2"
      << dist_row(s.right) << "R" << R << "T" << T;
  }
  {
    // The true mount, as the navigation's CameraMount would read it (position in B, rotation
    // after the nominal forward mount, ZYX Euler).
    const triton::sim::Pose T = triton::sim::to_pose(w.cfg.front_camera().pose_b());
    triton::sim::Mat3 nominal;
    nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    const triton::sim::Vec3 rpy = triton::geometry::rpy_zyx(nominal.transpose() * T.linear());
    std::ofstream(dir / "front_camera_mount.txt")
        << "x_m: " << T.translation().x() << " y_m: " << T.translation().y()
        << " z_m: " << T.translation().z() << " roll_rad: " << rpy.x() << " pitch_rad: " << rpy.y()
        << " yaw_rad: " << rpy.z() << "\n";
  }
  std::string text;
  google::protobuf::TextFormat::PrintToString(w.record, &text);
  std::ofstream(dir / "as_built.pbtxt") << text;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"triton-sim-calibration-views: the simulated tank day's board images"};
  std::string scenario = "tank", world = "as-built", out, root = ".";
  std::string front_board = "config/calibration/front_board.pbtxt",
              stereo_board = "config/calibration/stereo_board.pbtxt",
              front_views = "config/sim/calibration_views_front.pbtxt",
              stereo_views = "config/sim/calibration_views_stereo.pbtxt",
              jig = "config/calibration/front_mount_jig.pbtxt";
  uint64_t seed = 1;
  app.add_option("--scenario", scenario, "scenario name (config/scenarios/NAME.pbtxt) or file");
  app.add_option("--world", world, "as-built (drawn from the seed, as a trial) or nominal")
      ->check(CLI::IsMember({"as-built", "nominal"}));
  app.add_option("--seed", seed, "trial seed: the world a campaign trial of this seed runs");
  app.add_option("--out", out, "folder to write (created)")->required();
  app.add_option("--root", root, "folder holding config/ (default .)");
  app.add_option("--front-board", front_board, "CalibrationBoard held before the front camera");
  app.add_option("--stereo-board", stereo_board, "CalibrationBoard held below the stereo pair");
  app.add_option("--front-views", front_views, "CalibrationViewsConfig, front camera");
  app.add_option("--stereo-views", stereo_views, "CalibrationViewsConfig, stereo pair");
  app.add_option("--jig", jig, "CalibrationJig: the front board's mounting jig");
  if (const auto status = triton::parse_command_line(app, argc, argv))
    return *status;
  try {
    auto rel = [&](const std::string& p) { return p.rfind('/', 0) == 0 ? p : root + "/" + p; };
    const std::string scen_file =
        scenario.find('/') == std::string::npos && scenario.find('.') == std::string::npos
            ? root + "/config/scenarios/" + scenario + ".pbtxt"
            : scenario;
    auto cfg = triton::sim::load_scenario(scen_file);
    cfg.set_world(world == "as-built" ? triton::config::WORLD_AS_BUILT
                                      : triton::config::WORLD_NOMINAL);
    const auto fb = triton::config::load<triton::config::CalibrationBoard>(rel(front_board));
    const auto sb = triton::config::load<triton::config::CalibrationBoard>(rel(stereo_board));
    const auto fv = triton::config::load<triton::config::CalibrationViewsConfig>(rel(front_views));
    const auto sv = triton::config::load<triton::config::CalibrationViewsConfig>(rel(stereo_views));
    const auto jg = triton::config::load<triton::config::CalibrationJig>(rel(jig));
    const auto w = triton::sim::trial_world(cfg, triton::sim::load_assets(cfg, root), seed);
    const fs::path o(out);
    for (const char* d : {"front", "mount", "stereo/left", "stereo/right", "truth"})
      fs::create_directories(o / d);
    // The day is held in the calibration tank's water, with the world's own cameras.
    const auto wf = triton::sim::calibration_world(w, fv.water_scenario(), root);
    const auto ws = triton::sim::calibration_world(w, sv.water_scenario(), root);
    const auto front = triton::sim::render_front_board_views(wf, fb, fv, seed);
    const auto stereo = triton::sim::render_stereo_board_views(ws, sb, sv, seed);
    char name[32];
    for (size_t i = 0; i < front.size(); ++i) {
      std::snprintf(name, sizeof name, "%03zu.png", i);
      write_png(o / "front" / name, front[i].image);
    }
    for (size_t i = 0; i < stereo.size(); ++i) {
      std::snprintf(name, sizeof name, "%03zu.png", i);
      write_png(o / "stereo/left" / name, stereo[i].image);
      write_png(o / "stereo/right" / name, stereo[i].right);
    }
    const auto mount = triton::sim::render_jig_views(wf, fb, jg, seed);
    for (size_t i = 0; i < mount.size(); ++i) {
      std::snprintf(name, sizeof name, "%03zu.png", i);
      write_png(o / "mount" / name, mount[i].image);
    }
    write_truth(o / "truth", w);
    std::cout << "wrote " << front.size() << " front views and " << stereo.size()
              << " stereo pairs of the " << world << " world of seed " << seed << " (" << scenario
              << ") to " << out << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "triton-sim-calibration-views: " << e.what() << "\n";
    return 2;
  }
}
