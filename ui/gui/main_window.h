#pragma once
// The desktop application's window: a start page until a run file is open,
// then the views over it (ui/gui/views.def: overview, reliability diagram,
// histogram spread, precision-recall, query cleaning, top-1 decision, map,
// training, attributes, versus in tabs; the pair view and the database
// browser in docks) beside the query browser, one method picker and one
// metric picker for all of them, and one shared selection: a browser row,
// a map point, an HS point or a reliability bin selects the same queries
// everywhere and the pair view follows the current query.
//
// The views observe one ViewState (the session, its slice, the current and
// the compared method, the metric) and the QuerySelection; the window writes
// them and answers the views' requests. It knows no view by its type.
//
// The window is composed of named parts: StartPage, RecentFiles, the job
// dialogs (EmbedOptionsDialog, TrainDialog, DemoDialog), MapView and one
// JobStatusBar. Loading, embedding, training and the demo pipeline are core
// jobs run on the JobStatusBar's worker thread with progress and Cancel;
// errors go to show_message(). The Methods menu turns each method's derived
// (training-free) uncertainties on and off.

#include <QMainWindow>
#include <QPointer>
#include <QStringList>

#include <filesystem>
#include <memory>
#include <vector>

#include "core/eval/recognition.h"
#include "core/jobs/demo.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/embed_job.h"
#include "core/jobs/method_comparison.h"
#include "core/jobs/verify_job.h"
#include "ui/job_runner.h"

namespace stun {
struct TrainRequest;
}

QT_BEGIN_NAMESPACE
class QComboBox;
class QDockWidget;
class QLabel;
class QLineEdit;
class QMenu;
class QStackedWidget;
class QTabWidget;
class QTableView;
QT_END_NAMESPACE

namespace stun::ui {

class DemoDialog;
class FigureView;
class ImageCache;
class JobStatusBar;
class QueryBrowserView;
class QueryFilterProxy;
class QuerySelection;
class QueryTableModel;
class RecentFiles;
class StartPage;
class View;
class ViewState;
struct JobHandlers;
struct Session;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  // Starts loading `path` in the background; session_loaded() or
  // load_failed() follows. Returns false when a job is already running. A
  // STUN result pickle asks for its structure file first.
  bool open_file(const QString& path);
  // A released STUN result pickle with its split's structure file (what
  // open_file() does for a pickle after asking for the structure file).
  bool open_stun_pickle(const QString& pickle, const QString& structure);
  // Embeds a dataset split with checkpoints in the background, writes the
  // run file and opens it. Returns false when a job is already running.
  bool embed(const EmbedRequest& request);
  // The embedding options dialog (MC Dropout passes, PFE by MLS) listing the
  // methods the run file will have; fills `request`, false when cancelled.
  bool choose_embedding_options(EmbedRequest& request);
  // Trains `request.method` (teacher, student, mc_dropout, btl, pfe: the
  // core job of the CLI's train commands) in the background; the Training
  // view draws its curves after every epoch (training_epoch), Cancel in the
  // status bar stops it with last.pt intact (request.resume continues).
  // With `add_to_run` and a run open, the best checkpoint is then embedded
  // into the open run (add_to_open_run). False when a job is running.
  bool train(const TrainRequest& request, bool add_to_run = false);
  // Embeds the open run's images with `checkpoints` and adds them to its
  // file as new methods (core/jobs/embed_job's add_to_run_file), then opens
  // it again; result_added names them. False when no run is open or a job
  // is running.
  bool add_to_open_run(const std::vector<std::filesystem::path>& checkpoints);
  // Methods > Verify matches: geometric verification of a stored method of
  // the open run (core/jobs/verify_job.h) as a job; the run is reopened
  // with METHOD:inliers and METHOD:rerank when it ends. False when a job
  // is running or no run is open.
  bool verify_open_run(const VerifyRequest& request);
  void choose_verification();
  // Runs the demo pipeline (core/jobs/demo) in the background with its log
  // in a dialog, then opens its run file. False when a job is running.
  bool run_demo();
  // The demo's options (default: the `stun demo` defaults into the
  // application's data folder; tests run the tiny city).
  void set_demo_options(const DemoOptions& options) { demo_options_ = options; }
  const DemoOptions& demo_options() const { return demo_options_; }
  // The demo's log while it runs (nullptr once closed).
  DemoDialog* demo_dialog() const;
  // The derived uncertainties (kinds, SUE settings, default bases) of the
  // next run opened; `stun gui --derived ...` sets them.
  void set_derived_options(const DerivedOptions& options) { derived_options_ = options; }
  // Turns the derived methods (L2, PA, SUE) of one base method on or off
  // in the open run (the Methods menu's toggle per base method); every view
  // follows, the current query and method stay. False for an unknown base.
  bool set_derived_enabled(const QString& base, bool on);
  // The base methods whose derived methods are on.
  QStringList derived_bases() const;
  // Shows a session built elsewhere (benchmarks, embedding).
  void show_session(std::unique_ptr<Session> session);
  const Session* session() const { return session_.get(); }
  void close_file();

  // The current query (-1: none) and the shared selection.
  void set_current_query(int64_t query);
  int64_t current_query() const;
  std::vector<int64_t> selected_queries() const;
  // Filters the browser to `queries` and selects them; the first becomes current.
  void select_queries(const std::vector<int64_t>& queries);
  void clear_filter();
  // Filters the browser to the selected queries.
  void show_only_selected();
  // Restricts the browser to the queries whose attributes satisfy `text`
  // (core/jobs/query_condition.h, e.g. "night = 1 and view_direction =
  // Sideways"); empty lifts it. On a parse error the condition is left as it
  // was, the error is shown under the browser and false returned.
  bool set_query_condition(const QString& text);
  QLineEdit* condition_edit() const;
  // The slice control (the toolbar's slice box): restricts every chart
  // (reliability, histogram spread, precision-recall, cleaning, decision,
  // map, attributes, versus) to the queries satisfying `text`, a condition
  // as the browser's; each chart's title states the slice and its count.
  // The browser, the pair view, the overview and the database browser keep
  // the whole set. Empty lifts it. On an error (no parse, no query, nothing
  // evaluable) the slice stays as it was, the message goes to the status
  // bar, and false is returned.
  bool set_slice(const QString& text);
  QLineEdit* slice_edit() const { return slice_edit_; }
  // Why the last set_slice() failed (empty after one that worked).
  const QString& slice_error() const { return slice_error_; }
  // "haze > 0.3: 412 of 1500 queries", empty without a slice.
  QString slice_label() const;
  // Jumps to a query by its index or by (part of) its image name, searching
  // from the one after the current query; a name no query has is looked up
  // among the database images, and "db N" or "db NAME" searches only them
  // (the database browser shows the image found). False (and a status
  // message) when none matches.
  bool search(const QString& text);
  // Makes current the next wrong (top-1 incorrect) evaluated query after the
  // current one in order of uncertainty: most uncertain first, or most
  // certain first. False when the method has no uncertainty or none is wrong.
  bool next_wrong(bool most_uncertain);
  // The browser's rows as CSV (atomically), in their current order and
  // filter, every column as shown. Throws StunError on a failed write.
  void export_browser_rows(const std::filesystem::path& path) const;
  QLineEdit* search_edit() const { return search_; }
  // Moves the current query `delta` rows in the browser's order (the pair
  // view's arrows); nothing when the browser shows no rows.
  void step_query(int delta);

  void set_method(int method);
  int method() const { return method_; }
  // Method against method: the method compared with the current one (index
  // into the session's methods, -1 none; the toolbar's "against" box). The
  // browser gains its correctness, uncertainty and top-1 columns, the views
  // follow ViewState::second (the pair view's top-k row, the Versus tab).
  // It is kept by name across a change of the derived methods.
  void set_second_method(int method);
  int second_method() const { return second_; }
  // The browser's filter on the two methods' top-1 outcomes: -1 all queries,
  // else an Agreement (A right and B wrong, ...). False without a second method.
  bool set_agreement_filter(int agreement);
  const MethodComparison& comparison() const;
  QComboBox* second_box() const { return second_box_; }
  QComboBox* agreement_box() const;
  void set_metric(const MetricSpec& metric);

  // Writes every figure, Table I and the metrics into `dir` (as stun report).
  void export_all(const QString& dir);
  // One PNG per selected query (the current one when none is selected) of
  // the current method into `dir`, the query beside its top-k matches with
  // the pair view's k, as `stun export pairs` writes them. Returns the files.
  QStringList export_selected_matches(const QString& dir);
  // Renders every view to DIR/<view>.png (whole window, one per tab, plus
  // the docks' views and the query browser on their own), each atomically.
  // Returns the files written; throws StunError naming one that cannot be.
  QStringList screenshot(const QString& dir);

  // The registered views (ui/gui/views.def), in their order; the view
  // called `name` (View::name(), e.g. "histogram_spread"), null for none;
  // as its own type (null when it is another); its figure's view.
  const std::vector<View*>& views() const { return views_; }
  View* view(const QString& name) const;
  template <class T>
  T* view_as(const QString& name) const {
    return dynamic_cast<T*>(view(name));
  }
  FigureView* figure_view(const QString& name) const;
  // Shows view `name`: its tab, or its dock raised.
  void show_view(const QString& name);
  // What the views observe.
  ViewState* view_state() const { return state_; }

  QTabWidget* tabs() const { return tabs_; }
  // The query browser (the window's own view, ui/gui/query_browser_view.h)
  // and its table, filter and model.
  QueryBrowserView* query_browser() const { return browser_; }
  QTableView* browser() const;
  QueryFilterProxy* proxy() const;
  QueryTableModel* query_model() const;
  // The one selection the views observe (the browser's rows as queries).
  QuerySelection* selection() const { return selection_; }
  QMenu* methods_menu() const { return methods_menu_; }
  ImageCache* image_cache() const { return cache_; }
  JobRunner* jobs() const { return jobs_; }
  JobStatusBar* job_status() const { return status_; }
  QStringList recent_files() const;

 Q_SIGNALS:
  void session_loaded();
  void load_failed(const QString& message);
  // A training epoch's curves are on screen (epochs so far).
  void training_epoch(int epochs);
  // The training job ended normally; checkpoints are in `out_dir`.
  void training_finished(const QString& out_dir);
  // add_to_open_run() wrote these methods into the open run's file.
  void result_added(const QStringList& names);

 protected:
  void closeEvent(QCloseEvent* event) override;
  void dragEnterEvent(QDragEnterEvent* event) override;
  void dropEvent(QDropEvent* event) override;

 private:
  // The query browser's dock, then the registered views in their tabs and
  // docks, all attached to the state.
  QDockWidget* make_views();
  // The tab holding view `v`, -1 for a docked view.
  int tab_of(View* v) const;
  void make_toolbar();
  void make_menus();
  void restore_settings(QDockWidget* browser_dock);
  // The one way the window starts a job: a "Busy" message and false when
  // one is running, else the job in the status bar with `handlers`.
  bool start_job(const QString& name, const QString& label, JobRunner::Job job,
                 JobHandlers handlers);
  void choose_file();
  void choose_embedding();
  // An MSLS folder, then as choose_embedding_of().
  void choose_msls_embedding();
  // Checkpoints, options and the output for embedding `dataset` (a
  // structure file or an MSLS folder), then embed().
  void choose_embedding_of(const QString& dataset);
  void choose_training();
  void show_live_curves(const TrainingCurves& curves);
  void choose_export_all();
  void choose_export_matches();
  // Views drop (detach) and take up (attach) the session's methods; attach
  // selects `method` (or the first with an uncertainty when it is -1).
  void detach_views();
  void attach_views(int method);
  void rebuild_methods_menu();

  std::unique_ptr<Session> session_;
  int method_ = -1;
  MetricSpec metric_;
  DemoOptions demo_options_;
  DerivedOptions derived_options_;
  QMenu* methods_menu_ = nullptr;

  ImageCache* cache_;
  JobRunner* jobs_;
  JobStatusBar* status_;
  QStackedWidget* stack_;
  StartPage* start_;
  QTabWidget* tabs_;
  ViewState* state_;
  std::vector<View*> views_;  // owned by their widgets, children of the window
  QueryBrowserView* browser_;
  QuerySelection* selection_;
  // The second method's box entries; the views (the browser's columns and
  // agreement filter among them) follow ViewState::second.
  void fill_second_box();
  // The method asked for as second (second_name_) in the session, -1 none.
  int wanted_second() const;
  QLineEdit* search_;
  int second_ = -1;
  QString second_name_;  // kept across a rebuild of the methods
  QLineEdit* slice_edit_ = nullptr;
  QString slice_error_;
  QComboBox* second_box_;
  QComboBox* method_box_;
  QComboBox* metric_box_;
  RecentFiles* recent_ = nullptr;
  QPointer<DemoDialog> demo_dialog_;
};

}  // namespace stun::ui
