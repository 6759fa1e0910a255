#include "core/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {

const Calibration* CalibrationSet::find(const MetricSpec& m) const {
  for (const auto& c : metrics) {
    if (c.metric == m) return &c;
  }
  return nullptr;
}

namespace {

CalibrationSet calibration_set(const Bins& bins, ConfidenceKind conf, const MethodEvaluation& e,
                               const Retrieval& r, const Positives& p) {
  CalibrationSet set;
  set.bins = bins;
  set.confidence = conf;
  for (const MetricSpec& m : standard_metrics(e.n_values)) {
    set.metrics.push_back(calibrate(m, bins, r, p, e.num_evaluated, conf, &e.u, &e.queries));
  }
  return set;
}

}  // namespace

namespace {

// Everything but the uncertainty.
MethodEvaluation evaluate_ranking(const Retrieval& r, const Positives& p, const EvalOptions& opt) {
  if (opt.n_values.empty()) throw StunError("evaluation needs at least one N value");
  const int max_n = *std::max_element(opt.n_values.begin(), opt.n_values.end());
  if (max_n > r.k()) {
    throw StunError("recall@" + std::to_string(max_n) + " needs " + std::to_string(max_n) +
                    " predictions per query, but the retrieval holds K = " + std::to_string(r.k()));
  }
  if (p.num_queries() != r.num_queries()) {
    throw StunError("positives cover " + std::to_string(p.num_queries()) +
                    " queries but the retrieval covers " + std::to_string(r.num_queries()));
  }
  MethodEvaluation e;
  e.n_values = opt.n_values;
  e.num_queries = r.num_queries();
  e.queries = evaluated_queries(p);
  e.num_evaluated = int64_t(e.queries.size());
  e.num_culled = e.num_queries - e.num_evaluated;
  if (e.num_evaluated == 0) {
    throw StunError("no query has a positive within the evaluation radius; all " +
                    std::to_string(e.num_queries) + " queries would be culled");
  }
  for (int n : opt.n_values) {
    e.recall[n] = recall_at(r, p, e.queries, n);
    e.map[n] = map_at(r, p, e.queries, n);
  }
  e.pr = threshold_pr(r, p, e.queries, opt.pr_thresholds);
  e.ap_ranked = ranked_ap(r, p, e.queries);
  e.correct.assign(size_t(e.num_queries), 0);
  for (int64_t q = 0; q < e.num_queries; ++q) e.correct[size_t(q)] = top1_correct(r, p, q) ? 1 : 0;
  // Without an uncertainty the decision ranks by the top-1 distance. The
  // metrics depend on the order alone, so the stored (squared, or -MLS)
  // value serves; an overflowed score counts as the least certain.
  std::vector<double> top1(size_t(e.num_queries));
  for (int64_t q = 0; q < e.num_queries; ++q) {
    const double d = r.dists(q, 0);
    top1[size_t(q)] = std::isfinite(d) ? d
                                       : (d > 0 ? std::numeric_limits<double>::max()
                                                : std::numeric_limits<double>::lowest());
  }
  e.decision = decision_curve(top1, e.correct, e.queries);
  e.decision_by_distance = true;
  e.decision_score = std::move(top1);
  return e;
}

// Calibration, cleaning and the decision metrics once e.u is set.
void evaluate_uncertainty(MethodEvaluation& e, const Retrieval& r, const Positives& p,
                          const EvalOptions& opt) {
  e.has_uncertainty = true;
  const Bins headline = make_bins(opt.binning, e.u, e.queries, opt.num_edges);
  e.calibration = calibration_set(headline, opt.confidence, e, r, p);
  e.equal_mass = calibration_set(equal_mass_bins(e.u, e.queries, opt.num_edges),
                                 ConfidenceKind::Rank, e, r, p);
  const Bins zoomed =
      opt.binning == BinningKind::Zoomed ? headline : zoomed_bins(e.u, e.queries, opt.num_edges);
  e.value_conf = calibration_set(zoomed, ConfidenceKind::Value, e, r, p);
  e.cleaning = query_cleaning(e.u, e.correct, e.queries, opt.cleaning_steps);
  e.decision = decision_curve(e.u, e.correct, e.queries);
  e.decision_by_distance = false;
  e.decision_score = e.u;
}

}  // namespace

MethodEvaluation evaluate_method(const Retrieval& r, const Positives& p, const MatrixF* q_sigma_sq,
                                 const EvalOptions& opt) {
  MethodEvaluation e = evaluate_ranking(r, p, opt);
  if (q_sigma_sq == nullptr || q_sigma_sq->cols == 0) return e;
  if (q_sigma_sq->rows != e.num_queries) {
    throw StunError("query variances have " + std::to_string(q_sigma_sq->rows) +
                    " rows but there are " + std::to_string(e.num_queries) + " queries");
  }
  e.u = scalar_uncertainty(*q_sigma_sq, opt.reduction);
  evaluate_uncertainty(e, r, p, opt);
  return e;
}

MethodEvaluation evaluate_method_u(const Retrieval& r, const Positives& p,
                                   const std::vector<double>* u, const EvalOptions& opt) {
  MethodEvaluation e = evaluate_ranking(r, p, opt);
  if (u == nullptr) return e;
  if (int64_t(u->size()) != e.num_queries) {
    throw StunError("the uncertainty has " + std::to_string(u->size()) + " values but there are " +
                    std::to_string(e.num_queries) + " queries");
  }
  for (size_t q = 0; q < u->size(); ++q) {
    if (!std::isfinite((*u)[q]))
      throw StunError("the uncertainty of query " + std::to_string(q) + " is not finite");
  }
  e.u = *u;
  evaluate_uncertainty(e, r, p, opt);
  return e;
}

}  // namespace stun
