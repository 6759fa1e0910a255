// The query browser's condition on the query attributes and its status line
// (MainWindow's members for them; the browser dock itself is built in
// main_window.cpp).

#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QTableView>

#include <algorithm>

#include "core/jobs/query_condition.h"
#include "core/util/error.h"
#include "ui/gui/main_window.h"
#include "ui/gui/query_model.h"
#include "ui/gui/session.h"

namespace stun::ui {

bool MainWindow::set_query_condition(const QString& text) {
  if (!session_) {
    condition_text_.clear();
    proxy_->set_condition({});
    condition_->clear();
    condition_->setEnabled(false);
    condition_->setPlaceholderText(tr("open a run to filter its queries"));
    return text.trimmed().isEmpty();
  }
  const PlaceDataset& d = session_->run.dataset;
  condition_->setEnabled(!d.q_attributes.empty());
  if (d.q_attributes.empty()) {
    condition_->setPlaceholderText(tr("this run has no query attributes to filter on"));
  } else {
    // An example from the run's own first attribute.
    const Attribute& a = d.q_attributes.front();
    const QString example = a.is_text() ? QString::fromStdString(a.name + " = " + a.labels.front())
                                        : QString::fromStdString(a.name + " > " + a.text(0));
    condition_->setPlaceholderText(
        tr("condition on the query attributes, e.g. %1 (Enter applies)").arg(example));
  }
  try {
    const QueryCondition c = parse_query_condition(text.toStdString(), d.q_attributes);
    condition_text_ = QString::fromStdString(to_string(c));
    proxy_->set_condition(c.empty() ? std::vector<char>{}
                                    : match_query_condition(c, d.q_attributes, d.num_queries()));
    condition_->setToolTip(
        c.empty() ? tr("Type a condition and press Enter: clauses joined by 'and', each "
                       "<attribute> <op> <value> with = != < <= > >=.")
                  : tr("In force: %1").arg(condition_text_));
    update_browser_status(proxy_->filter_active() ? tr("filtered") : QString());
    return true;
  } catch (const StunError& e) {
    browser_status_->setText(tr("<span style='color:#ca3e47'>%1</span>")
                                 .arg(QString::fromUtf8(e.what()).toHtmlEscaped()));
    return false;
  }
}

void MainWindow::update_browser_status(const QString& filter) {
  if (!session_) {
    browser_status_->clear();
    return;
  }
  const int64_t total = session_->run.dataset.num_queries();
  const int rows = proxy_->rowCount();
  QString text = rows == total && condition_text_.isEmpty() && !proxy_->filter_active()
                     ? tr("all %1 queries").arg(total)
                     : tr("%1 of %2 queries").arg(rows).arg(total);
  if (!condition_text_.isEmpty()) text += tr(" where %1").arg(condition_text_.toHtmlEscaped());
  if (!filter.isEmpty() && proxy_->filter_active()) text += " (" + filter + ")";
  browser_status_->setText(text);
}

void MainWindow::size_attribute_columns() {
  for (int c = QueryTableModel::NumColumns; c < model_->columnCount(); ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal).toString();
    browser_->setColumnWidth(c, std::max(68, browser_->fontMetrics().horizontalAdvance(h) + 18));
  }
}

}  // namespace stun::ui
