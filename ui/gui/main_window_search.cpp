// Getting around the run: the search box (queries and database images) and
// the next wrong query by uncertainty. MainWindow's members for them; the
// query browser itself is a view (query_browser_view.h).

#include <QStatusBar>

#include <algorithm>

#include "ui/charts/style.h"
#include "ui/gui/main_window.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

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
        tr("query %1: %2").arg(query).arg(shown_text(d.q_images[size_t(query)])), 5000);
    return true;
  }
  if (db >= 0) {
    // The database browser shows it, raised in the query browser's dock area.
    emit state_->database_image_requested(db);
    statusBar()->showMessage(
        tr("database image %1: %2").arg(db).arg(shown_text(d.db_images[size_t(db)])), 5000);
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
        tr("%1 has no uncertainty: pick a method with one to rank its failures").arg(m.label),
        8000);
    return false;
  }
  std::vector<int64_t> wrong;
  for (int64_t q : e.queries)
    if (!e.correct[size_t(q)]) wrong.push_back(q);
  if (wrong.empty()) {
    statusBar()->showMessage(tr("%1 has no wrong top-1 match").arg(m.label), 8000);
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

}  // namespace stun::ui
