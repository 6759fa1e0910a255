// MainWindow's parts built once, in the constructor: the registered views
// in their tabs and docks, the query browser's dock, the toolbar (method, second method, metric,
// slice, search), the menus, and the settings restored. The behaviour
// behind them lives in main_window.cpp and its siblings.

#include <QAction>
#include <QComboBox>
#include <QDockWidget>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMenu>
#include <QMenuBar>
#include <QPushButton>
#include <QScrollArea>
#include <QSettings>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableView>
#include <QToolBar>
#include <QVBoxLayout>

#include <algorithm>

#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/query_model.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/recent_files.h"
#include "ui/gui/resources.h"
#include "ui/gui/session.h"
#include "ui/gui/start_page.h"
#include "ui/gui/view.h"
#include "ui/gui/view_state.h"
#include "ui/gui/views.h"

namespace stun::ui {

void MainWindow::make_views(QDockWidget* browser_dock) {
  tabs_->setDocumentMode(true);
  const ViewContext context{state_, selection_, cache_};
  QDockWidget* right = browser_dock;
  for (View* v : make_registered_views()) {
    views_.push_back(v);
    QWidget* w = v->widget();
    if (w->objectName().isEmpty()) w->setObjectName(v->name());
    switch (v->place()) {
      case View::Place::Tab:
        tabs_->addTab(w, v->title());
        break;
      case View::Place::ScrollTab: {
        auto* scroll = new QScrollArea;
        scroll->setObjectName(v->name() + "_scroll");
        scroll->setWidget(w);
        scroll->setWidgetResizable(true);
        scroll->setFrameShape(QFrame::NoFrame);
        tabs_->addTab(scroll, v->title());
        break;
      }
      case View::Place::BottomDock:
      case View::Place::RightDock: {
        auto* dock = new QDockWidget(v->title());
        dock->setObjectName(v->name() + "_dock");
        dock->setWidget(w);
        const bool bottom = v->place() == View::Place::BottomDock;
        addDockWidget(bottom ? Qt::BottomDockWidgetArea : Qt::RightDockWidgetArea, dock);
        // Beside the query browser, one tab each.
        if (!bottom) tabifyDockWidget(right, dock);
        break;
      }
    }
    v->attach(context);
  }
  browser_dock->raise();
}

QDockWidget* MainWindow::make_browser_dock() {
  proxy_->setSourceModel(model_);
  browser_->setModel(proxy_);
  selection_ = new QuerySelection(browser_->selectionModel(), proxy_, this);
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
  connect(proxy_, &QAbstractItemModel::layoutChanged, this, [this] {
    if (browser_->currentIndex().isValid()) browser_->scrollTo(browser_->currentIndex());
  });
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

void MainWindow::restore_settings(QDockWidget* browser_dock) {
  QSettings settings;
  restoreGeometry(settings.value("window/geometry").toByteArray());
  restoreState(settings.value("window/state").toByteArray());
  if (!settings.contains("window/state")) {
    resize(1400, 900);
    resizeDocks({browser_dock}, {560}, Qt::Horizontal);
    QList<QDockWidget*> bottom;
    for (View* v : views_)
      if (v->place() == View::Place::BottomDock)
        if (auto* dock = qobject_cast<QDockWidget*>(v->widget()->parentWidget())) bottom << dock;
    if (!bottom.isEmpty()) resizeDocks(bottom, QList<int>(bottom.size(), 270), Qt::Vertical);
  }
  const QString metric = settings.value("metric", "r@1").toString();
  if (metric_box_->findText(metric) >= 0) metric_box_->setCurrentText(metric);
  metric_ = MetricSpec::parse(metric_box_->currentText().toStdString());
  state_->set_metric(metric_);
  for (View* v : views_) v->restore_settings(settings);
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
  file->addAction(tr("&Train a model..."), this, &MainWindow::choose_training);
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
  for (View* v : views_) v->add_menu_actions(*view);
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

}  // namespace stun::ui
