// The slice control: every chart restricted to the queries satisfying a
// condition on their attributes (Session's slice, evaluated alone; the views
// draw ViewState::charts() and put the slice in their titles), and the chart
// indices of its queries mapped to the run's for the one selection.
// MainWindow's members for it; the toolbar is built in main_window_parts.cpp.

#include <QLineEdit>
#include <QStatusBar>
#include <QStyle>

#include "core/util/error.h"
#include "ui/gui/main_window.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

QString MainWindow::slice_label() const { return state_->slice_label(); }

bool MainWindow::set_slice(const QString& text) {
  if (!session_) return text.trimmed().isEmpty();
  const std::string wanted = text.trimmed().toStdString();
  const QString method_name = method_ >= 0 ? session_->methods[size_t(method_)].name : QString();
  const int64_t query = current_query();
  detach_views();
  bool ok = true;
  slice_error_.clear();
  try {
    stun::ui::set_slice(*session_, wanted);
  } catch (const StunError& e) {
    ok = false;
    slice_error_ = QString::fromUtf8(e.what());
    statusBar()->showMessage(tr("slice: %1").arg(slice_error_), 10000);
  }
  selection_->set_slice(session_->slice_queries, session_->run.dataset.num_queries());
  {
    const QSignalBlocker block(slice_edit_);
    slice_edit_->setText(QString::fromStdString(session_->slice_condition));
    if (!ok) slice_edit_->setText(text);
  }
  // The style sheet (resources/style/stun.qss) colours a refused condition.
  slice_edit_->setProperty("invalid", !ok);
  slice_edit_->style()->unpolish(slice_edit_);
  slice_edit_->style()->polish(slice_edit_);
  attach_views(session_->method_index(method_name));
  if (query >= 0) set_current_query(query);
  if (ok && session_->slice)
    statusBar()->showMessage(tr("every chart shows the slice %1").arg(slice_label()), 8000);
  return ok;
}

}  // namespace stun::ui
