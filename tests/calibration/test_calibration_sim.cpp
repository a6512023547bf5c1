// The simulated tank day: the board rendered through a world's true cameras and water, then
// calibrated as real images are. Each result is compared with the simulator's drawn truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <opencv2/core/eigen.hpp>

#include "triton/calibration/camera_calibration.hpp"
#include "triton/calibration/mounting.hpp"
#include "triton/config.hpp"
#include "triton/sim/as_built.hpp"
#include "triton/sim/assets.hpp"
#include "triton/sim/calibration_views.hpp"
#include "triton/sim/geometry.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;
namespace ts = triton::sim;

namespace {

template <class T>
T load(const std::string& rel) {
  return triton::config::load<T>(triton::test::source_dir() + "/" + rel);
}

ts::DrawnWorld world(const std::string& scenario, triton::config::SimWorld kind, uint64_t seed) {
  auto cfg =
      ts::load_scenario(triton::test::source_dir() + "/config/scenarios/" + scenario + ".pbtxt");
  cfg.set_world(kind);
  return ts::trial_world(cfg, ts::load_assets(cfg, triton::test::source_dir()), seed);
}

struct Case {
  const char* scenario;
  triton::config::SimWorld kind;
  uint64_t seed;
};

const Case kCases[] = {{"tank", triton::config::WORLD_AS_BUILT, 500001},
                       {"sea", triton::config::WORLD_AS_BUILT, 510001},
                       {"tank", triton::config::WORLD_NOMINAL, 1}};

}  // namespace

TEST(CalibrationDay, FrontCameraIntrinsicsMatchTheDrawnCamera) {
  const auto board = load<triton::config::CalibrationBoard>("config/calibration/front_board.pbtxt");
  const auto cfg = load<triton::config::CameraCalibrationConfig>("config/calibration/front.pbtxt");
  const auto views =
      load<triton::config::CalibrationViewsConfig>("config/sim/calibration_views_front.pbtxt");
  for (const Case& c : kCases) {
    const ts::DrawnWorld w = world(c.scenario, c.kind, c.seed);
    const auto shots = ts::render_front_board_views(w, board, views, c.seed);
    tc::IntrinsicsCalibrator cal(cfg, board);
    for (size_t i = 0; i < shots.size(); ++i)
      cal.add(std::to_string(i), shots[i].image);
    const tc::IntrinsicsResult r = cal.calibrate();
    const cv::Matx33d& K = w.assets.front.K;
    const double efx = r.k(0, 0) / K(0, 0) - 1, efy = r.k(1, 1) / K(1, 1) - 1;
    const double ecx = r.k(0, 2) - K(0, 2), ecy = r.k(1, 2) - K(1, 2);
    const double ek1 = r.dist[0] - w.assets.front.D[0];
    std::printf(
        "front camera, %s %s seed %llu: %d/%zu views, RMS %.3f px; fx %+.3f %% fy %+.3f %% "
        "(sigma %.3f %%), cx %+.2f cy %+.2f px (sigma %.2f %.2f), k1 %+.4f (sigma %.4f)\n",
        c.scenario, c.kind == triton::config::WORLD_AS_BUILT ? "as-built" : "nominal",
        static_cast<unsigned long long>(c.seed), r.views_used, r.views.size(), r.rms_px, 100 * efx,
        100 * efy, 100 * r.sigma[0] / r.k(0, 0), ecx, ecy, r.sigma[2], r.sigma[3], ek1, r.sigma[4]);
    EXPECT_LT(std::abs(efx), 0.002);
    EXPECT_LT(std::abs(efy), 0.002);
    EXPECT_LT(std::abs(ecx), 3.0);
    EXPECT_LT(std::abs(ecy), 3.0);
    EXPECT_LT(std::abs(ek1), 0.01);
    // The fit's own sigma covers its error.
    EXPECT_LT(std::abs(ecx), 4 * r.sigma[2]);
    EXPECT_LT(std::abs(ecy), 4 * r.sigma[3]);
    EXPECT_LT(r.rms_px, 0.5);
    // A view the diver moved during is never used.
    for (size_t i = 0; i < shots.size(); ++i) {
      if (shots[i].blurred) {
        EXPECT_FALSE(r.views[i].used) << "blurred view " << i << " used";
      }
    }
    EXPECT_GE(r.views_used, 20);
  }
}

TEST(CalibrationDay, StereoPairMatchesTheDrawnPair) {
  const auto board =
      load<triton::config::CalibrationBoard>("config/calibration/stereo_board.pbtxt");
  const auto cfg = load<triton::config::StereoCalibrationConfig>("config/calibration/stereo.pbtxt");
  const auto views =
      load<triton::config::CalibrationViewsConfig>("config/sim/calibration_views_stereo.pbtxt");
  for (const Case& c : kCases) {
    const ts::DrawnWorld w = world(c.scenario, c.kind, c.seed);
    const auto shots = ts::render_stereo_board_views(w, board, views, c.seed);
    tc::StereoCalibrator cal(cfg, board);
    for (size_t i = 0; i < shots.size(); ++i)
      cal.add(std::to_string(i), shots[i].image, shots[i].right);
    const tc::StereoResult s = cal.calibrate();
    const auto& st = w.assets.stereo;
    const ts::Pose T_r_l = st.T_l_r.inverse();
    const double b_true = T_r_l.translation().norm(), b = cv::norm(s.t_r_l_m);
    Eigen::Matrix3d R;
    cv::cv2eigen(s.r_r_l, R);
    const double rot_err = Eigen::AngleAxisd(R * T_r_l.linear().transpose()).angle();
    const double efl = s.left.k(0, 0) / st.left.K(0, 0) - 1,
                 efr = s.right.k(0, 0) / st.right.K(0, 0) - 1;
    std::printf(
        "stereo pair, %s %s seed %llu: %d pairs, RMS %.3f px; focal L %+.3f %% R %+.3f %%; "
        "baseline %+.3f %% (%+.2f mm, sigma %.2f mm); rotation %.3f deg (sigma %.3f %.3f "
        "%.3f deg)\n",
        c.scenario, c.kind == triton::config::WORLD_AS_BUILT ? "as-built" : "nominal",
        static_cast<unsigned long long>(c.seed), s.pairs_used, s.rms_px, 100 * efl, 100 * efr,
        100 * (b / b_true - 1), 1e3 * (b - b_true), 1e3 * s.baseline_sigma_m, rot_err * 180 / M_PI,
        s.rotation_sigma_rad[0] * 180 / M_PI, s.rotation_sigma_rad[1] * 180 / M_PI,
        s.rotation_sigma_rad[2] * 180 / M_PI);
    EXPECT_LT(std::abs(efl), 0.002);
    EXPECT_LT(std::abs(efr), 0.002);
    EXPECT_LT(std::abs(b / b_true - 1), 0.002);
    EXPECT_LT(std::abs(b - b_true), 4 * s.baseline_sigma_m + 1e-5);
    EXPECT_LT(rot_err, 0.1 * M_PI / 180);
    EXPECT_GE(s.pairs_used, 15);
  }
}

TEST(CalibrationDay, FrontCameraMountMatchesTheDrawnMount) {
  const auto board = load<triton::config::CalibrationBoard>("config/calibration/front_board.pbtxt");
  const auto cfg = load<triton::config::CameraCalibrationConfig>("config/calibration/front.pbtxt");
  const auto views =
      load<triton::config::CalibrationViewsConfig>("config/sim/calibration_views_front.pbtxt");
  const auto jig = load<triton::config::CalibrationJig>("config/calibration/front_mount_jig.pbtxt");
  for (const Case& c : kCases) {
    const ts::DrawnWorld w = world(c.scenario, c.kind, c.seed);
    // The intrinsics first, from the diver's views, as on the day.
    tc::IntrinsicsCalibrator ic(cfg, board);
    for (const auto& shot : ts::render_front_board_views(w, board, views, c.seed))
      ic.add("view", shot.image);
    const tc::IntrinsicsResult in = ic.calibrate();
    tc::MountingCalibrator mc(cfg, board, jig, in.k, tc::distortion_row(in.dist));
    for (const auto& shot : ts::render_jig_views(w, board, jig, c.seed))
      mc.add("jig", shot.image);
    const tc::MountingResult m = mc.calibrate();
    const ts::Pose T = ts::to_pose(w.cfg.front_camera().pose_b());
    const double rot_err = Eigen::AngleAxisd(m.T_b_c.linear() * T.linear().transpose()).angle();
    const double pos_err = (m.T_b_c.translation() - T.translation()).norm();
    // The drawing's mount, for scale: what the vehicle believed before.
    Eigen::Matrix3d nominal;
    nominal << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    const double drawn_err = Eigen::AngleAxisd(nominal * T.linear().transpose()).angle();
    std::printf(
        "front mount, %s %s seed %llu: %d/%zu jig poses; rotation error %.3f deg (sigma "
        "%.3f per axis; the drawing was %.3f deg off), position error %.2f mm (sigma %.2f "
        "per axis)\n",
        c.scenario, c.kind == triton::config::WORLD_AS_BUILT ? "as-built" : "nominal",
        static_cast<unsigned long long>(c.seed), m.views_used, m.views.size(), rot_err * 180 / M_PI,
        m.rotation_sigma_rad * 180 / M_PI, drawn_err * 180 / M_PI, 1e3 * pos_err,
        1e3 * m.position_sigma_m);
    EXPECT_LT(rot_err, 0.2 * M_PI / 180);
    EXPECT_LT(pos_err, 0.005);
    EXPECT_LT(rot_err, 3 * std::sqrt(3.0) * m.rotation_sigma_rad);
    EXPECT_LT(pos_err, 3 * std::sqrt(3.0) * m.position_sigma_m);
    EXPECT_EQ(m.views_used, jig.board_b_size());
  }
}

TEST(CalibrationDay, ViewsAreReproducibleAndBadRangesRefused) {
  const auto board = load<triton::config::CalibrationBoard>("config/calibration/front_board.pbtxt");
  auto views =
      load<triton::config::CalibrationViewsConfig>("config/sim/calibration_views_front.pbtxt");
  views.set_views(3);
  views.set_blurred_views(1);
  const ts::DrawnWorld w = world("tank", triton::config::WORLD_AS_BUILT, 500001);
  const auto a = ts::render_front_board_views(w, board, views, 7);
  const auto b = ts::render_front_board_views(w, board, views, 7);
  ASSERT_EQ(a.size(), 3u);
  for (size_t i = 0; i < a.size(); ++i)
    EXPECT_EQ(cv::norm(a[i].image, b[i].image, cv::NORM_INF), 0) << i;
  views.set_min_range_m(2);
  views.set_max_range_m(1);
  EXPECT_THROW(ts::render_front_board_views(w, board, views, 7), std::invalid_argument);
}
