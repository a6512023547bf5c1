// The panel detector on the simulator's rendered front-camera frames:
// tank water (0.1 /m) and sea water (0.5 /m, glare), 0.7-5 m and
// +-30 deg. Truth: the simulator's T_front_panel. Tests may link the simulator.
#include <gtest/gtest.h>

#include <cstdio>

#include "triton/config.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace tp = triton::perception;
namespace ts = triton::sim;

namespace {
struct Row {
  int found = 0, n = 0;
  double se = 0, max_e = 0, max_rot_deg = 0;
};

// Put the vehicle so that its front camera looks at the panel from `range_m`
// along x_P, at bearing `yaw_rad` around the panel (the vehicle heading at the panel centre).
void place(ts::Simulator& sim, double range_m, double yaw_rad, double dz_m) {
  const ts::Pose t_w_p = sim.T_w_p();
  const ts::Pose t_b_c = sim.body().pose().inverse() * sim.T_w_front();
  const Eigen::Vector3d dir_p(std::cos(yaw_rad), std::sin(yaw_rad),
                              0);  // from panel to camera, in P
  const Eigen::Vector3d cam_w = t_w_p * (dir_p * range_m + Eigen::Vector3d(0, 0, dz_m));
  const Eigen::Vector3d look_w = t_w_p.linear() * (-dir_p);
  const double heading = std::atan2(look_w.y(), look_w.x());
  ts::BodyState& b = sim.body();
  b.q_w_b = Eigen::Quaterniond(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()));
  b.p_w = cam_w - b.q_w_b * t_b_c.translation();
  b.v_b.setZero();
  b.w_b.setZero();
}

Row run_condition(const std::string& scenario, double range_m, const std::vector<double>& yaws_deg,
                  bool print) {
  auto cfg =
      ts::load_scenario(triton::test::source_dir() + "/config/scenarios/" + scenario + ".pbtxt");
  const ts::SimAssets assets = ts::load_assets(cfg, triton::test::source_dir());
  ts::Simulator sim(cfg, assets, 5);
  auto dcfg = triton::config::load<triton::config::PanelDetectorConfig>(
      triton::test::source_dir() + "/config/vehicle/perception/panel_detector.pbtxt");
  const tp::CameraModel cam =
      tp::load_camera_yaml(triton::test::source_dir() + "/config/vehicle/front_camera.yaml");
  const tp::PanelDetector det(dcfg, assets.panel_template, cam);
  Row row;
  int k = 0;
  for (double yd : yaws_deg) {
    place(sim, range_m, yd * M_PI / 180, 0.05 * (k++ % 3 - 1));
    sim.step(0.01);  // advance the clock (caustics, noise) and re-place
    place(sim, range_m, yd * M_PI / 180, 0.05 * ((k - 1) % 3 - 1));
    const cv::Mat img = sim.render_front();
    const ts::Pose t_c_p = sim.T_w_front().inverse() * sim.T_w_p();
    const auto d = det.detect(img);
    ++row.n;
    if (!d.found || !d.has_pose) {
      if (print)
        std::printf("  %s %.1f m %+.0f deg: not found (%s)\n", scenario.c_str(), range_m, yd,
                    d.detail.c_str());
      continue;
    }
    ++row.found;
    const double e = (d.p_c_p_m - t_c_p.translation()).norm();
    const double rot = Eigen::AngleAxisd(d.r_c_p.transpose() * t_c_p.linear()).angle() * 180 / M_PI;
    if (print && rot > 10)
      std::printf(
          "  %s %.1f m %+.0f deg: pos err %.3f m, rot err %.1f deg, %d inliers, reproj %.2f px\n",
          scenario.c_str(), range_m, yd, e, rot, d.inliers, d.reprojection_px);
    const double sig = std::sqrt(d.covariance.topLeftCorner<3, 3>().trace());
    // Each detection is right within 10 % of the range or its reported 3 sigma.
    // Beyond 2 m the planar pose can flip to its mirror (docs/perception.md):
    // the position stays within 15 % of the range, the EKF gate sees the rest.
    if (range_m <= 2.0) {
      EXPECT_LT(e, std::max(0.1 * range_m, 3 * sig)) << scenario << " " << range_m << " m " << yd;
    } else {
      EXPECT_LT(e, 0.15 * range_m) << scenario << " " << range_m << " m " << yd;
    }
    row.se += e * e;
    row.max_e = std::max(row.max_e, e);
    row.max_rot_deg = std::max(row.max_rot_deg, rot);
  }
  return row;
}
}  // namespace

TEST(PanelDetectorSim, PositionErrorTableOnSimulatorFrames) {
  const std::vector<double> yaws = {-30, -15, 0, 15, 30};
  const double ranges[] = {0.7, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0};
  std::printf(
      "simulator tank frames (0.1 /m): range_m  found  rms_pos_err_m  max_pos_err_m  "
      "max_rot_err_deg\n");
  for (double r : ranges) {
    const Row row = run_condition("tank", r, yaws, true);
    std::printf("  %5.1f  %d/%d  %8.4f  %8.4f  %7.2f\n", r, row.found, row.n,
                row.found ? std::sqrt(row.se / row.found) : 0.0, row.max_e, row.max_rot_deg);
    if (r <= 3.0) {
      EXPECT_GE(row.found, row.n - 1) << r << " m";
    }
    if (r <= 1.5 && row.found) {
      EXPECT_LT(row.max_e, 0.03) << r << " m";  // docking waypoints: far inside 10 cm
      EXPECT_LT(row.max_rot_deg, 3.0) << r << " m";
    }
  }
}

TEST(PanelDetectorSim, DetectionRateInSeaWaterWithGlare) {
  std::vector<double> yaws;
  for (int i = 0; i < 10; ++i)
    yaws.push_back(-27 + 6 * i);
  std::printf("simulator sea frames (0.5 /m, glare): range_m  detection rate\n");
  for (double r : {0.7, 1.5, 2.5, 3.5}) {
    const Row row = run_condition("sea", r, yaws, false);
    std::printf("  %4.1f  %.2f  (max pos err %.3f m)\n", r, static_cast<double>(row.found) / row.n,
                row.max_e);
    if (r <= 1.5) {
      EXPECT_GE(row.found, 8) << r << " m";
    }
    if (row.found) {
      EXPECT_LT(row.max_e, 0.1 * r) << r << " m";
    }
  }
}
