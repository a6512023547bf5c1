// ArmView: the arm's state, its error to the waypoint servoed to and the
// end-effector planes, or a notice while the vehicle sends no arm data.
#pragma once

#include <QLabel>
#include <QTableWidget>
#include <QWidget>

#include "triton/ground/console_model.hpp"
#include "triton/ground/views/arm_plane.hpp"
#include "triton/ground/views/time_plot.hpp"

namespace triton::ground {

class ArmView : public QWidget {
  Q_OBJECT
 public:
  explicit ArmView(ConsoleModel& model, QWidget* parent = nullptr);
  void refresh();
  bool showing_no_data() const;
  // Figure 11: error to the waypoint servoed to, mm, with gaps and waypoint names.
  TimePlot* error_plot() const { return error_; }

 private:
  ConsoleModel& model_;
  QLabel* no_data_;
  QWidget* content_;
  TimePlot* error_;
  QTableWidget* joints_;
  QLabel* summary_;
  ArmPlane* top_;
  ArmPlane* side_;
};

}  // namespace triton::ground
