#include "ui/gui/main_window.h"

#include <signal.h>

#include <QAction>
#include <QApplication>
#include <QChart>
#include <QCheckBox>
#include <QCloseEvent>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QDir>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QFontDatabase>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QLineSeries>
#include <QMenuBar>
#include <QMimeData>
#include <QPlainTextEdit>
#include <QProcess>
#include <QProgressBar>
#include <QPushButton>
#include <QScatterSeries>
#include <QSettings>
#include <QSpinBox>
#include <QStackedWidget>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableView>
#include <QToolBar>
#include <QVBoxLayout>
#include <QValueAxis>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/model/presets.h"
#include "core/util/error.h"
#include "ui/charts/curve_charts.h"
#include "ui/charts/gallery.h"
#include "ui/charts/map_chart.h"
#include "ui/charts/style.h"
#include "ui/gui/embed_job.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/image_cache.h"
#include "ui/gui/message.h"
#include "ui/gui/overview_view.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_model.h"
#include "ui/gui/reliability_view.h"
#include "ui/gui/session.h"
#include "ui/job_runner.h"
#include "ui/report/report_writer.h"

namespace stun::ui {
namespace {

constexpr int kMaxRecent = 8;
constexpr int kMaxSelectedOnMap = 2000;
const char* const kLoadJob = "load";
const char* const kEmbedJob = "embed";
const char* const kTrainJob = "training";

// South-west corner the map chart measures positions from (map_chart.cpp).
QPointF map_origin(const PlaceDataset& d) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  for (const MatrixD* m : {&d.utm_db, &d.utm_q}) {
    for (int64_t i = 0; i < m->rows; ++i) {
      x0 = std::min(x0, (*m)(i, 0));
      y0 = std::min(y0, (*m)(i, 1));
    }
  }
  if (!std::isfinite(x0)) return {0, 0};
  return {std::floor(x0), std::floor(y0)};
}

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
      stack_(new QStackedWidget),
      tabs_(new QTabWidget),
      overview_(new OverviewView),
      reliability_(new ReliabilityView),
      hs_(new FigureView),
      pr_(new FigureView),
      cleaning_(new FigureView),
      map_(new FigureView),
      training_(new FigureView),
      browser_(new QTableView),
      model_(new QueryTableModel(this)),
      proxy_(new QueryFilterProxy(this)),
      browser_status_(new QLabel),
      pair_(new PairView(cache_)),
      method_box_(new QComboBox),
      metric_box_(new QComboBox),
      recent_menu_(nullptr),
      progress_(new QProgressBar),
      cancel_(new QPushButton(tr("Cancel"))),
      job_label_(new QLabel) {
  setWindowTitle(tr("STUN Studio"));
  setAcceptDrops(true);
  setObjectName("main_window");

  tabs_->setDocumentMode(true);
  tabs_->addTab(overview_, tr("Overview"));
  tabs_->addTab(reliability_, tr("Reliability diagram"));
  tabs_->addTab(hs_, tr("Histogram spread"));
  tabs_->addTab(pr_, tr("Precision-recall"));
  tabs_->addTab(cleaning_, tr("Query cleaning"));
  tabs_->addTab(map_, tr("Map"));
  tabs_->addTab(training_, tr("Training"));
  stack_->addWidget(make_start_page());
  stack_->addWidget(tabs_);
  setCentralWidget(stack_);

  // Query browser dock.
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
  auto* browser_box = new QWidget;
  auto* clear = new QPushButton(tr("Show all"));
  clear->setToolTip(tr("Clear the filter (a reliability bin or a selection)"));
  connect(clear, &QPushButton::clicked, this, &MainWindow::clear_filter);
  auto* only = new QPushButton(tr("Only selected"));
  only->setToolTip(tr("Filter the browser to the selected queries"));
  connect(only, &QPushButton::clicked, this, &MainWindow::show_only_selected);
  auto* browser_top = new QHBoxLayout;
  browser_top->addWidget(browser_status_, 1);
  browser_top->addWidget(only);
  browser_top->addWidget(clear);
  auto* browser_layout = new QVBoxLayout(browser_box);
  browser_layout->setContentsMargins(4, 4, 4, 4);
  browser_layout->addLayout(browser_top);
  browser_layout->addWidget(browser_);
  auto* browser_dock = new QDockWidget(tr("Query browser"));
  browser_dock->setObjectName("browser_dock");
  browser_dock->setWidget(browser_box);
  addDockWidget(Qt::RightDockWidgetArea, browser_dock);

  auto* pair_dock = new QDockWidget(tr("Query and top-k matches"));
  pair_dock->setObjectName("pair_dock");
  pair_dock->setWidget(pair_);
  addDockWidget(Qt::BottomDockWidgetArea, pair_dock);
  hs_->set_keep_aspect(true);
  map_->set_keep_aspect(true);

  connect(browser_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          &MainWindow::current_row_changed);
  connect(browser_->selectionModel(), &QItemSelectionModel::selectionChanged, this,
          &MainWindow::update_map_selection);
  connect(proxy_, &QAbstractItemModel::layoutChanged, this, [this] {
    if (browser_->currentIndex().isValid()) browser_->scrollTo(browser_->currentIndex());
  });
  connect(pair_, &PairView::step, this, &MainWindow::step_query);

  // Toolbar: method and metric for every view.
  auto* bar = addToolBar(tr("Method and metric"));
  bar->setObjectName("picker_bar");
  bar->setMovable(false);
  bar->addWidget(new QLabel(tr(" method ")));
  method_box_->setMinimumContentsLength(14);
  method_box_->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  bar->addWidget(method_box_);
  bar->addSeparator();
  bar->addWidget(new QLabel(tr(" metric ")));
  for (const MetricSpec& m : standard_metrics({1, 5, 10}))
    metric_box_->addItem(QString::fromStdString(m.short_name()));
  bar->addWidget(metric_box_);
  connect(method_box_, &QComboBox::currentIndexChanged, this, &MainWindow::set_method);
  connect(metric_box_, &QComboBox::currentTextChanged, this,
          [this](const QString& t) { set_metric(MetricSpec::parse(t.toStdString())); });

  connect(reliability_, &ReliabilityView::bin_selected, this,
          [this](int method, int, const std::vector<int64_t>& queries) {
            if (method != method_) method_box_->setCurrentIndex(method);
            select_queries(queries);
          });
  connect(reliability_, &ReliabilityView::bins_changed, this,
          [this] { model_->set_bins(reliability_->bin_of_query(method_)); });

  // Status bar: the running job.
  progress_->setMaximumWidth(260);
  progress_->setTextVisible(true);
  statusBar()->addPermanentWidget(job_label_);
  statusBar()->addPermanentWidget(progress_);
  statusBar()->addPermanentWidget(cancel_);
  job_label_->hide();
  progress_->hide();
  cancel_->hide();
  connect(cancel_, &QPushButton::clicked, jobs_, &JobRunner::cancel);
  connect(jobs_, &JobRunner::progress, this, &MainWindow::job_progress);
  connect(jobs_, &JobRunner::finished, this, &MainWindow::job_ended);
  connect(jobs_, &JobRunner::cancelled, this, [this](const QString& name) {
    job_ended();
    statusBar()->showMessage(tr("%1 cancelled").arg(name), 5000);
    if (name == kLoadJob) emit load_failed(tr("cancelled"));
  });
  connect(jobs_, &JobRunner::failed, this, [this](const QString& name, const QString& message) {
    job_ended();
    if (name == kLoadJob) {
      show_message(this, MessageKind::Error, tr("Cannot open run file"),
                   tr("%1\n\n%2\n\nThe window stays as it was.").arg(loading_path_, message));
      emit load_failed(message);
    } else {
      show_message(this, MessageKind::Error,
                   name == kTrainJob ? tr("Training failed") : tr("Embedding failed"), message);
    }
  });

  make_menus();

  // Settings: layout, metric, bins, k.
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
  update_recent_menu();
  close_file();
}

MainWindow::~MainWindow() {
  jobs_->cancel();
  jobs_->wait();
  if (demo_) {
    demo_->kill();
    demo_->waitForFinished(2000);
  }
}

QWidget* MainWindow::make_start_page() {
  auto* page = new QWidget;
  page->setObjectName("start_page");
  auto* layout = new QVBoxLayout(page);
  layout->setContentsMargins(60, 50, 60, 50);
  layout->setSpacing(14);
  auto* title =
      new QLabel(tr("<h1 style='margin:0'>STUN Studio</h1>"
                    "<p style='color:#555'>Uncertainty-aware visual place recognition: "
                    "open a run file and see which matches to trust.</p>"));
  title->setTextFormat(Qt::RichText);
  layout->addWidget(title);
  auto add_button = [&](const QString& text, const QString& detail, auto slot) {
    auto* b = new QPushButton(text);
    b->setMinimumHeight(40);
    b->setMaximumWidth(360);
    b->setStyleSheet("text-align: left; padding-left: 14px; font-size: 11pt");
    connect(b, &QPushButton::clicked, this, slot);
    auto* row = new QHBoxLayout;
    row->addWidget(b);
    auto* d = new QLabel(detail);
    d->setStyleSheet("color: #555");
    d->setWordWrap(true);
    row->addWidget(d, 1);
    layout->addLayout(row);
  };
  add_button(tr("Open run file..."),
             tr("A run file (.h5) from 'stun embed', 'stun eval --out' or 'stun demo'. "
                "You can also drop one on this window."),
             &MainWindow::choose_file);
  add_button(tr("Embed dataset + checkpoints..."),
             tr("Embed a dataset split (its structure .mat) with one or more trained models "
                "into a new run file, in the background."),
             &MainWindow::choose_embedding);
  add_button(tr("Train a teacher..."),
             tr("Train on a dataset folder (e.g. from 'stun synth') with live curves in the "
                "Training view; Cancel stops cleanly after writing last.pt."),
             &MainWindow::choose_training);
  add_button(tr("Run the demo"),
             tr("Runs 'stun demo --no-gui' (synthetic city, teacher, STUN student, run file, "
                "report) and opens its run file."),
             &MainWindow::run_demo);
  auto* recent = new QLabel;
  recent->setObjectName("start_recent");
  recent->setTextFormat(Qt::RichText);
  recent->setOpenExternalLinks(false);
  connect(recent, &QLabel::linkActivated, this, [this](const QString& p) { open_file(p); });
  layout->addSpacing(10);
  layout->addWidget(recent);
  layout->addStretch(1);
  return page;
}

void MainWindow::make_menus() {
  QMenu* file = menuBar()->addMenu(tr("&File"));
  file->addAction(tr("&Open run file..."), QKeySequence::Open, this, &MainWindow::choose_file);
  recent_menu_ = file->addMenu(tr("Open &recent"));
  file->addAction(tr("&Embed dataset + checkpoints..."), this, &MainWindow::choose_embedding);
  file->addAction(tr("&Train a teacher..."), this, &MainWindow::choose_training);
  file->addAction(tr("Run the &demo"), this, &MainWindow::run_demo);
  file->addSeparator();
  file->addAction(tr("Export &all figures..."), QKeySequence(tr("Ctrl+E")), this,
                  &MainWindow::choose_export_all);
  file->addAction(tr("&Close"), QKeySequence::Close, this, &MainWindow::close_file);
  file->addSeparator();
  file->addAction(tr("&Quit"), QKeySequence::Quit, this, &QWidget::close);
  QMenu* view = menuBar()->addMenu(tr("&View"));
  for (QDockWidget* d : findChildren<QDockWidget*>()) view->addAction(d->toggleViewAction());
  view->addAction(tr("Show &all queries"), this, &MainWindow::clear_filter);
  QMenu* help = menuBar()->addMenu(tr("&Help"));
  help->addAction(tr("&About STUN Studio"), this, [this] {
    show_message(this, MessageKind::Information, tr("About STUN Studio"),
                 tr("STUN Studio: training, evaluating and inspecting uncertainty-aware visual "
                    "place recognition (STUN, self-teaching uncertainty).\n\nRight-click a "
                    "chart to export it; File > Export all figures writes the whole report."));
  });
}

QStringList MainWindow::recent_files() const { return QSettings().value("recent").toStringList(); }

void MainWindow::add_recent(const QString& path) {
  QStringList r = recent_files();
  const QString abs = QFileInfo(path).absoluteFilePath();
  r.removeAll(abs);
  r.prepend(abs);
  while (r.size() > kMaxRecent) r.removeLast();
  QSettings().setValue("recent", r);
  update_recent_menu();
}

void MainWindow::update_recent_menu() {
  const QStringList r = recent_files();
  recent_menu_->clear();
  for (const QString& p : r) recent_menu_->addAction(p, this, [this, p] { open_file(p); });
  recent_menu_->setEnabled(!r.isEmpty());
  if (auto* label = findChild<QLabel*>("start_recent")) {
    QString html;
    if (!r.isEmpty()) {
      html = tr("<b>Recent run files</b><br>");
      for (const QString& p : r)
        html += "<a href=\"" + p.toHtmlEscaped() + "\">" + p.toHtmlEscaped() + "</a><br>";
    }
    label->setText(html);
  }
}

void MainWindow::choose_file() {
  const QString start =
      recent_files().isEmpty() ? QDir::homePath() : QFileInfo(recent_files().front()).path();
  const QString f = QFileDialog::getOpenFileName(this, tr("Open run file"), start,
                                                 tr("Run files (*.h5);;All files (*)"));
  if (!f.isEmpty()) open_file(f);
}

bool MainWindow::open_file(const QString& path) {
  if (jobs_->running()) {
    show_message(this, MessageKind::Information, tr("Busy"),
                 tr("Another job is running; cancel it or wait before opening %1.").arg(path));
    return false;
  }
  loading_path_ = path;
  auto result = std::make_shared<std::unique_ptr<Session>>();
  const std::filesystem::path p = path.toStdString();
  connect(
      jobs_, &JobRunner::finished, this,
      [this, result, path](const QString& name) {
        if (name != kLoadJob || !*result) return;
        add_recent(path);
        show_session(std::move(*result));
      },
      Qt::SingleShotConnection);
  job_label_->setText(tr("opening %1").arg(QFileInfo(path).fileName()));
  job_label_->show();
  progress_->setRange(0, 0);
  progress_->show();
  cancel_->show();
  jobs_->start(kLoadJob, [result, p](const JobContext& ctx) { *result = load_session(p, ctx); });
  return true;
}

void MainWindow::job_progress(const QString& stage, double done, double total) {
  job_label_->setText(stage);
  if (total > 0) {
    progress_->setRange(0, 1000);
    progress_->setValue(int(1000.0 * std::clamp(done / total, 0.0, 1.0)));
  } else {
    progress_->setRange(0, 0);
  }
}

void MainWindow::job_ended() {
  // The worker's last signal is here; its thread is ending, so the next job
  // (opening the run just embedded, another file) can start at once.
  jobs_->wait();
  job_label_->hide();
  progress_->hide();
  cancel_->hide();
}

void MainWindow::show_session(std::unique_ptr<Session> session) {
  // Views drop their pointers into the old session before it goes.
  model_->set_method(nullptr, -1);
  pair_->set_session(nullptr, -1);
  reliability_->set_session(nullptr);
  overview_->set_session(nullptr);
  session_ = std::move(session);
  method_ = -1;
  {
    const QSignalBlocker block(method_box_);
    method_box_->clear();
    for (const MethodData& m : session_->methods) method_box_->addItem(m.name);
  }
  setWindowTitle(tr("%1 - STUN Studio").arg(QString::fromStdString(session_->path.string())));
  overview_->set_session(session_.get());
  const auto& methods = session_->methods;
  pr_->set_figure(make_pr_figure(methods));
  if (with_uncertainty(methods).empty())
    cleaning_->set_message(tr("No method in this run has a variance: no query cleaning curve."));
  else
    cleaning_->set_figure(make_cleaning_figure(with_uncertainty(methods)));
  // The first method with an uncertainty is the most interesting one.
  int first = 0;
  for (size_t i = 0; i < methods.size(); ++i) {
    if (methods[i].eval->has_uncertainty) {
      first = int(i);
      break;
    }
  }
  reliability_->set_session(session_.get());
  pair_->set_session(session_.get(), first);
  stack_->setCurrentIndex(1);
  method_box_->setCurrentIndex(first);
  set_method(first);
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

void MainWindow::close_file() {
  model_->set_method(nullptr, -1);
  pair_->set_session(nullptr, -1);
  reliability_->set_session(nullptr);
  overview_->set_session(nullptr);
  for (FigureView* v : {hs_, pr_, cleaning_, map_, training_}) v->set_figure(nullptr);
  {
    const QSignalBlocker block(method_box_);
    method_box_->clear();
  }
  session_.reset();
  method_ = -1;
  stack_->setCurrentIndex(0);
  browser_status_->clear();
  setWindowTitle(tr("STUN Studio"));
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
  pair_->set_method(method_);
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
  const MethodData& m = session_->methods[size_t(method_)];
  const RunFile& run = session_->run;
  if (m.eval->has_uncertainty) {
    auto fig = make_query_figure(m, run, session_->hs, 4);
    if (QChart* c = fig->chart("hs_per_bin")) {
      if (auto* s = series_named<QScatterSeries>(c, "HS per query"))
        connect(s, &QScatterSeries::clicked, this, &MainWindow::hs_clicked);
    }
    hs_->set_figure(std::move(fig));
  } else {
    hs_->set_message(tr("%1 has no variance (Ds = 0): pick a method with an uncertainty to see "
                        "histogram spread against it.")
                         .arg(m.name));
  }
  auto map = make_map_figure(m, run);
  if (QChart* c = map->chart("map")) {
    for (QAbstractSeries* s : c->series()) {
      if (auto* sc = qobject_cast<QScatterSeries*>(s); sc && s->name() != "database")
        connect(sc, &QScatterSeries::clicked, this, &MainWindow::map_clicked);
    }
    // The selection and the current query's line to its top-1, on top.
    auto* selected = new QScatterSeries;
    selected->setName("selected");
    selected->setMarkerSize(7.0);
    selected->setColor(Qt::transparent);
    selected->setBorderColor(QColor(20, 20, 20));
    auto* line = new QLineSeries;
    line->setName("current query to top-1");
    QPen pen(QColor(20, 20, 20));
    pen.setWidthF(2.0);
    line->setPen(pen);
    line->setPointsVisible(true);
    QAbstractAxis* x = c->axes(Qt::Horizontal).value(0);
    QAbstractAxis* y = c->axes(Qt::Vertical).value(0);
    attach(c, selected, x, y);
    attach(c, line, x, y);
    hide_from_legend(c, selected);
  }
  map_->set_figure(std::move(map));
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
  browser_->selectionModel()->setCurrentIndex(
      i, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  browser_->scrollTo(i);
}

void MainWindow::select_queries(const std::vector<int64_t>& queries) {
  if (!session_) return;
  proxy_->set_query_filter(queries, session_->run.dataset.num_queries());
  const int rows = proxy_->rowCount();
  browser_status_->setText(
      tr("%1 of %2 queries (filtered)").arg(rows).arg(session_->run.dataset.num_queries()));
  if (rows == 0) return;
  const QItemSelection all(proxy_->index(0, 0),
                           proxy_->index(rows - 1, QueryTableModel::NumColumns - 1));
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
  browser_status_->setText(tr("%1 selected of %2 queries")
                               .arg(selected.size())
                               .arg(session_->run.dataset.num_queries()));
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(current), 0));
  if (i.isValid()) browser_->scrollTo(i);
}

void MainWindow::clear_filter() {
  proxy_->clear_query_filter();
  if (session_)
    browser_status_->setText(tr("all %1 queries").arg(session_->run.dataset.num_queries()));
}

void MainWindow::current_row_changed() {
  pair_->set_query(current_query());
  update_map_selection();
}

void MainWindow::step_query(int delta) {
  const QModelIndex i = browser_->currentIndex();
  const int row = std::clamp((i.isValid() ? i.row() : -1) + delta, 0, proxy_->rowCount() - 1);
  if (row < 0) return;
  const QModelIndex next = proxy_->index(row, 0);
  browser_->selectionModel()->setCurrentIndex(
      next, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  browser_->scrollTo(next);
}

void MainWindow::update_map_selection() {
  if (!session_ || !map_->figure()) return;
  QChart* c = map_->figure()->chart("map");
  if (!c) return;
  const PlaceDataset& d = session_->run.dataset;
  const QPointF o = map_origin(d);
  if (auto* s = series_named<QScatterSeries>(c, "selected")) {
    QList<QPointF> pts;
    for (int64_t q : selected_queries()) {
      if (pts.size() >= kMaxSelectedOnMap) break;
      pts.append(QPointF(d.utm_q(q, 0) - o.x(), d.utm_q(q, 1) - o.y()));
    }
    s->replace(pts);
  }
  if (auto* line = series_named<QLineSeries>(c, "current query to top-1")) {
    const int64_t q = current_query();
    QList<QPointF> pts;
    if (q >= 0 && method_ >= 0) {
      const int64_t db = session_->methods[size_t(method_)].record->retrieval.preds(q, 0);
      pts = {QPointF(d.utm_q(q, 0) - o.x(), d.utm_q(q, 1) - o.y()),
             QPointF(d.utm_db(db, 0) - o.x(), d.utm_db(db, 1) - o.y())};
    }
    line->replace(pts);
  }
}

void MainWindow::map_clicked(const QPointF& p) {
  if (!session_) return;
  const PlaceDataset& d = session_->run.dataset;
  const QPointF o = map_origin(d);
  int64_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int64_t q = 0; q < d.num_queries(); ++q) {
    const double dist = std::hypot(d.utm_q(q, 0) - o.x() - p.x(), d.utm_q(q, 1) - o.y() - p.y());
    if (dist < best_d) best_d = dist, best = q;
  }
  set_current_query(best);
}

void MainWindow::hs_clicked(const QPointF& p) {
  if (!session_ || method_ < 0) return;
  const MethodEvaluation& e = *session_->methods[size_t(method_)].eval;
  const Bins& b = e.calibration.bins;
  const int64_t bin = std::lround(p.x()) - 1;
  if (bin < 0 || bin >= b.num_bins()) return;
  int64_t best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int64_t q : b.members[size_t(bin)]) {
    const double h = session_->hs[size_t(q)];
    if (!std::isnan(h) && std::abs(h - p.y()) < best_d) best_d = std::abs(h - p.y()), best = q;
  }
  set_current_query(best);
}

void MainWindow::choose_export_all() {
  if (!session_) {
    show_message(this, MessageKind::Information, tr("Nothing to export"),
                 tr("Open a run file first."));
    return;
  }
  const QString dir = QFileDialog::getExistingDirectory(this, tr("Export all figures into"));
  if (!dir.isEmpty()) export_all(dir);
}

void MainWindow::export_all(const QString& dir) {
  if (!session_) return;
  ReportOptions opt;
  opt.out = dir.toStdString();
  opt.metric = metric_;
  opt.eval.eval.num_edges = reliability_->num_bins() + 1;
  opt.eval.eval.binning = reliability_->binning();
  opt.source = session_->path.string();
  QApplication::setOverrideCursor(Qt::WaitCursor);
  try {
    const ReportSummary s = write_report(session_->run, opt);
    QApplication::restoreOverrideCursor();
    statusBar()->showMessage(tr("wrote %1 figures and Table I into %2").arg(s.num_figures).arg(dir),
                             8000);
  } catch (const std::exception& e) {
    QApplication::restoreOverrideCursor();
    show_message(this, MessageKind::Error, tr("Export failed"), QString::fromUtf8(e.what()));
  }
}

void MainWindow::choose_embedding() {
  const QString structure =
      QFileDialog::getOpenFileName(this, tr("Dataset split: structure file"), QDir::homePath(),
                                   tr("Structure files (*.mat);;All files (*)"));
  if (structure.isEmpty()) return;
  const QStringList checkpoints = QFileDialog::getOpenFileNames(
      this, tr("Checkpoints to embed with"), QFileInfo(structure).path(),
      tr("Checkpoints (*.pt *.pth *.ckpt);;All files (*)"));
  if (checkpoints.isEmpty()) return;
  EmbedRequest request;
  request.structure = structure.toStdString();
  for (const QString& c : checkpoints) request.checkpoints.push_back(c.toStdString());
  if (!choose_embedding_options(request)) return;
  const QString out =
      QFileDialog::getSaveFileName(this, tr("Write the run file"),
                                   QFileInfo(structure).path() + "/run.h5", tr("Run files (*.h5)"));
  if (out.isEmpty()) return;
  request.out = out.toStdString();
  embed(request);
}

bool MainWindow::choose_embedding_options(EmbedRequest& request) {
  QDialog dialog(this);
  dialog.setWindowTitle(tr("Embedding"));
  auto* methods = new QLabel;
  methods->setObjectName("embed_methods");
  methods->setTextFormat(Qt::RichText);
  auto* passes = new QSpinBox;
  passes->setObjectName("embed_mc_passes");
  passes->setRange(1, 1000);
  passes->setValue(request.mc_passes);
  passes->setToolTip(
      tr("Stochastic forward passes of an MC Dropout model: mu is their mean, sigma^2 their "
         "per-dimension variance. The paper uses 40; the time grows linearly."));
  auto* mls = new QCheckBox(tr("also rank PFE models by the mutual likelihood score"));
  mls->setObjectName("embed_pfe_mls");
  mls->setChecked(request.pfe_by_mls);
  auto refresh = [&] {
    EmbedRequest r = request;
    r.pfe_by_mls = mls->isChecked();
    QString text = tr("<b>Methods of the run file</b><table>");
    bool any_mc = false;
    try {
      for (const PlannedMethod& m : plan_embedding(r)) {
        any_mc = any_mc || m.kind == "mc_dropout";
        text += QString("<tr><td>%1</td><td>&nbsp;%2</td><td>&nbsp;%3</td></tr>")
                    .arg(QString::fromStdString(m.name).toHtmlEscaped(),
                         QString::fromStdString(m.kind.empty() ? "?" : m.kind),
                         QString::fromStdString(m.checkpoint.string()).toHtmlEscaped());
      }
    } catch (const std::exception& e) {
      text += "<tr><td>" + QString::fromUtf8(e.what()).toHtmlEscaped() + "</td></tr>";
    }
    methods->setText(text + "</table>");
    passes->setEnabled(any_mc);
  };
  refresh();
  connect(mls, &QCheckBox::toggled, &dialog, refresh);
  auto* form = new QFormLayout;
  form->addRow(tr("MC Dropout passes"), passes);
  form->addRow(QString(), mls);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  connect(buttons, &QDialogButtonBox::accepted, &dialog, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dialog, &QDialog::reject);
  auto* layout = new QVBoxLayout(&dialog);
  layout->addWidget(methods);
  layout->addLayout(form);
  layout->addWidget(buttons);
  if (dialog.exec() != QDialog::Accepted) return false;
  request.mc_passes = passes->value();
  request.pfe_by_mls = mls->isChecked();
  return true;
}

bool MainWindow::embed(const EmbedRequest& request) {
  if (jobs_->running()) {
    show_message(this, MessageKind::Information, tr("Busy"), tr("Another job is running."));
    return false;
  }
  const QString out = QString::fromStdString(request.out.string());
  connect(
      jobs_, &JobRunner::finished, this,
      [this, out](const QString& name) {
        if (name == kEmbedJob) open_file(out);
      },
      Qt::SingleShotConnection);
  job_label_->setText(tr("embedding"));
  job_label_->show();
  progress_->setRange(0, 0);
  progress_->show();
  cancel_->show();
  return jobs_->start(kEmbedJob,
                      [request](const JobContext& ctx) { embed_to_run_file(request, ctx); });
}

void MainWindow::choose_training() {
  QDialog dialog(this);
  dialog.setWindowTitle(tr("Train a teacher"));
  auto* data = new QLineEdit;
  data->setPlaceholderText(tr("dataset folder (structure/, database/, queries/)"));
  auto* browse = new QPushButton(tr("Browse..."));
  connect(browse, &QPushButton::clicked, &dialog, [&] {
    const QString d = QFileDialog::getExistingDirectory(&dialog, tr("Dataset folder"));
    if (!d.isEmpty()) data->setText(d);
  });
  auto* data_row = new QHBoxLayout;
  data_row->addWidget(data, 1);
  data_row->addWidget(browse);
  auto* out = new QLineEdit(QDir::homePath() + "/stun-teacher");
  auto* preset = new QComboBox;
  for (const Preset& p : presets()) preset->addItem(QString::fromStdString(p.name));
  preset->setCurrentText("tiny");
  auto* loss = new QComboBox;
  loss->addItems({"triplet", "contrastive", "quadruplet"});
  auto* epochs = new QSpinBox;
  epochs->setRange(0, 1000);
  epochs->setSpecialValueText(tr("the preset's"));
  auto* form = new QFormLayout;
  form->addRow(tr("dataset"), data_row);
  form->addRow(tr("output folder"), out);
  form->addRow(tr("preset"), preset);
  form->addRow(tr("loss"), loss);
  form->addRow(tr("epochs"), epochs);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel);
  connect(buttons, &QDialogButtonBox::accepted, &dialog, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dialog, &QDialog::reject);
  auto* layout = new QVBoxLayout(&dialog);
  layout->addLayout(form);
  layout->addWidget(buttons);
  dialog.resize(560, dialog.sizeHint().height());
  if (dialog.exec() != QDialog::Accepted || data->text().isEmpty()) return;
  TrainRequest request;
  request.data = data->text().toStdString();
  request.out_dir = out->text().toStdString();
  request.preset = preset->currentText().toStdString();
  request.loss = loss->currentText().toStdString();
  request.epochs = epochs->value();
  train(request);
}

bool MainWindow::train(const TrainRequest& request) {
  if (jobs_->running()) {
    show_message(this, MessageKind::Information, tr("Busy"), tr("Another job is running."));
    return false;
  }
  const QString out = QString::fromStdString(request.out_dir.string());
  connect(
      jobs_, &JobRunner::finished, this,
      [this, out](const QString& name) {
        if (name != kTrainJob) return;
        statusBar()->showMessage(tr("training finished: checkpoints in %1").arg(out), 10000);
        emit training_finished(out);
      },
      Qt::SingleShotConnection);
  training_->set_message(tr("Training: the curves appear after the first epoch."));
  stack_->setCurrentIndex(1);
  tabs_->setCurrentWidget(training_);
  job_label_->setText(tr("training"));
  job_label_->show();
  progress_->setRange(0, 0);
  progress_->show();
  cancel_->show();
  return jobs_->start(kTrainJob, [this, request](const JobContext& ctx) {
    train_teacher_job(
        request,
        [this](const TrainingCurves& curves) {
          // Worker thread: hand a copy of the curves to the window.
          QMetaObject::invokeMethod(
              this, [this, curves] { show_live_curves(curves); }, Qt::QueuedConnection);
        },
        ctx);
  });
}

void MainWindow::show_live_curves(const TrainingCurves& curves) {
  training_->set_figure(make_training_figure(curves));
  emit training_epoch(int(curves.series.front().second.size()));
}

void MainWindow::run_demo() {
  if (demo_) return;
  const QString dir =
      QStandardPaths::writableLocation(QStandardPaths::AppLocalDataLocation) + "/stun-demo";
  QDir().mkpath(dir);
  const QByteArray env_binary = qgetenv("STUN_BINARY");
  const QString binary =
      env_binary.isEmpty() ? QCoreApplication::applicationFilePath() : QString(env_binary);
  auto* dialog = new QDialog(this);
  dialog->setAttribute(Qt::WA_DeleteOnClose);
  dialog->setWindowTitle(tr("stun demo"));
  auto* log = new QPlainTextEdit;
  log->setReadOnly(true);
  log->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Cancel);
  auto* layout = new QVBoxLayout(dialog);
  layout->addWidget(new QLabel(tr("Running: stun demo --no-gui --out %1 %2 (a few minutes on two "
                                  "cores; Cancel stops it resumably)")
                                   .arg(dir, demo_extra_arguments_.join(' '))));
  layout->addWidget(log, 1);
  layout->addWidget(buttons);
  dialog->resize(760, 480);
  demo_ = new QProcess(this);
  demo_->setProcessChannelMode(QProcess::MergedChannels);
  connect(demo_, &QProcess::readyRead, log, [this, log] {
    log->appendPlainText(QString::fromLocal8Bit(demo_->readAll()).trimmed());
  });
  connect(buttons, &QDialogButtonBox::rejected, dialog, [this, dialog] {
    // Ctrl-C, not a kill: the demo saves a resumable checkpoint and the next
    // run continues where this one stopped.
    if (demo_ && demo_->processId() > 0) ::kill(pid_t(demo_->processId()), SIGINT);
    dialog->close();
  });
  connect(demo_, &QProcess::finished, this, [this, dir, dialog, log](int code) {
    demo_->deleteLater();
    demo_ = nullptr;
    if (code == 0) {
      log->appendPlainText(tr("\nopening %1/run.h5").arg(dir));
      dialog->close();
      open_file(dir + "/run.h5");
    } else {
      log->appendPlainText(tr("\nstun demo failed (exit code %1)").arg(code));
    }
  });
  dialog->show();
  demo_->start(binary, QStringList{"demo", "--no-gui", "--out", dir} + demo_extra_arguments_);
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
  const QStringList names{"overview", "reliability", "histogram_spread", "precision_recall",
                          "cleaning", "map",         "training"};
  for (int i = 0; i < tabs_->count(); ++i) {
    tabs_->setCurrentIndex(i);
    save(this, names.value(i, QString("view%1").arg(i)));
  }
  tabs_->setCurrentIndex(shown);
  save(pair_, "pair_view");
  save(browser_->parentWidget(), "query_browser");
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
