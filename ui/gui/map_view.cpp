#include "ui/gui/map_view.h"

#include <QChart>
#include <QLineSeries>
#include <QMenu>
#include <QMouseEvent>
#include <QScatterSeries>
#include <QValueAxis>
#include <QWheelEvent>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ui/charts/map_chart.h"
#include "ui/charts/style.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

constexpr const char* kSelected = "selected";
constexpr const char* kCurrentLine = "current query to top-1";
constexpr const char* kDatabaseMark = "database image";
constexpr int kDragPixels = 4;

template <class T>
T* series_named(QChart* chart, const QString& name) {
  for (QAbstractSeries* s : chart->series()) {
    if (s->name() == name) return qobject_cast<T*>(s);
  }
  return nullptr;
}

QValueAxis* value_axis(QChart* c, Qt::Orientation o) {
  return qobject_cast<QValueAxis*>(c->axes(o).value(0));
}

}  // namespace

MapView::MapView(QWidget* parent) : FigureView(parent) { setObjectName("map_view"); }

QChart* MapView::chart() const { return figure() ? figure()->chart("map") : nullptr; }

void MapView::set_method(const Session* session, int method) {
  session_ = session;
  method_ = method;
  if (!session_ || method_ < 0 || method_ >= int(session_->methods.size())) {
    set_figure(nullptr);
    return;
  }
  const PlaceDataset& d = session_->run.dataset;
  // The south-west corner the map chart measures positions from.
  const UtmBounds box = utm_bounds(d);
  origin_ =
      box.empty ? QPointF(0, 0) : QPointF(std::floor(box.min_east), std::floor(box.min_north));
  auto fig = make_map_figure(session_->methods[size_t(method_)], session_->run);
  QChart* c = fig->chart("map");
  QValueAxis* x = value_axis(c, Qt::Horizontal);
  QValueAxis* y = value_axis(c, Qt::Vertical);
  for (QAbstractSeries* s : c->series()) {
    if (auto* sc = qobject_cast<QScatterSeries*>(s); sc && s->name() != "database") {
      connect(sc, &QScatterSeries::clicked, this,
              [this](const QPointF& p) { emit query_clicked(query_at(p)); });
    }
  }
  // The selection and the current query's line to its top-1, on top.
  auto* selected = new QScatterSeries;
  selected->setName(kSelected);
  selected->setMarkerSize(7.0);
  selected->setColor(Qt::transparent);
  selected->setBorderColor(QColor(20, 20, 20));
  auto* line = new QLineSeries;
  line->setName(kCurrentLine);
  QPen pen(QColor(20, 20, 20));
  pen.setWidthF(2.0);
  line->setPen(pen);
  line->setPointsVisible(true);
  auto* mark = new QScatterSeries;
  mark->setName(kDatabaseMark);
  mark->setMarkerShape(QScatterSeries::MarkerShapeRotatedRectangle);
  mark->setMarkerSize(13.0);
  mark->setColor(QColor(243, 156, 18));
  mark->setBorderColor(QColor(20, 20, 20));
  ::stun::ui::attach(c, selected, x, y);
  ::stun::ui::attach(c, line, x, y);
  ::stun::ui::attach(c, mark, x, y);
  hide_from_legend(c, selected);
  hide_from_legend(c, mark);
  // The whole map: the square window the chart was made with.
  home_centre_ = QPointF((x->min() + x->max()) / 2, (y->min() + y->max()) / 2);
  home_half_ = std::max(x->max() - x->min(), y->max() - y->min()) / 2;
  centre_ = home_centre_;
  half_ = home_half_;
  connect(c, &QChart::plotAreaChanged, this, &MapView::apply_window);
  set_figure(std::move(fig));
  set_database_mark(mark_);
  show_selection();
}

void MapView::attach(const ViewContext& c) {
  ViewState* state = c.state;
  QuerySelection* selection = c.selection;
  observe(selection);
  connect(state, &ViewState::detaching, this, [this] { set_method(nullptr, -1); });
  connect(state, &ViewState::method_changed, this, [this, state](int method) {
    set_method(state->charts(), method);
    mark_slice(this, *state);
  });
  connect(state, &ViewState::database_image_changed, this, &MapView::set_database_mark);
  connect(this, &MapView::query_clicked, selection,
          [selection](int64_t q) { selection->request_current(selection->to_whole(q)); });
}

void MapView::add_menu_actions(QMenu& menu) {
  menu.addAction(tr("Reset the &map view"), this, &MapView::reset_view);
}

View* make_map_view() { return new MapView; }

void MapView::observe(const QuerySelection* selection) {
  if (selection_) disconnect(selection_, nullptr, this, nullptr);
  selection_ = selection;
  if (!selection_) return;
  connect(selection_, &QuerySelection::selection_changed, this, &MapView::show_selection);
  connect(selection_, &QuerySelection::current_changed, this, &MapView::show_selection);
  show_selection();
}

void MapView::show_selection() {
  if (!selection_ || !session_ || method_ < 0) return;
  const std::vector<int64_t> at = selection_->to_charts({selection_->current()});
  set_selection(selection_->to_charts(selection_->selected()), at.empty() ? -1 : at.front());
}

void MapView::set_database_mark(int64_t db) {
  mark_ = db;
  QChart* c = chart();
  if (!c || !session_) return;
  const PlaceDataset& d = session_->run.dataset;
  if (auto* s = series_named<QScatterSeries>(c, kDatabaseMark)) {
    QList<QPointF> pts;
    if (db >= 0 && db < d.num_db())
      pts.append(QPointF(d.utm_db(db, 0) - origin_.x(), d.utm_db(db, 1) - origin_.y()));
    s->replace(pts);
  }
}

void MapView::set_selection(const std::vector<int64_t>& selected, int64_t current) {
  QChart* c = chart();
  if (!c || !session_) return;
  const PlaceDataset& d = session_->run.dataset;
  const QPointF o = origin_;
  if (auto* s = series_named<QScatterSeries>(c, kSelected)) {
    QList<QPointF> pts;
    for (int64_t q : selected) {
      if (pts.size() >= kMaxSelected) break;
      if (q >= 0 && q < d.num_queries())
        pts.append(QPointF(d.utm_q(q, 0) - o.x(), d.utm_q(q, 1) - o.y()));
    }
    s->replace(pts);
  }
  if (auto* line = series_named<QLineSeries>(c, kCurrentLine)) {
    QList<QPointF> pts;
    if (current >= 0 && current < d.num_queries()) {
      const int64_t db = session_->methods[size_t(method_)].record->retrieval.preds(current, 0);
      if (db >= 0 && db < d.num_db())
        pts = {QPointF(d.utm_q(current, 0) - o.x(), d.utm_q(current, 1) - o.y()),
               QPointF(d.utm_db(db, 0) - o.x(), d.utm_db(db, 1) - o.y())};
    }
    line->replace(pts);
  }
}

int64_t MapView::query_at(QPointF p) const {
  if (!session_) return -1;
  const PlaceDataset& d = session_->run.dataset;
  int64_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int64_t q = 0; q < d.num_queries(); ++q) {
    const double dist =
        std::hypot(d.utm_q(q, 0) - origin_.x() - p.x(), d.utm_q(q, 1) - origin_.y() - p.y());
    if (dist < best_d) best_d = dist, best = q;
  }
  return best;
}

QPointF MapView::map_point(QPoint pos) const {
  QChart* c = chart();
  if (!c) return {};
  return c->mapToValue(c->mapFromScene(mapToScene(pos)));
}

void MapView::zoom(double factor, QPointF at) {
  if (!chart() || !(factor > 0)) return;
  // Between a street (a metre per 100 pixels) and twice the whole map.
  const double half = std::clamp(half_ / factor, 1.0, 2.0 * home_half_);
  const double f = half_ / half;
  centre_ = at + (centre_ - at) / f;
  half_ = half;
  apply_window();
}

void MapView::pan(QPointF metres) {
  centre_ += metres;
  apply_window();
}

void MapView::reset_view() {
  centre_ = home_centre_;
  half_ = home_half_;
  apply_window();
}

void MapView::laid_out() { apply_window(); }

namespace {

// A round tick step, 1, 2 or 5 times a power of ten, giving at most about
// `intervals` intervals over `span`.
double round_tick_step(double span, int intervals) {
  const double raw = std::max(span, 1e-9) / intervals;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw * (1 - 1e-9)) return m * p;
  return 10 * p;
}

// Ticks at round metres (..., -1000, 0, 1000, ...) whatever the window: a
// fixed tick count over a zoomed or panned range labelled -1002, -1, 999.
void round_ticks(QValueAxis* axis) {
  axis->setTickType(QValueAxis::TicksDynamic);
  axis->setTickAnchor(0.0);
  axis->setTickInterval(round_tick_step(axis->max() - axis->min(), 6));
}

}  // namespace

void MapView::apply_window() {
  QChart* c = chart();
  if (!c || applying_) return;
  // Setting a range can change the axis labels' width and so the plot area,
  // which calls back here: the loop settles it (a few passes at most)
  // instead of recursing without end when two label widths alternate.
  applying_ = true;
  for (int pass = 0; pass < 4; ++pass) {
    QValueAxis* x = value_axis(c, Qt::Horizontal);
    QValueAxis* y = value_axis(c, Qt::Vertical);
    const QRectF area = c->plotArea();
    if (!x || !y || area.height() <= 0 || area.width() <= 0) break;
    // Equal metres per pixel on both axes, whatever the tab's shape: the
    // longer side shows more metres.
    const double aspect = area.width() / area.height();
    const double hx = aspect >= 1 ? half_ * aspect : half_,
                 hy = aspect >= 1 ? half_ : half_ / aspect;
    const double eps = 1e-9 * std::max(1.0, half_);
    if (std::abs(x->min() - (centre_.x() - hx)) > eps ||
        std::abs(x->max() - (centre_.x() + hx)) > eps)
      x->setRange(centre_.x() - hx, centre_.x() + hx);
    if (std::abs(y->min() - (centre_.y() - hy)) > eps ||
        std::abs(y->max() - (centre_.y() + hy)) > eps)
      y->setRange(centre_.y() - hy, centre_.y() + hy);
    round_ticks(x);
    round_ticks(y);
    if (c->plotArea() == area) break;
  }
  applying_ = false;
}

void MapView::add_context_actions(QMenu& menu) {
  menu.addAction(tr("Reset view"), this, &MapView::reset_view);
}

void MapView::wheelEvent(QWheelEvent* event) {
  if (!chart()) return;
  const double steps = event->angleDelta().y() / 120.0;
  if (steps == 0) return;
  zoom(std::pow(1.25, steps), map_point(event->position().toPoint()));
  event->accept();
}

void MapView::mousePressEvent(QMouseEvent* event) {
  if (event->button() == Qt::LeftButton) {
    pressed_ = true;
    panning_ = false;
    press_pos_ = event->pos();
  }
  FigureView::mousePressEvent(event);
}

void MapView::mouseMoveEvent(QMouseEvent* event) {
  if (pressed_ && (event->buttons() & Qt::LeftButton)) {
    if (!panning_ && (event->pos() - press_pos_).manhattanLength() >= kDragPixels) {
      panning_ = true;
      setCursor(Qt::ClosedHandCursor);
    }
    if (panning_) {
      // The map point under the press follows the cursor.
      pan(map_point(press_pos_) - map_point(event->pos()));
      press_pos_ = event->pos();
      event->accept();
      return;
    }
  }
  FigureView::mouseMoveEvent(event);
}

void MapView::mouseReleaseEvent(QMouseEvent* event) {
  const bool was_panning = panning_;
  pressed_ = panning_ = false;
  if (was_panning) {
    // A drag is not a click: the point under the release is not selected.
    unsetCursor();
    event->accept();
    return;
  }
  FigureView::mouseReleaseEvent(event);
}

void MapView::mouseDoubleClickEvent(QMouseEvent* event) {
  reset_view();
  event->accept();
}

}  // namespace stun::ui
