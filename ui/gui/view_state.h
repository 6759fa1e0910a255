#pragma once
// What every view of the window shows, in one observed object: the open
// session (and the session the charts draw: its slice, or itself), the
// current method, the method compared with it, the metric, the reliability
// diagram's bins of each query and the database image marked. MainWindow
// writes it; the views observe its signals and read it, so nothing is
// pushed into a view by hand and no two views can disagree.
//
// A change of the session's methods (another run, the derived methods
// turned on or off, a slice) is announced twice: detaching() before, when
// views drop their pointers into the session, and session_changed() after,
// when they read it again. The current method follows with
// method_changed(), and every method_changed() is followed by
// second_changed(), so a view of both methods listens to the latter.
//
// Views ask for changes they cannot make themselves (another method, a
// query to show) through the request signals, which MainWindow answers.

#include <QObject>
#include <QString>

#include <cstdint>
#include <vector>

#include "core/eval/binning.h"
#include "core/eval/recognition.h"
#include "core/io/run_file.h"
#include "core/jobs/method_comparison.h"

namespace stun::ui {

struct Session;

class ViewState : public QObject {
  Q_OBJECT
 public:
  explicit ViewState(QObject* parent = nullptr);

  // The open session, null when none.
  const Session* session() const { return session_; }
  // The session the charts draw: the slice when there is one, else the
  // session; null when none is open.
  const Session* charts() const;
  // "haze > 0.3: 412 of 1500 queries", empty without a slice.
  QString slice_label() const;
  // Index into the session's methods: the current method (-1 none) and the
  // method compared with it (-1 none).
  int method() const { return method_; }
  int second() const { return second_; }
  // The two methods' top-1 outcomes query by query over the whole session
  // (empty without a second method). A second method not evaluated on the
  // same queries as the current one is refused: second() is then -1.
  const MethodComparison& comparison() const { return comparison_; }
  const MetricSpec& metric() const { return metric_; }
  // The reliability diagram's bin of each of the run's queries for the
  // current method (-1: none), as the diagram draws them, and its bins'
  // count and variant (the report exported from the window uses them).
  const std::vector<int64_t>& query_bins() const { return query_bins_; }
  int num_bins() const { return num_bins_; }
  BinningKind binning() const { return binning_; }
  // The database image the database browser shows (-1 none).
  int64_t database_image() const { return database_image_; }
  // The number of matches the pair view shows per query.
  int k() const { return k_; }

  // MainWindow's: the session is about to change (views drop pointers into
  // it), then `session` (null: none) is shown, no method current yet.
  void detach();
  void attach(const Session* session);
  // `method` becomes current, compared with `second` (-1: none).
  void set_method(int method, int second);
  void set_second(int second);
  void set_metric(const MetricSpec& metric);
  // The views': the reliability diagram publishes its bins, the database
  // browser its image, the pair view its k.
  void set_query_bins(std::vector<int64_t> bins, int num_bins, BinningKind kind);
  void set_database_image(int64_t db);
  void set_k(int k);

 Q_SIGNALS:
  void detaching();
  void session_changed();
  void method_changed(int method);
  void second_changed(int method);
  void metric_changed();
  void query_bins_changed();
  void database_image_changed(int64_t db);
  void k_changed(int k);

  // Requests to the window: make `method` current; export the selected
  // queries' matches (the pair view's button).
  void method_requested(int method);
  void export_matches_requested();
  // The window's requests to views: show database image `db` (the search
  // box), show a training job's curves so far (after every epoch; none at
  // its start).
  void database_image_requested(int64_t db);
  void training_curves(const stun::TrainingCurves& curves);

 private:
  const Session* session_ = nullptr;
  int method_ = -1;
  int second_ = -1;
  MethodComparison comparison_;
  MetricSpec metric_;
  // Sets second_ and comparison_ for the current method.
  void compare_with(int second);
  std::vector<int64_t> query_bins_;
  int num_bins_ = 10;
  BinningKind binning_ = BinningKind::Zoomed;
  int64_t database_image_ = -1;
  int k_ = 5;
};

}  // namespace stun::ui
