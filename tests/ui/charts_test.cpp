// The chart builders draw exactly the numbers of the metrics JSON (read back
// from the chart objects), the paper's border colours, and export to PNG
// (size and DPI), SVG and PDF from the same objects, under the offscreen
// platform.

#include <QBarSeries>
#include <QBarSet>
#include <QChart>
#include <QFile>
#include <QLegend>
#include <QLegendMarker>
#include <QLineSeries>
#include <QRegularExpression>
#include <QScatterSeries>
#include <QTemporaryDir>
#include <QValueAxis>
#include <QtTest>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

#include "core/eval/histogram_spread.h"
#include "core/jobs/figure_data.h"
#include "core/jobs/method_comparison.h"
#include "tests/ui/city_run.h"
#include "tests/ui/figure_checks.h"
#include "ui/charts/attribute_charts.h"
#include "ui/charts/calibration_charts.h"
#include "ui/charts/curve_charts.h"
#include "ui/charts/export.h"
#include "ui/charts/gallery.h"
#include "ui/charts/map_chart.h"
#include "ui/charts/method_data.h"
#include "ui/charts/style.h"
#include "ui/report/report_writer.h"

using namespace stun;
using json = nlohmann::ordered_json;

namespace {

template <class T>
T* series_named(QChart* chart, const QString& prefix) {
  for (QAbstractSeries* s : chart->series()) {
    if (auto* t = qobject_cast<T*>(s); t && s->name().startsWith(prefix)) return t;
  }
  return nullptr;
}

ui::Figure* figure_named(const ui::ReportFigures& f, const QString& name) {
  for (const auto& fig : f.figures) {
    if (fig->name() == name) return fig.get();
  }
  return nullptr;
}

// Non-null values of a JSON array by index.
void compare_per_bin(const QXYSeries* s, const json& values) {
  QVERIFY(s);
  int expected = 0;
  for (const auto& v : values) expected += v.is_null() ? 0 : 1;
  QCOMPARE(s->count(), expected);
  for (const QPointF& p : s->points()) {
    const size_t i = size_t(std::lround(p.x()));
    QVERIFY(std::abs(p.x() - double(i)) < 1e-12);
    QCOMPARE(p.y(), values.at(i).get<double>());
  }
}

}  // namespace

class ChartsTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  RunFile run_;
  ui::ReportFigures figs_;
  json metrics_;

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    run_ = testing::make_city_run(dir_.filePath("city").toStdString());
    ui::ReportOptions opt;
    figs_ = ui::build_report_figures(run_, opt);
    metrics_ = evaluate_run(run_).to_json();
    QCOMPARE(figs_.evaluated.to_json().dump(), metrics_.dump());
  }

  void reliabilityDiagramDrawsTheBins() {
    ui::Figure* fig = figure_named(figs_, "reliability_recall_1");
    QVERIFY(fig);
    QChart* chart = fig->chart("reliability");
    QVERIFY(chart);
    for (const char* name : {"pixel16-hs", "pixel8-tex"}) {
      const json& m = metrics_["methods"][name];
      auto* line = series_named<QLineSeries>(chart, QString(name) + " (ECE");
      QVERIFY2(line, name);
      compare_per_bin(line, m["bins"]["recall@1"]);
      const QString ece = QString::number(m["ece"]["recall@1"].get<double>(), 'f', 3);
      QVERIFY2(line->name().endsWith("r@1 " + ece + ")"), qPrintable(line->name()));
      auto* bars = series_named<QBarSeries>(chart, "bin counts");
      QVERIFY(bars);
      QBarSet* set = nullptr;
      for (QBarSet* s : bars->barSets())
        if (s->label() == name) set = s;
      QVERIFY(set);
      const json& counts = m["bins"]["counts"];
      QCOMPARE(set->count(), int(counts.size()));
      for (int i = 0; i < set->count(); ++i)
        QCOMPARE(set->at(i), counts.at(size_t(i)).get<double>());
    }
    // The Ds = 0 method is not on the diagram.
    QVERIFY(!series_named<QLineSeries>(chart, "pixel16 "));
    auto* ideal = series_named<QLineSeries>(chart, "ideal");
    QVERIFY(ideal);
    compare_per_bin(ideal, metrics_["methods"]["pixel16-hs"]["bins"]["confidence"]);
    QCOMPARE(ideal->pen().style(), Qt::DotLine);
  }

  void otherMetricAndBinCount() {
    ui::ReportOptions opt;
    opt.metric = MetricSpec::parse("mAP@5");
    opt.eval.eval.num_edges = 6;
    const ui::ReportFigures f = ui::build_report_figures(run_, opt);
    EvaluateRunOptions ro;
    ro.eval.num_edges = 6;
    const json j = evaluate_run(run_, ro).to_json();
    ui::Figure* fig = figure_named(f, "reliability_map_5");
    QVERIFY(fig);
    auto* line = series_named<QLineSeries>(fig->chart("reliability"), "pixel8-tex (ECE mAP@5");
    compare_per_bin(line, j["methods"]["pixel8-tex"]["bins"]["map@5"]);
    QCOMPARE(j["methods"]["pixel8-tex"]["bins"]["counts"].size(), size_t(5));
  }

  void perBinPanelDrawsEveryMetric() {
    ui::Figure* fig = figure_named(figs_, "bins_pixel16-hs");
    QVERIFY(fig);
    const json& b = metrics_["methods"]["pixel16-hs"]["bins"];
    for (auto [chart, series, key] :
         {std::tuple{"recall", "r@1", "recall@1"}, std::tuple{"recall", "r@10", "recall@10"},
          std::tuple{"map", "mAP@5", "map@5"}, std::tuple{"ap", "AP", "ap"}}) {
      QChart* c = fig->chart(chart);
      QVERIFY(c);
      QLineSeries* s = nullptr;
      for (QAbstractSeries* a : c->series())
        if (a->name() == series) s = qobject_cast<QLineSeries*>(a);
      QVERIFY2(s, series);
      // Panel x is the 1-based bin number.
      json shifted = json::array();
      shifted.push_back(nullptr);
      for (const auto& v : b[key]) shifted.push_back(v);
      compare_per_bin(s, shifted);
      QVERIFY(series_named<QLineSeries>(c, QString(series) + " trend"));
    }
    auto* bars = series_named<QBarSeries>(fig->chart("bin_counts"), "queries per bin");
    QVERIFY(bars);
    const json& counts = b["counts"];
    for (size_t i = 0; i < counts.size(); ++i)
      QCOMPARE(bars->barSets().front()->at(int(i)), counts[i].get<double>());
  }

  void weightedTrendIsTheLeastSquaresLine() {
    const LinearTrend t = weighted_trend({1, 2, 3, 4}, {1, 3, NAN, 7}, {1, 1, 5, 2});
    QVERIFY(t.valid);
    // Points (1,1) w1, (2,3) w1, (4,7) w2 lie on y = 2x - 1.
    QVERIFY(std::abs(t.slope - 2.0) < 1e-12);
    QVERIFY(std::abs(t.intercept + 1.0) < 1e-12);
    QVERIFY(!weighted_trend({1, 1}, {0, 1}, {1, 1}).valid);
  }

  void precisionRecallAndCleaning() {
    QChart* pr = figure_named(figs_, "precision_recall")->chart("pr");
    for (const char* name : {"pixel16-hs", "pixel8-tex", "pixel16"}) {
      const json& m = metrics_["methods"][name];
      auto* s = series_named<QLineSeries>(pr, QString(name) + " (AP ");
      QVERIFY2(s, name);
      const json& rec = m["pr_curve"]["recall"];
      QCOMPARE(s->count(), int(rec.size()));
      for (int i = 0; i < s->count(); ++i) {
        QCOMPARE(s->at(i).x(), rec[size_t(i)].get<double>());
        QCOMPARE(s->at(i).y(), m["pr_curve"]["precision"][size_t(i)].get<double>());
      }
      QVERIFY(s->name().contains(QString::number(m["ap"].get<double>(), 'f', 3)));
    }
    QChart* cl = figure_named(figs_, "query_cleaning")->chart("cleaning");
    for (const char* name : {"pixel16-hs", "pixel8-tex"}) {
      const json& c = metrics_["methods"][name]["cleaning"];
      auto* s = series_named<QLineSeries>(cl, name);
      auto* oracle = series_named<QLineSeries>(cl, QString(name) + " oracle");
      QVERIFY(s && oracle);
      QCOMPARE(oracle->pen().style(), Qt::DashLine);
      for (int i = 0; i < s->count(); ++i) {
        QCOMPARE(s->at(i).x(), c["fractions"][size_t(i)].get<double>());
        QCOMPARE(s->at(i).y(), c["recall@1"][size_t(i)].get<double>());
        QCOMPARE(oracle->at(i).y(), c["oracle"][size_t(i)].get<double>());
      }
      auto* label = series_named<QScatterSeries>(cl, QString(name) + " improvement");
      QVERIFY(label && label->pointLabelsVisible());
      const double imp = c["improvement"].get<double>();
      QCOMPARE(label->pointLabelsFormat(),
               QString(imp >= 0 ? "+" : "") + QString::number(imp, 'f', 3));
    }
    QVERIFY(!series_named<QLineSeries>(cl, "pixel16 "));
  }

  void galleryUsesThePaperColours() {
    ui::Figure* fig = figure_named(figs_, "gallery_pixel16-hs");
    QVERIFY(fig);
    QList<ui::ImageTile*> tiles;
    for (QGraphicsItem* item : fig->childItems())
      if (auto* t = dynamic_cast<ui::ImageTile*>(item)) tiles.push_back(t);
    QCOMPARE(tiles.size(), 2 * 4 * 2);
    const MethodEvaluation& e = figs_.evaluated.methods.front().second;
    const auto certain = extreme_queries(e, 4, false);
    for (int i = 0; i < tiles.size(); i += 2) {
      QCOMPARE(tiles[i]->border(), QColor(155, 89, 182));
      QVERIFY(!tiles[i]->missing() && !tiles[i + 1]->missing());
      const QColor b = tiles[i + 1]->border();
      QVERIFY(b == QColor(39, 174, 96) || b == QColor(202, 62, 71));
      if (i / 2 < 4) {
        const bool correct = e.correct[size_t(certain[size_t(i / 2)])];
        QCOMPARE(b, correct ? QColor(39, 174, 96) : QColor(202, 62, 71));
      }
    }
  }

  void queryFigureDrawsMeanHistogramSpread() {
    ui::Figure* fig = figure_named(figs_, "queries_pixel16-hs");
    QVERIFY(fig);
    auto* mean = series_named<QLineSeries>(fig->chart("hs_per_bin"), "mean HS");
    QVERIFY(mean);
    const MethodEvaluation& e = figs_.evaluated.methods.front().second;
    int k = 0;
    for (size_t b = 0; b < e.calibration.bins.members.size(); ++b) {
      const auto& members = e.calibration.bins.members[b];
      if (members.empty()) continue;
      double sum = 0;
      for (int64_t q : members) {
        sum += histogram_spread(
            read_image(dataset_image_path(run_.dataset.q_root, run_.dataset.q_images[size_t(q)])));
      }
      QCOMPARE(mean->at(k).x(), double(b + 1));
      QVERIFY(std::abs(mean->at(k).y() - sum / double(members.size())) < 1e-12);
      ++k;
    }
    QCOMPARE(mean->count(), k);
  }

  void mapMarksWrongTopOne() {
    for (const char* name : {"pixel16-hs", "pixel16"}) {
      ui::Figure* fig = figure_named(figs_, QString("map_") + name);
      QVERIFY(fig);
      auto* wrong = series_named<QScatterSeries>(fig->chart("map"), "wrong top-1");
      QVERIFY(wrong);
      const json& ds = metrics_["dataset"];
      const double n = ds["num_evaluated"].get<double>();
      const double r1 = metrics_["methods"][name]["recall"]["1"].get<double>();
      QCOMPARE(double(wrong->count()), std::round(n * (1.0 - r1)));
      auto* db = series_named<QScatterSeries>(fig->chart("map"), "database");
      QCOMPARE(db->count(), int(run_.dataset.num_db()));
    }
  }

  // A database larger than the map's budget is drawn one position per grid
  // cell: within budget, every image's cell represented, nothing invented.
  void mapThinsALargeDatabase() {
    MatrixD small(10, 2);
    double cell = -1;
    QCOMPARE(ui::map_database_points(small, 20000, &cell).size(), size_t(10));
    QCOMPARE(cell, 0.0);

    const int64_t n = 100000;
    MatrixD utm(n, 2);
    uint64_t state = 7;
    auto uniform = [&] {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return double(state >> 11) / double(1ULL << 53);
    };
    for (int64_t i = 0; i < n; ++i) {
      // Two dense clusters and a sparse scatter, 1 km across, offset like UTM.
      const bool dense = i % 10 != 0;
      const double cx = dense ? (i % 2 ? 200.0 : 700.0) : 0.0, spread = dense ? 80.0 : 1000.0;
      utm(i, 0) = 585000 + cx + spread * uniform();
      utm(i, 1) = 4477000 + cx + spread * uniform();
    }
    const std::vector<int64_t> rows = ui::map_database_points(utm, 20000, &cell);
    QVERIFY2(rows.size() <= 20000 && rows.size() > 2000, qPrintable(QString::number(rows.size())));
    QVERIFY(cell > 0);
    QVERIFY(std::is_sorted(rows.begin(), rows.end()));
    QVERIFY(std::adjacent_find(rows.begin(), rows.end()) == rows.end());
    double x0 = 1e300, y0 = 1e300;
    for (int64_t i = 0; i < n; ++i) x0 = std::min(x0, utm(i, 0)), y0 = std::min(y0, utm(i, 1));
    auto key = [&](int64_t i) {
      return std::make_pair(int64_t(std::floor((utm(i, 0) - x0) / cell)),
                            int64_t(std::floor((utm(i, 1) - y0) / cell)));
    };
    std::set<std::pair<int64_t, int64_t>> kept;
    for (int64_t r : rows) QVERIFY(kept.insert(key(r)).second);   // one per cell
    for (int64_t i = 0; i < n; ++i) QVERIFY(kept.count(key(i)));  // every cell represented
    // A coarser budget gives a coarser grid.
    double coarse = 0;
    QVERIFY(ui::map_database_points(utm, 500, &coarse).size() <= 500);
    QVERIFY(coarse > cell);
  }

  // Legends give as many significant digits as the values need to differ.
  void distinctNumbersKeepValuesApart() {
    QCOMPARE(ui::distinct_numbers({0.125, 0.5, 2.0}), QStringList({"0.125", "0.5", "2"}));
    QCOMPARE(ui::distinct_numbers({1.00002, 1.00019, 1.00121}),
             QStringList({"1", "1.0002", "1.0012"}));
    QCOMPARE(ui::distinct_numbers({1.00002, 1.00003}), QStringList({"1.00002", "1.00003"}));
    QCOMPARE(ui::distinct_numbers({1.0000001, 1.0000001}), QStringList({"1", "1"}));
    QCOMPARE(ui::distinct_numbers({}), QStringList());
  }

  // An uncertainty of 1.0000x everywhere (a collapsed student): five
  // different level labels, none of them "u 1-1".
  void mapLegendOfANearlyConstantUncertainty() {
    const MethodRecord* src = nullptr;
    for (const MethodRecord& m : run_.methods)
      if (m.q_sigma_sq.cols > 0) src = &m;
    QVERIFY(src);
    RunFile run = run_;
    run.methods = {*src};
    MethodRecord& m = run.methods.front();
    m.q_sigma_sq = MatrixF(m.q_sigma_sq.rows, 1);
    if (!m.db_sigma_sq.empty()) m.db_sigma_sq = MatrixF(m.db_sigma_sq.rows, 1, 1.0f);
    m.sigma_dim = 1;
    for (int64_t q = 0; q < m.q_sigma_sq.rows; ++q)
      m.q_sigma_sq(q, 0) = float(1.0 + 1e-5 * double((q * 37) % 120));
    const EvaluatedRun e = evaluate_run(run);
    const std::vector<ui::MethodData> methods = ui::method_data(run, e);
    std::unique_ptr<QChart> chart(ui::make_map_chart(methods.front(), run));
    QStringList levels;
    for (QAbstractSeries* s : chart->series())
      if (s->name().startsWith("u ")) levels << s->name();
    QCOMPARE(levels.size(), ui::kMapLevels);
    QCOMPARE(QSet<QString>(levels.begin(), levels.end()).size(), ui::kMapLevels);
    for (const QString& l : levels) {
      const QStringList ends = l.mid(2).split('-');
      QCOMPARE(ends.size(), 2);
      QVERIFY2(ends[0] != "1" || ends[1] != "1", qPrintable(l));
      QVERIFY2(ends[0].toDouble() >= 1.0 && ends[1].toDouble() < 1.0013, qPrintable(l));
    }
  }

  void trainingCurves() {
    ui::Figure* fig = figure_named(figs_, "training_pixel16-hs");
    QVERIFY(fig);
    auto* loss = series_named<QLineSeries>(fig->chart("loss"), "loss");
    QVERIFY(loss);
    QCOMPARE(loss->count(), 4);
    QCOMPARE(loss->at(2), QPointF(3, 0.45));
    auto* r1 = series_named<QLineSeries>(fig->chart("metrics"), "validation recall@1");
    QVERIFY(r1);
    QCOMPARE(r1->count(), 4);
    // Only validation fractions on the right: bookkeeping series are left out.
    QCOMPARE(fig->chart("metrics")->series().size(), 2);
  }

  // Table I's ten methods get ten different colours.
  void paletteKeepsTenMethodsApart() {
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < i; ++j) QVERIFY(ui::method_colour(i) != ui::method_colour(j));
  }

  // The validation axis has round ticks: a 1, 2 or 5 x 10^k step, ends on it.
  void trainingAxisHasRoundTicks() {
    ui::Figure* fig = figure_named(figs_, "training_pixel16-hs");
    QVERIFY(fig);
    for (const char* chart : {"loss", "metrics"}) {
      auto* y = qobject_cast<QValueAxis*>(fig->chart(chart)->axes(Qt::Vertical).front());
      QVERIFY(y);
      QCOMPARE(y->tickType(), QValueAxis::TicksDynamic);
      const double step = y->tickInterval();
      const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
      QVERIFY2(std::abs(mantissa - 1) < 1e-9 || std::abs(mantissa - 2) < 1e-9 ||
                   std::abs(mantissa - 5) < 1e-9,
               qPrintable(QString::number(step)));
      for (double end : {y->min(), y->max()})
        QVERIFY(std::abs(end / step - std::round(end / step)) < 1e-6);
      QVERIFY((y->max() - y->min()) / step <= 10.0 + 1e-9);
    }
  }

  // Table I's many methods: the legend moves to the right so no label is
  // elided, the cleaning chart keeps one legend entry for all dashed oracle
  // curves, and its end labels do not overlap.
  void manyMethodsKeepReadableLegends() {
    std::vector<ui::MethodData> methods;
    const auto base = ui::with_uncertainty(ui::method_data(run_, figs_.evaluated));
    QVERIFY(!base.empty());
    for (int i = 0; i < 7; ++i) {
      ui::MethodData m = base[size_t(i) % base.size()];
      m.name = m.label = QString("method_%1").arg(i);
      methods.push_back(m);
    }
    const auto figure = ui::make_cleaning_figure(methods);
    QChart* cleaning = figure->chart("cleaning");
    QCOMPARE(cleaning->legend()->alignment(), Qt::AlignRight);
    // What a reader sees: every name whole, one oracle entry.
    const QString svg = dir_.filePath("many_cleaning.svg");
    ui::export_svg(*figure, svg.toStdString());
    QStringList texts;
    QVERIFY(testing::svg_parses(svg, &texts));
    for (int i = 0; i < 7; ++i) {
      QVERIFY2(texts.contains(QString("method_%1").arg(i)), qPrintable(texts.join(" | ")));
    }
    QVERIFY2(texts.contains("oracle (dashed)"), qPrintable(texts.join(" | ")));
    QVERIFY(!texts.join("\n").contains("method_0 oracle"));
    std::vector<double> ends;
    for (QAbstractSeries* s : cleaning->series()) {
      if (s->name().endsWith(" improvement"))
        ends.push_back(qobject_cast<QScatterSeries*>(s)->at(0).y());
    }
    QCOMPARE(ends.size(), size_t(7));
    std::sort(ends.begin(), ends.end());
    auto* y = qobject_cast<QValueAxis*>(cleaning->axes(Qt::Vertical).front());
    for (size_t i = 1; i < ends.size(); ++i)
      QVERIFY(ends[i] - ends[i - 1] >= 0.05 * (y->max() - y->min()));
    std::unique_ptr<QChart> pr(ui::make_pr_chart(methods));
    QCOMPARE(pr->legend()->alignment(), Qt::AlignRight);
    // Two methods: the legend stays at the bottom.
    std::unique_ptr<QChart> few(ui::make_pr_chart(base));
    QCOMPARE(few->legend()->alignment(), Qt::AlignBottom);
  }

  // PNG at a chosen DPI and size, SVG and PDF from the same figure object.
  void exportsFromTheSameObject() {
    ui::Figure* fig = figure_named(figs_, "reliability_recall_1");
    const QString png = dir_.filePath("rel.png"), svg = dir_.filePath("rel.svg"),
                  pdf = dir_.filePath("rel.pdf");
    ui::export_png(*fig, png.toStdString(), 144.0, QSizeF(360, 270));
    const QImage image(png);
    QCOMPARE(image.size(), QSize(720, 540));
    QCOMPARE(image.dotsPerMeterX(), int(std::lround(144.0 / 0.0254)));
    QVERIFY(testing::png_grey_stddev(png) > 10.0);
    ui::export_svg(*fig, svg.toStdString());
    QStringList texts;
    QString error;
    QVERIFY2(testing::svg_parses(svg, &texts, &error), qPrintable(error));
    const QString all = texts.join("\n");
    for (const char* expected :
         {"pixel16-hs (ECE", "pixel8-tex (ECE", "ideal", "target confidence"})
      QVERIFY2(all.contains(expected), expected);
    ui::export_pdf(*fig, pdf.toStdString());
    if (!testing::have_program("pdfinfo")) QSKIP("pdfinfo (poppler-utils) is not installed");
    QString info;
    QCOMPARE(testing::pdfinfo(pdf, &info), 0);
    QVERIFY2(info.contains(QRegularExpression("Pages:\\s+1\\n")), qPrintable(info));
    QVERIFY2(info.contains(QRegularExpression("Page size:\\s+360 x 270 pts")), qPrintable(info));
  }

  // The method-against-method scatter: a large one draws light markers on
  // screen, every export draws vector circles and gives the light ones back,
  // and an update in place draws the same as a new figure.
  void versusScatterLightOnScreenVectorOnPaper() {
    MethodEvaluation a, b;
    const int n = 2 * ui::kLightMarkerPoints;
    a.num_queries = b.num_queries = n;
    a.num_evaluated = b.num_evaluated = n;
    a.has_uncertainty = b.has_uncertainty = true;
    for (int q = 0; q < n; ++q) {
      a.queries.push_back(q);
      a.correct.push_back(q % 3 != 0);
      b.correct.push_back(q % 5 != 0);
      a.u.push_back(std::sin(0.1 * q) + 2.0);
      b.u.push_back(std::cos(0.07 * q) + 3.0);
    }
    b.queries = a.queries;
    const MethodComparison c = compare_methods(a, b);
    ui::MethodData ma{"alpha", "alpha", &a, nullptr, ui::method_colour(0)};
    ui::MethodData mb{"beta", "beta", &b, nullptr, ui::method_colour(1)};
    auto fig = ui::make_versus_figure(ma, mb, c);
    QChart* chart = fig->chart("versus_scatter");
    QVERIFY(chart);
    QVERIFY(fig->light_markers());
    const auto series = chart->series();
    QCOMPARE(series.size(), 4);
    int total = 0;
    for (int g = 0; g < 4; ++g) {
      auto* sc = qobject_cast<QScatterSeries*>(series[g]);
      QCOMPARE(int64_t(sc->count()), c.counts[size_t(g)]);
      QVERIFY(!sc->lightMarker().isNull());
      total += sc->count();
    }
    QCOMPARE(total, n);
    QVERIFY(fig->title().contains(QString::asprintf("%+.3f", c.rho)));
    const QString svg = dir_.filePath("versus.svg");
    ui::export_svg(*fig, svg.toStdString());
    QFile f(svg);
    QVERIFY(f.open(QIODevice::ReadOnly));
    const QByteArray text = f.readAll();
    QVERIFY2(!text.contains("<image"), "light markers leaked into the SVG");
    QVERIFY(text.count("<circle") + text.count("<ellipse") + text.count("<path") > n / 2);
    QVERIFY(fig->light_markers());  // back on screen
    // In place, for the ranks, as a new figure would be.
    ui::update_versus_figure(*fig, ma, mb, c, true);
    auto fresh = ui::make_versus_figure(ma, mb, c, true);
    QCOMPARE(fig->name(), fresh->name());
    QCOMPARE(fig->title(), fresh->title());
    const auto again = fresh->chart("versus_scatter")->series();
    for (int g = 0; g < 4; ++g) {
      QCOMPARE(qobject_cast<QScatterSeries*>(series[g])->points(),
               qobject_cast<QScatterSeries*>(again[g])->points());
      QCOMPARE(series[g]->name(), again[g]->name());
    }
    auto* x = qobject_cast<QValueAxis*>(chart->axes(Qt::Horizontal).value(0));
    QCOMPARE(x->min(), 0.0);
    QCOMPARE(x->max(), 1.0);
    QVERIFY(x->titleText().contains("rank"));
  }
};

QTEST_MAIN(ChartsTest)
#include "charts_test.moc"
