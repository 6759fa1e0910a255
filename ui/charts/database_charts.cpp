#include "ui/charts/database_charts.h"

#include <QBarCategoryAxis>
#include <QBarSeries>
#include <QBarSet>
#include <QChart>
#include <QLegend>
#include <QValueAxis>

#include <algorithm>
#include <cmath>

#include "ui/charts/style.h"

namespace stun::ui {

std::unique_ptr<Figure> make_hubness_figure(const QString& method,
                                            const std::vector<int64_t>& histogram) {
  int64_t images = 0, hit = 0;
  for (size_t c = 0; c < histogram.size(); ++c) {
    images += histogram[c];
    if (c > 0) hit += histogram[c];
  }
  const int64_t max = histogram.empty() ? 0 : int64_t(histogram.size()) - 1;
  auto fig = std::make_unique<Figure>(
      "hubness_" + method,
      QString("%1: hubness (%2 of %3 database images are some query's top-1; the most "
              "retrieved is the top-1 of %4)")
          .arg(method)
          .arg(hit)
          .arg(images)
          .arg(max),
      one_chart_size(1));
  auto* chart = new QChart;
  chart->setObjectName("hubness");
  apply_chart_style(chart);
  auto* set = new QBarSet("database images");
  set->setColor(kDatabaseColour.darker(140));
  set->setBorderColor(Qt::transparent);
  QStringList categories;
  double top = 1;
  for (size_t c = 0; c < histogram.size(); ++c) {
    *set << double(histogram[c]);
    categories << QString::number(c);
    top = std::max(top, double(histogram[c]));
  }
  auto* bars = new QBarSeries;
  bars->append(set);
  bars->setBarWidth(0.9);
  auto* x = new QBarCategoryAxis;
  x->append(categories);
  style_axis(x, "queries whose top-1 it is");
  auto* y = make_round_axis("database images", 0, top);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  attach(chart, bars, x, y);
  chart->legend()->hide();  // one bar set: the axis titles say it all
  fig->add_chart(chart, 0, 0);
  return fig;
}

}  // namespace stun::ui
