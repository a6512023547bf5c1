// What the console's views share: the default confirmer.
#include "triton/ground/views/common.hpp"

#include <QMessageBox>

namespace triton::ground {

bool confirm_with_dialog(QWidget* parent, const QString& title, const QString& text) {
  QMessageBox box(QMessageBox::Question, title, text, QMessageBox::Yes | QMessageBox::Cancel,
                  parent);
  box.setObjectName("confirmDialog");
  box.setDefaultButton(QMessageBox::Cancel);
  return box.exec() == QMessageBox::Yes;
}

}  // namespace triton::ground
