// MissionView: phases, status, mission commands and acknowledgements.
#include "triton/ground/views/mission_view.hpp"

#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QVBoxLayout>

#include <algorithm>
#include <set>

#include "triton/phase.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

namespace {

QColor state_color(AckState s) {
  switch (s) {
    case AckState::kSent:
    case AckState::kInProgress:
      return kRowWarn;
    case AckState::kAccepted:
    case AckState::kDone:
      return kRowOk;
    case AckState::kRejected:
    case AckState::kFailed:
    case AckState::kNoAnswer:
    case AckState::kUnknown:
      return kRowAlarm;
  }
  return {};
}

// The phases of the mission in the order the brief lists them (UNDOCK once).
const std::vector<telemetry::Phase>& phase_sequence() {
  static const std::vector<telemetry::Phase> seq = {
      telemetry::PHASE_IDLE,           telemetry::PHASE_NAV_INIT,
      telemetry::PHASE_APPROACH,       telemetry::PHASE_CENTER,
      telemetry::PHASE_DOCK_APPROACH,  telemetry::PHASE_DOCK_PUSH,
      telemetry::PHASE_DETECT,         telemetry::PHASE_ARM_INIT,
      telemetry::PHASE_VALVE_TURN,     telemetry::PHASE_CONNECTOR_UNPLUG,
      telemetry::PHASE_UNDOCK,         telemetry::PHASE_REDOCK,
      telemetry::PHASE_CONNECTOR_PLUG, telemetry::PHASE_ARM_PARK,
      telemetry::PHASE_DONE,           telemetry::PHASE_ABORT,
      telemetry::PHASE_RUNNING};
  return seq;
}

}  // namespace

MissionView::MissionView(ConsoleModel& model, CommandSink sink, QWidget* parent)
    : QWidget(parent), model_(model), sink_(std::move(sink)) {
  setObjectName("missionView");
  auto* outer = new QHBoxLayout(this);

  auto* left = new QGroupBox("Phases", this);
  auto* ll = new QVBoxLayout(left);
  phases_ = new QListWidget(left);
  phases_->setObjectName("phaseList");
  phases_->setSelectionMode(QAbstractItemView::NoSelection);
  phases_->setFocusPolicy(Qt::NoFocus);
  for (auto p : phase_sequence()) {
    auto* item = new QListWidgetItem(QString::fromStdString(phase_name(p)), phases_);
    item->setData(Qt::UserRole, static_cast<int>(p));
    if (p == telemetry::PHASE_RUNNING)
      item->setHidden(true);  // the undriven executive's phase, shown only when reported
  }
  ll->addWidget(phases_);
  left->setMaximumWidth(260);
  outer->addWidget(left);

  auto* right = new QVBoxLayout;
  auto* status = new QGroupBox("Mission", this);
  auto* g = new QGridLayout(status);
  phase_ = new QLabel("-", status);
  phase_->setObjectName("currentPhase");
  QFont big = phase_->font();
  big.setPointSizeF(big.pointSizeF() * 2.0);
  big.setBold(true);
  phase_->setFont(big);
  time_in_phase_ = new QLabel("-", status);
  time_in_phase_->setObjectName("timeInPhase");
  mission_time_ = new QLabel("-", status);
  step_ = new QLabel("-", status);
  step_->setObjectName("stepIndicator");
  paused_ = new QLabel("-", status);
  controller_ = new QLabel("-", status);
  controller_->setTextFormat(Qt::RichText);
  last_event_ = new QLabel("-", status);
  last_event_->setObjectName("lastEvent");
  last_event_->setWordWrap(true);
  g->addWidget(new QLabel("Current phase", status), 0, 0);
  g->addWidget(phase_, 0, 1);
  g->addWidget(new QLabel("Time in phase", status), 1, 0);
  g->addWidget(time_in_phase_, 1, 1);
  g->addWidget(new QLabel("Mission time", status), 2, 0);
  g->addWidget(mission_time_, 2, 1);
  g->addWidget(new QLabel("Step mode", status), 3, 0);
  g->addWidget(step_, 3, 1);
  g->addWidget(new QLabel("Pause", status), 4, 0);
  g->addWidget(paused_, 4, 1);
  g->addWidget(new QLabel("Command authority", status), 5, 0);
  g->addWidget(controller_, 5, 1);
  g->addWidget(new QLabel("Last event", status), 6, 0);
  g->addWidget(last_event_, 6, 1);
  g->setColumnStretch(1, 1);
  right->addWidget(status);

  auto* controls = new QGroupBox("Commands (Abort is in the top bar, always available)", this);
  auto* cl = new QHBoxLayout(controls);
  start_ = new QPushButton("Start", controls);
  start_->setObjectName("startButton");
  pause_ = new QPushButton("Pause", controls);
  pause_->setObjectName("pauseButton");
  step_button_ = new QPushButton("Step", controls);
  step_button_->setObjectName("stepButton");
  step_mode_ = new QPushButton("Step mode on", controls);
  step_mode_->setObjectName("stepModeButton");
  request_control_ = new QPushButton("Request control", controls);
  request_control_->setObjectName("requestControlButton");
  release_control_ = new QPushButton("Release control", controls);
  release_control_->setObjectName("releaseControlButton");
  for (auto* b : {start_, pause_, step_button_, step_mode_, request_control_, release_control_}) {
    b->setMinimumHeight(36);
    cl->addWidget(b);
  }
  right->addWidget(controls);
  connect(start_, &QPushButton::clicked, this,
          [this] { command("Start", true, [](cmd::Command& c) { c.mutable_start(); }); });
  connect(pause_, &QPushButton::clicked, this, [this] {
    const bool paused = model_.mission() && model_.mission()->paused();
    if (paused)
      command("Resume", false, [](cmd::Command& c) { c.mutable_resume(); });
    else
      command("Pause", false, [](cmd::Command& c) { c.mutable_pause(); });
  });
  connect(step_button_, &QPushButton::clicked, this,
          [this] { command("Step", true, [](cmd::Command& c) { c.mutable_step(); }); });
  connect(step_mode_, &QPushButton::clicked, this, [this] {
    const bool on = model_.mission() && model_.mission()->step_mode();
    command(on ? "Step mode off" : "Step mode on", false,
            [on](cmd::Command& c) { c.mutable_set_step_mode()->set_enabled(!on); });
  });

  connect(request_control_, &QPushButton::clicked, this, [this] {
    command("Request control", false, [](cmd::Command& c) { c.mutable_request_control(); });
  });
  connect(release_control_, &QPushButton::clicked, this, [this] {
    command("Release control", false, [](cmd::Command& c) { c.mutable_release_control(); });
  });

  auto* cmds = new QGroupBox("Command acknowledgements", this);
  auto* cml = new QVBoxLayout(cmds);
  commands_ = make_table(
      {"action", "issuer", "state", "tries", "latency ms", "gateway rtt ms", "reason"}, cmds);
  commands_->setObjectName("commandTable");
  cml->addWidget(commands_);
  right->addWidget(cmds, 1);
  outer->addLayout(right, 1);

  connect(&model_, &ConsoleModel::missionChanged, this, [this] { refresh(); });
  connect(&model_, &ConsoleModel::alarmChanged, this, [this] { refresh(); });
  connect(&model_, &ConsoleModel::authorityChanged, this, [this] { refresh(); });
  connect(&model_, &ConsoleModel::commandsChanged, this, [this] { refresh_commands(); });
  refresh();
}

void MissionView::command(const QString& what, bool ask,
                          const std::function<void(cmd::Command&)>& fill) {
  if (ask) {
    const QString phase =
        model_.mission() ? QString::fromStdString(phase_name(model_.mission()->phase())) : "?";
    if (!confirm_(this, what + "?", "Send '" + what + "' to the vehicle (now in " + phase + ")?"))
      return;
  }
  sink_(fill);
}

void MissionView::refresh() {
  const auto& m = model_.mission();
  const telemetry::Phase cur = m ? m->phase() : telemetry::PHASE_UNSPECIFIED;
  std::set<int> visited;
  for (const auto& mk : model_.phase_marks())
    visited.insert(mk.phase);
  for (int i = 0; i < phases_->count(); ++i) {
    auto* item = phases_->item(i);
    const auto p = static_cast<telemetry::Phase>(item->data(Qt::UserRole).toInt());
    const bool is_cur = p == cur;
    if (p == telemetry::PHASE_RUNNING)
      item->setHidden(!is_cur);
    QFont f = item->font();
    f.setBold(is_cur);
    item->setFont(f);
    if (is_cur) {
      const QColor bg = p == telemetry::PHASE_ABORT ? colors::kAlarm : colors::kCurrent;
      item->setBackground(bg);
      item->setForeground(Qt::white);
      item->setText(QString::fromStdString(phase_name(p)) + "   \u25c0 now");
    } else {
      item->setBackground(QBrush());
      const bool seen = visited.count(p) > 0;
      item->setForeground(seen ? QBrush(colors::kMuted) : QBrush());
      item->setText(QString::fromStdString(phase_name(p)) + (seen ? "   \u2713" : ""));
    }
  }
  if (m) {
    phase_->setText(
        QString::fromStdString(phase_name(cur)) +
        (m->phase_attempt() > 1 ? QString(" (attempt %1)").arg(m->phase_attempt()) : QString()));
    phase_->setStyleSheet(cur == telemetry::PHASE_ABORT ? "color:#cf222e" : "color:#1f6feb");
    time_in_phase_->setText(num(m->time_in_phase_s(), 1) + " s");
    mission_time_->setText(num(m->mission_time_s(), 1) + " s");
    if (m->step_mode()) {
      step_->setText(m->waiting_for_step() ? "ON - waiting for Step" : "ON");
      step_->setStyleSheet(m->waiting_for_step()
                               ? "background:#d29922;color:white;font-weight:bold;padding:2px"
                               : "color:#d29922;font-weight:bold");
    } else {
      step_->setText("off");
      step_->setStyleSheet("");
    }
    if (!m->resume_blocked().empty()) {
      paused_->setText(QString("HELD, RESUME NOT POSSIBLE: %1 - Abort to leave")
                           .arg(QString::fromStdString(m->resume_blocked())));
      paused_->setStyleSheet("background:#cf222e;color:white;font-weight:bold;padding:2px");
    } else if (!m->failsafe().empty()) {
      paused_->setText(QString("LINK-LOSS FAILSAFE: %1 (the surface was silent %2 s) - Resume "
                               "when ready")
                           .arg(QString::fromStdString(m->failsafe()))
                           .arg(num(m->surface_silent_s(), 0)));
      paused_->setStyleSheet("background:#cf222e;color:white;font-weight:bold;padding:2px");
    } else {
      paused_->setText(m->paused() ? "PAUSED" : "running");
      paused_->setStyleSheet(m->paused() ? "color:#d29922;font-weight:bold" : "");
    }
    last_event_->setText(QString::fromStdString(m->last_event()));
  } else {
    phase_->setText("no mission status yet");
    phase_->setStyleSheet("color:#6e7781");
  }
  if (const auto& au = model_.authority()) {
    QString t = au->holder().empty() ? QString("nobody holds control")
                                     : QString("held by <b>%1</b>%2")
                                           .arg(QString::fromStdString(au->holder()),
                                                model_.in_control() ? " (this console)" : "");
    t += au->required() ? " &middot; control required to command" : " &middot; not required";
    controller_->setText(t);
  } else if (m && !m->controller().empty()) {
    controller_->setText(QString::fromStdString(m->controller()));
  } else {
    controller_->setText("(not reported by the gateway)");
  }
  auto apply = [&](QPushButton* b, cmd::Command::ActionCase a) {
    const Legality l = model_.legality(a);
    b->setEnabled(l.legal);
    b->setToolTip(l.legal ? QString() : QString::fromStdString(l.why));
  };
  apply(start_, cmd::Command::kStart);
  const bool paused = m && m->paused();
  pause_->setText(paused ? "Resume" : "Pause");
  apply(pause_, paused ? cmd::Command::kResume : cmd::Command::kPause);
  apply(step_button_, cmd::Command::kStep);
  apply(step_mode_, cmd::Command::kSetStepMode);
  apply(request_control_, cmd::Command::kRequestControl);
  apply(release_control_, cmd::Command::kReleaseControl);
  step_mode_->setText(m && m->step_mode() ? "Step mode off" : "Step mode on");
}

void MissionView::refresh_commands() {
  const auto& cs = model_.commands();
  const int rows = static_cast<int>(std::min<std::size_t>(cs.size(), 200));
  commands_->setRowCount(rows);
  for (int r = 0; r < rows; ++r) {
    const auto& c = cs[cs.size() - 1 - static_cast<std::size_t>(r)];  // newest first
    const QColor bg = state_color(c.state);
    set_cell(commands_, r, 0, QString::fromStdString(c.action), bg);
    set_cell(commands_, r, 1, QString::fromStdString(c.issuer), bg);
    QString st = ack_state_name(c.state);
    if (c.state == AckState::kInProgress)
      st += QString(" %1 %").arg(static_cast<int>(c.progress * 100));
    set_cell(commands_, r, 2, st, bg);
    set_cell(commands_, r, 3, c.mine ? QString::number(c.sends) : "-", bg);
    set_cell(commands_, r, 4, c.latency_s >= 0 ? num(c.latency_s * 1000, 1) : "-", bg);
    set_cell(commands_, r, 5, c.round_trip_s >= 0 ? num(c.round_trip_s * 1000, 1) : "-", bg);
    set_cell(commands_, r, 6, QString::fromStdString(c.reason), bg);
  }
  commands_->resizeColumnsToContents();
  commands_->horizontalHeader()->setStretchLastSection(true);
}

}  // namespace triton::ground
