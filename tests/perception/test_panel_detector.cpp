// Panel detector on rendered frames (0.7-5 m, +-30 deg, distortion, turbidity,
// glare) and triton-detect on real photographs (opencv-doc) as a subprocess.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <string>

#include "triton/config.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton_test_paths.hpp"
#include "triton_test_process.hpp"
#include "triton_test_render.hpp"

namespace tp = triton::perception;
using tp::testing::Renderer;
using tp::testing::Water;

namespace {

const std::string kData = "/usr/share/doc/opencv-doc/examples/data/";

triton::config::PanelDetectorConfig shipped_config() {
  return triton::config::load<triton::config::PanelDetectorConfig>(
      triton::test::source_dir() + "/config/vehicle/perception/panel_detector.pbtxt");
}

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

using triton::test::ProcResult;
// What the tool prints on stdout (stderr is not read here).
ProcResult run(const std::string& cmd) {
  return triton::test::run_command(cmd, false);
}

std::vector<double> json_numbers(const std::string& js, const std::string& key) {
  // The array after "key": [...] (nested arrays flattened).
  std::vector<double> v;
  const auto k = js.find("\"" + key + "\"");
  if (k == std::string::npos)
    return v;
  auto a = js.find('[', k);
  int depth = 0;
  size_t e = a;
  for (; e < js.size(); ++e) {
    if (js[e] == '[')
      ++depth;
    if (js[e] == ']' && --depth == 0)
      break;
  }
  const std::string body = js.substr(a, e - a + 1);
  std::regex num(R"([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)");
  for (auto it = std::sregex_iterator(body.begin(), body.end(), num); it != std::sregex_iterator();
       ++it)
    v.push_back(std::stod(it->str()));
  return v;
}

}  // namespace

TEST(PanelDetector, ConfigErrorsNameTheField) {
  auto cfg = shipped_config();
  const cv::Mat tpl = tp::testing::make_panel_texture(1);
  cfg.set_ratio(1.5);
  try {
    tp::PanelDetector d(cfg, tpl);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ratio"), std::string::npos);
  }
  EXPECT_THROW(tp::PanelDetector(shipped_config(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(100))),
               std::invalid_argument);  // no texture
  auto bad_angle = shipped_config();
  bad_angle.set_min_corner_angle_deg(95);
  try {
    tp::PanelDetector d(bad_angle, tpl);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_corner_angle_deg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("95"), std::string::npos) << e.what();
  }
}

// The corner-geometry check with a camera: told the face is twice as tall
// as it is, no rigid view of that rectangle explains the homography of an
// oblique view, and the detection is refused rather than given a wrong pose.
// With the true size the same frames are found.
TEST(PanelDetector, CornerGeometryRefusesAPanelOfTheWrongAspect) {
  const auto cfg = shipped_config();
  const cv::Mat tpl = tp::testing::make_panel_texture(42);
  const tp::CameraModel cam = tp::testing::front_camera();
  auto wrong = cfg;
  wrong.set_panel_height_m(2 * cfg.panel_height_m());
  const tp::PanelDetector det(cfg, tpl, cam), det_wrong(wrong, tpl, cam);
  const Renderer ren(cam);
  for (const double yaw_deg : {-30.0, 30.0}) {
    Eigen::Vector3d p;
    Eigen::Matrix3d rot;
    tp::testing::panel_pose(1.2, yaw_deg * M_PI / 180, 0.05, 0.02, &p, &rot);
    const cv::Mat img = ren.render(tpl, cfg.panel_width_m(), cfg.panel_height_m(), p, rot, Water{},
                                   static_cast<uint64_t>(300 + yaw_deg));
    const tp::PanelDetection good = det.detect(img);
    ASSERT_TRUE(good.found && good.has_pose) << yaw_deg << ": " << good.detail;
    EXPECT_LT((good.p_c_p_m - p).norm(), 0.02) << yaw_deg;
    const tp::PanelDetection bad = det_wrong.detect(img);
    EXPECT_FALSE(bad.found) << yaw_deg << ": " << bad.detail;
    EXPECT_NE(bad.detail.find("no rigid view"), std::string::npos) << bad.detail;
  }
}

// Position error table against range and view angle on rendered frames.
TEST(PanelDetector, PoseErrorVersusRangeOnRenderedFrames) {
  const auto cfg = shipped_config();
  const cv::Mat tpl = tp::testing::make_panel_texture(42);
  const tp::CameraModel cam = tp::testing::front_camera();
  const tp::PanelDetector det(cfg, tpl, cam);
  const Renderer ren(cam);
  const double ranges[] = {0.7, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0};
  const double yaws_deg[] = {-30, 0, 30};
  std::printf("range_m  yaw_deg  found  inliers  pos_err_m  sigma_pos_m  rot_err_deg\n");
  int found_total = 0, n_total = 0;
  for (double r : ranges) {
    for (double yd : yaws_deg) {
      Eigen::Vector3d p;
      Eigen::Matrix3d rot;
      tp::testing::panel_pose(r, yd * M_PI / 180, 0.05 * r, -0.03 * r, &p, &rot);
      const cv::Mat img = ren.render(tpl, cfg.panel_width_m(), cfg.panel_height_m(), p, rot,
                                     Water{}, static_cast<uint64_t>(r * 100 + yd));
      const tp::PanelDetection d = det.detect(img);
      ++n_total;
      if (!d.found || !d.has_pose) {
        std::printf("%7.2f  %7.0f  no     %7d  (%s)\n", r, yd, d.inliers, d.detail.c_str());
        if (r <= 3.0)
          ADD_FAILURE() << "not found at " << r << " m, " << yd << " deg: " << d.detail;
        continue;
      }
      ++found_total;
      const double e = (d.p_c_p_m - p).norm();
      const double sig = std::sqrt(d.covariance.topLeftCorner<3, 3>().trace());
      const double re = angle_between(d.r_c_p, rot) * 180 / M_PI;
      std::printf("%7.2f  %7.0f  yes    %7d  %9.4f  %11.4f  %11.3f\n", r, yd, d.inliers, e, sig,
                  re);
      // Docking needs 10 cm; the pose must be far better at the dock waypoints.
      if (r <= 2.0) {
        EXPECT_LT(e, 0.03) << r << " m " << yd << " deg";
        EXPECT_LT(re, 3.0) << r << " m " << yd << " deg";
      }
      EXPECT_LT(e, 0.1 * r) << r << " m " << yd << " deg";
      // The reported covariance covers the error (3 sigma).
      EXPECT_LT(e, 3 * sig) << r << " m " << yd << " deg";
      // Corners: TL of the template lands where the camera model puts it.
      EXPECT_GT(d.inliers, 15);
    }
  }
  EXPECT_GE(found_total, n_total - 5);  // 5 m with a 1.0 x 0.6 m face is beyond reach
}

// A panel off the image centre is seen along its own ray: the covariance's axes are those
// of the line of sight (range along it, the well-measured rotation about it), not of the
// optical axis. Off-axis, the tilt ambiguity turns the panel about an axis with a
// component along z_C, which a covariance tight about z_C would not allow for.
TEST(PanelDetector, CovarianceAxesFollowTheLineOfSightToAnOffCentrePanel) {
  const auto cfg = shipped_config();
  const cv::Mat tpl = tp::testing::make_panel_texture(42);
  const tp::CameraModel cam = tp::testing::front_camera();
  const tp::PanelDetector det(cfg, tpl, cam);
  const Renderer ren(cam);
  for (const double dx : {0.0, 0.6, -0.6}) {
    Eigen::Vector3d p;
    Eigen::Matrix3d rot;
    tp::testing::panel_pose(2.0, 0.0, dx, 0.05, &p, &rot);
    const cv::Mat img = ren.render(tpl, cfg.panel_width_m(), cfg.panel_height_m(), p, rot, Water{},
                                   static_cast<uint64_t>(7 + dx * 10));
    const tp::PanelDetection d = det.detect(img);
    ASSERT_TRUE(d.found && d.has_pose) << dx << ": " << d.detail;
    const Eigen::Vector3d ray = d.p_c_p_m.normalized();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pos(d.covariance.topLeftCorner<3, 3>());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ang(d.covariance.bottomRightCorner<3, 3>());
    // Eigenvalues ascending: range is the largest position variance, the rotation about
    // the ray the smallest rotation variance.
    const double range_axis_deg =
        std::acos(std::min(1.0, std::abs(pos.eigenvectors().col(2).dot(ray)))) * 180 / M_PI;
    const double roll_axis_deg =
        std::acos(std::min(1.0, std::abs(ang.eigenvectors().col(0).dot(ray)))) * 180 / M_PI;
    const double ray_off_axis_deg = std::acos(ray.z()) * 180 / M_PI;
    std::printf(
        "panel %.1f m across at 2 m: ray %.1f deg off the optical axis, range axis "
        "%.2f deg and roll axis %.2f deg from the ray\n",
        dx, ray_off_axis_deg, range_axis_deg, roll_axis_deg);
    EXPECT_LT(range_axis_deg, 0.5) << dx;
    EXPECT_LT(roll_axis_deg, 0.5) << dx;
    if (dx != 0.0) {
      EXPECT_GT(ray_off_axis_deg, 15.0);  // the case that matters: far off the axis
    }
  }
}

// Detection rate under turbidity and glare (20 frames per condition).
TEST(PanelDetector, DetectionRateUnderTurbidityAndGlare) {
  const auto cfg = shipped_config();
  const cv::Mat tpl = tp::testing::make_panel_texture(42);
  const tp::CameraModel cam = tp::testing::front_camera();
  const tp::PanelDetector det(cfg, tpl, cam);
  const Renderer ren(cam);
  struct Cond {
    const char* name;
    double beta;
    bool glare;
    double min_rate_1p5, min_rate_3;  // required rates at 1.5 m and 3 m
  };
  const Cond conds[] = {{"clear", 0.0, false, 0.95, 0.95},
                        {"turbid 0.15/m", 0.15, false, 0.9, 0.8},
                        {"turbid 0.3/m", 0.3, false, 0.8, 0.1},
                        {"clear + glare", 0.0, true, 0.8, 0.4},
                        {"turbid 0.15/m + glare", 0.15, true, 0.7, 0.3}};
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uyaw(-0.5, 0.5), ulat(-0.15, 0.15);
  std::printf("condition               rate@1.5m  rate@3m\n");
  for (const Cond& c : conds) {
    double rate[2];
    const double rs[2] = {1.5, 3.0};
    for (int k = 0; k < 2; ++k) {
      int found = 0, ok = 0;
      const int n = 20;
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d p;
        Eigen::Matrix3d rot;
        tp::testing::panel_pose(rs[k], uyaw(rng), ulat(rng) * rs[k], ulat(rng) * rs[k], &p, &rot);
        Water w;
        w.turbidity_per_m = c.beta;
        w.glare = c.glare;
        const cv::Mat img = ren.render(tpl, cfg.panel_width_m(), cfg.panel_height_m(), p, rot, w,
                                       1000u + static_cast<uint64_t>(i + 100 * k));
        const auto d = det.detect(img);
        if (d.found) {
          ++found;
          // A detection must be right, not just present.
          // Right = within 10 % of the range or within the reported 3 sigma
          // (an imprecise detection with an honest covariance is usable).
          const double e = d.has_pose ? (d.p_c_p_m - p).norm() : 1e9;
          const double sig = std::sqrt(d.covariance.topLeftCorner<3, 3>().trace());
          if (e < std::max(0.1 * rs[k], 3 * sig)) {
            ++ok;
          } else {
            std::printf("  true %.3f %.3f %.3f est %.3f %.3f %.3f\n", p.x(), p.y(), p.z(),
                        d.p_c_p_m.x(), d.p_c_p_m.y(), d.p_c_p_m.z());
            std::printf("  %s %.1f m: found with %d inliers but %.3f m off (sigma %.3f m)\n",
                        c.name, rs[k], d.inliers, e, sig);
          }
        }
      }
      rate[k] = static_cast<double>(found) / n;
      EXPECT_EQ(ok, found) << c.name << " at " << rs[k] << " m: wrong detections";
    }
    std::printf("%-22s  %9.2f  %7.2f\n", c.name, rate[0], rate[1]);
    EXPECT_GE(rate[0], c.min_rate_1p5) << c.name;
    EXPECT_GE(rate[1], c.min_rate_3) << c.name;
  }
}

TEST(PanelDetector, NoFalseDetectionsWithoutThePanel) {
  const auto cfg = shipped_config();
  const tp::CameraModel cam = tp::testing::front_camera();
  const tp::PanelDetector det(cfg, tp::testing::make_panel_texture(42), cam);
  const Renderer ren(cam);
  const cv::Mat other = tp::testing::make_panel_texture(4242);  // a different poster
  int false_pos = 0;
  for (int i = 0; i < 10; ++i) {
    Eigen::Vector3d p;
    Eigen::Matrix3d rot;
    tp::testing::panel_pose(1.0 + 0.3 * i, 0.1 * (i - 5), 0, 0, &p, &rot);
    const cv::Mat img =
        ren.render(other, 1.0, 0.75, p, rot, Water{}, 5000u + static_cast<uint64_t>(i));
    false_pos += det.detect(img).found ? 1 : 0;
  }
  EXPECT_EQ(false_pos, 0);
}

// triton-detect on a real photograph seen with a large change of viewpoint
// (graf1 -> graf3, ~40 deg; ground-truth homography H1to3p from the dataset).
TEST(TritonDetect, RealPhotographLargeViewpointChangeCornerError) {
  const std::string exe = triton::test::bin_dir() + "/triton-detect";
  const ProcResult r =
      run(exe + " panel --template " + kData + "graf1.png --image " + kData + "graf3.png --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"found\": true"), std::string::npos);
  const auto corners = json_numbers(r.out, "corners_px");
  const auto h = json_numbers(r.out, "homography");
  ASSERT_EQ(corners.size(), 8u) << r.out;
  ASSERT_EQ(h.size(), 9u) << r.out;
  cv::FileStorage fs(kData + "H1to3p.xml", cv::FileStorage::READ);
  cv::Mat gt;
  fs["H13"] >> gt;
  ASSERT_FALSE(gt.empty());
  const cv::Mat t = cv::imread(kData + "graf1.png", cv::IMREAD_GRAYSCALE);
  const double w = t.cols, hh = t.rows;
  const double tc[4][2] = {{0, 0}, {w, 0}, {w, hh}, {0, hh}};
  double sum = 0, mx = 0;
  for (int i = 0; i < 4; ++i) {
    cv::Mat q = gt * (cv::Mat_<double>(3, 1) << tc[i][0], tc[i][1], 1);
    const double u = q.at<double>(0) / q.at<double>(2), v = q.at<double>(1) / q.at<double>(2);
    const double e = std::hypot(corners[2 * static_cast<size_t>(i)] - u,
                                corners[2 * static_cast<size_t>(i) + 1] - v);
    sum += e;
    mx = std::max(mx, e);
  }
  // Also the error over the image area the two views share (interior grid).
  double se = 0;
  int n = 0;
  cv::Matx33d hm(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
  cv::Matx33d g(gt);
  for (double u = 0.2 * w; u <= 0.8 * w; u += 0.1 * w)
    for (double v = 0.2 * hh; v <= 0.8 * hh; v += 0.1 * hh) {
      const cv::Vec3d a = hm * cv::Vec3d(u, v, 1), b = g * cv::Vec3d(u, v, 1);
      se += std::hypot(a[0] / a[2] - b[0] / b[2], a[1] / a[2] - b[1] / b[2]);
      ++n;
    }
  std::printf(
      "graf1 -> graf3 (real photographs, ~40 deg viewpoint change): template-corner error "
      "mean %.2f px, max %.2f px; interior mean %.2f px\n",
      sum / 4, mx, se / n);
  RecordProperty("graf_corner_error_mean_px", std::to_string(sum / 4));
  RecordProperty("graf_corner_error_max_px", std::to_string(mx));
  EXPECT_LE(mx, 3.0);
  EXPECT_LT(se / n, 1.0);
}

// Real photographs (opencv-doc; not used for tuning) seen through a known
// homography: a virtual 600 px camera looks at the picture, 1 m wide, from
// 1.2 to 3 m, turned by 0 to 45 deg about its vertical axis and 10 deg about
// its horizontal one, over another photograph as background, with blur and
// sensor noise. Ground truth is that homography, so the template-corner error
// is exact. Scale (the picture is 100 to 500 px wide) and viewpoint change.
TEST(PanelDetector, RealPhotographsThroughKnownViewsCornerError) {
  const cv::Mat background = cv::imread(kData + "baboon.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(background.empty());
  triton::config::PanelDetectorConfig cfg;  // triton-detect's defaults
  int found = 0, total = 0;
  double worst = 0;
  for (const char* name : {"starry_night.jpg", "board.jpg"}) {
    const cv::Mat t = cv::imread(kData + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(t.empty()) << name;
    const tp::PanelDetector det(cfg, t);
    const double w = t.cols, hh = t.rows;
    for (const double yaw_deg : {0.0, 30.0, 45.0})
      for (const double range : {1.2, 2.0, 3.0}) {
        const double a = yaw_deg * M_PI / 180, b = 10 * M_PI / 180;
        const cv::Matx33d ry(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a));
        const cv::Matx33d rx(1, 0, 0, 0, std::cos(b), -std::sin(b), 0, std::sin(b), std::cos(b));
        const cv::Matx33d r = ry * rx;
        // Template px -> metres on the picture (1 m wide, centred) -> camera -> image px.
        const cv::Matx33d s(1 / w, 0, -0.5, 0, 1 / w, -0.5 * hh / w, 0, 0, 1);
        const cv::Matx33d m(r(0, 0), r(0, 1), 0.05, r(1, 0), r(1, 1), 0.02, r(2, 0), r(2, 1),
                            range);
        const cv::Matx33d k(600, 0, 320, 0, 600, 240, 0, 0, 1);
        const cv::Matx33d truth = k * m * s;
        cv::Mat img;
        cv::resize(background, img, cv::Size(640, 480));
        img = img * 0.5 + 60;
        cv::warpPerspective(t, img, cv::Mat(truth), img.size(), cv::INTER_AREA,
                            cv::BORDER_TRANSPARENT);
        cv::GaussianBlur(img, img, cv::Size(0, 0), 0.7);
        cv::Mat noise(img.size(), CV_16S), img16;
        cv::randn(noise, 0, 3);
        img.convertTo(img16, CV_16S);
        img16 += noise;
        img16.convertTo(img, CV_8U);
        const tp::PanelDetection d = det.detect(img);
        ++total;
        if (!d.found) {
          std::printf("  %s %.0f deg %.1f m: not found (%s)\n", name, yaw_deg, range,
                      d.detail.c_str());
          continue;
        }
        ++found;
        const double tc[4][2] = {{0, 0}, {w, 0}, {w, hh}, {0, hh}};
        double mx = 0;
        for (size_t i = 0; i < 4; ++i) {
          const cv::Vec3d q = truth * cv::Vec3d(tc[i][0], tc[i][1], 1);
          mx = std::max(
              mx, std::hypot(d.corners_px[i].x - q[0] / q[2], d.corners_px[i].y - q[1] / q[2]));
        }
        std::printf("  %s %.0f deg %.1f m: %d inliers, template-corner error max %.2f px\n", name,
                    yaw_deg, range, d.inliers, mx);
        worst = std::max(worst, mx);
      }
  }
  std::printf("known views of real photographs: found %d/%d, worst corner error %.2f px\n", found,
              total, worst);
  EXPECT_GE(found, total - 2);  // the smallest, most oblique views may be out of reach
  EXPECT_LE(worst, 3.0);
}

TEST(TritonDetect, BoxInSceneFoundAndExitCodes) {
  const std::string exe = triton::test::bin_dir() + "/triton-detect";
  const ProcResult r =
      run(exe + " panel --template " + kData + "box.png --image " + kData +
          "box_in_scene.png --camera " + triton::test::source_dir() +
          "/tests/perception/data/photo_camera.yml" + " --panel-size 0.3 0.2 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"pose\": {\"t_m\""), std::string::npos) << r.out;
  const auto corners = json_numbers(r.out, "corners_px");
  ASSERT_EQ(corners.size(), 8u);
  // The box sits in the left-centre of the scene (512x384).
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GT(corners[2 * i], 50);
    EXPECT_LT(corners[2 * i], 320);
    EXPECT_GT(corners[2 * i + 1], 120);
    EXPECT_LT(corners[2 * i + 1], 330);
  }
  // Not found: the box is not in the graffiti picture.
  EXPECT_EQ(run(exe + " panel --template " + kData + "box.png --image " + kData + "graf3.png").rc,
            1);
  // Bad input: missing file, unreadable image, bad calibration, bad arguments.
  EXPECT_EQ(run(exe + " panel --template /nonexistent.png --image " + kData + "graf3.png").rc, 2);
  EXPECT_EQ(
      run(exe + " panel --template " + kData + "H1to3p.xml --image " + kData + "graf3.png").rc, 2);
  const std::string bad_cam = ::testing::TempDir() + "/bad_cam.yml";
  std::ofstream(bad_cam) << "%YAML:1.0\n---\ncamera_matrix: [1, 2]\n";
  EXPECT_EQ(run(exe + " panel --template " + kData + "box.png --image " + kData +
                "box_in_scene.png --camera " + bad_cam)
                .rc,
            2);
  EXPECT_EQ(run(exe + " panel --template " + kData + "box.png").rc, 2);
  EXPECT_EQ(run(exe + " panel --template " + kData + "box.png --image " + kData +
                "box_in_scene.png --panel-size 0.3")
                .rc,
            2);
  EXPECT_EQ(run(exe + " valvee").rc, 2);
}
