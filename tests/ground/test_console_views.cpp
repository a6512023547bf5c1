// The console's views fed through the real model (no sockets): the arm view
// with and without arm data, "no video on the acoustic link", authority
// gating the buttons, the events filters, Abort never asking; the stereo
// overlays (valve blobs, marker outline, object axes) read back from the
// rendered pixels, matched to their frame by stamp and not drawn when stale;
// the Figure-11 error plot (mm, log axis, gaps without a waypoint, waypoint names).
#include <gtest/gtest.h>

#include <QApplication>
#include <QBuffer>
#include <QImage>
#include <QLineEdit>

#include <cmath>
#include <cstdlib>
#include <memory>

#include "triton/ground/main_window.hpp"
#include "triton/msg/topics.hpp"
#include "triton_test_pixels.hpp"

using namespace triton;
using triton::test::pixels::blue;
using triton::test::pixels::cyan;
using triton::test::pixels::green;
using triton::test::pixels::near;
using triton::test::pixels::overlay;
using triton::test::pixels::red;
using triton::test::pixels::yellow;

namespace {

std::string bytes(const google::protobuf::Message& m) {
  std::string s;
  m.SerializeToString(&s);
  return s;
}

class Views : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    setenv("QT_QPA_PLATFORM", "offscreen", 1);
    static int argc = 1;
    static char name[] = "test_console_views";
    static char* argv[] = {name, nullptr};
    app_ = new QApplication(argc, argv);
  }
  void SetUp() override {
    cfg_.set_issuer("alice");
    model_ = std::make_unique<ground::ConsoleModel>(cfg_, 0.0);
    window_ = std::make_unique<ground::MainWindow>(
        *model_,
        [this](const std::function<void(cmd::Command&)>& fill) {
          cmd::Command c;
          fill(c);
          sent_.push_back(c);
          return std::string("id-") + std::to_string(sent_.size());
        },
        [] { return 0.0; });
  }
  // Gateway and vehicle heard, tether `up`, vehicle in `phase`.
  void live(bool tether_up, telemetry::Phase phase, double t) {
    for (const char* p : {"triton-gateway", "triton-vehicle"}) {
      telemetry::Heartbeat hb;
      hb.set_process(p);
      hb.set_period_s(0.5);
      hb.set_state(telemetry::Heartbeat::STATE_OK);
      model_->ingest(msg::topics::kHeartbeat.name, bytes(hb), t);
    }
    telemetry::LinkStatus ls;
    auto* l = ls.add_links();
    l->set_name("tether");
    l->set_up(tether_up);
    auto* a = ls.add_links();
    a->set_name("acoustic");
    a->set_up(true);
    model_->ingest(msg::topics::kLinkStatus.name, bytes(ls), t);
    telemetry::MissionStatus m;
    m.set_phase(phase);
    model_->ingest(msg::topics::kMissionStatus.name, bytes(m), t);
  }
  QPushButton* button(const char* name) { return window_->findChild<QPushButton*>(name); }
  // A uniform grey 640x480 frame of `camera` exposed at stamp_s, through the model.
  void frame(common::CameraId camera, double stamp_s, double now_s) {
    QImage img(640, 480, QImage::Format_RGB32);
    img.fill(QColor(90, 90, 90));
    QByteArray jpg;
    QBuffer buf(&jpg);
    buf.open(QIODevice::WriteOnly);
    ASSERT_TRUE(img.save(&buf, "JPG"));
    telemetry::CameraFrame f;
    f.mutable_header()->set_stamp_s(stamp_s);
    f.set_camera_id(camera);
    f.set_width_px(640);
    f.set_height_px(480);
    f.set_jpeg(jpg.data(), static_cast<std::size_t>(jpg.size()));
    ASSERT_TRUE(model_->ingest(msg::topics::kCameraFrame.name, bytes(f), now_s));
  }
  static void px(google::protobuf::RepeatedPtrField<common::Pixel>* out, double u, double v) {
    auto* q = out->Add();
    q->set_u_px(u);
    q->set_v_px(v);
  }
  // A valve report on `camera` at stamp_s: blobs around (cu, cv), axes from (ou, ov).
  telemetry::DetectionReport valve(common::CameraId camera, double stamp_s, double cu, double cv,
                                   double ou = 400, double ov = 300) {
    telemetry::DetectionReport d;
    d.mutable_header()->set_stamp_s(stamp_s);
    d.set_target(telemetry::DETECTION_TARGET_VALVE);
    d.set_camera_id(camera);
    d.set_found(true);
    d.set_inliers(3);
    d.set_residual(0.0012);
    px(d.mutable_outline_px(), cu, cv);
    px(d.mutable_outline_px(), cu + 100, cv + 20);
    px(d.mutable_outline_px(), cu + 50, cv + 100);
    px(d.mutable_axes_px(), ou, ov);            // origin
    px(d.mutable_axes_px(), ou + 120, ov);      // x tip: right
    px(d.mutable_axes_px(), ou, ov - 120);      // y tip: up
    px(d.mutable_axes_px(), ou - 90, ov + 90);  // z tip: down-left
    d.set_axes_length_m(0.05);
    return d;
  }
  // The cameras tab rendered; the image of `which` as painted.
  QImage render(ground::CameraImage* which) {
    window_->resize(1500, 960);
    window_->tabs()->setCurrentWidget(window_->camera_view());
    window_->grab();
    return which->grab().toImage();
  }
  static QApplication* app_;
  config::GroundConfig cfg_;
  std::unique_ptr<ground::ConsoleModel> model_;
  std::unique_ptr<ground::MainWindow> window_;
  std::vector<cmd::Command> sent_;
};
QApplication* Views::app_ = nullptr;

}  // namespace

TEST_F(Views, ArmViewSaysNoArmDataUntilArmStateArrives) {
  live(true, telemetry::PHASE_VALVE_TURN, 1.0);
  EXPECT_TRUE(window_->arm_view()->showing_no_data());
  telemetry::ArmState a;
  a.set_homed(true);
  for (double q : {0.1, 0.2, 0.3, 0.4}) {
    a.add_q_rad(q);
    a.add_q_offset_rad(0.01);
  }
  a.set_waypoint_name("pre-manipulation");
  a.set_waypoint_error_m(0.002);
  model_->ingest(msg::topics::kArmState.name, bytes(a), 1.1);
  window_->arm_view()->refresh();
  EXPECT_FALSE(window_->arm_view()->showing_no_data());
  const auto tables = window_->arm_view()->findChildren<QTableWidget*>();
  ASSERT_EQ(tables.size(), 1);
  EXPECT_EQ(tables[0]->rowCount(), 4);
  EXPECT_EQ(tables[0]->item(1, 1)->text(), "11.5");  // 0.2 rad in degrees
}

TEST_F(Views, NoVideoOnTheAcousticLink) {
  live(false, telemetry::PHASE_APPROACH, 1.0);
  EXPECT_EQ(model_->alarm().level, ground::LinkAlarm::Level::kDegraded);
  EXPECT_TRUE(window_->camera_view()->front()->message().contains("No video on the acoustic link"));
  EXPECT_TRUE(window_->banner()->text().contains("acoustic link only"));
  live(true, telemetry::PHASE_APPROACH, 1.5);
  EXPECT_TRUE(window_->camera_view()->front()->message().contains("No frames"));
}

TEST_F(Views, AuthorityGatesTheButtonsButNotAbort) {
  live(true, telemetry::PHASE_IDLE, 1.0);
  EXPECT_TRUE(button("startButton")->isEnabled());
  cmd::ControlState cs;
  cs.set_required(true);
  cs.set_holder("bob");
  model_->ingest(msg::topics::kAuthority.name, bytes(cs), 1.1);
  EXPECT_FALSE(button("startButton")->isEnabled());
  EXPECT_TRUE(button("startButton")->toolTip().contains("bob"));
  EXPECT_TRUE(button("requestControlButton")->isEnabled());
  EXPECT_FALSE(button("releaseControlButton")->isEnabled());
  EXPECT_TRUE(button("abortButton")->isEnabled());
  button("abortButton")->click();  // no dialog: it returns at once
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_TRUE(sent_[0].has_abort());
  cs.set_holder("alice");
  model_->ingest(msg::topics::kAuthority.name, bytes(cs), 1.2);
  EXPECT_TRUE(model_->in_control());
  EXPECT_TRUE(button("startButton")->isEnabled());
  EXPECT_FALSE(button("requestControlButton")->isEnabled());
  EXPECT_TRUE(button("releaseControlButton")->isEnabled());
  button("releaseControlButton")->click();
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_TRUE(sent_[1].has_release_control());
}

TEST_F(Views, EventsFilterByKindAndText) {
  live(true, telemetry::PHASE_IDLE, 1.0);
  model_->note("command", "start sent", 2.0);
  model_->note("command", "abort sent", 2.1);
  auto* ev = window_->events_view();
  const int all = ev->visible_rows();
  EXPECT_GE(all, 4);
  ev->findChild<QComboBox*>("eventKind")->setCurrentText("command");
  EXPECT_EQ(ev->visible_rows(), 2);
  ev->findChild<QLineEdit*>("eventText")->setText("ABORT");
  EXPECT_EQ(ev->visible_rows(), 1);
  ev->findChild<QComboBox*>("eventKind")->setCurrentText("all");
  ev->findChild<QLineEdit*>("eventText")->setText("");
  EXPECT_EQ(ev->visible_rows(), all);
}

TEST_F(Views, StereoViewDrawsValveBlobsAndAxesOnTheFrameTheyWereMadeOn) {
  live(true, telemetry::PHASE_DETECT, 1.0);
  frame(common::CAMERA_STEREO_LEFT, 10.0, 1.1);
  frame(common::CAMERA_STEREO_RIGHT, 10.0, 1.1);
  // Left: the report on this frame and one on the next frame (blobs elsewhere).
  ASSERT_TRUE(model_->ingest(msg::topics::kDetection.name,
                             bytes(valve(common::CAMERA_STEREO_LEFT, 10.0, 150, 120)), 1.2));
  ASSERT_TRUE(model_->ingest(msg::topics::kDetection.name,
                             bytes(valve(common::CAMERA_STEREO_LEFT, 10.2, 150, 330, 500, 330)),
                             1.3));
  auto* left = window_->camera_view()->left();
  auto* right = window_->camera_view()->right();
  QImage img = render(left);
  ASSERT_FALSE(img.isNull());
  // Axes from the projected origin: x red, y green, z blue (halfway along each).
  const QPointF o = left->to_widget(400, 300);
  EXPECT_TRUE(near(img, (o + left->to_widget(520, 300)) / 2, 2, red));
  EXPECT_TRUE(near(img, (o + left->to_widget(400, 180)) / 2, 2, green));
  EXPECT_TRUE(near(img, (o + left->to_widget(310, 390)) / 2, 2, blue));
  // Blob circles (radius 9 px on screen) around each centroid of the frame's report, the
  // centroid itself left clear.
  for (auto [u, v] : {std::pair{150.0, 120.0}, {250.0, 140.0}, {200.0, 220.0}}) {
    const QPointF c = left->to_widget(u, v);
    EXPECT_TRUE(near(img, c + QPointF(9, 0), 2, yellow)) << u << "," << v;
    EXPECT_TRUE(near(img, c - QPointF(0, 9), 2, yellow)) << u << "," << v;
    EXPECT_FALSE(near(img, c, 2, overlay)) << u << "," << v;
  }
  // Not the next frame's blobs or axes.
  EXPECT_FALSE(near(img, left->to_widget(150, 330) + QPointF(9, 0), 3, yellow));
  EXPECT_FALSE(near(img, (left->to_widget(500, 330) + left->to_widget(620, 330)) / 2, 3, red));
  ASSERT_EQ(left->captions().size(), 1);
  EXPECT_TRUE(left->captions()[0].contains("valve: found, 3 points used, res 1.2 mm, age 0.00 s"))
      << left->captions()[0].toStdString();
  // The right image has no report of its own: nothing drawn from the left's.
  QImage rimg = render(right);
  EXPECT_TRUE(right->captions().isEmpty());
  EXPECT_FALSE(near(rimg, (right->to_widget(400, 300) + right->to_widget(520, 300)) / 2, 3, red));

  // The next frame arrives: its own report is drawn.
  frame(common::CAMERA_STEREO_LEFT, 10.2, 1.4);
  img = render(left);
  EXPECT_TRUE(near(img, left->to_widget(150, 330) + QPointF(9, 0), 2, yellow));
  EXPECT_TRUE(near(img, (left->to_widget(500, 330) + left->to_widget(620, 330)) / 2, 2, red));
  EXPECT_FALSE(near(img, left->to_widget(150, 120) + QPointF(9, 0), 3, yellow));
}

TEST_F(Views, StaleDetectionIsNotDrawn) {
  live(true, telemetry::PHASE_DETECT, 1.0);
  ASSERT_TRUE(model_->ingest(msg::topics::kDetection.name,
                             bytes(valve(common::CAMERA_STEREO_LEFT, 10.0, 150, 120)), 1.0));
  frame(common::CAMERA_STEREO_LEFT, 12.5, 1.1);  // 2.5 s after the last report
  auto* left = window_->camera_view()->left();
  const QImage img = render(left);
  const QPointF o = left->to_widget(400, 300);
  EXPECT_FALSE(near(img, (o + left->to_widget(520, 300)) / 2, 3, red));
  EXPECT_FALSE(near(img, left->to_widget(150, 120) + QPointF(9, 0), 3, yellow));
  ASSERT_EQ(left->captions().size(), 1);
  EXPECT_TRUE(left->captions()[0].contains("age 2.50 s"));
  EXPECT_TRUE(left->captions()[0].contains("stale, not drawn"));
}

TEST_F(Views, MarkerOutlineAndAxesOnTheLeftImage) {
  live(true, telemetry::PHASE_ARM_INIT, 1.0);
  frame(common::CAMERA_STEREO_LEFT, 20.0, 1.1);
  telemetry::DetectionReport d;
  d.mutable_header()->set_stamp_s(20.0);
  d.set_target(telemetry::DETECTION_TARGET_GRIPPER_MARKER);
  d.set_camera_id(common::CAMERA_STEREO_LEFT);
  d.set_found(true);
  d.set_inliers(4);
  d.set_residual(0.4);
  for (auto [u, v] : {std::pair{100.0, 100.0}, {220.0, 100.0}, {220.0, 220.0}, {100.0, 220.0}})
    px(d.mutable_outline_px(), u, v);
  px(d.mutable_axes_px(), 160, 160);
  px(d.mutable_axes_px(), 260, 160);
  px(d.mutable_axes_px(), 160, 60);
  px(d.mutable_axes_px(), 100, 260);
  ASSERT_TRUE(model_->ingest(msg::topics::kDetection.name, bytes(d), 1.2));
  auto* left = window_->camera_view()->left();
  const QImage img = render(left);
  // Each side of the outline, halfway: away from the axes.
  EXPECT_TRUE(near(img, left->to_widget(130, 100), 2, cyan));
  EXPECT_TRUE(near(img, left->to_widget(220, 190), 2, cyan));
  EXPECT_TRUE(near(img, left->to_widget(190, 220), 2, cyan));
  EXPECT_TRUE(near(img, left->to_widget(240, 160), 2, red));
  EXPECT_TRUE(near(img, left->to_widget(160, 80), 2, green));
  ASSERT_EQ(left->captions().size(), 1);
  EXPECT_TRUE(left->captions()[0].startsWith("gripper marker: found, 4 inliers, res 0.40 px"));
}

TEST_F(Views, ArmErrorPlotInMillimetresWithGapsAndWaypointNames) {
  live(true, telemetry::PHASE_VALVE_TURN, 1.0);
  auto arm = [&](double t, const char* wp, double err_m) {
    telemetry::ArmState a;
    a.mutable_header()->set_stamp_s(t);
    a.set_homed(true);
    a.set_waypoint_name(wp);
    a.mutable_waypoint_p_a_m()->set_x(0.5);
    a.set_waypoint_error_m(err_m);
    a.mutable_t_a_e()->mutable_p_m()->set_x(0.5 - err_m);
    ASSERT_TRUE(model_->ingest(msg::topics::kArmState.name, bytes(a), t));
  };
  for (int i = 0; i < 5; ++i)
    arm(1.0 + 0.1 * i, "valve_pre", 0.030 - 0.005 * i);  // 30 .. 10 mm
  for (int i = 0; i < 3; ++i)
    arm(1.5 + 0.1 * i, "", 0.0);  // no waypoint: a gap, not a zero
  for (int i = 0; i < 5; ++i)
    arm(1.8 + 0.1 * i, "valve_grasp", 0.004);
  window_->arm_view()->refresh();
  const auto* plot = window_->arm_view()->error_plot();
  EXPECT_EQ(plot->points(), 10);
  EXPECT_EQ(plot->pieces(0), 2);
  ASSERT_EQ(plot->marks_shown().size(), 2u);
  EXPECT_EQ(plot->marks_shown()[0].text, "valve_pre");
  EXPECT_EQ(plot->marks_shown()[1].text, "valve_grasp");
  // mm on a log axis, whole decades around 4 .. 30 mm.
  EXPECT_TRUE(plot->log_y());
  EXPECT_DOUBLE_EQ(plot->y_min(), 1.0);
  EXPECT_DOUBLE_EQ(plot->y_max(), 100.0);
  ASSERT_EQ(model_->arm_waypoints().size(), 2u);
  EXPECT_EQ(model_->arm_waypoints()[1].name, "valve_grasp");
}
