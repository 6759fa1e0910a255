#pragma once
// One method against another on the same queries: which of the two gets
// each evaluated query's top-1 right (both, only A, only B, neither), and
// how their uncertainties agree (Spearman's rho of A's against B's, per
// query). What the GUI's second-method columns, filters and scatter show,
// and the report's versus.csv.

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/evaluation.h"

namespace stun {

// The four correctness cases of a query under methods A and B.
enum class Agreement : int8_t { BothRight = 0, OnlyARight = 1, OnlyBRight = 2, BothWrong = 3 };
inline constexpr int kNumAgreements = 4;
inline constexpr int8_t kNotEvaluated = -1;

// "both right", "A right, B wrong", "A wrong, B right", "both wrong", with
// the methods' names in place of A and B.
std::string agreement_label(Agreement a, const std::string& name_a, const std::string& name_b);

struct MethodComparison {
  // Per query (all Nq): the Agreement as int8_t, kNotEvaluated for a culled query.
  std::vector<int8_t> agreement;
  std::array<int64_t, kNumAgreements> counts{};  // over evaluated queries
  // Both methods have an uncertainty: the evaluated queries' pairs and rho.
  bool both_uncertain = false;
  std::vector<int64_t> queries;  // evaluated queries, in order
  std::vector<double> u_a, u_b;  // when both_uncertain, one per entry of queries
  double rho = 0;                // Spearman's rho of u_a and u_b (NaN: a constant)
};

// Throws StunError when the two were not evaluated on the same queries.
MethodComparison compare_methods(const MethodEvaluation& a, const MethodEvaluation& b);

// Keep[q] != 0 for the queries in case `a` (the browser's filter).
std::vector<char> agreement_mask(const MethodComparison& c, Agreement a);

// Every pair of `methods` (name, evaluation), in order, one CSV row each:
// method_a,method_b,queries,both_right,a_right_b_wrong,a_wrong_b_right,
// both_wrong,spearman_rho (empty unless both have an uncertainty; %.9g).
// The report's versus.csv. Pairs not evaluated on the same queries are left
// out.
std::string method_comparisons_csv(
    const std::vector<std::pair<std::string, const MethodEvaluation*>>& methods);

}  // namespace stun
