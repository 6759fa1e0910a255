#include "ui/charts/map_chart.h"

#include <QChart>
#include <QLegend>
#include <QPen>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>
#include <vector>

namespace stun::ui {
namespace {

QScatterSeries* points(const QString& name, QColor fill, double size,
                       QScatterSeries::MarkerShape shape = QScatterSeries::MarkerShapeCircle) {
  auto* s = new QScatterSeries;
  s->setName(name);
  s->setMarkerShape(shape);
  s->setMarkerSize(size);
  s->setColor(fill);
  s->setBorderColor(fill.darker(115));
  return s;
}

}  // namespace

std::vector<int64_t> map_database_points(const MatrixD& utm, int64_t budget, double* cell_m) {
  if (cell_m) *cell_m = 0;
  std::vector<int64_t> rows;
  if (utm.rows <= budget) {
    rows.resize(size_t(utm.rows));
    for (int64_t i = 0; i < utm.rows; ++i) rows[size_t(i)] = i;
    return rows;
  }
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (int64_t i = 0; i < utm.rows; ++i) {
    x0 = std::min(x0, utm(i, 0)), x1 = std::max(x1, utm(i, 0));
    y0 = std::min(y0, utm(i, 1)), y1 = std::max(y1, utm(i, 1));
  }
  const double span = std::max({x1 - x0, y1 - y0, 1e-9});
  for (double cell = span / 2048;; cell *= 2) {
    // Cells are keyed by their column and row; at most 2048^2 of them.
    std::unordered_set<uint64_t> seen;
    rows.clear();
    for (int64_t i = 0; i < utm.rows; ++i) {
      const auto cx = uint64_t(std::floor((utm(i, 0) - x0) / cell));
      const auto cy = uint64_t(std::floor((utm(i, 1) - y0) / cell));
      if (seen.insert((cx << 32) | cy).second) rows.push_back(i);
      if (int64_t(rows.size()) > budget) break;
    }
    if (int64_t(rows.size()) <= budget) {
      if (cell_m) *cell_m = cell;
      return rows;
    }
  }
}

QChart* make_map_chart(const MethodData& method, const RunFile& run) {
  const PlaceDataset& d = run.dataset;
  const MethodEvaluation& e = *method.eval;
  auto* chart = new QChart;
  chart->setObjectName("map");
  apply_chart_style(chart);

  const UtmBounds box = utm_bounds(d);
  double x0 = box.min_east, y0 = box.min_north, x1 = box.max_east, y1 = box.max_north;
  if (box.empty) x0 = y0 = 0, x1 = y1 = 1;
  const double ox = std::floor(x0), oy = std::floor(y0);
  // Equal metres on both axes: a square window around the data.
  const double half = 0.54 * std::max({x1 - x0, y1 - y0, 1.0});
  const double cx = (x0 + x1) / 2 - ox, cy = (y0 + y1) / 2 - oy;
  auto* x = make_value_axis("easting (m) from " + QString::number(ox, 'f', 0), cx - half, cx + half,
                            "%.0f", 6);
  auto* y = make_value_axis("northing (m) from " + QString::number(oy, 'f', 0), cy - half,
                            cy + half, "%.0f", 6);
  x->applyNiceNumbers();
  y->applyNiceNumbers();
  chart->legend()->setAlignment(Qt::AlignRight);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);

  auto* db = points("database", kDatabaseColour, 3.0);
  db->setBorderColor(Qt::transparent);
  const std::vector<int64_t> shown = map_database_points(d.utm_db);
  QList<QPointF> db_points;
  db_points.reserve(qsizetype(shown.size()));
  for (int64_t i : shown) db_points.append(QPointF(d.utm_db(i, 0) - ox, d.utm_db(i, 1) - oy));
  prefer_light_markers(db, qsizetype(db_points.size()));
  db->replace(db_points);
  attach(chart, db, x, y);

  if (e.has_uncertainty) {
    std::vector<int64_t> order = e.queries;
    std::stable_sort(order.begin(), order.end(),
                     [&](int64_t a, int64_t b) { return e.u[size_t(a)] < e.u[size_t(b)]; });
    const size_t n = order.size();
    // The levels' boundaries (the smallest u, each next level's first u, the
    // largest u), labelled with as many significant digits as they need to
    // differ: uncertainties of 1.0000x are common.
    std::vector<double> bounds;
    for (int level = 0; level < kMapLevels && n > 0; ++level) {
      const size_t from = n * size_t(level) / kMapLevels, to = n * size_t(level + 1) / kMapLevels;
      if (from < to) bounds.push_back(e.u[size_t(order[from])]);
    }
    if (n > 0) bounds.push_back(e.u[size_t(order[n - 1])]);
    const QStringList labels = distinct_numbers(bounds);
    int label = 0;
    for (int level = 0; level < kMapLevels && n > 0; ++level) {
      const size_t from = n * size_t(level) / kMapLevels, to = n * size_t(level + 1) / kMapLevels;
      if (from >= to) continue;
      const QString name = "u " + labels[label] + "-" + labels[label + 1];
      ++label;
      auto* s = points(name, uncertainty_colour(double(level) / (kMapLevels - 1)), 5.0);
      for (size_t i = from; i < to; ++i) {
        const int64_t q = order[i];
        s->append(d.utm_q(q, 0) - ox, d.utm_q(q, 1) - oy);
      }
      attach(chart, s, x, y);
    }
  } else {
    auto* ok = points("correct", kCorrectColour, 5.0);
    auto* bad = points("wrong", kWrongColour, 5.0);
    for (int64_t q : e.queries) {
      (e.correct[size_t(q)] ? ok : bad)->append(d.utm_q(q, 0) - ox, d.utm_q(q, 1) - oy);
    }
    attach(chart, ok, x, y);
    attach(chart, bad, x, y);
  }
  auto* wrong = points("wrong top-1", Qt::transparent, 9.0);
  QPen ring(kWrongColour);
  ring.setWidthF(1.0);
  wrong->setPen(ring);
  for (int64_t q : e.queries) {
    if (!e.correct[size_t(q)]) wrong->append(d.utm_q(q, 0) - ox, d.utm_q(q, 1) - oy);
  }
  attach(chart, wrong, x, y);
  return chart;
}

std::unique_ptr<Figure> make_map_figure(const MethodData& method, const RunFile& run) {
  const QString what = method.eval->has_uncertainty ? "uncertainty" : "correctness";
  auto fig = std::make_unique<Figure>("map_" + method.label,
                                      "Positions: queries of " + method.label + " by " + what,
                                      QSizeF(504, 380));
  fig->add_chart(make_map_chart(method, run), 0, 0);
  return fig;
}

}  // namespace stun::ui
