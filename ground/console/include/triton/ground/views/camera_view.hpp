// CameraView: the front and stereo cameras (CameraImage each) with their frame
// rates and latencies.
#pragma once

#include <QLabel>
#include <QWidget>

#include <functional>

#include "triton/ground/console_model.hpp"
#include "triton/ground/views/camera_image.hpp"

namespace triton::ground {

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

}  // namespace triton::ground
