// LinksView: links, heartbeats and navigation filter inputs.
#include "triton/ground/views/links_view.hpp"

#include <QGroupBox>
#include <QHeaderView>
#include <QVBoxLayout>

#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

LinksView::LinksView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("linksView");
  auto* outer = new QVBoxLayout(this);
  state_ = new QLabel(this);
  state_->setObjectName("linksState");
  state_->setWordWrap(true);
  outer->addWidget(state_);
  auto* lg = new QGroupBox("Links (from the gateway)", this);
  auto* ll = new QVBoxLayout(lg);
  links_ =
      make_table({"link", "state", "last heard", "latency ms", "queue", "delivered", "failed"}, lg);
  links_->setObjectName("linksTable");
  ll->addWidget(links_);
  outer->addWidget(lg);
  auto* pg = new QGroupBox("Processes (heartbeats)", this);
  auto* pl = new QVBoxLayout(pg);
  peers_ =
      make_table({"process", "alive", "state", "last heard", "period s", "uptime s", "detail"}, pg);
  peers_->setObjectName("peersTable");
  pl->addWidget(peers_);
  outer->addWidget(pg);
  auto* sg = new QGroupBox("Navigation filter inputs (tlm.nav_health)", this);
  auto* sl = new QVBoxLayout(sg);
  sensors_ = make_table({"sensor", "used", "gated", "stale", "invalid", "out of order", "future",
                         "repeated", "last NIS", "last update"},
                        sg);
  sl->addWidget(sensors_);
  outer->addWidget(sg);
  connect(&model_, &ConsoleModel::linksChanged, this, [this] { refresh(); });
  refresh();
}

void LinksView::refresh() {
  const LinkAlarm a = model_.alarm();
  const QString style = a.level == LinkAlarm::Level::kLost
                            ? "background:#cf222e;color:white;font-weight:bold;padding:6px"
                            : (a.level == LinkAlarm::Level::kDegraded
                                   ? "background:#d29922;color:white;font-weight:bold;padding:6px"
                                   : "background:#2ea043;color:white;font-weight:bold;padding:6px");
  state_->setStyleSheet(style);
  QString text =
      a.level == LinkAlarm::Level::kOk ? QString("All links OK") : QString::fromStdString(a.text);
  if (model_.links())
    text += QString("   |   surface clients on the gateway: %1").arg(model_.links()->clients());
  state_->setText(text);
  const bool gw = model_.gateway_alive();
  if (const auto& l = model_.links()) {
    links_->setRowCount(l->links_size());
    for (int i = 0; i < l->links_size(); ++i) {
      const auto& k = l->links(i);
      const bool up = gw && k.up();
      const QColor bg = up ? kRowOk : kRowAlarm;
      set_cell(links_, i, 0, QString::fromStdString(k.name()), bg);
      set_cell(links_, i, 1, up ? "UP" : (gw ? "DOWN" : "UNKNOWN (gateway silent)"), bg);
      // last_heard_s is on the gateway's wall clock, like the console's.
      set_cell(links_, i, 2, k.last_heard_s() > 0 ? age(model_, k.last_heard_s()) : "never", bg);
      set_cell(links_, i, 3, num(k.latency_s() * 1000, 1), bg);
      set_cell(links_, i, 4, QString::number(k.queue_depth()), bg);
      set_cell(links_, i, 5, QString::number(k.delivered()), bg);
      set_cell(links_, i, 6, QString::number(k.failed()), bg);
    }
  } else {
    links_->setRowCount(0);
  }
  const auto peers = model_.peers();
  peers_->setRowCount(static_cast<int>(peers.size()));
  for (std::size_t i = 0; i < peers.size(); ++i) {
    const auto& p = peers[i];
    const int r = static_cast<int>(i);
    const QColor bg = p.alive ? kRowOk : kRowAlarm;
    set_cell(peers_, r, 0, QString::fromStdString(p.name), bg);
    set_cell(peers_, r, 1, p.alive ? "alive" : "LOST", bg);
    set_cell(peers_, r, 2,
             QString::fromStdString(telemetry::Heartbeat::State_Name(p.state)).remove("STATE_"),
             bg);
    set_cell(peers_, r, 3, age(model_, p.last_heard_s), bg);
    set_cell(peers_, r, 4, num(p.period_s, 2), bg);
    set_cell(peers_, r, 5, num(p.uptime_s, 0), bg);
    set_cell(peers_, r, 6, QString::fromStdString(p.detail), bg);
  }
  if (const auto& h = model_.nav_health()) {
    sensors_->setRowCount(h->sensors_size());
    for (int i = 0; i < h->sensors_size(); ++i) {
      const auto& s = h->sensors(i);
      set_cell(sensors_, i, 0, QString::fromStdString(s.sensor()));
      set_cell(sensors_, i, 1, QString::number(s.accepted()));
      set_cell(sensors_, i, 2, QString::number(s.rejected_gate()));
      set_cell(sensors_, i, 3, QString::number(s.stale()));
      set_cell(sensors_, i, 4, QString::number(s.invalid()));
      set_cell(sensors_, i, 5, QString::number(s.out_of_order()));
      set_cell(sensors_, i, 6, QString::number(s.future()));
      set_cell(sensors_, i, 7, QString::number(s.repeated()));
      set_cell(sensors_, i, 8, num(s.last_nis(), 2));
      set_cell(sensors_, i, 9, age(model_, model_.last_update_s(s.sensor())));
    }
  }
  for (auto* t : {links_, peers_, sensors_}) {
    t->resizeColumnsToContents();
    t->horizontalHeader()->setStretchLastSection(true);
  }
}

}  // namespace triton::ground
