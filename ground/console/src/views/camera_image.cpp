// CameraImage: one camera image with its detection overlay.
#include "triton/ground/views/camera_image.hpp"

#include <QFontMetrics>
#include <QPainter>

#include <algorithm>
#include <cmath>

#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

CameraImage::CameraImage(ConsoleModel& model, int camera_id, QString title,
                         std::function<double()> clock, QWidget* parent)
    : QWidget(parent),
      model_(model),
      camera_id_(camera_id),
      clock_(std::move(clock)),
      title_(std::move(title)) {
  setMinimumSize(320, 240);
  setObjectName(QString("camera%1").arg(camera_id));
}

QString CameraImage::message() const {
  if (!model_.tether_up()) {
    return model_.gateway_alive()
               ? "No video on the acoustic link\n(the tether is down; camera frames travel only "
                 "on the tether)"
               : "No video: no contact with the gateway";
  }
  if (image_.isNull())
    return "No frames received from this camera (tlm.camera)";
  return {};
}

void CameraImage::clear() {
  image_ = QImage();
  painted_ = true;
  update();
}

void CameraImage::frame_arrived() {
  auto it = model_.cameras().find(camera_id_);
  if (it == model_.cameras().end())
    return;
  const auto& c = it->second;
  QImage img;
  img.loadFromData(reinterpret_cast<const uchar*>(c.jpeg.data()), static_cast<int>(c.jpeg.size()),
                   "JPG");
  if (img.isNull())
    return;
  image_ = img;
  image_stamp_s_ = c.stamp_s;
  image_received_s_ = c.received_s;
  painted_ = false;
  update();
}

void CameraImage::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(0x16, 0x1b, 0x22));
  p.setRenderHint(QPainter::Antialiasing);
  const QRect area = rect().adjusted(0, 20, 0, 0);
  p.setPen(Qt::white);
  p.drawText(QRect(6, 2, width() - 12, 18), Qt::AlignLeft | Qt::AlignVCenter, title_);
  const QString msg = message();
  if (!msg.isEmpty()) {
    const bool no_link = !model_.tether_up();
    p.setPen(no_link ? QColor(0xff, 0xb0, 0x40) : QColor(0xa0, 0xa8, 0xb0));
    QFont f = p.font();
    if (no_link) {
      f.setPointSizeF(f.pointSizeF() * 1.3);
      f.setBold(true);
    }
    p.setFont(f);
    p.drawText(area, Qt::AlignCenter | Qt::TextWordWrap, msg);
    return;
  }
  const QSize sz = image_.size().scaled(area.size(), Qt::KeepAspectRatio);
  const QRect target(area.x() + (area.width() - sz.width()) / 2,
                     area.y() + (area.height() - sz.height()) / 2, sz.width(), sz.height());
  p.drawImage(target, image_);
  drawn_ = QRectF(target);
  // Detections made on this camera's images, matched to the frame shown by stamp.
  captions_.clear();
  int row = 0;
  for (const auto& fd : model_.detections_for_frame(camera_id_, image_stamp_s_))
    draw_detection(p, fd, target, row++);
  if (!painted_) {
    painted_ = true;
    const double now = clock_();
    latencies_.push_back(now - image_stamp_s_);
    paint_delays_.push_back(now - image_received_s_);
    if (latencies_.size() > 100000) {
      latencies_.erase(latencies_.begin(), latencies_.begin() + 50000);
      paint_delays_.erase(paint_delays_.begin(), paint_delays_.begin() + 50000);
    }
  }
}

QPointF CameraImage::to_widget(double u_px, double v_px) const {
  if (image_.isNull() || drawn_.isEmpty())
    return {};
  return {drawn_.x() + u_px * drawn_.width() / image_.width(),
          drawn_.y() + v_px * drawn_.height() / image_.height()};
}

void CameraImage::draw_detection(QPainter& p, const FrameDetection& fd, const QRect& target,
                                 int row) {
  const auto& d = fd.report;
  const bool stale = std::abs(fd.age_s) > kStaleS;
  auto px = [&](const common::Pixel& q) { return to_widget(q.u_px(), q.v_px()); };
  const auto t = d.target();
  const bool panel = t == telemetry::DETECTION_TARGET_PANEL;
  const bool valve = t == telemetry::DETECTION_TARGET_VALVE;
  const QColor found_col = panel   ? QColor(0x3f, 0xe0, 0x6a)
                           : valve ? QColor(0xff, 0xd0, 0x30)
                                   : QColor(0x40, 0xe0, 0xff);
  QColor col = d.found() ? found_col : QColor(0xa0, 0xa8, 0xb0);
  if (stale)
    col.setAlpha(110);
  QFont f = p.font();
  if (d.found() && !stale) {
    if (valve) {
      // The blobs: circles at their centroids, numbered in the report's order.
      int i = 0;
      for (const auto& q : d.outline_px()) {
        const QPointF c = px(q);
        p.setPen(QPen(QColor(0, 0, 0, 160), 4));
        p.drawEllipse(c, 9, 9);
        p.setPen(QPen(col, 2));
        p.drawEllipse(c, 9, 9);
        p.drawText(c + QPointF(11, -9), QString::number(++i));
      }
    } else if (d.outline_px_size() >= 3) {
      // Panel outline or marker corners: a polygon, the first corner marked.
      QPolygonF poly;
      for (const auto& q : d.outline_px())
        poly << px(q);
      p.setPen(QPen(col, panel ? 2.5 : 2));
      p.drawPolygon(poly);
      if (!panel) {
        p.setBrush(col);
        p.drawEllipse(poly.front(), 3, 3);
        p.setBrush(Qt::NoBrush);
        QString n = QString::fromStdString(telemetry::DetectionTarget_Name(t))
                        .remove("DETECTION_TARGET_")
                        .toLower();
        p.drawText(poly.boundingRect().bottomLeft() + QPointF(0, 14), n);
      }
    } else {
      p.setPen(QPen(col, 2));
      for (const auto& q : d.outline_px())
        p.drawEllipse(px(q), 6, 6);
    }
    // The object frame: x red, y green, z blue, from the projected origin.
    if (d.axes_px_size() >= 4) {
      const QPointF o = px(d.axes_px(0));
      const QColor axis[3] = {QColor(0xff, 0x20, 0x20), QColor(0x20, 0xff, 0x20),
                              QColor(0x30, 0x60, 0xff)};
      const char* names[3] = {"x", "y", "z"};
      for (int k = 0; k < 3; ++k) {
        const QPointF tip = px(d.axes_px(k + 1));
        p.setPen(QPen(axis[k], 3, Qt::SolidLine, Qt::RoundCap));
        p.drawLine(o, tip);
        p.drawText(tip + QPointF(3, -3), names[k]);
      }
    }
  }
  QString name = QString::fromStdString(telemetry::DetectionTarget_Name(t))
                     .remove("DETECTION_TARGET_")
                     .toLower()
                     .replace('_', ' ');
  // Valve: rigid-fit residual in m; the others: reprojection in px.
  const QString residual =
      valve ? num(d.residual() * 1000, 1) + " mm" : num(d.residual(), 2) + " px";
  const QString age = QString("age %1 s").arg(num(fd.age_s, 2));
  QString label =
      d.found()
          ? QString("%1: found, %2 %3, res %4, %5")
                .arg(name)
                .arg(d.inliers())
                .arg(valve ? "points used" : "inliers", residual, age)
          : QString("%1: not found%2, %3")
                .arg(name,
                     d.detail().empty() ? QString() : " - " + QString::fromStdString(d.detail()),
                     age);
  if (stale)
    label += " - stale, not drawn";
  captions_ << label;
  f.setPointSizeF(std::max(6.5, f.pointSizeF() * 0.85));
  p.setFont(f);
  const QFontMetrics fm(f);
  const int w = std::min(target.width() - 8, fm.horizontalAdvance(label) + 10);
  const QRect box(target.x() + 4, target.y() + 4 + row * 18, w, 17);
  p.fillRect(box, QColor(0, 0, 0, 150));
  p.setPen(col);
  p.drawText(box.adjusted(4, 0, -2, 0), Qt::AlignVCenter | Qt::TextSingleLine,
             fm.elidedText(label, Qt::ElideRight, w - 6));
  p.setFont(QFont());
}

}  // namespace triton::ground
