#pragma once
// What the desktop application holds for one open run file: the run, its
// evaluation, the chart inputs per method, the histogram spread of the query
// images and the images that are missing. Loaded off the GUI thread by
// load_session(); the views read it and never change it.

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/binning.h"
#include "core/eval/recognition.h"
#include "core/io/run_file.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/util/progress.h"
#include "ui/charts/method_data.h"

namespace stun::ui {

// Neither copyable nor movable: `methods` points into `run` and `evaluated`,
// so a copy would point into the original. It lives behind a unique_ptr.
struct Session {
  Session() = default;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  Session(Session&&) = delete;
  Session& operator=(Session&&) = delete;

  std::filesystem::path path;
  RunFile run;
  EvaluatedRun evaluated;
  std::vector<MethodData> methods;          // points into run and evaluated
  std::vector<double> hs;                   // histogram spread per query (NaN when unknown)
  std::vector<std::string> missing_images;  // sorted sample of missing image paths
  int64_t num_missing_images = 0;           // of all database and query images
  // The derived methods' kinds and SUE settings; derived.bases are the
  // methods whose derived uncertainties are on (set_derived_bases).
  DerivedOptions derived;
  std::vector<std::string> derived_notes;  // what could not be derived, and why
  std::vector<std::string> import_notes;   // an imported file's (a STUN pickle's) notes
  // A run pooled from several cities (MSLS): each city evaluated alone.
  std::vector<std::pair<std::string, EvaluatedRun>> cities;
  // Spearman's rho of each uncertainty with each query attribute.
  AttributeCorrelations correlations;
  // The slice the charts show (set_slice): the queries matching
  // `slice_condition`, evaluated alone; query i of slice->run is the whole
  // set's slice_queries[i]. Null for none.
  std::unique_ptr<Session> slice;
  std::vector<int64_t> slice_queries;
  std::string slice_condition;  // canonical (query_condition.h's to_string)

  // Index into methods of the method called `name`, or -1.
  int method_index(const QString& name) const;

  // Metres from each database image to its nearest query: the same for
  // every method, computed on the first call (the database browser's) and
  // kept, so showing the browser for another method does not search the
  // positions again (about 2 MB at Pittsburgh250k size).
  const std::vector<double>& db_nearest_query_m() const;

 private:
  mutable std::vector<double> db_nearest_query_m_;
  mutable bool have_db_nearest_ = false;
};

// Reads `path`, adds the derived methods of `derived` (default: L2, PA and
// SUE of every method without a variance), evaluates, then checks which
// images exist and measures the query images' histogram spread. Throws
// StunError naming the file: not a run file, damaged, or inconsistent.
// Missing images are recorded, not thrown.
std::unique_ptr<Session> load_session(const std::filesystem::path& path, const JobContext& ctx = {},
                                      const DerivedOptions& derived = {});

// The same from a run already in memory (tests, benchmarks, embedding).
std::unique_ptr<Session> make_session(RunFile run, const std::filesystem::path& path,
                                      const JobContext& ctx = {},
                                      const DerivedOptions& derived = {});

// Turns the derived methods on for exactly the base methods `bases` (names
// of stored methods): removes the other derived methods, derives and
// evaluates the new ones, keeps every other evaluation. `methods` is rebuilt,
// so pointers into the session's methods must be dropped first.
void set_derived_bases(Session& s, const std::vector<std::string>& bases,
                       const JobContext& ctx = {});

// Restricts the charts to the queries whose attributes satisfy `condition`
// (core/jobs/query_condition.h): builds s.slice from query_slice() of the
// run (the methods as they are, derived ones included), evaluated alone,
// with the histogram spread of those queries. An empty condition removes
// the slice. Throws StunError, leaving the slice as it was, for a condition
// that does not parse, matches no query, or whose queries have no positive.
void set_slice(Session& s, const std::string& condition, const JobContext& ctx = {});

// Bins and calibration of one method for `metric`, re-binned: a
// MethodEvaluation holding only what the reliability diagram reads
// (has_uncertainty, counts and calibration with that one metric).
MethodEvaluation rebinned(const Session& s, const MethodData& m, BinningKind kind, int num_bins,
                          const MetricSpec& metric);

}  // namespace stun::ui
