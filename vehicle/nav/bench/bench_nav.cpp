// bench-nav: EKF predict and update costs, delayed-USBL handling, and the
// panel detector per 640x480 frame next to bare OpenCV ORB detectAndCompute
// on the same frames in the same run (single thread). Plain chrono, median
// of repeated runs. Usage: bench-nav [--bin-dir DIR] (ignored).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

#include "triton/geometry.hpp"
#include "triton/nav/ekf.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton_test_nav_truth.hpp"
#include "triton_test_render.hpp"

namespace tn = triton::nav;
namespace tp = triton::perception;
using Clock = std::chrono::steady_clock;

namespace {

double us_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

tn::Ekf warm_filter(triton::config::NavConfig::DelayMode mode, tn::testing::TruthGen* gen) {
  triton::config::NavConfig c;
  c.set_delay_mode(mode);
  c.set_panel_yaw_prior_rad(3.14159);
  tn::Ekf ekf(c);
  for (int i = 0; i < 20 * 30; ++i) {
    const auto t = gen->step();
    for (const auto& f : t.in.usbl)
      ekf.add_usbl(f, f.received_s());
    for (const auto& a : t.in.ahrs)
      ekf.add_ahrs(a);
    for (const auto& d : t.in.dvl)
      ekf.add_dvl(d);
    for (const auto& d : t.in.depth)
      ekf.add_depth(d);
    for (const auto& v : t.in.vision)
      ekf.add_vision(v);
  }
  return ekf;
}

void feed_untimed(tn::Ekf& ekf, const tn::testing::Tick& t) {
  for (const auto& a : t.in.ahrs)
    ekf.add_ahrs(a);
  for (const auto& d : t.in.dvl)
    ekf.add_dvl(d);
  for (const auto& d : t.in.depth)
    ekf.add_depth(d);
}

}  // namespace

int main(int argc, char** argv) {
  (void)argc;
  (void)argv;  // --bin-dir DIR is accepted and ignored
  cv::setNumThreads(1);
  std::printf("bench-nav (single thread, medians)\n");
  // ---- EKF.
  {
    tn::testing::TruthParams p;
    tn::testing::TruthGen gen(p, 1);
    tn::Ekf ekf = warm_filter(triton::config::NavConfig::DELAY_REFILTER, &gen);
    const int n = 20000;
    std::vector<double> t_pred;
    double t = ekf.time_s();
    for (int rep = 0; rep < 5; ++rep) {
      tn::Ekf e = ekf;
      double tt = t;
      const auto t0 = Clock::now();
      for (int i = 0; i < n; ++i)
        e.predict_to(tt += 0.05);
      t_pred.push_back(us_since(t0) / n);
    }
    // Updates: each call also predicts over a tiny step and stores the history entry.
    auto bench_update = [&](const char* name, const std::function<void(tn::Ekf&, double)>& fn) {
      std::vector<double> v;
      for (int rep = 0; rep < 5; ++rep) {
        tn::Ekf e = ekf;
        double tt = t;
        const int m = 2000;
        const auto t0 = Clock::now();
        for (int i = 0; i < m; ++i)
          fn(e, tt += 1e-4);
        v.push_back(us_since(t0) / m);
      }
      std::printf("  ekf update %-22s %8.2f us  (goal <= 5 us)\n", name, median(v));
    };
    const tn::State x = ekf.state();
    std::printf("  ekf predict                       %8.2f us\n", median(t_pred));
    bench_update("dvl [u v w]", [&](tn::Ekf& e, double s) {
      triton::hw::DvlVelocity d;
      d.mutable_header()->set_stamp_s(s);
      d.set_bottom_lock(true);
      d.mutable_v_b_mps()->set_x(x(tn::kV));
      d.set_sigma_mps(0.01);
      e.add_dvl(d);
    });
    bench_update("depth [z]", [&](tn::Ekf& e, double s) {
      triton::hw::Depth d;
      d.mutable_header()->set_stamp_s(s);
      d.set_depth_m(x(tn::kP + 2));
      d.set_sigma_m(0.02);
      e.add_depth(d);
    });
    bench_update("usbl panel [lx ly lz]", [&](tn::Ekf& e, double s) {
      triton::hw::UsblFix f;
      f.mutable_header()->set_stamp_s(s);
      f.set_received_s(s);
      f.set_role(triton::hw::TRANSPONDER_PANEL);
      f.mutable_p_w_m()->set_x(x(tn::kL));
      f.mutable_p_w_m()->set_y(x(tn::kL + 1));
      f.mutable_p_w_m()->set_z(x(tn::kL + 2));
      f.set_sigma_m(1);
      e.add_usbl(f, s);
    });
    bench_update("vision panel (6)", [&](tn::Ekf& e, double s) {
      tn::VisionPanelMeasurement v;
      v.stamp_s = s;
      const tn::Mat3 nominal = (tn::Mat3() << 0, 0, 1, 1, 0, 0, 0, 1, 0).finished();
      v.r_c_p = nominal.transpose() * triton::geometry::rot_zyx(0, 0, 3.14159);
      v.p_c_p_m = tn::Vec3(0, 0.2, 3.4);
      v.covariance = tn::testing::vision_cov(3.4);
      e.add_vision(v);
    });
    // Delayed vehicle fixes, 5 s old: re-filter replays the last 5 s of events.
    for (auto mode :
         {triton::config::NavConfig::DELAY_REFILTER, triton::config::NavConfig::DELAY_PROJECT}) {
      tn::testing::TruthParams q;
      q.vision = false;
      tn::testing::TruthGen g2(q, 2);
      tn::Ekf e = warm_filter(mode, &g2);
      std::vector<double> v;
      for (int i = 0; i < 400; ++i) {
        const auto tick = g2.step();
        feed_untimed(e, tick);
        triton::hw::UsblFix f;
        f.mutable_header()->set_stamp_s(tick.t_s - 5.0);
        f.set_received_s(tick.t_s);
        f.set_role(triton::hw::TRANSPONDER_VEHICLE);
        f.mutable_p_w_m()->set_x(tick.truth(tn::kP));
        f.mutable_p_w_m()->set_y(tick.truth(tn::kP + 1));
        f.mutable_p_w_m()->set_z(tick.truth(tn::kP + 2));
        f.set_sigma_m(1);
        const auto t0 = Clock::now();
        e.add_usbl(f, tick.t_s);
        v.push_back(us_since(t0));
      }
      std::printf("  delayed usbl fix (5 s old) %-8s %8.2f us\n",
                  mode == triton::config::NavConfig::DELAY_REFILTER ? "refilter" : "project",
                  median(v));
    }
  }
  // ---- Panel detector vs bare ORB on the same 640x480 frames.
  {
    triton::config::PanelDetectorConfig cfg;
    const cv::Mat tpl = tp::testing::make_panel_texture(42);
    const tp::CameraModel cam = tp::testing::front_camera();
    const tp::PanelDetector det(cfg, tpl, cam);
    const tp::testing::Renderer ren(cam);
    std::vector<cv::Mat> frames;
    const double ranges[] = {0.7, 1.0, 1.5, 2.0, 3.0, 4.0};
    for (int i = 0; i < 24; ++i) {
      Eigen::Vector3d p;
      Eigen::Matrix3d r;
      tp::testing::panel_pose(ranges[i % 6], 0.4 * ((i % 3) - 1), 0.1, 0.0, &p, &r);
      tp::testing::Water w;
      w.turbidity_per_m = (i % 4 == 3) ? 0.15 : 0.0;
      frames.push_back(ren.render(tpl, cfg.panel_width_m(), cfg.panel_height_m(), p, r, w,
                                  10u + static_cast<uint64_t>(i)));
    }
    auto orb_same = cv::ORB::create(
        static_cast<int>(cfg.orb_features()), static_cast<float>(cfg.orb_scale_factor()),
        static_cast<int>(cfg.orb_levels()), 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
        static_cast<int>(cfg.orb_fast_threshold()));
    auto orb_default = cv::ORB::create();
    std::vector<double> t_det, t_orb, t_orb_def;
    int found = 0;
    for (int rep = 0; rep < 3; ++rep) {
      for (const cv::Mat& f : frames) {
        std::vector<cv::KeyPoint> k;
        cv::Mat d;
        auto t0 = Clock::now();
        orb_same->detectAndCompute(f, cv::noArray(), k, d);
        t_orb.push_back(us_since(t0) / 1000);
        t0 = Clock::now();
        orb_default->detectAndCompute(f, cv::noArray(), k, d);
        t_orb_def.push_back(us_since(t0) / 1000);
        t0 = Clock::now();
        const auto r = det.detect(f);
        t_det.push_back(us_since(t0) / 1000);
        found += (rep == 0 && r.found) ? 1 : 0;
      }
    }
    const double md = median(t_det), mo = median(t_orb), mod = median(t_orb_def);
    std::printf(
        "  panel detector 640x480            %8.2f ms/frame (goal <= 10 ms), found %d/%zu frames\n",
        md, found, frames.size());
    std::printf(
        "  bare ORB detectAndCompute (%u f)  %8.2f ms/frame  -> detector/ORB ratio %.2f (goal <= "
        "2.5)\n",
        cfg.orb_features(), mo, md / mo);
    std::printf(
        "  bare ORB detectAndCompute (500 f, OpenCV default) %8.2f ms/frame -> ratio %.2f\n", mod,
        md / mod);
  }
  return 0;
}
