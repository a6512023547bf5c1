// PanelPlane: the top or side view of the vehicle relative to the panel, in P
// (drawn in PanelView).
#pragma once

#include <QSize>
#include <QWidget>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

// Top or side view of the vehicle relative to the panel, in P.
class PanelPlane : public QWidget {
  Q_OBJECT
 public:
  enum class Plane { kTop, kSide };
  PanelPlane(ConsoleModel& model, Plane plane, QWidget* parent = nullptr);
  QSize sizeHint() const override { return {520, 300}; }

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  ConsoleModel& model_;
  Plane plane_;
};

}  // namespace triton::ground
