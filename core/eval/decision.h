#pragma once
// Top-1 decision metrics (docs/metrics.md "Top-1 decision metrics"; SUE's
// AUC-PR, VPR-Bench's extended precision): "accept the top-1 match when
// u <= threshold" as a binary decision over the evaluated queries, with
// top-1 correctness as the label. Queries are ranked by certainty:
// ascending u, ties broken by query index.
//
// The curve has one point per distinct value of u: accepting every query
// with u <= t gives precision TP/accepted and recall TP/(correct queries).
//   auc_pr           the trapezoidal area under precision over recall from
//                    (recall 0, precision 1) through every point: what
//                    scikit-learn's auc(recall, precision) gives on its
//                    precision_recall_curve, as SUE reports it.
//   recall_at_100p   the largest recall at which precision is still 1 in
//                    the ranking (0 if the most certain query is wrong).
//   precision_at_r0  P_{R->0}: the precision of the most certain query
//                    alone, 1 or 0.
//   ep               extended precision (VPR-Bench):
//                    (precision_at_r0 + recall_at_100p) / 2.
//   auroc            the area under the ROC curve of the same decision
//                    (correct = positive, scored by certainty -u), ties
//                    counted half, as scikit-learn's roc_auc_score: the
//                    probability that a random correct query is more
//                    certain than a random wrong one. 0.5 is chance.
// No correct query: every number is 0 (no threshold accepts a correct
// match; scikit-learn's convention of recall 1 there would give 0.5). All
// correct: every number is 1. AUROC needs both kinds: NaN with one.

#include <cstdint>
#include <vector>

namespace stun {

struct DecisionCurve {
  std::vector<double> threshold;  // distinct u, ascending
  std::vector<double> recall;     // per threshold
  std::vector<double> precision;  // per threshold
  int64_t num_evaluated = 0;
  int64_t num_correct = 0;
  double auc_pr = 0.0;
  double recall_at_100p = 0.0;
  double precision_at_r0 = 0.0;
  double ep = 0.0;
  double auroc = 0.0;  // NaN when every query is correct or every one wrong
};

// `u` and `correct` are indexed by query; only `queries` take part. Throws
// StunError for an empty query list or a non-finite u.
DecisionCurve decision_curve(const std::vector<double>& u, const std::vector<char>& correct,
                             const std::vector<int64_t>& queries);

}  // namespace stun
