#pragma once
// The desktop application's window: a start page until a run file is open,
// then the views over it (overview, reliability diagram, histogram spread,
// precision-recall, query cleaning, map, training) in tabs, the query
// browser and the pair view in docks, one method picker and one metric
// picker for all of them, and one shared selection: a browser row, a map
// point, an HS point or a reliability bin selects the same queries
// everywhere and the pair view follows the current query.
//
// Loading, evaluating and embedding run on a JobRunner worker thread with
// progress and cancel in the status bar; errors go to show_message().

#include <QMainWindow>
#include <QStringList>

#include <filesystem>
#include <memory>
#include <vector>

#include "core/eval/recognition.h"
#include "ui/gui/embed_job.h"
#include "ui/gui/train_job.h"

QT_BEGIN_NAMESPACE
class QComboBox;
class QLabel;
class QMenu;
class QProgressBar;
class QPushButton;
class QStackedWidget;
class QTabWidget;
class QTableView;
class QProcess;
QT_END_NAMESPACE

namespace stun::ui {

class FigureView;
class ImageCache;
class JobRunner;
class OverviewView;
class PairView;
class QueryFilterProxy;
class QueryTableModel;
class ReliabilityView;
struct Session;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  // Starts loading `path` in the background; session_loaded() or
  // load_failed() follows. Returns false when a job is already running.
  bool open_file(const QString& path);
  // Embeds a dataset split with checkpoints in the background, writes the
  // run file and opens it. Returns false when a job is already running.
  bool embed(const EmbedRequest& request);
  // The embedding options dialog (MC Dropout passes, PFE by MLS) listing the
  // methods the run file will have; fills `request`, false when cancelled.
  bool choose_embedding_options(EmbedRequest& request);
  // Trains a teacher in the background; the Training view draws its curves
  // after every epoch (training_epoch), Cancel in the status bar stops it.
  bool train(const TrainRequest& request);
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

  void set_method(int method);
  int method() const { return method_; }
  void set_metric(const MetricSpec& metric);

  // Writes every figure, Table I and the metrics into `dir` (as stun report).
  void export_all(const QString& dir);
  // Renders every view to DIR/<view>.png (whole window, one per tab, plus
  // the pair view and browser on their own). Returns the files written.
  QStringList screenshot(const QString& dir);

  // The views, for tests and the screenshot mode.
  QTabWidget* tabs() const { return tabs_; }
  PairView* pair_view() const { return pair_; }
  QTableView* browser() const { return browser_; }
  QueryFilterProxy* proxy() const { return proxy_; }
  QueryTableModel* query_model() const { return model_; }
  ReliabilityView* reliability_view() const { return reliability_; }
  OverviewView* overview() const { return overview_; }
  FigureView* map_view() const { return map_; }
  FigureView* hs_view() const { return hs_; }
  FigureView* pr_view() const { return pr_; }
  FigureView* cleaning_view() const { return cleaning_; }
  FigureView* training_view() const { return training_; }
  ImageCache* image_cache() const { return cache_; }
  JobRunner* jobs() const { return jobs_; }
  QStringList recent_files() const;

 Q_SIGNALS:
  void session_loaded();
  void load_failed(const QString& message);
  // A training epoch's curves are on screen (epochs so far).
  void training_epoch(int epochs);
  // The training job ended normally; checkpoints are in `out_dir`.
  void training_finished(const QString& out_dir);

 protected:
  void closeEvent(QCloseEvent* event) override;
  void dragEnterEvent(QDragEnterEvent* event) override;
  void dropEvent(QDropEvent* event) override;

 public:
  // Extra `stun demo` arguments for the start page's demo button (tests run
  // the tiny city with the tiny preset).
  void set_demo_arguments(const QStringList& extra) { demo_extra_arguments_ = extra; }

 private:
  QWidget* make_start_page();
  void make_menus();
  void choose_file();
  void choose_embedding();
  void choose_training();
  void show_live_curves(const TrainingCurves& curves);
  void run_demo();
  void choose_export_all();
  void job_progress(const QString& stage, double done, double total);
  void job_ended();
  void add_recent(const QString& path);
  void update_recent_menu();
  void rebuild_method_views();
  void update_map_selection();
  void current_row_changed();
  void step_query(int delta);
  void map_clicked(const QPointF& p);
  void hs_clicked(const QPointF& p);

  std::unique_ptr<Session> session_;
  int method_ = -1;
  MetricSpec metric_;
  QString loading_path_;

  ImageCache* cache_;
  JobRunner* jobs_;
  QStackedWidget* stack_;
  QTabWidget* tabs_;
  OverviewView* overview_;
  ReliabilityView* reliability_;
  FigureView *hs_, *pr_, *cleaning_, *map_, *training_;
  QTableView* browser_;
  QueryTableModel* model_;
  QueryFilterProxy* proxy_;
  QLabel* browser_status_;
  PairView* pair_;
  QComboBox* method_box_;
  QComboBox* metric_box_;
  QMenu* recent_menu_;
  QProgressBar* progress_;
  QPushButton* cancel_;
  QLabel* job_label_;
  QProcess* demo_ = nullptr;
  QStringList demo_extra_arguments_;
};

}  // namespace stun::ui
