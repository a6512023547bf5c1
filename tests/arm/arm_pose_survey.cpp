// arm-pose-survey: for candidate arm poses (joint angles), is the gripper marker seen in
// both stereo images of the docked vehicle, how far, and where is the tip over the shelf?
// A design aid for config/vehicle/arm/arm.pbtxt's calibration_pose_rad (the simulator's truth
// drives the arm here; the vehicle never runs this).
//   arm-pose-survey q0 q1 q2 q3 [q0 q1 q2 q3 ...]   (rad)
//   arm-pose-survey --grid                          (a coarse grid)
//   arm-pose-survey --calibration                   (config/vehicle/arm/arm.pbtxt's calibration
//   poses)
// "jaws L+R e..." (when the marker is seen in both images): the jaws' ends found in each image
// by tests/arm/jaw_probe.hpp and each one's tool-tip error along x_E against the truth, mm;
// ARM_SURVEY_DUMP=FILE.png writes the last pose's left image with the jaw ends found.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "jaw_probe.hpp"
#include "triton/config.hpp"
#include "triton/config/arm.pb.h"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton_test_manip_sim.hpp"

namespace ts = triton::sim;
namespace tp = triton::perception;
using namespace triton::perception::testing;

int main(int argc, char** argv) {
  std::vector<std::array<double, 4>> poses;
  if (argc > 1 && std::string(argv[1]) == "--grid") {
    for (double s : {-0.6, -0.3, 0.0, 0.3, 0.6})
      for (double sh = -1.2; sh <= 0.61; sh += 0.3)
        for (double el = -2.4; el <= 0.01; el += 0.3)
          for (double r : {-1.5708, 0.0, 1.5708})
            poses.push_back({s, sh, el, r});
  } else if (argc > 1 && std::string(argv[1]) == "--calibration") {
    const auto acfg = triton::config::load<triton::config::ArmConfig>(
        triton::test::source_dir() + "/config/vehicle/arm/arm.pbtxt");
    const auto& p = acfg.calibration_pose_rad();
    for (int i = 0; i + 3 < p.size(); i += 4)
      poses.push_back({p.Get(i), p.Get(i + 1), p.Get(i + 2), p.Get(i + 3)});
  } else {
    for (int i = 1; i + 3 < argc; i += 4)
      poses.push_back({std::atof(argv[i]), std::atof(argv[i + 1]), std::atof(argv[i + 2]),
                       std::atof(argv[i + 3])});
  }
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 1);
  place_docked(sim);
  const tp::MarkerDetector mdet(
      triton::config::load<triton::config::MarkerDetectorConfig>(
          triton::test::source_dir() + "/config/vehicle/perception/marker_detector.pbtxt"),
      tp::load_stereo_yaml(triton::test::source_dir() + "/config/vehicle/stereo_camera.yaml").left);
  const auto stereo =
      tp::load_stereo_yaml(triton::test::source_dir() + "/config/vehicle/stereo_camera.yaml");
  std::printf(
      "q0 q1 q2 q3 | seen L R | marker dist m | tip z_P above shelf m | tip P | err mm | coll | "
      "jaws\n");
  int both = 0, with_jaw = 0, jaw_n = 0;
  double jaw_sum = 0;
  for (const auto& q : poses) {
    for (int i = 0; i < 400; ++i) {
      triton::hw::ArmJointVelocityCommand c;
      double e = 0;
      for (int j = 0; j < 4; ++j) {
        const double d = q[static_cast<size_t>(j)] - sim.arm().q()[static_cast<size_t>(j)];
        e = std::max(e, std::abs(d));
        c.add_qdot_radps(std::clamp(4 * d, -0.5, 0.5));
      }
      sim.set_arm_velocity(c);
      if (e < 1e-3)
        break;
      sim.step(0.05);
      place_docked(sim);
    }
    const auto [l, r] = sim.render_stereo();
    const auto ml = mdet.gripper(mdet.detect_configured(l));
    const auto mr = mdet.gripper(mdet.detect_configured(r));
    const auto& g = sim.arm().true_geometry();
    const ts::Pose T_w_a = sim.body().pose() * g.T_b_a;
    const ts::Pose T_w_e = T_w_a * g.fk(sim.arm().q());
    const Eigen::Vector3d tip_p = sim.T_w_p().inverse() * T_w_e.translation();
    const Eigen::Vector3d m_w = T_w_e * Eigen::Vector3d(-0.7 * g.lt, 0, -0.046);
    const Eigen::Vector3d m_c = sim.T_w_stereo_left().inverse() * m_w;
    double err = -1;
    if (ml && mr)
      err = (tp::MarkerDetector::triangulate_centre(stereo, *ml, *mr) - m_c).norm() * 1e3;
    // Corner refinements compared (env ARM_SURVEY_METHODS=1).
    if (std::getenv("ARM_SURVEY_METHODS")) {
      auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
      for (int method = 0; method < 6; ++method) {
        auto prm = cv::aruco::DetectorParameters::create();
        prm->cornerRefinementMethod = method == 0   ? cv::aruco::CORNER_REFINE_NONE
                                      : method <= 3 ? cv::aruco::CORNER_REFINE_SUBPIX
                                      : method == 4 ? cv::aruco::CORNER_REFINE_CONTOUR
                                                    : cv::aruco::CORNER_REFINE_APRILTAG;
        prm->cornerRefinementWinSize = method == 1 ? 2 : method == 2 ? 3 : 5;
        std::array<std::vector<cv::Point2f>, 2> cs;
        bool ok = true;
        for (int side = 0; side < 2; ++side) {
          cv::Mat grey;
          cv::cvtColor(side == 0 ? l : r, grey, cv::COLOR_BGR2GRAY);
          std::vector<int> ids;
          std::vector<std::vector<cv::Point2f>> corners;
          cv::aruco::detectMarkers(grey, dict, corners, ids, prm);
          bool found = false;
          for (size_t i = 0; i < ids.size(); ++i)
            if (ids[i] == 1) {
              cs[static_cast<size_t>(side)] = corners[i];
              found = true;
            }
          ok = ok && found;
        }
        if (!ok) {
          std::printf(" m%d: -", method);
          continue;
        }
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (size_t k = 0; k < 4; ++k)
          c += 0.25 * tp::triangulate(stereo, cv::Point2d(cs[0][k]), cv::Point2d(cs[1][k]));
        const Eigen::Vector3d d = c - m_c;
        std::printf(" m%d: %.1f (%.1f %.1f %.1f)", method, d.norm() * 1e3, d.x() * 1e3, d.y() * 1e3,
                    d.z() * 1e3);
      }
      std::printf("\n");
    }
    // The jaws' ends (tool tip) found in each image, and their error against the truth, mm.
    std::string jaws = "-";
    if (ml && mr) {
      jaw_probe::JawGeometry jg;
      jg.T_m_e = tp::to_isometry(triton::config::load<triton::config::ArmConfig>(
                                     triton::test::source_dir() + "/config/vehicle/arm/arm.pbtxt")
                                     .t_e_m())
                     .inverse();
      jg.half_gap_m = 0.005 + 0.03 * sim.arm().gripper_opening();
      Eigen::Isometry3d T = ml->T_c_m;
      T.translation() = tp::MarkerDetector::triangulate_centre(stereo, *ml, *mr);
      const double truth = 0.7 * (g.lt - 0.12);
      const auto tl = jaw_probe::find_jaw_tips(l, stereo.left, T, jg);
      const auto tr = jaw_probe::find_jaw_tips(r, stereo.right, tp::T_right_left(stereo) * T, jg);
      if (std::getenv("ARM_SURVEY_DUMP")) {
        cv::Mat d = l.clone();
        for (const auto& t : tl)
          cv::circle(d, t.edge_px, 2, cv::Scalar(0, 0, 255), -1);
        cv::imwrite(std::getenv("ARM_SURVEY_DUMP"), d);
      }
      ++both;
      with_jaw += tl.size() + tr.size() > 0 ? 1 : 0;
      jaws = std::to_string(tl.size()) + "+" + std::to_string(tr.size());
      for (const auto* v : {&tl, &tr})
        for (const auto& t : *v) {
          char b[32];
          std::snprintf(b, sizeof b, " %.1f", (t.offset_m - truth) * 1e3);
          jaw_sum += (t.offset_m - truth) * 1e3;
          ++jaw_n;
          jaws += b;
        }
    }
    std::printf(
        "%.2f %.2f %.2f %.2f | %d %d | %.2f | %.3f | %.3f %.3f %.3f | %.1f | %u | jaws %s\n", q[0],
        q[1], q[2], q[3], ml ? 1 : 0, mr ? 1 : 0, m_c.norm(), cfg.panel().shelf_z_m() - tip_p.z(),
        tip_p.x(), tip_p.y(), tip_p.z(), err, sim.collisions(), jaws.c_str());
    std::fflush(stdout);
  }
  std::printf(
      "%zu poses: marker in both images at %d, a jaw end found at %d (%d jaw ends, "
      "mean tool-tip error %.1f mm)\n",
      poses.size(), both, with_jaw, jaw_n, jaw_n > 0 ? jaw_sum / jaw_n : 0.0);
  return 0;
}
