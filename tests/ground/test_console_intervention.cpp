// The console on a real intervention run: triton-demo (triton-sim, triton-vehicle with
// manipulation, triton-gateway; lock-step as fast as they go; tether only) recorded by the
// gateway until the arm servoes to its first waypoint, then the recording replayed through
// the console: the stereo view draws the valve blobs and axes the vehicle reported on the
// very frame shown (read back from the rendered pixels), and the Figure-11 plot gets points
// with the waypoint names marked.
#include <gtest/gtest.h>

#include <QApplication>
#include <QImage>
#include <QTemporaryDir>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "triton/ground/console.hpp"
#include "triton/process.hpp"
#include "triton_test_files.hpp"
#include "triton_test_paths.hpp"
#include "triton_test_pixels.hpp"

using namespace triton;

namespace {

QApplication* app() {
  static int argc = 1;
  static char name[] = "test_console_intervention";
  static char* argv[] = {name, nullptr};
  setenv("QT_QPA_PLATFORM", "offscreen", 1);
  static auto* a = new QApplication(argc, argv);
  return a;
}

using triton::test::pixels::near;
using triton::test::pixels::red;
using triton::test::pixels::yellow;

using triton::test::slurp;

}  // namespace

TEST(ConsoleIntervention, StereoOverlaysAndArmPlotFromARealRun) {
  app();
  QTemporaryDir dir;
  ASSERT_TRUE(dir.isValid());
  const std::string rec = dir.path().toStdString() + "/run.mcap";
  const std::string log = dir.path().toStdString() + "/demo.log";
  {
    // VALVE_TURN (the first arm waypoint) begins 160-175 s into the mission (ARM_INIT ends
    // with the touch-off on the valve).
    Subprocess demo(
        {test::bin("triton-demo"), "--bin-dir", test::bin_dir(), "--root", test::source_dir(),
         "--rate", "0", "--headless", "--no-acoustic", "--record", rec, "--max-sim-time", "215"},
        log);
    const auto rc = demo.wait(230);
    ASSERT_TRUE(rc.has_value()) << "demo did not end in 230 s:\n" << slurp(log);
  }
  const std::string out = slurp(log);
  ASSERT_NE(out.find("begin VALVE_TURN"), std::string::npos) << out;

  config::GroundConfig cfg;
  ground::Console console(cfg, rec);
  auto* replay = console.replay();
  ASSERT_NE(replay, nullptr);
  ASSERT_TRUE(replay->complete());
  auto& window = console.window();
  window.resize(1500, 960);
  window.tabs()->setCurrentWidget(window.camera_view());
  auto* left = window.camera_view()->left();

  // Walk the recording until the left image shows a frame with a valve found on it (or
  // within the stale limit of it: the detector does not run on every forwarded frame). The
  // valve is found in DETECT, a fraction of a second of log time: small steps.
  bool drawn = false;
  int candidates = 0;
  for (double t = replay->start_s(); t <= replay->end_s() && !drawn; t += 0.02) {
    replay->seek(t);
    const auto cam = console.model().cameras().find(common::CAMERA_STEREO_LEFT);
    if (cam == console.model().cameras().end())
      continue;
    for (const auto& fd :
         console.model().detections_for_frame(common::CAMERA_STEREO_LEFT, cam->second.stamp_s)) {
      const auto& d = fd.report;
      if (d.target() != telemetry::DETECTION_TARGET_VALVE || !d.found() ||
          std::abs(fd.age_s) > ground::CameraImage::kStaleS || d.outline_px_size() < 3 ||
          d.axes_px_size() < 4)
        continue;
      ++candidates;
      window.grab();
      const QImage img = left->grab().toImage();
      ASSERT_EQ(left->image_stamp_s(), cam->second.stamp_s);
      // A circle around each blob centroid (radius 9 px on screen, some ring pixel).
      int rings = 0;
      for (const auto& q : d.outline_px()) {
        const QPointF c = left->to_widget(q.u_px(), q.v_px());
        rings += near(img, c + QPointF(9, 0), 2, yellow) || near(img, c - QPointF(9, 0), 2, yellow);
      }
      // The x axis in red, halfway from the projected origin to its tip.
      const QPointF o = left->to_widget(d.axes_px(0).u_px(), d.axes_px(0).v_px());
      const QPointF x = left->to_widget(d.axes_px(1).u_px(), d.axes_px(1).v_px());
      const bool axis = near(img, (o + x) / 2, 2, red);
      bool caption = false;
      for (const auto& c : left->captions())
        caption = caption || c.startsWith("valve: found");
      EXPECT_TRUE(caption) << left->captions().join(" | ").toStdString();
      if (rings == d.outline_px_size() && axis && caption)
        drawn = true;
    }
  }
  RecordProperty("valve_frames_checked", candidates);
  EXPECT_GT(candidates, 0) << "no valve report on a left stereo frame in the recording";
  EXPECT_TRUE(drawn) << "valve found on " << candidates << " frames, overlay never drawn";

  // The arm servoed to at least one named waypoint: the error plot has points and marks.
  replay->seek(replay->end_s());
  window.arm_view()->refresh();
  const auto* plot = window.arm_view()->error_plot();
  EXPECT_GT(plot->points(), 10);
  ASSERT_FALSE(console.model().arm_waypoints().empty());
  EXPECT_FALSE(plot->marks_shown().empty());
  EXPECT_TRUE(plot->log_y());
  EXPECT_GT(plot->y_min(), 0.0);
  EXPECT_LE(plot->y_min(), 10.0);  // mm: the arm gets within a few mm of its waypoints
}
