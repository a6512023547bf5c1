// Calibration boards, one camera's intrinsics and the stereo pair on real photographs (OpenCV's
// stereo sample, opencv-doc), the calibration files and the start-up check.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "triton/autonomy/autonomy.hpp"
#include "triton/calibration/calibration_files.hpp"
#include "triton/calibration/camera_calibration.hpp"
#include "triton/config.hpp"
#include "triton_test_paths.hpp"

namespace tc = triton::calibration;
using triton::config::CalibrationBoard;
using triton::config::CameraCalibrationConfig;

namespace {

const std::string kData = "/usr/share/doc/opencv-doc/examples/data/";

CalibrationBoard charuco() {
  CalibrationBoard b;
  b.set_kind(CalibrationBoard::CHARUCO);
  b.set_squares_x(9);
  b.set_squares_y(7);
  b.set_square_m(0.06);
  b.set_marker_m(0.042);
  return b;
}

CalibrationBoard sample_board() {
  return triton::config::load<CalibrationBoard>(triton::test::source_dir() +
                                                "/config/calibration/opencv_sample_board.pbtxt");
}

CameraCalibrationConfig sample_config() {
  return triton::config::load<CameraCalibrationConfig>(triton::test::source_dir() +
                                                       "/config/calibration/opencv_sample.pbtxt");
}

std::string sample(const char* side, int i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s%02d.jpg", side, i);
  return kData + buf;
}

const int kSampleViews[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};

// The board's own printed image: each corner found where the board's geometry puts it.
void expect_corners_where_drawn(const CalibrationBoard& cfg) {
  const triton::board::Board b(cfg);
  constexpr int kPx = 40;
  cv::Mat img = b.draw(kPx, 1.0);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.8);
  const tc::BoardView v = tc::detect_board(b, img);
  ASSERT_TRUE(v.found) << v.detail;
  EXPECT_EQ(static_cast<int>(v.ids.size()), b.corner_count());
  // A plain chessboard's grid may be found from either end (it is symmetric under a half turn).
  double worst[2] = {0, 0};
  for (int flip = 0; flip < (b.charuco() ? 1 : 2); ++flip)
    for (size_t i = 0; i < v.ids.size(); ++i) {
      const cv::Point3f g = b.corner_g(flip ? b.corner_count() - 1 - v.ids[i] : v.ids[i]);
      // G's origin at pixel (margin, margin) - 0.5: pixel centres are integers.
      const double u = kPx + g.x / b.square_m() * kPx - 0.5,
                   w = kPx + g.y / b.square_m() * kPx - 0.5;
      worst[flip] = std::max(worst[flip], std::hypot(v.uv_px[i].x - u, v.uv_px[i].y - w));
    }
  EXPECT_LT(b.charuco() ? worst[0] : std::min(worst[0], worst[1]), 0.05) << b.describe();
  EXPECT_GT(v.edge_width_px, 0.5);
  EXPECT_LT(v.edge_width_px, 3.0);
}

// A hand-eye file where the vehicle looks: the manipulation config carries it, and the start-up
// check holds its marker-centre RMS to hand_eye_max_rms_m.
TEST(CalibrationFiles, AHandEyeFileIsReadAndChecked) {
  namespace fs = std::filesystem;
  const std::string root = ::testing::TempDir() + "/hand_eye_root";
  fs::remove_all(root);
  fs::create_directories(root + "/config");
  fs::copy(triton::test::source_dir() + "/config/vehicle", root + "/config/vehicle",
           fs::copy_options::recursive);
  EXPECT_FALSE(triton::autonomy::load_manipulation_config(root).hand_eye);
  tc::HandEyeResult r;
  r.T_a_c.translation() = Eigen::Vector3d(0.35, -0.05, 0.06);
  r.rms_m = 0.0042;  // over the 3 mm bound
  r.samples = 50;
  r.poses = 17;
  tc::write_hand_eye_pbtxt(root + "/config/vehicle/hand_eye.pbtxt", tc::hand_eye_message(r),
                           {"2026-12-24", "test.mcap", "test"});
  const auto m = triton::autonomy::load_manipulation_config(root);
  ASSERT_TRUE(m.hand_eye);
  EXPECT_EQ(m.hand_eye->calibration_date(), "2026-12-24");
  EXPECT_DOUBLE_EQ(m.hand_eye->t_a_c().x_m(), 0.35);
  const auto w = tc::check_vehicle_calibrations(root, "2026-12-24");
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NE(w[2].find("hand_eye.pbtxt: marker-centre RMS 4.200 mm over its bound 3.000 mm"),
            std::string::npos)
      << w[2];
}

}  // namespace

TEST(Board, CharucoCornersAreFoundWhereTheBoardDrawsThem) {
  expect_corners_where_drawn(charuco());
}

TEST(Board, ChessboardCornersAreFoundWhereTheBoardDrawsThem) {
  CalibrationBoard c;
  c.set_kind(CalibrationBoard::CHESSBOARD);
  c.set_squares_x(8);
  c.set_squares_y(6);
  c.set_square_m(0.03);
  expect_corners_where_drawn(c);
}

TEST(Board, ImpossibleBoardsAreRefusedNamingTheField) {
  auto expect_refused = [](const CalibrationBoard& c, const std::string& field) {
    try {
      triton::board::Board b(c);
      ADD_FAILURE() << "accepted " << c.ShortDebugString();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  CalibrationBoard c = charuco();
  c.set_marker_m(0.06);
  expect_refused(c, "marker_m");
  c = charuco();
  c.set_dictionary("DICT_9X9_1");
  expect_refused(c, "dictionary");
  c = charuco();
  c.set_dictionary("DICT_4X4_50");
  c.set_squares_x(12);
  c.set_squares_y(10);  // 60 markers
  expect_refused(c, "dictionary");
}

TEST(Board, BlurWidensTheMeasuredEdges) {
  const triton::board::Board b(charuco());
  cv::Mat img = b.draw(40, 1.0);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
  cv::Mat blurred;
  cv::GaussianBlur(img, blurred, cv::Size(0, 0), 1.6);
  const auto sharp = tc::detect_board(b, img), soft = tc::detect_board(b, blurred);
  ASSERT_TRUE(sharp.found && soft.found);
  EXPECT_GT(soft.edge_width_px, 1.5 * sharp.edge_width_px)
      << sharp.edge_width_px << " vs " << soft.edge_width_px;
}

// OpenCV's stereo sample (real photographs of a 9x6 chessboard): our calibration against the
// sample's own result (left_intrinsics.yml, computed by OpenCV's calibration sample).
TEST(CameraCalibration, RealPhotographsAgreeWithOpenCvsOwnResult) {
  tc::IntrinsicsCalibrator cal(sample_config(), sample_board());
  for (int i : kSampleViews)
    cal.add(std::to_string(i), cv::imread(sample("left", i), cv::IMREAD_GRAYSCALE));
  const tc::IntrinsicsResult r = cal.calibrate();
  cv::FileStorage ref(kData + "left_intrinsics.yml", cv::FileStorage::READ);
  cv::Mat k_ref;
  ref["camera_matrix"] >> k_ref;
  ASSERT_FALSE(k_ref.empty());
  const double fx_ref = k_ref.at<double>(0, 0),
               ref_rms = static_cast<double>(ref["avg_reprojection_error"]);
  std::printf(
      "OpenCV stereo sample, left camera: %d/%zu views, RMS %.3f px (OpenCV's sample %.3f); "
      "fx %.2f +- %.2f fy %.2f cx %.2f cy %.2f px (OpenCV's sample fx %.2f cx %.2f cy %.2f); "
      "edge widths",
      r.views_used, r.views.size(), r.rms_px, ref_rms, r.k(0, 0), r.sigma[0], r.k(1, 1), r.k(0, 2),
      r.k(1, 2), fx_ref, k_ref.at<double>(0, 2), k_ref.at<double>(1, 2));
  for (const auto& v : r.views)
    std::printf(" %.1f", v.edge_width_px);
  std::printf(" px\n");
  EXPECT_EQ(r.views_used, 13);
  EXPECT_LT(r.rms_px, 0.35);
  EXPECT_NEAR(r.k(0, 0) / fx_ref, 1.0, 0.01);
  EXPECT_NEAR(r.k(1, 1) / r.k(0, 0), 1.0, 0.005);
  EXPECT_NEAR(r.k(0, 2), k_ref.at<double>(0, 2), 5.0);
  EXPECT_NEAR(r.k(1, 2), k_ref.at<double>(1, 2), 5.0);
  EXPECT_LT(r.dist[0], -0.2);  // the sample's wide lens: strong barrel distortion
  for (const auto& v : r.views) {
    EXPECT_TRUE(v.used) << v.name << ": " << v.reason;
    EXPECT_LT(v.rms_px, 1.0);
  }
}

TEST(StereoCalibration, RealPhotographPairs) {
  triton::config::StereoCalibrationConfig cfg;
  *cfg.mutable_camera() = sample_config();
  cfg.set_min_pairs(10);
  tc::StereoCalibrator cal(cfg, sample_board());
  for (int i : kSampleViews)
    cal.add(std::to_string(i), cv::imread(sample("left", i), cv::IMREAD_GRAYSCALE),
            cv::imread(sample("right", i), cv::IMREAD_GRAYSCALE));
  const tc::StereoResult s = cal.calibrate();
  const double b = cv::norm(s.t_r_l_m);
  std::printf(
      "OpenCV stereo sample pair: %d pairs, RMS %.3f px, baseline %.4f +- %.4f m, T [%.4f "
      "%.4f %.4f] m, rotation sigma %.4f %.4f %.4f rad\n",
      s.pairs_used, s.rms_px, b, s.baseline_sigma_m, s.t_r_l_m[0], s.t_r_l_m[1], s.t_r_l_m[2],
      s.rotation_sigma_rad[0], s.rotation_sigma_rad[1], s.rotation_sigma_rad[2]);
  EXPECT_GE(s.pairs_used, 10);
  EXPECT_LT(s.rms_px, 0.6);
  // A side-by-side pair: the right camera sits along -x of the left one's view.
  EXPECT_LT(s.t_r_l_m[0], 0);
  EXPECT_GT(std::abs(s.t_r_l_m[0]), 5 * (std::abs(s.t_r_l_m[1]) + std::abs(s.t_r_l_m[2])));
  EXPECT_GT(s.baseline_sigma_m, 0);
  EXPECT_LT(s.baseline_sigma_m, 0.02 * b);
}

TEST(CameraCalibration, TooFewViewsSaysHowManyAndWhy) {
  tc::IntrinsicsCalibrator cal(sample_config(), sample_board());
  for (int i : {1, 2, 3, 4, 5})
    cal.add(std::to_string(i), cv::imread(sample("left", i), cv::IMREAD_GRAYSCALE));
  const cv::Mat graf = cv::imread(kData + "graf1.png", cv::IMREAD_GRAYSCALE);
  cv::Mat g;
  cv::resize(graf, g, cv::Size(640, 480));
  EXPECT_FALSE(cal.add("graf", g).found);
  try {
    cal.calibrate();
    FAIL() << "calibrated from 5 views";
  } catch (const tc::CalibrationError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("5 usable views of 6"), std::string::npos) << w;
    EXPECT_NE(w.find("need 10"), std::string::npos) << w;
    EXPECT_NE(w.find("1 board not found"), std::string::npos) << w;
  }
  EXPECT_THROW(cal.add("small", cv::Mat(100, 100, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
}

TEST(CalibrationFiles, WrittenFileLoadsBackWithItsStamp) {
  tc::IntrinsicsResult r;
  r.image_size = {640, 480};
  r.k = cv::Matx33d(580.5, 0, 320.25, 0, 579.75, 240.5, 0, 0, 1);
  r.dist = {-0.12, 0.03, 0.001, -0.002, 0};
  r.rms_px = 0.17;
  r.views_used = 20;
  r.board = "test board";
  const std::string dir = ::testing::TempDir() + "/calfiles";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/front_camera.yaml";
  tc::write_camera_yaml(path, r, {"2026-12-24", "somewhere", "test"});
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  cv::FileStorage fs(path, cv::FileStorage::READ);
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), 580.5);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 2), 240.5);
  EXPECT_EQ(d.cols, 5);
  EXPECT_DOUBLE_EQ(d.at<double>(3), -0.002);
  const auto st = tc::read_calibration_stamp(path);
  ASSERT_TRUE(st.date && st.residual);
  EXPECT_EQ(*st.date, "2026-12-24");
  EXPECT_DOUBLE_EQ(*st.residual, 0.17);
  // A folder that does not exist: an error naming the file, nothing written.
  EXPECT_THROW(tc::write_camera_yaml(dir + "/no/such/x.yaml", r, {"2026-12-24", "", ""}),
               std::runtime_error);
  EXPECT_THROW(tc::read_calibration_stamp(dir + "/missing.yaml"), std::runtime_error);
}

TEST(CalibrationCheck, StaleUndatedAndPoorCalibrationsAreEachNamed) {
  EXPECT_EQ(*tc::days_of("1970-01-01"), 0);
  EXPECT_EQ(*tc::days_of("2026-12-24") - *tc::days_of("2026-01-01"), 357);
  EXPECT_EQ(*tc::days_of("2024-03-01") - *tc::days_of("2024-02-28"), 2);  // leap year
  EXPECT_FALSE(tc::days_of("2026-13-01"));
  EXPECT_FALSE(tc::days_of("24-12-2026"));
  tc::CalibrationStamp fresh{"front", std::string("2026-12-01"), 0.2, 0.5};
  tc::CalibrationStamp stale{"stereo", std::string("2026-01-02"), 0.2, 0.5};
  tc::CalibrationStamp undated{"drawing", std::nullopt, std::nullopt, 0.5};
  tc::CalibrationStamp poor{"poor", std::string("2026-12-20"), 0.9, 0.5};
  EXPECT_TRUE(tc::calibration_warnings({fresh}, "2026-12-24", 180).empty());
  const auto w = tc::calibration_warnings({fresh, stale, undated, poor}, "2026-12-24", 180);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NE(w[0].find("stereo: calibrated 2026-01-02, 356 days ago (max 180)"), std::string::npos)
      << w[0];
  EXPECT_NE(w[1].find("drawing: no calibration_date"), std::string::npos) << w[1];
  EXPECT_NE(w[2].find("poor: reprojection residual 0.900 px over its bound 0.500"),
            std::string::npos)
      << w[2];
}

TEST(CalibrationCheck, TheShippedFilesAreTheDrawingsAndSaySo) {
  const auto w = tc::check_vehicle_calibrations(triton::test::source_dir(), "2026-12-24");
  ASSERT_EQ(w.size(), 2u);
  EXPECT_NE(w[0].find("front_camera.yaml: no calibration_date"), std::string::npos) << w[0];
  EXPECT_NE(w[1].find("stereo_camera.yaml: no calibration_date"), std::string::npos) << w[1];
}

// A calibrated mount written where the vehicle looks replaces the drawing's camera block, with
// the sigmas it states.
TEST(CalibrationFiles, TheVehicleBelievesAWrittenMount) {
  namespace fs = std::filesystem;
  const std::string root = ::testing::TempDir() + "/mount_root";
  fs::remove_all(root);
  fs::create_directories(root + "/config");
  fs::copy(triton::test::source_dir() + "/config/vehicle", root + "/config/vehicle",
           fs::copy_options::recursive);
  const auto drawn = triton::autonomy::load_config(root);
  tc::MountingResult m;
  m.T_b_c.linear() << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  m.T_b_c.translation() = Eigen::Vector3d(0.71, 0.004, -0.09);
  m.mount = tc::camera_mount_of(m.T_b_c);
  m.views_used = 7;
  m.position_sigma_m = 0.0012;
  m.rotation_sigma_rad = 0.0011;
  tc::write_mount_pbtxt(root + "/config/vehicle/front_camera_mount.pbtxt", m,
                        {"2026-12-24", "test", "test"});
  const auto got = triton::autonomy::load_config(root);
  EXPECT_DOUBLE_EQ(got.nav.camera().x_m(), 0.71);
  EXPECT_DOUBLE_EQ(got.nav.camera().y_m(), 0.004);
  EXPECT_NEAR(got.nav.camera().yaw_rad(), 0, 1e-12);
  EXPECT_DOUBLE_EQ(got.nav.camera_calibration().mount_m(), 0.0012);
  EXPECT_DOUBLE_EQ(got.nav.camera_calibration().mount_rad(), 0.0011);
  EXPECT_NE(drawn.nav.camera_calibration().mount_m(), 0.0012);
  // The start-up check now covers the mount too.
  const auto w = tc::check_vehicle_calibrations(root, "2027-12-24");
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NE(w[2].find("front_camera_mount.pbtxt: calibrated 2026-12-24"), std::string::npos)
      << w[2];
}
