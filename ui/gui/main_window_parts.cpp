// MainWindow's parts built once, in the constructor: the registered views
// in their tabs and docks beside the query browser's dock, the toolbar (method, second method,
// metric, slice, search), the menus, and the settings restored. The behaviour behind them lives in
// main_window.cpp and its siblings.

#include <QAction>
#include <QComboBox>
#include <QDesktopServices>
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
#include <QUrl>
#include <QVBoxLayout>

#include <algorithm>

#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/query_browser_view.h"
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

QDockWidget* MainWindow::make_views() {
  tabs_->setDocumentMode(true);
  const ViewContext context{state_, selection_, cache_};
  // The query browser first: its rows are the selection the others observe,
  // and the other right-hand docks tabify with its dock.
  auto* browser_dock = new QDockWidget(browser_->title());
  browser_dock->setObjectName("browser_dock");
  browser_->setObjectName(browser_->name());
  browser_dock->setWidget(browser_);
  addDockWidget(Qt::RightDockWidgetArea, browser_dock);
  views_.push_back(browser_);
  browser_->attach(context);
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
        if (!bottom) tabifyDockWidget(browser_dock, dock);
        break;
      }
    }
    v->attach(context);
  }
  browser_dock->raise();
  return browser_dock;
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
      statusBar()->showMessage(tr("wrote %1 rows to %2").arg(proxy()->rowCount()).arg(f), 8000);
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
  help->addAction(tr("&User guide"), QKeySequence::HelpContents, this, [this] {
    QStringList searched;
    const QString guide = user_guide(&searched);
    if (guide.isEmpty()) {
      show_message(this, MessageKind::Warning, tr("User guide"),
                   tr("The user guide is not installed. Looked for:\n%1").arg(searched.join("\n")));
    } else if (!QDesktopServices::openUrl(QUrl::fromLocalFile(guide))) {
      show_message(this, MessageKind::Warning, tr("User guide"),
                   tr("No program to open %1 with.").arg(guide));
    }
  });
  help->addAction(tr("&About STUN Studio"), this, [this] {
    show_message(this, MessageKind::Information, tr("About STUN Studio"), about_text());
  });
}

}  // namespace stun::ui
