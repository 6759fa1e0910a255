#pragma once
// stun decide: for each method, accept rules with a guaranteed error rate
// (core/eval/accept.h), calibrated on one evaluated run and applied to
// another: the validation and the test split of one dataset, embedded with
// the same models. With one run only, a stated number of random halvings of
// its evaluated queries, each half calibrating the other.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/eval/accept.h"
#include "core/jobs/evaluate_run.h"

namespace stun {

struct DecideOptions {
  double alpha = 0.1;  // the FDR to guarantee
  double delta = 0.1;  // the fixed threshold's failure probability
  int grid = 50;       // the fixed threshold's candidates
  // One run only: the random splits.
  int repeats = 20;
  uint64_t seed = 1;
};

// One rule's outcome, or its mean and sample standard deviation over the
// random splits (sd 0 with one calibration run).
struct RuleSummary {
  AcceptRule rule = AcceptRule::Conformal;
  int runs = 0;                            // 1, or the number of splits
  int runs_with_threshold = 0;             // the fixed threshold: splits where one passed
  double threshold = 0, threshold_sd = 0;  // on the method's decision score
  double accepted_fraction = 0, accepted_fraction_sd = 0;
  double realized_fdr = 0, realized_fdr_sd = 0;
  double power = 0, power_sd = 0;
  AcceptResult last;  // the single run's result (the last split's with splits)
};

struct MethodDecision {
  std::string method;
  bool by_distance = false;  // ranked by its top-1 distance: no uncertainty
  int64_t calibration_queries = 0, study_queries = 0;
  RuleSummary conformal, fixed;
};

struct DecideResult {
  bool split = false;  // one run, random halvings
  DecideOptions options;
  std::vector<MethodDecision> methods;
  nlohmann::ordered_json to_json() const;
};

// Calibrates on `calibration` and applies to `study`, for every method of
// `study` (both evaluated with the same options). Throws StunError naming
// the difference when the two runs are not of one dataset (its name and
// positives' radius) or do not hold the same methods (names, kinds and
// dimensions, from `calibration_run` and `study_run`).
DecideResult decide(const RunFile& calibration_run, const EvaluatedRun& calibration,
                    const RunFile& study_run, const EvaluatedRun& study, const DecideOptions& opt);

// One run: `repeats` random halvings of its evaluated queries (seeded),
// each rule calibrated on one half and applied to the other.
DecideResult decide_by_splits(const EvaluatedRun& run, const DecideOptions& opt);

// One method's decision per query, for a view that marks the accepted
// queries (the GUI's Accept tab): `queries` are the run's query indices of
// the evaluated queries, `accepted` the subset the rule accepts. Calibrated
// on `calibration` when given (the study's every evaluated query decided);
// otherwise two-fold on the study itself: its evaluated queries split in
// half at random (seeded), each half decided by the rule calibrated on the
// other, so every query is decided and each half keeps the guarantee.
struct QueryDecisions {
  AcceptRule rule = AcceptRule::Conformal;
  bool cross_fitted = false;
  std::vector<int64_t> queries, accepted;  // ascending
  int64_t num_correct = 0, num_accepted_wrong = 0;
  double realized_fdr = 0, power = 0, accepted_fraction = 0;
  // The threshold(s) on the decision score: one with a calibration run,
  // one per half cross-fitted; NaN where none passes.
  std::vector<double> thresholds;
};
QueryDecisions decide_queries(const MethodEvaluation& study, const MethodEvaluation* calibration,
                              AcceptRule rule, const DecideOptions& opt);

// Aligned text for the terminal: a row per method and rule.
std::string format_decisions(const DecideResult& r);

}  // namespace stun
