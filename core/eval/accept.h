#pragma once
// Accepting top-1 matches with a guaranteed error rate (docs/metrics.md,
// "Accepting matches with a guaranteed error rate"). A calibration set of n
// queries with a score and top-1 correctness, and the m queries under
// study, exchangeable with them (the validation and the test split of one
// dataset, or a random split of one run's queries). The score is what the
// decision metrics rank by: the uncertainty u, or a method's top-1
// distance; a query is accepted when its score is at or below a threshold.
//
// - Conformal selection (Jin and Candes, "Selection by prediction with
//   conformal p-values", JMLR 2023): for each query j under study
//   p_j = (1 + #{calibration i wrong with u_i <= u_j}) / (n + 1), then
//   Benjamini-Hochberg at level alpha over the m p-values. The expected false
//   discovery rate (wrong among accepted) is at most alpha. The threshold
//   depends on the queries under study: it is reported, not fixed.
// - A fixed threshold (learn-then-test, Angelopoulos et al. 2021): over a
//   grid of G thresholds (the calibration scores' quantiles), a threshold
//   passes when the one-sided Clopper-Pearson upper bound at level delta / G
//   on the wrong fraction of the calibration queries it accepts is at most
//   alpha (Bonferroni over the grid); the loosest passing one is kept. With
//   probability at least 1 - delta over the calibration set its FDR is at
//   most alpha; a robot uses it unchanged.

#include <cstdint>
#include <string>
#include <vector>

namespace stun {

enum class AcceptRule { Conformal, FixedThreshold };
std::string to_string(AcceptRule r);  // "conformal", "fixed-threshold"

// Scores and top-1 correctness of one set of queries (the evaluated ones).
struct ScoredQueries {
  std::vector<double> score;  // finite; lower is more certain
  std::vector<char> correct;
};

struct AcceptResult {
  AcceptRule rule = AcceptRule::Conformal;
  double alpha = 0.1;
  double delta = 0.1;          // the fixed threshold's failure probability
  bool any = false;            // a threshold exists (else nothing is accepted)
  double threshold = 0.0;      // accept when score <= threshold (when `any`)
  std::vector<char> accepted;  // per query under study
  int64_t num_queries = 0, num_correct = 0;
  int64_t num_accepted = 0, num_accepted_wrong = 0;
  double accepted_fraction = 0.0;  // accepted / queries
  double realized_fdr = 0.0;       // wrong / accepted (0 when none is accepted)
  double power = 0.0;              // accepted correct / correct (0 when none is correct)
  // The fixed threshold: the calibration's accepted count, wrong count and
  // upper bound at the chosen threshold.
  int64_t calibration_accepted = 0, calibration_wrong = 0;
  double calibration_bound = 1.0;
};

// Throws StunError for an empty set, sizes that differ, a non-finite score,
// alpha outside (0, 1).
AcceptResult conformal_selection(const ScoredQueries& calibration, const ScoredQueries& study,
                                 double alpha);

// `grid`: the number of candidate thresholds (the calibration scores'
// quantiles 1/G .. 1). Throws as above, and for delta outside (0, 1).
AcceptResult fixed_threshold(const ScoredQueries& calibration, const ScoredQueries& study,
                             double alpha, double delta, int grid = 50);

// The one-sided Clopper-Pearson upper bound on a binomial proportion with
// `successes` of `trials`, at confidence 1 - level: the p at which
// P(Binomial(trials, p) <= successes) = level; 1 when successes == trials.
double clopper_pearson_upper(int64_t successes, int64_t trials, double level);

// The regularized incomplete beta function I_x(a, b), a, b > 0, x in [0, 1].
double incomplete_beta(double a, double b, double x);

}  // namespace stun
