#include "ui/gui/main_window.h"

#include <QAction>
#include <QApplication>
#include <QChart>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMenu>
#include <QMenuBar>
#include <QMimeData>
#include <QPushButton>
#include <QScatterSeries>
#include <QScrollArea>
#include <QSettings>
#include <QStackedWidget>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableView>
#include <QToolBar>
#include <QVBoxLayout>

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

void MainWindow::make_tabs() {
  tabs_->setDocumentMode(true);
  // A pooled MSLS run's per-city table and the attribute correlations can
  // make the overview taller than the window.
  auto* overview_scroll = new QScrollArea;
  overview_scroll->setObjectName("overview_scroll");
  overview_scroll->setWidget(overview_);
  overview_scroll->setWidgetResizable(true);
  overview_scroll->setFrameShape(QFrame::NoFrame);
  tabs_->addTab(overview_scroll, tr("Overview"));
  tabs_->addTab(reliability_, tr("Reliability diagram"));
  tabs_->addTab(hs_, tr("Histogram spread"));
  tabs_->addTab(pr_, tr("Precision-recall"));
  tabs_->addTab(cleaning_, tr("Query cleaning"));
  tabs_->addTab(decision_, tr("Top-1 decision"));
  tabs_->addTab(map_, tr("Map"));
  tabs_->addTab(training_, tr("Training"));
  tabs_->addTab(make_attribute_tab(), tr("Attributes"));
  tabs_->addTab(make_versus_tab(), tr("Versus"));
  hs_->set_keep_aspect(true);
}

QDockWidget* MainWindow::make_browser_dock() {
  proxy_->setSourceModel(model_);
  browser_->setModel(proxy_);
  browser_->setSortingEnabled(true);
  browser_->sortByColumn(QueryTableModel::Query, Qt::AscendingOrder);
  browser_->setSelectionBehavior(QAbstractItemView::SelectRows);
  browser_->setSelectionMode(QAbstractItemView::ExtendedSelection);
  browser_->verticalHeader()->setVisible(false);
  browser_->verticalHeader()->setDefaultSectionSize(22);
  browser_->horizontalHeader()->setStretchLastSection(true);
  browser_->setAlternatingRowColors(true);
  browser_->setWordWrap(false);
  browser_->setHorizontalScrollBarPolicy(Qt::ScrollBarAsNeeded);
  // Fixed widths from the header texts (sizing to contents would read all
  // rows); the uncertainty's six significant digits can be 11 characters.
  for (int c = 0; c < QueryTableModel::NumColumns; ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal).toString();
    int w = std::max(c == 0 ? 52 : 68, browser_->fontMetrics().horizontalAdvance(h) + 18);
    if (c == QueryTableModel::Uncertainty)
      w = std::max(w, browser_->fontMetrics().horizontalAdvance("0.000161557") + 14);
    browser_->setColumnWidth(c, w);
  }
  auto* box = new QWidget;
  auto* clear = new QPushButton(tr("Show all"));
  clear->setToolTip(tr("Clear the filter (a reliability bin or a selection)"));
  connect(clear, &QPushButton::clicked, this, &MainWindow::clear_filter);
  auto* only = new QPushButton(tr("Only selected"));
  only->setToolTip(tr("Filter the browser to the selected queries"));
  connect(only, &QPushButton::clicked, this, &MainWindow::show_only_selected);
  auto* top = new QHBoxLayout;
  top->addWidget(browser_status_, 1);
  top->addWidget(only);
  top->addWidget(clear);
  browser_status_->setObjectName("browser_status");
  condition_->setObjectName("browser_condition");
  condition_->setClearButtonEnabled(true);
  connect(condition_, &QLineEdit::returnPressed, this,
          [this] { set_query_condition(condition_->text()); });
  connect(condition_, &QLineEdit::textChanged, this, [this](const QString& t) {
    if (t.isEmpty() && !condition_text_.isEmpty()) set_query_condition({});
  });
  agreement_box_->setObjectName("agreement_box");
  agreement_box_->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  agreement_box_->setMinimumContentsLength(16);
  agreement_box_->setToolTip(
      tr("With a second method (the toolbar's 'against' box): only the queries where the two "
         "methods' top-1 outcomes are as chosen"));
  connect(agreement_box_, &QComboBox::activated, this,
          [this](int index) { set_agreement_filter(agreement_box_->itemData(index).toInt()); });
  auto* filters = new QHBoxLayout;
  filters->addWidget(condition_, 1);
  filters->addWidget(agreement_box_);
  auto* layout = new QVBoxLayout(box);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addLayout(filters);
  layout->addWidget(browser_);
  auto* dock = new QDockWidget(tr("Query browser"));
  dock->setObjectName("browser_dock");
  dock->setWidget(box);
  addDockWidget(Qt::RightDockWidgetArea, dock);
  connect(browser_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          &MainWindow::current_row_changed);
  connect(browser_->selectionModel(), &QItemSelectionModel::selectionChanged, this,
          &MainWindow::update_map_selection);
  connect(proxy_, &QAbstractItemModel::layoutChanged, this, [this] {
    if (browser_->currentIndex().isValid()) browser_->scrollTo(browser_->currentIndex());
  });
  return dock;
}

QDockWidget* MainWindow::make_pair_dock() {
  auto* dock = new QDockWidget(tr("Query and top-k matches"));
  dock->setObjectName("pair_dock");
  dock->setWidget(pair_);
  addDockWidget(Qt::BottomDockWidgetArea, dock);
  connect(pair_, &PairView::step, this, &MainWindow::step_query);
  connect(pair_, &PairView::export_requested, this, &MainWindow::choose_export_matches);
  return dock;
}

void MainWindow::make_toolbar() {
  auto* bar = addToolBar(tr("Method and metric"));
  bar->setObjectName("picker_bar");
  bar->setMovable(false);
  bar->addWidget(new QLabel(tr(" method ")));
  method_box_->setMinimumContentsLength(14);
  method_box_->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  bar->addWidget(method_box_);
  bar->addWidget(new QLabel(tr(" against ")));
  second_box_->setObjectName("second_box");
  second_box_->setMinimumContentsLength(10);
  second_box_->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  second_box_->setToolTip(
      tr("A second method to compare the current one with: its columns in "
         "the browser, its matches in the pair view, the Versus tab"));
  bar->addWidget(second_box_);
  connect(second_box_, &QComboBox::activated, this,
          [this](int index) { set_second_method(index - 1); });
  bar->addSeparator();
  bar->addWidget(new QLabel(tr(" metric ")));
  for (const MetricSpec& m : standard_metrics({1, 5, 10}))
    metric_box_->addItem(QString::fromStdString(m.short_name()));
  bar->addWidget(metric_box_);
  bar->addSeparator();
  bar->addWidget(new QLabel(tr(" slice ")));
  slice_edit_ = new QLineEdit;
  slice_edit_->setObjectName("slice_box");
  slice_edit_->setPlaceholderText(tr("every chart: a condition (Enter)"));
  slice_edit_->setToolTip(
      tr("Restricts every chart to the queries satisfying a condition on their attributes, "
         "e.g. haze > 0.3 or limited_view = close-wall (Enter applies, empty lifts it)"));
  slice_edit_->setClearButtonEnabled(true);
  slice_edit_->setMinimumWidth(170);
  bar->addWidget(slice_edit_);
  connect(slice_edit_, &QLineEdit::returnPressed, this, [this] { set_slice(slice_edit_->text()); });
  connect(slice_edit_, &QLineEdit::textChanged, this, [this](const QString& t) {
    if (t.isEmpty() && session_ && session_->slice) set_slice({});
  });
  bar->addSeparator();
  search_->setObjectName("search_box");
  search_->setPlaceholderText(tr("find: query index, db N, or an image name (Enter)"));
  search_->setClearButtonEnabled(true);
  search_->setMinimumWidth(200);
  bar->addWidget(search_);
  connect(search_, &QLineEdit::returnPressed, this, [this] { search(search_->text()); });
  connect(method_box_, &QComboBox::currentIndexChanged, this, &MainWindow::set_method);
  connect(metric_box_, &QComboBox::currentTextChanged, this,
          [this](const QString& t) { set_metric(MetricSpec::parse(t.toStdString())); });
}

void MainWindow::restore_settings(QDockWidget* browser_dock, QDockWidget* pair_dock) {
  QSettings settings;
  restoreGeometry(settings.value("window/geometry").toByteArray());
  restoreState(settings.value("window/state").toByteArray());
  if (!settings.contains("window/state")) {
    resize(1400, 900);
    resizeDocks({browser_dock}, {560}, Qt::Horizontal);
    resizeDocks({pair_dock}, {270}, Qt::Vertical);
  }
  const QString metric = settings.value("metric", "r@1").toString();
  if (metric_box_->findText(metric) >= 0) metric_box_->setCurrentText(metric);
  metric_ = MetricSpec::parse(metric_box_->currentText().toStdString());
  reliability_->set_metric(metric_);
  reliability_->set_num_bins(settings.value("bins", 10).toInt());
  reliability_->set_binning(BinningKind(settings.value("binning", 0).toInt()));
  pair_->set_k(settings.value("k", 5).toInt());
}

void MainWindow::make_menus() {
  QMenu* file = menuBar()->addMenu(tr("&File"));
  file->addAction(tr("&Open run file..."), QKeySequence::Open, this, &MainWindow::choose_file);
  recent_ = new RecentFiles(file->addMenu(tr("Open &recent")), this);
  connect(recent_, &RecentFiles::activated, this, &MainWindow::open_file);
  connect(recent_, &RecentFiles::changed, start_, &StartPage::set_recent);
  start_->set_recent(recent_->files());
  file->addAction(tr("&Embed dataset + checkpoints..."), this, &MainWindow::choose_embedding);
  file->addAction(tr("Embed an MS&LS folder + checkpoints..."), this,
                  &MainWindow::choose_msls_embedding);
  file->addAction(tr("&Train a teacher..."), this, &MainWindow::choose_training);
  file->addAction(tr("Run the &demo"), this, &MainWindow::run_demo);
  file->addSeparator();
  file->addAction(tr("Export &all figures..."), QKeySequence(tr("Ctrl+E")), this,
                  &MainWindow::choose_export_all);
  file->addAction(tr("Export the selected queries' &matches..."), this,
                  &MainWindow::choose_export_matches);
  file->addAction(tr("Export the browser's &rows as CSV..."), this, [this] {
    if (!session_) return;
    const QString f = QFileDialog::getSaveFileName(this, tr("Export the browser's rows"),
                                                   "queries.csv", tr("CSV (*.csv)"));
    if (f.isEmpty()) return;
    try {
      export_browser_rows(f.toStdString());
      statusBar()->showMessage(tr("wrote %1 rows to %2").arg(proxy_->rowCount()).arg(f), 8000);
    } catch (const std::exception& e) {
      show_message(this, MessageKind::Error, tr("Export failed"), QString::fromUtf8(e.what()));
    }
  });
  file->addAction(tr("&Close"), QKeySequence::Close, this, &MainWindow::close_file);
  file->addSeparator();
  file->addAction(tr("&Quit"), QKeySequence::Quit, this, &QWidget::close);
  methods_menu_ = menuBar()->addMenu(tr("&Methods"));
  rebuild_methods_menu();
  QMenu* view = menuBar()->addMenu(tr("&View"));
  for (QDockWidget* d : findChildren<QDockWidget*>()) view->addAction(d->toggleViewAction());
  view->addAction(tr("Show &all queries"), this, &MainWindow::clear_filter);
  view->addAction(tr("Reset the &map view"), map_, &MapView::reset_view);
  QMenu* go = menuBar()->addMenu(tr("&Go"));
  go->addAction(tr("Next wrong, most &uncertain query"), QKeySequence(tr("Ctrl+U")), this,
                [this] { next_wrong(true); });
  go->addAction(tr("Next wrong, most &certain query"), QKeySequence(tr("Ctrl+Shift+U")), this,
                [this] { next_wrong(false); });
  go->addAction(tr("&Find a query..."), QKeySequence::Find, this, [this] {
    search_->setFocus();
    search_->selectAll();
  });
  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->addAction(tr("&About STUN Studio"), this, [this] {
    show_message(this, MessageKind::Information, tr("About STUN Studio"), about_text());
  });
}

QStringList MainWindow::recent_files() const { return recent_->files(); }

void MainWindow::show_session(std::unique_ptr<Session> session) {
  detach_views();
  session_ = std::move(session);
  method_ = -1;
  setWindowTitle(tr("%1 - STUN Studio").arg(QString::fromStdString(session_->path.string())));
  second_name_.clear();
  agreement_ = -1;
  chart_index_.clear();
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
  chart_index_.clear();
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
  update_map_selection();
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

void MainWindow::update_map_selection() {
  if (!session_) return;
  const int64_t current = method_ >= 0 ? current_query() : -1;
  const std::vector<int64_t> at = to_charts({current});
  map_->set_selection(to_charts(selected_queries()), at.empty() ? -1 : at.front());
}

int64_t MainWindow::current_query() const {
  const QModelIndex i = browser_->currentIndex();
  if (!i.isValid()) return -1;
  return proxy_->mapToSource(i).row();
}

std::vector<int64_t> MainWindow::selected_queries() const {
  std::vector<int64_t> out;
  for (const QModelIndex& i : browser_->selectionModel()->selectedRows())
    out.push_back(proxy_->mapToSource(i).row());
  std::sort(out.begin(), out.end());
  return out;
}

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
  current_row_changed();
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

void MainWindow::current_row_changed() {
  pair_->set_query(current_query());
  update_map_selection();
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
