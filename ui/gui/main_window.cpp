#include "ui/gui/main_window.h"

#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDir>
#include <QDockWidget>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QLabel>
#include <QLineEdit>
#include <QMimeData>
#include <QSettings>
#include <QStackedWidget>
#include <QStandardPaths>
#include <QStatusBar>
#include <QTabWidget>
#include <QTableView>

#include <algorithm>

#include "core/util/error.h"
#include "ui/charts/export.h"
#include "ui/charts/style.h"
#include "ui/gui/demo_dialog.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/image_cache.h"
#include "ui/gui/job_dialogs.h"
#include "ui/gui/job_status_bar.h"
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
#include "ui/report/report_writer.h"

namespace stun::ui {

MainWindow::MainWindow(QWidget* parent)
    : QMainWindow(parent),
      cache_(new ImageCache(256ll << 20, 480, this)),
      jobs_(new JobRunner(this)),
      status_(new JobStatusBar(jobs_)),
      stack_(new QStackedWidget),
      start_(new StartPage),
      tabs_(new QTabWidget),
      state_(new ViewState(this)),
      browser_(new QueryBrowserView),
      selection_(browser_->selection()),
      search_(new QLineEdit),
      second_box_(new QComboBox),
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
  stack_->addWidget(start_);
  stack_->addWidget(tabs_);
  setCentralWidget(stack_);
  QDockWidget* browser_dock = make_views();
  make_toolbar();
  statusBar()->addPermanentWidget(status_);

  connect(start_, &StartPage::open_requested, this, &MainWindow::choose_file);
  connect(start_, &StartPage::embed_requested, this, &MainWindow::choose_embedding);
  connect(start_, &StartPage::train_requested, this, &MainWindow::choose_training);
  connect(start_, &StartPage::demo_requested, this, &MainWindow::run_demo);
  connect(start_, &StartPage::recent_activated, this, &MainWindow::open_file);
  // The views' requests (the browser answers the selection's).
  connect(state_, &ViewState::method_requested, this, &MainWindow::set_method);
  connect(state_, &ViewState::export_matches_requested, this, &MainWindow::choose_export_matches);

  make_menus();
  restore_settings(browser_dock);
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
  setWindowTitle(tr("%1 - STUN Studio").arg(shown_text(session_->path.string())));
  second_name_.clear();
  selection_->set_slice({}, 0);
  {
    const QSignalBlocker block(slice_edit_);
    slice_edit_->clear();
  }
  attach_views(-1);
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
                     .arg(shown_text(session_->missing_images.front())));
  }
  emit session_loaded();
}

void MainWindow::detach_views() {
  // Views drop their pointers into the session before it changes or goes.
  second_ = -1;
  state_->detach();
}

void MainWindow::attach_views(int method) {
  {
    const QSignalBlocker block(method_box_);
    method_box_->clear();
    for (const MethodData& m : session_->methods) method_box_->addItem(m.label);
  }
  state_->attach(session_.get());
  const auto& methods = session_->methods;
  // The first method with an uncertainty is the most interesting one.
  int first = 0;
  for (size_t i = 0; i < methods.size(); ++i) {
    if (methods[i].eval->has_uncertainty) {
      first = int(i);
      break;
    }
  }
  if (method >= 0 && method < int(methods.size())) first = method;
  fill_second_box();
  method_ = -1;
  method_box_->setCurrentIndex(first);
  set_method(first);
}

void MainWindow::close_file() {
  detach_views();
  state_->attach(nullptr);
  second_name_.clear();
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
  stack_->setCurrentIndex(0);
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
  // The views follow: the reliability diagram's bins reach the browser.
  state_->set_method(method_, wanted_second());
  second_ = state_->second();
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
  state_->set_metric(metric_);
}

void MainWindow::step_query(int delta) { browser_->step(delta); }

int64_t MainWindow::current_query() const { return selection_->current(); }

std::vector<int64_t> MainWindow::selected_queries() const { return selection_->selected(); }

void MainWindow::set_current_query(int64_t query) { browser_->show_query(query); }

void MainWindow::select_queries(const std::vector<int64_t>& queries) {
  browser_->select_queries(queries);
}

void MainWindow::show_only_selected() { browser_->show_only_selected(); }

void MainWindow::clear_filter() { browser_->clear_filter(); }

bool MainWindow::set_query_condition(const QString& text) { return browser_->set_condition(text); }

bool MainWindow::set_agreement_filter(int agreement) {
  return browser_->set_agreement_filter(agreement);
}

void MainWindow::export_browser_rows(const std::filesystem::path& path) const {
  browser_->export_rows(path);
}

const MethodComparison& MainWindow::comparison() const { return state_->comparison(); }
QLineEdit* MainWindow::condition_edit() const { return browser_->condition_edit(); }
QComboBox* MainWindow::agreement_box() const { return browser_->agreement_box(); }
QTableView* MainWindow::browser() const { return browser_->table(); }
QueryFilterProxy* MainWindow::proxy() const { return browser_->proxy(); }
QueryTableModel* MainWindow::query_model() const { return browser_->model(); }

QStringList MainWindow::screenshot(const QString& dir) {
  QDir().mkpath(dir);
  QStringList files;
  auto save = [&](QWidget* w, const QString& name) {
    // Scripted capture only: wait for the image decodes and deliver them, so
    // the pair view is drawn with its images rather than placeholders.
    cache_->wait_for_loads();
    QCoreApplication::sendPostedEvents(cache_);
    const QString f = dir + "/" + name + ".png";
    save_png(w->grab().toImage(), f.toStdString());  // atomically; throws naming the file
    files << f;
  };
  if (!session_) {
    save(this, "start");
    return files;
  }
  // The whole window with each tab in front, then each dock's view alone.
  const int shown = tabs_->currentIndex();
  for (View* v : views_) {
    const int index = tab_of(v);
    if (index < 0) continue;
    tabs_->setCurrentIndex(index);
    save(this, v->name());
  }
  tabs_->setCurrentIndex(shown);
  for (View* v : views_) {
    if (tab_of(v) >= 0) continue;
    cache_->wait_for_loads();
    QCoreApplication::sendPostedEvents(cache_);
    const QString f = dir + "/" + v->name() + ".png";
    save_png(v->screenshot(), f.toStdString());
    files << f;
  }
  return files;
}

int MainWindow::tab_of(View* v) const {
  for (int i = 0; i < tabs_->count(); ++i) {
    QWidget* page = tabs_->widget(i);
    if (page == v->widget() || page->isAncestorOf(v->widget())) return i;
  }
  return -1;
}

View* MainWindow::view(const QString& name) const {
  for (View* v : views_)
    if (v->name() == name) return v;
  return nullptr;
}

FigureView* MainWindow::figure_view(const QString& name) const {
  View* v = view(name);
  return v ? v->figure_view() : nullptr;
}

void MainWindow::show_view(const QString& name) {
  View* v = view(name);
  if (!v) return;
  const int tab = tab_of(v);
  if (tab >= 0) {
    tabs_->setCurrentIndex(tab);
  } else if (auto* dock = qobject_cast<QDockWidget*>(v->widget()->parentWidget())) {
    dock->show();
    dock->raise();
  }
}

void MainWindow::closeEvent(QCloseEvent* event) {
  QSettings settings;
  settings.setValue("window/geometry", saveGeometry());
  settings.setValue("window/state", saveState());
  for (const View* v : views_) v->save_settings(settings);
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
