// Method against method: the toolbar's "against" box picks a second method;
// the views follow ViewState::second (the browser's columns and its filter
// on the two top-1 outcomes, the pair view's top-k row, the Versus tab's
// scatter of the two uncertainties). MainWindow's members for them.

#include <QComboBox>

#include "ui/gui/main_window.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

void MainWindow::fill_second_box() {
  const QSignalBlocker block(second_box_);
  second_box_->clear();
  second_box_->addItem(tr("(no second method)"));
  if (!session_) {
    second_box_->setEnabled(false);
    return;
  }
  for (const MethodData& m : session_->methods) second_box_->addItem(m.label);
  second_box_->setEnabled(session_->methods.size() > 1);
  second_box_->setCurrentIndex(session_->method_index(second_name_) + 1);
}

void MainWindow::set_second_method(int method) {
  if (!session_) return;
  if (method < -1 || method >= int(session_->methods.size())) method = -1;
  second_name_ = method >= 0 ? session_->methods[size_t(method)].name : QString();
  {
    const QSignalBlocker block(second_box_);
    second_box_->setCurrentIndex(method + 1);
  }
  const int64_t current = current_query();
  state_->set_second(wanted_second());
  second_ = state_->second();
  set_current_query(current >= 0 ? current : 0);
}

int MainWindow::wanted_second() const {
  return session_ && method_ >= 0 ? session_->method_index(second_name_) : -1;
}

}  // namespace stun::ui
