// Getting around the queries: the browser's condition on the query
// attributes and its status line, the search box (queries and database
// images), the next wrong query by uncertainty and the browser's rows as
// CSV. MainWindow's members for them; the docks and tabs are built in
// main_window_parts.cpp.

#include <QComboBox>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QStatusBar>
#include <QTableView>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/jobs/query_condition.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "ui/gui/main_window.h"
#include "ui/gui/query_model.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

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
  if (d.q_attributes.empty() || d.num_queries() == 0) {
    condition_->setPlaceholderText(tr("this run has no query attributes to filter on"));
  } else {
    // An example from the run's own first attribute.
    const Attribute& a = d.q_attributes.front();
    const QString example = a.is_text() ? QString::fromStdString(a.name + " = " + a.labels.front())
                                        : QString::fromStdString(a.name) + " > " +
                                              QString::number(a.numbers.front(), 'g', 3);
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
  QString text = rows == total && condition_text_.isEmpty() && !proxy_->filter_active() &&
                         !proxy_->agreement_active()
                     ? tr("all %1 queries").arg(total)
                     : tr("%1 of %2 queries").arg(rows).arg(total);
  if (!condition_text_.isEmpty()) text += tr(" where %1").arg(condition_text_.toHtmlEscaped());
  if (agreement_ >= 0 && second_ >= 0 && method_ >= 0)
    text +=
        tr(", %1").arg(QString::fromStdString(
                           agreement_label(Agreement(agreement_),
                                           session_->methods[size_t(method_)].name.toStdString(),
                                           session_->methods[size_t(second_)].name.toStdString()))
                           .toHtmlEscaped());
  if (!filter.isEmpty() && proxy_->filter_active()) text += " (" + filter + ")";
  browser_status_->setText(text);
}

void MainWindow::size_attribute_columns() {
  for (int c = QueryTableModel::NumColumns; c < model_->columnCount(); ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal).toString();
    browser_->setColumnWidth(c, std::max(68, browser_->fontMetrics().horizontalAdvance(h) + 18));
  }
}

namespace {

// The first of `names` after `after` (wrapping around) that contains
// `needle`, or -1.
int64_t find_name(const std::vector<std::string>& names, const std::string& needle, int64_t after) {
  const int64_t n = int64_t(names.size());
  const int64_t start = std::max<int64_t>(after, -1) + 1;
  for (int64_t k = 0; k < n; ++k) {
    const int64_t i = (start + k) % n;
    if (names[size_t(i)].find(needle) != std::string::npos) return i;
  }
  return -1;
}

}  // namespace

bool MainWindow::search(const QString& text) {
  if (!session_) return false;
  QString t = text.trimmed();
  if (t.isEmpty()) return false;
  const PlaceDataset& d = session_->run.dataset;
  // "db 12", "db:12" or "db name": the database side only.
  bool database_only = false;
  if (t.startsWith("db", Qt::CaseInsensitive) && t.size() > 2 && (t[2] == ' ' || t[2] == ':')) {
    database_only = true;
    t = t.mid(3).trimmed();
    if (t.isEmpty()) return false;
  }
  bool is_index = false;
  const qlonglong index = t.toLongLong(&is_index);
  const std::string needle = t.toStdString();
  int64_t query = -1, db = -1;
  if (!database_only) {
    if (is_index)
      query = index >= 0 && index < d.num_queries() ? index : -1;
    else
      query = find_name(d.q_images, needle, current_query());
  }
  if (query < 0 && (database_only || !is_index)) {
    if (is_index)
      db = index >= 0 && index < d.num_db() ? index : -1;
    else
      db = find_name(d.db_images, needle, state_->database_image());
  }
  if (query >= 0) {
    set_current_query(query);
    statusBar()->showMessage(
        tr("query %1: %2").arg(query).arg(QString::fromStdString(d.q_images[size_t(query)])), 5000);
    return true;
  }
  if (db >= 0) {
    // The database browser shows it, raised in the query browser's dock area.
    emit state_->database_image_requested(db);
    statusBar()->showMessage(
        tr("database image %1: %2").arg(db).arg(QString::fromStdString(d.db_images[size_t(db)])),
        5000);
    return true;
  }
  QString why;
  if (database_only)
    why = is_index ? tr("no database image %1: the run has database images 0 to %2")
                         .arg(t)
                         .arg(d.num_db() - 1)
                   : tr("no database image name contains '%1'").arg(t);
  else
    why = is_index ? tr("no query %1: the run has queries 0 to %2 (type 'db %1' for a database "
                        "image)")
                         .arg(t)
                         .arg(d.num_queries() - 1)
                   : tr("no query or database image name contains '%1'").arg(t);
  statusBar()->showMessage(why, 8000);
  return false;
}

bool MainWindow::next_wrong(bool most_uncertain) {
  if (!session_ || method_ < 0) return false;
  const MethodData& m = session_->methods[size_t(method_)];
  const MethodEvaluation& e = *m.eval;
  if (!e.has_uncertainty) {
    statusBar()->showMessage(
        tr("%1 has no uncertainty: pick a method with one to rank its failures").arg(m.name), 8000);
    return false;
  }
  std::vector<int64_t> wrong;
  for (int64_t q : e.queries)
    if (!e.correct[size_t(q)]) wrong.push_back(q);
  if (wrong.empty()) {
    statusBar()->showMessage(tr("%1 has no wrong top-1 match").arg(m.name), 8000);
    return false;
  }
  // Most uncertain first (or most certain), ties by query index.
  std::stable_sort(wrong.begin(), wrong.end(), [&](int64_t a, int64_t b) {
    return most_uncertain ? e.u[size_t(a)] > e.u[size_t(b)] : e.u[size_t(a)] < e.u[size_t(b)];
  });
  const auto at = std::find(wrong.begin(), wrong.end(), current_query());
  const int64_t next =
      at == wrong.end() || std::next(at) == wrong.end() ? wrong.front() : *std::next(at);
  const size_t rank = size_t(std::find(wrong.begin(), wrong.end(), next) - wrong.begin()) + 1;
  set_current_query(next);
  statusBar()->showMessage(
      tr("wrong query %1 of %2, %3 (uncertainty %4)")
          .arg(rank)
          .arg(wrong.size())
          .arg(most_uncertain ? tr("most uncertain first") : tr("most certain first"))
          .arg(e.u[size_t(next)], 0, 'g', 6),
      8000);
  return true;
}

void MainWindow::export_browser_rows(const std::filesystem::path& path) const {
  auto cell = [](QString v) {
    if (v.contains(',') || v.contains('"') || v.contains('\n'))
      v = '"' + v.replace('"', "\"\"") + '"';
    return v.toStdString();
  };
  std::ostringstream out;
  const int cols = proxy_->columnCount();
  for (int c = 0; c < cols; ++c)
    out << (c ? "," : "") << cell(proxy_->headerData(c, Qt::Horizontal).toString());
  out << ",image\n";
  for (int r = 0; r < proxy_->rowCount(); ++r) {
    for (int c = 0; c < cols; ++c)
      out << (c ? "," : "") << cell(proxy_->index(r, c).data().toString());
    const int64_t q = proxy_->mapToSource(proxy_->index(r, 0)).row();
    out << "," << cell(QString::fromStdString(session_->run.dataset.q_images[size_t(q)])) << "\n";
  }
  write_text_atomically(path, out.str());
}

}  // namespace stun::ui
