#include "triton/ground/replay.hpp"

#include <QHBoxLayout>

#include <algorithm>
#include <stdexcept>

#include "triton/clock.hpp"
#include "triton/mcap/mcap.hpp"

namespace triton::ground {

Replay::Replay(const std::string& path, ConsoleModel& model, QObject* parent)
    : QObject(parent), path_(path), model_(model), reader_(std::make_unique<mcap::Reader>(path)) {
  mcap::Message m;
  mcap::Location at;
  while (reader_->next(&m, &at))
    index_.push_back({static_cast<double>(m.log_time_ns) * 1e-9, m.channel_id, at});
  complete_ = reader_->complete();
  // File order is close to time order; make it exact.
  std::stable_sort(index_.begin(), index_.end(),
                   [](const Item& a, const Item& b) { return a.t_s < b.t_s; });
  if (!index_.empty()) {
    start_s_ = index_.front().t_s;
    end_s_ = index_.back().t_s;
  }
  position_s_ = start_s_;
  model_.set_read_only("replay of " + path + ": commands are not sent");
  model_.reset(start_s_);
  connect(&timer_, &QTimer::timeout, this, [this] {
    const double t = pos_anchor_s_ + (monotonic_s() - wall_anchor_s_) * speed_;
    advance_to(std::min(t, end_s_));
    if (position_s_ >= end_s_)
      pause();
  });
}

void Replay::advance_to(double t_s) {
  mcap::Message m;
  while (next_ < index_.size() && index_[next_].t_s <= t_s) {
    const auto& it = index_[next_];
    // The file was read once already: a message that no longer reads (the file changed
    // under the replay) is skipped, as a cut file's tail is.
    if (reader_->read(it.at, &m)) {
      auto ch = reader_->channels().find(it.channel_id);
      if (ch != reader_->channels().end())
        model_.ingest(ch->second.topic, m.data, it.t_s);
    }
    ++next_;
  }
  position_s_ = std::max(position_s_, t_s);
  model_.tick(position_s_);
  emit positionChanged(position_s_);
}

void Replay::play() {
  if (position_s_ >= end_s_)
    seek(start_s_);
  wall_anchor_s_ = monotonic_s();
  pos_anchor_s_ = position_s_;
  timer_.start(40);
  emit stateChanged();
}

void Replay::pause() {
  timer_.stop();
  emit stateChanged();
}

void Replay::set_speed(double speed) {
  if (!(speed > 0))
    throw std::invalid_argument("Replay: speed must be > 0, got " + std::to_string(speed));
  pos_anchor_s_ = position_s_;
  wall_anchor_s_ = monotonic_s();
  speed_ = speed;
  emit stateChanged();
}

void Replay::seek(double t_s) {
  t_s = std::clamp(t_s, start_s_, end_s_);
  if (t_s < position_s_) {
    model_.reset(start_s_);
    next_ = 0;
    position_s_ = start_s_;
  }
  advance_to(t_s);
  pos_anchor_s_ = position_s_;
  wall_anchor_s_ = monotonic_s();
}

ReplayBar::ReplayBar(Replay& replay, QWidget* parent) : QWidget(parent), replay_(replay) {
  setObjectName("replayBar");
  auto* l = new QHBoxLayout(this);
  l->setContentsMargins(0, 0, 0, 0);
  auto* name = new QLabel(QString("<b>Replay</b> %1 (%2 messages%3)")
                              .arg(QString::fromStdString(replay.path()))
                              .arg(replay.messages())
                              .arg(replay.complete() ? "" : ", file cut: read to its last chunk"),
                          this);
  l->addWidget(name);
  play_ = new QPushButton("Play", this);
  play_->setObjectName("replayPlay");
  l->addWidget(play_);
  slider_ = new QSlider(Qt::Horizontal, this);
  slider_->setObjectName("replaySeek");
  slider_->setRange(0, 1000);
  l->addWidget(slider_, 1);
  speed_ = new QComboBox(this);
  speed_->setObjectName("replaySpeed");
  for (const char* s : {"0.5x", "1x", "2x", "5x", "10x", "50x"})
    speed_->addItem(s);
  speed_->setCurrentIndex(1);
  l->addWidget(speed_);
  time_ = new QLabel(this);
  l->addWidget(time_);
  connect(play_, &QPushButton::clicked, this, [this] {
    if (replay_.playing())
      replay_.pause();
    else
      replay_.play();
  });
  connect(speed_, &QComboBox::currentTextChanged, this,
          [this](const QString& s) { replay_.set_speed(QString(s).remove('x').toDouble()); });
  auto span = [this] { return std::max(1e-9, replay_.end_s() - replay_.start_s()); };
  connect(slider_, &QSlider::sliderPressed, this, [this] { dragging_ = true; });
  connect(slider_, &QSlider::sliderReleased, this, [this, span] {
    dragging_ = false;
    replay_.seek(replay_.start_s() + span() * slider_->value() / 1000.0);
  });
  connect(&replay_, &Replay::positionChanged, this, [this] { refresh(); });
  connect(&replay_, &Replay::stateChanged, this, [this] { refresh(); });
  refresh();
}

void ReplayBar::refresh() {
  const double span = std::max(1e-9, replay_.end_s() - replay_.start_s());
  const double at = replay_.position_s() - replay_.start_s();
  if (!dragging_)
    slider_->setValue(static_cast<int>(1000.0 * at / span));
  play_->setText(replay_.playing() ? "Pause" : "Play");
  time_->setText(QString("%1 / %2 s").arg(at, 0, 'f', 1).arg(span, 0, 'f', 1));
}

}  // namespace triton::ground
