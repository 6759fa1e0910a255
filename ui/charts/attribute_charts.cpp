#include "ui/charts/attribute_charts.h"

#include <QChart>
#include <QLineSeries>
#include <QPen>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>

#include "core/jobs/nuisance_analysis.h"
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
  const QString attr = QString::fromStdString(a.name);
  const QString rho =
      std::isfinite(s.rho) ? QString::asprintf("%+.3f", s.rho) : QString("undefined");
  auto fig =
      std::make_unique<Figure>("attribute_" + method.name + "_" + attr,
                               QString("%1: uncertainty against %2 (Spearman's rho %3, %4 queries)")
                                   .arg(method.name, attr, rho)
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

}  // namespace stun::ui
