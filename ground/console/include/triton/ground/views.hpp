// The console's views. Each reads the ConsoleModel and repaints on its
// signals (plots at most plot_rate_hz). Commands go through a CommandSink so
// the views do not own sockets.
#pragma once

#include <QCheckBox>
#include <QComboBox>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPushButton>
#include <QTableWidget>
#include <QTimer>
#include <QWidget>
#include <QtCharts/QChartView>
#include <QtCharts/QLineSeries>
#include <QtCharts/QLogValueAxis>
#include <QtCharts/QValueAxis>

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

// Sends a command whose action the function sets; returns its id or "".
using CommandSink = std::function<std::string(const std::function<void(cmd::Command&)>&)>;
// Asks the operator to confirm; true = go. Default: a modal QMessageBox.
using Confirmer = std::function<bool(QWidget* parent, const QString& title, const QString& text)>;
bool confirm_with_dialog(QWidget* parent, const QString& title, const QString& text);

// Colours shared by the views (one palette: phases, states, alarms).
namespace colors {
inline const QColor kCurrent{0x1f, 0x6f, 0xeb};  // current phase, estimate
inline const QColor kOk{0x2e, 0xa0, 0x43};
inline const QColor kWarn{0xd2, 0x99, 0x22};
inline const QColor kAlarm{0xcf, 0x22, 0x2e};
inline const QColor kMuted{0x6e, 0x77, 0x81};
inline const QColor kPanel{0x24, 0x29, 0x2f};
}  // namespace colors

// A labelled vertical line on a time plot.
struct PlotMark {
  double t_s = 0;
  QString text;
  QColor color;
};

// A time plot (Qt Charts) of one or more series with the phase changes marked.
class TimePlot : public QtCharts::QChartView {
  Q_OBJECT
 public:
  TimePlot(const QString& title, const QString& unit, const QStringList& series,
           QWidget* parent = nullptr);
  // Replace the data; phase marks are drawn as labelled vertical lines.
  void set_data(const std::vector<QVector<QPointF>>& series_data,
                const std::vector<PhaseMark>& marks);
  // The same with any marks. A NaN y ends a line: the series has a gap there.
  void set_data(const std::vector<QVector<QPointF>>& series_data,
                const std::vector<PlotMark>& marks);
  // The y axis always includes `lo` (e.g. 0 for an error); default: fit the data.
  void set_y_floor(double lo) { y_floor_ = lo; }
  // A log10 y axis (errors spanning mm to decimetres): values below `smallest` are drawn at
  // it; the range is whole decades around the data.
  void set_log_y(double smallest);
  bool log_y() const { return ylog_ != nullptr; }
  void set_y_label_format(const QString& f);
  // Finite points drawn, over all series and their pieces.
  int points() const;
  // Separate lines drawn for series i (1 + gaps), 0 with no points.
  int pieces(int i) const;
  // The marks drawn by the last set_data (inside the time range).
  const std::vector<PlotMark>& marks_shown() const { return marks_shown_; }
  double y_min() const { return lo_; }
  double y_max() const { return hi_; }

 protected:
  void drawForeground(QPainter* p, const QRectF& rect) override;

 private:
  QtCharts::QLineSeries* add_line(const QPen& pen);
  std::vector<PlotMark> marks_shown_;
  double lo_ = -1, hi_ = 1;
  std::optional<double> y_floor_;
  std::vector<QtCharts::QLineSeries*> series_;
  // Pieces after the first, per series (a series with gaps).
  std::vector<std::vector<QtCharts::QLineSeries*>> extra_;
  std::vector<int> pieces_;
  std::vector<QtCharts::QLineSeries*> marks_;
  QtCharts::QValueAxis* x_;
  QtCharts::QValueAxis* y_;
  QtCharts::QLogValueAxis* ylog_ = nullptr;
  double log_smallest_ = 0.1;
};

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

// One camera image with its detection overlay.
class CameraImage : public QWidget {
  Q_OBJECT
 public:
  CameraImage(ConsoleModel& model, int camera_id, QString title, std::function<double()> clock,
              QWidget* parent = nullptr);
  QSize sizeHint() const override { return {640, 480}; }
  // Console wall time at which each new frame was first painted minus its
  // exposure stamp, s (frame-to-screen latency; the bench reads it).
  const std::vector<double>& latencies_s() const { return latencies_; }
  const std::vector<double>& paint_delays_s() const { return paint_delays_; }
  // What the view says instead of an image ("" when it shows one).
  QString message() const;
  // A detection older (or newer) than this relative to the frame shown is
  // stale: its caption says so, faded, and nothing is drawn over the image.
  static constexpr double kStaleS = 1.0;
  // Where an image pixel is drawn in this widget (from the last paint).
  QPointF to_widget(double u_px, double v_px) const;
  // The captions of the last paint, one per detection shown.
  const QStringList& captions() const { return captions_; }
  // Exposure stamp of the frame shown, s (vehicle clock).
  double image_stamp_s() const { return image_stamp_s_; }
  void frame_arrived();
  void clear();

 protected:
  void paintEvent(QPaintEvent*) override;

 private:
  ConsoleModel& model_;
  int camera_id_;
  std::function<double()> clock_;
  QString title_;
  void draw_detection(QPainter& p, const FrameDetection& fd, const QRect& target, int row);
  QImage image_;
  QRectF drawn_;  // image rectangle in the widget at the last paint
  QStringList captions_;
  double image_stamp_s_ = 0;
  double image_received_s_ = 0;
  bool painted_ = true;
  std::vector<double> latencies_;
  std::vector<double> paint_delays_;
};

class CameraView : public QWidget {
  Q_OBJECT
 public:
  explicit CameraView(ConsoleModel& model, std::function<double()> wall_clock,
                      QWidget* parent = nullptr);
  void refresh();
  CameraImage* front() const { return front_; }
  CameraImage* left() const { return left_; }
  CameraImage* right() const { return right_; }

 private:
  ConsoleModel& model_;
  CameraImage* front_;
  CameraImage* left_;
  CameraImage* right_;
  QLabel* stats_;
};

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
