#include "triton/ground/main_window.hpp"

#include <QApplication>
#include <QDir>
#include <QHBoxLayout>
#include <QStatusBar>
#include <QVBoxLayout>

#include "triton/phase.hpp"

namespace triton::ground {

MainWindow::MainWindow(ConsoleModel& model, CommandSink sink, std::function<double()> wall_clock,
                       QWidget* parent)
    : QMainWindow(parent), model_(model), sink_(std::move(sink)) {
  setWindowTitle("TRITON supervisor console");
  auto* central = new QWidget(this);
  central_ = central;
  auto* outer = new QVBoxLayout(central);
  outer->setContentsMargins(6, 6, 6, 6);

  // Top bar: phase, link banner, Abort. Visible whatever tab is shown.
  auto* bar = new QHBoxLayout;
  phase_badge_ = new QLabel(central);
  phase_badge_->setObjectName("phaseBadge");
  phase_badge_->setMinimumWidth(220);
  phase_badge_->setAlignment(Qt::AlignCenter);
  bar->addWidget(phase_badge_);
  banner_ = new QLabel(central);
  banner_->setObjectName("linkBanner");
  banner_->setAlignment(Qt::AlignCenter);
  banner_->setWordWrap(true);
  bar->addWidget(banner_, 1);
  auto* abort_box = new QVBoxLayout;
  abort_ = new QPushButton("ABORT", central);
  abort_->setObjectName("abortButton");
  abort_->setToolTip(
      "Abort the mission: release, park the arm, reverse thrust, back off, hold. "
      "Never asks for confirmation.");
  abort_->setMinimumSize(150, 48);
  abort_->setStyleSheet(
      "QPushButton{background:#cf222e;color:white;font-weight:bold;font-size:16pt;"
      "border-radius:6px}QPushButton:pressed{background:#a40e26}");
  abort_box->addWidget(abort_);
  abort_state_ = new QLabel(central);
  abort_state_->setObjectName("abortState");
  abort_state_->setAlignment(Qt::AlignCenter);
  abort_box->addWidget(abort_state_);
  bar->addLayout(abort_box);
  outer->addLayout(bar);
  // Abort: no confirmation, always enabled (the vehicle decides; its ack is shown).
  connect(abort_, &QPushButton::clicked, this, [this] {
    last_abort_id_ = sink_([](cmd::Command& c) { c.mutable_abort(); });
    refresh_top();
  });

  tabs_ = new QTabWidget(central);
  tabs_->setObjectName("views");
  mission_ = new MissionView(model_, sink_, tabs_);
  panel_ = new PanelView(model_, tabs_);
  arm_ = new ArmView(model_, tabs_);
  camera_ = new CameraView(model_, std::move(wall_clock), tabs_);
  links_ = new LinksView(model_, tabs_);
  events_ = new EventsView(model_, tabs_);
  tabs_->addTab(mission_, "Mission");
  tabs_->addTab(panel_, "Panel && vehicle");
  tabs_->addTab(arm_, "Arm");
  tabs_->addTab(camera_, "Cameras");
  tabs_->addTab(links_, "Links && health");
  tabs_->addTab(events_, "Events");
  outer->addWidget(tabs_, 1);
  setCentralWidget(central);

  connect(&model_, &ConsoleModel::missionChanged, this, [this] { refresh_top(); });
  connect(&model_, &ConsoleModel::alarmChanged, this, [this] { refresh_top(); });
  connect(&model_, &ConsoleModel::linksChanged, this, [this] { refresh_top(); });
  connect(&model_, &ConsoleModel::commandsChanged, this, [this] { refresh_top(); });
  connect(&model_, &ConsoleModel::modelReset, this, [this] {
    last_abort_id_.clear();
    refresh_plots();
  });
  connect(&plot_timer_, &QTimer::timeout, this, [this] { refresh_plots(); });
  plot_timer_.start(static_cast<int>(1000.0 / model_.config().plot_rate_hz()));
  connect(tabs_, &QTabWidget::currentChanged, this, [this] { refresh_plots(); });
  refresh_top();
  resize(1500, 960);
}

void MainWindow::add_replay_bar(Replay& replay) {
  auto* bar = new ReplayBar(replay, central_);
  static_cast<QVBoxLayout*>(central_->layout())->addWidget(bar);
}

std::vector<std::string> MainWindow::view_names() {
  return {"mission", "panel", "arm", "cameras", "links", "events"};
}

void MainWindow::refresh_top() {
  const auto& m = model_.mission();
  if (m) {
    const bool abort = m->phase() == telemetry::PHASE_ABORT;
    phase_badge_->setText(
        QString("<span style='font-size:9pt'>PHASE</span><br>%1%2")
            .arg(QString::fromStdString(phase_name(m->phase())),
                 m->paused() ? " (PAUSED)" : (m->waiting_for_step() ? " (STEP?)" : "")));
    phase_badge_->setStyleSheet(QString("background:%1;color:white;font-weight:bold;"
                                        "font-size:15pt;border-radius:6px;padding:4px")
                                    .arg(abort ? "#cf222e" : "#1f6feb"));
  } else {
    phase_badge_->setText("PHASE<br>unknown");
    phase_badge_->setStyleSheet(
        "background:#6e7781;color:white;font-weight:bold;font-size:15pt;border-radius:6px;"
        "padding:4px");
  }
  const LinkAlarm a = model_.alarm();
  switch (a.level) {
    case LinkAlarm::Level::kLost:
      banner_->setText(QString::fromStdString(a.text));
      banner_->setStyleSheet(
          "background:#cf222e;color:white;font-weight:bold;font-size:15pt;"
          "border-radius:6px;padding:6px");
      break;
    case LinkAlarm::Level::kDegraded:
      banner_->setText(QString::fromStdString(a.text));
      banner_->setStyleSheet(
          "background:#d29922;color:white;font-weight:bold;font-size:13pt;"
          "border-radius:6px;padding:6px");
      break;
    case LinkAlarm::Level::kOk: {
      QString t = "Links OK";
      for (const auto& p : model_.peers())
        t += QString(" \u00b7 %1 %2").arg(QString::fromStdString(p.name), p.alive ? "up" : "lost");
      if (model_.links())
        for (const auto& k : model_.links()->links())
          t += QString(" \u00b7 %1 %2 ms")
                   .arg(QString::fromStdString(k.name()))
                   .arg(k.latency_s() * 1000, 0, 'f', 1);
      banner_->setText(t);
      banner_->setStyleSheet(
          "background:#dafbe1;color:#116329;font-size:11pt;"
          "border-radius:6px;padding:6px");
      break;
    }
  }
  abort_->setEnabled(model_.read_only().empty());
  abort_->setToolTip(model_.read_only().empty()
                         ? "Abort the mission: release, park the arm, reverse thrust, back off, "
                           "hold. Never asks for confirmation."
                         : QString::fromStdString(model_.read_only()));
  if (!model_.read_only().empty()) {
    abort_state_->setText("replay: no commands");
  } else if (!last_abort_id_.empty()) {
    if (const auto* c = model_.command(last_abort_id_)) {
      abort_state_->setText(QString("abort: %1").arg(ack_state_name(c->state)));
      abort_state_->setToolTip(QString::fromStdString(c->reason));
    }
  } else {
    abort_state_->setText("never asks to confirm");
  }
  statusBar()->showMessage(
      QString("telemetry messages %1 (malformed %2) \u00b7 issuer '%3' "
              "\u00b7 %4")
          .arg(model_.received())
          .arg(model_.malformed())
          .arg(
              QString::fromStdString(model_.config().issuer()),
              model_.read_only().empty()
                  ? QString::fromStdString("gateway " + model_.config().gateway_telemetry_connect())
                  : QString("replay")));
}

void MainWindow::refresh_plots() {
  // Only the visible view repaints its plots (CPU); the mission view's
  // times tick with the status messages.
  QWidget* w = tabs_->currentWidget();
  if (w == panel_)
    panel_->refresh();
  else if (w == arm_)
    arm_->refresh();
  else if (w == camera_)
    camera_->refresh();
  else if (w == links_)
    links_->refresh();
  if (model_.alarm().level != LinkAlarm::Level::kOk)
    refresh_top();  // "last heard N s ago" keeps counting
}

std::vector<std::string> MainWindow::screenshots(const std::string& dir, bool small) {
  QDir().mkpath(QString::fromStdString(dir));
  std::vector<std::string> out;
  const auto names = view_names();
  const int was = tabs_->currentIndex();
  resize(1500, 960);
  for (int i = 0; i < tabs_->count() && i < static_cast<int>(names.size()); ++i) {
    tabs_->setCurrentIndex(i);
    panel_->refresh();
    arm_->refresh();
    camera_->refresh();
    links_->refresh();
    events_->refresh();
    refresh_top();
    QApplication::processEvents();
    QImage img = grab().toImage();
    if (small) {
      // For docs: 1100 px wide.
      img = img.scaledToWidth(1100, Qt::SmoothTransformation);
    }
    const std::string path = dir + "/console-" + names[static_cast<std::size_t>(i)] + ".png";
    if (img.save(QString::fromStdString(path), "PNG"))
      out.push_back(path);
  }
  tabs_->setCurrentIndex(was);
  return out;
}

}  // namespace triton::ground
