#pragma once
// The query browser: a sortable table of the run's queries for the current
// method (correctness, uncertainty, reliability bin, top-1, attributes; the
// compared method's columns with a second method), its status line, a
// condition on the query attributes, a filter on the two methods' top-1
// outcomes, and the buttons that filter to the selection or show all.
//
// It is the window's own view: its rows are the QuerySelection every other
// view observes (selection()), so the window makes it first, docks it on
// the right (the other right-hand docks tabify with it), and answers the
// selection's requests through it. Otherwise it is a View like the others:
// it observes the ViewState and nobody sets its fields.

#include <QWidget>

#include <filesystem>
#include <vector>

#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QComboBox;
class QLabel;
class QLineEdit;
class QTableView;
QT_END_NAMESPACE

namespace stun::ui {

class QueryFilterProxy;
class QueryTableModel;
struct Session;

class QueryBrowserView : public QWidget, public View {
  Q_OBJECT
 public:
  QueryBrowserView();

  QString name() const override { return "query_browser"; }
  QString title() const override { return tr("Query browser"); }
  Place place() const override { return Place::RightDock; }
  QWidget* widget() override { return this; }
  void attach(const ViewContext& context) override;
  // The browser with its dock's title, as the window shows it.
  QImage screenshot() override;

  // The selection of its rows (the window's one selection; made with the view).
  QuerySelection* selection() const { return selection_; }

  // Makes the run's `query` current, lifting a filter that hides it.
  void show_query(int64_t query);
  // Filters to `queries` and selects them; the first becomes current.
  void select_queries(const std::vector<int64_t>& queries);
  // Filters to the selected queries.
  void show_only_selected();
  // Lifts the filter (a bin, a selection); the condition and the agreement
  // filter stay.
  void clear_filter();
  // Moves the current query `delta` rows in the table's order.
  void step(int delta);
  // Restricts the rows to the queries whose attributes satisfy `text`
  // (core/jobs/query_condition.h); empty lifts it. On a parse error the
  // condition stays, the error is shown in the status line, false returned.
  bool set_condition(const QString& text);
  // Only the queries whose two top-1 outcomes are `agreement` (-1: all).
  // False without a second method.
  bool set_agreement_filter(int agreement);
  // The rows as CSV (atomically), in their order and filter, every column
  // as shown. Throws StunError on a failed write.
  void export_rows(const std::filesystem::path& path) const;

  QTableView* table() const { return table_; }
  QueryFilterProxy* proxy() const { return proxy_; }
  QueryTableModel* model() const { return model_; }
  QLineEdit* condition_edit() const { return condition_; }
  QComboBox* agreement_box() const { return agreement_box_; }

 private:
  // The session or its methods changed: the condition is lifted, the
  // columns follow.
  void session_changed();
  // The second method changed: its columns and the agreement filter's entries.
  void second_changed();
  // "N of M queries" with the condition and the filters in force.
  void update_status(const QString& filter = {});
  void size_attribute_columns();
  void apply_agreement();

  ViewState* state_ = nullptr;
  const Session* shown_ = nullptr;  // the session of the condition in force
  QTableView* table_;
  QueryTableModel* model_;
  QueryFilterProxy* proxy_;
  QuerySelection* selection_;
  QLabel* status_;
  QLineEdit* condition_;
  QComboBox* agreement_box_;
  QString condition_text_;  // the condition in force (canonical), empty for none
  int agreement_ = -1;      // the agreement filter in force (-1 none)
};

}  // namespace stun::ui
