#include "ui/charts/calibration_charts.h"

#include <QBarCategoryAxis>
#include <QBarSeries>
#include <QBarSet>
#include <QCategoryAxis>
#include <QChart>
#include <QLegend>
#include <QLegendMarker>
#include <QLineSeries>
#include <QPen>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>

#include "core/jobs/figure_data.h"
#include "core/util/error.h"

namespace stun::ui {
namespace {

QString fmt3(double v) { return QString::number(v, 'f', 3); }

// Bin-index axis with the targets as tick labels (every k-th when crowded).
QAbstractAxis* target_axis(const std::vector<double>& targets) {
  const int n = int(targets.size());
  auto* axis = new QCategoryAxis;
  style_axis(axis, "target confidence C_i (bin 1 = least uncertain)");
  axis->setLabelsPosition(QCategoryAxis::AxisLabelsPositionOnValue);
  axis->setStartValue(-0.5);
  const int step = std::max(1, (n + 9) / 10);
  for (int i = 0; i < n; i += step) axis->append(QString::number(targets[size_t(i)], 'f', 2), i);
  axis->setRange(-0.5, n - 0.5);
  return axis;
}

const Calibration& calibration_of(const MethodData& m, const MetricSpec& metric) {
  const Calibration* c = m.eval->calibration.find(metric);
  if (!c) throw StunError("metric " + metric.name() + " was not evaluated");
  return *c;
}

QLineSeries* per_bin_line(const QString& name, const std::vector<double>& values, QColor colour,
                          Qt::PenStyle style = Qt::SolidLine, double width = 1.6) {
  auto* s = new QLineSeries;
  s->setName(name);
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isnan(values[i])) s->append(double(i), values[i]);
  }
  QPen pen(colour);
  pen.setWidthF(width);
  pen.setStyle(style);
  s->setPen(pen);
  s->setPointsVisible(style == Qt::SolidLine);
  s->setMarkerSize(4.0);
  return s;
}

std::vector<double> as_double(const std::vector<int64_t>& v) {
  return std::vector<double>(v.begin(), v.end());
}

// One small per-bin chart of the panel: a line and its trend per series.
// NOLINTNEXTLINE(bugprone-easily-swappable-parameters): literals at each call
QChart* per_bin_chart(const QString& object_name, const QString& title, const QString& y_title,
                      const std::vector<std::pair<QString, std::vector<double>>>& series,
                      const std::vector<double>& weights) {
  auto* chart = new QChart;
  chart->setObjectName(object_name);
  apply_chart_style(chart, title);
  const int bins = int(weights.size());
  auto* x = make_value_axis("uncertainty bin (1 = least uncertain)", 0.5, bins + 0.5, "%d",
                            std::min(bins, 10) + 1);
  x->setTickType(QValueAxis::TicksDynamic);
  x->setTickAnchor(1);
  x->setTickInterval(std::max(1, (bins + 9) / 10));
  auto* y = make_value_axis(y_title, 0.0, 1.0, "%.1f", 6);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  std::vector<double> xs(static_cast<size_t>(bins));
  for (int i = 0; i < bins; ++i) xs[size_t(i)] = i + 1;
  int k = 0;
  for (const auto& [name, values] : series) {
    const QColor colour = method_colour(k++);
    auto* line = new QLineSeries;
    line->setName(name);
    for (int i = 0; i < bins; ++i) {
      if (!std::isnan(values[size_t(i)])) line->append(i + 1, values[size_t(i)]);
    }
    QPen pen(colour);
    pen.setWidthF(1.6);
    line->setPen(pen);
    line->setPointsVisible(true);
    line->setMarkerSize(4.0);
    attach(chart, line, x, y);
    const LinearTrend t = weighted_trend(xs, values, weights);
    if (t.valid) {
      auto* trend = new QLineSeries;
      trend->setName(name + " trend");
      trend->append(1, t.at(1));
      trend->append(bins, t.at(bins));
      QPen tp(colour);
      tp.setWidthF(1.0);
      tp.setStyle(Qt::DashLine);
      trend->setPen(tp);
      attach(chart, trend, x, y);
      hide_from_legend(chart, trend);
    }
  }
  return chart;
}

}  // namespace

QChart* make_reliability_chart(const std::vector<MethodData>& methods, const MetricSpec& metric) {
  STUN_CHECK(!methods.empty(), "reliability diagram without a method with uncertainty");
  auto* chart = new QChart;
  chart->setObjectName("reliability");
  apply_chart_style(chart);
  const std::vector<double>& targets = calibration_of(methods.front(), metric).target;
  const int bins = int(targets.size());
  QAbstractAxis* x = target_axis(targets);
  auto* y = make_value_axis(QString::fromStdString(metric.short_name()) + " of the bin's queries",
                            0.0, 1.05, "%.1f", 8);
  y->setTickType(QValueAxis::TicksDynamic);
  y->setTickAnchor(0.0);
  y->setTickInterval(0.2);
  int64_t max_count = 1;
  for (const auto& m : methods) {
    for (int64_t c : m.eval->calibration.bins.counts()) max_count = std::max(max_count, c);
  }
  // Counts take the lower third of the plot: the axis reaches 3x the tallest bar.
  auto* y_count = make_value_axis("queries per bin (bars)", 0.0, double(max_count) * 3.0, "%d", 4);
  y_count->setGridLineVisible(false);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  chart->addAxis(y_count, Qt::AlignRight);

  auto* bars = new QBarSeries;
  bars->setName("bin counts");
  bars->setBarWidth(0.8);
  for (const auto& m : methods) {
    auto* set = new QBarSet(m.label);
    for (int64_t c : m.eval->calibration.bins.counts()) set->append(double(c));
    QColor fill = m.colour;
    fill.setAlphaF(0.35);
    set->setColor(fill);
    set->setBorderColor(m.colour);
    bars->append(set);
  }
  attach(chart, bars, x, y_count);
  for (QBarSet* set : bars->barSets()) {
    for (auto* marker : chart->legend()->markers(bars)) {
      if (marker->label() == set->label()) hide_marker(marker);
    }
  }

  auto* ideal = per_bin_line("ideal (m = C)", targets, kIdealColour, Qt::DotLine, 1.2);
  attach(chart, ideal, x, y);
  for (const auto& m : methods) {
    const Calibration& c = calibration_of(m, metric);
    STUN_CHECK_EQ(int(c.per_bin.size()), bins, "methods differ in bin count");
    const QString name =
        m.label + " (ECE " + QString::fromStdString(metric.short_name()) + " " + fmt3(c.ece) + ")";
    attach(chart, per_bin_line(name, c.per_bin, m.colour), x, y);
  }
  fit_legend(chart);
  return chart;
}

std::unique_ptr<Figure> make_reliability_figure(const std::vector<MethodData>& methods,
                                                const MetricSpec& metric) {
  const QString metric_name = QString::fromStdString(metric.short_name());
  auto fig = std::make_unique<Figure>(
      "reliability_" + QString::fromStdString(metric.name()).replace('@', '_'),
      "Reliability diagram: " + metric_name + " per uncertainty bin",
      one_chart_size(methods.size() + 1));
  fig->add_chart(make_reliability_chart(methods, metric), 0, 0);
  return fig;
}

std::unique_ptr<Figure> make_bin_panel_figure(const MethodData& method) {
  STUN_CHECK(method.eval->has_uncertainty, "per-bin panel of a method without uncertainty");
  const MethodEvaluation& e = *method.eval;
  auto fig = std::make_unique<Figure>("bins_" + method.label, "Per-bin evaluation: " + method.label,
                                      QSizeF(576, 432));
  const std::vector<int64_t> counts = e.calibration.bins.counts();
  const std::vector<double> weights = as_double(counts);

  auto* count_chart = new QChart;
  count_chart->setObjectName("bin_counts");
  apply_chart_style(count_chart, "queries per bin");
  auto* cats = new QBarCategoryAxis;
  style_axis(cats, "uncertainty bin (1 = least uncertain)");
  QStringList labels;
  for (size_t i = 0; i < counts.size(); ++i) labels << QString::number(i + 1);
  cats->append(labels);
  const int64_t max_count = std::max<int64_t>(1, *std::max_element(counts.begin(), counts.end()));
  auto* y = make_value_axis("queries", 0.0, double(max_count) * 1.1, "%d", 5);
  count_chart->addAxis(cats, Qt::AlignBottom);
  count_chart->addAxis(y, Qt::AlignLeft);
  auto* bars = new QBarSeries;
  bars->setName("queries per bin");
  auto* set = new QBarSet("queries");
  for (int64_t c : counts) set->append(double(c));
  set->setColor(method.colour);
  set->setBorderColor(method.colour.darker());
  bars->append(set);
  attach(count_chart, bars, cats, y);
  count_chart->legend()->setVisible(false);
  fig->add_chart(count_chart, 0, 0);

  std::vector<std::pair<QString, std::vector<double>>> recall, map, ap;
  for (const Calibration& c : e.calibration.metrics) {
    const QString n = QString::fromStdString(c.metric.short_name());
    if (c.metric.kind == MetricSpec::Kind::Recall) recall.emplace_back(n, c.per_bin);
    if (c.metric.kind == MetricSpec::Kind::Map) map.emplace_back(n, c.per_bin);
    if (c.metric.kind == MetricSpec::Kind::Ap) ap.emplace_back(n, c.per_bin);
  }
  fig->add_chart(per_bin_chart("recall", "recall@N per bin", "recall@N", recall, weights), 0, 1);
  fig->add_chart(per_bin_chart("map", "mAP@N per bin", "mAP@N", map, weights), 1, 0);
  fig->add_chart(per_bin_chart("ap", "AP per bin", "AP", ap, weights), 1, 1);
  return fig;
}

}  // namespace stun::ui
