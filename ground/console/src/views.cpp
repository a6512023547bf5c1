#include "triton/ground/views.hpp"

#include <QDateTime>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QMessageBox>
#include <QPainter>
#include <QPainterPath>
#include <QVBoxLayout>
#include <QtCharts/QChart>
#include <QtCharts/QLegendMarker>

#include <algorithm>
#include <cmath>
#include <set>

#include "triton/phase.hpp"

namespace triton::ground {

using QtCharts::QChart;
using QtCharts::QLineSeries;
using QtCharts::QValueAxis;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// chi-square 2 dof, 95 %: the ellipse holds the position with 95 % probability.
constexpr double kChi2_95 = 5.991;

QString num(double v, int prec = 2) {
  return QString::number(v, 'f', prec);
}

QString age(const ConsoleModel& m, double t_s) {
  if (t_s < 0)
    return "never";
  return num(m.now_s() - t_s, 1) + " s ago";
}

QTableWidget* make_table(const QStringList& headers, QWidget* parent) {
  auto* t = new QTableWidget(0, headers.size(), parent);
  t->setHorizontalHeaderLabels(headers);
  t->verticalHeader()->setVisible(false);
  t->setEditTriggers(QAbstractItemView::NoEditTriggers);
  t->setSelectionMode(QAbstractItemView::NoSelection);
  t->horizontalHeader()->setStretchLastSection(true);
  t->setAlternatingRowColors(true);
  return t;
}

void set_cell(QTableWidget* t, int row, int col, const QString& text, const QColor& bg = QColor()) {
  auto* item = t->item(row, col);
  if (item == nullptr) {
    item = new QTableWidgetItem;
    t->setItem(row, col, item);
  }
  if (item->text() != text)
    item->setText(text);
  if (bg.isValid())
    item->setBackground(bg);
}

// Row backgrounds (soft, so the text stays readable).
const QColor kRowOk{0xda, 0xfb, 0xe1};
const QColor kRowWarn{0xff, 0xf8, 0xc5};
const QColor kRowAlarm{0xff, 0xeb, 0xe9};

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

// Maps metres to pixels for a plane view: fits [x0,x1] x [y0,y1] into rect.
struct Mapper {
  QRectF r;
  double x0, x1, y0, y1;
  bool y_down;  // true: +y is down on screen
  double scale() const { return std::min(r.width() / (x1 - x0), r.height() / (y1 - y0)); }
  // Widen the range of the axis with room to spare so the view fills r.
  void fill() {
    const double s = scale();
    const double wx = r.width() / s, wy = r.height() / s;
    const double cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    x0 = cx - wx / 2;
    x1 = cx + wx / 2;
    y0 = cy - wy / 2;
    y1 = cy + wy / 2;
  }
  QPointF operator()(double x, double y) const {
    const double s = scale();
    const double cx = r.center().x() - (x0 + x1) / 2 * s;
    const double cy = r.center().y() + (y_down ? -(y0 + y1) / 2 * s : (y0 + y1) / 2 * s);
    return {cx + x * s, y_down ? cy + y * s : cy - y * s};
  }
};

void draw_grid(QPainter& p, const Mapper& m, const QString& xlabel, const QString& ylabel) {
  p.save();
  QFont small = p.font();
  small.setPointSizeF(small.pointSizeF() * 0.85);
  p.setFont(small);
  const double step = (m.x1 - m.x0) > 8 ? 1.0 : 0.5;
  for (double x = std::ceil(m.x0 / step) * step; x <= m.x1 + 1e-9; x += step) {
    p.setPen(QPen(QColor(0xe1, 0xe4, 0xe8), 1));
    p.drawLine(m(x, m.y0), m(x, m.y1));
    p.setPen(colors::kMuted);
    p.drawText(m(x, m.y_down ? m.y1 : m.y0) + QPointF(-8, m.y_down ? -4 : 14), num(x, 1));
  }
  for (double y = std::ceil(m.y0 / step) * step; y <= m.y1 + 1e-9; y += step) {
    p.setPen(QPen(QColor(0xe1, 0xe4, 0xe8), 1));
    p.drawLine(m(m.x0, y), m(m.x1, y));
    p.setPen(colors::kMuted);
    p.drawText(m(m.x0, y) + QPointF(2, -2), num(y, 1));
  }
  p.setPen(colors::kMuted);
  const QPointF xl = m(m.x1, m.y_down ? m.y1 : m.y0);
  p.drawText(QRectF(xl.x() - 140, xl.y() - 36, 136, 16), Qt::AlignRight, xlabel);
  const QPointF yl = m(m.x0, m.y_down ? m.y0 : m.y1);
  p.drawText(QRectF(yl.x() + 30, yl.y() + 2, 200, 16), Qt::AlignLeft, ylabel);
  p.restore();
}

void draw_ellipse(QPainter& p, const Mapper& m, double cx, double cy, const Cov2& c) {
  // Eigen-decomposition of [[a b][b c]].
  const double tr = c.a + c.c, det = c.a * c.c - c.b * c.b;
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
  const double l1 = tr / 2 + disc, l2 = std::max(0.0, tr / 2 - disc);
  const double ang = 0.5 * std::atan2(2 * c.b, c.a - c.c);
  const double r1 = std::sqrt(kChi2_95 * std::max(0.0, l1)), r2 = std::sqrt(kChi2_95 * l2);
  QPainterPath path;
  for (int i = 0; i <= 64; ++i) {
    const double t = 2 * M_PI * i / 64;
    const double ex = r1 * std::cos(t), ey = r2 * std::sin(t);
    const double x = cx + ex * std::cos(ang) - ey * std::sin(ang);
    const double y = cy + ex * std::sin(ang) + ey * std::cos(ang);
    if (i == 0)
      path.moveTo(m(x, y));
    else
      path.lineTo(m(x, y));
  }
  QColor fill = colors::kCurrent;
  fill.setAlpha(40);
  p.setBrush(fill);
  p.setPen(QPen(colors::kCurrent, 1.5, Qt::DashLine));
  p.drawPath(path);
  p.setBrush(Qt::NoBrush);
}

void draw_no_data(QPainter& p, const QRect& r, const QString& text) {
  p.save();
  p.setPen(colors::kMuted);
  QFont f = p.font();
  f.setPointSizeF(f.pointSizeF() * 1.2);
  p.setFont(f);
  p.drawText(r, Qt::AlignCenter | Qt::TextWordWrap, text);
  p.restore();
}

}  // namespace

bool confirm_with_dialog(QWidget* parent, const QString& title, const QString& text) {
  QMessageBox box(QMessageBox::Question, title, text, QMessageBox::Yes | QMessageBox::Cancel,
                  parent);
  box.setObjectName("confirmDialog");
  box.setDefaultButton(QMessageBox::Cancel);
  return box.exec() == QMessageBox::Yes;
}

// ---------------------------------------------------------------- TimePlot

TimePlot::TimePlot(const QString& title, const QString& unit, const QStringList& series,
                   QWidget* parent)
    : QChartView(parent) {
  auto* chart = new QChart;
  chart->setTitle(title);
  QFont tf = chart->titleFont();
  tf.setPointSizeF(9);
  tf.setBold(true);
  chart->setTitleFont(tf);
  chart->setMargins(QMargins(4, 2, 4, 2));
  chart->legend()->setVisible(series.size() > 1);
  chart->legend()->setAlignment(Qt::AlignTop);
  x_ = new QValueAxis;
  x_->setTitleText("t, s");
  x_->setLabelFormat("%.0f");
  y_ = new QValueAxis;
  y_->setTitleText(unit);
  y_->setLabelFormat("%.2f");
  QFont af;
  af.setPointSizeF(8);
  for (auto* a : {x_, y_}) {
    a->setLabelsFont(af);
    a->setTitleFont(af);
  }
  chart->addAxis(x_, Qt::AlignBottom);
  chart->addAxis(y_, Qt::AlignLeft);
  const QColor palette[] = {colors::kCurrent, colors::kAlarm, colors::kOk};
  for (int i = 0; i < series.size(); ++i) {
    auto* s = new QLineSeries;
    s->setName(series[i]);
    s->setPen(QPen(palette[i % 3], 1.6));
    chart->addSeries(s);
    s->attachAxis(x_);
    s->attachAxis(y_);
    series_.push_back(s);
  }
  setChart(chart);
  setRenderHint(QPainter::Antialiasing);
  setMinimumHeight(150);
}

void TimePlot::drawForeground(QPainter* p, const QRectF& rect) {
  QChartView::drawForeground(p, rect);
  if (series_.empty())
    return;
  // Mark names beside their lines, rotated, at the top of the plot area.
  p->save();
  QFont f = p->font();
  f.setPointSizeF(7);
  p->setFont(f);
  double last_x = -1e9;
  for (const auto& mk : marks_shown_) {
    const QPointF top = chart()->mapToPosition(QPointF(mk.t_s, hi_), series_[0]);
    if (top.x() - last_x < 11)
      continue;  // too close to the previous label
    last_x = top.x();
    p->setPen(mk.color.isValid() ? mk.color.darker(130) : colors::kMuted.darker(130));
    p->save();
    p->translate(top.x() + 2, top.y() + 2);
    p->rotate(90);
    p->drawText(QPointF(0, 0), mk.text);
    p->restore();
  }
  p->restore();
}

QLineSeries* TimePlot::add_line(const QPen& pen) {
  auto* s = new QLineSeries;
  s->setPen(pen);
  chart()->addSeries(s);
  s->attachAxis(x_);
  if (ylog_)
    s->attachAxis(ylog_);
  else
    s->attachAxis(y_);
  return s;
}

void TimePlot::set_log_y(double smallest) {
  if (ylog_)
    return;
  log_smallest_ = smallest;
  ylog_ = new QtCharts::QLogValueAxis;
  ylog_->setBase(10);
  ylog_->setLabelFormat("%g");
  ylog_->setTitleText(y_->titleText() + " (log)");
  ylog_->setLabelsFont(y_->labelsFont());
  ylog_->setTitleFont(y_->titleFont());
  chart()->addAxis(ylog_, Qt::AlignLeft);
  for (auto* s : series_) {
    s->detachAxis(y_);
    s->attachAxis(ylog_);
  }
  chart()->removeAxis(y_);
  y_->setParent(this);  // kept for its settings, owned by the view
}

void TimePlot::set_y_label_format(const QString& f) {
  y_->setLabelFormat(f);
}

int TimePlot::points() const {
  int n = 0;
  for (auto* s : series_)
    n += s->count();
  for (const auto& e : extra_)
    for (auto* s : e)
      n += s->count();
  return n;
}

int TimePlot::pieces(int i) const {
  return i >= 0 && static_cast<std::size_t>(i) < pieces_.size() ? pieces_[i] : 0;
}

void TimePlot::set_data(const std::vector<QVector<QPointF>>& series_data,
                        const std::vector<PhaseMark>& marks) {
  std::vector<PlotMark> m;
  m.reserve(marks.size());
  for (const auto& mk : marks)
    m.push_back({mk.t_s, QString::fromStdString(phase_name(mk.phase)), QColor()});
  set_data(series_data, m);
}

void TimePlot::set_data(const std::vector<QVector<QPointF>>& series_data,
                        const std::vector<PlotMark>& marks) {
  double t0 = 0, t1 = 1, lo = 1e300, hi = -1e300;
  double gt0 = 0, gt1 = 0;  // times of the gaps
  bool any = false, any_t = false;
  extra_.resize(series_.size());
  pieces_.assign(series_.size(), 0);
  for (std::size_t i = 0; i < series_.size(); ++i) {
    // Split at NaN: the first piece in the series itself, the others in extra lines.
    std::vector<QVector<QPointF>> pieces;
    bool open = false;
    if (i < series_data.size()) {
      for (const auto& pt : series_data[i]) {
        if (!std::isfinite(pt.x()))
          continue;
        if (!std::isfinite(pt.y())) {
          open = false;  // a gap: ends the line; after the first point, its time is shown
          if (!any)
            continue;
          if (!any_t) {
            gt0 = gt1 = pt.x();
            any_t = true;
          }
          gt0 = std::min(gt0, pt.x());
          gt1 = std::max(gt1, pt.x());
          continue;
        }
        if (!open)
          pieces.emplace_back();
        open = true;
        pieces.back().push_back(ylog_ ? QPointF(pt.x(), std::max(pt.y(), log_smallest_)) : pt);
        if (!any) {
          t0 = t1 = pt.x();
          any = true;
        }
        t0 = std::min(t0, pt.x());
        t1 = std::max(t1, pt.x());
        lo = std::min(lo, pt.y());
        hi = std::max(hi, pt.y());
      }
    }
    pieces_[i] = static_cast<int>(pieces.size());
    series_[i]->replace(pieces.empty() ? QVector<QPointF>() : pieces[0]);
    for (std::size_t k = 1; k < pieces.size(); ++k) {
      if (k - 1 == extra_[i].size())
        extra_[i].push_back(add_line(series_[i]->pen()));
      extra_[i][k - 1]->replace(pieces[k]);
    }
    for (std::size_t k = pieces.empty() ? 0 : pieces.size() - 1; k < extra_[i].size(); ++k)
      extra_[i][k]->clear();
  }
  if (any && any_t) {
    t0 = std::min(t0, gt0);
    t1 = std::max(t1, gt1);
  }
  if (!any) {
    lo = y_floor_ ? *y_floor_ : -1;
    hi = y_floor_ ? *y_floor_ + 1 : 1;
  }
  if (y_floor_) {
    lo = std::min(lo, *y_floor_);
    hi = std::max(hi, *y_floor_ + 1e-9);
  }
  if (t1 - t0 < 1)
    t1 = t0 + 1;
  const double pad = std::max(0.05, (hi - lo) * 0.08);
  x_->setRange(t0, t1);
  if (ylog_) {
    // Whole decades: from the smallest value drawn to the largest.
    const double l = std::max(log_smallest_, any ? lo : log_smallest_);
    const double h = std::max(l * 10, any ? hi : l * 10);
    lo_ = std::pow(10.0, std::floor(std::log10(l) + 1e-9));
    hi_ = std::pow(10.0, std::ceil(std::log10(h) - 1e-9));
    if (hi_ <= lo_)
      hi_ = lo_ * 10;
    ylog_->setRange(lo_, hi_);
  } else {
    y_->setRange(y_floor_ && lo >= *y_floor_ ? *y_floor_ : lo - pad, hi + pad);
    y_->applyNiceNumbers();
    lo_ = y_->min();
    hi_ = y_->max();
  }
  marks_shown_.clear();
  // Marks: one vertical line each, named.
  std::size_t k = 0;
  for (const auto& mk : marks) {
    if (!any || mk.t_s < t0 || mk.t_s > t1)
      continue;
    if (k == marks_.size())
      marks_.push_back(add_line(QPen(colors::kMuted, 1, Qt::DashLine)));
    marks_[k]->setPen(QPen(mk.color.isValid() ? mk.color : colors::kMuted, 1, Qt::DashLine));
    marks_[k]->replace(QVector<QPointF>{{mk.t_s, lo_}, {mk.t_s, hi_}});
    marks_shown_.push_back(mk);
    marks_[k]->setName(mk.text);
    ++k;
  }
  for (; k < marks_.size(); ++k)
    marks_[k]->clear();
  // Only the data series in the legend.
  const auto legend_markers = chart()->legend()->markers();
  for (auto* lm : legend_markers) {
    const bool is_data = std::find(series_.begin(), series_.end(), lm->series()) != series_.end();
    lm->setVisible(is_data);
  }
}

// ------------------------------------------------------------- MissionView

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
      item->setHidden(true);  // the foundation placeholder, shown only when reported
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

// --------------------------------------------------------------- PanelPlane

PanelPlane::PanelPlane(ConsoleModel& model, Plane plane, QWidget* parent)
    : QWidget(parent), model_(model), plane_(plane) {
  setObjectName(plane == Plane::kTop ? "panelTop" : "panelSide");
  setMinimumSize(360, 220);
}

void PanelPlane::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), Qt::white);
  const bool top = plane_ == Plane::kTop;
  const auto& d = model_.config().docking();
  const double far_x = std::max(d.approach_standoff_m(), 2.0) + 0.8;
  Mapper m{QRectF(rect()).adjusted(34, 26, -10, -22), -0.6, far_x, -1.6, 1.6, !top};
  // Follow the vehicle when it is further away than the docking area.
  const auto& pe = model_.panel();
  if (pe && pe->initialised()) {
    const double vx = pe->p_p_b_m().x(), vy = top ? pe->p_p_b_m().y() : pe->p_p_b_m().z();
    m.x1 = std::max(m.x1, vx + 1.0);
    m.x0 = std::min(m.x0, vx - 1.0);
    m.y0 = std::min(m.y0, vy - 1.0);
    m.y1 = std::max(m.y1, vy + 1.0);
  }
  // ...and the newest USBL fixes.
  for (const auto& [role, fixes] : model_.usbl_fixes()) {
    if (fixes.empty())
      continue;
    const auto& f = fixes.back().fix;
    if (auto q = model_.to_panel(f.p_w_m().x(), f.p_w_m().y(), f.p_w_m().z())) {
      const double fx = (*q)[0], fy = top ? (*q)[1] : (*q)[2];
      m.x1 = std::max(m.x1, fx + 0.5);
      m.x0 = std::min(m.x0, fx - 0.5);
      m.y0 = std::min(m.y0, fy - 0.5);
      m.y1 = std::max(m.y1, fy + 0.5);
    }
  }
  // Keep the panel near the left edge when widening.
  {
    const double keep_x0 = m.x0;
    m.fill();
    const double shift = m.x0 - keep_x0;
    m.x0 -= shift;
    m.x1 -= shift;
  }
  draw_grid(p, m, top ? "x_P, m (out of the face)" : "x_P, m",
            top ? "y_P, m (top view)" : "z_P, m, down (side view)");
  p.setPen(Qt::black);
  QFont title = p.font();
  title.setBold(true);
  p.setFont(title);
  p.drawText(QRect(0, 2, width(), 20), Qt::AlignHCenter,
             top ? "Top view, panel frame P" : "Side view, panel frame P");
  p.setFont(QFont());

  // The panel face at x_P = 0 (1.2 m wide docking face, drawn to scale).
  p.setPen(QPen(colors::kPanel, 6, Qt::SolidLine, Qt::FlatCap));
  p.drawLine(m(0, -0.6), m(0, 0.6));
  p.setPen(colors::kPanel);
  p.drawText(m(0, top ? 0.6 : -0.6) + QPointF(-18, top ? -6 : -6), "panel");

  // Docking waypoints along x_P.
  const double wz = top ? 0.0 : d.dock_z_offset_m();
  struct Wp {
    double x;
    const char* name;
  };
  const Wp wps[] = {{d.approach_standoff_m(), "approach"},
                    {d.dock_far_m(), "far"},
                    {d.dock_near_m(), "near"},
                    {d.docked_x_p_m(), "docked"}};
  int wi = 0;
  for (const auto& w : wps) {
    const QPointF c = m(w.x, wz);
    const double dy = (wi++ % 2 == 0) ? 18 : -9;
    p.setPen(QPen(colors::kOk, 2));
    p.drawLine(c + QPointF(-5, -5), c + QPointF(5, 5));
    p.drawLine(c + QPointF(-5, 5), c + QPointF(5, -5));
    p.setPen(colors::kOk.darker(130));
    p.drawText(c + QPointF(-14, dy), w.name);
  }

  if (!pe || !pe->initialised()) {
    draw_no_data(p, rect().adjusted(0, 40, 0, -40),
                 pe ? "Panel estimate not initialised yet (waiting for both USBL fixes)"
                    : "No panel estimate (tlm.panel) received");
    return;
  }
  p.setClipRect(m.r.adjusted(-30, -4, 4, 4));
  // Trail of the estimate.
  const auto& hist = model_.relative_history();
  if (hist.size() > 1) {
    QPainterPath trail;
    bool first = true;
    for (const auto& s : hist) {
      const QPointF q = m(s.x_m, top ? s.y_m : s.z_m);
      if (first)
        trail.moveTo(q);
      else
        trail.lineTo(q);
      first = false;
    }
    p.setPen(QPen(colors::kMuted, 1.2));
    p.drawPath(trail);
  }
  const double vx = pe->p_p_b_m().x(), vy = top ? pe->p_p_b_m().y() : pe->p_p_b_m().z();
  if (auto cov = model_.relative_covariance())
    draw_ellipse(p, m, vx, vy, (*cov)[top ? 0 : 1]);
  // Set-point of the controller.
  if (auto sp = model_.setpoint_p_m()) {
    const QPointF c = m((*sp)[0], top ? (*sp)[1] : (*sp)[2]);
    p.setPen(QPen(colors::kWarn, 2));
    p.drawEllipse(c, 6, 6);
    p.drawText(c + QPointF(9, 18), "set-point");
  }
  // USBL fixes of the surface head (vehicle orange, panel purple), the
  // newest labelled with its age.
  for (const auto& [role, fixes] : model_.usbl_fixes()) {
    const bool veh = role == hw::TRANSPONDER_VEHICLE;
    const QColor col = veh ? QColor(0xe3, 0x6c, 0x09) : QColor(0x82, 0x50, 0xdf);
    for (std::size_t i = 0; i < fixes.size(); ++i) {
      const auto& f = fixes[i].fix;
      auto q = model_.to_panel(f.p_w_m().x(), f.p_w_m().y(), f.p_w_m().z());
      if (!q)
        continue;
      const QPointF c = m((*q)[0], top ? (*q)[1] : (*q)[2]);
      const bool newest = i + 1 == fixes.size();
      QColor fc = col;
      fc.setAlpha(newest ? 255 : 90);
      p.setPen(QPen(fc, newest ? 2 : 1));
      QPolygonF diamond;
      diamond << c + QPointF(0, -5) << c + QPointF(5, 0) << c + QPointF(0, 5) << c + QPointF(-5, 0);
      p.drawPolygon(diamond);
      if (newest) {
        const double r = f.sigma_m() * m.scale();
        p.setPen(QPen(fc, 1, Qt::DotLine));
        p.drawEllipse(c, r, r);
        p.setPen(fc);
        p.drawText(c + QPointF(7, 14), QString("USBL %1, %2 s old")
                                           .arg(veh ? "vehicle" : "panel")
                                           .arg(num(model_.now_s() - fixes[i].received_s, 1)));
      }
    }
  }
  // The vehicle: an arrow along its heading (top) or a box (side).
  const QPointF c = m(vx, vy);
  p.setPen(QPen(colors::kCurrent.darker(140), 1.5));
  p.setBrush(colors::kCurrent);
  if (top) {
    const double yaw = pe->yaw_p_b_rad();
    const double L = 0.5, W = 0.25;  // half-length and half-width of the vehicle, m
    auto body = [&](double fx, double fy) {
      return m(vx + fx * std::cos(yaw) - fy * std::sin(yaw),
               vy + fx * std::sin(yaw) + fy * std::cos(yaw));
    };
    QPolygonF poly;
    poly << body(L, 0) << body(-L, W) << body(-L * 0.6, 0) << body(-L, -W);
    p.drawPolygon(poly);
  } else {
    const double s = m.scale();
    p.drawRoundedRect(QRectF(c.x() - 0.5 * s, c.y() - 0.25 * s, 1.0 * s, 0.5 * s), 4, 4);
  }
  p.setBrush(Qt::NoBrush);
  p.setPen(colors::kCurrent.darker(150));
  p.drawText(c + QPointF(12, top ? -14 : -0.3 * m.scale() - 4),
             QString("(%1, %2) m").arg(num(vx), num(vy)));
}

// ---------------------------------------------------------------- PanelView

PanelView::PanelView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("panelView");
  auto* outer = new QVBoxLayout(this);
  auto* planes = new QHBoxLayout;
  top_ = new PanelPlane(model, PanelPlane::Plane::kTop, this);
  side_ = new PanelPlane(model, PanelPlane::Plane::kSide, this);
  planes->addWidget(top_, 1);
  planes->addWidget(side_, 1);
  outer->addLayout(planes, 3);
  fixes_ = new QLabel(this);
  fixes_->setObjectName("fixesLabel");
  fixes_->setWordWrap(true);
  outer->addWidget(fixes_);
  auto* grid = new QGridLayout;
  plots_.push_back(new TimePlot("x relative to the panel", "x_P, m", {"x"}, this));
  plots_.push_back(new TimePlot("y relative to the panel", "y_P, m", {"y"}, this));
  plots_.push_back(new TimePlot("z relative to the panel", "z_P, m", {"z"}, this));
  plots_.push_back(new TimePlot("heading relative to facing the panel", "yaw, deg", {"yaw"}, this));
  for (int i = 0; i < 4; ++i)
    grid->addWidget(plots_[static_cast<std::size_t>(i)], i / 2, i % 2);
  outer->addLayout(grid, 3);
  refresh();
}

void PanelView::refresh() {
  std::vector<QVector<QPointF>> d(4);
  for (const auto& s : model_.relative_history()) {
    d[0].push_back({s.t_s, s.x_m});
    d[1].push_back({s.t_s, s.y_m});
    d[2].push_back({s.t_s, s.z_m});
    // 0 = facing the panel (heading along -x_P), so docking does not wrap at 180 deg.
    d[3].push_back({s.t_s, std::remainder(s.yaw_rad - M_PI, 2 * M_PI) * kRadToDeg});
  }
  for (std::size_t i = 0; i < 4; ++i)
    plots_[i]->set_data({d[i]}, model_.phase_marks());
  QString text;
  auto sensor_line = [&](const char* name, const char* label) {
    std::uint64_t acc = 0, gated = 0;
    if (model_.nav_health())
      for (const auto& s : model_.nav_health()->sensors())
        if (s.sensor() == name) {
          acc = s.accepted();
          gated = s.rejected_gate();
        }
    return QString("<b>%1</b>: last %2 (%3 used, %4 gated)")
        .arg(label, age(model_, model_.last_update_s(name)))
        .arg(acc)
        .arg(gated);
  };
  for (const auto& [role, fixes] : model_.usbl_fixes()) {
    if (fixes.empty())
      continue;
    const auto& f = fixes.back();
    text += QString(
                "<b>USBL head, %1 transponder</b>: last fix %2 s ago, sigma %3 m, %4 kept "
                "&nbsp; | &nbsp; ")
                .arg(role == hw::TRANSPONDER_VEHICLE ? "vehicle" : "panel")
                .arg(num(model_.now_s() - f.received_s, 1))
                .arg(num(f.fix.sigma_m(), 2))
                .arg(fixes.size());
  }
  if (!text.isEmpty())
    text += "<br>";
  text += sensor_line("usbl_vehicle", "USBL vehicle fix") + " &nbsp; | &nbsp; " +
          sensor_line("usbl_panel", "USBL panel fix") + " &nbsp; | &nbsp; " +
          sensor_line("vision_panel", "vision update");
  if (auto cov = model_.relative_covariance()) {
    text += QString(
                "<br>95 % ellipse of the vehicle position in P (vehicle + panel covariance; "
                "cross terms not on the wire): sigma x %1 m, y %2 m, z %3 m")
                .arg(num(std::sqrt((*cov)[0].a), 3), num(std::sqrt((*cov)[0].c), 3),
                     num(std::sqrt((*cov)[1].c), 3));
  }
  if (model_.control() && !model_.control()->manoeuvre().empty())
    text += "<br>Manoeuvre: " + QString::fromStdString(model_.control()->manoeuvre());
  fixes_->setText(text);
  top_->update();
  side_->update();
}

// ----------------------------------------------------------------- ArmPlane

ArmPlane::ArmPlane(ConsoleModel& model, bool top, QWidget* parent)
    : QWidget(parent), model_(model), top_(top) {
  setMinimumSize(300, 220);
}

void ArmPlane::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), Qt::white);
  const auto& h = model_.arm_history();
  const auto& wps = model_.arm_waypoints();
  double x0 = -0.1, x1 = 0.8, y0 = -0.4, y1 = 0.6;
  auto include = [&](double x, double y) {
    x0 = std::min(x0, x - 0.05);
    x1 = std::max(x1, x + 0.05);
    y0 = std::min(y0, y - 0.05);
    y1 = std::max(y1, y + 0.05);
  };
  for (const auto& s : h)
    include(s.x_m, top_ ? s.y_m : s.z_m);
  for (const auto& w : wps)
    include(w.x_m, top_ ? w.y_m : w.z_m);
  Mapper m{QRectF(rect()).adjusted(34, 26, -10, -22), x0, x1, y0, y1, !top_};
  m.fill();
  draw_grid(p, m, "x_A, m", top_ ? "y_A, m (top)" : "z_A, m, down (side)");
  QFont title = p.font();
  title.setBold(true);
  p.setFont(title);
  p.setPen(Qt::black);
  p.drawText(QRect(0, 2, width(), 20), Qt::AlignHCenter,
             top_ ? "End-effector, arm base A, top" : "End-effector, arm base A, side");
  p.setFont(QFont());
  if (h.size() > 1) {
    QPainterPath path;
    bool first = true;
    for (const auto& s : h) {
      const QPointF q = m(s.x_m, top_ ? s.y_m : s.z_m);
      if (first)
        path.moveTo(q);
      else
        path.lineTo(q);
      first = false;
    }
    p.setPen(QPen(colors::kCurrent, 1.5));
    p.drawPath(path);
  }
  const auto& a = model_.arm();
  const bool current_wp = a && !a->waypoint_name().empty();
  // Earlier waypoints (in the plot window) small and grey; the current one green and named.
  QFont small = p.font();
  small.setPointSizeF(7);
  for (std::size_t i = 0; i < wps.size(); ++i) {
    const bool is_current = current_wp && i + 1 == wps.size();
    if (is_current)
      continue;
    const QPointF c = m(wps[i].x_m, top_ ? wps[i].y_m : wps[i].z_m);
    p.setPen(QPen(colors::kMuted, 1.2));
    p.drawLine(c + QPointF(-3, -3), c + QPointF(3, 3));
    p.drawLine(c + QPointF(-3, 3), c + QPointF(3, -3));
    p.setFont(small);
    p.drawText(c + QPointF(5, 10), QString::fromStdString(wps[i].name));
    p.setFont(QFont());
  }
  if (a) {
    const auto& e = a->t_a_e().p_m();
    const QPointF ee = m(e.x(), top_ ? e.y() : e.z());
    if (current_wp) {
      const auto& wp = a->waypoint_p_a_m();
      const QPointF c = m(wp.x(), top_ ? wp.y() : wp.z());
      p.setPen(QPen(colors::kOk, 1, Qt::DashLine));
      p.drawLine(ee, c);
      p.setPen(QPen(colors::kOk, 2.5));
      p.drawLine(c + QPointF(-6, -6), c + QPointF(6, 6));
      p.drawLine(c + QPointF(-6, 6), c + QPointF(6, -6));
      QFont b = p.font();
      b.setBold(true);
      p.setFont(b);
      p.drawText(c + QPointF(9, -7),
                 QString::fromStdString(a->waypoint_name()) +
                     QString(" (%1 mm)").arg(num(a->waypoint_error_m() * 1000, 1)));
      p.setFont(QFont());
    }
    p.setPen(QPen(colors::kCurrent, 1));
    p.setBrush(colors::kCurrent);
    p.drawEllipse(ee, 4, 4);
    p.setBrush(Qt::NoBrush);
  }
}

// ------------------------------------------------------------------ ArmView

ArmView::ArmView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("armView");
  auto* outer = new QVBoxLayout(this);
  no_data_ = new QLabel(this);
  no_data_->setObjectName("armNoData");
  no_data_->setAlignment(Qt::AlignCenter);
  no_data_->setWordWrap(true);
  no_data_->setStyleSheet(
      "color:#6e7781;font-size:16pt;border:2px dashed #d0d7de;padding:24px;background:#f6f8fa");
  no_data_->setText(
      "No arm data\n\nThe vehicle has not published arm state (tlm.arm) on this link.\n"
      "The arm views appear when it does.");
  outer->addWidget(no_data_);
  content_ = new QWidget(this);
  auto* cl = new QGridLayout(content_);
  top_ = new ArmPlane(model, true, content_);
  side_ = new ArmPlane(model, false, content_);
  cl->addWidget(top_, 0, 0);
  cl->addWidget(side_, 0, 1);
  error_ = new TimePlot("Error to the waypoint servoed to (Figure 11)", "error, mm", {"error"},
                        content_);
  error_->set_log_y(0.1);  // 0.1 mm .. the approach from decimetres
  cl->addWidget(error_, 1, 0);
  auto* right = new QVBoxLayout;
  summary_ = new QLabel(content_);
  summary_->setWordWrap(true);
  right->addWidget(summary_);
  joints_ = make_table({"joint", "q, deg", "visual-servo offset, deg"}, content_);
  right->addWidget(joints_);
  cl->addLayout(right, 1, 1);
  outer->addWidget(content_, 1);
  refresh();
}

bool ArmView::showing_no_data() const {
  return !model_.arm().has_value();
}

void ArmView::refresh() {
  const auto& a = model_.arm();
  no_data_->setVisible(!a);
  content_->setVisible(a.has_value());
  if (!a)
    return;
  // Error in mm; a gap while no waypoint is servoed to (homing, calibration, park).
  QVector<QPointF> err;
  double sq = 0, sq_wp = 0;
  int n = 0, n_wp = 0;
  const auto& hist = model_.arm_history();
  for (const auto& s : hist) {
    if (s.waypoint.empty()) {
      err.push_back({s.t_s, std::nan("")});
      continue;
    }
    err.push_back({s.t_s, s.error_m * 1000});
    sq += s.error_m * s.error_m;
    ++n;
  }
  // RMS since the current waypoint began.
  for (auto it = hist.rbegin(); it != hist.rend() && !a->waypoint_name().empty(); ++it) {
    if (it->waypoint != a->waypoint_name())
      break;
    sq_wp += it->error_m * it->error_m;
    ++n_wp;
  }
  std::vector<PlotMark> marks;
  for (const auto& w : model_.arm_waypoints())
    marks.push_back({w.t_s, QString::fromStdString(w.name), colors::kOk});
  error_->set_data({err}, marks);
  summary_->setText(
      QString("<b>Homed</b>: %1 &nbsp; <b>calibrated</b> (T_a_c from the gripper "
              "marker): %2<br><b>Waypoint</b>: %3, error %4 mm (RMS on this waypoint %5 mm, "
              "over the plot %6 mm)<br><b>Reached</b>: %7 waypoint(s)%8<br><b>Gripper</b>: "
              "%9 % open")
          .arg(a->homed() ? "yes" : "NO", a->calibrated() ? "yes" : "NO",
               a->waypoint_name().empty() ? QString("none")
                                          : QString::fromStdString(a->waypoint_name()),
               a->waypoint_name().empty() ? QString("-") : num(a->waypoint_error_m() * 1000, 1),
               n_wp > 0 ? num(std::sqrt(sq_wp / n_wp) * 1000, 1) : QString("-"),
               n > 0 ? num(std::sqrt(sq / n) * 1000, 1) : QString("-"))
          .arg(a->waypoints_reached())
          .arg(a->reached_name().empty() ? QString()
                                         : QString(", last %1 at %2 mm")
                                               .arg(QString::fromStdString(a->reached_name()),
                                                    num(a->reached_error_m() * 1000, 1)))
          .arg(num(a->gripper_opening() * 100, 0)));
  joints_->setRowCount(a->q_rad_size());
  for (int i = 0; i < a->q_rad_size(); ++i) {
    set_cell(joints_, i, 0, QString("q%1").arg(i + 1));
    set_cell(joints_, i, 1, num(a->q_rad(i) * kRadToDeg, 1));
    set_cell(joints_, i, 2,
             i < a->q_offset_rad_size() ? num(a->q_offset_rad(i) * kRadToDeg, 2) : "-");
  }
  top_->update();
  side_->update();
}

// -------------------------------------------------------------- CameraImage

CameraImage::CameraImage(ConsoleModel& model, int camera_id, QString title,
                         std::function<double()> clock, QWidget* parent)
    : QWidget(parent),
      model_(model),
      camera_id_(camera_id),
      clock_(std::move(clock)),
      title_(std::move(title)) {
  setMinimumSize(320, 240);
  setObjectName(QString("camera%1").arg(camera_id));
}

QString CameraImage::message() const {
  if (!model_.tether_up()) {
    return model_.gateway_alive()
               ? "No video on the acoustic link\n(the tether is down; camera frames travel only "
                 "on the tether)"
               : "No video: no contact with the gateway";
  }
  if (image_.isNull())
    return "No frames received from this camera (tlm.camera)";
  return {};
}

void CameraImage::clear() {
  image_ = QImage();
  painted_ = true;
  update();
}

void CameraImage::frame_arrived() {
  auto it = model_.cameras().find(camera_id_);
  if (it == model_.cameras().end())
    return;
  const auto& c = it->second;
  QImage img;
  img.loadFromData(reinterpret_cast<const uchar*>(c.jpeg.data()), static_cast<int>(c.jpeg.size()),
                   "JPG");
  if (img.isNull())
    return;
  image_ = img;
  image_stamp_s_ = c.stamp_s;
  image_received_s_ = c.received_s;
  painted_ = false;
  update();
}

void CameraImage::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(0x16, 0x1b, 0x22));
  p.setRenderHint(QPainter::Antialiasing);
  const QRect area = rect().adjusted(0, 20, 0, 0);
  p.setPen(Qt::white);
  p.drawText(QRect(6, 2, width() - 12, 18), Qt::AlignLeft | Qt::AlignVCenter, title_);
  const QString msg = message();
  if (!msg.isEmpty()) {
    const bool no_link = !model_.tether_up();
    p.setPen(no_link ? QColor(0xff, 0xb0, 0x40) : QColor(0xa0, 0xa8, 0xb0));
    QFont f = p.font();
    if (no_link) {
      f.setPointSizeF(f.pointSizeF() * 1.3);
      f.setBold(true);
    }
    p.setFont(f);
    p.drawText(area, Qt::AlignCenter | Qt::TextWordWrap, msg);
    return;
  }
  const QSize sz = image_.size().scaled(area.size(), Qt::KeepAspectRatio);
  const QRect target(area.x() + (area.width() - sz.width()) / 2,
                     area.y() + (area.height() - sz.height()) / 2, sz.width(), sz.height());
  p.drawImage(target, image_);
  drawn_ = QRectF(target);
  // Detections made on this camera's images, matched to the frame shown by stamp.
  captions_.clear();
  int row = 0;
  for (const auto& fd : model_.detections_for_frame(camera_id_, image_stamp_s_))
    draw_detection(p, fd, target, row++);
  if (!painted_) {
    painted_ = true;
    const double now = clock_();
    latencies_.push_back(now - image_stamp_s_);
    paint_delays_.push_back(now - image_received_s_);
    if (latencies_.size() > 100000) {
      latencies_.erase(latencies_.begin(), latencies_.begin() + 50000);
      paint_delays_.erase(paint_delays_.begin(), paint_delays_.begin() + 50000);
    }
  }
}

QPointF CameraImage::to_widget(double u_px, double v_px) const {
  if (image_.isNull() || drawn_.isEmpty())
    return {};
  return {drawn_.x() + u_px * drawn_.width() / image_.width(),
          drawn_.y() + v_px * drawn_.height() / image_.height()};
}

void CameraImage::draw_detection(QPainter& p, const FrameDetection& fd, const QRect& target,
                                 int row) {
  const auto& d = fd.report;
  const bool stale = std::abs(fd.age_s) > kStaleS;
  auto px = [&](const common::Pixel& q) { return to_widget(q.u_px(), q.v_px()); };
  const auto t = d.target();
  const bool panel = t == telemetry::DETECTION_TARGET_PANEL;
  const bool valve = t == telemetry::DETECTION_TARGET_VALVE;
  const QColor found_col = panel   ? QColor(0x3f, 0xe0, 0x6a)
                           : valve ? QColor(0xff, 0xd0, 0x30)
                                   : QColor(0x40, 0xe0, 0xff);
  QColor col = d.found() ? found_col : QColor(0xa0, 0xa8, 0xb0);
  if (stale)
    col.setAlpha(110);
  QFont f = p.font();
  if (d.found() && !stale) {
    if (valve) {
      // The blobs: circles at their centroids, numbered in the report's order.
      int i = 0;
      for (const auto& q : d.outline_px()) {
        const QPointF c = px(q);
        p.setPen(QPen(QColor(0, 0, 0, 160), 4));
        p.drawEllipse(c, 9, 9);
        p.setPen(QPen(col, 2));
        p.drawEllipse(c, 9, 9);
        p.drawText(c + QPointF(11, -9), QString::number(++i));
      }
    } else if (d.outline_px_size() >= 3) {
      // Panel outline or marker corners: a polygon, the first corner marked.
      QPolygonF poly;
      for (const auto& q : d.outline_px())
        poly << px(q);
      p.setPen(QPen(col, panel ? 2.5 : 2));
      p.drawPolygon(poly);
      if (!panel) {
        p.setBrush(col);
        p.drawEllipse(poly.front(), 3, 3);
        p.setBrush(Qt::NoBrush);
        QString n = QString::fromStdString(telemetry::DetectionTarget_Name(t))
                        .remove("DETECTION_TARGET_")
                        .toLower();
        p.drawText(poly.boundingRect().bottomLeft() + QPointF(0, 14), n);
      }
    } else {
      p.setPen(QPen(col, 2));
      for (const auto& q : d.outline_px())
        p.drawEllipse(px(q), 6, 6);
    }
    // The object frame: x red, y green, z blue, from the projected origin.
    if (d.axes_px_size() >= 4) {
      const QPointF o = px(d.axes_px(0));
      const QColor axis[3] = {QColor(0xff, 0x20, 0x20), QColor(0x20, 0xff, 0x20),
                              QColor(0x30, 0x60, 0xff)};
      const char* names[3] = {"x", "y", "z"};
      for (int k = 0; k < 3; ++k) {
        const QPointF tip = px(d.axes_px(k + 1));
        p.setPen(QPen(axis[k], 3, Qt::SolidLine, Qt::RoundCap));
        p.drawLine(o, tip);
        p.drawText(tip + QPointF(3, -3), names[k]);
      }
    }
  }
  QString name = QString::fromStdString(telemetry::DetectionTarget_Name(t))
                     .remove("DETECTION_TARGET_")
                     .toLower()
                     .replace('_', ' ');
  // Valve: rigid-fit residual in m; the others: reprojection in px.
  const QString residual =
      valve ? num(d.residual() * 1000, 1) + " mm" : num(d.residual(), 2) + " px";
  const QString age = QString("age %1 s").arg(num(fd.age_s, 2));
  QString label =
      d.found()
          ? QString("%1: found, %2 %3, res %4, %5")
                .arg(name)
                .arg(d.inliers())
                .arg(valve ? "points used" : "inliers", residual, age)
          : QString("%1: not found%2, %3")
                .arg(name,
                     d.detail().empty() ? QString() : " - " + QString::fromStdString(d.detail()),
                     age);
  if (stale)
    label += " - stale, not drawn";
  captions_ << label;
  f.setPointSizeF(std::max(6.5, f.pointSizeF() * 0.85));
  p.setFont(f);
  const QFontMetrics fm(f);
  const int w = std::min(target.width() - 8, fm.horizontalAdvance(label) + 10);
  const QRect box(target.x() + 4, target.y() + 4 + row * 18, w, 17);
  p.fillRect(box, QColor(0, 0, 0, 150));
  p.setPen(col);
  p.drawText(box.adjusted(4, 0, -2, 0), Qt::AlignVCenter | Qt::TextSingleLine,
             fm.elidedText(label, Qt::ElideRight, w - 6));
  p.setFont(QFont());
}

// --------------------------------------------------------------- CameraView

CameraView::CameraView(ConsoleModel& model, std::function<double()> wall_clock, QWidget* parent)
    : QWidget(parent), model_(model) {
  setObjectName("cameraView");
  auto* outer = new QGridLayout(this);
  front_ = new CameraImage(model, common::CAMERA_FRONT, "Front camera (docking)", wall_clock, this);
  left_ = new CameraImage(model, common::CAMERA_STEREO_LEFT, "Down-looking stereo, left",
                          wall_clock, this);
  right_ = new CameraImage(model, common::CAMERA_STEREO_RIGHT, "Down-looking stereo, right",
                           wall_clock, this);
  outer->addWidget(front_, 0, 0, 2, 1);
  outer->addWidget(left_, 0, 1);
  outer->addWidget(right_, 1, 1);
  outer->setColumnStretch(0, 3);
  outer->setColumnStretch(1, 2);
  stats_ = new QLabel(this);
  stats_->setObjectName("cameraStats");
  stats_->setWordWrap(true);
  outer->addWidget(stats_, 2, 0, 1, 2);
  connect(&model_, &ConsoleModel::cameraFrame, this, [this](int id) {
    if (id == common::CAMERA_FRONT)
      front_->frame_arrived();
    else if (id == common::CAMERA_STEREO_LEFT)
      left_->frame_arrived();
    else if (id == common::CAMERA_STEREO_RIGHT)
      right_->frame_arrived();
  });
  connect(&model_, &ConsoleModel::detectionChanged, this, [this] {
    for (auto* c : {front_, left_, right_})
      c->update();
  });
  connect(&model_, &ConsoleModel::modelReset, this, [this] {
    for (auto* c : {front_, left_, right_})
      c->clear();
  });
  connect(&model_, &ConsoleModel::alarmChanged, this, [this] {
    front_->update();
    left_->update();
    right_->update();
  });
  refresh();
}

void CameraView::refresh() {
  QString s;
  for (int id : {common::CAMERA_FRONT, common::CAMERA_STEREO_LEFT, common::CAMERA_STEREO_RIGHT}) {
    auto it = model_.cameras().find(id);
    const QString name =
        QString::fromStdString(common::CameraId_Name(static_cast<common::CameraId>(id)))
            .remove("CAMERA_")
            .toLower();
    if (it == model_.cameras().end()) {
      s += QString("<b>%1</b>: no frames &nbsp; ").arg(name);
      continue;
    }
    const double lat = it->second.received_s - it->second.stamp_s;
    s += QString("<b>%1</b>: %2 Hz, %3x%4, latency %5 &nbsp; ")
             .arg(name, num(model_.frame_rate_hz(id), 1))
             .arg(it->second.width_px)
             .arg(it->second.height_px)
             .arg(lat >= 0 && lat < 60 ? num(lat * 1000, 1) + " ms"
                                       : QString("n/a (vehicle on simulated clock)"));
  }
  // Console side of the latency (receive -> painted), whatever clock the vehicle runs on.
  const auto& d = front_->paint_delays_s();
  if (!d.empty()) {
    std::vector<double> last(d.end() - static_cast<long>(std::min<std::size_t>(d.size(), 100)),
                             d.end());
    std::sort(last.begin(), last.end());
    s += QString(
             "<br>front camera in the console, received -> painted (last %1 frames): "
             "median %2 ms, max %3 ms")
             .arg(last.size())
             .arg(num(last[last.size() / 2] * 1000, 1), num(last.back() * 1000, 1));
  }
  stats_->setText(s);
}

// ---------------------------------------------------------------- LinksView

LinksView::LinksView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("linksView");
  auto* outer = new QVBoxLayout(this);
  state_ = new QLabel(this);
  state_->setObjectName("linksState");
  state_->setWordWrap(true);
  outer->addWidget(state_);
  auto* lg = new QGroupBox("Links (from the gateway)", this);
  auto* ll = new QVBoxLayout(lg);
  links_ =
      make_table({"link", "state", "last heard", "latency ms", "queue", "delivered", "failed"}, lg);
  links_->setObjectName("linksTable");
  ll->addWidget(links_);
  outer->addWidget(lg);
  auto* pg = new QGroupBox("Processes (heartbeats)", this);
  auto* pl = new QVBoxLayout(pg);
  peers_ =
      make_table({"process", "alive", "state", "last heard", "period s", "uptime s", "detail"}, pg);
  peers_->setObjectName("peersTable");
  pl->addWidget(peers_);
  outer->addWidget(pg);
  auto* sg = new QGroupBox("Navigation filter inputs (tlm.nav_health)", this);
  auto* sl = new QVBoxLayout(sg);
  sensors_ = make_table({"sensor", "used", "gated", "stale", "invalid", "out of order", "future",
                         "repeated", "last NIS", "last update"},
                        sg);
  sl->addWidget(sensors_);
  outer->addWidget(sg);
  connect(&model_, &ConsoleModel::linksChanged, this, [this] { refresh(); });
  refresh();
}

void LinksView::refresh() {
  const LinkAlarm a = model_.alarm();
  const QString style = a.level == LinkAlarm::Level::kLost
                            ? "background:#cf222e;color:white;font-weight:bold;padding:6px"
                            : (a.level == LinkAlarm::Level::kDegraded
                                   ? "background:#d29922;color:white;font-weight:bold;padding:6px"
                                   : "background:#2ea043;color:white;font-weight:bold;padding:6px");
  state_->setStyleSheet(style);
  QString text =
      a.level == LinkAlarm::Level::kOk ? QString("All links OK") : QString::fromStdString(a.text);
  if (model_.links())
    text += QString("   |   surface clients on the gateway: %1").arg(model_.links()->clients());
  state_->setText(text);
  const bool gw = model_.gateway_alive();
  if (const auto& l = model_.links()) {
    links_->setRowCount(l->links_size());
    for (int i = 0; i < l->links_size(); ++i) {
      const auto& k = l->links(i);
      const bool up = gw && k.up();
      const QColor bg = up ? kRowOk : kRowAlarm;
      set_cell(links_, i, 0, QString::fromStdString(k.name()), bg);
      set_cell(links_, i, 1, up ? "UP" : (gw ? "DOWN" : "UNKNOWN (gateway silent)"), bg);
      // last_heard_s is on the gateway's wall clock, like the console's.
      set_cell(links_, i, 2, k.last_heard_s() > 0 ? age(model_, k.last_heard_s()) : "never", bg);
      set_cell(links_, i, 3, num(k.latency_s() * 1000, 1), bg);
      set_cell(links_, i, 4, QString::number(k.queue_depth()), bg);
      set_cell(links_, i, 5, QString::number(k.delivered()), bg);
      set_cell(links_, i, 6, QString::number(k.failed()), bg);
    }
  } else {
    links_->setRowCount(0);
  }
  const auto peers = model_.peers();
  peers_->setRowCount(static_cast<int>(peers.size()));
  for (std::size_t i = 0; i < peers.size(); ++i) {
    const auto& p = peers[i];
    const int r = static_cast<int>(i);
    const QColor bg = p.alive ? kRowOk : kRowAlarm;
    set_cell(peers_, r, 0, QString::fromStdString(p.name), bg);
    set_cell(peers_, r, 1, p.alive ? "alive" : "LOST", bg);
    set_cell(peers_, r, 2,
             QString::fromStdString(telemetry::Heartbeat::State_Name(p.state)).remove("STATE_"),
             bg);
    set_cell(peers_, r, 3, age(model_, p.last_heard_s), bg);
    set_cell(peers_, r, 4, num(p.period_s, 2), bg);
    set_cell(peers_, r, 5, num(p.uptime_s, 0), bg);
    set_cell(peers_, r, 6, QString::fromStdString(p.detail), bg);
  }
  if (const auto& h = model_.nav_health()) {
    sensors_->setRowCount(h->sensors_size());
    for (int i = 0; i < h->sensors_size(); ++i) {
      const auto& s = h->sensors(i);
      set_cell(sensors_, i, 0, QString::fromStdString(s.sensor()));
      set_cell(sensors_, i, 1, QString::number(s.accepted()));
      set_cell(sensors_, i, 2, QString::number(s.rejected_gate()));
      set_cell(sensors_, i, 3, QString::number(s.stale()));
      set_cell(sensors_, i, 4, QString::number(s.invalid()));
      set_cell(sensors_, i, 5, QString::number(s.out_of_order()));
      set_cell(sensors_, i, 6, QString::number(s.future()));
      set_cell(sensors_, i, 7, QString::number(s.repeated()));
      set_cell(sensors_, i, 8, num(s.last_nis(), 2));
      set_cell(sensors_, i, 9, age(model_, model_.last_update_s(s.sensor())));
    }
  }
  for (auto* t : {links_, peers_, sensors_}) {
    t->resizeColumnsToContents();
    t->horizontalHeader()->setStretchLastSection(true);
  }
}

// --------------------------------------------------------------- EventsView

EventsView::EventsView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("eventsView");
  auto* outer = new QVBoxLayout(this);
  auto* bar = new QHBoxLayout;
  bar->addWidget(new QLabel("Show", this));
  kind_ = new QComboBox(this);
  kind_->setObjectName("eventKind");
  kind_->addItems({"all", "phase", "mission", "command", "link", "process", "detection"});
  bar->addWidget(kind_);
  bar->addWidget(new QLabel("containing", this));
  text_ = new QLineEdit(this);
  text_->setObjectName("eventText");
  text_->setPlaceholderText("filter text");
  bar->addWidget(text_, 1);
  outer->addLayout(bar);
  table_ = make_table({"time (UTC)", "kind", "event"}, this);
  table_->setObjectName("eventTable");
  table_->setColumnWidth(0, 130);
  table_->setColumnWidth(1, 95);
  outer->addWidget(table_, 1);
  connect(kind_, &QComboBox::currentTextChanged, this, [this] { apply_filter(); });
  connect(text_, &QLineEdit::textChanged, this, [this] { apply_filter(); });
  connect(&model_, &ConsoleModel::eventAdded, this, [this] { refresh(); });
  connect(&model_, &ConsoleModel::modelReset, this, [this] {
    table_->setRowCount(0);
    shown_total_ = 0;
    refresh();
  });
  refresh();
}

void EventsView::refresh() {
  const auto& ev = model_.events();
  const unsigned long total = model_.events_total();
  if (total == shown_total_)
    return;
  const unsigned long fresh = std::min<unsigned long>(total - shown_total_, ev.size());
  for (std::size_t i = ev.size() - fresh; i < ev.size(); ++i) {
    const auto& e = ev[i];
    const int r = table_->rowCount();
    table_->insertRow(r);
    const QDateTime t = QDateTime::fromMSecsSinceEpoch(static_cast<qint64>(e.t_s * 1000), Qt::UTC);
    set_cell(table_, r, 0, t.toString("HH:mm:ss.zzz"));
    set_cell(table_, r, 1, QString::fromStdString(e.kind));
    set_cell(table_, r, 2, QString::fromStdString(e.text));
    const bool bad =
        e.text.find("DOWN") != std::string::npos || e.text.find("LOST") != std::string::npos ||
        e.text.find("lost") != std::string::npos || e.text.find("NO ") != std::string::npos;
    if ((e.kind == "link" || e.kind == "process" || e.kind == "command") && bad)
      for (int c = 0; c < 3; ++c)
        table_->item(r, c)->setForeground(colors::kAlarm);
  }
  while (table_->rowCount() > static_cast<int>(model_.config().max_events()))
    table_->removeRow(0);
  shown_total_ = total;
  apply_filter();
  table_->scrollToBottom();
}

void EventsView::apply_filter() {
  const QString kind = kind_->currentText();
  const QString text = text_->text();
  for (int r = 0; r < table_->rowCount(); ++r) {
    const bool k = kind == "all" || table_->item(r, 1)->text() == kind;
    const bool t = text.isEmpty() || table_->item(r, 2)->text().contains(text, Qt::CaseInsensitive);
    table_->setRowHidden(r, !(k && t));
  }
}

int EventsView::visible_rows() const {
  int n = 0;
  for (int r = 0; r < table_->rowCount(); ++r)
    n += table_->isRowHidden(r) ? 0 : 1;
  return n;
}

}  // namespace triton::ground
