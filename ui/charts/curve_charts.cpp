#include "ui/charts/curve_charts.h"

#include <QChart>
#include <QLegend>
#include <QLineSeries>
#include <QPen>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>
#include <limits>

namespace stun::ui {
namespace {

QString fmt3(double v) { return QString::number(v, 'f', 3); }

QLineSeries* line(const QString& name, QColor colour, Qt::PenStyle style = Qt::SolidLine,
                  double width = 1.6) {
  auto* s = new QLineSeries;
  s->setName(name);
  QPen pen(colour);
  pen.setWidthF(width);
  pen.setStyle(style);
  s->setPen(pen);
  return s;
}

// A range that holds [lo, hi] with a margin, snapped to `step`.
std::pair<double, double> padded(double lo, double hi, double step) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (hi - lo < step) {
    lo -= step / 2;
    hi += step / 2;
  }
  return {std::floor(lo / step) * step, std::ceil(hi / step) * step};
}

}  // namespace

QChart* make_pr_chart(const std::vector<MethodData>& methods) {
  auto* chart = new QChart;
  chart->setObjectName("pr");
  apply_chart_style(chart);
  auto* x = make_value_axis("recall (share of correct top-1 accepted)", 0.0, 1.0, "%.1f", 6);
  auto* y = make_value_axis("precision (share of accepted top-1 correct)", 0.0, 1.05, "%.1f", 8);
  y->setTickType(QValueAxis::TicksDynamic);
  y->setTickAnchor(0.0);
  y->setTickInterval(0.2);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  for (const auto& m : methods) {
    auto* s = line(m.name + " (AP " + fmt3(m.eval->pr.ap) + ")", m.colour);
    const PrCurve& pr = m.eval->pr;
    for (size_t i = 0; i < pr.recall.size(); ++i) s->append(pr.recall[i], pr.precision[i]);
    attach(chart, s, x, y);
  }
  return chart;
}

std::unique_ptr<Figure> make_pr_figure(const std::vector<MethodData>& methods) {
  auto fig = std::make_unique<Figure>(
      "precision_recall", "Precision-recall of the top-1 match (thresholds on its distance)",
      QSizeF(432, 324));
  fig->add_chart(make_pr_chart(methods), 0, 0);
  return fig;
}

QChart* make_cleaning_chart(const std::vector<MethodData>& methods) {
  auto* chart = new QChart;
  chart->setObjectName("cleaning");
  apply_chart_style(chart);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, fmax = 0.9;
  for (const auto& m : methods) {
    const CleaningCurve& c = m.eval->cleaning;
    for (double v : c.recall1) lo = std::min(lo, v), hi = std::max(hi, v);
    for (double v : c.oracle) lo = std::min(lo, v), hi = std::max(hi, v);
    if (!c.fractions.empty()) fmax = std::max(fmax, c.fractions.back());
  }
  auto [y0, y1] = padded(lo, hi + 0.05, 0.1);
  y0 = std::max(0.0, y0);
  y1 = std::min(1.1, y1);
  auto* x = make_value_axis("fraction of queries removed (most uncertain first)", 0.0, fmax + 0.02,
                            "%.1f", 6);
  x->setTickType(QValueAxis::TicksDynamic);
  x->setTickAnchor(0.0);
  x->setTickInterval(0.1);
  auto* y = make_value_axis("recall@1 of the remaining queries", y0, y1, "%.1f", 6);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  for (const auto& m : methods) {
    const CleaningCurve& c = m.eval->cleaning;
    auto* s = line(m.name, m.colour);
    auto* oracle = line(m.name + " oracle", m.colour, Qt::DashLine, 1.2);
    for (size_t i = 0; i < c.fractions.size(); ++i) {
      s->append(c.fractions[i], c.recall1[i]);
      oracle->append(c.fractions[i], c.oracle[i]);
    }
    s->setPointsVisible(true);
    s->setMarkerSize(4.0);
    attach(chart, s, x, y);
    attach(chart, oracle, x, y);
    if (c.fractions.empty()) continue;
    auto* label = new QScatterSeries;
    label->setName(m.name + " improvement");
    label->append(c.fractions.back(), c.recall1.back());
    label->setMarkerSize(1.0);
    label->setColor(Qt::transparent);
    label->setBorderColor(Qt::transparent);
    label->setPointLabelsFormat((c.improvement >= 0 ? "+" : "") + fmt3(c.improvement));
    label->setPointLabelsVisible(true);
    label->setPointLabelsColor(m.colour.darker(130));
    QFont f = figure_font(FontRole::Label);
    f.setBold(true);
    label->setPointLabelsFont(f);
    label->setPointLabelsClipping(false);
    attach(chart, label, x, y);
    hide_from_legend(chart, label);
  }
  return chart;
}

std::unique_ptr<Figure> make_cleaning_figure(const std::vector<MethodData>& methods) {
  auto fig = std::make_unique<Figure>(
      "query_cleaning", "Query cleaning: recall@1 as the most uncertain queries are removed",
      QSizeF(432, 324));
  fig->add_chart(make_cleaning_chart(methods), 0, 0);
  return fig;
}

std::unique_ptr<Figure> make_training_figure(const TrainingCurves& curves) {
  const QString run = QString::fromStdString(curves.name);
  auto fig = std::make_unique<Figure>("training_" + run, "Training: " + run, QSizeF(576, 252));
  std::vector<double> epochs;
  size_t length = 0;
  for (const auto& [name, values] : curves.series) {
    if (name == "epoch") epochs = values;
    length = std::max(length, values.size());
  }
  if (epochs.empty()) {
    for (size_t i = 0; i < length; ++i) epochs.push_back(double(i + 1));
  } else if (*std::min_element(epochs.begin(), epochs.end()) == 0.0) {
    for (double& e : epochs) e += 1;  // the trainers count epochs from 0; show 1, 2, ...
  }
  double e0 = epochs.empty() ? 0.0 : *std::min_element(epochs.begin(), epochs.end());
  double e1 = epochs.empty() ? 1.0 : *std::max_element(epochs.begin(), epochs.end());
  if (e1 <= e0) e1 = e0 + 1;

  int col = 0;
  for (const bool losses : {true, false}) {
    auto* chart = new QChart;
    chart->setObjectName(losses ? "loss" : "metrics");
    apply_chart_style(chart, losses ? "training loss per epoch" : "validation per epoch");
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    std::vector<QLineSeries*> made;
    int k = 0;
    for (const auto& [name, values] : curves.series) {
      if (name == "epoch") continue;
      // Left: the loss. Right: the validation fractions (recall@1, ECE);
      // bookkeeping series (tuples, seconds, learning rate, sigma^2 range)
      // stay in the run file but would only flatten the axes here.
      const bool is_loss = name.find("loss") != std::string::npos;
      const bool is_validation =
          name.find("recall") != std::string::npos || name.find("ece") != std::string::npos;
      if (losses ? !is_loss : !is_validation) continue;
      QString label = QString::fromStdString(name);
      if (name == "recall@1") label = "validation recall@1";
      if (name == "ece_recall@1") label = "validation ECE r@1";
      auto* s = line(label, method_colour(k++));
      for (size_t i = 0; i < values.size() && i < epochs.size(); ++i) {
        if (!std::isfinite(values[i])) continue;
        s->append(epochs[i], values[i]);
        lo = std::min(lo, values[i]);
        hi = std::max(hi, values[i]);
      }
      s->setPointsVisible(true);
      s->setMarkerSize(4.0);
      made.push_back(s);
    }
    if (made.empty()) {
      delete chart;
      continue;
    }
    if (!losses) lo = std::min(lo, 0.0);
    const double span = std::isfinite(hi - lo) && hi > lo ? hi - lo : 1.0;
    auto* x = make_value_axis("epoch", e0, e1, "%d", int(std::min<double>(e1 - e0, 10.0)) + 1);
    auto* y = make_value_axis(losses ? "loss (training objective)" : "fraction of queries",
                              lo - 0.05 * span, hi + 0.05 * span, "%.3g", 6);
    chart->addAxis(x, Qt::AlignBottom);
    chart->addAxis(y, Qt::AlignLeft);
    for (QLineSeries* s : made) attach(chart, s, x, y);
    fig->add_chart(chart, 0, col++);
  }
  return fig;
}

}  // namespace stun::ui
