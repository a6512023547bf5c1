// The console against the real triton-vehicle and triton-gateway processes on
// loopback (free ports), under the offscreen platform. Waits are QTRY_* with
// timeouts: nothing sleeps for a fixed time.
#include <QApplication>
#include <QMessageBox>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QtTest>

#include <csignal>
#include <memory>
#include <set>

#include "triton/ground/console.hpp"
#include "triton/ground/replay.hpp"
#include "triton/phase.hpp"
#include "triton/process.hpp"
#include "triton_test_paths.hpp"

using namespace triton;

namespace {

constexpr double kHeartbeatPeriodS = 0.1;
constexpr unsigned kMissed = 4;

std::string endpoint() {
  return "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
}

// Clicks "Yes" on the next confirmation dialog, from inside its modal loop.
void accept_next_dialog(bool yes = true) {
  auto* t = new QTimer;
  QObject::connect(t, &QTimer::timeout, [t, yes] {
    if (auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget())) {
      box->button(yes ? QMessageBox::Yes : QMessageBox::Cancel)->click();
      t->stop();
      t->deleteLater();
    }
  });
  t->start(10);
}

}  // namespace

class ConsoleLive : public QObject {
  Q_OBJECT

 private:
  std::string v_tlm_ = endpoint(), v_cmd_ = endpoint(), g_tlm_ = endpoint(), g_cmd_ = endpoint();
  QTemporaryDir logs_;
  std::unique_ptr<Subprocess> vehicle_, gateway_;
  std::unique_ptr<ground::Console> console_;
  int gateway_runs_ = 0;
  std::vector<int> live_phases_;  // phases the live console showed, in order
  std::string recording(int run) {
    return logs_.path().toStdString() + "/gateway-" + std::to_string(run) + ".mcap";
  }

  void start_vehicle() {
    vehicle_ = std::make_unique<Subprocess>(
        std::vector<std::string>{test::bin("triton-vehicle"), "--set", "telemetry_bind=" + v_tlm_,
                                 "--set", "command_bind=" + v_cmd_, "--set",
                                 "heartbeat.period_s=" + std::to_string(kHeartbeatPeriodS), "--set",
                                 "status_rate_hz=10"},
        logs_.path().toStdString() + "/vehicle.log");
  }
  void start_gateway() {
    gateway_ = std::make_unique<Subprocess>(
        std::vector<std::string>{
            test::bin("triton-gateway"), "--set", "require_control=false", "--set",
            "vehicle_telemetry_connect=" + v_tlm_, "--set", "vehicle_command_connect=" + v_cmd_,
            "--set", "client_telemetry_bind=" + g_tlm_, "--set", "client_command_bind=" + g_cmd_,
            "--set", "heartbeat.period_s=" + std::to_string(kHeartbeatPeriodS), "--set",
            "record_path=" + recording(++gateway_runs_)},
        logs_.path().toStdString() + "/gateway.log");
  }
  ground::ConsoleModel& model() { return console_->model(); }
  ground::MainWindow& window() { return console_->window(); }
  QPushButton* button(const char* name) { return window().findChild<QPushButton*>(name); }
  QString phase_text() { return window().findChild<QLabel*>("currentPhase")->text(); }
  telemetry::Phase phase() {
    return model().mission() ? model().mission()->phase() : telemetry::PHASE_UNSPECIFIED;
  }
  // The newest row of the command table: its action and state.
  QString command_row(int col) {
    auto* t = window().findChild<QTableWidget*>("commandTable");
    return t->rowCount() > 0 && t->item(0, col) ? t->item(0, col)->text() : QString();
  }
  bool links_ok() { return model().alarm().level == ground::LinkAlarm::Level::kOk; }
  // Buttons agree with the shared legality table for the state now shown.
  void check_buttons_match_table() {
    QVERIFY(model().mission().has_value());
    const auto& m = *model().mission();
    QCOMPARE(button("startButton")->isEnabled(), command_legality(cmd::Command::kStart, m).legal);
    QCOMPARE(button("stepButton")->isEnabled(), command_legality(cmd::Command::kStep, m).legal);
    QCOMPARE(button("pauseButton")->isEnabled(),
             command_legality(m.paused() ? cmd::Command::kResume : cmd::Command::kPause, m).legal);
    QVERIFY(button("abortButton")->isEnabled());
  }

 private slots:
  void initTestCase() {
    QVERIFY(logs_.isValid());
    start_vehicle();
    start_gateway();
    config::GroundConfig cfg;
    cfg.set_gateway_telemetry_connect(g_tlm_);
    cfg.set_gateway_command_connect(g_cmd_);
    cfg.set_issuer("qtest-console");
    cfg.set_ack_timeout_s(0.5);
    cfg.set_missed_before_lost(kMissed);
    console_ = std::make_unique<ground::Console>(cfg);
    connect(&model(), &ground::ConsoleModel::phaseChanged, this,
            [this](int p) { live_phases_.push_back(p); });
    window().show();
    QTRY_VERIFY_WITH_TIMEOUT(links_ok(), 15000);
  }

  void showsThePhaseTheVehicleReports() {
    QTRY_COMPARE_WITH_TIMEOUT(phase(), telemetry::PHASE_IDLE, 5000);
    QTRY_VERIFY(phase_text().startsWith("IDLE"));
    QVERIFY(window().findChild<QLabel*>("phaseBadge")->text().contains("IDLE"));
    // The phase list highlights IDLE and only IDLE.
    auto* list = window().findChild<QListWidget*>("phaseList");
    int highlighted = 0;
    for (int i = 0; i < list->count(); ++i) {
      if (list->item(i)->background().color() == ground::colors::kCurrent) {
        ++highlighted;
        QVERIFY(list->item(i)->text().startsWith("IDLE"));
      }
    }
    QCOMPARE(highlighted, 1);
  }

  void illegalButtonsAreDisabledInIdle() {
    QTRY_COMPARE(phase(), telemetry::PHASE_IDLE);
    QVERIFY(button("startButton")->isEnabled());
    QVERIFY(!button("pauseButton")->isEnabled());
    QVERIFY(!button("stepButton")->isEnabled());
    QVERIFY(button("abortButton")->isEnabled());
    QVERIFY(!button("pauseButton")->toolTip().isEmpty());  // says why
    check_buttons_match_table();
  }

  void abortInIdleIsSentAndTheRejectionShown() {
    button("abortButton")->click();  // never asks: no dialog to accept
    QVERIFY(QApplication::activeModalWidget() == nullptr);
    QTRY_COMPARE_WITH_TIMEOUT(command_row(0), QString("abort"), 3000);
    QTRY_COMPARE_WITH_TIMEOUT(command_row(2), QString("rejected"), 3000);
    QVERIFY(command_row(6).contains("nothing is running"));
    QCOMPARE(phase(), telemetry::PHASE_IDLE);
  }

  void cancelledStartSendsNothing() {
    const auto before = model().commands().size();
    accept_next_dialog(false);
    button("startButton")->click();
    QCOMPARE(model().commands().size(), before);
  }

  void startSendsACommandAndShowsItsAck() {
    QSignalSpy phase_spy(&model(), &ground::ConsoleModel::phaseChanged);
    accept_next_dialog(true);
    button("startButton")->click();
    QCOMPARE(command_row(0), QString("start"));
    QTRY_COMPARE_WITH_TIMEOUT(command_row(2), QString("accepted"), 3000);
    const auto& c = model().commands().back();
    QVERIFY(c.mine);
    QVERIFY(c.latency_s > 0 && c.latency_s < 3);
    QVERIFY(c.round_trip_s > 0);
    QVERIFY(!command_row(4).isEmpty() && command_row(4) != "-");  // latency shown
    QTRY_VERIFY_WITH_TIMEOUT(phase_active(phase()), 3000);
    QVERIFY(phase_spy.count() >= 1);
    QTRY_VERIFY(!phase_text().startsWith("IDLE"));
    QTRY_VERIFY(!button("startButton")->isEnabled());
    QVERIFY(button("pauseButton")->isEnabled());
    check_buttons_match_table();
  }

  void pauseAndResume() {
    button("pauseButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(model().mission()->paused(), 3000);
    QTRY_COMPARE(button("pauseButton")->text(), QString("Resume"));
    QTRY_COMPARE(command_row(2), QString("done"));
    check_buttons_match_table();
    button("pauseButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(!model().mission()->paused(), 3000);
    QTRY_COMPARE(button("pauseButton")->text(), QString("Pause"));
  }

  void abortWorksInARunningPhase() {
    QVERIFY(phase_active(phase()));
    button("abortButton")->click();
    QTRY_COMPARE_WITH_TIMEOUT(phase(), telemetry::PHASE_ABORT, 3000);
    QTRY_COMPARE(command_row(2), QString("accepted"));
    QVERIFY(button("abortButton")->isEnabled());  // still enabled in ABORT
    QVERIFY(window().findChild<QLabel*>("abortState")->text().contains("accepted"));
    QTRY_VERIFY(button("startButton")->isEnabled());  // start is legal again from ABORT
    check_buttons_match_table();
  }

  void stepModeIndicator() {
    button("stepModeButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(model().mission()->step_mode(), 3000);
    QTRY_VERIFY(window().findChild<QLabel*>("stepIndicator")->text().startsWith("ON"));
    accept_next_dialog(true);
    button("startButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(phase_active(phase()), 3000);
    // A vehicle whose phases are driven waits for Step in each phase; the
    // foundation vehicle (placeholder RUNNING) does not. Either way the Step
    // button follows the table.
    QTRY_VERIFY(model().mission()->phase() == phase());
    check_buttons_match_table();
    if (model().mission()->waiting_for_step()) {
      QVERIFY(button("stepButton")->isEnabled());
      accept_next_dialog(true);
      button("stepButton")->click();
      QTRY_VERIFY_WITH_TIMEOUT(!model().mission()->waiting_for_step(), 3000);
    } else {
      QVERIFY(!button("stepButton")->isEnabled());
    }
    button("abortButton")->click();
    QTRY_COMPARE_WITH_TIMEOUT(phase(), telemetry::PHASE_ABORT, 3000);
    button("stepModeButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(!model().mission()->step_mode(), 3000);
  }

  void screenshotsOfEveryView() {
    QTemporaryDir dir;
    const auto files = window().screenshots(dir.path().toStdString());
    QCOMPARE(files.size(), ground::MainWindow::view_names().size());
    for (const auto& f : files) {
      QImage img(QString::fromStdString(f));
      QVERIFY2(!img.isNull(), f.c_str());
      QVERIFY(img.width() >= 800 && img.height() >= 600);
      std::set<QRgb> colours;
      for (int y = 0; y < img.height(); y += 7)
        for (int x = 0; x < img.width(); x += 7)
          colours.insert(img.pixel(x, y));
      QVERIFY2(colours.size() > 20, f.c_str());  // not blank
    }
    // Mission view: the current phase (ABORT) highlighted in the list, in red.
    QImage mission(QString::fromStdString(files[0]));
    auto* list = window().findChild<QListWidget*>("phaseList");
    window().tabs()->setCurrentIndex(0);
    QApplication::processEvents();
    QListWidgetItem* abort_item = nullptr;
    for (int i = 0; i < list->count(); ++i)
      if (list->item(i)->data(Qt::UserRole).toInt() == telemetry::PHASE_ABORT)
        abort_item = list->item(i);
    QVERIFY(abort_item != nullptr);
    const QRect r = list->visualItemRect(abort_item);
    const QPoint p = list->viewport()->mapTo(&window(), r.center() + QPoint(r.width() / 3, 0));
    QCOMPARE(QColor(mission.pixel(p)), ground::colors::kAlarm);
    // Links OK: the banner is not red.
    const QPoint b =
        window().banner()->mapTo(&window(), QPoint(4, window().banner()->height() / 2));
    QVERIFY(QColor(mission.pixel(b)) != ground::colors::kAlarm);
    // The arm view says honestly that no arm data came.
    QVERIFY(window().arm_view()->showing_no_data());
  }

  void replayReproducesTheRecordedPhases() {
    QVERIFY(live_phases_.size() >= 4);  // IDLE, a running phase, ABORT, ...
    const std::vector<int> live = live_phases_;
    QCOMPARE(gateway_->stop(5), 0);  // SIGTERM: the recording is closed
    QTRY_VERIFY_WITH_TIMEOUT(model().alarm().level == ground::LinkAlarm::Level::kLost, 3000);
    QVERIFY2(QFile::exists(QString::fromStdString(recording(1))),
             (recording(1) + " missing; gateway log:\n" +
              [&] {
                QFile f(logs_.path() + "/gateway.log");
                f.open(QIODevice::ReadOnly);
                return f.readAll().toStdString();
              }())
                 .c_str());
    config::GroundConfig cfg;
    ground::Console replay(cfg, recording(1));
    QVERIFY(replay.replay() != nullptr);
    QVERIFY(replay.replay()->complete());
    QVERIFY(replay.replay()->messages() > 50);
    replay.replay()->seek(replay.replay()->end_s());
    std::vector<int> replayed;
    for (const auto& mk : replay.model().phase_marks())
      replayed.push_back(mk.phase);
    QCOMPARE(replayed, live);
    QVERIFY(replay.window()
                .findChild<QLabel*>("currentPhase")
                ->text()
                .startsWith(QString::fromStdString(
                    phase_name(static_cast<telemetry::Phase>(live.back())))));
    // Nothing can be commanded from a replay.
    QVERIFY(!replay.window().abort_button()->isEnabled());
    QVERIFY(!replay.window().findChild<QPushButton*>("startButton")->isEnabled());
    // Seeking back replays from the start: the first phase again.
    replay.replay()->seek(replay.replay()->start_s());
    QVERIFY(replay.model().phase_marks().size() <= 1);
    start_gateway();
    QTRY_VERIFY_WITH_TIMEOUT(links_ok(), 10000);
  }

  void gatewayLossShowsWithinTheHeartbeatTimeout() {
    QVERIFY(links_ok());
    QElapsedTimer t;
    // Whatever fails below, the next tests get a gateway back.
    struct Restart {
      ConsoleLive* self;
      ~Restart() {
        if (!self->gateway_->running())
          self->start_gateway();
      }
    } restart{this};
    gateway_->signal(SIGKILL);
    gateway_->wait(5);
    t.start();
    // The heartbeat timeout plus one 100 ms console tick; and a second of
    // slack for a loaded machine (the measured figure is printed).
    const int timeout_ms = static_cast<int>(kHeartbeatPeriodS * kMissed * 1000) + 100 + 1000;
    // The relayed vehicle heartbeat may lapse a tick before the gateway's own:
    // the banner is red from the first, and names the gateway by the second.
    QTRY_VERIFY_WITH_TIMEOUT(model().alarm().level == ground::LinkAlarm::Level::kLost, timeout_ms);
    qInfo("link loss shown %lld ms after the gateway was killed (timeout %d ms)",
          static_cast<long long>(t.elapsed()), timeout_ms);
    QTRY_VERIFY_WITH_TIMEOUT(window().banner()->text().contains("NO CONTACT WITH THE GATEWAY"),
                             timeout_ms);
    QVERIFY(window().banner()->styleSheet().contains("#cf222e"));
    QVERIFY(!button("startButton")->isEnabled());
    QVERIFY(button("abortButton")->isEnabled());
    QVERIFY(window().camera_view()->front()->message().contains("No video"));
    // A command with the gateway down: kept trying (same id) while the retry
    // window lasts, then "no answer"; never queued to the dead connection.
    button("abortButton")->click();
    QCOMPARE(command_row(0), QString("abort"));
    QCOMPARE(command_row(2), QString("sent"));
    QCOMPARE(command_row(3), QString("0"));
    QTRY_COMPARE_WITH_TIMEOUT(command_row(2), QString("no answer"), 4000);
    QVERIFY(command_row(6).contains("never reached the gateway"));
    start_gateway();
    QTRY_VERIFY_WITH_TIMEOUT(links_ok(), 10000);
  }

  void vehicleLossShowsAsVehicleLinkLost() {
    struct Restart {
      ConsoleLive* self;
      ~Restart() {
        if (!self->vehicle_->running())
          self->start_vehicle();
      }
    } restart{this};
    vehicle_->signal(SIGKILL);
    vehicle_->wait(5);
    // The gateway declares the tether lost after its own heartbeat timeout,
    // then publishes it at its next period.
    const int timeout_ms = static_cast<int>(kHeartbeatPeriodS * (kMissed + 2) * 1000) + 1400;
    QTRY_VERIFY_WITH_TIMEOUT(model().alarm().level == ground::LinkAlarm::Level::kLost, timeout_ms);
    QTRY_VERIFY2(window().banner()->text().contains("VEHICLE"),
                 window().banner()->text().toUtf8().constData());
    start_vehicle();
    QTRY_VERIFY_WITH_TIMEOUT(links_ok(), 10000);
  }

  // CURVE: a console whose key the gateway lists is served and can take
  // control (shown as the holder); one with an unlisted key hears nothing.
  void curveKeysFromConfigAndControlAuthority() {
    const std::string dir = logs_.path().toStdString();
    std::string out;
    QCOMPARE(run_capture({test::bin("triton-keygen"), dir + "/gateway"}, &out), 0);
    out.clear();
    QCOMPARE(run_capture({test::bin("triton-keygen"), "--name", "alice", dir + "/alice"}, &out), 0);
    {
      QFile f(QString::fromStdString(dir + "/allowed_keys"));
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write(out.c_str());
    }
    out.clear();
    QCOMPARE(run_capture({test::bin("triton-keygen"), dir + "/mallory"}, &out), 0);
    const std::string tlm = endpoint(), cmdp = endpoint();
    Subprocess gw(
        {test::bin("triton-gateway"), "--set", "require_control=false", "--set",
         "vehicle_telemetry_connect=" + v_tlm_, "--set", "vehicle_command_connect=" + v_cmd_,
         "--set", "client_telemetry_bind=" + tlm, "--set", "client_command_bind=" + cmdp, "--set",
         "heartbeat.period_s=0.1", "--set", "curve_secret_key_file=" + dir + "/gateway.key",
         "--set", "curve_allowed_keys_file=" + dir + "/allowed_keys"},
        dir + "/gateway-curve.log");
    auto make = [&](const std::string& who) {
      config::GroundConfig cfg;
      cfg.set_gateway_telemetry_connect(tlm);
      cfg.set_gateway_command_connect(cmdp);
      cfg.set_issuer(who);
      cfg.set_curve_secret_key_file(dir + "/" + who + ".key");
      cfg.set_curve_server_public_key_file(dir + "/gateway.pub");
      return std::make_unique<ground::Console>(cfg);
    };
    auto alice = make("alice");
    auto mallory = make("mallory");
    QVERIFY(alice->link()->security_log()[0].find("CURVE") != std::string::npos);
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().gateway_alive(), 10000);
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().vehicle_alive(), 10000);
    QTRY_VERIFY(alice->model().authority().has_value());
    auto* request = alice->window().findChild<QPushButton*>("requestControlButton");
    QTRY_VERIFY(request->isEnabled());
    request->click();
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().in_control(), 5000);
    QCOMPARE(alice->model().authority()->holder(), std::string("alice"));
    QTRY_VERIFY(alice->window().findChild<QPushButton*>("releaseControlButton")->isEnabled());
    QVERIFY(!request->isEnabled());
    // Mallory: refused at the handshake, so no telemetry at all while alice
    // keeps hearing the gateway.
    const auto heard = alice->model().received();
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().received() > heard + 20, 5000);
    QCOMPARE(mallory->model().received(), std::uint64_t{0});
    QVERIFY(!mallory->model().gateway_alive());
    alice->window().findChild<QPushButton*>("releaseControlButton")->click();
    QTRY_VERIFY_WITH_TIMEOUT(!alice->model().in_control(), 5000);
    QCOMPARE(gw.stop(5), 0);
  }

  // A gateway that requires control and lets it lapse after 1.5 s without a command: a console
  // holding control keeps it while it runs (its keep-alive pings, no operator action), and the
  // control lapses once that console is gone (a crashed holder does not keep it).
  void controlKeptWhileTheConsoleRunsAndLapsedWhenItIsGone() {
    const std::string dir = logs_.path().toStdString();
    const std::string tlm = endpoint(), cmdp = endpoint();
    Subprocess gw(
        {test::bin("triton-gateway"), "--set", "vehicle_telemetry_connect=" + v_tlm_, "--set",
         "vehicle_command_connect=" + v_cmd_, "--set", "client_telemetry_bind=" + tlm, "--set",
         "client_command_bind=" + cmdp, "--set", "heartbeat.period_s=0.1", "--set",
         "require_control=true", "--set", "control_lapse_s=1.5"},
        dir + "/gateway-lapse.log");
    auto make = [&](const std::string& who) {
      config::GroundConfig cfg;
      cfg.set_gateway_telemetry_connect(tlm);
      cfg.set_gateway_command_connect(cmdp);
      cfg.set_issuer(who);
      return std::make_unique<ground::Console>(cfg);
    };
    auto alice = make("alice");
    auto bob = make("bob");
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().authority().has_value(), 10000);
    QVERIFY(alice->model().authority()->required());
    QCOMPARE(alice->model().authority()->lapse_s(), 1.5);
    auto* request = alice->window().findChild<QPushButton*>("requestControlButton");
    QTRY_VERIFY_WITH_TIMEOUT(request->isEnabled(), 10000);
    request->click();
    QTRY_VERIFY_WITH_TIMEOUT(alice->model().in_control(), 5000);
    int lost = 0;  // times alice's console saw itself out of control from here on
    QObject::connect(&alice->model(), &ground::ConsoleModel::authorityChanged, this,
                     [&] { lost += alice->model().in_control() ? 0 : 1; });
    auto pings = [&] {
      int n = 0;
      for (const auto& c : alice->model().commands())
        n += c.mine && c.action == "ping" && c.result == cmd::RESULT_DONE ? 1 : 0;
      return n;
    };
    // Eight keep-alives answered: 4 s, more than two lapses, with nobody pressing anything.
    QTRY_VERIFY_WITH_TIMEOUT(pings() >= 8, 10000);
    QCOMPARE(lost, 0);
    QVERIFY(alice->model().in_control());
    QTRY_COMPARE(bob->model().authority()->holder(), std::string("alice"));
    alice.reset();
    QTRY_VERIFY_WITH_TIMEOUT(bob->model().authority()->holder().empty(), 5000);
    QCOMPARE(gw.stop(5), 0);
  }

  void cleanupTestCase() {
    console_.reset();
    if (gateway_)
      gateway_->stop(3);
    if (vehicle_)
      vehicle_->stop(3);
  }
};

QTEST_MAIN(ConsoleLive)
#include "test_console_live.moc"
