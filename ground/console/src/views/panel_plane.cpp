// PanelPlane: the top or side view of the vehicle relative to the panel.
#include "triton/ground/views/panel_plane.hpp"

#include <QPainter>
#include <QPainterPath>

#include <algorithm>
#include <cmath>

#include "triton/ground/views/common.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

namespace {

// chi-square 2 dof, 95 %: the ellipse holds the position with 95 % probability.
constexpr double kChi2_95 = 5.991;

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

}  // namespace triton::ground
