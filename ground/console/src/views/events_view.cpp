// EventsView: the event log, filtered by kind and text.
#include "triton/ground/views/events_view.hpp"

#include <QDateTime>
#include <QHBoxLayout>
#include <QLabel>
#include <QVBoxLayout>

#include <algorithm>
#include <string>

#include "triton/ground/views/common.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

EventsView::EventsView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("eventsView");
  auto* outer = new QVBoxLayout(this);
  auto* bar = new QHBoxLayout;
  bar->addWidget(new QLabel("Show", this));
  kind_ = new QComboBox(this);
  kind_->setObjectName("eventKind");
  kind_->addItems({"all", "phase", "mission", "command", "link", "process", "detection"});
  bar->addWidget(kind_);
  bar->addWidget(new QLabel("containing", this));
  text_ = new QLineEdit(this);
  text_->setObjectName("eventText");
  text_->setPlaceholderText("filter text");
  bar->addWidget(text_, 1);
  outer->addLayout(bar);
  table_ = make_table({"time (UTC)", "kind", "event"}, this);
  table_->setObjectName("eventTable");
  table_->setColumnWidth(0, 130);
  table_->setColumnWidth(1, 95);
  outer->addWidget(table_, 1);
  connect(kind_, &QComboBox::currentTextChanged, this, [this] { apply_filter(); });
  connect(text_, &QLineEdit::textChanged, this, [this] { apply_filter(); });
  connect(&model_, &ConsoleModel::eventAdded, this, [this] { refresh(); });
  connect(&model_, &ConsoleModel::modelReset, this, [this] {
    table_->setRowCount(0);
    shown_total_ = 0;
    refresh();
  });
  refresh();
}

void EventsView::refresh() {
  const auto& ev = model_.events();
  const unsigned long total = model_.events_total();
  if (total == shown_total_)
    return;
  const unsigned long fresh = std::min<unsigned long>(total - shown_total_, ev.size());
  for (std::size_t i = ev.size() - fresh; i < ev.size(); ++i) {
    const auto& e = ev[i];
    const int r = table_->rowCount();
    table_->insertRow(r);
    const QDateTime t = QDateTime::fromMSecsSinceEpoch(static_cast<qint64>(e.t_s * 1000), Qt::UTC);
    set_cell(table_, r, 0, t.toString("HH:mm:ss.zzz"));
    set_cell(table_, r, 1, QString::fromStdString(e.kind));
    set_cell(table_, r, 2, QString::fromStdString(e.text));
    const bool bad =
        e.text.find("DOWN") != std::string::npos || e.text.find("LOST") != std::string::npos ||
        e.text.find("lost") != std::string::npos || e.text.find("NO ") != std::string::npos;
    if ((e.kind == "link" || e.kind == "process" || e.kind == "command") && bad)
      for (int c = 0; c < 3; ++c)
        table_->item(r, c)->setForeground(colors::kAlarm);
  }
  while (table_->rowCount() > static_cast<int>(model_.config().max_events()))
    table_->removeRow(0);
  shown_total_ = total;
  apply_filter();
  table_->scrollToBottom();
}

void EventsView::apply_filter() {
  const QString kind = kind_->currentText();
  const QString text = text_->text();
  for (int r = 0; r < table_->rowCount(); ++r) {
    const bool k = kind == "all" || table_->item(r, 1)->text() == kind;
    const bool t = text.isEmpty() || table_->item(r, 2)->text().contains(text, Qt::CaseInsensitive);
    table_->setRowHidden(r, !(k && t));
  }
}

int EventsView::visible_rows() const {
  int n = 0;
  for (int r = 0; r < table_->rowCount(); ++r)
    n += table_->isRowHidden(r) ? 0 : 1;
  return n;
}

}  // namespace triton::ground
