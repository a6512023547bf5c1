// TimePlot: a time plot with labelled marks.
#include "triton/ground/views/time_plot.hpp"

#include <QPainter>
#include <QtCharts/QChart>
#include <QtCharts/QLegendMarker>

#include <algorithm>
#include <cmath>

#include "triton/ground/views/common.hpp"
#include "triton/phase.hpp"

namespace triton::ground {

using QtCharts::QChart;
using QtCharts::QLineSeries;
using QtCharts::QValueAxis;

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

}  // namespace triton::ground
