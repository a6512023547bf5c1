// Helpers shared by the console's views (see view_util.hpp).
#include "view_util.hpp"

#include <QHeaderView>

#include "triton/ground/views/common.hpp"

namespace triton::ground::detail {

QString num(double v, int prec) {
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

void set_cell(QTableWidget* t, int row, int col, const QString& text, const QColor& bg) {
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

}  // namespace triton::ground::detail
