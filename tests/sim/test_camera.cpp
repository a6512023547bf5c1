// Cameras: rendered panel corners land where the camera model projects them
// (sub-pixel, with distortion); turbidity lowers contrast with range; sensor
// noise matches its config; the stereo pair shows the valve's red markers and
// the ArUco markers, and the gripper occludes what is under it. The camera
// effects of a sea trial: frame drops, auto-exposure and gain steps, the
// lamps' light cone and vignetting, marine snow, motion blur.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim_test_util.hpp"
#include "triton/geometry.hpp"

namespace ts = triton::sim;
using triton::sim::testing::scenario;

namespace {
// A 1000 x 600 px template: 10 x 6 squares of 80 px inside a white quiet zone.
constexpr int kSq = 80, kW = 1000, kH = 600, kMx = 100, kMy = 60;
constexpr int kCols = 10, kRows = 6;

cv::Mat checker_template() {
  cv::Mat img(kH, kW, CV_8UC3, cv::Scalar(235, 235, 235));
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      if ((r + c) % 2 == 0) {
        img(cv::Rect(kMx + c * kSq, kMy + r * kSq, kSq, kSq)).setTo(cv::Scalar(20, 20, 20));
      }
    }
  }
  return img;
}

triton::config::SimConfig clean(triton::config::SimConfig cfg) {
  cfg.mutable_water()->set_attenuation_per_m(0);
  cfg.mutable_front_camera()->set_noise_sigma_dn(0);
  cfg.mutable_front_camera()->set_blur_sigma_px(0);
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  return cfg;
}

// Put the vehicle so that the front camera is `range` m in front of the face.
void place(ts::Simulator* sim, double range, double lateral, double yaw_off) {
  const ts::Pose T_w_p = sim->T_w_p();
  ts::Pose T_p_b = ts::Pose::Identity();
  T_p_b.linear() = triton::geometry::rot_zyx(0, 0, M_PI + yaw_off);
  T_p_b.translation() = ts::Vec3(range + 0.70, lateral, 0.1);
  const ts::Pose T_w_b = T_w_p * T_p_b;
  sim->body().p_w = T_w_b.translation();
  sim->body().q_w_b = Eigen::Quaterniond(T_w_b.linear());
}

double face_contrast(ts::Simulator* sim) {
  cv::Mat img = sim->render_front(), grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  // Central part of the face: project its centre and take a small window.
  const ts::Pose T_c_w = sim->T_w_front().inverse();
  cv::Point2d c;
  sim->front_renderer().camera().project(T_c_w * sim->T_w_p().translation(), &c);
  cv::Scalar m, sd;
  cv::meanStdDev(grey(cv::Rect(static_cast<int>(c.x) - 15, static_cast<int>(c.y) - 10, 30, 20)), m,
                 sd);
  return sd[0];
}
}  // namespace

TEST(Camera, RenderedPanelCornersLandWhereTheModelProjectsThem) {
  const auto cfg = clean(scenario("tank"));
  auto assets = ts::testing::assets(cfg);
  assets.panel_template = checker_template();
  ts::Simulator sim(cfg, assets, 1);
  for (const auto& pose :
       {std::array<double, 3>{1.6, 0.05, 0.1}, std::array<double, 3>{2.5, -0.2, -0.15}}) {
    place(&sim, pose[0], pose[1], pose[2]);
    cv::Mat img = sim.render_front(), grey;
    cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> found;
    const bool ok = cv::findChessboardCornersSB(grey, cv::Size(kCols - 1, kRows - 1), found,
                                                cv::CALIB_CB_ACCURACY);
    if (!ok) {
      cv::imwrite(::testing::TempDir() + "sim_checker_failed.png", img);
    }
    ASSERT_TRUE(ok) << "image written to " << ::testing::TempDir();
    // Inner corners of the template in P: texture edge at -0.5 px (OpenCV centres).
    const double w = cfg.panel().face_width_m(), h = cfg.panel().face_height_m();
    const ts::Pose T_c_p = sim.T_w_front().inverse() * sim.T_w_p();
    double worst = 0, sum = 0;
    int n = 0;
    for (int r = 1; r < kRows; ++r) {
      for (int c = 1; c < kCols; ++c) {
        // Corner between pixels: at template coordinate kMx + c kSq (edge units) of kW.
        const double a = static_cast<double>(kMx + c * kSq) / kW;
        const double b = static_cast<double>(kMy + r * kSq) / kH;
        // TL = (0, +w/2, -h/2), right = -y_P, down = +z_P (seen from the front).
        const ts::Vec3 p_p(0.001, w / 2 - a * w, -h / 2 + b * h);
        bool behind_funnel = false;  // funnel mouths are drawn over the face
        for (const auto& f : sim.panel().funnels_p()) {
          behind_funnel |= std::hypot(f.y() - p_p.y(), f.z() - p_p.z()) <
                           cfg.docking().capture_radius_m() + 0.06;
        }
        if (behind_funnel) {
          continue;
        }
        ++n;
        cv::Point2d uv;
        ASSERT_TRUE(sim.front_renderer().camera().project(T_c_p * p_p, &uv));
        double best = 1e9;
        for (const auto& f : found) {
          best = std::min(best, std::hypot(f.x - uv.x, f.y - uv.y));
        }
        worst = std::max(worst, best);
        if (std::getenv("SIM_TEST_VERBOSE")) {
          std::printf("corner %d %d err %.3f at (%.1f, %.1f)\n", r, c, best, uv.x, uv.y);
        }
        sum += best;
      }
    }
    EXPECT_LT(worst, 0.5) << "range " << pose[0];
    EXPECT_GT(n, 25);
    EXPECT_LT(sum / n, 0.15) << "range " << pose[0];
  }
}

TEST(Camera, TurbidityLowersContrastWithRange) {
  auto cfg = clean(scenario("tank"));
  auto assets = ts::testing::assets(cfg);
  assets.panel_template = checker_template();
  ts::Simulator clear(cfg, assets, 1);
  cfg.mutable_water()->set_attenuation_per_m(0.5);
  ts::Simulator turbid(cfg, assets, 1);
  std::vector<double> ratio;
  double prev = 1e9;
  for (double r : {1.5, 3.0, 4.5}) {
    place(&clear, r, 0, 0);
    place(&turbid, r, 0, 0);
    const double c0 = face_contrast(&clear), c1 = face_contrast(&turbid);
    ASSERT_GT(c0, 20) << "the checker must be visible at " << r << " m";
    // Attenuation exp(-c r) on the signal, range to the face centre.
    const ts::Vec3 cam = (clear.T_w_front().inverse() * clear.T_w_p()).translation();
    EXPECT_NEAR(c1 / c0, std::exp(-0.5 * cam.norm()), 0.15 * std::exp(-0.5 * cam.norm()));
    EXPECT_LT(c1, prev);
    prev = c1;
  }
}

TEST(Camera, SensorNoiseMatchesConfig) {
  auto cfg = clean(scenario("tank"));
  cfg.mutable_front_camera()->set_noise_sigma_dn(4);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 1);
  place(&sim, 3, 0, 0);
  cv::Mat a = sim.render_front();
  sim.step(0.05);
  place(&sim, 3, 0, 0);
  cv::Mat b = sim.render_front();
  cv::Mat d;
  a.convertTo(d, CV_32F);
  cv::Mat bf;
  b.convertTo(bf, CV_32F);
  d -= bf;
  // Away from saturation both frames differ by noise only: sd = sqrt(2) sigma.
  cv::Scalar m, sd;
  cv::meanStdDev(d.reshape(1), m, sd);
  EXPECT_NEAR(sd[0] / std::sqrt(2.0), 4.0, 0.4);
}

TEST(Camera, StereoShowsValveMarkersArucoAndGripperOccludes) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 2);
  // Seat the vehicle at the nominal docked pose.
  const ts::Pose T_w_b = sim.T_w_p() * sim.panel().T_p_b_dock();
  sim.body().p_w = T_w_b.translation();
  sim.body().q_w_b = Eigen::Quaterniond(T_w_b.linear());
  auto lr = sim.render_stereo();
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  auto ids_in = [&](const cv::Mat& img) {
    std::vector<int> ids;
    std::vector<std::vector<cv::Point2f>> corners;
    cv::aruco::detectMarkers(img, dict, corners, ids);
    return ids;
  };
  auto has = [](const std::vector<int>& v, int id) {
    return std::find(v.begin(), v.end(), id) != v.end();
  };
  const int stab_id = static_cast<int>(cfg.hotstab().marker_id());
  for (const cv::Mat* img : {&lr.first, &lr.second}) {
    EXPECT_TRUE(has(ids_in(*img), stab_id));
    cv::Mat hsv, red;
    cv::cvtColor(*img, hsv, cv::COLOR_BGR2HSV);
    cv::inRange(hsv, cv::Scalar(170, 120, 60), cv::Scalar(180, 255, 255), red);
    cv::Mat red2;
    cv::inRange(hsv, cv::Scalar(0, 120, 60), cv::Scalar(8, 255, 255), red2);
    EXPECT_GT(cv::countNonZero(red | red2), 60) << "red valve markers visible";
  }
  // Drive the arm so the gripper hovers over the shelf marker: it disappears.
  // Find joint angles by a coarse search over the true kinematics (tests may use truth).
  const ts::Vec3 marker_w =
      sim.T_w_p() * ts::Vec3(cfg.hotstab().marker_p_m().x(), cfg.hotstab().marker_p_m().y(),
                             cfg.panel().shelf_z_m());
  const ts::Vec3 cam_w = (T_w_b * ts::to_pose(cfg.stereo_camera().pose_b())).translation();
  const ts::Vec3 target_w = cam_w + 0.6 * (marker_w - cam_w);  // on the line of sight
  const auto& g = sim.arm().true_geometry();
  ts::JointVec best{}, q = sim.arm().q();
  double best_d = 1e9;
  for (double q0 = -0.8; q0 <= 0.8; q0 += 0.02) {
    for (double q1 = -1.2; q1 <= 0.6; q1 += 0.02) {
      for (double q2 = -2.6; q2 <= 0; q2 += 0.04) {
        const ts::JointVec c{q0, q1, q2, 0};
        const double d = ((T_w_b * g.T_b_a * g.fk(c)).translation() - target_w).norm();
        if (d < best_d) {
          best_d = d;
          best = c;
        }
      }
    }
  }
  ASSERT_LT(best_d, 0.05);
  triton::hw::ArmJointVelocityCommand cmd;
  for (int step = 0; step < 400; ++step) {
    cmd.clear_qdot_radps();
    q = sim.arm().q();
    for (int j = 0; j < 3; ++j) {
      cmd.add_qdot_radps(std::clamp(
          2.0 * (best[static_cast<std::size_t>(j)] - q[static_cast<std::size_t>(j)]), -0.5, 0.5));
    }
    cmd.add_qdot_radps(0);
    sim.set_arm_velocity(cmd);
    sim.body().p_w = T_w_b.translation();
    sim.body().q_w_b = Eigen::Quaterniond(T_w_b.linear());
    sim.step(0.05);
  }
  sim.body().p_w = T_w_b.translation();
  sim.body().q_w_b = Eigen::Quaterniond(T_w_b.linear());
  lr = sim.render_stereo();
  EXPECT_FALSE(has(ids_in(lr.first), stab_id)) << "marker hidden by the gripper";
}

TEST(Camera, SeaSunGlareFlickersAndFadesWithDepth) {
  auto cfg = scenario("sea");
  cfg.mutable_front_camera()->set_noise_sigma_dn(0);
  cfg.mutable_front_camera()->set_enabled(false);  // rendered on demand below
  cfg.mutable_stereo_camera()->set_enabled(false);
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 4);
  auto mean_at = [&](double depth_m, double t_s) {
    sim.body().p_w = ts::Vec3(-20, 10, depth_m);
    const double dt = t_s - sim.time_s();
    if (dt > 0) {
      sim.step(dt);
    }
    sim.body().p_w = ts::Vec3(-20, 10, depth_m);
    sim.body().v_b.setZero();
    return cv::mean(sim.render_front())[1];
  };
  // Flicker: 0.6 + 0.4 sin(2 pi f t) at f = 0.7 Hz; compare peak and trough.
  const double f = cfg.water().glare_frequency_hz();
  const double peak = mean_at(1.0, 1.0 / (4 * f) + 10 / f);
  const double trough = mean_at(1.0, 3.0 / (4 * f) + 10 / f);
  EXPECT_GT(peak - trough, 3.0);
  // Deeper, the caustics fade as exp(-depth / scale).
  const double deep_peak = mean_at(5.5, 1.0 / (4 * f) + 11 / f);
  const double deep_trough = mean_at(5.5, 3.0 / (4 * f) + 11 / f);
  EXPECT_LT(deep_peak - deep_trough, 0.5 * (peak - trough));
}

namespace {
// A uniform grey template: the light on the face is all there is to see.
cv::Mat grey_template(double level) {
  return cv::Mat(kH, kW, CV_8UC3, cv::Scalar::all(level));
}

// Mean grey level of a square window of the front image centred on a point of the panel.
double mean_at(ts::Simulator* sim, const cv::Mat& img, const ts::Vec3& p_p, int half = 6) {
  cv::Point2d uv;
  EXPECT_TRUE(sim->front_renderer().camera().project(
      sim->T_w_front().inverse() * (sim->T_w_p() * p_p), &uv));
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  const cv::Rect r(static_cast<int>(uv.x) - half, static_cast<int>(uv.y) - half, 2 * half + 1,
                   2 * half + 1);
  return cv::mean(grey(r & cv::Rect(0, 0, grey.cols, grey.rows)))[0];
}

// One lamp on the camera's axis, 10 cm above it, in B (the front camera looks along x_B).
void add_front_lamp(triton::config::SimConfig* cfg, double half_angle_rad, double intensity) {
  auto* l = cfg->mutable_front_camera()->add_lamp();
  const auto& cam = cfg->front_camera().pose_b();
  l->mutable_position_b_m()->set_x(cam.x());
  l->mutable_position_b_m()->set_y(cam.y());
  l->mutable_position_b_m()->set_z(cam.z() - 0.1);
  l->mutable_direction_b()->set_x(1);
  l->set_half_angle_rad(half_angle_rad);
  l->set_intensity_1m(intensity);
}

// The lamp model the renderer uses, for the expected values: ambient + I b(angle) / r^2
// (no water in the clean config).
double lamp_factor(const ts::Vec3& p_w, const ts::Pose& T_w_b, const ts::Vec3& lamp_b, double half,
                   double intensity, double ambient) {
  const ts::Vec3 d = T_w_b.inverse() * p_w - lamp_b;
  const double ang = std::acos(d.normalized().x());
  return ambient + intensity * std::exp(-std::log(2.0) * std::pow(ang / half, 2)) / d.squaredNorm();
}

// Edge width, px: (sum |g|)^2 / sum g^2 of the horizontal gradient along a row window (a
// box of length L gives L).
double edge_width(const cv::Mat& img, const cv::Point2d& at, int half) {
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  double w = 0;
  for (int dv = -3; dv <= 3; ++dv) {
    const int v = static_cast<int>(at.y) + dv;
    double s1 = 0, s2 = 0;
    for (int u = static_cast<int>(at.x) - half; u < static_cast<int>(at.x) + half; ++u) {
      const double g = grey.at<uchar>(v, u + 1) - grey.at<uchar>(v, u);
      s1 += std::abs(g);
      s2 += g * g;
    }
    w += s2 > 0 ? s1 * s1 / s2 : 0;
  }
  return w / 7;
}
}  // namespace

TEST(CameraEffects, EffectsOffDrawNothing) {
  // Defaults: no drops, gain 1, no blur; the image is what the renderer gave before the effects.
  const auto cfg = scenario("tank");
  const auto& c = cfg.front_camera();
  EXPECT_EQ(c.drop_probability(), 0);
  EXPECT_FALSE(c.auto_exposure());
  EXPECT_EQ(c.gain_step_rate_hz(), 0);
  EXPECT_EQ(c.gain_flicker_sigma(), 0);
  EXPECT_EQ(c.lamp_size(), 0);
  EXPECT_EQ(c.vignetting(), 0);
  EXPECT_EQ(c.exposure_time_s(), 0);
  EXPECT_EQ(cfg.water().snow_density_per_m3(), 0);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 1);
  sim.body().w_b = ts::Vec3(0, 0, 1.0);
  (void)sim.render_front();
  EXPECT_EQ(sim.front_renderer().gain(), 1.0);
  EXPECT_EQ(sim.front_renderer().motion_blur_px(), 0.0);
  for (int i = 0; i < 100; ++i) {
    EXPECT_FALSE(sim.front_renderer().drop_frame());
  }
}

TEST(CameraEffects, FramesAreDroppedAtTheConfiguredRateAndInBursts) {
  ts::CameraModel cam;
  ts::RenderStyle st;
  st.drop_probability = 0.2;
  // Independent drops: the lost fraction is binomial (4 sigma bounds).
  ts::Renderer a(cam, st, 11);
  const int n = 20000;
  int lost = 0;
  for (int i = 0; i < n; ++i) {
    lost += a.drop_frame() ? 1 : 0;
  }
  const double sig = std::sqrt(0.2 * 0.8 / n);
  EXPECT_NEAR(static_cast<double>(lost) / n, 0.2, 4 * sig);
  // Bursts of mean length 4: a lost frame is followed by another with q + (1 - q) p,
  // q = 1 - 1/4; lost fraction p / (p + (1 - p) / 4).
  st.drop_probability = 0.1;
  st.drop_burst_mean_frames = 4;
  ts::Renderer b(cam, st, 12);
  std::vector<int> runs;
  int run = 0;
  lost = 0;
  for (int i = 0; i < n; ++i) {
    if (b.drop_frame()) {
      ++run;
      ++lost;
    } else if (run > 0) {
      runs.push_back(run);
      run = 0;
    }
  }
  const double cont = 0.75 + 0.25 * 0.1;
  const double mean_run = std::accumulate(runs.begin(), runs.end(), 0.0) / runs.size();
  EXPECT_NEAR(mean_run, 1 / (1 - cont), 0.1 / (1 - cont));
  EXPECT_NEAR(static_cast<double>(lost) / n, 0.1 / (0.1 + 0.9 / 4), 0.03);
  // In the simulator: fewer front images, and header.seq leaves gaps where frames were lost.
  auto cfg = scenario("tank");
  cfg.mutable_front_camera()->set_drop_probability(0.3);
  cfg.mutable_stereo_camera()->set_enabled(false);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 3);
  std::vector<uint64_t> seqs;
  for (int i = 0; i < 100; ++i) {
    for (const auto& im : sim.step(0.1).images) {
      seqs.push_back(im.header().seq());
    }
  }
  ASSERT_FALSE(seqs.empty());
  const double total = static_cast<double>(seqs.back() + 1);
  EXPECT_GT(total, 95);
  EXPECT_NEAR(seqs.size() / total, 0.7, 4 * std::sqrt(0.21 / total));
  for (std::size_t i = 1; i < seqs.size(); ++i) {
    EXPECT_GT(seqs[i], seqs[i - 1]);
  }
}

TEST(CameraEffects, AutoExposureFollowsTheSceneWithALagAndGainStepsMoveTheMean) {
  auto cfg = clean(scenario("tank"));
  cfg.mutable_front_camera()->set_enabled(false);
  cfg.mutable_stereo_camera()->set_enabled(false);
  cfg.mutable_front_camera()->set_auto_exposure(true);
  cfg.mutable_front_camera()->set_ae_target_dn(90);
  cfg.mutable_front_camera()->set_ae_time_constant_s(1.0);
  ts::Simulator sim(cfg, ts::testing::assets(cfg), 1);
  auto plain_ae = cfg;
  plain_ae.mutable_front_camera()->set_auto_exposure(false);
  ts::Simulator plain(plain_ae, ts::testing::assets(plain_ae), 1);
  auto grey_mean = [](const cv::Mat& img) {
    const cv::Scalar m = cv::mean(img);
    return (m[0] + m[1] + m[2]) / 3;
  };
  // Two views (the face at 1.2 m; turned away to the tank) and their plain brightness.
  auto view = [](ts::Simulator* s, int k) { place(s, 1.2, 0, k == 0 ? 0.0 : M_PI); };
  view(&plain, 0);
  const double m_a = grey_mean(plain.render_front());
  view(&plain, 1);
  const double m_b = grey_mean(plain.render_front());
  ASSERT_GT(std::abs(m_b / m_a - 1), 0.15) << "the two views must differ in brightness";
  const double g_a = 90 / m_a, g_b = 90 / m_b;  // settled gains
  // Settled on the first frame at the target.
  view(&sim, 0);
  EXPECT_NEAR(grey_mean(sim.render_front()), 90, 3);
  EXPECT_NEAR(sim.front_renderer().gain(), g_a, 0.01 * g_a);
  // Turn: at first the gain has hardly moved (first-order lag, tau 1 s, frames 0.1 s apart);
  // after one time constant the gap is exp(-1) of what it was; after 5 it is closed.
  sim.step(0.1);
  view(&sim, 1);
  const double first = grey_mean(sim.render_front());
  const double g1 = g_b + (g_a - g_b) * std::exp(-0.1);
  EXPECT_NEAR(sim.front_renderer().gain(), g1, 0.01 * g_b);
  EXPECT_NEAR(first, m_b * g1, 0.03 * m_b * g1);
  for (int i = 0; i < 9; ++i) {
    sim.step(0.1);
    view(&sim, 1);
    (void)sim.render_front();
  }
  EXPECT_NEAR(sim.front_renderer().gain(), g_b + (g_a - g_b) * std::exp(-1.0), 0.01 * g_b);
  for (int i = 0; i < 40; ++i) {
    sim.step(0.1);
    view(&sim, 1);
    (void)sim.render_front();
  }
  EXPECT_NEAR(grey_mean(sim.render_front()), 90, 3);

  // Gain steps (no auto-exposure): the mean follows the gain; log-gain levels have sigma.
  auto cfg2 = clean(scenario("tank"));
  cfg2.mutable_front_camera()->set_enabled(false);
  cfg2.mutable_stereo_camera()->set_enabled(false);
  cfg2.mutable_front_camera()->set_gain_step_rate_hz(100);  // a new level every frame
  cfg2.mutable_front_camera()->set_gain_step_sigma(0.2);
  cfg2.mutable_water()->mutable_backscatter_bgr()->set_x(40);
  cfg2.mutable_water()->mutable_backscatter_bgr()->set_y(40);
  cfg2.mutable_water()->mutable_backscatter_bgr()->set_z(40);
  auto assets = ts::testing::assets(cfg2);
  assets.panel_template = grey_template(70);
  ts::Simulator s2(cfg2, assets, 2);
  auto plain_cfg = cfg2;
  plain_cfg.mutable_front_camera()->set_gain_step_rate_hz(0);
  ts::Simulator s0(plain_cfg, assets, 2);
  place(&s0, 2, 0, 0);
  const double base = grey_mean(s0.render_front());
  std::vector<double> logs;
  for (int i = 0; i < 200; ++i) {
    s2.step(0.1);
    place(&s2, 2, 0, 0);
    const double m = grey_mean(s2.render_front());
    const double g = s2.front_renderer().gain();
    if (g < 1.6) {  // below saturation the mean is the gain times the plain mean
      EXPECT_NEAR(m / base, g, 0.03 * g);
    }
    logs.push_back(std::log(m / base));
  }
  const double mean = std::accumulate(logs.begin(), logs.end(), 0.0) / logs.size();
  double var = 0;
  for (double l : logs) {
    var += (l - mean) * (l - mean);
  }
  EXPECT_NEAR(std::sqrt(var / logs.size()), 0.2, 0.05);
}

TEST(CameraEffects, LampConeBrightensTheAxisAndFallsWithRange) {
  auto cfg = clean(scenario("tank"));
  cfg.mutable_front_camera()->set_lamp_ambient(0.3);
  const double half = 0.35, inten = 0.6;
  add_front_lamp(&cfg, half, inten);
  auto assets = ts::testing::assets(cfg);
  assets.panel_template = grey_template(120);
  ts::Simulator sim(cfg, assets, 1);
  auto plain_cfg = clean(scenario("tank"));
  ts::Simulator plain(plain_cfg, assets, 1);
  const ts::Vec3 lamp_b(cfg.front_camera().lamp(0).position_b_m().x(),
                        cfg.front_camera().lamp(0).position_b_m().y(),
                        cfg.front_camera().lamp(0).position_b_m().z());
  // On the face at 0.8 m: its centre (on the lamp's axis) and 0.4 m to the side (~27 deg off).
  const ts::Vec3 centre(0.001, 0, 0.1), side(0.001, 0.4, 0.1);
  place(&sim, 0.8, 0, 0);
  place(&plain, 0.8, 0, 0);
  cv::Mat img = sim.render_front(), ref = plain.render_front();
  const ts::Pose T_w_b = ts::Pose(sim.body().pose());
  for (const auto& p : {centre, side}) {
    const double want = lamp_factor(sim.T_w_p() * p, T_w_b, lamp_b, half, inten, 0.3);
    EXPECT_NEAR(mean_at(&sim, img, p) / mean_at(&plain, ref, p), want, 0.08 * want);
  }
  EXPECT_GT(mean_at(&sim, img, centre), 1.5 * mean_at(&sim, img, side));
  EXPECT_NEAR(mean_at(&plain, ref, centre), mean_at(&plain, ref, side), 3.0);
  // Far is darker than near: the face centre at 1.0 and 2.0 m.
  double prev = 1e9;
  for (double r : {1.0, 2.0}) {
    place(&sim, r, 0, 0);
    place(&plain, r, 0, 0);
    img = sim.render_front();
    ref = plain.render_front();
    const double ratio = mean_at(&sim, img, centre) / mean_at(&plain, ref, centre);
    const double want =
        lamp_factor(sim.T_w_p() * centre, ts::Pose(sim.body().pose()), lamp_b, half, inten, 0.3);
    EXPECT_NEAR(ratio, want, 0.08 * want) << r << " m";
    EXPECT_LT(ratio, prev);
    prev = ratio;
  }
  cv::imwrite(::testing::TempDir() + "sim_lamp_cone.png", img);
}

TEST(CameraEffects, VignettingDarkensTheCornersAsCos4) {
  auto cfg = clean(scenario("tank"));
  cfg.mutable_front_camera()->set_vignetting(1.0);
  auto assets = ts::testing::assets(cfg);
  assets.panel_template = grey_template(200);
  ts::Simulator sim(cfg, assets, 1);
  place(&sim, 0.4, 0, 0);  // the face fills the view
  const cv::Mat img = sim.render_front();
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  const double centre = cv::mean(grey(cv::Rect(310, 230, 20, 20)))[0];
  const auto& cam = sim.front_renderer().camera();
  for (const cv::Point& c : {cv::Point(8, 8), cv::Point(631, 8), cv::Point(8, 471)}) {
    std::vector<cv::Point2f> px{cv::Point2f(static_cast<float>(c.x), static_cast<float>(c.y))}, xy;
    cv::undistortPoints(px, xy, cv::Mat(cam.K), cv::Mat(cam.D));
    const double c2 = 1 / (1 + xy[0].x * xy[0].x + xy[0].y * xy[0].y);
    const double corner = cv::mean(grey(cv::Rect(c.x - 3, c.y - 3, 7, 7)))[0];
    EXPECT_NEAR(corner / centre, c2 * c2, 0.04) << c;
    EXPECT_LT(corner, 0.7 * centre);
  }
}

TEST(CameraEffects, MarineSnowAddsBrightDotsThatGrowWithDensityAndDrift) {
  auto count_dots = [](double density, cv::Mat* first, cv::Mat* second) {
    auto cfg = clean(scenario("tank"));
    cfg.mutable_water()->set_snow_density_per_m3(density);
    cfg.mutable_water()->set_attenuation_per_m(0.2);
    cfg.mutable_front_camera()->set_lamp_ambient(0.5);
    add_front_lamp(&cfg, 0.5, 1.0);
    cfg.mutable_current()->mutable_mean_w_mps()->set_y(0.3);  // the water drifts sideways
    auto assets = ts::testing::assets(cfg);
    assets.panel_template = grey_template(60);
    ts::Simulator sim(cfg, assets, 5);
    auto plain = cfg;
    plain.mutable_water()->set_snow_density_per_m3(0);
    ts::Simulator ref(plain, assets, 5);
    place(&sim, 2.5, 0, 0);
    place(&ref, 2.5, 0, 0);
    cv::Mat a = sim.render_front(), b = ref.render_front(), d, mask;
    cv::subtract(a, b, d);
    cv::cvtColor(d, d, cv::COLOR_BGR2GRAY);
    cv::threshold(d, mask, 15, 255, cv::THRESH_BINARY);
    cv::Mat labels;
    const int n = cv::connectedComponents(mask, labels) - 1;
    if (first != nullptr) {
      *first = a.clone();
      sim.set_cameras_enabled(false);
      sim.step(0.2);
      place(&sim, 2.5, 0, 0);
      *second = sim.render_front();
    }
    return n;
  };
  EXPECT_EQ(count_dots(0, nullptr, nullptr), 0);
  const int few = count_dots(5, nullptr, nullptr);
  cv::Mat a, b;
  const int many = count_dots(20, &a, &b);
  EXPECT_GT(few, 5);
  EXPECT_GT(many, 2.5 * few);
  EXPECT_LT(many, 6.0 * few);
  // They move with the water between frames (the vehicle is held still): the dots differ.
  cv::Mat d;
  cv::absdiff(a, b, d);
  cv::cvtColor(d, d, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(d > 15), 20);
  cv::imwrite(::testing::TempDir() + "sim_marine_snow.png", a);
}

TEST(CameraEffects, StereoPairSeesTheSameSnowWithDisparity) {
  auto cfg = scenario("tank");
  cfg.mutable_vehicle()->set_w_minus_b_n(0);
  cfg.mutable_stereo_camera()->set_noise_sigma_dn(0);
  cfg.mutable_water()->set_snow_density_per_m3(8);
  auto plain = cfg;
  plain.mutable_water()->set_snow_density_per_m3(0);
  const auto assets = ts::testing::assets(cfg);
  ts::Simulator sim(cfg, assets, 6), ref(plain, assets, 6);
  for (ts::Simulator* s : {&sim, &ref}) {
    const ts::Pose T_w_b = s->T_w_p() * s->panel().T_p_b_dock();
    s->body().p_w = T_w_b.translation();
    s->body().q_w_b = Eigen::Quaterniond(T_w_b.linear());
  }
  const auto with = sim.render_stereo(), without = ref.render_stereo();
  auto dots = [](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d, mask, labels, stats, centroids;
    cv::subtract(a, b, d);
    cv::cvtColor(d, d, cv::COLOR_BGR2GRAY);
    cv::threshold(d, mask, 15, 255, cv::THRESH_BINARY);
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids);
    std::vector<cv::Point2d> c;
    for (int i = 1; i < n; ++i) {
      c.emplace_back(centroids.at<double>(i, 0), centroids.at<double>(i, 1));
    }
    return c;
  };
  const auto l = dots(with.first, without.first), r = dots(with.second, without.second);
  ASSERT_GT(l.size(), 10u);
  // Rectified pair: a particle is on the same row in both, shifted left in the right image.
  int matched = 0;
  for (const auto& p : l) {
    for (const auto& q : r) {
      if (std::abs(p.y - q.y) <= 1.5 && p.x - q.x >= -1.0) {
        ++matched;
        break;
      }
    }
  }
  EXPECT_GT(matched, 0.8 * static_cast<double>(l.size()));
}

TEST(CameraEffects, MotionBlurWidensAnEdgeInProportionToTheYawRate) {
  auto cfg = clean(scenario("tank"));
  const double t_exp = 0.02;
  cfg.mutable_front_camera()->set_exposure_time_s(t_exp);
  auto assets = ts::testing::assets(cfg);
  assets.panel_template = checker_template();
  ts::Simulator sim(cfg, assets, 1);
  place(&sim, 1.5, 0, 0);
  // A vertical edge of the checker: between columns 4 and 5, half a square under row 2.
  const double w = cfg.panel().face_width_m(), h = cfg.panel().face_height_m();
  const ts::Vec3 edge_p(0.001, w / 2 - static_cast<double>(kMx + 5 * kSq) / kW * w,
                        -h / 2 + (kMy + 2.5 * kSq) / kH * h);
  cv::Point2d at;
  ASSERT_TRUE(sim.front_renderer().camera().project(
      sim.T_w_front().inverse() * (sim.T_w_p() * edge_p), &at));
  const double fx = sim.front_renderer().camera().K(0, 0);
  // The camera is l = 0.70 m ahead of B's origin, so yawing also swings it sideways at
  // w l: f w t (1 + l / Z) with Z the depth of the face.
  const double l = cfg.front_camera().pose_b().x();
  const double depth = (sim.T_w_front().inverse() * sim.T_w_p()).translation().z();
  std::vector<double> widths, want;
  for (double yaw_rate : {0.0, 0.3, 0.6}) {
    sim.body().w_b = ts::Vec3(0, 0, yaw_rate);
    sim.body().v_b.setZero();
    const cv::Mat img = sim.render_front();
    const double px = fx * yaw_rate * t_exp * (1 + l / depth);
    want.push_back(px);
    EXPECT_NEAR(sim.front_renderer().motion_blur_px(), px > 0.5 ? px : 0, 0.03 * px);
    widths.push_back(edge_width(img, at, 13));
    if (yaw_rate > 0.5) {
      cv::imwrite(::testing::TempDir() + "sim_motion_blur.png", img);
    }
  }
  // Still: a sharp edge (antialiased, ~1-2 px); moving: a box of the blur length widens it.
  EXPECT_LT(widths[0], 2.5);
  EXPECT_NEAR(widths[1], want[1], 0.2 * want[1]);
  EXPECT_NEAR(widths[2], want[2], 0.15 * want[2]);
  EXPECT_NEAR((widths[2] - widths[0]) / (widths[1] - widths[0]), 2.0, 0.4);
  // Sway at 0.5 m/s: f v t / Z.
  sim.body().w_b.setZero();
  sim.body().v_b = ts::Vec3(0, 0.5, 0);
  (void)sim.render_front();
  EXPECT_NEAR(sim.front_renderer().motion_blur_px(), fx * 0.5 * t_exp / depth,
              0.05 * fx * 0.5 * t_exp / depth);
}

TEST(CameraEffects, AllEffectsOnAreDeterministicForASeed) {
  auto on = scenario("sea");
  auto* c = on.mutable_front_camera();
  c->set_drop_probability(0.05);
  c->set_drop_burst_mean_frames(2);
  c->set_auto_exposure(true);
  c->set_gain_step_rate_hz(0.5);
  c->set_gain_flicker_sigma(0.03);
  c->set_vignetting(0.8);
  c->set_exposure_time_s(0.01);
  add_front_lamp(&on, 0.5, 1.0);
  on.mutable_water()->set_snow_density_per_m3(30);
  auto run = [&](uint64_t seed) {
    ts::Simulator sim(on, ts::testing::assets(on), seed);
    triton::hw::ThrusterSetpoints sp;
    for (double s : {0.3, 0.2, 0.5, 0.5, 0.1}) {
      sp.add_setpoint(s);
    }
    sim.set_thrusters(sp);
    uint64_t hsh = 1469598103934665603ULL;
    for (int i = 0; i < 20; ++i) {
      for (const auto& im : sim.step(0.1).images) {
        for (unsigned char ch : im.data()) {
          hsh = (hsh ^ ch) * 1099511628211ULL;
        }
        hsh = (hsh ^ im.header().seq()) * 1099511628211ULL;
      }
    }
    return hsh;
  };
  EXPECT_EQ(run(3), run(3));
  EXPECT_NE(run(3), run(4));
}

TEST(CameraEffects, OutOfRangeValuesAreRejectedNamingTheField) {
  auto expect_named = [](const triton::config::SimConfig& cfg, const std::string& field) {
    try {
      ts::Simulator sim(cfg, ts::testing::assets(cfg), 1);
      ADD_FAILURE() << field << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  auto cfg = scenario("tank");
  cfg.mutable_front_camera()->set_drop_probability(1.5);
  expect_named(cfg, "front_camera.drop_probability");
  cfg = scenario("tank");
  cfg.mutable_water()->set_snow_density_per_m3(-1);
  expect_named(cfg, "water.snow_density_per_m3");
  cfg = scenario("tank");
  cfg.mutable_stereo_camera()->set_exposure_time_s(0.5);
  expect_named(cfg, "stereo_camera.exposure_time_s");
  cfg = scenario("tank");
  add_front_lamp(&cfg, 2.0, 1.0);
  expect_named(cfg, "front_camera.lamp[0].half_angle_rad");
  cfg = scenario("tank");
  add_front_lamp(&cfg, 0.5, 1.0);
  cfg.mutable_front_camera()->mutable_lamp(0)->mutable_direction_b()->set_x(0);
  expect_named(cfg, "front_camera.lamp[0].direction_b");
}
