#pragma once
// The window's one selection of queries: the query browser's rows (its
// QItemSelectionModel over the filter proxy) read as query indices of the
// run. The views that show the selection (the pair view, the map) observe
// it; whatever selects (a browser click, a map point, a reliability bin,
// the HS chart, a search) writes through the browser's selection model, so
// there is nothing to push into the views and they cannot disagree.
//
// A view that wants other queries shown (a click on a chart point, a bin)
// asks through request_current() and request_queries(); the window, which
// owns the browser, answers by selecting them there.
//
// It also knows the charts' queries: with a slice in force (MainWindow's
// set_slice) the charts show the slice, whose query i is the run's
// slice[i]; to_charts() and to_whole() translate.

#include <QObject>

#include <cstdint>
#include <vector>

QT_BEGIN_NAMESPACE
class QItemSelectionModel;
class QAbstractProxyModel;
QT_END_NAMESPACE

namespace stun::ui {

class QuerySelection : public QObject {
  Q_OBJECT
 public:
  // `rows` selects rows of `proxy`, whose source rows are the run's queries.
  QuerySelection(QItemSelectionModel* rows, const QAbstractProxyModel* proxy,
                 QObject* parent = nullptr);

  // The current query (-1: none) and the selected queries, ascending.
  int64_t current() const;
  std::vector<int64_t> selected() const;

  // The charts' queries: the slice's (the run's query of each chart query,
  // ascending) out of `num_queries`, or the whole run when `slice` is empty.
  void set_slice(const std::vector<int64_t>& slice, int64_t num_queries);
  // A chart query as the run's (-1 when outside), and the run's queries
  // that the charts show, as chart queries (the others dropped).
  int64_t to_whole(int64_t chart_query) const;
  std::vector<int64_t> to_charts(const std::vector<int64_t>& queries) const;

  // Requests to the window: make the run's query `query` current; filter
  // the browser to `queries` and select them; move `delta` rows in the
  // browser's order.
  void request_current(int64_t query) { emit current_requested(query); }
  void request_queries(const std::vector<int64_t>& queries) { emit queries_requested(queries); }
  void request_step(int delta) { emit step_requested(delta); }

 Q_SIGNALS:
  // The current query changed; `query` is current(). (A filter or a sort
  // moves rows, not which query a row is: the current query stays.)
  void current_changed(int64_t query);
  void selection_changed();
  void current_requested(int64_t query);
  void queries_requested(const std::vector<int64_t>& queries);
  void step_requested(int delta);

 private:
  QItemSelectionModel* rows_;
  const QAbstractProxyModel* proxy_;
  bool sliced_ = false;
  std::vector<int64_t> slice_;        // chart query -> the run's
  std::vector<int64_t> chart_index_;  // the run's query -> chart query, or -1
};

}  // namespace stun::ui
