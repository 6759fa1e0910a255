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
#include "ui/charts/style.h"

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

// A styled chart with recall (0-1) and precision (0-1.05, ticks every 0.2)
// axes, for the threshold and the decision PR curves.
struct PrAxes {
  QChart* chart;
  QValueAxis* x;
  QValueAxis* y;
};
PrAxes precision_recall_chart(const char* name, const char* x_title, const char* y_title) {
  auto* chart = new QChart;
  chart->setObjectName(name);
  apply_chart_style(chart);
  auto* x = make_value_axis(x_title, 0.0, 1.0, "%.1f", 6);
  auto* y = make_value_axis(y_title, 0.0, 1.05, "%.1f", 8);
  y->setTickType(QValueAxis::TicksDynamic);
  y->setTickAnchor(0.0);
  y->setTickInterval(0.2);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  return {chart, x, y};
}

}  // namespace

QChart* make_pr_chart(const std::vector<MethodData>& methods) {
  auto [chart, x, y] = precision_recall_chart("pr", "recall (share of correct top-1 accepted)",
                                              "precision (share of accepted top-1 correct)");
  for (const auto& m : methods) {
    auto* s = line(m.label + " (AP " + fmt3(m.eval->pr.ap) + ")", m.colour);
    const PrCurve& pr = m.eval->pr;
    for (size_t i = 0; i < pr.recall.size(); ++i) s->append(pr.recall[i], pr.precision[i]);
    attach(chart, s, x, y);
  }
  fit_legend(chart);
  return chart;
}

std::unique_ptr<Figure> make_pr_figure(const std::vector<MethodData>& methods) {
  auto fig = std::make_unique<Figure>(
      "precision_recall", "Precision-recall of the top-1 match (thresholds on its distance)",
      one_chart_size(methods.size()));
  fig->add_chart(make_pr_chart(methods), 0, 0);
  return fig;
}

QChart* make_decision_chart(const std::vector<MethodData>& methods) {
  auto [chart, x, y] = precision_recall_chart("decision", "recall (correct top-1 matches accepted)",
                                              "precision (accepted top-1 correct)");
  for (const auto& m : methods) {
    if (!m.eval->has_uncertainty) continue;
    const DecisionCurve& d = m.eval->decision;
    auto* s = line(m.label + " (AUC-PR " + fmt3(d.auc_pr) +
                       (std::isfinite(d.auroc) ? ", AUROC " + fmt3(d.auroc) : QString()) + ")",
                   m.colour);
    s->append(0.0, 1.0);
    // At most ~800 points a curve (a Pittsburgh-sized split has thousands
    // of thresholds); the first and last are always kept.
    const size_t n = d.recall.size(), step = std::max<size_t>(1, n / 800);
    for (size_t i = 0; i < n; i += step) s->append(d.recall[i], d.precision[i]);
    if (n > 0 && (n - 1) % step != 0) s->append(d.recall.back(), d.precision.back());
    attach(chart, s, x, y);
  }
  fit_legend(chart);
  return chart;
}

std::unique_ptr<Figure> make_decision_figure(const std::vector<MethodData>& methods) {
  auto fig = std::make_unique<Figure>(
      "decision_pr",
      "Accepting the top-1 match when its uncertainty is at most t: precision against recall",
      one_chart_size(methods.size()));
  fig->add_chart(make_decision_chart(methods), 0, 0);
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
  auto* x = make_value_axis("fraction removed (most uncertain first)", 0.0, fmax + 0.02, "%.1f", 6);
  x->setTickType(QValueAxis::TicksDynamic);
  x->setTickAnchor(0.0);
  x->setTickInterval(0.1);
  auto* y = make_round_axis("recall@1 of the remaining queries", y0, y1);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  // With many methods one legend entry stands for every dashed oracle curve.
  const bool one_oracle_entry = methods.size() > 3;
  // The improvement labels at the curves' ends, pushed apart vertically so
  // that close curves keep readable labels (the text moves, not the curve).
  std::vector<std::pair<double, size_t>> ends;
  for (size_t i = 0; i < methods.size(); ++i) {
    const CleaningCurve& c = methods[i].eval->cleaning;
    if (!c.fractions.empty()) ends.emplace_back(c.recall1.back(), i);
  }
  std::sort(ends.begin(), ends.end());
  const double gap = (y->max() - y->min()) * 0.055;
  std::vector<double> label_y(methods.size(), 0.0);
  for (size_t k = 0; k < ends.size(); ++k) {
    double v = ends[k].first;
    if (k > 0) v = std::max(v, label_y[ends[k - 1].second] + gap);
    label_y[ends[k].second] = v;
  }
  for (size_t mi = 0; mi < methods.size(); ++mi) {
    const MethodData& m = methods[mi];
    const CleaningCurve& c = m.eval->cleaning;
    auto* s = line(m.label, m.colour);
    auto* oracle = line(m.label + " oracle", m.colour, Qt::DashLine, 1.2);
    for (size_t i = 0; i < c.fractions.size(); ++i) {
      s->append(c.fractions[i], c.recall1[i]);
      oracle->append(c.fractions[i], c.oracle[i]);
    }
    s->setPointsVisible(true);
    s->setMarkerSize(4.0);
    attach(chart, s, x, y);
    attach(chart, oracle, x, y);
    if (one_oracle_entry) hide_from_legend(chart, oracle);
    if (c.fractions.empty()) continue;
    auto* label = new QScatterSeries;
    label->setName(m.label + " improvement");
    label->append(c.fractions.back(), label_y[mi]);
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
  if (one_oracle_entry) {
    // No points: only its legend entry, "dashed = oracle" for every method.
    auto* key = line("oracle (dashed)", kIdealColour, Qt::DashLine, 1.2);
    attach(chart, key, x, y);
  }
  fit_legend(chart);
  return chart;
}

std::unique_ptr<Figure> make_cleaning_figure(const std::vector<MethodData>& methods) {
  auto fig = std::make_unique<Figure>(
      "query_cleaning", "Query cleaning: recall@1 as the most uncertain queries are removed",
      one_chart_size(methods.size() > 3 ? methods.size() + 1 : 2 * methods.size()));
  fig->add_chart(make_cleaning_chart(methods), 0, 0);
  return fig;
}

std::unique_ptr<Figure> make_training_figure(const TrainingCurves& curves) {
  const QString run = shown_text(curves.name);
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
      QString label = shown_text(name);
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
    auto* x = make_value_axis("epoch", e0, e1, "%d", int(std::min<double>(e1 - e0, 10.0)) + 1);
    auto* y = make_round_axis(losses ? "loss (training objective)" : "fraction of queries", lo, hi);
    chart->addAxis(x, Qt::AlignBottom);
    chart->addAxis(y, Qt::AlignLeft);
    for (QLineSeries* s : made) attach(chart, s, x, y);
    fig->add_chart(chart, 0, col++);
  }
  return fig;
}

}  // namespace stun::ui
