#include "ui/gui/main_window.h"

#include <QApplication>
#include <QChart>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QLabel>
#include <QLineEdit>
#include <QMimeData>
#include <QScatterSeries>
#include <QSettings>
#include <QStackedWidget>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableView>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"
#include "ui/charts/curve_charts.h"
#include "ui/charts/gallery.h"
#include "ui/charts/style.h"
#include "ui/gui/database_view.h"
#include "ui/gui/demo_dialog.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/image_cache.h"
#include "ui/gui/job_dialogs.h"
#include "ui/gui/job_status_bar.h"
#include "ui/gui/map_view.h"
#include "ui/gui/message.h"
#include "ui/gui/overview_view.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_model.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/recent_files.h"
#include "ui/gui/reliability_view.h"
#include "ui/gui/resources.h"
#include "ui/gui/session.h"
#include "ui/gui/start_page.h"
#include "ui/report/report_writer.h"

namespace stun::ui {
namespace {

template <class T>
T* series_named(QChart* chart, const QString& name) {
  for (QAbstractSeries* s : chart->series()) {
    if (s->name() == name) return qobject_cast<T*>(s);
  }
  return nullptr;
}

}  // namespace

MainWindow::MainWindow(QWidget* parent)
    : QMainWindow(parent),
      cache_(new ImageCache(256ll << 20, 480, this)),
      jobs_(new JobRunner(this)),
      status_(new JobStatusBar(jobs_)),
      stack_(new QStackedWidget),
      start_(new StartPage),
      tabs_(new QTabWidget),
      overview_(new OverviewView),
      reliability_(new ReliabilityView),
      hs_(new FigureView),
      pr_(new FigureView),
      cleaning_(new FigureView),
      decision_(new FigureView),
      training_(new FigureView),
      map_(new MapView),
      browser_(new QTableView),
      model_(new QueryTableModel(this)),
      proxy_(new QueryFilterProxy(this)),
      browser_status_(new QLabel),
      condition_(new QLineEdit),
      attribute_view_(new FigureView),
      attribute_box_(new QComboBox),
      search_(new QLineEdit),
      database_(new DatabaseView),
      second_box_(new QComboBox),
      agreement_box_(new QComboBox),
      versus_view_(new FigureView),
      pair_(new PairView(cache_)),
      method_box_(new QComboBox),
      metric_box_(new QComboBox) {
  setWindowTitle(tr("STUN Studio"));
  setAcceptDrops(true);
  setObjectName("main_window");
  setWindowIcon(application_icon());
  if (QApplication::windowIcon().isNull()) QApplication::setWindowIcon(windowIcon());
  setStyleSheet(style_sheet());
  demo_options_.out =
      (QStandardPaths::writableLocation(QStandardPaths::AppLocalDataLocation) + "/stun-demo")
          .toStdString();
  make_tabs();
  stack_->addWidget(start_);
  stack_->addWidget(tabs_);
  setCentralWidget(stack_);
  QDockWidget* browser_dock = make_browser_dock();
  QDockWidget* pair_dock = make_pair_dock();
  pair_->observe(selection_);
  map_->observe(selection_);
  // The database browser shares the query browser's place, one tab each.
  auto* database_dock = new QDockWidget(tr("Database browser"));
  database_dock->setObjectName("database_dock");
  database_dock->setWidget(database_);
  addDockWidget(Qt::RightDockWidgetArea, database_dock);
  tabifyDockWidget(browser_dock, database_dock);
  browser_dock->raise();
  connect(database_, &DatabaseView::query_activated, this, &MainWindow::set_current_query);
  connect(database_, &DatabaseView::database_image_changed, map_, &MapView::set_database_mark);
  connect(pair_, &PairView::k_changed, database_, &DatabaseView::set_k);
  make_toolbar();
  statusBar()->addPermanentWidget(status_);

  connect(start_, &StartPage::open_requested, this, &MainWindow::choose_file);
  connect(start_, &StartPage::embed_requested, this, &MainWindow::choose_embedding);
  connect(start_, &StartPage::train_requested, this, &MainWindow::choose_training);
  connect(start_, &StartPage::demo_requested, this, &MainWindow::run_demo);
  connect(start_, &StartPage::recent_activated, this, &MainWindow::open_file);
  connect(map_, &MapView::query_clicked, this,
          [this](int64_t q) { set_current_query(to_whole(q)); });
  connect(reliability_, &ReliabilityView::bin_selected, this,
          [this](int method, int, const std::vector<int64_t>& queries) {
            if (method != method_) method_box_->setCurrentIndex(method);
            select_queries(queries);
          });
  connect(reliability_, &ReliabilityView::bins_changed, this,
          [this] { model_->set_bins(reliability_->bin_of_query(method_)); });

  make_menus();
  restore_settings(browser_dock, pair_dock);
  close_file();
}

MainWindow::~MainWindow() {
  jobs_->cancel();
  jobs_->wait();
}

QStringList MainWindow::recent_files() const { return recent_->files(); }

void MainWindow::show_session(std::unique_ptr<Session> session) {
  detach_views();
  session_ = std::move(session);
  method_ = -1;
  setWindowTitle(tr("%1 - STUN Studio").arg(QString::fromStdString(session_->path.string())));
  second_name_.clear();
  agreement_ = -1;
  selection_->set_slice({}, 0);
  {
    const QSignalBlocker block(slice_edit_);
    slice_edit_->clear();
  }
  set_query_condition({});
  fill_attribute_box();
  attach_views(-1);
  size_attribute_columns();
  rebuild_methods_menu();
  stack_->setCurrentIndex(1);
  if (session_->num_missing_images > 0) {
    const PlaceDataset& d = session_->run.dataset;
    show_message(this, MessageKind::Warning, tr("Images missing"),
                 tr("%1\n\n%2 of the %3 database and query images are missing, e.g.\n%4\n\nMarked "
                    "placeholders are shown instead; the metrics do not need the images.")
                     .arg(QString::fromStdString(session_->path.string()))
                     .arg(session_->num_missing_images)
                     .arg(d.num_db() + d.num_queries())
                     .arg(QString::fromStdString(session_->missing_images.front())));
  }
  emit session_loaded();
}

void MainWindow::detach_views() {
  // Views drop their pointers into the session before it changes or goes.
  model_->set_method(nullptr, -1);
  database_->set_method(nullptr, -1, 5);
  map_->set_method(nullptr, -1);
  pair_->set_second(-1);
  pair_->set_session(nullptr, -1);
  reliability_->set_slice(nullptr, nullptr, {});
  second_ = -1;
  comparison_ = {};
  proxy_->set_agreement({});
  reliability_->set_session(nullptr);
  overview_->set_session(nullptr);
}

void MainWindow::attach_views(int method) {
  {
    const QSignalBlocker block(method_box_);
    method_box_->clear();
    for (const MethodData& m : session_->methods) method_box_->addItem(m.name);
  }
  overview_->set_session(session_.get());
  const auto& methods = session_->methods;
  pr_->set_figure(make_pr_figure(charts().methods));
  mark_slice(pr_);
  const auto uncertain = with_uncertainty(charts().methods);
  if (uncertain.empty()) {
    cleaning_->set_message(
        tr("No method in this run has an uncertainty: no query cleaning curve."));
    decision_->set_message(
        tr("No method in this run has an uncertainty: no top-1 decision curve. Turn on a "
           "method's derived uncertainties in the Methods menu."));
  } else {
    cleaning_->set_figure(make_cleaning_figure(uncertain));
    decision_->set_figure(make_decision_figure(uncertain));
    mark_slice(cleaning_);
    mark_slice(decision_);
  }
  // The first method with an uncertainty is the most interesting one.
  int first = 0;
  for (size_t i = 0; i < methods.size(); ++i) {
    if (methods[i].eval->has_uncertainty) {
      first = int(i);
      break;
    }
  }
  if (method >= 0 && method < int(methods.size())) first = method;
  reliability_->set_session(session_.get());
  reliability_->set_slice(session_->slice.get(), &session_->slice_queries, slice_label());
  pair_->set_session(session_.get(), first);
  fill_second_box();
  method_ = -1;
  method_box_->setCurrentIndex(first);
  set_method(first);
}

void MainWindow::close_file() {
  detach_views();
  for (FigureView* v : {hs_, pr_, cleaning_, decision_, training_, attribute_view_, versus_view_})
    v->set_figure(nullptr);
  attribute_points_.clear();
  versus_points_.clear();
  second_name_.clear();
  agreement_ = -1;
  {
    const QSignalBlocker block(method_box_);
    method_box_->clear();
  }
  session_.reset();
  method_ = -1;
  selection_->set_slice({}, 0);
  {
    const QSignalBlocker block(slice_edit_);
    slice_edit_->clear();
  }
  fill_second_box();
  set_query_condition({});
  stack_->setCurrentIndex(0);
  browser_status_->clear();
  setWindowTitle(tr("STUN Studio"));
  rebuild_methods_menu();
}

void MainWindow::set_method(int method) {
  if (!session_ || method < 0 || method >= int(session_->methods.size())) return;
  if (method_box_->currentIndex() != method) {
    method_box_->setCurrentIndex(method);  // re-enters through the signal
    return;
  }
  const int64_t current = current_query();
  method_ = method;
  model_->set_method(session_.get(), method_);
  model_->set_bins(reliability_->bin_of_query(method_));
  database_->set_method(session_.get(), method_, pair_->k());
  pair_->set_method(method_);
  apply_second();
  rebuild_method_views();
  clear_filter();
  set_current_query(current >= 0 ? current : 0);
}

void MainWindow::set_metric(const MetricSpec& metric) {
  metric_ = metric;
  const QString name = QString::fromStdString(metric.short_name());
  if (metric_box_->currentText() != name) {
    metric_box_->setCurrentText(name);
    return;
  }
  QSettings().setValue("metric", name);
  reliability_->set_metric(metric_);
}

void MainWindow::rebuild_method_views() {
  const Session& shown = charts();
  const MethodData& m = shown.methods[size_t(method_)];
  const RunFile& run = session_->run;
  if (m.eval->has_uncertainty) {
    auto fig = make_query_figure(m, shown.run, shown.hs, 4);
    if (QChart* c = fig->chart("hs_per_bin")) {
      if (auto* s = series_named<QScatterSeries>(c, "HS per query"))
        connect(s, &QScatterSeries::clicked, this, &MainWindow::hs_clicked);
    }
    hs_->set_figure(std::move(fig));
    mark_slice(hs_);
  } else {
    hs_->set_message(tr("%1 has no variance (Ds = 0): pick a method with an uncertainty to see "
                        "histogram spread against it.")
                         .arg(m.name));
  }
  map_->set_method(&shown, method_);
  mark_slice(map_);
  rebuild_attribute_view();
  const TrainingCurves* curves = nullptr;
  for (const auto& t : run.training) {
    if (!curves || t.name == m.name.toStdString()) curves = &t;
  }
  if (curves)
    training_->set_figure(make_training_figure(*curves));
  else
    training_->set_message(
        tr("This run file has no training curves (/training): they are stored by the "
           "training commands and shown here."));
}

void MainWindow::step_query(int delta) {
  const int rows = proxy_->rowCount();
  if (rows == 0) return;  // an empty filter: no row to move to
  const QModelIndex i = browser_->currentIndex();
  const int row = std::clamp((i.isValid() ? i.row() : -1) + delta, 0, rows - 1);
  const QModelIndex next = proxy_->index(row, 0);
  browser_->selectionModel()->setCurrentIndex(
      next, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  browser_->scrollTo(next);
}

int64_t MainWindow::current_query() const { return selection_->current(); }

std::vector<int64_t> MainWindow::selected_queries() const { return selection_->selected(); }

void MainWindow::set_current_query(int64_t query) {
  if (!session_ || query < 0 || query >= session_->run.dataset.num_queries()) return;
  QModelIndex i = proxy_->mapFromSource(model_->index(int(query), 0));
  if (!i.isValid()) {
    clear_filter();
    i = proxy_->mapFromSource(model_->index(int(query), 0));
  }
  if (!i.isValid() && proxy_->agreement_active()) {
    // Hidden by the method-against-method filter: lift it to show the query.
    agreement_ = -1;
    proxy_->set_agreement({});
    const QSignalBlocker block(agreement_box_);
    agreement_box_->setCurrentIndex(0);
    update_browser_status();
    i = proxy_->mapFromSource(model_->index(int(query), 0));
  }
  browser_->selectionModel()->setCurrentIndex(
      i, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  browser_->scrollTo(i);
}

void MainWindow::select_queries(const std::vector<int64_t>& queries) {
  if (!session_) return;
  proxy_->set_query_filter(queries, session_->run.dataset.num_queries());
  const int rows = proxy_->rowCount();
  update_browser_status(tr("filtered"));
  if (rows == 0) return;
  const QItemSelection all(proxy_->index(0, 0), proxy_->index(rows - 1, proxy_->columnCount() - 1));
  browser_->selectionModel()->setCurrentIndex(proxy_->index(0, 0), QItemSelectionModel::NoUpdate);
  browser_->selectionModel()->select(all, QItemSelectionModel::ClearAndSelect);
  browser_->scrollToTop();
}

void MainWindow::show_only_selected() {
  const std::vector<int64_t> selected = selected_queries();
  const int64_t current = current_query();
  if (selected.empty()) return;
  proxy_->set_query_filter(selected, session_->run.dataset.num_queries());
  update_browser_status(tr("selected"));
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(current), 0));
  if (i.isValid()) browser_->scrollTo(i);
}

void MainWindow::clear_filter() {
  proxy_->clear_query_filter();
  update_browser_status();
}

void MainWindow::hs_clicked(const QPointF& p) {
  if (!session_ || method_ < 0) return;
  const Session& shown = charts();
  const MethodEvaluation& e = *shown.methods[size_t(method_)].eval;
  const Bins& b = e.calibration.bins;
  const int64_t bin = std::lround(p.x()) - 1;
  if (bin < 0 || bin >= b.num_bins()) return;
  int64_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int64_t q : b.members[size_t(bin)]) {
    const double h = shown.hs[size_t(q)];
    if (!std::isnan(h) && std::abs(h - p.y()) < best_d) best_d = std::abs(h - p.y()), best = q;
  }
  if (best >= 0) set_current_query(to_whole(best));
}

QStringList MainWindow::screenshot(const QString& dir) {
  QDir().mkpath(dir);
  QStringList files;
  auto save = [&](QWidget* w, const QString& name) {
    // Scripted capture only: wait for the image decodes and deliver them, so
    // the pair view is drawn with its images rather than placeholders.
    cache_->wait_for_loads();
    QCoreApplication::sendPostedEvents(cache_);
    const QString f = dir + "/" + name + ".png";
    if (w->grab().save(f)) files << f;
  };
  if (!session_) {
    save(this, "start");
    return files;
  }
  const int shown = tabs_->currentIndex();
  const QStringList names{
      "overview", "reliability", "histogram_spread", "precision_recall", "cleaning",
      "decision", "map",         "training",         "attributes",       "versus"};
  for (int i = 0; i < tabs_->count(); ++i) {
    tabs_->setCurrentIndex(i);
    save(this, names.value(i, QString("view%1").arg(i)));
  }
  tabs_->setCurrentIndex(shown);
  save(pair_, "pair_view");
  save(browser_->parentWidget(), "query_browser");
  // The database browser shares its dock area: show it for its shot.
  if (auto* dock = qobject_cast<QDockWidget*>(database_->parentWidget())) {
    dock->raise();
    QCoreApplication::processEvents();
    save(database_, "database_browser");
    if (auto* browser_dock = qobject_cast<QDockWidget*>(browser_->parentWidget()->parentWidget()))
      browser_dock->raise();
  } else {
    save(database_, "database_browser");
  }
  return files;
}

void MainWindow::closeEvent(QCloseEvent* event) {
  QSettings settings;
  settings.setValue("window/geometry", saveGeometry());
  settings.setValue("window/state", saveState());
  settings.setValue("bins", reliability_->num_bins());
  settings.setValue("binning", int(reliability_->binning()));
  settings.setValue("k", pair_->k());
  jobs_->cancel();
  jobs_->wait();
  event->accept();
}

void MainWindow::dragEnterEvent(QDragEnterEvent* event) {
  for (const QUrl& u : event->mimeData()->urls()) {
    if (u.isLocalFile()) {
      event->acceptProposedAction();
      return;
    }
  }
}

void MainWindow::dropEvent(QDropEvent* event) {
  for (const QUrl& u : event->mimeData()->urls()) {
    if (u.isLocalFile()) {
      open_file(u.toLocalFile());
      event->acceptProposedAction();
      return;
    }
  }
}

}  // namespace stun::ui
