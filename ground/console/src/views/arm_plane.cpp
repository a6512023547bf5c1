// ArmPlane: the end-effector trajectory in the arm base A, one plane.
#include "triton/ground/views/arm_plane.hpp"

#include <QPainter>
#include <QPainterPath>

#include <algorithm>

#include "triton/ground/views/common.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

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

}  // namespace triton::ground
