// TimePlot: a Qt Charts time plot of one or more series with labelled marks
// (PlotMark), such as the phase changes.
#pragma once

#include <QColor>
#include <QPointF>
#include <QString>
#include <QStringList>
#include <QVector>
#include <QtCharts/QChartView>
#include <QtCharts/QLineSeries>
#include <QtCharts/QLogValueAxis>
#include <QtCharts/QValueAxis>

#include <optional>
#include <vector>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

// A labelled vertical line on a time plot.
struct PlotMark {
  double t_s = 0;
  QString text;
  QColor color;
};

// A time plot (Qt Charts) of one or more series with the phase changes marked.
class TimePlot : public QtCharts::QChartView {
  Q_OBJECT
 public:
  TimePlot(const QString& title, const QString& unit, const QStringList& series,
           QWidget* parent = nullptr);
  // Replace the data; phase marks are drawn as labelled vertical lines.
  void set_data(const std::vector<QVector<QPointF>>& series_data,
                const std::vector<PhaseMark>& marks);
  // The same with any marks. A NaN y ends a line: the series has a gap there.
  void set_data(const std::vector<QVector<QPointF>>& series_data,
                const std::vector<PlotMark>& marks);
  // The y axis always includes `lo` (e.g. 0 for an error); default: fit the data.
  void set_y_floor(double lo) { y_floor_ = lo; }
  // A log10 y axis (errors spanning mm to decimetres): values below `smallest` are drawn at
  // it; the range is whole decades around the data.
  void set_log_y(double smallest);
  bool log_y() const { return ylog_ != nullptr; }
  void set_y_label_format(const QString& f);
  // Finite points drawn, over all series and their pieces.
  int points() const;
  // Separate lines drawn for series i (1 + gaps), 0 with no points.
  int pieces(int i) const;
  // The marks drawn by the last set_data (inside the time range).
  const std::vector<PlotMark>& marks_shown() const { return marks_shown_; }
  double y_min() const { return lo_; }
  double y_max() const { return hi_; }

 protected:
  void drawForeground(QPainter* p, const QRectF& rect) override;

 private:
  QtCharts::QLineSeries* add_line(const QPen& pen);
  std::vector<PlotMark> marks_shown_;
  double lo_ = -1, hi_ = 1;
  std::optional<double> y_floor_;
  std::vector<QtCharts::QLineSeries*> series_;
  // Pieces after the first, per series (a series with gaps).
  std::vector<std::vector<QtCharts::QLineSeries*>> extra_;
  std::vector<int> pieces_;
  std::vector<QtCharts::QLineSeries*> marks_;
  QtCharts::QValueAxis* x_;
  QtCharts::QValueAxis* y_;
  QtCharts::QLogValueAxis* ylog_ = nullptr;
  double log_smallest_ = 0.1;
};

}  // namespace triton::ground
