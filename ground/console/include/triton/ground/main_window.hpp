// The console window: a top bar that is always visible (phase, link banner,
// Abort), the views as tabs, and screenshots of every view.
#pragma once

#include <QLabel>
#include <QMainWindow>
#include <QPushButton>
#include <QTabWidget>
#include <QTimer>

#include <functional>
#include <string>
#include <vector>

#include "triton/ground/console_model.hpp"
#include "triton/ground/replay.hpp"
#include "triton/ground/views.hpp"

namespace triton::ground {

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  // sink sends commands (GatewayConnection::send); wall_clock is for the
  // camera's frame-to-screen latency.
  MainWindow(ConsoleModel& model, CommandSink sink, std::function<double()> wall_clock,
             QWidget* parent = nullptr);

  // Render every view to DIR/console-<name>.png; returns the files written.
  // small: 1100 px wide (for docs/images).
  std::vector<std::string> screenshots(const std::string& dir, bool small = false);
  // Names of the views in tab order ("mission", "panel", ...).
  static std::vector<std::string> view_names();

  // Replay: the play/pause/seek/speed bar under the views.
  void add_replay_bar(Replay& replay);

  QTabWidget* tabs() const { return tabs_; }
  QPushButton* abort_button() const { return abort_; }
  QLabel* banner() const { return banner_; }
  MissionView* mission_view() const { return mission_; }
  CameraView* camera_view() const { return camera_; }
  ArmView* arm_view() const { return arm_; }
  EventsView* events_view() const { return events_; }

 private:
  void refresh_top();
  void refresh_plots();

  ConsoleModel& model_;
  CommandSink sink_;
  QLabel* phase_badge_;
  QLabel* banner_;
  QPushButton* abort_;
  QLabel* abort_state_;
  QTabWidget* tabs_;
  QWidget* central_;
  MissionView* mission_;
  PanelView* panel_;
  ArmView* arm_;
  CameraView* camera_;
  LinksView* links_;
  EventsView* events_;
  QTimer plot_timer_;
  QTimer clock_timer_;
  std::string last_abort_id_;
};

}  // namespace triton::ground
