// Replay of an MCAP recording made by the gateway (triton-gateway --record)
// through the same model and views: play/pause, seek, speed. The recording's
// log time (gateway receive time) is the console clock during replay.
#pragma once

#include <QComboBox>
#include <QLabel>
#include <QObject>
#include <QPushButton>
#include <QSlider>
#include <QTimer>
#include <QWidget>

#include <memory>
#include <string>
#include <vector>

#include "triton/mcap/mcap.hpp"

#include "triton/ground/console_model.hpp"

namespace triton::ground {

class Replay : public QObject {
  Q_OBJECT
 public:
  // Indexes the file (each message's time, topic and place; the payloads stay on disk and are
  // read a chunk at a time as the replay reaches them). Throws std::runtime_error naming the
  // path if it is not MCAP. A file cut by a crash is read up to its last complete chunk.
  Replay(const std::string& path, ConsoleModel& model, QObject* parent = nullptr);

  double start_s() const { return start_s_; }
  double end_s() const { return end_s_; }
  double position_s() const { return position_s_; }
  double speed() const { return speed_; }
  bool playing() const { return timer_.isActive(); }
  std::size_t messages() const { return index_.size(); }
  bool complete() const { return complete_; }
  const std::string& path() const { return path_; }

  void play();
  void pause();
  void set_speed(double speed);
  // Jump to t_s (absolute log time): forward feeds the messages in between,
  // backward resets the model and feeds from the start.
  void seek(double t_s);

 signals:
  void positionChanged(double t_s);
  void stateChanged();

 private:
  struct Item {
    double t_s;
    std::uint16_t channel_id;
    mcap::Location at;
  };
  void advance_to(double t_s);

  std::string path_;
  ConsoleModel& model_;
  std::unique_ptr<mcap::Reader> reader_;
  std::vector<Item> index_;
  std::size_t next_ = 0;
  double start_s_ = 0, end_s_ = 0, position_s_ = 0;
  double speed_ = 1;
  bool complete_ = false;
  QTimer timer_;
  double wall_anchor_s_ = 0, pos_anchor_s_ = 0;
};

// Play/pause, seek slider, speed and time, under the views.
class ReplayBar : public QWidget {
  Q_OBJECT
 public:
  ReplayBar(Replay& replay, QWidget* parent = nullptr);

 private:
  void refresh();
  Replay& replay_;
  QPushButton* play_;
  QSlider* slider_;
  QComboBox* speed_;
  QLabel* time_;
  bool dragging_ = false;
};

}  // namespace triton::ground
