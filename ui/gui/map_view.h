#pragma once
// The Map tab: database and query positions of the current method (from
// ui/charts' map chart, the report's figure), the shared selection and the
// current query's line to its top-1 drawn on top. It fills its tab with
// equal metres on both axes; the wheel zooms about the cursor, dragging
// pans, a double click or the context menu's "Reset view" shows the whole
// map again. A click on a query selects it (query_clicked); the selection
// it shows is the window's, observed (QuerySelection). The database
// browser's image is marked with a diamond.

#include <QPointF>

#include <cstdint>
#include <vector>

#include "ui/gui/figure_view.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QChart;
QT_END_NAMESPACE

namespace stun::ui {

class QuerySelection;
struct Session;

class MapView : public FigureView, public View {
  Q_OBJECT
 public:
  explicit MapView(QWidget* parent = nullptr);

  // View: the current method of the charts' session, the window's selection
  // and the database browser's image; a click asks for its query.
  QString name() const override { return "map"; }
  QString title() const override { return tr("Map"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return this; }
  void attach(const ViewContext& context) override;
  void add_menu_actions(QMenu& menu) override;

  // Shows method `method` of `session` (nullptr: nothing), at the whole map.
  void set_method(const Session* session, int method);
  // Follows `selection` (the window's one selection; null: none): rings
  // its selected queries and draws the current one's line whenever it
  // changes, and when a method is shown.
  void observe(const QuerySelection* selection);
  // Rings the selected queries (at most kMaxSelected) and draws the line
  // from `current` (-1: none) to its top-1; chart queries of the session shown.
  void set_selection(const std::vector<int64_t>& selected, int64_t current);
  static constexpr int kMaxSelected = 2000;
  // Marks database image `db` (-1: none), the database browser's selection.
  void set_database_mark(int64_t db);
  int64_t database_mark() const { return mark_; }

  // The metres shown: the window's centre and half its height (relative to
  // the map's south-west origin, as the axes are).
  QPointF centre() const { return centre_; }
  double half_height() const { return half_; }
  // Zooms by `factor` (>1: closer) keeping the map point `at` in place.
  void zoom(double factor, QPointF at);
  // Moves the window by `metres`.
  void pan(QPointF metres);
  void reset_view();
  // The query nearest to the map point `p` (-1 when none).
  int64_t query_at(QPointF p) const;
  // The map point (metres from the origin) under viewport pixel `pos`.
  QPointF map_point(QPoint pos) const;

 Q_SIGNALS:
  void query_clicked(int64_t query);

 protected:
  void laid_out() override;
  void add_context_actions(QMenu& menu) override;
  void wheelEvent(QWheelEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;
  void mouseMoveEvent(QMouseEvent* event) override;
  void mouseReleaseEvent(QMouseEvent* event) override;
  void mouseDoubleClickEvent(QMouseEvent* event) override;

 private:
  QChart* chart() const;
  void apply_window();
  // set_selection() from the observed selection, in the shown session's queries.
  void show_selection();

  const Session* session_ = nullptr;
  const QuerySelection* selection_ = nullptr;
  int method_ = -1;
  int64_t mark_ = -1;
  QPointF origin_;          // UTM of the map's south-west corner
  QPointF home_centre_;     // the whole map
  double home_half_ = 1.0;  // half height (and width) of the whole map
  QPointF centre_;
  double half_ = 1.0;
  QPoint press_pos_;
  bool pressed_ = false, panning_ = false;
  bool applying_ = false;  // apply_window() is running (plot-area changes call back)
};

}  // namespace stun::ui
