#include "ui/gui/session.h"

#include <algorithm>
#include <cmath>
#include <system_error>

#include "core/eval/calibration.h"
#include "core/eval/positives.h"
#include "core/jobs/figure_data.h"
#include "core/jobs/query_condition.h"
#include "core/retrieval/pooled_run.h"
#include "core/util/error.h"

namespace stun::ui {
namespace fs = std::filesystem;

int Session::method_index(const QString& name) const {
  for (size_t i = 0; i < methods.size(); ++i) {
    if (methods[i].name == name) return int(i);
  }
  return -1;
}

const std::vector<double>& Session::db_nearest_query_m() const {
  if (!have_db_nearest_) {
    db_nearest_query_m_ = nearest_metres(run.dataset.utm_db, run.dataset.utm_q);
    have_db_nearest_ = true;
  }
  return db_nearest_query_m_;
}

std::unique_ptr<Session> load_session(const fs::path& path, const JobContext& ctx,
                                      const DerivedOptions& derived) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw StunError(path.string() + ": no such file (or not a regular file)");
  if (!is_run_file(path)) {
    throw StunError(path.string() +
                    ": not a STUN run file (expected an HDF5 file with format = \"stun-run\", "
                    "as written by 'stun embed' or 'stun eval --out')");
  }
  ctx.report("reading run file", 0, 1);
  // No view shows descriptors, so they stay in the file: at Pittsburgh250k
  // size they are gigabytes. The query variances (every uncertainty) are
  // read, and pfe_mls methods whole (their L2 distances need their means).
  RunFile run = read_run_file(path, viewing_options());
  ctx.report("reading run file", 1, 1);
  ctx.check_stop();
  return make_session(std::move(run), path, ctx, derived);
}

namespace {

// What depends on the set of methods besides their evaluation: each city of
// a pooled run, and the correlations with the query attributes.
void update_breakdowns(Session& s, const JobContext& ctx) {
  s.cities = evaluate_cities(s.run, {}, ctx);
  s.correlations = attribute_correlations(s.run);
}

}  // namespace

std::unique_ptr<Session> make_session(RunFile run, const fs::path& path, const JobContext& ctx,
                                      const DerivedOptions& derived) {
  auto s = std::make_unique<Session>();
  s->path = path;
  s->run = std::move(run);
  s->derived = derived;
  s->derived_notes = add_derived_methods(s->run, derived);
  s->derived.bases.clear();
  for (const MethodRecord& m : s->run.methods) {
    if (m.is_derived() && std::find(s->derived.bases.begin(), s->derived.bases.end(), m.base) ==
                              s->derived.bases.end())
      s->derived.bases.push_back(m.base);
  }
  s->derived.explicit_bases = true;
  ctx.report("evaluating", 0, 1);
  s->evaluated = evaluate_run(s->run, {}, ctx);
  ctx.check_stop();
  s->methods = method_data(s->run, s->evaluated);
  update_breakdowns(*s, ctx);

  // Missing images: a placeholder is drawn for each, and the user is told.
  const PlaceDataset& d = s->run.dataset;
  const size_t total = d.db_images.size() + d.q_images.size();
  size_t checked = 0;
  std::vector<int64_t> present_queries;
  auto check = [&](const std::string& root, const std::vector<std::string>& names, bool queries) {
    for (size_t i = 0; i < names.size(); ++i) {
      // An empty name records no image (random benchmarks): nothing is missing.
      if (names[i].empty()) continue;
      std::error_code ec;
      const fs::path p = dataset_image_path(root, names[i]);
      if (!fs::exists(p, ec)) {
        if (s->missing_images.size() < 20) s->missing_images.push_back(p.string());
        ++s->num_missing_images;
      } else if (queries) {
        present_queries.push_back(int64_t(i));
      }
      if (++checked % 2048 == 0) {
        ctx.report("checking images", double(checked), double(total));
        ctx.check_stop();
      }
    }
  };
  check(d.q_root, d.q_images, true);
  check(d.db_root, d.db_images, false);

  // Histogram spread of the query images that exist, when some method has
  // an uncertainty to compare it with.
  s->hs.assign(size_t(d.num_queries()), std::nan(""));
  const bool any_uncertain =
      std::any_of(s->methods.begin(), s->methods.end(),
                  [](const MethodData& m) { return m.eval->has_uncertainty; });
  if (any_uncertain && !present_queries.empty())
    s->hs = query_image_stats(d, present_queries, ctx).hs;
  return s;
}

void set_derived_bases(Session& s, const std::vector<std::string>& bases, const JobContext& ctx) {
  s.methods.clear();
  auto& ev = s.evaluated.methods;
  ev.erase(std::remove_if(ev.begin(), ev.end(),
                          [&](const auto& m) { return s.evaluated.derived_from.count(m.first); }),
           ev.end());
  s.evaluated.derived_from.clear();
  s.derived.bases = bases;
  s.derived.explicit_bases = true;
  // Bases that cannot give a kind are noted, not refused: a toggle is a view.
  DerivedOptions lenient = s.derived;
  lenient.strict = false;
  if (bases.empty()) {
    remove_derived_methods(s.run);
    s.derived_notes.clear();
  } else {
    s.derived_notes = add_derived_methods(s.run, lenient);
    EvaluateRunOptions opt;
    for (const MethodRecord& m : s.run.methods)
      if (m.is_derived()) opt.methods.push_back(m.name);
    if (!opt.methods.empty()) {
      EvaluatedRun extra = evaluate_run(s.run, opt, ctx);
      for (auto& m : extra.methods) ev.push_back(std::move(m));
      s.evaluated.derived_from = std::move(extra.derived_from);
    }
  }
  s.methods = method_data(s.run, s.evaluated);
  update_breakdowns(s, ctx);
  // The slice holds the methods too: build it again over the new ones.
  if (!s.slice_condition.empty()) set_slice(s, s.slice_condition, ctx);
}

void set_slice(Session& s, const std::string& condition, const JobContext& ctx) {
  const PlaceDataset& d = s.run.dataset;
  const QueryCondition c = parse_query_condition(condition, d.q_attributes);
  if (c.empty()) {
    s.slice.reset();
    s.slice_queries.clear();
    s.slice_condition.clear();
    return;
  }
  const std::vector<char> pass = match_query_condition(c, d.q_attributes, d.num_queries());
  std::vector<int64_t> queries;
  for (int64_t q = 0; q < d.num_queries(); ++q)
    if (pass[size_t(q)]) queries.push_back(q);
  const std::string text = to_string(c);
  if (queries.empty()) throw StunError("no query matches the slice '" + text + "'");
  auto slice = std::make_unique<Session>();
  slice->path = s.path;
  slice->run = query_slice(s.run, queries);
  slice->derived = s.derived;
  try {
    slice->evaluated = evaluate_run(slice->run, {}, ctx);
  } catch (const StunError& e) {
    throw StunError("the slice '" + text + "' (" + std::to_string(queries.size()) +
                    " queries) cannot be evaluated: " + e.what());
  }
  slice->methods = method_data(slice->run, slice->evaluated);
  update_breakdowns(*slice, ctx);
  for (int64_t q : queries) slice->hs.push_back(s.hs[size_t(q)]);
  s.slice = std::move(slice);
  s.slice_queries = std::move(queries);
  s.slice_condition = text;
}

MethodEvaluation rebinned(const Session& s, const MethodData& m, BinningKind kind, int num_bins,
                          const MetricSpec& metric) {
  STUN_CHECK(m.eval && m.eval->has_uncertainty, "re-binning a method without uncertainty");
  STUN_CHECK(m.record, "re-binning a method without a record");
  const MethodEvaluation& e = *m.eval;
  MethodEvaluation out;
  out.num_queries = e.num_queries;
  out.num_evaluated = e.num_evaluated;
  out.n_values = e.n_values;
  out.has_uncertainty = true;
  out.calibration.bins = make_bins(kind, e.u, e.queries, num_bins + 1);
  out.calibration.confidence = ConfidenceKind::Rank;
  out.calibration.metrics.push_back(calibrate(metric, out.calibration.bins, m.record->retrieval,
                                              s.evaluated.positives, e.num_evaluated));
  return out;
}

}  // namespace stun::ui
