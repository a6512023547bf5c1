// MissionView: the mission's phases and status, the mission commands and
// their acknowledgements.
#pragma once

#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QTableWidget>
#include <QWidget>

#include <functional>

#include "triton/ground/console_model.hpp"
#include "triton/ground/views/common.hpp"

namespace triton::ground {

class MissionView : public QWidget {
  Q_OBJECT
 public:
  MissionView(ConsoleModel& model, CommandSink sink, QWidget* parent = nullptr);
  void set_confirmer(Confirmer c) { confirm_ = std::move(c); }
  void refresh();

 private:
  void refresh_commands();
  void command(const QString& what, bool ask, const std::function<void(cmd::Command&)>& fill);

  ConsoleModel& model_;
  CommandSink sink_;
  Confirmer confirm_ = confirm_with_dialog;
  QListWidget* phases_;
  QLabel* phase_;
  QLabel* time_in_phase_;
  QLabel* mission_time_;
  QLabel* step_;
  QLabel* paused_;
  QLabel* controller_;
  QLabel* last_event_;
  QPushButton* start_;
  QPushButton* pause_;
  QPushButton* step_button_;
  QPushButton* step_mode_;
  QPushButton* request_control_;
  QPushButton* release_control_;
  QTableWidget* commands_;
};

}  // namespace triton::ground
