// PanelView: the vehicle relative to the panel.
#include "triton/ground/views/panel_view.hpp"

#include <QGridLayout>
#include <QHBoxLayout>
#include <QVBoxLayout>

#include <cmath>
#include <cstdint>

#include "triton/geometry.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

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
    d[3].push_back({s.t_s, triton::geometry::wrap_pi(s.yaw_rad - M_PI) * kRadToDeg});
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

}  // namespace triton::ground
