#include "ui/charts/attribute_charts.h"

#include <QChart>
#include <QLineSeries>
#include <QPen>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>

#include "core/eval/rank_correlation.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/util/error.h"
#include "ui/charts/style.h"

namespace stun::ui {
namespace {

// [lo, hi] with a 4% margin (a constant gets a unit-wide range).
std::pair<double, double> margin(double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (hi <= lo) return {lo - 0.5, hi + 0.5};
  const double pad = (hi - lo) * 0.04;
  return {lo - pad, hi + pad};
}

// A tick format with as many decimals as ticks `step` apart need: a
// collapsed student's 1.00001-1.00040 must not all read "1".
QString format_for(double lo, double hi, int ticks) {
  const double step = (hi - lo) / std::max(1, ticks - 1);
  const int decimals = step > 0 ? std::clamp(int(std::ceil(-std::log10(step))), 0, 9) : 3;
  return QString("%.%1f").arg(decimals);
}

QScatterSeries* points(const QString& name, QColor colour) {
  auto* s = new QScatterSeries;
  s->setName(name);
  s->setMarkerSize(4.0);
  colour.setAlpha(150);
  s->setColor(colour);
  s->setBorderColor(Qt::transparent);
  return s;
}

}  // namespace

std::unique_ptr<Figure> make_attribute_figure(const MethodData& method, const Attribute& a) {
  const AttributeScatter s = attribute_scatter(*method.eval, a);
  const QString attr = shown_text(a.name);
  const QString rho =
      std::isfinite(s.rho) ? QString::asprintf("%+.3f", s.rho) : QString("undefined");
  auto fig =
      std::make_unique<Figure>("attribute_" + method.label + "_" + attr,
                               QString("%1: uncertainty against %2 (Spearman's rho %3, %4 queries)")
                                   .arg(method.label, attr, rho)
                                   .arg(s.queries.size()),
                               one_chart_size(3));
  auto* chart = new QChart;
  chart->setObjectName("attribute_scatter");
  apply_chart_style(chart);
  double x0 = 0, x1 = 1, u0 = 0, u1 = 1;
  if (!s.x.empty()) {
    const auto [xa, xb] = std::minmax_element(s.x.begin(), s.x.end());
    const auto [ua, ub] = std::minmax_element(s.u.begin(), s.u.end());
    std::tie(x0, x1) = margin(*xa, *xb);
    std::tie(u0, u1) = margin(*ua, *ub);
  }
  auto* x = make_value_axis(attr, x0, x1, format_for(x0, x1, 6), 6);
  auto* y = make_value_axis("uncertainty", u0, u1, format_for(u0, u1, 6), 6);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  QScatterSeries* right = points("correct", kCorrectColour);
  QScatterSeries* wrong = points("wrong", kWrongColour);
  for (size_t i = 0; i < s.x.size(); ++i) (s.correct[i] ? right : wrong)->append(s.x[i], s.u[i]);
  attach(chart, right, x, y);
  attach(chart, wrong, x, y);
  auto* mean = new QLineSeries;
  mean->setName("binned mean");
  QPen pen(method.colour);
  pen.setWidthF(2.0);
  mean->setPen(pen);
  mean->setPointsVisible(true);
  mean->setMarkerSize(6.0);
  for (size_t b = 0; b < s.bin_x.size(); ++b) mean->append(s.bin_x[b], s.bin_u[b]);
  attach(chart, mean, x, y);
  fit_legend(chart);
  fig->add_chart(chart, 0, 0);
  return fig;
}

std::pair<std::vector<double>, std::vector<double>> versus_points(const MethodComparison& c,
                                                                  bool ranks) {
  if (!ranks) return {c.u_a, c.u_b};
  std::vector<double> ra = average_ranks(c.u_a), rb = average_ranks(c.u_b);
  const double n = double(std::max<size_t>(1, ra.size()));
  for (double& r : ra) r /= n;
  for (double& r : rb) r /= n;
  return {std::move(ra), std::move(rb)};
}

std::unique_ptr<Figure> make_versus_figure(const MethodData& a, const MethodData& b,
                                           const MethodComparison& c, bool ranks) {
  if (!c.both_uncertain)
    throw StunError("method against method: " + a.name.toStdString() + " and " +
                    b.name.toStdString() + " do not both have an uncertainty");
  auto fig = std::make_unique<Figure>("versus", "versus", one_chart_size(4));
  auto* chart = new QChart;
  chart->setObjectName("versus_scatter");
  apply_chart_style(chart);
  auto* x = make_value_axis("", 0, 1);
  auto* y = make_value_axis("", 0, 1);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  for (int g = 0; g < kNumAgreements; ++g) {
    QScatterSeries* s = points(QString::number(g), kInkColour);
    prefer_light_markers(s, qsizetype(c.queries.size()));
    attach(chart, s, x, y);
  }
  fig->add_chart(chart, 0, 0);
  update_versus_figure(*fig, a, b, c, ranks);
  return fig;
}

void update_versus_figure(Figure& fig, const MethodData& a, const MethodData& b,
                          const MethodComparison& c, bool ranks) {
  if (!c.both_uncertain)
    throw StunError("method against method: " + a.name.toStdString() + " and " +
                    b.name.toStdString() + " do not both have an uncertainty");
  QChart* chart = fig.chart("versus_scatter");
  STUN_CHECK(chart, "update_versus_figure: not a versus figure");
  const QString rho =
      std::isfinite(c.rho) ? QString::asprintf("%+.3f", c.rho) : QString("undefined");
  fig.set_name("versus_" + a.label + "_" + b.label + (ranks ? "_ranks" : ""));
  fig.set_title(QString("%1 against %2: uncertainty per query (Spearman's rho %3, %4 queries)")
                    .arg(a.label, b.label, rho)
                    .arg(c.queries.size()));
  const auto [px, py] = versus_points(c, ranks);
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (!px.empty() && !ranks) {
    const auto [xa, xb] = std::minmax_element(px.begin(), px.end());
    const auto [ya, yb] = std::minmax_element(py.begin(), py.end());
    std::tie(x0, x1) = margin(*xa, *xb);
    std::tie(y0, y1) = margin(*ya, *yb);
  }
  const QString unit = ranks ? " uncertainty rank / N" : " uncertainty";
  auto* x = qobject_cast<QValueAxis*>(chart->axes(Qt::Horizontal).value(0));
  auto* y = qobject_cast<QValueAxis*>(chart->axes(Qt::Vertical).value(0));
  x->setTitleText(a.label + unit);
  y->setTitleText(b.label + unit);
  x->setRange(x0, x1);
  y->setRange(y0, y1);
  x->setLabelFormat(ranks ? "%.1f" : format_for(x0, x1, 6));
  y->setLabelFormat(ranks ? "%.1f" : format_for(y0, y1, 6));
  const std::string na = a.name.toStdString(), nb = b.name.toStdString();
  const QColor colours[kNumAgreements] = {kCorrectColour, a.colour, b.colour, kWrongColour};
  QList<QPointF> pts[kNumAgreements];
  for (size_t i = 0; i < c.queries.size(); ++i)
    pts[c.agreement[size_t(c.queries[i])]].append(QPointF(px[i], py[i]));
  const QList<QAbstractSeries*> series = chart->series();
  for (int g = 0; g < kNumAgreements && g < series.size(); ++g) {
    auto* s = qobject_cast<QScatterSeries*>(series[g]);
    const std::string label = agreement_label(Agreement(g), na, nb);
    s->setName(shown_text(label) + QString(" (%1)").arg(c.counts[size_t(g)]));
    s->setObjectName(QString::fromStdString(label));
    QColor colour = colours[g];
    colour.setAlpha(150);
    s->setColor(colour);
    // A light marker is an image of the colour: redraw it (at any count).
    if (s->property(kLightMarkerProperty).toBool()) prefer_light_markers(s, kLightMarkerPoints);
    s->replace(pts[g]);
  }
  fit_legend(chart);
}

}  // namespace stun::ui
