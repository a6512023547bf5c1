// EventsView: the event log, filtered by kind and text.
#pragma once

#include <QComboBox>
#include <QLineEdit>
#include <QTableWidget>
#include <QWidget>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

class EventsView : public QWidget {
  Q_OBJECT
 public:
  explicit EventsView(ConsoleModel& model, QWidget* parent = nullptr);
  void refresh();
  int visible_rows() const;

 private:
  void apply_filter();
  ConsoleModel& model_;
  QComboBox* kind_;
  QLineEdit* text_;
  QTableWidget* table_;
  unsigned long shown_total_ = 0;
};

}  // namespace triton::ground
