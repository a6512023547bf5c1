// What the console's views share: the command sink and confirmer they are
// given, and the colour palette.
#pragma once

#include <QColor>
#include <QString>
#include <QWidget>

#include <functional>
#include <string>

#include "triton/command.pb.h"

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

}  // namespace triton::ground
