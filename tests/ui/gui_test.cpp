// The desktop application driven through its real widgets under the
// offscreen platform, on the tiny synthetic city: open a run file, select
// queries, read the pair view's borders back from pixels, re-bin the
// reliability diagram and click a bin, click the map, export a chart, and
// open damaged, foreign and image-less files without losing the window.

#include <QApplication>
#include <QBarSeries>
#include <QBarSet>
#include <QChart>
#include <QCheckBox>
#include <QComboBox>
#include <QDialog>
#include <QDir>
#include <QFile>
#include <QLabel>
#include <QLineEdit>
#include <QLineSeries>
#include <QListWidget>
#include <QMenu>
#include <QProcess>
#include <QPushButton>
#include <QRegularExpression>
#include <QScatterSeries>
#include <QSettings>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTabWidget>
#include <QTableView>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QToolTip>
#include <QValueAxis>
#include <QWheelEvent>
#include <QtTest>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <type_traits>

#include "core/eval/random_benchmark.h"
#include "core/eval/rank_correlation.h"
#include "core/io/npy.h"
#include "core/io/run_file.h"
#include "core/io/structure_file.h"
#include "core/jobs/database_stats.h"
#include "core/jobs/embed_job.h"
#include "core/jobs/figure_data.h"
#include "core/jobs/method_comparison.h"
#include "core/model/presets.h"
#include "core/retrieval/pooled_run.h"
#include "tests/support/tiny_city.h"
#include "tests/ui/city_run.h"
#include "tests/ui/figure_checks.h"
#include "ui/charts/attribute_charts.h"
#include "ui/gui/attributes_view.h"
#include "ui/gui/database_view.h"
#include "ui/gui/demo_dialog.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/image_cache.h"
#include "ui/gui/job_dialogs.h"
#include "ui/gui/main_window.h"
#include "ui/gui/map_view.h"
#include "ui/gui/message.h"
#include "ui/gui/overview_view.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_model.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/reliability_view.h"
#include "ui/gui/resources.h"
#include "ui/gui/session.h"
#include "ui/gui/versus_view.h"
#include "ui/gui/view_state.h"

using namespace stun;
namespace fs = std::filesystem;

// A Session's methods point into its own run and evaluation: a copy or a
// move would alias the original, so neither compiles.
static_assert(!std::is_copy_constructible_v<ui::Session> &&
              !std::is_copy_assignable_v<ui::Session>);
static_assert(!std::is_move_constructible_v<ui::Session> &&
              !std::is_move_assignable_v<ui::Session>);

namespace {

struct Message {
  ui::MessageKind kind;
  QString title, text;
};

template <class T>
QList<T*> series_of(QChart* chart) {
  QList<T*> out;
  for (QAbstractSeries* s : chart->series()) {
    if (auto* t = qobject_cast<T*>(s)) out << t;
  }
  return out;
}

QChart* reliability_chart(ui::MainWindow& w) {
  ui::Figure* f = w.view_as<ui::ReliabilityView>("reliability")->view()->figure();
  return f ? f->chart("reliability") : nullptr;
}

// Delivers the images the cache has finished decoding.
void settle_images(ui::MainWindow& w) {
  w.image_cache()->wait_for_loads();
  QCoreApplication::sendPostedEvents(w.image_cache());
}

}  // namespace

class GuiTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  QString run_path_, damaged_path_, foreign_path_, no_images_path_;
  std::vector<Message> messages_;
  std::unique_ptr<ui::MainWindow> w_;

  bool open(const QString& path) {
    QSignalSpy loaded(w_.get(), &ui::MainWindow::session_loaded);
    QSignalSpy failed(w_.get(), &ui::MainWindow::load_failed);
    if (!w_->open_file(path)) return false;
    for (int i = 0; i < 600 && loaded.isEmpty() && failed.isEmpty(); ++i) loaded.wait(100);
    return !loaded.isEmpty();
  }

  int method_index(const QString& name) const { return w_->session()->method_index(name); }

  // Where UTM (east, north) is on the map of `frame`: metres from the
  // south-west corner of its images, whole metres down, as the map chart
  // measures.
  static QPointF map_point(const PlaceDataset& frame, double east, double north) {
    double x0 = 1e300, y0 = 1e300;
    for (const MatrixD* m : {&frame.utm_db, &frame.utm_q})
      for (int64_t i = 0; i < m->rows; ++i)
        x0 = std::min(x0, (*m)(i, 0)), y0 = std::min(y0, (*m)(i, 1));
    return {east - std::floor(x0), north - std::floor(y0)};
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    const fs::path root = dir_.path().toStdString();
    RunFile run = testing::make_city_run(root / "city");
    run_path_ = QString::fromStdString((root / "city_run.h5").string());
    write_run_file(run_path_.toStdString(), run);
    // A damaged run file: the real one cut in half.
    damaged_path_ = dir_.filePath("damaged.h5");
    {
      QFile in(run_path_), out(damaged_path_);
      QVERIFY(in.open(QIODevice::ReadOnly) && out.open(QIODevice::WriteOnly));
      out.write(in.read(in.size() / 2));
    }
    foreign_path_ = dir_.filePath("notes.h5");
    std::ofstream(foreign_path_.toStdString()) << "not an HDF5 file\n";
    run.dataset.db_root = (root / "moved" / "database").string();
    run.dataset.q_root = (root / "moved" / "queries").string();
    no_images_path_ = dir_.filePath("no_images.h5");
    write_run_file(no_images_path_.toStdString(), run);

    ui::set_message_hook([this](ui::MessageKind k, const QString& t, const QString& text) {
      messages_.push_back({k, t, text});
    });
    w_ = std::make_unique<ui::MainWindow>();
    w_->resize(1400, 900);
    w_->show();
  }

  void cleanupTestCase() {
    w_.reset();
    ui::set_message_hook({});
  }

  void startPageWhenNothingIsOpen() {
    QVERIFY(!w_->session());
    QVERIFY(!w_->tabs()->isVisible());
  }

  // resources/: the icon in every size, the style sheet on the window (the
  // start page's title is drawn larger than the body text by it), the About
  // text with the version.
  void theResourcesAreCompiledInAndUsed() {
    const QIcon icon = w_->windowIcon();
    QVERIFY(!icon.isNull());
    for (int size : {16, 32, 48, 64, 128, 256}) {
      const QPixmap p = icon.pixmap(size, size);
      QCOMPARE(p.size(), QSize(size, size));
    }
    const QImage big = icon.pixmap(256, 256).toImage();
    QVERIFY(big.pixelColor(128, 40) != big.pixelColor(20, 128));  // drawn, not blank
    QVERIFY(w_->styleSheet().contains("start_title"));
    auto* title = w_->findChild<QLabel*>("start_title");
    auto* detail = w_->findChild<QLabel*>("start_subtitle");
    QVERIFY(title && detail);
    title->ensurePolished();
    detail->ensurePolished();
    QVERIFY(title->font().pointSizeF() > 1.5 * detail->font().pointSizeF());
    QVERIFY(title->font().bold());
    QVERIFY(ui::about_text().contains(STUN_VERSION));
    QVERIFY(!ui::about_text().contains("%VERSION%"));
    // About names every library with the version this process runs on.
    const QString about = ui::about_text();
    QVERIFY(!about.contains("%LIBRARIES%"));
    for (const char* library : {"Qt", "LibTorch", "OpenCV", "HDF5", "matio", "Eigen", "BLAS"})
      QVERIFY2(about.contains(QString("<td>%1</td>").arg(library)), library);
    QVERIFY(about.contains(QString("<td>%1</td>").arg(qVersion())));
    QVERIFY(about.contains(QRegularExpression("<td>LibTorch</td><td>\\d+\\.\\d+")));
    // Help's first entry opens the user guide; which file depends on the
    // install, and the places it looks are all absolute.
    QStringList searched;
    ui::user_guide(&searched);
    QVERIFY(!searched.isEmpty());
    for (const QString& p : searched) QVERIFY2(QDir::isAbsolutePath(p), qPrintable(p));
  }

  void opensARunFile() {
    QVERIFY(open(run_path_));
    QVERIFY(w_->session());
    QVERIFY(w_->tabs()->isVisible());
    // The three stored methods and pixel16's derived L2, PA and SUE (the
    // default: every method without a variance).
    QCOMPARE(w_->view_as<ui::OverviewView>("overview")->table()->rowCount(), 6);
    QCOMPARE(w_->query_model()->rowCount(), int(w_->session()->run.dataset.num_queries()));
    QCOMPARE(w_->tabs()->count(), 11);
    QVERIFY(w_->recent_files().contains(QFileInfo(run_path_).absoluteFilePath()));
    QVERIFY(messages_.empty());
    // Every chart view has its figure (the training curves are in the file).
    for (ui::FigureView* v : std::initializer_list<ui::FigureView*>{
             w_->figure_view("histogram_spread"), w_->figure_view("precision_recall"),
             w_->figure_view("cleaning"), w_->figure_view("decision"),
             w_->view_as<ui::MapView>("map"), w_->figure_view("training")})
      QVERIFY(v->figure());
    QVERIFY(w_->view_as<ui::OverviewView>("overview")->table_as("markdown").contains("pixel16-hs"));
    const QString csv = dir_.filePath("table1.csv");
    w_->view_as<ui::OverviewView>("overview")->save_table(csv.toStdString());
    QFile f(csv);
    QVERIFY(f.open(QIODevice::ReadOnly));
    QCOMPARE(QString::fromUtf8(f.readAll()),
             w_->view_as<ui::OverviewView>("overview")->table_as("csv"));
    QVERIFY_THROWS_EXCEPTION(std::exception,
                             w_->view_as<ui::OverviewView>("overview")
                                 ->save_table(dir_.filePath("t.doc").toStdString()));
  }

  void pairViewShowsKMatchesWithThePapersBorders() {
    w_->set_method(method_index("pixel16-hs"));
    const ui::Session& s = *w_->session();
    const int64_t q = s.methods.front().eval->queries.at(3);
    w_->set_current_query(q);
    w_->view_as<ui::PairView>("pair_view")->set_k(4);
    QCOMPARE(w_->current_query(), q);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), q);
    const auto& tiles = w_->view_as<ui::PairView>("pair_view")->tiles();
    QCOMPARE(tiles.size(), 5);
    settle_images(*w_);
    const Retrieval& r = s.run.find_method("pixel16-hs")->retrieval;
    int correct = 0, wrong = 0;
    for (int i = 0; i < tiles.size(); ++i) {
      QVERIFY2(tiles[i]->has_image(), qPrintable(tiles[i]->path()));
      QColor expected = QColor(155, 89, 182);
      if (i > 0) {
        const bool ok = s.evaluated.positives.contains(q, r.preds(q, i - 1));
        expected = ok ? QColor(39, 174, 96) : QColor(202, 62, 71);
        (ok ? correct : wrong)++;
      }
      const QImage img = tiles[i]->grab().toImage();
      // The border band, at two corners and mid-edge.
      for (const QPoint p : {QPoint(2, 2), QPoint(img.width() - 3, 3), QPoint(3, 80)})
        QCOMPARE(QColor(img.pixel(p)).rgb(), expected.rgb());
      // Inside the border the image is drawn, not the border colour.
      QVERIFY(QColor(img.pixel(img.width() / 2, 80)).rgb() != expected.rgb());
    }
    QCOMPARE(correct + wrong, 4);
    // The arrow keys step through the browser's list.
    QTest::keyClick(w_->view_as<ui::PairView>("pair_view"), Qt::Key_Down);
    QVERIFY(w_->current_query() != q);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), w_->current_query());
    QTest::keyClick(w_->view_as<ui::PairView>("pair_view"), Qt::Key_Up);
    QCOMPARE(w_->current_query(), q);
  }

  void reBinningChangesTheDiagram() {
    ui::ReliabilityView* rv = w_->view_as<ui::ReliabilityView>("reliability");
    const int method = method_index("pixel16-hs");
    for (int bins : {5, 20, 10}) {
      rv->set_num_bins(bins);
      QChart* chart = reliability_chart(*w_);
      QVERIFY(chart);
      const auto bar_series = series_of<QBarSeries>(chart);
      QCOMPARE(bar_series.size(), 1);
      // One bar set per method with an uncertainty: two variances and
      // pixel16's three derived ones.
      QCOMPARE(bar_series.front()->barSets().size(), 5);
      for (QBarSet* set : bar_series.front()->barSets()) QCOMPARE(set->count(), bins);
      const MethodEvaluation* e = rv->binned(method);
      QCOMPARE(e->calibration.bins.num_bins(), int64_t(bins));
      for (QLineSeries* line : series_of<QLineSeries>(chart)) {
        if (!line->name().startsWith("pixel16-hs (ECE")) continue;
        int non_empty = 0;
        for (double v : e->calibration.metrics.front().per_bin) non_empty += std::isnan(v) ? 0 : 1;
        QCOMPARE(line->count(), non_empty);
        for (const QPointF& p : line->points())
          QCOMPARE(p.y(), e->calibration.metrics.front().per_bin.at(size_t(p.x())));
      }
    }
    // Equal-mass bins differ in count by at most one.
    rv->set_binning(BinningKind::EqualMass);
    const auto counts = rv->binned(method)->calibration.bins.counts();
    QCOMPARE(int(counts.size()), 10);
    const auto [lo, hi] = std::minmax_element(counts.begin(), counts.end());
    QVERIFY(*hi - *lo <= 1);
    QVERIFY(!rv->bin_text(method, 0).isEmpty());
    QVERIFY(rv->bin_text(method, 0).contains("gap") || rv->bin_text(method, 0).contains("empty"));
    rv->set_binning(BinningKind::Zoomed);
  }

  void hoveringABinShowsItsNumbers() {
    const int method = method_index("pixel16-hs");
    QBarSet* set = nullptr;
    for (QBarSet* s : series_of<QBarSeries>(reliability_chart(*w_)).front()->barSets())
      if (s->label() == "pixel16-hs") set = s;
    QVERIFY(set);
    // What the mouse entering bar 2 emits.
    QVERIFY(QMetaObject::invokeMethod(set, "hovered", Q_ARG(bool, true), Q_ARG(int, 2)));
    const QString text = w_->view_as<ui::ReliabilityView>("reliability")->bin_text(method, 2);
    QCOMPARE(QToolTip::text(), text);
    const auto& bins =
        w_->view_as<ui::ReliabilityView>("reliability")->binned(method)->calibration.bins;
    QVERIFY(text.contains(QString("%1 queries").arg(bins.members[2].size())));
    QVERIFY(text.contains("bin 3 of 10"));
    QVERIFY(text.contains("target"));
    QVERIFY(QMetaObject::invokeMethod(set, "hovered", Q_ARG(bool, false), Q_ARG(int, 2)));
  }

  void clickingABinFiltersTheBrowser() {
    const int method = method_index("pixel16-hs");
    QChart* chart = reliability_chart(*w_);
    QBarSet* set = nullptr;
    for (QBarSet* s : series_of<QBarSeries>(chart).front()->barSets())
      if (s->label() == "pixel16-hs") set = s;
    QVERIFY(set);
    const auto& bins =
        w_->view_as<ui::ReliabilityView>("reliability")->binned(method)->calibration.bins;
    int bin = 0;
    for (int b = 0; b < bins.num_bins(); ++b)
      if (bins.members[size_t(b)].size() > bins.members[size_t(bin)].size()) bin = b;
    // What a mouse click on the bar emits.
    QVERIFY(QMetaObject::invokeMethod(set, "clicked", Q_ARG(int, bin)));
    std::vector<int64_t> members = bins.members[size_t(bin)];
    std::sort(members.begin(), members.end());
    QCOMPARE(w_->proxy()->rowCount(), int(members.size()));
    QCOMPARE(w_->selected_queries(), members);
    QVERIFY(std::binary_search(members.begin(), members.end(), w_->current_query()));
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), w_->current_query());
    // The bin column of every shown row names that bin.
    for (int row = 0; row < w_->proxy()->rowCount(); ++row)
      QCOMPARE(w_->proxy()->index(row, ui::QueryTableModel::Bin).data().toInt(), bin + 1);
    w_->clear_filter();
    QCOMPARE(w_->proxy()->rowCount(), w_->query_model()->rowCount());
  }

  void sortingFollowsTheNumbers() {
    QTableView* t = w_->browser();
    t->sortByColumn(ui::QueryTableModel::Uncertainty, Qt::DescendingOrder);
    double prev = 1e300;
    for (int row = 0; row < w_->proxy()->rowCount(); ++row) {
      const double u =
          w_->proxy()->index(row, ui::QueryTableModel::Uncertainty).data(Qt::UserRole).toDouble();
      QVERIFY(u <= prev);
      prev = u;
      // Shown with six significant digits: values that differ only in the
      // 4th digit (STUN's sigma^2 near 1) or that are ~1e-4 stay apart.
      QCOMPARE(w_->proxy()->index(row, ui::QueryTableModel::Uncertainty).data().toString(),
               QString::number(u, 'g', 6));
    }
    t->sortByColumn(ui::QueryTableModel::Query, Qt::AscendingOrder);
    QCOMPARE(w_->proxy()->index(0, 0).data().toInt(), 0);
  }

  void clickingTheMapSelectsAQuery() {
    QChart* map = w_->view_as<ui::MapView>("map")->figure()->chart("map");
    QVERIFY(map);
    const PlaceDataset& d = w_->session()->run.dataset;
    const int64_t q = w_->session()->methods.front().eval->queries.at(7);
    QScatterSeries* level = nullptr;
    for (QScatterSeries* s : series_of<QScatterSeries>(map))
      if (s->name().startsWith("u ")) level = s;
    QVERIFY(level);
    const QPointF at = map_point(d, d.utm_q(q, 0), d.utm_q(q, 1));
    QVERIFY(QMetaObject::invokeMethod(level, "clicked", Q_ARG(QPointF, at)));
    // The nearest query to that point (the query itself or one at the same place).
    const int64_t got = w_->current_query();
    QVERIFY(got >= 0);
    QVERIFY(std::hypot(d.utm_q(got, 0) - d.utm_q(q, 0), d.utm_q(got, 1) - d.utm_q(q, 1)) < 1e-6);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), got);
    // The map draws the line from the current query to its top-1.
    QLineSeries* line = nullptr;
    for (QLineSeries* s : series_of<QLineSeries>(map))
      if (s->name() == "current query to top-1") line = s;
    QVERIFY(line);
    QCOMPARE(line->count(), 2);
  }

  // The views observe the one selection: a change made on the browser's
  // selection model alone (no MainWindow call) reaches the pair view and the
  // map, and any other view observing it follows too.
  void viewsObserveTheOneSelection() {
    const ui::Session& s = *w_->session();
    const PlaceDataset& d = s.run.dataset;
    const std::vector<int64_t>& evaluated = s.methods.front().eval->queries;
    QVERIFY(evaluated.size() >= 6);
    ui::PairView extra(w_->image_cache());
    extra.set_session(w_->session(), w_->method());
    extra.observe(w_->selection());
    QItemSelectionModel* rows = w_->browser()->selectionModel();
    auto row_of = [&](int64_t q) {
      return w_->proxy()->mapFromSource(w_->query_model()->index(int(q), 0));
    };
    const int64_t q = evaluated[4];
    rows->setCurrentIndex(row_of(q),
                          QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
    QCOMPARE(w_->selection()->current(), q);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), q);
    QCOMPARE(extra.query(), q);
    QChart* map = w_->view_as<ui::MapView>("map")->figure()->chart("map");
    QScatterSeries* ringed = nullptr;
    QLineSeries* line = nullptr;
    for (QScatterSeries* sc : series_of<QScatterSeries>(map))
      if (sc->name() == "selected") ringed = sc;
    for (QLineSeries* l : series_of<QLineSeries>(map))
      if (l->name() == "current query to top-1") line = l;
    QVERIFY(ringed && line);
    const QPointF at = map_point(d, d.utm_q(q, 0), d.utm_q(q, 1));
    QCOMPARE(ringed->count(), 1);
    QVERIFY(std::hypot(ringed->at(0).x() - at.x(), ringed->at(0).y() - at.y()) < 1e-6);
    QCOMPARE(line->count(), 2);
    QVERIFY(std::hypot(line->at(0).x() - at.x(), line->at(0).y() - at.y()) < 1e-6);
    // Three more rows selected: four rings, the current query's line stays.
    for (size_t i = 0; i < 3; ++i) {
      rows->select(row_of(evaluated[i]), QItemSelectionModel::Select | QItemSelectionModel::Rows);
    }
    QCOMPARE(w_->selected_queries().size(), size_t(4));
    QCOMPARE(ringed->count(), 4);
    QCOMPARE(line->count(), 2);
    // What a view selects comes back to every observer.
    w_->set_current_query(evaluated[5]);
    QCOMPARE(extra.query(), evaluated[5]);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), evaluated[5]);
    extra.observe(nullptr);
    w_->set_current_query(q);
    QCOMPARE(extra.query(), evaluated[5]);
  }

  // The selection's slice: chart queries are the slice's, mapped both ways;
  // a query outside the slice has no chart query.
  void theSelectionMapsTheSliceBothWays() {
    ui::QuerySelection& sel = *w_->selection();
    QCOMPARE(sel.to_whole(3), int64_t(3));
    QCOMPARE(sel.to_charts({-1, 2, 7}), (std::vector<int64_t>{2, 7}));
    sel.set_slice({1, 4, 9}, 12);
    QCOMPARE(sel.to_whole(0), int64_t(1));
    QCOMPARE(sel.to_whole(2), int64_t(9));
    QCOMPARE(sel.to_whole(3), int64_t(-1));
    QCOMPARE(sel.to_whole(-1), int64_t(-1));
    QCOMPARE(sel.to_charts({9, 2, 4, 1, 11, 40}), (std::vector<int64_t>{2, 1, 0}));
    sel.set_slice({}, 12);
    QCOMPARE(sel.to_whole(5), int64_t(5));
    QCOMPARE(sel.to_charts({5}), (std::vector<int64_t>{5}));
  }

  // The map fills its tab with equal metres per pixel on both axes; the
  // wheel zooms about the cursor, a drag pans without selecting, a double
  // click shows the whole map again.
  void theMapZoomsPansAndFillsItsTab() {
    w_->tabs()->setCurrentWidget(w_->view_as<ui::MapView>("map"));
    QCoreApplication::processEvents();
    ui::MapView* v = w_->view_as<ui::MapView>("map");
    QChart* c = v->figure()->chart("map");
    auto* x = qobject_cast<QValueAxis*>(c->axes(Qt::Horizontal).value(0));
    auto* y = qobject_cast<QValueAxis*>(c->axes(Qt::Vertical).value(0));
    QVERIFY(x && y);
    // Filling: the figure is laid out at the viewport's shape, not letterboxed.
    const QSizeF fig = v->figure()->size();
    const QSize port = v->viewport()->size();
    QVERIFY2(std::abs(fig.width() / fig.height() - double(port.width()) / port.height()) < 0.02,
             qPrintable(QString("%1x%2 in %3x%4")
                            .arg(fig.width())
                            .arg(fig.height())
                            .arg(port.width())
                            .arg(port.height())));
    auto metres_per_pixel_agree = [&] {
      const QRectF a = c->plotArea();
      const double mx = (x->max() - x->min()) / a.width(), my = (y->max() - y->min()) / a.height();
      return std::abs(mx / my - 1.0) < 1e-3;
    };
    QVERIFY(metres_per_pixel_agree());
    // Ticks at round metres, zoomed or not: a step of 1, 2 or 5 x 10^k from 0.
    auto round_ticks = [&] {
      for (QValueAxis* a : {x, y}) {
        if (a->tickType() != QValueAxis::TicksDynamic || a->tickAnchor() != 0.0) return false;
        const double step = a->tickInterval();
        const double p = std::pow(10.0, std::floor(std::log10(step)));
        const double m = step / p;
        if (!(std::abs(m - 1) < 1e-9 || std::abs(m - 2) < 1e-9 || std::abs(m - 5) < 1e-9))
          return false;
        const double n = (a->max() - a->min()) / step;
        if (n < 2 || n > 11) return false;  // a handful of labels
      }
      return true;
    };
    QVERIFY(round_ticks());
    const double home = v->half_height();
    const QPointF home_centre = v->centre();
    // Wheel: one notch in, about the plot's centre pixel.
    const QPoint mid = v->mapFromScene(c->mapToScene(c->plotArea().center()));
    const QPointF under = v->map_point(mid);
    QWheelEvent wheel(mid, v->viewport()->mapToGlobal(mid), QPoint(), QPoint(0, 120), Qt::NoButton,
                      Qt::NoModifier, Qt::NoScrollPhase, false);
    QCoreApplication::sendEvent(v->viewport(), &wheel);
    QVERIFY(std::abs(v->half_height() - home / 1.25) < 1e-6 * home);
    QVERIFY(round_ticks());
    const QPointF still = v->map_point(mid);  // the point under the cursor stays
    QVERIFY(std::hypot(still.x() - under.x(), still.y() - under.y()) < 0.02 * home);
    QVERIFY(metres_per_pixel_agree());
    // Drag 60 pixels to the right: the window moves west, nothing is selected.
    w_->set_current_query(3);
    const QPointF before = v->centre();
    QTest::mousePress(v->viewport(), Qt::LeftButton, {}, mid);
    for (int dx = 10; dx <= 60; dx += 10) {
      QMouseEvent move(QEvent::MouseMove, QPointF(mid + QPoint(dx, 0)),
                       v->viewport()->mapToGlobal(QPointF(mid + QPoint(dx, 0))), Qt::NoButton,
                       Qt::LeftButton, Qt::NoModifier);
      QCoreApplication::sendEvent(v->viewport(), &move);
    }
    QTest::mouseRelease(v->viewport(), Qt::LeftButton, {}, mid + QPoint(60, 0));
    // Metres per viewport pixel (the view scales the chart to fill it).
    const double per_pixel = (v->map_point(mid + QPoint(100, 0)).x() - v->map_point(mid).x()) / 100;
    QVERIFY(v->centre().x() < before.x());
    QVERIFY(std::abs((before.x() - v->centre().x()) - 60 * per_pixel) < 2 * per_pixel);
    QVERIFY(std::abs(v->centre().y() - before.y()) < 1e-9 * home);
    QCOMPARE(w_->current_query(), int64_t(3));
    // Double click: the whole map again.
    QTest::mouseDClick(v->viewport(), Qt::LeftButton, {}, mid);
    QCOMPARE(v->half_height(), home);
    QCOMPARE(v->centre(), home_centre);
    w_->tabs()->setCurrentIndex(0);
  }

  // The pair view's arrows on a browser filtered to nothing: no row to move
  // to, and no clamp with an empty range (an abort with assertions on).
  void steppingAnEmptyFilterDoesNothing() {
    w_->select_queries({});
    QCOMPARE(w_->proxy()->rowCount(), 0);
    Q_EMIT w_->view_as<ui::PairView>("pair_view")->step(1);
    Q_EMIT w_->view_as<ui::PairView>("pair_view")->step(-1);
    QCOMPARE(w_->current_query(), int64_t(-1));
    w_->clear_filter();
    w_->set_current_query(0);
    Q_EMIT w_->view_as<ui::PairView>("pair_view")->step(1);
    QCOMPARE(w_->current_query(), int64_t(1));
  }

  void metricPickerAppliesAcrossViews() {
    w_->set_metric(MetricSpec::parse("mAP@5"));
    bool found = false;
    for (QLineSeries* l : series_of<QLineSeries>(reliability_chart(*w_)))
      found = found || l->name().contains("ECE mAP@5");
    QVERIFY(found);
    QCOMPARE(QSettings().value("metric").toString(), QString("mAP@5"));
    const int method = method_index("pixel16-hs");
    QVERIFY(w_->view_as<ui::ReliabilityView>("reliability")->bin_text(method, 0).contains("mAP@5"));
    w_->set_metric(MetricSpec::parse("r@1"));
  }

  void onlySelectedFiltersTheBrowser() {
    w_->clear_filter();
    QItemSelectionModel* sel = w_->browser()->selectionModel();
    sel->select(QItemSelection(w_->proxy()->index(2, 0), w_->proxy()->index(4, 0)),
                QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
    w_->show_only_selected();
    QCOMPARE(w_->proxy()->rowCount(), 3);
    QCOMPARE(w_->selected_queries().size(), size_t(3));
    w_->clear_filter();
  }

  void clickingTheHsPlotSelectsAQuery() {
    w_->set_method(method_index("pixel16-hs"));
    QChart* c = w_->figure_view("histogram_spread")->figure()->chart("hs_per_bin");
    QVERIFY(c);
    QScatterSeries* s = nullptr;
    for (QScatterSeries* x : series_of<QScatterSeries>(c))
      if (x->name() == "HS per query") s = x;
    QVERIFY(s && s->count() > 0);
    const QPointF p = s->at(s->count() / 2);
    QVERIFY(QMetaObject::invokeMethod(s, "clicked", Q_ARG(QPointF, p)));
    const int64_t q = w_->current_query();
    QVERIFY(q >= 0);
    QCOMPARE(w_->session()->hs[size_t(q)], p.y());
  }

  void doubleClickOpensTheFullImage() {
    w_->set_current_query(5);
    settle_images(*w_);
    ui::PairTile* tile = w_->view_as<ui::PairView>("pair_view")->tiles().at(1);
    QTest::mouseDClick(tile, Qt::LeftButton, {}, QPoint(40, 40));
    QDialog* dialog = nullptr;
    for (QDialog* d : w_->view_as<ui::PairView>("pair_view")->findChildren<QDialog*>())
      if (d->isVisible()) dialog = d;
    QVERIFY(dialog);
    QCOMPARE(dialog->windowTitle(), tile->path());
    const QImage full = ui::ImageCache::load_full(tile->path());
    QLabel* label = nullptr;
    for (QLabel* l : dialog->findChildren<QLabel*>())
      if (!l->pixmap().isNull()) label = l;
    QVERIFY(label);
    QCOMPARE(label->pixmap().size(), full.size());
    dialog->close();
  }

  void imageCacheIsBounded() {
    const ui::Session& s = *w_->session();
    const QImage one = ui::ImageCache::load_full(
        QString::fromStdString(s.run.dataset.db_root + "/" + s.run.dataset.db_images[0]));
    QVERIFY(!one.isNull());
    ui::ImageCache cache(one.sizeInBytes() * 2 + 16, 0);
    QSignalSpy loaded(&cache, &ui::ImageCache::loaded);
    for (int i = 0; i < 20; ++i)
      QVERIFY(cache
                  .image(QString::fromStdString(s.run.dataset.db_root + "/" +
                                                s.run.dataset.db_images[size_t(i)]))
                  .isNull());
    cache.wait_for_loads();
    QCoreApplication::sendPostedEvents(&cache);
    QCOMPARE(loaded.count(), 20);
    QVERIFY(cache.cached_count() >= 1 && cache.cached_count() <= 2);
  }

  void exportsAChart() {
    const QString base = dir_.filePath("export/pr");
    QDir().mkpath(dir_.filePath("export"));
    w_->figure_view("precision_recall")->export_to((base + ".png").toStdString());
    w_->figure_view("precision_recall")->export_to((base + ".svg").toStdString());
    w_->figure_view("precision_recall")->export_to((base + ".pdf").toStdString());
    QVERIFY(testing::png_grey_stddev(base + ".png") > 1.0);
    QStringList texts;
    QVERIFY(testing::svg_parses(base + ".svg", &texts));
    QVERIFY(texts.join(" ").contains("pixel16-hs"));
    if (testing::have_program("pdfinfo")) QCOMPARE(testing::pdfinfo(base + ".pdf"), 0);
    QVERIFY_THROWS_EXCEPTION(
        std::exception,
        w_->figure_view("precision_recall")->export_to((base + ".bmp").toStdString()));
  }

  // A method whose checkpoint carried the student's collapse warning shows
  // it in the overview: in its notes and on its name.
  void collapseWarningShowsInTheOverview() {
    RunFile run = read_run_file(run_path_.toStdString());
    const std::string warned = run.methods.back().name;
    run.methods.back().warning = "the uncertainty collapsed: test";
    const QString path = dir_.filePath("warned.h5");
    write_run_file(path.toStdString(), run);
    QVERIFY(open(path));
    const QString notes = w_->view_as<ui::OverviewView>("overview")->notes_text();
    QVERIFY2(notes.contains(QString::fromStdString(warned)) &&
                 notes.contains("warning: the uncertainty collapsed: test"),
             qPrintable(notes));
    const int row = method_index(QString::fromStdString(warned));
    QVERIFY(row > 0);
    QVERIFY(w_->view_as<ui::OverviewView>("overview")
                ->table()
                ->item(row, 0)
                ->toolTip()
                .contains("collapsed"));
    QVERIFY(!w_->view_as<ui::OverviewView>("overview")
                 ->table()
                 ->item(0, 0)
                 ->toolTip()
                 .contains("collapsed"));
    QVERIFY(open(run_path_));
    QVERIFY(!w_->view_as<ui::OverviewView>("overview")->notes_text().contains("collapsed"));
  }

  void damagedFileGivesAMessage() {
    messages_.clear();
    QVERIFY(!open(damaged_path_));
    QCOMPARE(int(messages_.size()), 1);
    QCOMPARE(messages_.front().kind, ui::MessageKind::Error);
    QVERIFY(messages_.front().text.contains("damaged.h5"));
    // The open run is still shown and the window still works.
    QVERIFY(w_->session());
    QVERIFY(w_->session()->path.filename() == "city_run.h5");
    w_->set_current_query(2);
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->query(), 2);
  }

  void foreignFileGivesAMessage() {
    messages_.clear();
    QVERIFY(!open(foreign_path_));
    QCOMPARE(int(messages_.size()), 1);
    QVERIFY(messages_.front().text.contains("notes.h5"));
    QVERIFY(messages_.front().text.contains("not a STUN run file"));
    QVERIFY(w_->session());
  }

  void missingImagesGiveAMessageAndPlaceholders() {
    messages_.clear();
    QVERIFY(open(no_images_path_));
    QCOMPARE(int(messages_.size()), 1);
    QCOMPARE(messages_.front().kind, ui::MessageKind::Warning);
    QVERIFY(messages_.front().text.contains("no_images.h5"));
    QVERIFY(messages_.front().text.contains("missing"));
    w_->set_current_query(1);
    settle_images(*w_);
    QVERIFY(!w_->view_as<ui::PairView>("pair_view")->tiles().isEmpty());
    for (ui::PairTile* t : w_->view_as<ui::PairView>("pair_view")->tiles()) QVERIFY(t->missing());
    QVERIFY(w_->figure_view("histogram_spread")->figure());  // drawn with placeholders
    // And a good file opens afterwards.
    messages_.clear();
    QVERIFY(open(run_path_));
    QVERIFY(messages_.empty());
  }

  // The Methods menu: a toggle per stored method turns its derived L2, PA
  // and SUE on and off; every view follows, the method and query stay.
  void derivedMethodsToggleFromTheMethodsMenu() {
    QVERIFY(open(run_path_));
    QCOMPARE(w_->derived_bases(), QStringList{"pixel16"});
    QVERIFY(method_index("pixel16:sue") >= 0);
    auto action = [&](const QString& text) -> QAction* {
      for (QAction* a : w_->methods_menu()->actions())
        if (a->text() == text) return a;
      return nullptr;
    };
    QVERIFY(action("pixel16") && action("pixel16")->isChecked());
    QVERIFY(action("pixel16-hs") && !action("pixel16-hs")->isChecked());
    QVERIFY(w_->figure_view("decision")->figure());
    QVERIFY(w_->figure_view("decision")->figure()->chart("decision"));

    w_->set_method(method_index("pixel8-tex"));
    const int64_t q = w_->session()->methods.front().eval->queries.at(5);
    w_->set_current_query(q);
    QVERIFY(w_->set_derived_enabled("pixel16-hs", true));
    QCOMPARE(w_->derived_bases(), (QStringList{"pixel16-hs", "pixel16"}));
    QCOMPARE(w_->view_as<ui::OverviewView>("overview")->table()->rowCount(), 9);
    QCOMPARE(w_->session()->methods[size_t(w_->method())].name, QString("pixel8-tex"));
    QCOMPARE(w_->current_query(), q);
    // The derived method is evaluated exactly as the evaluation job does it.
    const ui::Session& s = *w_->session();
    const ui::MethodData& sue = s.methods[size_t(method_index("pixel16-hs:sue"))];
    QVERIFY(sue.eval->has_uncertainty);
    QCOMPARE(sue.eval->u, sue.record->q_u);
    QCOMPARE(sue.eval->recall.at(1),
             s.methods[size_t(method_index("pixel16-hs"))].eval->recall.at(1));
    QVERIFY(
        w_->view_as<ui::OverviewView>("overview")->table_as("markdown").contains("pixel16-hs:pa"));

    // Through the menu (the toggle is queued: it rebuilds the menu).
    action("pixel16")->trigger();
    QTRY_VERIFY(method_index("pixel16:l2") < 0);
    QCOMPARE(w_->derived_bases(), QStringList{"pixel16-hs"});
    QVERIFY(action("pixel16") && !action("pixel16")->isChecked());
    QVERIFY(action("pixel16-hs") && action("pixel16-hs")->isChecked());

    // Every view takes a derived method like a learned variance.
    w_->set_method(method_index("pixel16-hs:sue"));
    QVERIFY(w_->figure_view("histogram_spread")->figure());
    QVERIFY(!w_->set_derived_enabled("nobody", true));
    QVERIFY(w_->set_derived_enabled("pixel16-hs", false));
    QVERIFY(w_->derived_bases().isEmpty());
    QCOMPARE(w_->view_as<ui::OverviewView>("overview")->table()->rowCount(), 3);
    QVERIFY(messages_.empty());
  }

  // A run pooled from two cities (as `stun embed` writes an MSLS folder's):
  // the overview shows each city alone and the correlations with the query
  // attributes; the browser shows the attributes as columns, sorts on them,
  // and filters on a typed condition.
  void pooledRunShowsEachCityAndFiltersOnAttributes() {
    const fs::path root = dir_.path().toStdString();
    const RunFile one = testing::make_city_run(root / "city", {"pixel16-hs", "pixel16"});
    const QString path = dir_.filePath("pooled.h5");
    write_run_file(path.toStdString(), pool_runs({{"cph", one}, {"sf", one}}));
    QVERIFY(open(path));
    const ui::Session& s = *w_->session();
    const int64_t nq = s.run.dataset.num_queries();
    QCOMPARE(s.cities.size(), size_t(2));
    QTableWidget* cities = w_->view_as<ui::OverviewView>("overview")->cities_table();
    QVERIFY(cities->isVisibleTo(w_.get()));
    QCOMPARE(cities->rowCount(), 2 * int(s.methods.size()));
    QCOMPARE(cities->item(0, 0)->text(), QString("cph"));
    QCOMPARE(cities->item(int(s.methods.size()), 0)->text(), QString("sf"));
    // The same images in both cities: each city alone has the pool's recall.
    QCOMPARE(cities->item(0, 3)->text(),
             QString::number(s.methods.front().eval->recall.at(1), 'f', 3));
    QTableWidget* attrs = w_->view_as<ui::OverviewView>("overview")->attributes_table();
    QVERIFY(attrs->isVisibleTo(w_.get()));
    QVERIFY(!attrs->findItems("city=sf", Qt::MatchExactly).isEmpty());
    QVERIFY(!attrs->findItems("haze", Qt::MatchExactly).isEmpty());

    // Attribute columns, sortable.
    ui::QueryTableModel* model = w_->query_model();
    int city_col = -1;
    for (int c = ui::QueryTableModel::NumColumns; c < model->columnCount(); ++c)
      if (model->headerData(c, Qt::Horizontal).toString() == "city") city_col = c;
    QVERIFY(city_col > 0);
    QCOMPARE(model->index(0, city_col).data().toString(), QString("cph"));
    w_->browser()->sortByColumn(city_col, Qt::DescendingOrder);
    QCOMPARE(w_->proxy()->index(0, city_col).data().toString(), QString("sf"));
    w_->browser()->sortByColumn(ui::QueryTableModel::Query, Qt::AscendingOrder);

    // Conditions: typed into the box, Enter applies; a bad one is named and
    // leaves the rows as they were.
    QVERIFY(w_->condition_edit()->isEnabled());
    w_->condition_edit()->setText("city = sf");
    QTest::keyClick(w_->condition_edit(), Qt::Key_Return);
    QCOMPARE(w_->proxy()->rowCount(), int(nq / 2));
    auto* status = w_->findChild<QLabel*>("browser_status");
    QVERIFY(status && status->text().contains("where city = sf"));
    QVERIFY(w_->set_query_condition("city = sf and haze > 0"));
    const int hazy = w_->proxy()->rowCount();
    QVERIFY(hazy > 0 && hazy < int(nq / 2));
    QVERIFY(!w_->set_query_condition("fog > 1"));
    QVERIFY(status->text().contains("no query attribute 'fog'"));
    QCOMPARE(w_->proxy()->rowCount(), hazy);
    // Clearing the box lifts it.
    w_->condition_edit()->clear();
    QCOMPARE(w_->proxy()->rowCount(), int(nq));
    QVERIFY(messages_.empty());
  }

  // The Attributes tab: the current method's uncertainty against a number
  // attribute, the binned mean, rho in the title; clicking a point selects
  // its query. Defaults to the attribute the uncertainty follows most.
  void attributesTabScattersUncertaintyAgainstAnAttribute() {
    QVERIFY(open(run_path_));
    w_->set_method(method_index("pixel16-hs"));
    QComboBox* box = w_->view_as<ui::AttributesView>("attributes")->attribute_box();
    QVERIFY(box->count() > 5);
    QCOMPARE(box->findText("limited_view"), -1);  // text: not a scatter
    const ui::Session& s = *w_->session();
    double best = -1;
    QString strongest;
    for (size_t i = 0; i < s.correlations.attributes.size(); ++i) {
      const QString name = QString::fromStdString(s.correlations.attributes[i]);
      const double r = std::fabs(s.correlations.rows.front().rho[i]);
      if (box->findText(name) >= 0 && std::isfinite(r) && r > best) best = r, strongest = name;
    }
    QCOMPARE(box->currentText(), strongest);
    box->setCurrentText("haze");
    ui::Figure* f = w_->figure_view("attributes")->figure();
    QVERIFY(f && f->chart("attribute_scatter"));
    QVERIFY(f->title().contains("against haze"));
    QVERIFY(f->title().contains("Spearman's rho"));
    auto scatters = series_of<QScatterSeries>(f->chart("attribute_scatter"));
    QCOMPARE(scatters.size(), 2);
    const ui::MethodData& m = s.methods[size_t(w_->method())];
    QCOMPARE(int(scatters[0]->count() + scatters[1]->count()), int(m.eval->queries.size()));
    QCOMPARE(series_of<QLineSeries>(f->chart("attribute_scatter")).size(), 1);
    // Click exactly on a point: its query becomes current.
    const QPointF p = scatters[1]->count() > 0 ? scatters[1]->at(0) : scatters[0]->at(0);
    emit(scatters[1]->count() > 0 ? scatters[1] : scatters[0])->clicked(p);
    const int64_t q = w_->current_query();
    const Attribute* haze = find_attribute(s.run.dataset.q_attributes, "haze");
    QCOMPARE(haze->numbers[size_t(q)], p.x());
    QCOMPARE(m.eval->u[size_t(q)], p.y());
    // A method without uncertainty says so.
    w_->set_method(method_index("pixel16"));
    QVERIFY(!w_->figure_view("attributes")->figure());
    // The report's export path draws it too.
    w_->set_method(method_index("pixel16-hs"));
    const QString svg = dir_.filePath("attribute.svg");
    w_->figure_view("attributes")->export_to(svg.toStdString());
    QVERIFY(testing::svg_parses(svg));
  }

  // The database browser: per image its top-1 count, distractor count,
  // metres to the nearest query and mean uncertainty; the most retrieved
  // image first, with the queries that have it in their top-k; activating
  // one selects it; the hubness chart's bars select an image by count.
  void databaseBrowserShowsHubsAndTheirQueries() {
    QVERIFY(open(run_path_));
    w_->set_method(method_index("pixel16-hs"));
    ui::DatabaseView* v = w_->view_as<ui::DatabaseView>("database_browser");
    const ui::Session& s = *w_->session();
    const ui::MethodData& m = s.methods[size_t(w_->method())];
    const DatabaseStats& st = v->stats();
    QCOMPARE(int64_t(st.top1.size()), s.run.dataset.num_db());
    int64_t sum = 0, wrong = 0;
    for (size_t i = 0; i < st.top1.size(); ++i) sum += st.top1[i], wrong += st.wrong_top1[i];
    QCOMPARE(sum, int64_t(m.eval->queries.size()));
    int64_t wrong_queries = 0;
    for (int64_t q : m.eval->queries) wrong_queries += m.eval->correct[size_t(q)] ? 0 : 1;
    QCOMPARE(wrong, wrong_queries);
    QCOMPARE(v->table()->model()->rowCount(), int(s.run.dataset.num_db()));
    // The most retrieved image is selected, its retrievers listed.
    const int64_t db = v->current_database_image();
    QCOMPARE(st.top1[size_t(db)], *std::max_element(st.top1.begin(), st.top1.end()));
    QVERIFY(v->retrievers()->count() >= st.top1[size_t(db)]);
    // The pair view's k is the depth searched.
    const int shown = v->retrievers()->count(), k0 = w_->view_as<ui::PairView>("pair_view")->k();
    w_->view_as<ui::PairView>("pair_view")->set_k(k0 == 1 ? 2 : 1);
    if (k0 != 1) QCOMPARE(int64_t(v->retrievers()->count()), st.top1[size_t(db)]);
    w_->view_as<ui::PairView>("pair_view")->set_k(k0);
    QCOMPARE(v->retrievers()->count(), shown);
    const int64_t q = v->retrievers()->item(0)->data(Qt::UserRole).toLongLong();
    emit v->retrievers()->itemClicked(v->retrievers()->item(0));
    QCOMPARE(w_->current_query(), q);
    // Sorting on a column sorts the whole column on its numbers.
    auto sorted = [&](int col, bool ascending) {
      QAbstractItemModel* pm = v->table()->model();
      for (int r = 1; r < pm->rowCount(); ++r) {
        const double a = pm->index(r - 1, col).data(Qt::UserRole).toDouble();
        const double b = pm->index(r, col).data(Qt::UserRole).toDouble();
        if (ascending ? a > b : a < b) return false;
      }
      return true;
    };
    v->table()->sortByColumn(3, Qt::AscendingOrder);
    QVERIFY(sorted(3, true));
    v->table()->sortByColumn(4, Qt::DescendingOrder);
    QVERIFY(sorted(4, false));
    v->table()->sortByColumn(1, Qt::DescendingOrder);
    QVERIFY(sorted(1, false));
    // Hubness: the bars add up to the database; a bar selects an image.
    ui::Figure* f = v->hubness_view()->figure();
    QVERIFY(f && f->chart("hubness"));
    auto bars = series_of<QBarSeries>(f->chart("hubness"));
    QCOMPARE(bars.size(), 1);
    double total = 0;
    for (int i = 0; i < bars[0]->barSets()[0]->count(); ++i) total += bars[0]->barSets()[0]->at(i);
    QCOMPARE(int64_t(total), s.run.dataset.num_db());
    emit bars[0]->clicked(0, bars[0]->barSets()[0]);
    QCOMPARE(st.top1[size_t(v->current_database_image())], int64_t(0));
    // A double click on the image opens it at full resolution.
    auto* image = v->findChild<QLabel*>("database_image");
    QVERIFY(image);
    QTest::mouseDClick(image, Qt::LeftButton);
    QDialog* full = nullptr;
    for (QDialog* dl : v->findChildren<QDialog*>())
      if (dl->isVisible()) full = dl;
    QVERIFY(full);
    const QString want = QString::fromStdString(
        dataset_image_path(s.run.dataset.db_root,
                           s.run.dataset.db_images[size_t(v->current_database_image())])
            .string());
    QCOMPARE(full->windowTitle(), want);
    const QImage on_disk(want);
    QVERIFY(!on_disk.isNull());
    bool full_size = false;
    for (QLabel* l : full->findChildren<QLabel*>())
      full_size |= !l->pixmap().isNull() && l->pixmap().size() == on_disk.size();
    QVERIFY(full_size);
    full->close();
    const QString svg = dir_.filePath("hubness.svg");
    v->hubness_view()->export_to(svg.toStdString());
    QVERIFY(testing::svg_parses(svg));
    // Another method: the browser sorts on that method's counts (the sort
    // keys are gathered anew when the rows change).
    const int other = (w_->method() + 1) % int(s.methods.size());
    w_->set_method(other);
    const DatabaseStats& st2 = v->stats();
    QVERIFY(sorted(1, false));
    QAbstractItemModel* pm = v->table()->model();
    QCOMPARE(int64_t(pm->index(0, 1).data(Qt::UserRole).toDouble()),
             *std::max_element(st2.top1.begin(), st2.top1.end()));
  }

  // Getting around: the search box, the next wrong query by uncertainty,
  // and the browser's rows as CSV.
  void searchNextWrongAndExportRows() {
    QVERIFY(open(run_path_));
    w_->set_method(method_index("pixel16-hs"));
    const ui::Session& s = *w_->session();
    QVERIFY(w_->search("7"));
    QCOMPARE(w_->current_query(), int64_t(7));
    const std::string name = s.run.dataset.q_images[12];
    w_->search_edit()->setText(QString::fromStdString(name));
    QTest::keyClick(w_->search_edit(), Qt::Key_Return);
    QCOMPARE(w_->current_query(), int64_t(12));
    QVERIFY(!w_->search("no such image"));
    QVERIFY(!w_->search("100000"));
    QCOMPARE(w_->current_query(), int64_t(12));

    const MethodEvaluation& e = *s.methods[size_t(w_->method())].eval;
    std::vector<int64_t> wrong;
    for (int64_t q : e.queries)
      if (!e.correct[size_t(q)]) wrong.push_back(q);
    QVERIFY(wrong.size() >= 2);
    // From a query that is right, the first is the most uncertain wrong one.
    for (int64_t q : e.queries) {
      if (e.correct[size_t(q)]) {
        w_->set_current_query(q);
        break;
      }
    }
    std::stable_sort(wrong.begin(), wrong.end(),
                     [&](int64_t a, int64_t b) { return e.u[size_t(a)] > e.u[size_t(b)]; });
    QVERIFY(w_->next_wrong(true));
    QCOMPARE(w_->current_query(), wrong[0]);
    QVERIFY(w_->next_wrong(true));
    QCOMPARE(w_->current_query(), wrong[1]);
    QVERIFY(w_->next_wrong(false));
    QCOMPARE(w_->current_query(), wrong.back());
    w_->set_method(method_index("pixel16"));
    QVERIFY(!w_->next_wrong(true));  // no uncertainty to rank by
    w_->set_method(method_index("pixel16-hs"));

    QVERIFY(w_->set_query_condition("haze > 0"));
    const QString csv = dir_.filePath("rows.csv");
    w_->export_browser_rows(csv.toStdString());
    QFile f(csv);
    QVERIFY(f.open(QIODevice::ReadOnly));
    const QStringList lines = QString::fromUtf8(f.readAll()).split('\n', Qt::SkipEmptyParts);
    QCOMPARE(lines.size(), w_->proxy()->rowCount() + 1);
    QVERIFY(lines.front().startsWith("query,top-1 ok,uncertainty"));
    QVERIFY(lines.front().contains(",haze,"));
    QVERIFY(lines.front().endsWith(",image"));
    QVERIFY(w_->set_query_condition(""));
  }

  // A database image found by the search box is shown in the database
  // browser and marked on the map; a query name still finds the query.
  void searchFindsDatabaseImagesAndTheMapMarksThem() {
    QVERIFY(open(run_path_));
    w_->set_method(method_index("pixel16-hs"));
    const PlaceDataset& d = w_->session()->run.dataset;
    QVERIFY(w_->search("db 3"));
    QCOMPARE(w_->view_as<ui::DatabaseView>("database_browser")->current_database_image(),
             int64_t(3));
    QCOMPARE(w_->view_as<ui::MapView>("map")->database_mark(), int64_t(3));
    QChart* map = w_->view_as<ui::MapView>("map")->figure()->chart("map");
    QScatterSeries* mark = nullptr;
    for (QScatterSeries* sc : series_of<QScatterSeries>(map))
      if (sc->name() == "database image") mark = sc;
    QVERIFY(mark);
    QCOMPARE(mark->count(), 1);
    const QPointF at = mark->at(0);
    const std::string name = d.db_images[8];
    QVERIFY(w_->search(QString::fromStdString("db:" + name)));
    QCOMPARE(w_->view_as<ui::DatabaseView>("database_browser")->current_database_image(),
             int64_t(8));
    QCOMPARE(mark->count(), 1);
    // The mark moved by database image 8's offset from image 3, in metres.
    QCOMPARE(mark->at(0) - at,
             QPointF(d.utm_db(8, 0) - d.utm_db(3, 0), d.utm_db(8, 1) - d.utm_db(3, 1)));
    // A database name no query has is found without the "db" prefix.
    const std::string only_db = d.db_images[5];
    bool in_queries = false;
    for (const auto& q : d.q_images) in_queries |= q.find(only_db) != std::string::npos;
    if (!in_queries) {
      QVERIFY(w_->search(QString::fromStdString(only_db)));
      QCOMPARE(w_->view_as<ui::DatabaseView>("database_browser")->current_database_image(),
               int64_t(5));
    }
    QVERIFY(!w_->search("db 100000"));
    QVERIFY(!w_->search("db:no such image"));
    const int64_t last = in_queries ? 8 : 5;
    QCOMPARE(w_->view_as<ui::DatabaseView>("database_browser")->current_database_image(), last);
    // A query index is still a query.
    QVERIFY(w_->search("4"));
    QCOMPARE(w_->current_query(), int64_t(4));
  }

  // Method against method: the second method's columns, the filters on the
  // two top-1 outcomes, the scatter of the two uncertainties (a click
  // selects its query) and the pair view's second row.
  void secondMethodComparesTwoMethods() {
    QVERIFY(open(run_path_));
    const int a = method_index("pixel16-hs"), b = method_index("pixel16:l2");
    QVERIFY(a >= 0 && b >= 0);
    w_->set_method(a);
    const ui::Session& s = *w_->session();
    const int base_columns = w_->query_model()->columnCount();
    QCOMPARE(w_->second_method(), -1);
    QVERIFY(!w_->set_agreement_filter(int(Agreement::BothWrong)));
    QVERIFY(w_->figure_view("versus")->figure() == nullptr);  // a message: choose a second method
    // The toolbar's box: entry 0 is "none", then the methods.
    QCOMPARE(w_->second_box()->count(), int(s.methods.size()) + 1);
    w_->second_box()->setCurrentIndex(b + 1);
    emit w_->second_box()->activated(b + 1);
    QCOMPARE(w_->second_method(), b);
    QCOMPARE(w_->query_model()->columnCount(), base_columns + 3);
    const int c0 = ui::QueryTableModel::NumColumns;
    QCOMPARE(w_->query_model()->headerData(c0, Qt::Horizontal).toString(),
             QString("pixel16:l2 ok"));
    // The columns are the second method's numbers.
    const MethodEvaluation& eb = *s.methods[size_t(b)].eval;
    const Retrieval& rb = s.methods[size_t(b)].record->retrieval;
    for (int q : {0, 5, 9}) {
      QCOMPARE(w_->query_model()->sort_value(q, c0 + 1), eb.u[size_t(q)]);
      QCOMPARE(w_->query_model()->sort_value(q, c0 + 2), double(rb.preds(q, 0)));
    }
    // Attribute columns moved along.
    QVERIFY(w_->query_model()->attribute_of_column(c0 + 3) != nullptr);
    // The comparison counts add up to the evaluated queries, by hand.
    const MethodEvaluation& ea = *s.methods[size_t(a)].eval;
    std::array<int64_t, 4> n{};
    for (int64_t q : ea.queries)
      ++n[size_t(ea.correct[size_t(q)] ? (eb.correct[size_t(q)] ? 0 : 1)
                                       : (eb.correct[size_t(q)] ? 2 : 3))];
    QCOMPARE(w_->comparison().counts, n);
    QCOMPARE(w_->agreement_box()->count(), 5);
    // Each filter leaves exactly its case's queries.
    for (int g = 0; g < 4; ++g) {
      QVERIFY(w_->set_agreement_filter(g));
      QCOMPARE(int64_t(w_->proxy()->rowCount()), n[size_t(g)]);
      for (int r = 0; r < w_->proxy()->rowCount(); ++r) {
        const int64_t q = w_->proxy()->mapToSource(w_->proxy()->index(r, 0)).row();
        QCOMPARE(int(w_->comparison().agreement[size_t(q)]), g);
      }
    }
    QVERIFY(w_->set_agreement_filter(int(Agreement::OnlyARight)));
    if (n[1] > 0) {
      QVERIFY(w_->current_query() >= 0);
      QCOMPARE(int(w_->comparison().agreement[size_t(w_->current_query())]), 1);
    }
    QVERIFY(w_->set_agreement_filter(-1));
    QCOMPARE(int64_t(w_->proxy()->rowCount()), s.run.dataset.num_queries());
    // The scatter: four series, rho in the title, a click picks the query
    // whose point is nearest.
    ui::Figure* f = w_->figure_view("versus")->figure();
    QVERIFY(f && f->chart("versus_scatter"));
    QVERIFY(f->title().contains("Spearman's rho"));
    const auto pts = series_of<QScatterSeries>(f->chart("versus_scatter"));
    QCOMPARE(pts.size(), 4);
    int total = 0;
    for (QScatterSeries* sc : pts) total += sc->count();
    QCOMPARE(int64_t(total), int64_t(ea.queries.size()));
    const MethodComparison& cmp = w_->comparison();
    const size_t i = cmp.queries.size() / 2;
    for (QScatterSeries* sc : pts) {
      if (sc->count() == 0) continue;
      emit sc->clicked(QPointF(cmp.u_a[i], cmp.u_b[i]));
      break;
    }
    QCOMPARE(w_->current_query(), cmp.queries[i]);
    // On rank axes the points are the ranks over N, and a click still picks.
    w_->view_as<ui::VersusView>("versus")->set_ranks(true);
    QVERIFY(w_->figure_view("versus")->figure()->name().endsWith("_ranks"));
    const auto [rx, ry] = ui::versus_points(cmp, true);
    QCOMPARE(rx, [&] {
      std::vector<double> r = average_ranks(cmp.u_a);
      for (double& v : r) v /= double(r.size());
      return r;
    }());
    const size_t j = cmp.queries.size() / 3;
    emit series_of<QScatterSeries>(w_->figure_view("versus")->figure()->chart("versus_scatter"))[0]
        ->clicked(QPointF(rx[j], ry[j]));
    QCOMPARE(w_->current_query(), cmp.queries[j]);
    w_->view_as<ui::VersusView>("versus")->set_ranks(false);
    const QString svg = dir_.filePath("versus.svg");
    w_->figure_view("versus")->export_to(svg.toStdString());
    QVERIFY(testing::svg_parses(svg));
    // The pair view: the second method's k matches under the first's.
    const int k = w_->view_as<ui::PairView>("pair_view")->k();
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->second_tiles().size(), k);
    const int64_t q = w_->current_query();
    const QString first = QString::fromStdString(
        dataset_image_path(s.run.dataset.db_root, s.run.dataset.db_images[size_t(rb.preds(q, 0))])
            .string());
    QCOMPARE(w_->view_as<ui::PairView>("pair_view")->second_tiles().front()->path(), first);
    // Changing the derived methods keeps the second method by name.
    QVERIFY(w_->set_derived_enabled("pixel16-hs", true));
    QCOMPARE(w_->second_method(), method_index("pixel16:l2"));
    QVERIFY(w_->set_derived_enabled("pixel16-hs", false));
    // Back to none: the columns and the row go.
    w_->set_second_method(-1);
    QCOMPARE(w_->query_model()->columnCount(), base_columns);
    QVERIFY(w_->view_as<ui::PairView>("pair_view")->second_tiles().isEmpty());
    QVERIFY(!w_->agreement_box()->isEnabled());
  }

  // The slice control: every chart evaluated over the queries satisfying a
  // condition, each title saying so; clicks in a chart select the run's
  // query; the reliability diagram overlays the slice on the whole set.
  void sliceRestrictsEveryChart() {
    QVERIFY(open(run_path_));
    const int a = method_index("pixel16-hs");
    w_->set_method(a);
    const ui::Session& s = *w_->session();
    const Attribute* haze = find_attribute(s.run.dataset.q_attributes, "haze");
    QVERIFY(haze);
    std::vector<int64_t> expected;
    for (int64_t q = 0; q < s.run.dataset.num_queries(); ++q)
      if (haze->numbers[size_t(q)] > 0) expected.push_back(q);
    QVERIFY(!expected.empty() && int64_t(expected.size()) < s.run.dataset.num_queries());
    w_->slice_edit()->setText("haze > 0");
    QTest::keyClick(w_->slice_edit(), Qt::Key_Return);
    QVERIFY(s.slice);
    QCOMPARE(s.slice_queries, expected);
    QVERIFY(w_->slice_label().contains(
        QString("%1 of %2 queries").arg(expected.size()).arg(s.run.dataset.num_queries())));
    // Every chart's title states the slice.
    for (ui::FigureView* v : std::initializer_list<ui::FigureView*>{
             w_->view_as<ui::ReliabilityView>("reliability")->view(),
             w_->figure_view("histogram_spread"), w_->figure_view("precision_recall"),
             w_->figure_view("cleaning"), w_->figure_view("decision"),
             w_->view_as<ui::MapView>("map"), w_->figure_view("attributes")}) {
      QVERIFY(v->figure());
      QVERIFY2(v->figure()->title().contains("slice haze > 0"), qPrintable(v->figure()->title()));
    }
    // The diagram is the slice's own evaluation: its bins hold only slice queries.
    const MethodEvaluation& e = *w_->view_as<ui::ReliabilityView>("reliability")->binned(a);
    QCOMPARE(e.num_queries, int64_t(expected.size()));
    QCOMPARE(e.num_evaluated, s.slice->methods[size_t(a)].eval->num_evaluated);
    // A bin click selects the run's queries, each one in the slice.
    int bin = 0;
    while (e.calibration.bins.members[size_t(bin)].empty()) ++bin;
    w_->view_as<ui::ReliabilityView>("reliability")->select_bin(a, bin);
    const std::vector<int64_t> picked = w_->selected_queries();
    QCOMPARE(picked.size(), e.calibration.bins.members[size_t(bin)].size());
    for (int64_t q : picked) QVERIFY(haze->numbers[size_t(q)] > 0);
    // The browser's bin column: only slice queries have a bin.
    const auto bins = w_->view_as<ui::ReliabilityView>("reliability")->bin_of_query(a);
    QCOMPARE(int64_t(bins.size()), s.run.dataset.num_queries());
    for (int64_t q = 0; q < s.run.dataset.num_queries(); ++q)
      if (haze->numbers[size_t(q)] <= 0) QCOMPARE(bins[size_t(q)], int64_t(-1));
    // A map click on a slice query selects that query of the run.
    QChart* map = w_->view_as<ui::MapView>("map")->figure()->chart("map");
    const int64_t target = expected.back();
    const PlaceDataset& d = s.run.dataset;
    QScatterSeries* level = nullptr;
    for (QScatterSeries* sc : series_of<QScatterSeries>(map))
      if (sc->name().startsWith("u ")) level = sc;
    QVERIFY(level);
    // The slice's map measures from the south-west corner of its own images.
    emit level->clicked(map_point(s.slice->run.dataset, d.utm_q(target, 0), d.utm_q(target, 1)));
    const int64_t got = w_->current_query();
    QVERIFY(got >= 0 && haze->numbers[size_t(got)] > 0);
    QVERIFY(std::hypot(d.utm_q(got, 0) - d.utm_q(target, 0), d.utm_q(got, 1) - d.utm_q(target, 1)) <
            1e-6);
    // Overlay: the whole set's lines and the slice's.
    w_->view_as<ui::ReliabilityView>("reliability")->set_overlay(true);
    QChart* rel =
        w_->view_as<ui::ReliabilityView>("reliability")->view()->figure()->chart("reliability");
    int whole = 0, sliced = 0;
    for (QLineSeries* l : series_of<QLineSeries>(rel)) {
      if (l->name().startsWith("pixel16-hs | slice (ECE"))
        ++sliced;
      else if (l->name().startsWith("pixel16-hs (ECE"))
        ++whole;
    }
    QCOMPARE(whole, 1);
    QCOMPARE(sliced, 1);
    QCOMPARE(w_->view_as<ui::ReliabilityView>("reliability")->binned(a)->num_queries,
             s.run.dataset.num_queries());
    w_->view_as<ui::ReliabilityView>("reliability")->set_overlay(false);
    // A bad condition keeps the slice and says why; the derived methods'
    // toggle keeps it; empty lifts it.
    const QColor refused("#ca3e47");  // resources/style/stun.qss
    QVERIFY(w_->slice_edit()->palette().color(QPalette::Text) != refused);
    QVERIFY(!w_->set_slice("haze > 1000"));
    QVERIFY(w_->slice_error().contains("no query matches"));
    QCOMPARE(s.slice_queries, expected);
    QCOMPARE(w_->slice_edit()->text(), QString("haze > 1000"));
    QCOMPARE(w_->slice_edit()->palette().color(QPalette::Text), refused);
    QVERIFY(w_->set_derived_enabled("pixel16-hs", true));
    QVERIFY(w_->session()->slice);
    QCOMPARE(w_->session()->slice->methods.size(), w_->session()->methods.size());
    QVERIFY(w_->set_derived_enabled("pixel16-hs", false));
    QVERIFY(w_->set_slice(""));
    QVERIFY(!w_->session()->slice);
    QVERIFY(w_->slice_edit()->palette().color(QPalette::Text) != refused);
    QVERIFY(!w_->figure_view("precision_recall")->figure()->title().contains("slice"));
    QCOMPARE(w_->view_as<ui::ReliabilityView>("reliability")->binned(a)->num_queries,
             s.run.dataset.num_queries());
  }

  // File > Train a model: every trainer, the teacher a student or PFE
  // learns from, resume, and adding the result to the open run.
  void trainDialogCoversEveryTrainer() {
    ui::TrainDialog d(nullptr, true);
    auto* method = d.findChild<QComboBox*>("train_method");
    auto* teacher = d.findChild<QLineEdit*>("train_teacher");
    auto* out = d.findChild<QLineEdit*>("train_out");
    auto* resume = d.findChild<QCheckBox*>("train_resume");
    auto* add = d.findChild<QCheckBox*>("train_add_to_run");
    QVERIFY(method && teacher && out && resume && add);
    QCOMPARE(method->count(), int(trainable_methods().size()));
    // The dialog's defaults and tooltips are the described options' (the CLI's).
    auto* preset = d.findChild<QComboBox*>("train_preset");
    auto* loss = d.findChild<QComboBox*>("train_loss");
    QVERIFY(preset && loss);
    QCOMPARE(preset->currentText().toStdString(), TrainRequest{}.preset);
    QCOMPARE(loss->currentText().toStdString(), TrainRequest{}.loss);
    QCOMPARE(loss->count(), 3);
    QVERIFY(preset->toolTip().contains("preset"));
    QVERIFY(!teacher->isEnabled());  // a teacher learns from none
    method->setCurrentIndex(method->findData("student"));
    QVERIFY(teacher->isEnabled());
    QVERIFY(out->text().endsWith("/stun-student"));
    teacher->setText("/runs/teacher/best.pt");
    resume->setChecked(true);
    add->setChecked(true);
    TrainRequest r = d.request();
    QCOMPARE(r.method, std::string("student"));
    QCOMPARE(r.teacher, fs::path("/runs/teacher/best.pt"));
    QVERIFY(r.resume);
    QVERIFY(d.add_to_run());
    // With STUN_GUI_SHOT_DIR set, the dialog is kept there (the docs' picture,
    // scripts/gui_screenshots.sh).
    if (const QString shots = qEnvironmentVariable("STUN_GUI_SHOT_DIR"); !shots.isEmpty()) {
      QDir().mkpath(shots);
      d.findChild<QLineEdit*>("train_data")->setText("/data/synthcity");
      d.show();
      QVERIFY(d.grab().save(shots + "/train_dialog.png"));
      d.hide();
    }
    // A folder the user typed stays when the method changes.
    out->setText("/runs/mine");
    method->setCurrentIndex(method->findData("btl"));
    QVERIFY(!teacher->isEnabled());
    r = d.request();
    QCOMPARE(r.out_dir, fs::path("/runs/mine"));
    QVERIFY(r.teacher.empty());
    QCOMPARE(trained_kind("student"), std::string("stun"));
    // Without an open run there is nothing to add to.
    ui::TrainDialog none(nullptr, false);
    none.findChild<QCheckBox*>("train_add_to_run")->setChecked(true);
    QVERIFY(!none.add_to_run());
  }

  // Embedding an MSLS folder asks which cities and whether to keep the
  // panoramas; a structure file does not.
  void embeddingOptionsOfAnMslsFolder() {
    const fs::path msls = fs::path(dir_.path().toStdString()) / "msls";
    for (const char* c : {"cph", "sf"}) {
      for (const char* side : {"database", "query"}) {
        fs::create_directories(msls / "train_val" / c / side);
        std::ofstream(msls / "train_val" / c / side / "postprocessed.csv")
            << ",key,easting,northing\n";
      }
    }
    EmbedRequest r;
    r.structure = msls;
    ui::EmbedOptionsDialog d(r);
    auto* cities = d.findChild<QLineEdit*>("embed_cities");
    auto* panos = d.findChild<QCheckBox*>("embed_keep_panoramas");
    QVERIFY(cities && panos);
    QVERIFY(cities->placeholderText().contains("cph,sf"));
    cities->setText("sf");
    panos->setChecked(true);
    QCOMPARE(d.request().cities, std::vector<std::string>{"sf"});
    QVERIFY(d.request().keep_panoramas);
    EmbedRequest mat;
    mat.structure = dir_.filePath("x_test.mat").toStdString();
    ui::EmbedOptionsDialog plain(mat);
    QVERIFY(!plain.findChild<QLineEdit*>("embed_cities")->isVisibleTo(&plain));
    QVERIFY(plain.request().cities.empty());
  }

  // A released STUN result pickle (written as the STUN test phase does, by
  // tests/python/stun_pickle_writer.py) opens with its structure file; the
  // wrong structure file gives a message and leaves the window as it was.
  void opensAStunResultPickle() {
    const fs::path root = dir_.path().toStdString();
    const fs::path mat = testing::make_tiny_city(root / "city");
    const PlaceDataset d = read_structure_file(mat);
    RandomBenchmarkSpec spec;
    spec.num_db = d.num_db();
    spec.num_queries = d.num_queries();
    spec.dim = 8;
    const RandomBenchmark b = make_random_benchmark(spec);
    write_npy(root / "db_mu.npy", b.db_mu);
    write_npy(root / "q_mu.npy", b.q_mu);
    write_npy(root / "db_var.npy", b.db_sigma_sq);
    write_npy(root / "q_var.npy", b.q_sigma_sq);
    const QString pickle = dir_.filePath("results.pickle");
    QProcess p;
    p.start("/usr/bin/python3",
            {qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/stun_pickle_writer.py",
             QString::fromStdString(mat.string()),
             QString::fromStdString((root / "db_mu.npy").string()),
             QString::fromStdString((root / "q_mu.npy").string()),
             QString::fromStdString((root / "db_var.npy").string()),
             QString::fromStdString((root / "q_var.npy").string()), pickle});
    QVERIFY(p.waitForFinished(120000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    messages_.clear();
    QSignalSpy loaded(w_.get(), &ui::MainWindow::session_loaded);
    QSignalSpy failed(w_.get(), &ui::MainWindow::load_failed);
    QVERIFY(w_->open_stun_pickle(pickle, QString::fromStdString(mat.string())));
    QTRY_VERIFY_WITH_TIMEOUT(!loaded.isEmpty() || !failed.isEmpty(), 60000);
    QVERIFY(!loaded.isEmpty());
    QCOMPARE(w_->session()->run.methods.front().name, std::string("stun"));
    QCOMPARE(w_->session()->run.dataset.num_queries(), d.num_queries());
    QVERIFY(w_->session()->methods.front().eval->has_uncertainty);
    QVERIFY(messages_.empty());
    // The train split's structure file: refused by name, the run stays.
    const fs::path train = mat.parent_path() / "synthcity_train.mat";
    QVERIFY(fs::exists(train));
    QVERIFY(w_->open_stun_pickle(pickle, QString::fromStdString(train.string())));
    QTRY_VERIFY_WITH_TIMEOUT(!failed.isEmpty(), 60000);
    QCOMPARE(int(messages_.size()), 1);
    QVERIFY(messages_.front().text.contains("synthcity_train.mat"));
    QVERIFY(messages_.front().text.contains("different split"));
    QCOMPARE(w_->session()->path.filename().string(), std::string("results.pickle"));
    QVERIFY(open(run_path_));
    messages_.clear();
  }

  // File > Export the selected queries' matches: one PNG per selected query
  // with the pair view's k matches, as `stun export pairs` draws them.
  void exportsTheSelectedQueriesMatches() {
    QVERIFY(open(run_path_));
    w_->set_method(method_index("pixel16-hs"));
    const auto& qs = w_->session()->methods.front().eval->queries;
    w_->select_queries({qs.at(0), qs.at(2)});
    w_->view_as<ui::PairView>("pair_view")->set_k(3);
    const QStringList files = w_->export_selected_matches(dir_.filePath("matches"));
    QCOMPARE(files.size(), 2);
    for (const QString& f : files) QVERIFY2(testing::png_grey_stddev(f) > 1.0, qPrintable(f));
    // The pair view offers the same: its button asks the window, which
    // opens a folder dialog (a modal dialog a test cannot answer, so the
    // window's connection is cut here and the request counted instead).
    auto* button = w_->view_as<ui::PairView>("pair_view")->findChild<QPushButton*>("pair_export");
    QVERIFY(button && button->isVisibleTo(w_->view_as<ui::PairView>("pair_view")));
    QVERIFY(QObject::disconnect(w_->view_state(), &ui::ViewState::export_matches_requested,
                                w_.get(), nullptr));
    QSignalSpy asked(w_->view_state(), &ui::ViewState::export_matches_requested);
    button->click();
    QCOMPARE(asked.count(), 1);
    w_->clear_filter();
    QVERIFY(messages_.empty());
  }

  void screenshotsEveryView() {
    const QString out = dir_.filePath("shots");
    const QStringList files = w_->screenshot(out);
    QCOMPARE(files.size(), 14);  // eleven tabs, the pair view and both browsers
    for (const QString& f : files) {
      QVERIFY2(testing::png_grey_stddev(f) > 1.0, qPrintable(f));
    }
  }

  void exportAllWritesTheReport() {
    const QString out = dir_.filePath("all");
    w_->export_all(out);
    QVERIFY(QFileInfo::exists(out + "/index.html"));
    QVERIFY(QFileInfo::exists(out + "/table1.md"));
    QVERIFY(testing::png_grey_stddev(out + "/figures/precision_recall.png") > 1.0);
  }

  // A folder holding other output (here files of a report's names that stun
  // has no record of writing): the GUI asks, and writes only on yes.
  void exportAllAsksBeforeReplacingOtherFiles() {
    const QString out = dir_.filePath("foreign");
    QVERIFY(QDir().mkpath(out));
    {
      QFile f(out + "/index.html");
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write("someone else's page\n");
    }
    QStringList asked;
    bool answer = false;
    ui::set_question_hook([&](const QString&, const QString& text) {
      asked << text;
      return answer;
    });
    w_->export_all(out);
    QCOMPARE(asked.size(), 1);
    QVERIFY2(asked.front().contains("index.html") && asked.front().contains("no record"),
             qPrintable(asked.front()));
    QVERIFY(!QFileInfo::exists(out + "/table1.md"));  // no: nothing written
    answer = true;
    w_->export_all(out);
    ui::set_question_hook({});
    QCOMPARE(asked.size(), 2);
    QVERIFY(QFileInfo::exists(out + "/table1.md"));
    QFile page(out + "/index.html");
    QVERIFY(page.open(QIODevice::ReadOnly));
    QVERIFY(page.readAll().contains("STUN report"));
  }

  void theDemoButtonRunsTheDemoAndOpensIt() {
    QPushButton* demo = nullptr;
    for (QPushButton* b : w_->findChildren<QPushButton*>())
      if (b->text() == "Run the demo") demo = b;
    QVERIFY(demo);
    // The whole demo pipeline, in-process, on the tiny city with the tiny preset.
    DemoOptions o = w_->demo_options();
    QVERIFY(o.out.string().find("stun-demo") != std::string::npos);
    o.city_preset = "tiny";
    o.preset = preset_by_name("tiny");
    apply_override(o.preset, "tuples_per_epoch", "16");
    apply_override(o.preset, "epochs", "1");
    apply_override(o.preset, "student_epochs", "1");
    w_->set_demo_options(o);
    QSignalSpy loaded(w_.get(), &ui::MainWindow::session_loaded);
    QSignalSpy ended(w_->jobs(), &ui::JobRunner::ended);
    demo->click();
    QPointer<ui::DemoDialog> dialog = w_->demo_dialog();
    QVERIFY(dialog && dialog->isVisible());
    for (int i = 0; i < 5400 && loaded.isEmpty() && messages_.empty(); ++i) loaded.wait(100);
    QVERIFY2(messages_.empty(), qPrintable(messages_.empty() ? "" : messages_.front().text));
    QCOMPARE(loaded.count(), 1);
    QCOMPARE(w_->session()->path, o.out / "run.h5");
    // teacher and stun, the teacher's derived L2, PA and SUE, and its
    // verified inliers and re-ranking
    QCOMPARE(w_->view_as<ui::OverviewView>("overview")->table()->rowCount(), 7);
    QVERIFY(fs::exists(o.out / "metrics.json"));
    QVERIFY(!dialog || !dialog->isVisible());  // closed when the run opened
    QCOMPARE(ended.count(), 2);                // the pipeline, then opening its run
    QCOMPARE(ended.first().at(0).toString(), QString("demo"));
  }

  void settingsPersistAcrossWindows() {
    w_->view_as<ui::ReliabilityView>("reliability")->set_num_bins(12);
    w_->set_metric(MetricSpec::parse("mAP@1"));
    w_->view_as<ui::PairView>("pair_view")->set_k(3);
    w_->close();
    ui::MainWindow again;
    QCOMPARE(again.view_as<ui::ReliabilityView>("reliability")->num_bins(), 12);
    QCOMPARE(again.view_as<ui::PairView>("pair_view")->k(), 3);
    QCOMPARE(QSettings().value("metric").toString(), QString("mAP@1"));
    QCOMPARE(again.recent_files().front(), QString::fromStdString(w_->session()->path.string()));
    QVERIFY(again.recent_files().contains(QFileInfo(run_path_).absoluteFilePath()));
    QVERIFY(!again.session());
  }
};

int main(int argc, char** argv) {
  // Settings of this test go to a temporary folder, not the user's.
  QTemporaryDir config;
  qputenv("XDG_CONFIG_HOME", config.path().toUtf8());
  qputenv("XDG_DATA_HOME", config.path().toUtf8());
  QApplication app(argc, argv);
  QApplication::setOrganizationName("STUN Studio test");
  QApplication::setApplicationName("gui_test");
  GuiTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "gui_test.moc"
