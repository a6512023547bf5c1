// LinksView: the links, the processes' heartbeats and the navigation filter's
// inputs.
#pragma once

#include <QLabel>
#include <QTableWidget>
#include <QWidget>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

class LinksView : public QWidget {
  Q_OBJECT
 public:
  explicit LinksView(ConsoleModel& model, QWidget* parent = nullptr);
  void refresh();

 private:
  ConsoleModel& model_;
  QLabel* state_;
  QTableWidget* links_;
  QTableWidget* peers_;
  QTableWidget* sensors_;
};

}  // namespace triton::ground
