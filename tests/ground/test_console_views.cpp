// The console's views fed through the real model (no sockets): the arm view
// with and without arm data, "no video on the acoustic link", authority
// gating the buttons, the events filters, Abort never asking.
#include <gtest/gtest.h>

#include <QApplication>
#include <QLineEdit>

#include <cstdlib>
#include <memory>

#include "triton/ground/main_window.hpp"
#include "triton/msg/topics.hpp"

using namespace triton;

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
