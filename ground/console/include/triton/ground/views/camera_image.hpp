// CameraImage: one camera's latest image with its detection overlay and the
// frame-to-screen latencies (drawn in CameraView).
#pragma once

#include <QImage>
#include <QPointF>
#include <QRectF>
#include <QSize>
#include <QString>
#include <QStringList>
#include <QWidget>

#include <functional>
#include <vector>

#include "triton/ground/console_model.hpp"

namespace triton::ground {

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

}  // namespace triton::ground
