// ArmPlane: the end-effector trajectory and waypoints in the arm base A, one
// plane (drawn in ArmView).
#pragma once

#include <QSize>
#include <QWidget>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

// End-effector trajectory in the arm base A (one plane).
class ArmPlane : public QWidget {
  Q_OBJECT
 public:
  ArmPlane(ConsoleModel& model, bool top, QWidget* parent = nullptr);
  QSize sizeHint() const override { return {400, 300}; }

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  ConsoleModel& model_;
  bool top_;
};

}  // namespace triton::ground
