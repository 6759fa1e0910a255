// The slice control: every chart restricted to the queries satisfying a
// condition on their attributes (Session's slice, evaluated alone), with
// the slice in each chart's title, and the chart indices of its queries
// mapped to the run's for the one selection. MainWindow's members for it;
// the toolbar is built in main_window.cpp.

#include <QLineEdit>
#include <QStatusBar>
#include <QStyle>

#include "core/util/error.h"
#include "ui/charts/figure.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/main_window.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"

namespace stun::ui {

const Session& MainWindow::charts() const { return session_->slice ? *session_->slice : *session_; }

int64_t MainWindow::to_whole(int64_t chart_query) const {
  return selection_->to_whole(chart_query);
}

std::vector<int64_t> MainWindow::to_charts(const std::vector<int64_t>& queries) const {
  return selection_->to_charts(queries);
}

QString MainWindow::slice_label() const {
  if (!session_ || !session_->slice) return {};
  return tr("%1: %2 of %3 queries")
      .arg(QString::fromStdString(session_->slice_condition))
      .arg(session_->slice_queries.size())
      .arg(session_->run.dataset.num_queries());
}

void MainWindow::mark_slice(FigureView* view) const {
  if (!session_ || !session_->slice || !view->figure()) return;
  Figure* f = view->figure();
  f->set_title((f->title().isEmpty() ? f->name() : f->title()) +
               tr(" - slice %1").arg(slice_label()));
  view->refit();
}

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
