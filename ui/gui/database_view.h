#pragma once
// The database browser: every database image of the run with how often it
// is an evaluated query's top-1 for the current method, how often wrongly
// (a distractor), its metres to the nearest query and the mean uncertainty
// of the queries whose top-1 it is, sortable on every column. Selecting an
// image shows it, with the queries that have it in their top-k (green
// right, red wrong; activating one makes it the current query). Below, the
// hubness chart; clicking a bar selects the first image with that count.
// The image selected is announced (database_image_changed) for the map.

#include <QWidget>

#include <cstdint>
#include <memory>

#include "core/jobs/database_stats.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QDialog;
class QLabel;
class QListWidget;
class QSortFilterProxyModel;
class QTableView;
QT_END_NAMESPACE

namespace stun::ui {

struct Session;
class FigureView;
class DatabaseTableModel;

class DatabaseView : public QWidget, public View {
  Q_OBJECT
 public:
  explicit DatabaseView(QWidget* parent = nullptr);
  ~DatabaseView() override;

  // View: a dock tabified with the query browser, over the current method
  // at the pair view's k (ViewState::k); its image is the window's
  // database_image(), a query activated is asked for, and the window's
  // request for an image (the search box) raises the dock and shows it.
  QString name() const override { return "database_browser"; }
  QString title() const override { return tr("Database browser"); }
  Place place() const override { return Place::RightDock; }
  QWidget* widget() override { return this; }
  void attach(const ViewContext& context) override;
  // Raised in its dock area for the shot, then the dock before it again.
  QImage screenshot() override;

  // Shows `method` of `session` (null clears); `k` is the depth searched for
  // the queries that retrieved an image (the pair view's k).
  void set_method(const Session* session, int method, int k);
  void set_k(int k);
  // Selects database image `db` (scrolls to it, shows it); -1 clears.
  void select_database_image(int64_t db);
  int64_t current_database_image() const { return current_; }
  // Selects the first image, in descending top-1 order, that is the top-1
  // of exactly `count` queries (what a hubness bar click does).
  bool select_by_top1_count(int64_t count);
  // The selected image at full resolution in its own window (what a double
  // click on the image does); null when none is selected or it is missing.
  QDialog* open_full_image();

  const DatabaseStats& stats() const { return stats_; }
  QTableView* table() const { return table_; }
  QListWidget* retrievers() const { return retrievers_; }
  FigureView* hubness_view() const { return hubness_; }

 Q_SIGNALS:
  void query_activated(int64_t query);
  // The database image shown changed (-1: none).
  void database_image_changed(int64_t db);

 private:
  void show_current();
  bool eventFilter(QObject* watched, QEvent* event) override;

  const Session* session_ = nullptr;
  int method_ = -1;
  int k_ = 5;
  int64_t current_ = -1;
  DatabaseStats stats_;
  DatabaseTableModel* model_;
  QSortFilterProxyModel* proxy_;
  QTableView* table_;
  QLabel* summary_;
  QLabel* image_;
  QLabel* caption_;
  QListWidget* retrievers_;
  FigureView* hubness_;
};

}  // namespace stun::ui
