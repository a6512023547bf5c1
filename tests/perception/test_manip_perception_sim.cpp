// Valve and marker detectors on the simulator's rendered stereo
// frames, against ground truth; the SVD rigid fit against Eigen::umeyama.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "triton/config.hpp"
#include "triton/perception/handle_detector.hpp"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton_test_manip_sim.hpp"
#include "triton_test_paths.hpp"
#include "triton_test_process.hpp"

namespace tp = triton::perception;
namespace ts = triton::sim;
using namespace triton::perception::testing;

namespace {

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

triton::config::ValveDetectorConfig valve_cfg() {
  return triton::config::load<triton::config::ValveDetectorConfig>(
      triton::test::source_dir() + "/config/vehicle/perception/valve_detector.pbtxt");
}
triton::config::MarkerDetectorConfig marker_cfg() {
  return triton::config::load<triton::config::MarkerDetectorConfig>(
      triton::test::source_dir() + "/config/vehicle/perception/marker_detector.pbtxt");
}
triton::config::HandleDetectorConfig handle_cfg() {
  return triton::config::load<triton::config::HandleDetectorConfig>(
      triton::test::source_dir() + "/config/vehicle/perception/handle_detector.pbtxt");
}
tp::StereoModel stereo() {
  return tp::load_stereo_yaml(triton::test::source_dir() + "/config/vehicle/stereo_camera.yaml");
}
tp::HueSatHistogram shipped_histogram() {
  return tp::load_histogram(triton::test::source_dir() +
                            "/config/vehicle/perception/valve_histogram.yml");
}

}  // namespace

TEST(RigidFit, MatchesEigenUmeyamaAndRecoversAKnownPose) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1), noise(0, 0.001);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng));
    std::vector<Eigen::Vector3d> a, b, b_noisy;
    Eigen::Matrix<double, 3, 4> A, B;
    for (int i = 0; i < 4; ++i) {
      a.emplace_back(0.1 * n(rng), 0.1 * n(rng), 0.1 * n(rng));
      b.push_back(T * a.back());
      b_noisy.push_back(b.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      A.col(i) = a.back();
      B.col(i) = b_noisy.back();
    }
    const tp::RigidFit exact = tp::fit_rigid(a, b);
    ASSERT_TRUE(exact.ok);
    EXPECT_LT((exact.T.matrix() - T.matrix()).norm(), 1e-9);
    EXPECT_LT(exact.rms_m, 1e-9);
    const tp::RigidFit f = tp::fit_rigid(a, b_noisy);
    const Eigen::Matrix4d U = Eigen::umeyama(A, B, false);
    EXPECT_LT((f.T.matrix() - U).norm(), 1e-9) << "trial " << trial;
    EXPECT_GT(f.rms_m, 1e-5);
  }
  // Collinear points: no fit.
  EXPECT_FALSE(
      tp::fit_rigid({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}).ok);
}

TEST(ValveDetector, HistogramTrainedOnSimFramesSavesAndLoads) {
  auto cfg = scenario("tank");
  const auto assets = ts::load_assets(cfg, triton::test::source_dir());
  ts::Simulator sim(cfg, assets, 2);
  place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  const auto h = tp::train_hue_sat_histogram(
      {l, r}, {marker_mask(sim, assets.stereo, false), marker_mask(sim, assets.stereo, true)}, 30,
      32);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("triton_hist_" + std::to_string(::getpid()) + ".yml"))
                               .string();
  tp::save_histogram(h, path);
  const auto back = tp::load_histogram(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.hue_bins, 30);
  EXPECT_EQ(cv::norm(back.hist, h.hist, cv::NORM_INF), 0.0);
  // The trained colour is red: the histogram peak lies at hue < 10 or > 170 (OpenCV 0..180).
  cv::Point peak;
  cv::minMaxLoc(h.hist, nullptr, nullptr, nullptr, &peak);
  const double hue = (peak.y + 0.5) * 180.0 / 30;
  EXPECT_TRUE(hue < 10 || hue > 170) << hue;
  EXPECT_THROW(tp::train_hue_sat_histogram({l}, {cv::Mat::zeros(l.size(), CV_8U)}, 30, 32),
               std::invalid_argument);
  EXPECT_THROW(tp::load_histogram("/nonexistent/h.yml"), std::runtime_error);
}

// Detection over valve angles and seating offsets, tank and sea water.
TEST(ValveDetector, PoseOnSimFramesMatchesTruth) {
  const tp::ValveDetector det(valve_cfg(), shipped_histogram(), stereo());
  const tp::MarkerDetector mdet(marker_cfg(), stereo().left);
  for (const std::string name : {"tank", "sea"}) {
    int n = 0, found = 0, markers = 0;
    double max_e = 0, max_rot = 0, max_me = 0, max_he = 0, max_fb = 0;
    for (double angle : {0.0, 0.7, 1.5708}) {
      auto cfg = scenario(name);
      cfg.mutable_valve()->set_initial_rad(angle);
      ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 11);
      for (int k = 0; k < 3; ++k) {
        place_docked(sim, 0.004 * (k - 1), -0.004 * (k - 1), 0.003 * k, 0.005 * (k - 1));
        sim.step(0.01);
        place_docked(sim, 0.004 * (k - 1), -0.004 * (k - 1), 0.003 * k, 0.005 * (k - 1));
        const auto [l, r] = sim.render_stereo();
        ++n;
        const tp::ValveDetection d = det.detect(l, r);
        const ts::Pose truth = T_c_p(sim) * T_p_v(sim);
        if (!d.found) {
          ADD_FAILURE() << name << " angle " << angle << ": " << d.detail;
          continue;
        }
        ++found;
        max_e = std::max(max_e, (d.T_c_v.translation() - truth.translation()).norm());
        max_rot = std::max(max_rot, angle_between(d.T_c_v.linear(), truth.linear()));
        const auto markers_found = mdet.detect_configured(l);
        const auto c = mdet.connector(markers_found);
        ASSERT_TRUE(c.has_value()) << name;
        ++markers;
        const ts::Pose tm = T_c_p(sim) * T_p_m(sim);
        max_me = std::max(max_me, (c->T_c_m.translation() - tm.translation()).norm());
        max_rot = std::max(max_rot, angle_between(c->T_c_m.linear(), tm.linear()));
        const ts::Pose th = T_c_p(sim) * T_p_h(sim);
        const auto h = mdet.handle(c, d.T_c_v, angle);
        EXPECT_TRUE(h.found && h.from_marker);
        max_he = std::max(max_he, (h.T_c_h.translation() - th.translation()).norm());
        const auto fb = mdet.handle(std::nullopt, d.T_c_v, angle);
        EXPECT_TRUE(fb.found && !fb.from_marker);
        max_fb = std::max(max_fb, (fb.T_c_h.translation() - th.translation()).norm());
      }
    }
    std::printf(
        "%s: valve %d/%d, max error %.2f mm, max rotation %.2f deg; marker %d, max %.2f mm; "
        "handle from marker %.2f mm, from valve %.2f mm\n",
        name.c_str(), found, n, max_e * 1e3, max_rot * 180 / M_PI, markers, max_me * 1e3,
        max_he * 1e3, max_fb * 1e3);
    EXPECT_EQ(found, n);
    EXPECT_LT(max_e, 0.004);
    EXPECT_LT(max_rot, 3.0 * M_PI / 180);
    EXPECT_LT(max_me, 0.004);
    EXPECT_LT(max_he, 0.008);  // marker tilt (~1.5 deg) over the 17 cm lever to the handle
    EXPECT_LT(max_fb, 0.02);
  }
}

// A pair whose believed right principal point is off (a calibration residual of 1.5 px: the
// ranges 1.4 % long or short, 8 mm at the valve) is put right by the valve's own geometry:
// the offset estimated from the marker spacings, the same pixels triangulated again. The
// frames are rendered with the vehicle's calibration; the detector is given a wrong one.
TEST(ValveDetector, DisparityOffsetFromTheValveGeometryRestoresAMiscalibratedPair) {
  const tp::StereoModel truth_pair = stereo();
  for (const double off_px : {1.5, -1.5}) {
    tp::StereoModel believed = truth_pair;
    believed.right.k(0, 2) += off_px;
    const tp::ValveDetector wrong(valve_cfg(), shipped_histogram(), believed);
    auto cfg = scenario("tank");
    ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 11);
    std::vector<double> offsets;
    std::vector<tp::ValveDetection> seen;
    double before = 0;
    for (int k = 0; k < 5; ++k) {
      place_docked(sim, 0.003 * (k - 2), 0.002 * k, 0.002 * k, 0.004 * (k - 2));
      sim.step(0.01);
      place_docked(sim, 0.003 * (k - 2), 0.002 * k, 0.002 * k, 0.004 * (k - 2));
      const auto [l, r] = sim.render_stereo();
      const tp::ValveDetection d = wrong.detect(l, r);
      ASSERT_TRUE(d.found) << d.detail;
      const ts::Pose t = T_c_p(sim) * T_p_v(sim);
      before = std::max(before, (d.T_c_v.translation() - t.translation()).norm());
      offsets.push_back(wrong.disparity_offset_px(d));
      seen.push_back(d);
    }
    std::sort(offsets.begin(), offsets.end());
    const double dd = offsets[offsets.size() / 2];
    const tp::StereoModel fixed = tp::with_disparity_offset(believed, dd);
    const tp::ValveDetector right(valve_cfg(), shipped_histogram(), fixed);
    double after = 0;
    for (std::size_t k = 0; k < seen.size(); ++k) {
      place_docked(sim, 0.003 * (static_cast<double>(k) - 2), 0.002 * static_cast<double>(k),
                   0.002 * static_cast<double>(k), 0.004 * (static_cast<double>(k) - 2));
      const ts::Pose t = T_c_p(sim) * T_p_v(sim);
      const tp::ValveDetection d = right.refit(seen[k]);
      ASSERT_TRUE(d.found) << d.detail;
      after = std::max(after, (d.T_c_v.translation() - t.translation()).norm());
    }
    std::printf(
        "right cx off by %+.1f px: estimated offset %+.2f px; valve error %.1f -> %.1f mm\n",
        off_px, dd, before * 1e3, after * 1e3);
    // What is left is the detector's own bias with the right calibration (~0.25 px of
    // disparity, ~2 mm at the valve: its blob centroids sit ~0.25 % inside the drawn spacings).
    EXPECT_GT(before, 0.008);
    EXPECT_NEAR(fixed.right.k(0, 2), truth_pair.right.k(0, 2), 0.35);
    EXPECT_LT(after, 0.003);
  }
}

// The connector marker's pose from both stereo images (triangulated corners refined on the
// reprojection in both) against the left image's PnP, over seating offsets and tank / sea:
// the handle 17 cm from the marker inherits the pose's tilt.
TEST(MarkerDetector, StereoConnectorPoseBeatsTheSingleImagePose) {
  const tp::StereoModel st = stereo();
  const tp::MarkerDetector mdet(marker_cfg(), st.left);
  for (const std::string name : {"tank", "sea"}) {
    double mono_h = 0, stereo_h = 0, stereo_rot = 0, mono_rot = 0, stereo_t = 0, rms = 0;
    double mono_h2 = 0, stereo_h2 = 0;
    int n = 0;
    auto cfg = scenario(name);
    ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 5);
    for (int k = 0; k < 9; ++k) {
      const double dx = 0.006 * (k % 3 - 1), dy = -0.005 * (k / 3 - 1), dz = 0.002 * (k % 2);
      const double dyaw = 0.01 * ((k * 7) % 3 - 1);
      place_docked(sim, dx, dy, dz, dyaw);
      sim.step(0.01);
      place_docked(sim, dx, dy, dz, dyaw);
      const auto [l, r] = sim.render_stereo();
      const auto cl = mdet.connector(mdet.detect_configured(l));
      const auto cr = mdet.connector(mdet.detect_configured(r));
      ASSERT_TRUE(cl && cr) << name << " pose " << k;
      ++n;
      double px = 0;
      tp::MarkerPose cs = *cl;
      cs.T_c_m = tp::MarkerDetector::stereo_pose(st, *cl, *cr, 0.08, &px);
      rms = std::max(rms, px);
      const ts::Pose tm = T_c_p(sim) * T_p_m(sim);
      const ts::Pose th = T_c_p(sim) * T_p_h(sim);
      const double eh_m =
          (mdet.handle(cl, std::nullopt, 0).T_c_h.translation() - th.translation()).norm();
      const double eh_s =
          (mdet.handle(cs, std::nullopt, 0).T_c_h.translation() - th.translation()).norm();
      mono_h = std::max(mono_h, eh_m);
      stereo_h = std::max(stereo_h, eh_s);
      mono_h2 += eh_m * eh_m;
      stereo_h2 += eh_s * eh_s;
      mono_rot = std::max(mono_rot, angle_between(cl->T_c_m.linear(), tm.linear()));
      stereo_rot = std::max(stereo_rot, angle_between(cs.T_c_m.linear(), tm.linear()));
      stereo_t = std::max(stereo_t, (cs.T_c_m.translation() - tm.translation()).norm());
    }
    std::printf(
        "%s: handle from the marker, max (RMS): left PnP %.2f (%.2f) mm, stereo %.2f (%.2f) mm; "
        "marker tilt max %.2f / %.2f deg; stereo marker centre max %.2f mm; reprojection max "
        "%.2f px\n",
        name.c_str(), mono_h * 1e3, std::sqrt(mono_h2 / n) * 1e3, stereo_h * 1e3,
        std::sqrt(stereo_h2 / n) * 1e3, mono_rot * 180 / M_PI, stereo_rot * 180 / M_PI,
        stereo_t * 1e3, rms);
    EXPECT_LT(stereo_h, 0.003) << name;
    EXPECT_LT(std::sqrt(stereo_h2 / n), 0.5 * std::sqrt(mono_h2 / n)) << name;
    EXPECT_LT(stereo_t, 0.0015) << name;
    EXPECT_LT(rms, 0.5) << name;
  }
}

TEST(ValveDetector, RejectsAWrongModelAndFramesWithoutTheValve) {
  auto cfg = scenario("tank");
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 4);
  place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  auto vc = valve_cfg();
  vc.set_bar_half_length_m(0.12);  // the markers no longer fit the model
  EXPECT_FALSE(tp::ValveDetector(vc, shipped_histogram(), stereo()).detect(l, r).found);
  const tp::ValveDetector det(valve_cfg(), shipped_histogram(), stereo());
  EXPECT_TRUE(det.detect(l, r).found);
  // Away from the panel (3 m back): no markers.
  place_docked(sim, 3.0);
  const auto [l2, r2] = sim.render_stereo();
  const auto d = det.detect(l2, r2);
  EXPECT_FALSE(d.found) << d.detail;
  auto bad = valve_cfg();
  bad.set_min_blob_area_px2(100);
  bad.set_max_blob_area_px2(50);
  EXPECT_THROW(tp::ValveDetector(bad, shipped_histogram(), stereo()), std::invalid_argument);
}

// The stab's body fitted in the image finds the handle the marker and the valve put 5-9 mm
// off (as a panel built off its drawing does): within 1 mm across its axis, left image alone
// and with the right; the depth stays the estimate's. Scored with the truth.
TEST(HandleDetector, FindsTheTrueHandleFromAnEstimateMillimetresOff) {
  const auto cfg = scenario("tank");
  const auto assets = ts::load_assets(cfg, triton::test::source_dir());
  const tp::HandleDetector det(handle_cfg(), stereo());
  for (int k = 0; k < 4; ++k) {
    ts::Simulator sim(cfg, assets, 10 + k);
    place_docked(sim, 0.004 * k - 0.006, 0.003 * k - 0.004, 0, 0.01 * (k - 2));
    const auto [l, r] = sim.render_stereo();
    const ts::Pose truth = T_c_p(sim) * T_p_h(sim);
    Eigen::Isometry3d estimate = truth;
    const Eigen::Vector3d off_h(0.006 - 0.004 * k, 0.005 + 0.001 * k, 0.002);
    estimate.translation() += truth.linear() * off_h;
    for (const bool right : {false, true}) {
      const auto f = det.fit(l, right ? r : cv::Mat(), estimate);
      ASSERT_TRUE(f.found) << f.detail;
      EXPECT_GT(f.iou, 0.8);
      const Eigen::Vector3d e_h =
          truth.linear().transpose() * (f.T_c_h.translation() - truth.translation());
      EXPECT_LT(std::hypot(e_h.x(), e_h.y()), 0.001)
          << "k " << k << (right ? " stereo" : " left") << ": " << e_h.transpose() * 1e3 << " mm";
      EXPECT_NEAR(e_h.z(), off_h.z(), 1e-9);  // depth kept
      EXPECT_GT(f.pixels_left, 200);
      EXPECT_EQ(f.pixels_right > 0, right);
    }
  }
}

// With depth_search_m the right image's disparity also finds the depth: from an estimate
// 1-10 mm off across the axis and 6 mm along it, single pairs land within 1.5 mm in all three
// axes (0.2-0.8 mm measured), where the depth kept would stay 6 mm off. Scored with the
// truth.
TEST(HandleDetector, FindsTheHandlesDepthFromTheDisparity) {
  const auto cfg = scenario("tank");
  const auto assets = ts::load_assets(cfg, triton::test::source_dir());
  auto c = handle_cfg();
  c.set_depth_search_m(0.012);
  const tp::HandleDetector det(c, stereo());
  for (int k = 0; k < 4; ++k) {
    ts::Simulator sim(cfg, assets, 20 + k);
    place_docked(sim, 0.004 * k - 0.006, 0.003 * k - 0.004, 0, 0.01 * (k - 2));
    const auto [l, r] = sim.render_stereo();
    const ts::Pose truth = T_c_p(sim) * T_p_h(sim);
    Eigen::Isometry3d estimate = truth;
    const Eigen::Vector3d off_h(0.005 - 0.004 * k, 0.004 + 0.001 * k, k % 2 ? 0.006 : -0.006);
    estimate.translation() += truth.linear() * off_h;
    const auto f = det.fit(l, r, estimate);
    ASSERT_TRUE(f.found) << f.detail;
    EXPECT_TRUE(f.depth_fitted);
    EXPECT_GT(f.pixels_right, 200);
    const Eigen::Vector3d e_h =
        truth.linear().transpose() * (f.T_c_h.translation() - truth.translation());
    EXPECT_LT(e_h.norm(), 0.0015) << "k " << k << ": " << e_h.transpose() * 1e3 << " mm";
    std::cout << "k " << k << ": from " << off_h.transpose() * 1e3 << " mm off to "
              << e_h.transpose() * 1e3 << " mm (x_H y_H z_H)\n";
    // The left image alone has no disparity: the depth stays the estimate's.
    const auto left = det.fit(l, cv::Mat(), estimate);
    ASSERT_TRUE(left.found) << left.detail;
    EXPECT_FALSE(left.depth_fitted);
    EXPECT_EQ(left.shift_m.z(), 0.0);
  }
}

TEST(HandleDetector, SaysWhyWhenTheBodyIsNotThere) {
  const auto cfg = scenario("tank");
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 3);
  place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  const tp::HandleDetector det(handle_cfg(), stereo());
  const ts::Pose truth = T_c_p(sim) * T_p_h(sim);
  // Looking 12 cm beside the stab: no orange there.
  Eigen::Isometry3d away = truth;
  away.translation() += truth.linear() * Eigen::Vector3d(0, -0.12, 0);
  const auto f = det.fit(l, cv::Mat(), away);
  EXPECT_FALSE(f.found);
  EXPECT_NE(f.detail.find("min_pixels"), std::string::npos) << f.detail;
  // Farther off than the search: at the edge of it, refused.
  Eigen::Isometry3d far = truth;
  far.translation() += truth.linear() * Eigen::Vector3d(0.025, 0, 0);
  const auto g = det.fit(l, cv::Mat(), far);
  EXPECT_FALSE(g.found);
  EXPECT_FALSE(det.fit(cv::Mat(), cv::Mat(), truth).found);
  // A bad config is refused at construction, the error naming the field.
  auto refused = [](const triton::config::HandleDetectorConfig& c, const std::string& field) {
    try {
      tp::HandleDetector d(c, stereo());
      ADD_FAILURE() << "accepted a bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  auto bad = handle_cfg();
  bad.set_hue_min(30);
  bad.set_hue_max(20);
  refused(bad, "hue_min");
  bad = handle_cfg();
  bad.set_fine_step_m(0.01);
  refused(bad, "fine_step_m");
  bad = handle_cfg();
  bad.set_depth_search_m(0.001);  // below one coarse step: nothing to search
  refused(bad, "depth_search_m");
  // Depth searched but the estimate 20 mm off along the ray: at the edge of it, refused.
  bad = handle_cfg();
  bad.set_depth_search_m(0.008);
  Eigen::Isometry3d deep = truth;
  deep.translation() += 0.02 * truth.translation().normalized();
  const auto h = tp::HandleDetector(bad, stereo()).fit(l, r, deep);
  EXPECT_FALSE(h.found);
  EXPECT_NE(h.detail.find("edge of the search"), std::string::npos) << h.detail;
}

// OpenCV 4.6's contour corner refinement (the gripper marker's) asserts on some candidates:
// a 42 x 42 crop of a sea frame (tests/perception/data/aruco_contour_assert.png) where the
// bare call throws from aruco.cpp _interpolate2Dline. That once ended a campaign trial; the
// detector now keeps what its first pass found and reads nothing from the pass that threw.
TEST(MarkerDetector, ContourRefinementThatThrowsDoesNotEndTheProcess) {
  const cv::Mat g =
      cv::imread(triton::test::source_dir() + "/tests/perception/data/aruco_contour_assert.png",
                 cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(g.empty());
  auto p = cv::aruco::DetectorParameters::create();
  p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_CONTOUR;
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners;
  // The OpenCV behaviour guarded against (this fails once an OpenCV without it is installed).
  EXPECT_THROW(cv::aruco::detectMarkers(
                   g, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), corners, ids, p),
               cv::Exception);
  auto cfg = marker_cfg();
  ASSERT_EQ(cfg.gripper_corner_refinement(), "contour");
  const tp::MarkerDetector det(cfg, stereo().left);
  std::vector<tp::MarkerPose> seen{tp::MarkerPose()};
  EXPECT_NO_THROW(seen = det.detect_configured(g));
  // What the first (sub-pixel) pass finds is kept: here one candidate the snow makes look like
  // a marker (id 17, neither the connector's nor the gripper's).
  auto ids_of = [](const std::vector<tp::MarkerPose>& m) {
    std::vector<int> v;
    for (const auto& x : m)
      v.push_back(x.id);
    return v;
  };
  EXPECT_EQ(ids_of(seen), ids_of(det.detect(g)));
  EXPECT_FALSE(det.gripper(seen).has_value());
  cv::Mat bgr;
  cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
  EXPECT_NO_THROW(seen = det.detect_configured(bgr));
  EXPECT_EQ(ids_of(seen), ids_of(det.detect(g)));
}

// The arm held over the connector marker hides it: the handle then comes
// from the valve, flagged less accurate.
TEST(MarkerDetector, OccludedConnectorFallsBackToTheValve) {
  auto cfg = scenario("tank");
  // Arm links between the stereo camera and the marker (beside the valve, to port of B).
  cfg.mutable_arm()->mutable_joint(0)->set_initial_rad(-0.51);
  cfg.mutable_arm()->mutable_joint(1)->set_initial_rad(0.09);
  cfg.mutable_arm()->mutable_joint(2)->set_initial_rad(-1.99);
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 4);
  place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  const tp::MarkerDetector mdet(marker_cfg(), stereo().left);
  const tp::ValveDetector det(valve_cfg(), shipped_histogram(), stereo());
  const auto markers = mdet.detect_configured(l);
  const auto c = mdet.connector(markers);
  const auto v = det.detect(l, r);
  ASSERT_TRUE(v.found) << v.detail;
  EXPECT_FALSE(c.has_value()) << "marker still visible";
  const auto h = mdet.handle(c, v.T_c_v, 0.0);
  EXPECT_TRUE(h.found);
  EXPECT_FALSE(h.from_marker);
  const ts::Pose th = T_c_p(sim) * T_p_h(sim);
  EXPECT_LT((h.T_c_h.translation() - th.translation()).norm(), 0.02);
  EXPECT_FALSE(mdet.handle(std::nullopt, std::nullopt, 0).found);
  auto bad = marker_cfg();
  bad.set_dictionary("DICT_9X9_1");
  EXPECT_THROW(tp::MarkerDetector(bad, stereo().left), std::invalid_argument);
}

namespace {
// The tool's exit status, and what it prints on stdout (stderr is not read here).
int run(const std::string& cmd, std::string* out) {
  const auto r = triton::test::run_command(cmd, false);
  *out = r.out;
  return r.rc;
}
}  // namespace

// triton-detect valve / marker on image files: JSON poses, exit codes 0 / 1 / 2.
TEST(TritonDetect, ValveAndMarkerSubcommands) {
  auto cfg = scenario("tank");
  ts::Simulator sim(cfg, ts::load_assets(cfg, triton::test::source_dir()), 6);
  place_docked(sim);
  const auto [l, r] = sim.render_stereo();
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("triton_detect_" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  cv::imwrite(dir + "/l.png", l);
  cv::imwrite(dir + "/r.png", r);
  place_docked(sim, 3.0);
  const auto [l2, r2] = sim.render_stereo();
  cv::imwrite(dir + "/l2.png", l2);
  cv::imwrite(dir + "/r2.png", r2);
  const std::string tool = triton::test::bin("triton-detect");
  const std::string valve = tool + " valve --stereo " + triton::test::source_dir() +
                            "/config/vehicle/stereo_camera.yaml --config " +
                            triton::test::source_dir() +
                            "/config/vehicle/perception/valve_detector.pbtxt";
  std::string out;
  EXPECT_EQ(run(valve + " --left " + dir + "/l.png --right " + dir + "/r.png --json", &out), 0);
  EXPECT_NE(out.find("\"found\": true"), std::string::npos) << out;
  EXPECT_NE(out.find("\"q_xyzw\": ["), std::string::npos) << out;
  EXPECT_NE(out.find("\"rpy_rad\": ["), std::string::npos) << out;
  EXPECT_EQ(run(valve + " --left " + dir + "/l2.png --right " + dir + "/r2.png --json", &out), 1);
  EXPECT_NE(out.find("\"found\": false"), std::string::npos) << out;
  EXPECT_EQ(run(valve + " --left " + dir + "/missing.png --right " + dir + "/r.png", &out), 2);
  const std::string marker = tool + " marker --camera " + triton::test::source_dir() +
                             "/config/vehicle/stereo_camera.yaml --dictionary DICT_4X4_50 "
                             "--marker-size 0.08 --json --image ";
  EXPECT_EQ(run(marker + dir + "/l.png", &out), 0);
  EXPECT_NE(out.find("\"id\": 7"), std::string::npos) << out;
  EXPECT_NE(out.find("\"t_m\": ["), std::string::npos) << out;
  EXPECT_EQ(run(tool + " marker --camera x.yml --dictionary DICT_NOPE --marker-size 0.08 --image " +
                    dir + "/l.png",
                &out),
            2);
  std::filesystem::remove_all(dir);
}
