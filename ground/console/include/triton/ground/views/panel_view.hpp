// PanelView: the vehicle relative to the panel (top and side views, time
// plots, USBL fixes and the navigation inputs).
#pragma once

#include <QLabel>
#include <QWidget>

#include <vector>

#include "triton/ground/console_model.hpp"
#include "triton/ground/views/panel_plane.hpp"
#include "triton/ground/views/time_plot.hpp"

namespace triton::ground {

class PanelView : public QWidget {
  Q_OBJECT
 public:
  explicit PanelView(ConsoleModel& model, QWidget* parent = nullptr);
  void refresh();

 private:
  ConsoleModel& model_;
  PanelPlane* top_;
  PanelPlane* side_;
  QLabel* fixes_;
  std::vector<TimePlot*> plots_;
};

}  // namespace triton::ground
