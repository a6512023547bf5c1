// Helpers shared by the console's views (numbers, tables, row colours, plane
// views); internal to triton_console.
#pragma once

#include <QColor>
#include <QPainter>
#include <QPointF>
#include <QRectF>
#include <QString>
#include <QStringList>
#include <QTableWidget>
#include <QWidget>

#include <algorithm>
#include <cmath>

#include "triton/ground/console_model.hpp"

namespace triton::ground::detail {

constexpr double kRadToDeg = 180.0 / M_PI;

QString num(double v, int prec = 2);

// How long ago t_s was on the model's clock ("never" for t_s < 0).
QString age(const ConsoleModel& m, double t_s);

// A read-only table with these column headers.
QTableWidget* make_table(const QStringList& headers, QWidget* parent);

// Sets a cell's text (and background if valid), creating the item if needed.
void set_cell(QTableWidget* t, int row, int col, const QString& text, const QColor& bg = QColor());

// Row backgrounds (soft, so the text stays readable).
inline const QColor kRowOk{0xda, 0xfb, 0xe1};
inline const QColor kRowWarn{0xff, 0xf8, 0xc5};
inline const QColor kRowAlarm{0xff, 0xeb, 0xe9};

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

// The metre grid of a plane view with its axis labels.
void draw_grid(QPainter& p, const Mapper& m, const QString& xlabel, const QString& ylabel);

}  // namespace triton::ground::detail
