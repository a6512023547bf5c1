// bench-sim: simulator figures for the closing note (run by ./triton bench as
// `bench-sim --bin-dir DIR`; --bin-dir is accepted and ignored).
//   physics step cost (us) and real-time factor of physics alone;
//   render cost per front and stereo frame (ms) at 640x480;
//   real-time factor of the whole simulator with cameras at nominal rates.
// Everything on one core (OpenCV threads off); costs are thread CPU time. Each figure is printed
// next to a baseline measured in the same run: the physics step against its real-time budget, a
// render against one plain full-frame cv::warpPerspective.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "triton/sim/assets.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
// CPU time of this thread, s: "one core" even when the machine is shared.
double cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
// Best (lowest) CPU time per call of fn over `reps` repetitions of n calls, s.
template <class F>
double best_of(int reps, int n, F fn) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const double c0 = cpu_s();
    for (int i = 0; i < n; ++i) {
      fn();
    }
    best = std::min(best, (cpu_s() - c0) / n);
  }
  return best;
}
// The camera effects of a sea trial, all on, with the values docs/simulator.md proposes for the
// sea scenario: frame drops, auto-exposure and gain steps, two lamps per camera and vignetting,
// marine snow, motion blur.
void effects_on(triton::config::SimConfig* cfg) {
  for (auto* c : {cfg->mutable_front_camera(), cfg->mutable_stereo_camera()}) {
    c->set_drop_probability(0.01);
    c->set_drop_burst_mean_frames(3);
    c->set_auto_exposure(true);
    c->set_ae_target_dn(110);
    c->set_ae_time_constant_s(0.5);
    c->set_gain_step_rate_hz(0.05);
    c->set_gain_step_sigma(0.15);
    c->set_gain_flicker_sigma(0.03);
    c->set_vignetting(0.7);
    c->set_exposure_time_s(0.01);
    c->set_lamp_ambient(0.5);
  }
  for (double y : {-0.25, 0.25}) {
    auto* f = cfg->mutable_front_camera()->add_lamp();
    f->mutable_position_b_m()->set_x(0.75);
    f->mutable_position_b_m()->set_y(y);
    f->mutable_position_b_m()->set_z(-0.05);
    f->mutable_direction_b()->set_x(1);
    f->set_half_angle_rad(0.5);
    f->set_intensity_1m(1.5);
    auto* d = cfg->mutable_stereo_camera()->add_lamp();
    d->mutable_position_b_m()->set_x(0.6);
    d->mutable_position_b_m()->set_y(y);
    d->mutable_position_b_m()->set_z(0.45);
    d->mutable_direction_b()->set_x(0.3);
    d->mutable_direction_b()->set_z(1);
    d->set_half_angle_rad(0.6);
    d->set_intensity_1m(1.0);
  }
  cfg->mutable_water()->set_snow_density_per_m3(50);
}
}  // namespace

int main(int argc, char** argv) {
  std::string root = TRITON_BENCH_SOURCE_DIR;
  std::string scenario = "tank";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--bin-dir" && i + 1 < argc) {
      ++i;  // accepted, not needed
    } else if (a == "--root" && i + 1 < argc) {
      root = argv[++i];
    } else if (a == "--scenario" && i + 1 < argc) {
      scenario = argv[++i];
    }
  }
  if (const char* env = std::getenv("TRITON_SOURCE_DIR")) {
    root = env;
  }
  cv::setNumThreads(1);
  try {
    auto cfg = triton::sim::load_scenario(root + "/config/scenarios/" + scenario + ".pbtxt");
    const auto assets = triton::sim::load_assets(cfg, root);
    std::printf("bench-sim: scenario %s, one core, physics %.0f Hz\n", scenario.c_str(),
                cfg.physics_rate_hz());

    // 1. Physics alone (no cameras), thrusters on so the vehicle moves.
    {
      triton::sim::Simulator sim(cfg, assets, 1);
      sim.set_cameras_enabled(false);
      triton::hw::ThrusterSetpoints sp;
      for (double s : {0.3, 0.25, 0.1, 0.1, 0.05}) {
        sp.add_setpoint(s);
      }
      sim.set_thrusters(sp);
      const double h = 1.0 / cfg.physics_rate_hz();
      const double cost_s = best_of(3, 60000, [&] { sim.step(h); });
      std::printf("physics step cost:        %8.2f us   (real-time budget %8.0f us, ratio %.4f)\n",
                  cost_s * 1e6, h * 1e6, cost_s / h);
      std::printf("physics real-time factor: %8.0f x    (goal >= 1000 x)\n", h / cost_s);
    }

    // 2. Render cost per frame, baseline: one plain 640x480 warpPerspective; then the same
    // frames with the camera effects on.
    double warp_ms = 0;
    {
      cv::Mat src(480, 640, CV_8UC3, cv::Scalar(90, 120, 150)), dst;
      cv::randu(src, 0, 255);
      const cv::Matx33d H(0.9, 0.05, 10, -0.04, 1.1, 5, 1e-5, 2e-5, 1);
      warp_ms =
          1e3 * best_of(3, 100, [&] { cv::warpPerspective(src, dst, cv::Mat(H), src.size()); });
    }
    std::printf("baseline warpPerspective: %8.2f ms   (640x480 BGR, one call)\n", warp_ms);
    auto cfg_fx = cfg;
    effects_on(&cfg_fx);
    for (const bool fx : {false, true}) {
      triton::sim::Simulator sim(fx ? cfg_fx : cfg, assets, 2);
      const char* tag = fx ? ", effects on" : "";
      // Move 1 mm per frame so every frame is rendered (no reuse of an unchanged view).
      auto nudge = [&] { sim.body().p_w.x() += 0.001; };
      const double front_ms = 1e3 * best_of(3, 60, [&] {
                                nudge();
                                (void)sim.render_front();
                              });
      const double stereo_ms = 1e3 * best_of(3, 60, [&] {
                                 nudge();
                                 (void)sim.render_stereo();
                               });
      // Worst case: 0.7 m from the face (the last docking waypoint), face fills the view.
      triton::sim::Pose T_p_b = sim.panel().T_p_b_dock();
      T_p_b.translation().x() += 0.7;
      const triton::sim::Pose T = sim.T_w_p() * T_p_b;
      sim.body().p_w = T.translation();
      sim.body().q_w_b = Eigen::Quaterniond(T.linear());
      const double near_ms = 1e3 * best_of(3, 60, [&] {
                               nudge();
                               (void)sim.render_front();
                             });
      const double cached_ms = 1e3 * best_of(3, 60, [&] { (void)sim.render_front(); });
      std::printf("render front frame:       %8.2f ms   (%.2f x baseline%s)\n", front_ms,
                  front_ms / warp_ms, tag);
      std::printf("render stereo frame:      %8.2f ms   (left + right, %.2f x baseline%s)\n",
                  stereo_ms, stereo_ms / warp_ms, tag);
      std::printf("render front at 0.7 m:    %8.2f ms   (face fills the view, %.2f x baseline%s)\n",
                  near_ms, near_ms / warp_ms, tag);
      std::printf(
          "front, unchanged view:    %8.2f ms   (optical image reused, fresh noise; %.2f x%s)\n",
          cached_ms, cached_ms / warp_ms, tag);
    }

    // 3. Whole simulator, cameras at their nominal rates (images as messages):
    // on the approach (start pose) and docked (panel filling the front view); then the
    // approach again with the camera effects on.
    for (const int run : {0, 1, 2}) {
      const bool docked = run == 1, fx = run == 2;
      triton::sim::Simulator full(fx ? cfg_fx : cfg, assets, 3);
      if (!docked) {
        // Approach: from 4 m to about 0.5 m of the face at ~0.12 m/s, heave holding the depth.
        triton::hw::ThrusterSetpoints go;
        for (double s : {0.25, 0.25, 0.8, 0.8, 0.0}) {
          go.add_setpoint(s);
        }
        full.set_thrusters(go);
      } else {
        // Push in from 5 cm out until seated (the sim holds a docked vehicle).
        triton::sim::Pose T_p_b = full.panel().T_p_b_dock();
        T_p_b.translation().x() += 0.05;
        const triton::sim::Pose T = full.T_w_p() * T_p_b;
        full.body().p_w = T.translation();
        full.body().q_w_b = Eigen::Quaterniond(T.linear());
        triton::hw::ThrusterSetpoints push;
        for (double s : {0.7, 0.7, 0.0, 0.0, 0.0}) {
          push.add_setpoint(s);
        }
        full.set_thrusters(push);
        full.set_cameras_enabled(false);
        full.step(5.0);
        full.set_cameras_enabled(true);
        if (!full.docked()) {
          std::printf("bench-sim: could not dock for the docked figure\n");
        }
        // The arm moves while docked (as during an intervention): slew back and forth.
        triton::hw::ArmJointVelocityCommand qd;
        for (double v : {0.05, 0.0, 0.0, 0.1}) {
          qd.add_qdot_radps(v);
        }
        full.set_arm_velocity(qd);
      }
      const double T = 30;
      std::size_t images = 0;
      const auto t0 = Clock::now();
      const double c0 = cpu_s();
      for (int i = 0; i < static_cast<int>(T / 0.01); ++i) {
        images += full.step(0.01).images.size();
      }
      const double wall = since(t0), cpu = cpu_s() - c0;
      std::printf(
          "full simulator RTF %s %8.1f x    (%.0f s simulated in %.2f s CPU on one core, %zu "
          "images; goal >= 20 x; %.1f x wall)\n",
          docked ? "docked:  " : (fx ? "approach, effects on:" : "approach:"), T / cpu, T, cpu,
          images, T / wall);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
