// ArmView: the arm's state, waypoint error and end-effector planes.
#include "triton/ground/views/arm_view.hpp"

#include <QGridLayout>
#include <QVBoxLayout>

#include <cmath>

#include "triton/ground/views/common.hpp"
#include "view_util.hpp"

namespace triton::ground {

using namespace detail;  // the helpers in view_util.hpp

ArmView::ArmView(ConsoleModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("armView");
  auto* outer = new QVBoxLayout(this);
  no_data_ = new QLabel(this);
  no_data_->setObjectName("armNoData");
  no_data_->setAlignment(Qt::AlignCenter);
  no_data_->setWordWrap(true);
  no_data_->setStyleSheet(
      "color:#6e7781;font-size:16pt;border:2px dashed #d0d7de;padding:24px;background:#f6f8fa");
  no_data_->setText(
      "No arm data\n\nThe vehicle has not published arm state (tlm.arm) on this link.\n"
      "The arm views appear when it does.");
  outer->addWidget(no_data_);
  content_ = new QWidget(this);
  auto* cl = new QGridLayout(content_);
  top_ = new ArmPlane(model, true, content_);
  side_ = new ArmPlane(model, false, content_);
  cl->addWidget(top_, 0, 0);
  cl->addWidget(side_, 0, 1);
  error_ = new TimePlot("Error to the waypoint servoed to (Figure 11)", "error, mm", {"error"},
                        content_);
  error_->set_log_y(0.1);  // 0.1 mm .. the approach from decimetres
  cl->addWidget(error_, 1, 0);
  auto* right = new QVBoxLayout;
  summary_ = new QLabel(content_);
  summary_->setWordWrap(true);
  right->addWidget(summary_);
  joints_ = make_table({"joint", "q, deg", "visual-servo offset, deg"}, content_);
  right->addWidget(joints_);
  cl->addLayout(right, 1, 1);
  outer->addWidget(content_, 1);
  refresh();
}

bool ArmView::showing_no_data() const {
  return !model_.arm().has_value();
}

void ArmView::refresh() {
  const auto& a = model_.arm();
  no_data_->setVisible(!a);
  content_->setVisible(a.has_value());
  if (!a)
    return;
  // Error in mm; a gap while no waypoint is servoed to (homing, calibration, park).
  QVector<QPointF> err;
  double sq = 0, sq_wp = 0;
  int n = 0, n_wp = 0;
  const auto& hist = model_.arm_history();
  for (const auto& s : hist) {
    if (s.waypoint.empty()) {
      err.push_back({s.t_s, std::nan("")});
      continue;
    }
    err.push_back({s.t_s, s.error_m * 1000});
    sq += s.error_m * s.error_m;
    ++n;
  }
  // RMS since the current waypoint began.
  for (auto it = hist.rbegin(); it != hist.rend() && !a->waypoint_name().empty(); ++it) {
    if (it->waypoint != a->waypoint_name())
      break;
    sq_wp += it->error_m * it->error_m;
    ++n_wp;
  }
  std::vector<PlotMark> marks;
  for (const auto& w : model_.arm_waypoints())
    marks.push_back({w.t_s, QString::fromStdString(w.name), colors::kOk});
  error_->set_data({err}, marks);
  summary_->setText(
      QString("<b>Homed</b>: %1 &nbsp; <b>calibrated</b> (T_a_c from the gripper "
              "marker): %2<br><b>Waypoint</b>: %3, error %4 mm (RMS on this waypoint %5 mm, "
              "over the plot %6 mm)<br><b>Reached</b>: %7 waypoint(s)%8<br><b>Gripper</b>: "
              "%9 % open")
          .arg(a->homed() ? "yes" : "NO", a->calibrated() ? "yes" : "NO",
               a->waypoint_name().empty() ? QString("none")
                                          : QString::fromStdString(a->waypoint_name()),
               a->waypoint_name().empty() ? QString("-") : num(a->waypoint_error_m() * 1000, 1),
               n_wp > 0 ? num(std::sqrt(sq_wp / n_wp) * 1000, 1) : QString("-"),
               n > 0 ? num(std::sqrt(sq / n) * 1000, 1) : QString("-"))
          .arg(a->waypoints_reached())
          .arg(a->reached_name().empty() ? QString()
                                         : QString(", last %1 at %2 mm")
                                               .arg(QString::fromStdString(a->reached_name()),
                                                    num(a->reached_error_m() * 1000, 1)))
          .arg(num(a->gripper_opening() * 100, 0)));
  joints_->setRowCount(a->q_rad_size());
  for (int i = 0; i < a->q_rad_size(); ++i) {
    set_cell(joints_, i, 0, QString("q%1").arg(i + 1));
    set_cell(joints_, i, 1, num(a->q_rad(i) * kRadToDeg, 1));
    set_cell(joints_, i, 2,
             i < a->q_offset_rad_size() ? num(a->q_offset_rad(i) * kRadToDeg, 2) : "-");
  }
  top_->update();
  side_->update();
}

}  // namespace triton::ground
