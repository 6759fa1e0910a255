#pragma once
// Every number of docs/metrics.md, from "Recall@N" to "Top-1 decision
// metrics", for one method, from its retrieval, the ground truth and
// (optionally) its query variances.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/eval/binning.h"
#include "core/eval/calibration.h"
#include "core/eval/cleaning.h"
#include "core/eval/decision.h"
#include "core/eval/recognition.h"
#include "core/eval/uncertainty.h"

namespace stun {

struct EvalOptions {
  std::vector<int> n_values{1, 5, 10};
  int num_edges = 11;  // M: 11 edges = 10 bins
  Reduction reduction = Reduction::MeanSigmaSq;
  BinningKind binning = BinningKind::Zoomed;
  ConfidenceKind confidence = ConfidenceKind::Rank;
  int cleaning_steps = 10;
  int pr_thresholds = 100;
};

// Calibration over one binning: every metric's ECE/MCE.
struct CalibrationSet {
  Bins bins;
  ConfidenceKind confidence = ConfidenceKind::Rank;
  std::vector<Calibration> metrics;  // standard_metrics(n_values) order
  const Calibration* find(const MetricSpec& m) const;
};

struct MethodEvaluation {
  int64_t num_queries = 0;    // Nq
  int64_t num_evaluated = 0;  // N (queries with a positive)
  int64_t num_culled = 0;
  std::vector<int> n_values;
  std::map<int, double> recall;
  std::map<int, double> map;
  PrCurve pr;  // STUN threshold PR curve, pr.ap is AP
  double ap_ranked = 0.0;
  std::vector<int64_t> queries;  // evaluated query indices
  std::vector<char> correct;     // top-1 correct, per query (all Nq)

  bool has_uncertainty = false;  // Ds > 0
  std::vector<double> u;         // per query (all Nq) when has_uncertainty
  CalibrationSet calibration;    // the headline (options' binning + confidence)
  CalibrationSet equal_mass;     // labelled variant: equal-mass bins, rank targets
  CalibrationSet value_conf;     // labelled variant: zoomed bins, value-based targets
  CleaningCurve cleaning;
  // Top-1 accept/reject by u (decision.h); without an uncertainty by the
  // top-1 distance (the L2 score, docs/metrics.md "Top-1 decision metrics"),
  // and decision_by_distance.
  DecisionCurve decision;
  bool decision_by_distance = false;
  // What the decision ranks by, per query (all Nq): u, or the stored top-1
  // distance (an overflow as the largest double). Accept rules take it.
  std::vector<double> decision_score;
};

// q_sigma_sq may be null or have 0 columns (Ds = 0: no calibration).
// Throws StunError when K < max(n_values) or no query has a positive.
MethodEvaluation evaluate_method(const Retrieval& r, const Positives& p, const MatrixF* q_sigma_sq,
                                 const EvalOptions& opt = {});
// The same with the per-query scalar uncertainty given directly (a derived
// method's, derived_uncertainty.h): `u` (one value per query, finite) takes
// the place of the reduced variances; null means no uncertainty.
MethodEvaluation evaluate_method_u(const Retrieval& r, const Positives& p,
                                   const std::vector<double>* u, const EvalOptions& opt = {});

}  // namespace stun
