// bench-ground: frame-to-screen latency of the console's camera view with
// frames published over a real TCP socket, and the console's CPU and memory
// while it shows telemetry, 10 Hz front video and the 5 Hz stereo pair with
// valve/marker overlays (the demo's rates). The publisher is a child process
// (this program with --publish) so its CPU is not counted. Baseline, measured
// in the same run on the same frames: a bare subscriber that receives and
// JPEG-decodes each frame (socket + decode, no widgets).
#include <QApplication>
#include <QBuffer>
#include <QElapsedTimer>
#include <QImage>
#include <QPainter>
#include <QTimer>

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "triton/clock.hpp"
#include "triton/ground/console.hpp"
#include "triton/msg/pubsub.hpp"
#include "triton/process.hpp"
#include "triton/shutdown.hpp"

using namespace triton;

namespace {

// A 640x480 front-camera-like frame: a textured panel face in murky water.
std::string make_jpeg(int k) {
  QImage img(640, 480, QImage::Format_RGB888);
  std::mt19937_64 rng(42 + static_cast<unsigned>(k));
  std::normal_distribution<double> noise(0, 6);
  for (int y = 0; y < 480; ++y) {
    auto* row = img.scanLine(y);
    for (int x = 0; x < 640; ++x) {
      const double base = 40 + 30.0 * y / 480;
      row[3 * x] = static_cast<uchar>(std::clamp(base * 0.4 + noise(rng), 0.0, 255.0));
      row[3 * x + 1] = static_cast<uchar>(std::clamp(base + 20 + noise(rng), 0.0, 255.0));
      row[3 * x + 2] = static_cast<uchar>(std::clamp(base + 35 + noise(rng), 0.0, 255.0));
    }
  }
  QPainter p(&img);
  p.fillRect(QRect(180 + k % 20, 120, 280, 220), QColor(170, 170, 160));
  for (int i = 0; i < 40; ++i) {
    std::uniform_int_distribution<int> ux(180, 440), uy(120, 320);
    p.fillRect(QRect(ux(rng), uy(rng), 18, 18), (i % 2) ? Qt::black : Qt::white);
  }
  p.end();
  QByteArray out;
  QBuffer buf(&out);
  buf.open(QIODevice::WriteOnly);
  img.save(&buf, "JPG", 80);
  return out.toStdString();
}

int publish(const std::string& endpoint, double seconds, bool stereo) {
  install_shutdown_handlers();
  zmq::context_t ctx(1);
  msg::Publisher pub(ctx, endpoint);
  pub.set_source("bench-ground");
  std::vector<std::string> frames;
  for (int k = 0; k < 10; ++k)
    frames.push_back(make_jpeg(k));
  WallClock wall;
  const double t0 = monotonic_s();
  double next = t0;
  int k = 0;
  while (!shutdown_requested() && monotonic_s() - t0 < seconds) {
    const double now_wall = wall.now_s();
    // 10 Hz: camera frame, mission, nav, panel, control, detection.
    telemetry::CameraFrame f;
    *f.mutable_header() = pub.header(msg::topics::kCameraFrame.name, now_wall);
    f.set_camera_id(common::CAMERA_FRONT);
    f.set_width_px(640);
    f.set_height_px(480);
    f.set_jpeg(frames[static_cast<std::size_t>(k % 10)]);
    pub.publish(msg::topics::kCameraFrame, f);
    telemetry::MissionStatus m;
    *m.mutable_header() = pub.header(msg::topics::kMissionStatus.name, now_wall);
    m.set_phase(telemetry::PHASE_CENTER);
    m.set_time_in_phase_s(k * 0.1);
    m.set_last_event("bench");
    pub.publish(msg::topics::kMissionStatus, m);
    telemetry::NavState n;
    *n.mutable_header() = pub.header(msg::topics::kNavState.name, now_wall);
    n.set_initialised(true);
    n.mutable_p_w_b_m()->set_x(3 - k * 0.001);
    for (int i = 0; i < 36; ++i)
      n.add_covariance(i % 7 == 0 ? 0.01 : 0);
    pub.publish(msg::topics::kNavState, n);
    telemetry::PanelEstimate pe;
    *pe.mutable_header() = pub.header(msg::topics::kPanelEstimate.name, now_wall);
    pe.set_initialised(true);
    pe.mutable_p_p_b_m()->set_x(3 - k * 0.001);
    pe.set_yaw_p_b_rad(M_PI);
    for (int i = 0; i < 36; ++i)
      pe.add_covariance(i % 7 == 0 ? 0.01 : 0);
    pub.publish(msg::topics::kPanelEstimate, pe);
    telemetry::DetectionReport d;
    *d.mutable_header() = pub.header(msg::topics::kDetection.name, now_wall);
    d.set_target(telemetry::DETECTION_TARGET_PANEL);
    d.set_camera_id(common::CAMERA_FRONT);
    d.set_found(true);
    d.set_inliers(120);
    for (auto [u, v] : {std::pair{180, 120}, {460, 120}, {460, 340}, {180, 340}}) {
      auto* px = d.add_outline_px();
      px->set_u_px(u + k % 20);
      px->set_v_px(v);
    }
    pub.publish(msg::topics::kDetection, d);
    // 5 Hz: the down-looking stereo pair (as the vehicle sends it) with a valve report on
    // each image (3 blobs + axes, stamped with the frame) and the gripper marker on the left.
    if (stereo && k % 2 == 0) {
      for (auto cam : {common::CAMERA_STEREO_LEFT, common::CAMERA_STEREO_RIGHT}) {
        telemetry::CameraFrame sf;
        *sf.mutable_header() = pub.header(msg::topics::kCameraFrame.name, now_wall);
        sf.set_camera_id(cam);
        sf.set_width_px(640);
        sf.set_height_px(480);
        sf.set_jpeg(frames[static_cast<std::size_t>((k + 5) % 10)]);
        pub.publish(msg::topics::kCameraFrame, sf);
        const double du = cam == common::CAMERA_STEREO_LEFT ? 0 : -40;
        auto add = [](auto* list, double u, double v) {
          auto* q = list->Add();
          q->set_u_px(u);
          q->set_v_px(v);
        };
        telemetry::DetectionReport vr;
        *vr.mutable_header() = pub.header(msg::topics::kDetection.name, now_wall);
        vr.set_target(telemetry::DETECTION_TARGET_VALVE);
        vr.set_camera_id(cam);
        vr.set_found(true);
        vr.set_inliers(3);
        vr.set_residual(0.001);
        for (auto [u, v] : {std::pair{280.0, 200.0}, {360.0, 210.0}, {320.0, 280.0}})
          add(vr.mutable_outline_px(), u + du, v);
        for (auto [u, v] :
             {std::pair{320.0, 230.0}, {400.0, 230.0}, {320.0, 150.0}, {280.0, 290.0}})
          add(vr.mutable_axes_px(), u + du, v);
        vr.set_axes_length_m(0.05);
        pub.publish(msg::topics::kDetection, vr);
        if (cam == common::CAMERA_STEREO_LEFT) {
          telemetry::DetectionReport mr;
          *mr.mutable_header() = pub.header(msg::topics::kDetection.name, now_wall);
          mr.set_target(telemetry::DETECTION_TARGET_GRIPPER_MARKER);
          mr.set_camera_id(cam);
          mr.set_found(true);
          mr.set_inliers(4);
          for (auto [u, v] :
               {std::pair{450.0, 330.0}, {530.0, 330.0}, {530.0, 410.0}, {450.0, 410.0}})
            add(mr.mutable_outline_px(), u, v);
          for (auto [u, v] :
               {std::pair{490.0, 370.0}, {550.0, 370.0}, {490.0, 310.0}, {460.0, 400.0}})
            add(mr.mutable_axes_px(), u, v);
          pub.publish(msg::topics::kDetection, mr);
        }
      }
    }
    if (k % 5 == 0) {
      for (const char* proc : {"triton-gateway", "triton-vehicle"}) {
        telemetry::Heartbeat hb;
        *hb.mutable_header() = pub.header(msg::topics::kHeartbeat.name, now_wall);
        hb.set_process(proc);
        hb.set_period_s(0.5);
        hb.set_state(telemetry::Heartbeat::STATE_OK);
        pub.publish(msg::topics::kHeartbeat, hb);
      }
      telemetry::LinkStatus ls;
      *ls.mutable_header() = pub.header(msg::topics::kLinkStatus.name, now_wall);
      auto* l = ls.add_links();
      l->set_name("tether");
      l->set_up(true);
      l->set_last_heard_s(now_wall);
      pub.publish(msg::topics::kLinkStatus, ls);
    }
    ++k;
    next += 0.1;
    const double wait = next - monotonic_s();
    if (wait > 0)
      std::this_thread::sleep_for(std::chrono::duration<double>(wait));  // the 10 Hz source
  }
  return 0;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty())
    return std::nan("");
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(v.size() - 1, q * (v.size() - 1) + 0.5));
  return v[i];
}

double cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

double status_kb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0)
      return std::stod(line.substr(std::strlen(key)));
  return std::nan("");
}

// Run the Qt event loop for seconds (the console's own timers keep it awake).
void run_for(QApplication& app, double seconds) {
  QTimer::singleShot(static_cast<int>(seconds * 1000), &app, &QApplication::quit);
  app.exec();
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  bool stereo = true;  // --no-stereo: the front camera only (the figures before the overlays)
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--publish") == 0 && i + 3 < argc)
      return publish(argv[i + 1], std::stod(argv[i + 2]), std::strcmp(argv[i + 3], "1") == 0);
    if (std::strcmp(argv[i], "--no-stereo") == 0)
      stereo = false;
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc)
      seconds = std::stod(argv[++i]);
  }
  if (std::getenv("QT_QPA_PLATFORM") == nullptr)
    setenv("QT_QPA_PLATFORM", "offscreen", 1);
  int qargc = 1;
  char* qargv[] = {argv[0], nullptr};
  QApplication app(qargc, qargv);
  WallClock wall;
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  Subprocess source(
      {argv[0], "--publish", ep, std::to_string(2 * seconds + 6), stereo ? "1" : "0"});

  // Baseline: receive + decode, no widgets.
  std::vector<double> base;
  {
    zmq::context_t ctx(1);
    msg::Subscriber sub(ctx);
    sub.on(msg::topics::kCameraFrame, [&](const telemetry::CameraFrame& f) {
      QImage img;
      img.loadFromData(reinterpret_cast<const uchar*>(f.jpeg().data()),
                       static_cast<int>(f.jpeg().size()), "JPG");
      if (!img.isNull() && f.camera_id() == common::CAMERA_FRONT)
        base.push_back(wall.now_s() - f.header().stamp_s());
    });
    sub.connect(ep);
    const double t0 = monotonic_s();
    while (monotonic_s() - t0 < seconds)
      sub.poll(std::chrono::milliseconds(50));
  }

  // The console, showing the camera view.
  config::GroundConfig cfg;
  cfg.set_gateway_telemetry_connect(ep);
  cfg.set_gateway_command_connect("tcp://127.0.0.1:" + std::to_string(free_tcp_port()));
  ground::Console console(cfg);
  console.window().tabs()->setCurrentIndex(3);
  console.window().show();
  run_for(app, 1.0);  // warm-up: first frames, layouts, fonts
  const std::size_t skip = console.window().camera_view()->front()->latencies_s().size();
  const std::size_t skip_left = console.window().camera_view()->left()->latencies_s().size();
  const double cpu0 = cpu_s(), w0 = monotonic_s();
  run_for(app, seconds);
  const double cpu = cpu_s() - cpu0, elapsed = monotonic_s() - w0;
  const auto& all = console.window().camera_view()->front()->latencies_s();
  const std::vector<double> lat(all.begin() + static_cast<long>(skip), all.end());
  const auto& pd = console.window().camera_view()->front()->paint_delays_s();
  const std::vector<double> delay(pd.begin() + static_cast<long>(skip), pd.end());
  const auto& la = console.window().camera_view()->left()->latencies_s();
  const std::vector<double> left(la.begin() + static_cast<long>(skip_left), la.end());
  source.stop(2);

  const double p50 = percentile(lat, 0.5) * 1000, p99 = percentile(lat, 0.99) * 1000;
  const double b50 = percentile(base, 0.5) * 1000, b99 = percentile(base, 0.99) * 1000;
  std::printf(
      "bench-ground: 640x480 JPEG front frames at 10 Hz, %s, + telemetry over tcp loopback, "
      "%.0f s\n",
      stereo ? "stereo pair at 5 Hz with valve and marker overlays" : "no stereo (--no-stereo)",
      seconds);
  std::printf(
      "  frame-to-screen latency (publish -> painted), camera view: p50 %.2f ms, p99 %.2f ms"
      " (%zu frames)\n",
      p50, p99, lat.size());
  std::printf(
      "  of which receive -> painted in the console:                p50 %.2f ms, p99 %.2f ms\n",
      percentile(delay, 0.5) * 1000, percentile(delay, 0.99) * 1000);
  if (stereo)
    std::printf(
        "  stereo left with its overlays (publish -> painted):         p50 %.2f ms, p99 %.2f ms"
        " (%zu frames)\n",
        percentile(left, 0.5) * 1000, percentile(left, 0.99) * 1000, left.size());
  std::printf(
      "  baseline: bare subscriber, receive + JPEG decode:          p50 %.2f ms, p99 %.2f ms"
      " (%zu frames)\n",
      b50, b99, base.size());
  std::printf("  ratio console / baseline: p50 %.2f, p99 %.2f\n", p50 / b50, p99 / b99);
  std::printf("  console CPU: %.1f %% of one core (%.2f s CPU in %.2f s)\n", 100 * cpu / elapsed,
              cpu, elapsed);
  std::printf("  console memory: RSS %.1f MB, peak %.1f MB\n", status_kb("VmRSS:") / 1024,
              status_kb("VmHWM:") / 1024);
  return lat.empty() ? 1 : 0;
}
