// CameraView: the cameras with their frame rates and latencies.
#include "triton/ground/views/camera_view.hpp"

#include <QGridLayout>

#include <algorithm>

#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

CameraView::CameraView(ConsoleModel& model, std::function<double()> wall_clock, QWidget* parent)
    : QWidget(parent), model_(model) {
  setObjectName("cameraView");
  auto* outer = new QGridLayout(this);
  front_ = new CameraImage(model, common::CAMERA_FRONT, "Front camera (docking)", wall_clock, this);
  left_ = new CameraImage(model, common::CAMERA_STEREO_LEFT, "Down-looking stereo, left",
                          wall_clock, this);
  right_ = new CameraImage(model, common::CAMERA_STEREO_RIGHT, "Down-looking stereo, right",
                           wall_clock, this);
  outer->addWidget(front_, 0, 0, 2, 1);
  outer->addWidget(left_, 0, 1);
  outer->addWidget(right_, 1, 1);
  outer->setColumnStretch(0, 3);
  outer->setColumnStretch(1, 2);
  stats_ = new QLabel(this);
  stats_->setObjectName("cameraStats");
  stats_->setWordWrap(true);
  outer->addWidget(stats_, 2, 0, 1, 2);
  connect(&model_, &ConsoleModel::cameraFrame, this, [this](int id) {
    if (id == common::CAMERA_FRONT)
      front_->frame_arrived();
    else if (id == common::CAMERA_STEREO_LEFT)
      left_->frame_arrived();
    else if (id == common::CAMERA_STEREO_RIGHT)
      right_->frame_arrived();
  });
  connect(&model_, &ConsoleModel::detectionChanged, this, [this] {
    for (auto* c : {front_, left_, right_})
      c->update();
  });
  connect(&model_, &ConsoleModel::modelReset, this, [this] {
    for (auto* c : {front_, left_, right_})
      c->clear();
  });
  connect(&model_, &ConsoleModel::alarmChanged, this, [this] {
    front_->update();
    left_->update();
    right_->update();
  });
  refresh();
}

void CameraView::refresh() {
  QString s;
  for (int id : {common::CAMERA_FRONT, common::CAMERA_STEREO_LEFT, common::CAMERA_STEREO_RIGHT}) {
    auto it = model_.cameras().find(id);
    const QString name =
        QString::fromStdString(common::CameraId_Name(static_cast<common::CameraId>(id)))
            .remove("CAMERA_")
            .toLower();
    if (it == model_.cameras().end()) {
      s += QString("<b>%1</b>: no frames &nbsp; ").arg(name);
      continue;
    }
    const double lat = it->second.received_s - it->second.stamp_s;
    s += QString("<b>%1</b>: %2 Hz, %3x%4, latency %5 &nbsp; ")
             .arg(name, num(model_.frame_rate_hz(id), 1))
             .arg(it->second.width_px)
             .arg(it->second.height_px)
             .arg(lat >= 0 && lat < 60 ? num(lat * 1000, 1) + " ms"
                                       : QString("n/a (vehicle on simulated clock)"));
  }
  // Console side of the latency (receive -> painted), whatever clock the vehicle runs on.
  const auto& d = front_->paint_delays_s();
  if (!d.empty()) {
    std::vector<double> last(d.end() - static_cast<long>(std::min<std::size_t>(d.size(), 100)),
                             d.end());
    std::sort(last.begin(), last.end());
    s += QString(
             "<br>front camera in the console, received -> painted (last %1 frames): "
             "median %2 ms, max %3 ms")
             .arg(last.size())
             .arg(num(last[last.size() / 2] * 1000, 1), num(last.back() * 1000, 1));
  }
  stats_->setText(s);
}

}  // namespace triton::ground
